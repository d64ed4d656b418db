"""What a trial's sampling *design* is worth apart from its learner: an exact GP on its samples.

A comparison's NMSE curves mix two things: where each planner put its samples (the design)
and how well the online learner (the SOGP with its re-estimations) maps from them. To tell
them apart, each design is scored here by an exact GP with the same fixed hyperparameters
for every planner on a world, fed the samples' true positions and true depths:

    NMSE_design(n) = mean over the evaluation grid of (m_n(x) - truth(x))^2 / var(truth),

with m_n the exact GP's posterior mean given the first n samples (its constant prior mean
is their average), and beside it the mean posterior variance over the grid divided by sf2
(the planners' own objective, which depends on the positions only). The exact GP uses no
capacity, no online approximation and no hyperparameter changes: a design that scores worse
here is worse as a design, whatever learner maps from it.

The hyperparameters are those the *baseline's* own learner ended its trial with (the final
``hyperparameters`` of its summary.json: lawnmower-high's for claim 1, lawnmower-low's for
claim 2), used for both designs of a comparison, so that neither design is scored with
hyperparameters fitted to itself. (A LOO fit on random truth nodes was tried as a neutral
choice and rejected: on the lakes it fits the 4 m roughness, l ~ 7 m with sf2 ~ 1 m^2.)

``sweep_variants`` asks the converse for claim 2: how much better than lawnmower-low's own
design, at its own sweep end, a sweep of another spacing, margin or heading would have been.

Kinematic, static worlds only: the truth is frame 0, and true positions are the sample
positions. Cost per scored count (n samples, N evaluation nodes): the mean needs one n x n
Cholesky and one N x n cross-covariance (~1 s at n = 2000, N = 13,764), the mean variance a
further O(N n^2) triangular solve (~20 s there), so claim 1's search scores the mean only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from asvsim.errors import SweepError
from asvsim.experiments.analysis import Bounded
from asvsim.experiments.compare import (CLAIM1_AT, INFORMATIVE, LAWNMOWER_HIGH, LAWNMOWER_LOW,
                                        Family, Row, Trial, budget_of, runs_of, sweep_end_of)
from asvsim.mission.config import load_config
from asvsim.mission.loop import kinematic_step
from asvsim.mission.run import load_trial_world
from asvsim.world.catalogue import World
from asvsim.world.geofence import Geofence
from learning import ExactGP, SquaredExponentialARD
from planning.lawnmower import LawnmowerPlanner

#: Sample counts between which lawnmower-high's design curve is scored for claim 1.
CLAIM1_STEP = 50
#: The sweeps ``sweep_variants`` tries beside lawnmower-low's own: spacing factors (x its
#: spacing), margins [m] and headings [rad, ENU].
SPACING_FACTORS = (0.8, 0.9, 1.0, 1.1, 1.25)
MARGINS_M = (5.0, 2.0)
HEADINGS = (0.0, math.pi / 2)


@dataclass(frozen=True)
class DesignScore:
    """An exact GP's map from n samples: NMSE against the truth and mean variance / sf2."""

    n: int
    nmse: float
    mean_var_ratio: float


def design_samples(trial: Trial) -> tuple[np.ndarray, np.ndarray]:
    """The true positions (n, 2) [m, ENU] and true depths (n,) [m] of ``trial``'s samples,
    in sample order (samples.csv rows with sample > 0: pings over land or dropped are not
    samples)."""
    path = trial.folder / "samples.csv"
    try:
        with open(path, encoding="utf-8") as f:
            header = f.readline().strip().split(",")
        cols = [header.index(c) for c in ("sample", "x_true", "y_true", "depth_true")]
        table = np.loadtxt(path, delimiter=",", skiprows=1, usecols=cols, ndmin=2)
    except (OSError, ValueError) as exc:
        raise SweepError(f"{path}: cannot read the samples' true positions and depths ({exc})") from exc
    rows = table[table[:, 0] > 0]
    if not np.all(np.isfinite(rows)):
        raise SweepError(f"{path}: a sample has a non-finite true position or depth")
    return rows[:, 1:3], rows[:, 3]


def final_hyperparameters(trial: Trial) -> tuple[SquaredExponentialARD, float]:
    """The kernel (SE-ARD, no mean variance) and noise variance [m^2] ``trial``'s learner ended with."""
    hp = trial.key("hyperparameters")
    try:
        return SquaredExponentialARD(hp["signal_var"], hp["lengthscales_m"]), float(hp["noise_var"])
    except (KeyError, TypeError) as exc:
        raise SweepError(f"{trial.folder / 'summary.json'}: hyperparameters lack {exc}") from exc


