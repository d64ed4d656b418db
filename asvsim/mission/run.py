"""Run one trial into its folder: load the world, run Algorithm 2, write the outputs."""

from __future__ import annotations

import logging
import time
from contextlib import ExitStack
from pathlib import Path

from tqdm import tqdm

from asvsim.core.io import json_safe
from asvsim.mission.config import TrialConfig
from asvsim.mission.feasibility import Checked, check_trial
from asvsim.mission.loop import run_mission, sounder_noise_var, with_world_gp_defaults
from asvsim.mission.record import RECORD_EVERY_S, boat_video, watched_platform
from asvsim.mission.view import live_viewer
from asvsim.mission.snapshots import MapSnapshots
from asvsim.mission.trial import Recorder, RunFolder, write_outputs
from asvsim.world.catalogue import World, load_world

log = logging.getLogger(__name__)


def run_trial(cfg: TrialConfig, out_dir: str | Path, progress: bool = True, figures: bool = True, *,
              replay: bool | None = None, record: str | Path | None = None,
              record_every_s: float = RECORD_EVERY_S, view: bool = False, planner=None, platform=None,
              model=None) -> dict:
    """Run the trial ``cfg`` and write its folder ``out_dir`` (see asvsim.mission.trial); returns summary.json's dict.

    ``replay``: store replay.npz, the map snapshots ``asvsim replay`` animates (None: as
    ``figures``; each snapshot costs a prediction over the grid, see asvsim.mission.snapshots).
    ``record``: a .mp4 / .gif file to render the boat in 3D into, a frame every
    ``record_every_s`` simulated seconds (MuJoCo platform only; asvsim.mission.record; the
    GL backend must be chosen before mujoco's first import, see asvsim.core.gl). Recording
    does not change any output of the trial. ``view``: watch it live in MuJoCo's viewer
    (asvsim.mission.view; needs a display), paced to real time.
    ``planner``, ``platform``, ``model``: collaborators passed on to
    :func:`~asvsim.mission.loop.run_mission` (None: the ones ``cfg`` names).

    The world is loaded and the trial checked (:func:`~asvsim.mission.feasibility.check_trial`:
    the start, the water, the planner's settings; its warnings are logged) before any folder
    exists; the
    folder is assembled under a temporary sibling name and renamed into place
    only when every file is written, so a failed run leaves no folder that
    looks complete.
    """
    if not isinstance(cfg, TrialConfig):
        raise TypeError(f"cfg must be a TrialConfig, got {type(cfg).__name__}")
    cfg, world, checked = prepare_trial(cfg, planner=planner is None)
    for warning in checked.warnings:
        log.warning("%s", warning)
    if cfg.start_xy is None and world.start_moved_from is not None:
        log.warning("world %r: its grid centre (%.1f, %.1f) m is land; the trial starts at the "
                    "nearest water node (%.1f, %.1f) m (recorded in summary.json)", world.name,
                    *world.start_moved_from, *world.default_start)
    with ExitStack() as stack:
        if record is not None or view:
            if platform is not None or (record is not None and view):
                raise ValueError("run_trial: record, view and a platform passed in exclude each other")
            observer = stack.enter_context(boat_video(record, world.bathymetry, record_every_s)
                                           if record is not None else live_viewer())
            platform = stack.enter_context(watched_platform(cfg, world, observer,
                                                            "--record" if record is not None else "view"))
        return _run_into(cfg, world, out_dir, progress, figures, replay,
                         checked.planner if planner is None else planner, platform, model)


def _run_into(cfg: TrialConfig, world: World, out_dir, progress: bool, figures: bool, replay: bool | None,
              planner, platform, model) -> dict:
    """run_trial's folder and mission (see there), with the world loaded and checked."""
    # The bar counts samples when they are the budget, else simulated seconds.
    by_samples = cfg.samples is not None
    total = cfg.samples if by_samples else cfg.duration_s
    with RunFolder(out_dir) as folder:
        snapshots = MapSnapshots.of_grid(world.eval_grid, cfg.capacity) if (
            figures if replay is None else replay) else None
        recorder = trial_recorder(cfg, world, snapshots)
        wall0 = time.perf_counter()
        with tqdm(total=total, disable=not progress, unit="sample" if by_samples else "sim s",
                  desc=f"trial {cfg.planner}/{cfg.platform}", leave=False) as bar:
            def advance(samples: int, sim_time: float) -> None:
                # Whole simulated seconds keep the bar's counter readable.
                bar.update((samples if by_samples else int(min(sim_time, total))) - bar.n)

            final = run_mission(cfg, world, recorder, progress=advance, planner=planner, platform=platform,
                                model=model)
        wall = time.perf_counter() - wall0
        summary = json_safe(recorder.summary(cfg, final, wall_time_s=wall))  # as summary.json holds it
        write_outputs(folder.path, cfg, world, recorder, final, summary, figures=figures)
    return summary


def prepare_trial(cfg: TrialConfig, world: World | None = None, *,
                  planner: bool = True) -> tuple[TrialConfig, World, Checked]:
    """What a trial runs on, checked before it starts: ``cfg`` with the world's own GP defaults,
    the world (loaded unless given) and :func:`~asvsim.mission.feasibility.check_trial`'s
    findings (``planner`` False: the caller brings its own planner). WorldError or
    ConfigError when the trial cannot work."""
    if world is None:
        world = load_trial_world(cfg)
    cfg = with_world_gp_defaults(cfg, world)
    return cfg, world, check_trial(cfg, world, planner=planner)


def load_trial_world(cfg: TrialConfig) -> World:
    """The world of ``cfg`` with its evaluation-grid and dynamic-frame options."""
    return load_world(cfg.world, eval_max_nodes=cfg.eval_max_nodes,
                      dynamic_period_samples=cfg.dynamic_period_samples, site=cfg.site)


def trial_recorder(cfg: TrialConfig, world: World, snapshots: MapSnapshots | None = None) -> Recorder:
    """The Recorder a trial of ``cfg`` on ``world`` scores with (its uncertainty cadence and the
    sounder's own noise, which the nugget leaves out); ``snapshots`` for the replay."""
    return Recorder(world, uncertainty_every=cfg.uncertainty_every, snapshots=snapshots,
                    sounder_noise_var=sounder_noise_var(cfg))
