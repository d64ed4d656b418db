"""asvsim: a MuJoCo testbed for an underactuated twin-thruster ASV mapping lake bathymetry.

The public Python API (imported on first use, so ``import asvsim`` stays fast)::

    import asvsim
    cfg = asvsim.TrialConfig(platform="kinematic", samples=500)
    summary = asvsim.run_trial(cfg, "runs/x")          # the run folder's summary.json, as a dict

``TrialConfig`` (the trial's configuration), ``run_trial(cfg, out_dir)``,
``load_config(path)`` (a TrialConfig from TOML), ``load_world(spec)`` (a World by name or
file), ``SweepConfig`` and ``run_sweep`` (many trials), and every error a caller may catch
(``AsvsimError`` and its subclasses ``ConfigError``, ``WorldError``, ...).

Frames and units (everywhere in the package):
- SI units; angles in radians inside the code, degrees only at the edges (configs, CLI, plots).
- World frame ENU: x east, y north, z up (MuJoCo's z-up). Yaw 0 faces east, positive counter-clockwise.
- Body frame FLU: x forward, y left, z up (ROS REP-103).
- Depth positive down, metres; NaN marks land / no data.
"""

import os as _os

# The mission's linear algebra works on ~100 x 100 matrices, where BLAS threads
# only add contention (about 8x slower on a loaded 2-core machine, and sweeps
# already run one trial per core). Set before numpy is first imported through
# this package; a value the user exported wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")
del _os, _var

from asvsim._version import __version__  # noqa: E402
from asvsim.errors import (AsvsimError, ConfigError, ExecutorError, ModelError,  # noqa: E402
                           SimulationDiverged, SweepError, WorldError)

#: Public name -> "module:attribute", imported on first access (PEP 562).
_LAZY = {
    "TrialConfig": "asvsim.mission.config:TrialConfig",
    "run_trial": "asvsim.mission.run:run_trial",
    "load_config": "asvsim.mission.config:load_config",
    "load_world": "asvsim.world.catalogue:load_world",
    "SweepConfig": "asvsim.experiments.config:SweepConfig",
    "run_sweep": "asvsim.experiments.sweep:run_sweep",
}

__all__ = ["__version__", "AsvsimError", "ConfigError", "ExecutorError", "ModelError",
           "SimulationDiverged", "SweepError", "WorldError", *_LAZY]


def __getattr__(name: str):
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'asvsim' has no attribute {name!r}")
    import importlib

    module, attr = target.split(":")
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value  # later accesses skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