class DesignScorer:
    """Scores designs on one static world's evaluation grid with fixed hyperparameters.

    world: the world (its ``eval_grid`` and frame-0 truth); kernel, noise_var: the exact GP's
    hyperparameters (depth units: m, m^2)."""

    def __init__(self, world: World, kernel: SquaredExponentialARD, noise_var: float):
        if world.dynamic:
            raise SweepError(f"world {world.name!r} changes over time: design scores need a static truth")
        self.points = world.eval_grid.points
        self.truth = world.eval_grid.values(world.truth(0))
        self.kernel, self.noise_var = kernel, float(noise_var)
        self._truth_var = float(np.var(self.truth))

    def score(self, xy: np.ndarray, depth: np.ndarray, n: int, variance: bool = True) -> DesignScore:
        """The map of the first ``n`` (>= 1) samples at ``xy`` (m, 2) with depths ``depth`` (m,).

        ``variance=False`` skips the mean variance (NaN in the score): the mean costs
        O(N n + n^3), the variance a further O(N n^2) (~20 s at n = 1800, N = 13,764)."""
        if not 1 <= n <= len(depth):
            raise ValueError(f"n must be in [1, {len(depth)}], got {n}")
        X, y = xy[:n], depth[:n]
        gp = ExactGP(self.kernel, self.noise_var, prior_mean=float(y.mean())).fit(X, y)
        if variance:
            mean, var = gp.predict(self.points)
            ratio = float(np.mean(var)) / self.kernel.signal_var
        else:
            mean, ratio = gp.predict_mean(self.points), math.nan
        return DesignScore(n, float(np.mean((mean - self.truth) ** 2)) / self._truth_var, ratio)


def _world_of(trial: Trial) -> World:
    """The world as ``trial`` scored it (its config.toml's world and evaluation grid)."""
    return load_trial_world(load_config(trial.folder / "config.toml"))


def _only(runs: list[Trial]) -> Trial:
    """A deterministic planner's single trial on a world (seeds would need their own designs)."""
    if len(runs) != 1:
        raise SweepError(f"{runs[0].world} / {runs[0].planner}: {len(runs)} trials; design "
                         "scores take one trial per deterministic planner")
    return runs[0]


def design_claim1(family: Family, planner: str = INFORMATIVE, at: int = CLAIM1_AT,
                  step: int = CLAIM1_STEP) -> Row:
    """Claim 1 by design alone: T = the exact GP's NMSE on ``planner``'s first ``at`` samples;
    the figure is ``at`` / the first multiple of ``step`` samples of lawnmower-high's design
    whose exact-GP NMSE is <= T (both with lawnmower-high's final hyperparameters); not
    reached within the budget B: <= at / (B + 1)."""
    budget = budget_of(family)
    rows = {world: claim1_of(_only(runs_of(family, world, LAWNMOWER_HIGH)),
                             _only(runs_of(family, world, planner)), budget, at, step)
            for world in family}
    return Row(f"design_claim1_{planner}", f"claim 1 by design (exact GP, lawnmower-high's final "
               f"hyperparameters): {at} / samples lawnmower-high's design needs to reach "
               f"{planner}'s design NMSE at sample {at}", "≈ 0.59",
               {w: v for w, (v, _) in rows.items()}, {w: d for w, (_, d) in rows.items()})


def claim1_of(high: Trial, mine: Trial, budget: int, at: int = CLAIM1_AT,
              step: int = CLAIM1_STEP) -> tuple[Bounded, dict]:
    """One world's claim 1 by design (see :func:`design_claim1`): ``mine``'s design NMSE at
    sample ``at`` is the target; the figure is ``at`` / the first multiple of ``step`` samples
    of lawnmower-high's (``high``) design at or below it, both scored with ``high``'s final
    hyperparameters; not reached within ``budget`` samples: <= at / (budget + 1)."""
    scorer = DesignScorer(_world_of(high), *final_hyperparameters(high))
    target = scorer.score(*design_samples(mine), at)
    xy, depth = design_samples(high)
    reached = None
    for n in range(step, min(budget, len(depth)) + 1, step):
        if scorer.score(xy, depth, n, variance=False).nmse <= target.nmse:
            reached = n
            break
    value = Bounded.exact(at / reached) if reached else Bounded(-math.inf, at / (budget + 1))
    return value, {"target_nmse": target.nmse, "target_mean_var_ratio": target.mean_var_ratio,
                   "lawnmower_high_samples": reached}


