"""PingHistory: first-in-first-out order, numbering and wrap-around, against a plain list."""

import numpy as np

from learning.history import PingHistory


def test_keeps_the_last_size_pings_in_order_with_their_numbers():
    hist = PingHistory(3, 2)
    pings = [(np.array([i, -i], dtype=float), 10.0 + i) for i in range(7)]
    for n, (x, y) in enumerate(pings, start=1):
        hist.append(x, y)
        numbers, X, y_held = hist.pings()
        expect = list(range(max(0, n - 3), n))  # a plain list's last three
        assert numbers.tolist() == expect and len(hist) == len(expect) and hist.first == expect[0]
        assert np.array_equal(X, np.array([pings[i][0] for i in expect]))
        assert y_held.tolist() == [pings[i][1] for i in expect]


def test_copy_is_independent_and_size_zero_keeps_nothing():
    hist = PingHistory(2, 1)
    hist.append(np.array([1.0]), 1.0)
    twin = hist.copy()
    hist.append(np.array([2.0]), 2.0)
    hist.append(np.array([3.0]), 3.0)
    assert twin.pings()[2].tolist() == [1.0] and hist.pings()[2].tolist() == [2.0, 3.0]
    empty = PingHistory(0, 2)
    for i in range(4):
        empty.append(np.zeros(2), float(i))
    numbers, X, y = empty.pings()
    assert len(empty) == 0 and empty.first == 4 and numbers.size == 0 and X.shape == (0, 2) and y.size == 0
