"""Run one trial into its folder: load the world, run Algorithm 2, write the outputs."""

from __future__ import annotations

import time
from pathlib import Path

from tqdm import tqdm

from asvsim.mission.config import TrialConfig
from asvsim.mission.loop import run_mission, sounder_noise_var, with_world_gp_defaults
from asvsim.mission.trial import Recorder, RunFolder, write_outputs
from asvsim.world.catalogue import World, load_world


def run_trial(cfg: TrialConfig, out_dir: str | Path, progress: bool = True, figures: bool = True, *,
              planner=None, platform=None, model=None) -> dict:
    """Run the trial ``cfg`` and write its folder ``out_dir`` (see asvsim.mission.trial); returns summary.json's dict.

    ``planner``, ``platform``, ``model``: collaborators passed on to
    :func:`~asvsim.mission.loop.run_mission` (None: the ones ``cfg`` names).

    The world is loaded (and the start checked) before any folder exists; the
    folder is assembled under a temporary sibling name and renamed into place
    only when every file is written, so a failed run leaves no folder that
    looks complete.
    """
    if not isinstance(cfg, TrialConfig):
        raise TypeError(f"cfg must be a TrialConfig, got {type(cfg).__name__}")
    world = load_trial_world(cfg)
    cfg = with_world_gp_defaults(cfg, world)
    world.check_start(cfg.start_xy if cfg.start_xy is not None else world.default_start)
    # The bar counts samples when they are the budget, else simulated seconds.
    by_samples = cfg.samples is not None
    total = cfg.samples if by_samples else cfg.duration_s
    with RunFolder(out_dir) as folder:
        recorder = Recorder(world, uncertainty_every=cfg.uncertainty_every, sounder_noise_var=sounder_noise_var(cfg))
        wall0 = time.perf_counter()
        with tqdm(total=total, disable=not progress, unit="sample" if by_samples else "sim s",
                  desc=f"trial {cfg.planner}/{cfg.platform}", leave=False) as bar:
            def advance(samples: int, sim_time: float) -> None:
                # Whole simulated seconds keep the bar's counter readable.
                bar.update((samples if by_samples else int(min(sim_time, total))) - bar.n)

            final = run_mission(cfg, world, recorder, progress=advance, planner=planner, platform=platform,
                                model=model)
        wall = time.perf_counter() - wall0
        summary = recorder.summary(cfg, final, wall_time_s=wall)
        write_outputs(folder.path, cfg, world, recorder, final, summary, figures=figures)
    return summary


def load_trial_world(cfg: TrialConfig) -> World:
    """The world of ``cfg`` with its evaluation-grid and dynamic-frame options."""
    return load_world(cfg.world, eval_max_nodes=cfg.eval_max_nodes,
                      dynamic_period_samples=cfg.dynamic_period_samples, site=cfg.site)