def design_claim2(family: Family, planner: str = INFORMATIVE) -> Row:
    """Claim 2 by design alone: the exact-GP NMSE of ``planner``'s design over lawnmower-low's
    at lawnmower-low's sweep end (both with lawnmower-low's final hyperparameters); a world
    whose sweep did not end within the budget is unknown (Bounded(0, inf))."""

    def per_world(world: str) -> tuple[Bounded, dict]:
        low = _only(runs_of(family, world, LAWNMOWER_LOW))
        end = sweep_end_of([low])
        if end is None:
            return Bounded(0.0, math.inf), {"sweep_end_sample": None}
        scorer = DesignScorer(_world_of(low), *final_hyperparameters(low))
        base = scorer.score(*design_samples(low), end)
        mine = scorer.score(*design_samples(_only(runs_of(family, world, planner))), end)
        return Bounded.exact(mine.nmse / base.nmse), {
            "sweep_end_sample": end, f"{planner}_nmse": mine.nmse, "lawnmower_low_nmse": base.nmse,
            f"{planner}_mean_var_ratio": mine.mean_var_ratio,
            "lawnmower_low_mean_var_ratio": base.mean_var_ratio}

    rows = {world: per_world(world) for world in family}
    return Row(f"design_claim2_{planner}", f"claim 2 by design (exact GP, lawnmower-low's final "
               f"hyperparameters): {planner}'s design NMSE / lawnmower-low's at its sweep end",
               "≈ 0.5", {w: v for w, (v, _) in rows.items()}, {w: d for w, (_, d) in rows.items()})


def polyline_samples(points: np.ndarray, step: float, n: int) -> np.ndarray:
    """Up to ``n`` positions (k, 2) [m] every ``step`` [m] of travel along the polyline
    ``points`` (p, 2) from its first point (which is not itself a sample), the phase carried
    across corners: the kinematic platform's samples along straight legs."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    s = step * np.arange(1, n + 1)
    s = s[s <= arc[-1] * (1 + 1e-12)]
    return np.column_stack([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])])


def sweep_variants(low: Trial, factors=SPACING_FACTORS, margins=MARGINS_M,
                   headings=HEADINGS) -> dict[str, float]:
    """How simple sweeps compare with lawnmower-low's own design at its sweep end S.

    For each spacing (factor x lawnmower-low's), margin and heading, the boustrophedon of
    :class:`planning.lawnmower.LawnmowerPlanner` from the trial's start, sampled every
    kinematic step along straight legs (an all-water box, as the lakes are), cut at S samples
    (fewer if it ends first: a finished sweep's map no longer changes), is scored with
    lawnmower-low's final hyperparameters. Returns variant name "factor/margin/heading_deg"
    -> its design NMSE / lawnmower-low's own (its actual samples) at S; "own" -> that NMSE.
    """
    end = sweep_end_of([low])
    if end is None:
        raise SweepError(f"{low.folder}: the sweep did not end within the budget")
    cfg = load_config(low.folder / "config.toml")
    world = load_trial_world(cfg)
    scorer = DesignScorer(world, *final_hyperparameters(low))
    own = scorer.score(*design_samples(low), end, variance=False).nmse
    start = np.array([low.key("start")["x_m"], low.key("start")["y_m"]])
    step = kinematic_step(cfg, world)
    fence = Geofence(world.bathymetry, start)
    spacing = LawnmowerPlanner.preset("low", world.bathymetry.bounds, fence.contains, speed=step,
                                      margin=cfg.planning.lawnmower_margin_m).spacing
    truth = world.truth(0)
    out = {"own": own}
    for f in factors:
        for margin in margins:
            for heading in headings:
                sweep = LawnmowerPlanner(f * spacing, heading, bounds=world.bathymetry.bounds,
                                         mask=fence.contains, margin=margin)
                xy = polyline_samples(np.vstack([start, sweep.plan(None, start)]), step, end)
                depth = truth.depth_at(xy[:, 0], xy[:, 1])
                name = f"{f:g}/{margin:g}/{math.degrees(heading):.0f}"
                out[name] = scorer.score(xy, depth, len(xy), variance=False).nmse / own
    return out
