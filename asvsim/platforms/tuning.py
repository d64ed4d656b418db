"""Controller gain tuning over seeded scenarios (varied current and wind) with scipy.

The cost of one run (documented in docs/control.md) is

    J = w_xte * xte_mean [m] + w_speed * speed_dev_mean [m/s] + w_effort * effort
        + w_time * (time_ratio - 1) + w_missed * missed

with the figures of ``asvsim.platforms.control_eval.track_figures`` (mean cross-track error over the
whole run, mean |ground speed - command| on the straight parts, mean squared command, run
time over the nominal course time, and waypoints not reached in the time allowed). The
time term makes slow turning and orbiting a waypoint cost smoothly, before the cliff of a
missed waypoint. A configuration's cost is the mean over its
scenarios. Gains are searched by bounded Nelder-Mead in normalised log coordinates
(each gain between its bounds, z in [0, 1] -> lo * (hi/lo)^z), starting from the given
configuration, with every gain rounded to ``SIGNIFICANT`` significant digits (so the file
written holds the values that were evaluated). The best configuration evaluated is kept
only if it also lowers the held-out cost; otherwise the start configuration is returned
(``TuningResult.fell_back``), so tuning never hands back gains that generalise worse.
Same scenarios and budget: the same result (the loop is seeded).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize
from tqdm import tqdm

from asvsim.control.config import ControllerConfig, ModelConfig
from asvsim.control.waypoint import WaypointController
from asvsim.core.config import bounds, dumps_toml, to_mapping
from asvsim.core.rng import stream
from asvsim.platforms.control_eval import fly, track_figures
from asvsim.platforms.controller_model import controller_model as boat_model


@dataclass(frozen=True)
class TuningCost:
    """Weights of the run cost J (module doc) and the straight-leg settling distance [m]."""

    w_xte: float = field(default=1.0, metadata=bounds(ge=0))
    w_speed: float = field(default=2.0, metadata=bounds(ge=0))
    w_effort: float = field(default=0.2, metadata=bounds(ge=0))
    w_time: float = field(default=2.0, metadata=bounds(ge=0))
    w_missed: float = field(default=10.0, metadata=bounds(ge=0))
    settle_m: float = field(default=15.0, metadata=bounds(ge=0))

    def of(self, figures: dict) -> float:
        """J of one run's figures; a run without straight samples counts its speed error as 1 m/s."""
        dev = figures["speed_dev_mean"]
        xte = figures["xte_mean"]
        return (self.w_xte * (xte if math.isfinite(xte) else 10.0)
                + self.w_speed * (dev if math.isfinite(dev) else 1.0)
                + self.w_effort * figures["effort"] + self.w_time * (figures["time_ratio"] - 1.0)
                + self.w_missed * figures["missed"])


@dataclass(frozen=True)
class Scenario:
    """One seeded tuning run: uniform current [m/s] and mean wind [m/s] with gusts of
    standard deviation gust_std [m/s], each flowing *toward* its direction (ENU degrees,
    0 = east, counter-clockwise), as in ``asvsim.physics.environment``."""

    seed: int
    current_speed: float
    current_toward_deg: float
    wind_speed: float
    wind_toward_deg: float
    gust_std: float


#: The closed-loop benchmark's weather (scripts/bench_closed_loop.py; Helm-v0's LOS check).
BENCHMARK_SCENARIO = Scenario(seed=3, current_speed=0.3, current_toward_deg=90.0, wind_speed=5.0,
                              wind_toward_deg=45.0, gust_std=1.0)


#: The seven closed-loop courses of issue 16's acceptance rule (``bench.py closed-loop --courses``): the
#: benchmark's current and gusty wind, the current and the wind turned course by course, seeds 10-16.
COURSE_SCENARIOS = tuple(
    Scenario(seed=10 + k, current_speed=0.3, current_toward_deg=current, wind_speed=5.0, wind_toward_deg=wind,
             gust_std=1.0)
    for k, (current, wind) in enumerate(zip((90.0, 90.0, 0.0, 0.0, 90.0, 0.0, 0.0),
                                            (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 45.0), strict=True)))


