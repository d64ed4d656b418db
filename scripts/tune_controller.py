"""Tune a controller's gains over seeded scenarios and write them as a trial config TOML.

    python scripts/tune_controller.py --guidance los --evals 20 --out gains.toml
    asvsim trial --config gains.toml                 # the tuned gains in a trial
    python scripts/tune_controller.py --start gains.toml --evals 40 --train 4 --held-out 3 --seed 7

The logic (scenarios, cost, search) lives in ``asvsim.platforms.tuning``; docs/control.md defines
the cost. Prints the training and held-out costs before and after; if the held-out cost
does not improve, the start gains are written (and the output says so). ``--out`` holds the
gains under ``[mujoco.controller]`` (``asvsim.platforms.tuning.trial_gains_toml``), a file
``asvsim trial --config`` accepts as it is; ``--start`` reads the gains of such a file (any
trial config: its other keys are ignored here).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from asvsim.core.config import load_toml
from asvsim.control.config import ControllerConfig
from asvsim.mission.config import TrialConfig
from asvsim.platforms.control_eval import lawnmower_course
from asvsim.core.io import atomic_write_text
from asvsim.platforms.tuning import Tuner, draw_scenarios, physical_loop_factory, trial_gains_toml


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--start", help="trial config TOML whose [mujoco.controller] gains to start from "
                                    "(an earlier --out; default: the built-in gains)")
    ap.add_argument("--guidance", choices=["pursuit", "los", "nmpc"], help="override the start's guidance")
    ap.add_argument("--out", default="gains.toml",
                    help="where to write the tuned gains: a trial config TOML ([mujoco.controller])")
    ap.add_argument("--seed", type=int, default=0, help="seed of the scenario draws")
    ap.add_argument("--train", type=int, default=3, help="training scenarios")
    ap.add_argument("--held-out", type=int, default=3, help="held-out scenarios")
    ap.add_argument("--evals", type=int, default=30, help="cost evaluations (each runs every training scenario)")
    ap.add_argument("--length", type=float, default=80.0, help="lawnmower leg length [m]")
    ap.add_argument("--rows", type=int, default=3, help="lawnmower legs")
    ap.add_argument("--max-time", type=float, default=300.0, help="simulated seconds allowed per run")
    ap.add_argument("--model", default="asv", help="boat model (asv, otter or an MJCF path)")
    args = ap.parse_args(argv)

    config = load_toml(TrialConfig, args.start).mujoco.controller if args.start else ControllerConfig()
    if args.guidance:
        config = dataclasses.replace(config, guidance=args.guidance)
    tuner = Tuner(physical_loop_factory(args.model), lawnmower_course(args.length, 20.0, args.rows),
                  args.max_time)
    result = tuner.tune(config, draw_scenarios(args.seed, args.train, "train"),
                        draw_scenarios(args.seed, args.held_out, "held_out"), args.evals)
    verdict = (f"held-out cost did not improve (best training candidate: {result.candidate_held_out:.4f}); "
               "kept the start gains" if result.fell_back else "held-out cost improved: the tuned gains are written")
    header = (f"# tuned by scripts/tune_controller.py: guidance {config.guidance}, seed {args.seed}, "
              f"{args.evals} evaluations\n# training cost {result.train_before:.4f} -> {result.train_after:.4f}; "
              f"held-out {result.held_out_before:.4f} -> {result.held_out_after:.4f}\n# {verdict}\n")
    atomic_write_text(args.out, trial_gains_toml(result.config, header))
    print(f"training cost: {result.train_before:.4f} -> {result.train_after:.4f}")
    print(f"held-out cost: {result.held_out_before:.4f} -> {result.held_out_after:.4f}")
    print(verdict)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
