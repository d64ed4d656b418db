"""The informative planner: MI over the candidate grid, the paper's DP, then the open TSP."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ._checks import finite, model_covariance, noise_variance, positive_int
from .area import check_point
from .dp import DPResult, informative_dp
from .grid import CandidateGrid, check_grid
from .mi import measurement_cov
from .ties import first_min
from .tsp import open_tsp, path_length


class InformativePlanner:
    """Pick ``n_waypoints`` cells of ``grid`` maximising the chain-rule MI, ordered by open TSP.

    n_waypoints: number of sampling locations per plan (1 <= n <= grid.size).
    grid: the :class:`CandidateGrid` of feasible candidate cells.
    noise_var: measurement noise variance [m^2] added to the model's latent
        covariance. None uses ``model.noise_var`` when the model has it, else
        ``default_noise_ratio`` x the mean latent variance over the grid.
    default_noise_ratio: that fallback ratio (> 0); it keeps S positive definite
        and makes re-measuring a known cell nearly worthless.

    Equal-valued plans: when several plans tie in approximate MI (within a
    relative :data:`~planning.ties.TIE_RTOL`; an empty model on a symmetric
    grid ties every mirror image of a plan), the one whose open-TSP route from
    the start is shortest is taken, so the boat begins on the side it is
    nearest; routes that tie in length too go to the first plan in the DP's
    order (``DPResult.ties``). Nothing is decided by round-off.

    After a call, ``last_selection`` holds the :class:`DPResult` with
    ``indices`` set to the chosen plan (stage order).
    """

    def __init__(self, n_waypoints: int, grid: CandidateGrid, noise_var: float | None = None,
                 default_noise_ratio: float = 1e-3):
        check_grid(grid)
        n_waypoints = positive_int(n_waypoints, "n_waypoints")
        if n_waypoints > grid.size:
            raise ValueError(f"n_waypoints={n_waypoints} exceeds the {grid.size} free cells of the grid")
        self.n_waypoints = n_waypoints
        self.grid = grid
        self.noise_var = None if noise_var is None else finite(noise_var, "noise_var", ge=0)
        self.default_noise_ratio = finite(default_noise_ratio, "default_noise_ratio", gt=0)
        self.last_selection: DPResult | None = None

    @property
    def exhausted(self) -> bool:
        """Always False: the informative planner can always plan again."""
        return False

    def reset(self) -> None:
        """Nothing to re-arm: the informative planner keeps no route between plans."""

    def plan(self, model, start_xy) -> np.ndarray:
        """(n, 2) waypoints [m] from ``start_xy`` (which must lie inside the grid's bounds)."""
        start = check_point("start_xy", start_xy, self.grid.area)
        latent = model_covariance(model, self.grid.points)
        # measurement_cov rejects NaN/inf in the covariance before it looks at the noise.
        cov_z = measurement_cov(latent, noise_variance(model, latent, self.noise_var,
                                                       self.default_noise_ratio))
        result = informative_dp(cov_z, self.n_waypoints)
        routes = [open_tsp(start, self.grid.points[plan]) for plan in result.ties]
        lengths = np.array([path_length(start, self.grid.points[plan], route)
                            for plan, route in zip(result.ties, routes)])
        pick = int(first_min(lengths))
        self.last_selection = replace(result, indices=result.ties[pick])
        return np.array(self.grid.points[result.ties[pick]][routes[pick]])
