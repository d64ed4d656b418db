"""asvsim: a MuJoCo testbed for an underactuated twin-thruster ASV mapping lake bathymetry.

Frames and units (everywhere in the package):
- SI units; angles in radians inside the code, degrees only at the edges (configs, CLI, plots).
- World frame ENU: x east, y north, z up (MuJoCo's z-up). Yaw 0 faces east, positive counter-clockwise.
- Body frame FLU: x forward, y left, z up (ROS REP-103).
- Depth positive down, metres; NaN marks land / no data.
"""

__version__ = "0.1.0"

import os as _os

# The mission's linear algebra works on ~100 x 100 matrices, where BLAS threads
# only add contention (about 8x slower on a loaded 2-core machine, and sweeps
# already run one trial per core). Set before numpy is first imported through
# this package; a value the user exported wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")
del _os, _var
