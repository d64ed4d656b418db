"""Reading a sweep's results back, and the statistics its figures and tables are made of.

Curves are a trial's ``metrics.csv`` columns against its sample count. Trials of a
group (same world, platform, rho0 and planner; different seeds) are combined per
sample index: the mean and sample standard deviation (ddof=1, in figures and tables
alike) over the seeds whose trial reached that sample (a lawnmower's path ends where it
ends; its curve stops there).

The comparison tables summarise one figure per world by its median and quartiles
(:func:`spread`). A figure that a world does not reach within the budget (say, a sample
count "more than 2000") is not dropped and not given a made-up value: it is a
:class:`Bounded` interval, and a quantile that depends on it is reported as the interval
it is known to lie in.
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from asvsim.errors import SweepError

#: results.csv columns read as numbers; the rest stay strings.
_NUMERIC = {"rho0", "final_mse", "final_nmse", "distance_m", "sim_time_s", "reestimations"}
_INTEGER = {"seed", "samples"}


def load_results(sweepdir: str | Path, *, done_only: bool = True) -> list[dict]:
    """The rows of ``SWEEPDIR/results.csv``, typed; by default only finished trials."""
    path = Path(sweepdir) / "results.csv"
    if not path.is_file():
        raise SweepError(f"{sweepdir}: no results.csv (not a sweep directory, or not run yet)")
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for row in rows:
        if done_only and row.get("status") != "done":
            continue
        for key in _NUMERIC & row.keys():
            row[key] = float(row[key]) if row[key] not in ("", None) else math.nan
        for key in _INTEGER & row.keys():
            row[key] = int(row[key]) if row[key] not in ("", None) else -1
        out.append(row)
    return out


def load_curve(folder: str | Path) -> dict[str, np.ndarray]:
    """A trial's metrics.csv as float arrays keyed by column (``sample``, ``mse``, ``nmse``...)."""
    path = Path(folder) / "metrics.csv"
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if not header:
            raise SweepError(f"{path}: empty metrics file")
        data = [row for row in reader if row]
    table = np.array(data, dtype=float).reshape(len(data), len(header))
    return {name: table[:, i] for i, name in enumerate(header)}


@dataclass(frozen=True)
class CurveStats:
    """Mean and spread of one metric over a group of trials, per sample.

    samples: (n,) sample counts; mean, std, lo, hi: (n,) over the trials that reached each
    sample with a finite value (lo/hi: minimum and maximum); count: (n,) how many did;
    ends: each trial's last sample.
    """

    samples: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    count: np.ndarray
    ends: tuple[int, ...]


def curve_stats(curves: Iterable[dict[str, np.ndarray]], metric: str) -> CurveStats:
    """Combine ``metric`` of several trials by sample count (see the module docstring)."""
    curves = list(curves)
    if not curves:
        raise ValueError("curve_stats: no curves")
    n_max = int(max(c["sample"].max() for c in curves))
    grid = np.full((len(curves), n_max), np.nan)
    for i, c in enumerate(curves):
        idx = c["sample"].astype(int) - 1
        # A diverged learner's inf/NaN is a missing value here; ``count`` shows the gap.
        grid[i, idx] = np.where(np.isfinite(c[metric]), c[metric], np.nan)
    count = np.sum(np.isfinite(grid), axis=0)
    keep = count > 0
    g = grid[:, keep]
    if g.size == 0:
        raise ValueError(f"curve_stats: no finite {metric} values in {len(curves)} curves")
    with np.errstate(invalid="ignore"):
        mean = np.nanmean(g, axis=0)
        # Sample s.d. (ddof=1), as the tables' mean_sd; undefined (NaN) for a single trial.
        n = count[keep]
        std = np.sqrt(np.nansum((g - mean) ** 2, axis=0) / np.where(n > 1, n - 1, np.nan))
    return CurveStats(np.arange(1, n_max + 1)[keep], mean, std, np.nanmin(g, axis=0),
                      np.nanmax(g, axis=0), count[keep],
                      tuple(int(c["sample"].max()) for c in curves))


def samples_to_reach(samples: np.ndarray, values: np.ndarray, target: float) -> float:
    """The first sample count at which ``values`` is at or below ``target``; NaN if never."""
    hit = np.flatnonzero(np.asarray(values) <= target)
    return float(np.asarray(samples)[hit[0]]) if hit.size else math.nan


def value_at(samples: np.ndarray, values: np.ndarray, n: float) -> float:
    """``values`` at sample ``n`` (the last entry at or before it; the final one if the curve
    ends earlier, since a finished trial's map no longer changes); NaN if it starts after n."""
    samples = np.asarray(samples)
    idx = np.searchsorted(samples, n, side="right") - 1
    return float(np.asarray(values)[idx]) if idx >= 0 else math.nan


