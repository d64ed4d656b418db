"""What a replay needs of the model: the map and the BV set at chosen sample counts (replay.npz).

A snapshot after sample n holds the predicted mean and latent variance on the *snapshot grid*
(the evaluation grid, strided until it has at most SNAPSHOT_MAX_NODES nodes; land NaN) and
the BV inputs. Snapshots are taken every ``every`` samples (default SNAPSHOT_EVERY, so a
replay can show a fresh map at least every 20 samples) and after the last sample.

Size budget: each snapshot costs 8 bytes per grid node (mean and variance as float32) plus
16 bytes per BV slot (float64 east, north), so at most 8 x 4096 + 16 m bytes (34 KB at
m = 100). Past MAX_SNAPSHOTS the cadence doubles and every other snapshot is dropped, so a
replay.npz never exceeds MAX_SNAPSHOTS + 1 snapshots (about 8.2 MB at m = 100) however long
the trial. The default lake trial (1171 samples in 1200 s: 59 snapshots on a 62 x 56 grid,
the evaluation grid at stride 2) writes 1.74 MB. Each snapshot costs one prediction over
the grid (O(nodes m^2); 59 of them took 4.6 s on a loaded 2-core machine, against the
default trial's 167 s of wall time).

replay.npz arrays: x (nx,), y (ny,) [m, ENU] the grid axes; samples (k,) the sample count of
each snapshot (1-based); mean, var (k, ny, nx) float32 [m, m^2]; n_bv (k,); bv_inputs
(k, capacity, 2) [m], NaN past n_bv; replan_samples (p,) samples absorbed when each plan
was made; every: the cadence finally in force.
"""

from __future__ import annotations

import math

import numpy as np

#: Samples between two snapshots (before any thinning).
SNAPSHOT_EVERY = 20
#: Largest number of nodes of the snapshot grid.
SNAPSHOT_MAX_NODES = 4096
#: Snapshots kept before the cadence doubles.
MAX_SNAPSHOTS = 240


def grid_stride(nx: int, ny: int, max_nodes: int = SNAPSHOT_MAX_NODES) -> int:
    """The smallest stride s with ceil(nx / s) ceil(ny / s) <= max_nodes."""
    s = max(1, math.ceil(math.sqrt(nx * ny / max_nodes)))
    while math.ceil(nx / s) * math.ceil(ny / s) > max_nodes:
        s += 1
    return s


class MapSnapshots:
    """Collects snapshots of a model on a grid over ``x`` (nx,), ``y`` (ny,) [m] with water ``mask`` (ny, nx).

    ``capacity``: the BV capacity (the width of bv_inputs).
    """

    def __init__(self, x: np.ndarray, y: np.ndarray, mask: np.ndarray, capacity: int,
                 every: int = SNAPSHOT_EVERY, max_snapshots: int = MAX_SNAPSHOTS):
        if every < 1 or max_snapshots < 2:
            raise ValueError(f"snapshots: every must be >= 1 and max_snapshots >= 2, got {every}, {max_snapshots}")
        s = grid_stride(len(x), len(y))
        self.x, self.y = np.asarray(x, float)[::s], np.asarray(y, float)[::s]
        self.mask = np.asarray(mask, bool)[::s, ::s]
        gx, gy = np.meshgrid(self.x, self.y)
        self._points = np.column_stack([gx[self.mask], gy[self.mask]])
        self.capacity = int(capacity)
        self.every = int(every)
        self.max_snapshots = int(max_snapshots)
        self._taken: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []

    @classmethod
    def of_grid(cls, grid, capacity: int, every: int = SNAPSHOT_EVERY) -> MapSnapshots:
        """Snapshots on (a stride of) the evaluation grid ``grid`` (asvsim.world.catalogue.EvalGrid)."""
        return cls(grid.x, grid.y, grid.mask, capacity, every)

    @property
    def samples(self) -> list[int]:
        """The sample counts of the snapshots kept, in order."""
        return [t[0] for t in self._taken]

    def after_sample(self, n: int, model) -> None:
        """Snapshot ``model`` if sample ``n`` (1-based) falls on the cadence."""
        if n % self.every == 0:
            self.take(n, model)

    def take(self, n: int, model) -> None:
        """Snapshot ``model`` after sample ``n`` (once per n), thinning past max_snapshots."""
        if self._taken and self._taken[-1][0] == n:
            return
        mean, var = model.predict(self._points)
        self._taken.append((n, self._to_map(mean), self._to_map(var), np.array(model.bv_inputs, float)))
        if len(self._taken) > self.max_snapshots:
            # Double the cadence: keep the snapshots on the new one (n % 2 every == 0).
            self.every *= 2
            self._taken = [t for t in self._taken if t[0] % self.every == 0]

    def _to_map(self, values: np.ndarray) -> np.ndarray:
        out = np.full(self.mask.shape, np.nan, dtype=np.float32)
        out[self.mask] = values
        return out

    def arrays(self, replan_samples) -> dict:
        """replay.npz's arrays (see the module docstring)."""
        k, shape = len(self._taken), self.mask.shape
        bv = np.full((k, self.capacity, 2), np.nan)
        for i, (_, _, _, inputs) in enumerate(self._taken):
            bv[i, :len(inputs)] = inputs
        stack = (lambda j: np.stack([t[j] for t in self._taken]) if k else np.empty((0, *shape), np.float32))
        return {"x": self.x, "y": self.y, "samples": np.array(self.samples, dtype=np.int64),
                "mean": stack(1), "var": stack(2),
                "n_bv": np.array([len(t[3]) for t in self._taken], dtype=np.int64), "bv_inputs": bv,
                "replan_samples": np.asarray(replan_samples, dtype=np.int64), "every": np.int64(self.every)}
