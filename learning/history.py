"""A bounded first-in-first-out record of the most recent pings, for replay after a refit.

Ping number s (0, 1, 2, ... in the order the model absorbed them) lives in slot
s % size of preallocated arrays, so appending is O(d) and allocates nothing.
Memory: size * (d + 1) * 8 bytes (the default 4000 pings of 2-D inputs: 96 kB).
"""

from __future__ import annotations

import numpy as np


class PingHistory:
    """The last ``size`` pings (input (d,), target) absorbed, with their ping numbers.

    ``size`` 0 keeps nothing. Inputs and targets are stored in the caller's units.
    """

    def __init__(self, size: int, dim: int):
        self._X = np.zeros((size, dim))
        self._y = np.zeros(size)
        self._count = 0  # pings ever appended: the next ping's number

    @property
    def size(self) -> int:
        """Capacity in pings."""
        return self._y.size

    def __len__(self) -> int:
        return min(self._count, self.size)

    @property
    def first(self) -> int:
        """Ping number of the oldest ping held (= the count appended when nothing is held)."""
        return self._count - len(self)

    def append(self, x: np.ndarray, y: float) -> None:
        """Record the next ping, dropping the oldest when full."""
        if self.size:
            slot = self._count % self.size
            self._X[slot] = x
            self._y[slot] = y
        self._count += 1

    def pings(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(numbers (n,), inputs (n, d), targets (n,)) of the held pings, oldest first (copies)."""
        numbers = np.arange(self.first, self._count)
        slots = numbers % self.size if self.size else numbers
        return numbers, self._X[slots], self._y[slots]

    def copy(self) -> "PingHistory":
        twin = PingHistory(self.size, self._X.shape[1])
        twin._X[:], twin._y[:], twin._count = self._X, self._y, self._count
        return twin
