"""asvsim: a MuJoCo testbed for an underactuated twin-thruster ASV mapping lake bathymetry.

Frames and units (everywhere in the package):
- SI units; angles in radians inside the code, degrees only at the edges (configs, CLI, plots).
- World frame ENU: x east, y north, z up (MuJoCo's z-up). Yaw 0 faces east, positive counter-clockwise.
- Body frame FLU: x forward, y left, z up (ROS REP-103).
- Depth positive down, metres; NaN marks land / no data.
"""

__version__ = "0.1.0"