def group_rows(rows: Iterable[dict], keys: tuple[str, ...]) -> dict[tuple, list[dict]]:
    """Rows grouped by the values of ``keys``, groups in first-seen order."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for row in rows:
        groups[tuple(row[k] for k in keys)].append(row)
    return dict(groups)


def mean_sd(values: Iterable[float]) -> tuple[float, float, int]:
    """(mean, sample standard deviation, count) of the finite values; NaNs where undefined."""
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, 0
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else math.nan, int(v.size)


@dataclass(frozen=True)
class Bounded:
    """A figure known to lie in [lo, hi]: exact when lo == hi, else censored (e.g. a target
    not reached within the budget: lo = the bound, hi = inf). lo may be -inf, hi +inf."""

    lo: float
    hi: float

    def __post_init__(self) -> None:
        if math.isnan(self.lo) or math.isnan(self.hi) or self.lo > self.hi:
            raise ValueError(f"Bounded: need lo <= hi, got [{self.lo}, {self.hi}]")

    @classmethod
    def exact(cls, value: float) -> "Bounded":
        """The known value ``value`` (finite)."""
        if not math.isfinite(value):
            raise ValueError(f"Bounded.exact: {value} is not a finite value")
        return cls(float(value), float(value))

    @property
    def is_exact(self) -> bool:
        return self.lo == self.hi

    def at_most(self, limit: float) -> bool | None:
        """Whether the figure is <= ``limit``: True/False if the interval decides it, else None."""
        if self.hi <= limit:
            return True
        if self.lo > limit:
            return False
        return None

    def text(self, digits: int = 3) -> str:
        """"0.62", "<= 0.5", ">= 1.05", "0.4-0.5" or "unknown"."""
        if self.is_exact:
            return f"{self.lo:.{digits}g}"
        if math.isinf(self.lo) and math.isinf(self.hi):
            return "unknown"
        if math.isinf(self.hi):
            return f"≥ {self.lo:.{digits}g}"
        if math.isinf(self.lo):
            return f"≤ {self.hi:.{digits}g}"
        return f"{self.lo:.{digits}g}–{self.hi:.{digits}g}"


#: A figure about which nothing is known (e.g. measured at a sweep end the trial never reached).
UNKNOWN = Bounded(-math.inf, math.inf)


def quantile(values: Sequence[float], q: float) -> float:
    """The ``q``-quantile (0 <= q <= 1) of ``values`` by linear interpolation between order
    statistics (numpy's default "linear" method), also for infinite values: between
    neighbours a and b at fraction t it is a when t = 0 and a + t (b - a) otherwise."""
    x = np.sort(np.asarray(values, dtype=float))
    if x.size == 0 or np.any(np.isnan(x)):
        raise ValueError("quantile: need at least one value and no NaN")
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"quantile: q = {q} outside [0, 1]")
    h = (x.size - 1) * q
    i = int(math.floor(h))
    t = h - i
    if t == 0.0:
        return float(x[i])
    a, b = x[i], x[i + 1]
    if a == -math.inf and b == math.inf:
        raise ValueError("quantile: undefined between -inf and +inf")
    if math.isinf(a) or math.isinf(b):
        return float(a if math.isinf(a) else b)  # one side is infinite: so is the interpolation
    return float(a + t * (b - a))


def bounded_quantile(values: Sequence[Bounded], q: float) -> Bounded:
    """The ``q``-quantile of figures known only within intervals: a quantile is monotone in
    every value, so it lies between the quantile of the lower ends and that of the upper."""
    return Bounded(quantile([v.lo for v in values], q), quantile([v.hi for v in values], q))


@dataclass(frozen=True)
class Spread:
    """Median and quartiles of one figure over worlds (each possibly censored); ``reached``:
    how many of the ``n`` figures are exact (the world reached what the figure needs)."""

    q25: Bounded
    median: Bounded
    q75: Bounded
    reached: int
    n: int

    def text(self, digits: int = 3) -> str:
        """"median [q25, q75]"."""
        return (f"{self.median.text(digits)} [{self.q25.text(digits)}, "
                f"{self.q75.text(digits)}]")


def spread(values: Iterable[Bounded]) -> Spread:
    """Median, quartiles and the count of exact figures among ``values`` (at least one)."""
    values = list(values)
    if not values:
        raise ValueError("spread: no values")
    return Spread(*(bounded_quantile(values, q) for q in (0.25, 0.5, 0.75)),
                  reached=sum(v.is_exact for v in values), n=len(values))
