"""The informative-path planner: the route whose pings, all of them, teach the model most.

See planning.route_dp for the objective and the DP, planning.legs for the pings, and
docs/planning.md ("Informative paths") for the derivation and the choice between the
route from the boat and a transit to better water.
"""

from __future__ import annotations

import numpy as np

from ._checks import finite, model_covariance, noise_variance, positive_int
from .area import check_point
from .grid import CandidateGrid, check_grid
from .legs import LegBuilder, Legs
from .mi import measurement_cov
from .route_dp import RouteResult, check_objective, route_dp, route_objective
from .ties import TIE_RTOL


class InformativePathPlanner:
    """Plans routes of ``n_legs`` straight legs between candidates, maximising what every
    ping along them teaches the model (``objective``).

    grid: the :class:`CandidateGrid` whose points are the waypoints and the support nodes
        pings are attributed to (its "edge" layout reaches the shore).
    ping_spacing: metres travelled between pings (> 0): speed / ping rate on the boat,
        the step on the kinematic platform.
    n_legs: legs per route (>= 1).
    max_leg: longest leg between two candidates, in grid spacings (> 0); it bounds the
        route's length (and the DP's legs per stage).
    noise_var: measurement noise variance [m^2] (> 0); None: ``model.noise_var``, else
        ``default_noise_ratio`` x the mean latent variance over the grid.
    resolution: step [m] of the legs' feasibility test (default min(ping_spacing, spacing / 4)).
    objective: "variance" (the posterior variance removed over the candidates, default) or
        "information" (the pings' joint mutual information with the field); planning.route_dp.

    Every choice is by gain per ping (the NMSE curves' axis is samples): among the DP's
    routes (one per end node) the one with the most gain per ping, and then, of two such
    routes, the better (the route from the boat on a tie): ``n_legs`` legs from the start,
    or ``n_legs - 1`` legs starting anywhere, reached by a straight transit whose pings
    count too. So the boat leaves water it already knows only when
    that pays per sample. ``last_route`` holds the chosen :class:`RouteResult` (value and
    pings of the whole route, transit included); never exhausted.
    """

    def __init__(self, grid: CandidateGrid, ping_spacing: float, n_legs: int = 8, max_leg: float = 2.0,
                 noise_var: float | None = None, default_noise_ratio: float = 1e-3,
                 resolution: float | None = None, objective: str = "variance"):
        check_grid(grid)
        self.grid = grid
        self.n_legs = positive_int(n_legs, "n_legs")
        self.max_leg_m = finite(max_leg, "max_leg", gt=0, unit="grid spacings") * grid.spacing
        self.noise_var = None if noise_var is None else finite(noise_var, "noise_var", gt=0)
        self.default_noise_ratio = finite(default_noise_ratio, "default_noise_ratio", gt=0)
        self.objective = check_objective(objective)
        ping_spacing = finite(ping_spacing, "ping_spacing", gt=0, unit="m")
        res = min(ping_spacing, grid.spacing / 4) if resolution is None else resolution
        self.legs = LegBuilder(grid.points, grid.area, ping_spacing, res)
        self.node_legs: Legs = self.legs.between_nodes(self.max_leg_m)
        self.last_route: RouteResult | None = None

    @property
    def exhausted(self) -> bool:
        """Always False: the planner can always plan again."""
        return False

    def reset(self) -> None:
        """Nothing to re-arm: the planner keeps no route between plans."""

    def _covariance(self, model) -> tuple[np.ndarray, float]:
        """The model's latent covariance over the grid [m^2], checked, and the noise variance."""
        latent = model_covariance(model, self.grid.points)
        # measurement_cov checks for NaN/inf and symmetrises; the objective adds the noise itself.
        cov = measurement_cov(latent, 0.0)
        return cov, noise_variance(model, latent, self.noise_var, self.default_noise_ratio, positive=True)

    def route_value(self, cov: np.ndarray, noise_var: float, start, nodes) -> RouteResult:
        """J and pings of the straight route ``start`` -> nodes[0] -> ... (node indices)."""
        start = np.asarray(start, dtype=float)
        nodes = np.asarray(nodes, dtype=int)
        froms = np.vstack([start, self.grid.points[nodes[:-1]]])
        legs = self.legs.build(froms, np.concatenate([[-1], nodes[:-1]]), nodes)
        q, c = legs.nodes.ravel(), legs.counts.ravel()
        totals = np.bincount(q, weights=c, minlength=self.grid.size)
        pinged = np.nonzero(totals)[0]
        value = (route_objective(cov, noise_var, pinged, totals[pinged], self.objective)
                 if len(pinged) else 0.0)
        return RouteResult(nodes=nodes, value=value, pings=float(totals.sum()))

    def plan(self, model, start_xy) -> np.ndarray:
        """(L, 2) waypoints [m] from ``start_xy`` (inside the grid's bounds; may be on land)."""
        start = check_point("start_xy", start_xy, self.grid.area)
        cov, noise = self._covariance(model)
        options = []
        first = self.legs.from_point(start, self.max_leg_m)
        if len(first):
            options.append(route_dp(cov, noise, [first] + [self.node_legs] * (self.n_legs - 1),
                                    objective=self.objective, choose="rate"))
        if self.n_legs > 1 and len(self.node_legs):
            free = route_dp(cov, noise, [self.node_legs] * (self.n_legs - 1),
                            roots=np.ones(self.grid.size, dtype=bool), objective=self.objective,
                            choose="rate")
            options.append(self.route_value(cov, noise, start, free.nodes))
        else:             # one leg to anywhere, a transit the mission's geofence routes if it must
            options.append(route_dp(cov, noise, [self.legs.from_point(start, check=False)],
                                    objective=self.objective, choose="rate"))
        chosen = options[0]
        for other in options[1:]:
            if other.rate > chosen.rate * (1 + TIE_RTOL):             # a tie keeps the route from the boat
                chosen = other
        self.last_route = chosen
        return np.array(self.grid.points[chosen.nodes])
