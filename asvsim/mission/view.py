"""``asvsim view``: MuJoCo's interactive viewer on a live trial, when a display exists.

The viewer (mujoco.viewer.launch_passive) shows the simulation's own model and data; the
trial is paced to at most ``speed`` x real time so it can be watched. Closing the window
ends the watching, not the trial.
"""

from __future__ import annotations

import os
import time
from contextlib import contextmanager

from asvsim.errors import RenderError

VIEW_SPEED = 1.0


def has_display(environ=os.environ) -> bool:
    """Whether an X11 or Wayland display is there to open a window on."""
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


class LiveViewer:
    """A MujocoPlatform observer that syncs MuJoCo's passive viewer and paces the simulation."""

    def __init__(self, speed: float = VIEW_SPEED):
        if not speed > 0:
            raise RenderError(f"--speed: must be > 0, got {speed}")
        self.speed = float(speed)
        self.handle = None
        self._t0 = None

    def __call__(self, sim) -> None:
        if self.handle is None:
            import mujoco.viewer

            self.handle = mujoco.viewer.launch_passive(sim.model, sim.data)
            self._t0 = time.monotonic() - sim.time / self.speed
        if not self.handle.is_running():
            return
        self.handle.sync()
        ahead = sim.time / self.speed - (time.monotonic() - self._t0)
        if ahead > 0:
            time.sleep(ahead)

    def close(self) -> None:
        if self.handle is not None:
            self.handle.close()


@contextmanager
def live_viewer(speed: float = VIEW_SPEED, environ=os.environ):
    """A LiveViewer, or a RenderError when there is no display to show it on."""
    if not has_display(environ):
        raise RenderError("asvsim view needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); "
                          "without one, record the boat instead: asvsim trial --record boat.mp4")
    viewer = LiveViewer(speed)
    try:
        yield viewer
    finally:
        viewer.close()
