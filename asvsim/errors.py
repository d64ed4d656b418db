"""Every exception a user of asvsim may catch; this module imports nothing.

All derive from :class:`AsvsimError`, so ``except asvsim.AsvsimError`` catches any of
them, and each keeps the builtin base it always had (``ValueError`` for bad input,
``RuntimeError`` for a run that cannot go on), so existing handlers keep working.
"""


class AsvsimError(Exception):
    """Base class of asvsim's own errors."""


class ConfigError(AsvsimError, ValueError):
    """A configuration value or key is wrong; the message names the dotted key."""


class WorldError(AsvsimError, ValueError):
    """A world specification or bathymetry file is wrong; the message names it."""


class ModelError(AsvsimError, ValueError):
    """A boat model file is missing, malformed or incomplete; the message names the file and item."""


class OutputError(AsvsimError, OSError):
    """An output folder or file cannot be made where asked (``--out`` is a file, unwritable,
    ...); the message names the path and why."""


class SimulationDiverged(AsvsimError, RuntimeError):
    """The simulation left the physical range (NaN/Inf state, capsize, pitch-pole, MuJoCo's own
    bad-qpos/qvel/qacc flags); the message says when [s, simulated] and what."""


class SweepError(AsvsimError, RuntimeError):
    """A sweep cannot proceed (e.g. its folder holds trials of a different configuration)."""


class ExecutorError(AsvsimError, RuntimeError):
    """An executor cannot be set up (e.g. the dask scheduler is unreachable)."""


class RunFolderError(AsvsimError, ValueError):
    """A run folder lacks a file a command needs or holds a malformed one; the message names the file."""


class RenderError(AsvsimError, RuntimeError):
    """Offscreen rendering or video writing cannot work here; the message names what to install or set."""