def draw_scenarios(seed: int, count: int, name: str, current_max: float = 0.4,
                   wind_range: tuple[float, float] = (2.0, 7.0)) -> list[Scenario]:
    """``count`` scenarios from the random stream ``tuning.<name>`` of ``seed`` (train and
    held-out sets use different names, so they never share a draw)."""
    if count < 1:
        raise ValueError(f"scenario count must be >= 1, got {count}")
    rng = stream(seed, f"tuning.{name}")
    out = []
    for _ in range(count):
        out.append(Scenario(seed=int(rng.integers(0, 2 ** 31 - 1)),
                            current_speed=float(rng.uniform(0.0, current_max)),
                            current_toward_deg=float(rng.uniform(0.0, 360.0)),
                            wind_speed=float(rng.uniform(*wind_range)),
                            wind_toward_deg=float(rng.uniform(0.0, 360.0)),
                            gust_std=float(rng.uniform(0.5, 1.5))))
    return out


def physical_loop_factory(model: str = "asv", timestep: float = 0.01, controller_model=None) -> Callable:
    """make_loop(scenario) -> (PhysicalLoop, ManeuveringModel) for the boat ``model``; the
    controllers' model is ``controller_model`` (a ``ModelConfig``), default the boat's default
    (``asvsim.platforms.controller_model``: the shipped identified model of asv and otter)."""
    from asvsim.physics.config import CurrentConfig, VesselConfig, WindConfig
    from asvsim.platforms.config import PhysicalLoopConfig
    from asvsim.platforms.loop import PhysicalLoop

    def make_loop(scenario: Scenario):
        vessel = VesselConfig(model=model, timestep=timestep,
                              wind=WindConfig(mean_speed=scenario.wind_speed, toward_deg=scenario.wind_toward_deg,
                                              gust_std=scenario.gust_std),
                              current=CurrentConfig(speed=scenario.current_speed,
                                                    toward_deg=scenario.current_toward_deg))
        loop = PhysicalLoop(PhysicalLoopConfig(vessel=vessel), seed=scenario.seed)
        return loop, boat_model(ModelConfig() if controller_model is None else controller_model, model,
                                loop.sim.params)

    return make_loop


#: Significant digits of a tuned gain (the log-scale search gives values like 2.5999999999999996).
SIGNIFICANT = 3

#: Tunable gains per guidance: (dotted key, lower bound, upper bound), searched in log scale.
#: omega_n's lower bound keeps the heading PID's Kd >= 0 (``asvsim.control.autopilot.pid_gains``) for
#: the shipped boats at the default zeta and ki_ratio.
TUNABLE: dict[str, tuple[tuple[str, float, float], ...]] = {
    "pursuit": (("heading.omega_n", 0.6, 3.0), ("heading.reference_omega", 0.3, 3.0),
                ("heading.rate_limit_deg_s", 5.0, 40.0), ("speed_loop.bandwidth", 0.2, 4.0)),
    "los": (("heading.omega_n", 0.6, 3.0), ("heading.reference_omega", 0.3, 3.0),
            ("heading.rate_limit_deg_s", 5.0, 40.0), ("speed_loop.bandwidth", 0.2, 4.0),
            ("los.lookahead", 3.0, 30.0), ("los.integral_gain", 0.01, 2.0)),
    "nmpc": (("nmpc.weight_speed", 0.1, 20.0), ("nmpc.weight_yaw_rate", 0.01, 10.0),
             ("nmpc.weight_thrust_rate", 0.01, 10.0)),
}


def get_gain(config: ControllerConfig, key: str) -> float:
    section, name = key.split(".")
    return float(getattr(getattr(config, section), name))


def with_gains(config: ControllerConfig, gains: dict[str, float]) -> ControllerConfig:
    """A copy of ``config`` with the dotted-key gains replaced (validated like any config)."""
    sections: dict[str, dict] = {}
    for key, value in gains.items():
        section, name = key.split(".")
        sections.setdefault(section, {})[name] = float(value)
    return dataclasses.replace(config, **{s: dataclasses.replace(getattr(config, s), **v)
                                          for s, v in sections.items()})



def trial_gains_toml(config: ControllerConfig, header: str = "") -> str:
    """``config`` as a trial configuration that sets these gains and nothing else: the gains
    nested under ``[mujoco.controller]``, where asvsim.mission.config.TrialConfig takes them,
    after ``header`` (comment lines). ``asvsim trial --config`` accepts the file as it is."""
    return header + dumps_toml({"mujoco": {"controller": to_mapping(config)}})

