"""A trial's configuration: TrialConfig and the tables it holds (GP, planning, kinematic platform).

Every field has a documented default; TOML tables of the same names load through
:func:`asvsim.core.config.load_toml`, and a config built in Python is checked the same way.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import field

from asvsim.core.config import bounds, config_class, dotted_key, load_toml
from asvsim.errors import ConfigError
from asvsim.platforms.config import MujocoConfig
from asvsim.world.config import SiteConfig

PLANNER_NAMES = ("informative", "informative-path", "lawnmower-high", "lawnmower-low", "random")
#: Candidate layouts of the informative planners (planning.grid: the paper's cell centres, or
#: nodes that reach the shore to within the lawnmower's margin).
LAYOUT_NAMES = ("centres", "edge")
PLATFORM_NAMES = ("kinematic", "mujoco")


@config_class
class GPConfig:
    """Initial SOGP hyperparameters: the paper's lake trial.

    signal_var sf2 [m^2] = e^4, noise_var sn2 [m^2] = e^-2, and the lengthscale
    e^-8 degrees, converted to metres at the world's datum (east: along a
    parallel, north: along a meridian; 31 m and 37 m at the paper's site).
    ``lengthscales_m`` (east, north) replaces the conversion when given.
    novelty_tol: a ping joins the BV set when its novelty exceeds this fraction
    of sf2. refit_method: the LOO-CV optimiser ("lbfgs" or the paper's
    "gradient_ascent"). min_refit_bv: no re-estimation on a BV set smaller than
    this (LOO-CV on a handful of points is noise); rho then keeps growing until
    it is allowed.

    Re-estimation box (see :func:`refit_bounds`), with v the variance [m^2] of
    the depths sampled so far, floored at ``refit_min_var`` [m^2]:
    sf2 in ``refit_signal_var_factors`` x v; each lengthscale between
    ``refit_min_lengthscale_m`` [m] and the world's larger side; sn2 between
    ``refit_min_noise_var`` [m^2] (and at least ``refit_min_noise_ratio`` x v) and v.

    The prior (docs/learning.md, "The prior"): the constant mean starts at the first
    sounding's depth and is itself uncertain, with variance ``mean_var_factor`` x sf2
    (learning's ``mean_var``, R&W 2.7), so the map's level is learned from the soundings
    at once instead of waiting for the first re-estimation; an accepted re-estimation
    re-centres it on the soundings' mean. history: pings kept (the most recent) and
    replayed into the model after an accepted re-estimation, so it keeps what it learned.
    Calibration (ours, beyond Algorithm 2, which re-estimates only on rho): before each
    sounding is absorbed, its standardised innovation z^2 = (y - mean)^2 / (var + sn2) is
    computed from the model; when the mean z^2 over the last ``calibration_window`` samples
    (0: off) leaves ``calibration_band`` (1 for a calibrated model), a re-estimation is due
    too. It reads only the soundings, never the truth, and the window restarts after every
    attempt. On an over-sampled lake rho rarely reaches rho0 (few pings replace a BV) and
    the initial hyperparameters would otherwise be kept for the whole trial.
    A world may supply its own initial signal_var, noise_var and lengthscales (the ocean:
    the paper's e^2, e^-2, e^1 px); they replace these defaults unless set here.
    """

    signal_var: float = field(default=math.exp(4.0), metadata=bounds(gt=0))
    noise_var: float = field(default=math.exp(-2.0), metadata=bounds(gt=0))
    lengthscale_deg: float = field(default=math.exp(-8.0), metadata=bounds(gt=0, lt=1))
    lengthscales_m: tuple[float, float] | None = field(default=None, metadata=bounds(gt=0))
    novelty_tol: float = field(default=1e-6, metadata=bounds(ge=0, lt=1))
    refit_method: str = field(default="lbfgs", metadata=bounds(choices=("lbfgs", "gradient_ascent")))
    min_refit_bv: int = field(default=10, metadata=bounds(ge=2))
    refit_signal_var_factors: tuple[float, float] = field(default=(0.1, 4.0), metadata=bounds(gt=0))
    refit_min_var: float = field(default=1.0, metadata=bounds(gt=0))
    refit_min_lengthscale_m: float = field(default=5.0, metadata=bounds(gt=0))
    refit_min_noise_var: float = field(default=1e-4, metadata=bounds(gt=0))
    refit_min_noise_ratio: float = field(default=1e-4, metadata=bounds(gt=0, lt=1))
    mean_var_factor: float = field(default=0.25, metadata=bounds(ge=0, le=3))
    history: int = field(default=2000, metadata=bounds(ge=0))
    calibration_window: int = field(default=50, metadata=bounds(ge=0))
    calibration_band: tuple[float, float] = field(default=(0.25, 4.0), metadata=bounds(gt=0))

    def __post_init__(self) -> None:
        if not self.calibration_band[0] < 1.0 < self.calibration_band[1]:
            raise ConfigError(f"{dotted_key(self, 'calibration_band')}: need low < 1 < high, "
                              f"got {self.calibration_band}")
        low, high = self.refit_signal_var_factors
        if low >= high:
            raise ConfigError(f"{dotted_key(self, 'refit_signal_var_factors')}: need low < high, "
                              f"got {self.refit_signal_var_factors}")
        if self.refit_min_noise_var >= self.refit_min_var:
            raise ConfigError(f"{dotted_key(self, 'refit_min_noise_var')} ({self.refit_min_noise_var:g}) "
                              f"must be below {dotted_key(self, 'refit_min_var')} ({self.refit_min_var:g})")


@config_class
class PlanningConfig:
    """Planner options.

    n_waypoints: sampling locations per plan (informative, random);
    grid_shape: (ny, nx) candidate grid of the informative planners (the paper's 12 x 12);
    informative_layout / path_layout: the candidates of "informative" (default the paper's
    cell centres) and of "informative-path" (default "edge": nodes reaching the shore and
    the world's edge to within lawnmower_margin_m, see docs/planning.md);
    path_legs: legs per route of "informative-path"; path_max_leg: its longest leg between
    two candidates, in candidate spacings (its pings are spaced as the platform pings:
    speed_mps / ping_hz on the boat, the step on the kinematic platform); path_objective:
    what a route's pings are worth, "variance" (posterior variance removed over the
    candidates) or "information" (their joint mutual information with the field);
    replan_charge: how long the boat parks per re-plan (MuJoCo platform), charged
    as simulated time. "fixed" (default) charges ``replan_fixed_s`` per re-plan,
    which keeps the run independent of the machine (same seed and config,
    identical files); "wall" charges the measured wall time of re-estimation plus
    planning, which is realistic for this computer but not reproducible.
    lawnmower_margin_m: the lawnmower's lines stop this far [m] short of the
    shore (or the world's edge) at both ends. The boat overshoots its turns by
    a metre or two and its sounder, which reports the shallowest return in its
    cone, then echoes off the edge: pings several metres too shallow.
    """

    n_waypoints: int = field(default=10, metadata=bounds(ge=1))
    grid_shape: tuple[int, int] = field(default=(12, 12), metadata=bounds(ge=1))
    replan_charge: str = field(default="fixed", metadata=bounds(choices=("wall", "fixed")))
    replan_fixed_s: float = field(default=1.0, metadata=bounds(ge=0))
    lawnmower_margin_m: float = field(default=5.0, metadata=bounds(ge=0))
    informative_layout: str = field(default="centres", metadata=bounds(choices=LAYOUT_NAMES))
    path_layout: str = field(default="edge", metadata=bounds(choices=LAYOUT_NAMES))
    path_legs: int = field(default=8, metadata=bounds(ge=1))
    path_max_leg: float = field(default=2.0, metadata=bounds(gt=0))
    path_objective: str = field(default="variance", metadata=bounds(choices=("variance", "information")))


@config_class
class KinematicConfig:
    """The ideal platform: one ping per ``step_m`` [m]; None = one cell of the world's grid.

    ``start_jitter_m`` [m]: the start moved by a seeded offset of at most this much per axis
    (asvsim.mission.start; 0: exactly the start asked for), so that seeds give planners that
    draw no random numbers independent realisations of the chaotic loop. At most 1 m: it is
    meant to be immaterial to the survey.
    """

    step_m: float | None = field(default=None, metadata=bounds(gt=0))
    start_jitter_m: float = field(default=0.0, metadata=bounds(ge=0, le=1.0))


#: Samples between two nlpd / coverage95 scorings (each O(N m^2)), unless a trial sets its own.
UNCERTAINTY_EVERY = 20
#: Simulated seconds a trial runs when neither samples nor duration_s is given (the paper's lake trial).
DEFAULT_DURATION_S = 1200.0


def _default(cls: type, name: str):
    """The declared default of field ``name`` of the dataclass ``cls``."""
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    return f.default_factory() if f.default is dataclasses.MISSING else f.default


@config_class(root=True)
class TrialConfig:
    """One closed-loop trial. Defaults: the paper's lake trial on the MuJoCo boat, 1200 s.

    world: see asvsim.world.catalogue; planner: one of PLANNER_NAMES; platform: one of
    PLATFORM_NAMES; samples: stop after this many SOGP updates (None: no limit);
    duration_s: stop after this much simulated time (0: no limit). The budget means the
    same in Python, TOML and on the command line: with duration_s not given, a trial
    with ``samples`` has no time limit and one without runs DEFAULT_DURATION_S (the
    resolved value is what the instance, and config.toml, hold). seed: the one
    integer every random stream derives from; rho0: re-estimation threshold on
    rho = BV replacements / capacity; capacity: BV set size m; speed_mps,
    ping_hz: cruise speed and sounder rate; start_xy: start [m, ENU] (None: the
    world's default: mid-lake, or the ocean's shore point); eval_max_nodes: evaluation grid
    size limit (the default covers every node of the lakes' grids, a stride-3 grid of the
    ocean's); uncertainty_every: nlpd and coverage95 are scored every this many samples
    (and at the end; O(N m^2) each);
    dynamic_period_samples: samples per frame of a dynamic world; site: how the user's own
    lake files are read (datum, CRS, vertical sign, cell, CSV columns, boundary: see
    asvsim.world.config.SiteConfig).
    """

    world: str = "lake"
    planner: str = field(default="informative", metadata=bounds(choices=PLANNER_NAMES))
    platform: str = field(default="mujoco", metadata=bounds(choices=PLATFORM_NAMES))
    samples: int | None = field(default=None, metadata=bounds(ge=1))
    duration_s: float | None = field(default=None, metadata=bounds(ge=0))
    seed: int = field(default=0, metadata=bounds(ge=0))
    rho0: float = field(default=0.6, metadata=bounds(gt=0, le=1))
    capacity: int = field(default=100, metadata=bounds(ge=2))
    speed_mps: float = field(default=1.5, metadata=bounds(gt=0))
    ping_hz: float = field(default=1.0, metadata=bounds(gt=0))
    start_xy: tuple[float, float] | None = None
    eval_max_nodes: int = field(default=16384, metadata=bounds(ge=4))
    uncertainty_every: int = field(default=UNCERTAINTY_EVERY, metadata=bounds(ge=1))
    dynamic_period_samples: int = field(default=200, metadata=bounds(ge=1))
    gp: GPConfig = field(default_factory=GPConfig)
    planning: PlanningConfig = field(default_factory=PlanningConfig)
    kinematic: KinematicConfig = field(default_factory=KinematicConfig)
    mujoco: MujocoConfig = field(default_factory=MujocoConfig)
    site: SiteConfig = field(default_factory=SiteConfig)

    def __post_init__(self) -> None:
        if self.duration_s is None:  # the budget's default depends on whether samples is given
            object.__setattr__(self, "duration_s", 0.0 if self.samples is not None else DEFAULT_DURATION_S)
        if self.samples is None and self.duration_s == 0:
            raise ConfigError("samples / duration_s: give a sample count or a duration > 0 (the trial must end)")
        self._check_set_at_top_level()

    def _check_set_at_top_level(self) -> None:
        """Refuse nested keys that the trial's top-level keys set (one source per figure).

        The MuJoCo platform replaces the controller's speed with ``speed_mps``, the
        sounder's rate with ``ping_hz`` and the vessel's initial position with the start.
        A nested value left at its default is simply replaced; any other value that
        differs from the top-level one would be silently dropped, so it is an error.
        """
        loop, controller = self.mujoco.loop, self.mujoco.controller
        nested = (
            ("mujoco.controller.speed", controller.speed, _default(type(controller), "speed"),
             "speed_mps", self.speed_mps),
            ("mujoco.loop.sensors.sounder.rate_hz", loop.sensors.sounder.rate_hz,
             _default(type(loop.sensors.sounder), "rate_hz"), "ping_hz", self.ping_hz),
            ("mujoco.loop.vessel.initial_xy", tuple(loop.vessel.initial_xy),
             _default(type(loop.vessel), "initial_xy"), "start_xy",
             None if self.start_xy is None else tuple(self.start_xy)),
        )
        for key, value, default, top, top_value in nested:
            if value != default and value != top_value:
                raise ConfigError(f"{key}: {value!r} would be overwritten; the trial's top-level key "
                                  f"{top} sets it (give {top} instead)")


def load_config(path) -> TrialConfig:
    """The TrialConfig of the TOML file ``path`` (a run folder's config.toml loads back equal)."""
    return load_toml(TrialConfig, path)