@dataclass(frozen=True)
class TuningResult:
    """Tuned config, costs before/after on both sets, and every evaluated training cost.

    candidate: the best training configuration; config: the candidate if its held-out cost
    is lower than the start's, else the start (fell_back True). *_after are the costs of
    config; candidate_held_out the candidate's held-out cost either way.
    """

    config: ControllerConfig
    candidate: ControllerConfig
    fell_back: bool
    train_before: float
    train_after: float
    held_out_before: float
    held_out_after: float
    candidate_held_out: float
    evaluations: tuple[float, ...]


class Tuner:
    """Evaluates and tunes a ControllerConfig over scenarios.

    make_loop(scenario) -> (loop, model): a fresh seeded loop with the PhysicalLoop
    interface and the boat's ManeuveringModel. course: (n, 2) waypoints relative to the
    boat's start [m]; max_time [s] per run.
    """

    def __init__(self, make_loop: Callable, course: np.ndarray, max_time: float,
                 cost: TuningCost = TuningCost(), progress: bool = True) -> None:
        self.make_loop = make_loop
        self.course = np.asarray(course, dtype=float)
        self.max_time = float(max_time)
        self.cost = cost
        self.progress = progress

    def run_cost(self, config: ControllerConfig, scenario: Scenario) -> float:
        loop, model = self.make_loop(scenario)
        controller = WaypointController(config, model)
        start = np.asarray(loop.truth.position[:2], dtype=float)
        trace = fly(loop, controller, self.course + start, self.max_time)
        figures = track_figures(trace, config.speed, config.hit_radius, self.cost.settle_m)
        return self.cost.of(figures)

    def mean_cost(self, config: ControllerConfig, scenarios: Sequence[Scenario]) -> float:
        return float(np.mean([self.run_cost(config, s) for s in scenarios]))

    def tune(self, config: ControllerConfig, train: Sequence[Scenario], held_out: Sequence[Scenario],
             max_evals: int) -> TuningResult:
        """Tune the gains of ``config.guidance`` on ``train`` with at most ``max_evals`` cost evaluations."""
        if max_evals < 1:
            raise ValueError(f"max_evals must be >= 1, got {max_evals}")
        keys = TUNABLE[config.guidance]
        lo = np.array([k[1] for k in keys])
        hi = np.array([k[2] for k in keys])
        start = np.array([min(max(get_gain(config, k[0]), a), b) for k, a, b in zip(keys, lo, hi)])

        def config_at(z: np.ndarray) -> ControllerConfig:
            values = lo * (hi / lo) ** np.clip(z, 0.0, 1.0)
            return with_gains(config, {k[0]: float(f"{v:.{SIGNIFICANT}g}") for k, v in zip(keys, values)})

        z0 = np.log(start / lo) / np.log(hi / lo)
        evaluations: list[float] = []
        best = {"cost": math.inf, "z": z0}
        bar = tqdm(total=max_evals, desc=f"tuning {config.guidance}", disable=not self.progress)

        def objective(z: np.ndarray) -> float:
            if len(evaluations) >= max_evals:
                return best["cost"] + 1.0  # budget spent: refuse further steps without running
            value = self.mean_cost(config_at(z), train)
            evaluations.append(value)
            if value < best["cost"]:
                best.update(cost=value, z=np.array(z))
            bar.update(1)
            bar.set_postfix(best=f"{best['cost']:.3f}")
            return value

        # Simplex of the start and one step of 0.15 (in normalised log units) along each gain.
        simplex = np.vstack([z0] + [z0 + 0.15 * np.where(np.arange(len(z0)) == i, 1.0, 0.0)
                                    * (1.0 if z0[i] < 0.85 else -1.0) for i in range(len(z0))])
        minimize(objective, z0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * len(z0),
                 options={"maxfev": max_evals, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-4})
        bar.close()
        candidate = config_at(best["z"])
        held_before = self.mean_cost(config, held_out)
        held_candidate = self.mean_cost(candidate, held_out)
        fell_back = not held_candidate < held_before
        return TuningResult(config=config if fell_back else candidate, candidate=candidate, fell_back=fell_back,
                            train_before=evaluations[0], train_after=evaluations[0] if fell_back else best["cost"],
                            held_out_before=held_before,
                            held_out_after=held_before if fell_back else held_candidate,
                            candidate_held_out=held_candidate, evaluations=tuple(evaluations))
