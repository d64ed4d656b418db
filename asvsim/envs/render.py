"""The environments' ``rgb_array`` frames, drawn with numpy (milliseconds a frame, no plotting library).

A frame shows a box of the ENU plane, north up: optionally a map (ny, nx) of cell values (blue:
light shallow to dark deep, tan where NaN), a course (grey), the track (red), the boat (a red
square) and the target (a black cross). Pixel (row, col) is the point
x = xmin + (col + 0.5) / width * (xmax - xmin), y = ymax - (row + 0.5) / height * (ymax - ymin).
"""

from __future__ import annotations

import itertools

import numpy as np

#: Frame width [pixels]; the height follows the box's aspect ratio.
FRAME_WIDTH = 320
LAND = np.array([216, 201, 163], dtype=np.uint8)
WATER = np.array([210, 230, 245], dtype=np.uint8)
SHALLOW, DEEP = np.array([198, 225, 240.0]), np.array([8, 48, 107.0])
TRACK = np.array([214, 39, 40], dtype=np.uint8)
COURSE = np.array([90, 90, 90], dtype=np.uint8)
TARGET = np.array([0, 0, 0], dtype=np.uint8)


class Canvas:
    """An RGB frame over ``bounds`` (xmin, xmax, ymin, ymax) [m], ``width`` pixels wide."""

    def __init__(self, bounds, width: int = FRAME_WIDTH):
        self.xmin, self.xmax, self.ymin, self.ymax = (float(v) for v in bounds)
        self.width = int(width)
        self.height = max(1, round(width * (self.ymax - self.ymin) / (self.xmax - self.xmin)))
        self.image = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self.image[:] = WATER

    def pixel(self, xy) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) of the points ``xy`` (k, 2) [m] (may fall outside the frame)."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        cols = np.floor((p[:, 0] - self.xmin) / (self.xmax - self.xmin) * self.width).astype(int)
        rows = np.floor((self.ymax - p[:, 1]) / (self.ymax - self.ymin) * self.height).astype(int)
        return rows, cols

    def map(self, values) -> None:
        """Colour every pixel by the cell of ``values`` (ny, nx; row 0 south) it falls in."""
        values = np.asarray(values, dtype=float)
        ny, nx = values.shape
        cols = (np.arange(self.width) + 0.5) * nx // self.width
        rows = ny - 1 - ((np.arange(self.height) + 0.5) * ny // self.height)
        cell = values[rows.astype(int)[:, None], cols.astype(int)[None, :]]
        finite = np.isfinite(cell)
        low, high = (np.min(cell[finite]), np.max(cell[finite])) if finite.any() else (0.0, 1.0)
        t = np.clip(np.nan_to_num((cell - low) / (high - low if high > low else 1.0)), 0.0, 1.0)[..., None]
        self.image[:] = np.where(finite[..., None], (SHALLOW + t * (DEEP - SHALLOW)).astype(np.uint8), LAND)

    def dots(self, xy, colour, radius: int = 0) -> None:
        """Squares of side 2 radius + 1 pixels at the points ``xy`` (k, 2) [m]; those outside are left out."""
        rows, cols = self.pixel(xy)
        for dr in range(-radius, radius + 1):
            for dc in range(-radius, radius + 1):
                r, c = rows + dr, cols + dc
                inside = (r >= 0) & (r < self.height) & (c >= 0) & (c < self.width)
                self.image[r[inside], c[inside]] = colour

    def polyline(self, xy, colour) -> None:
        """The polyline through ``xy`` (k, 2) [m], sampled at about half a pixel."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        if len(p) < 2:
            self.dots(p, colour)
            return
        step = 0.5 * (self.xmax - self.xmin) / self.width
        for a, b in itertools.pairwise(p):
            n = max(2, int(np.ceil(np.hypot(*(b - a)) / step)) + 1)
            self.dots(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a), colour)

    def cross(self, xy, colour, radius: int = 4) -> None:
        rows, cols = self.pixel(xy)
        for k in range(-radius, radius + 1):
            for r, c in ((rows + k, cols + k), (rows + k, cols - k)):
                inside = (r >= 0) & (r < self.height) & (c >= 0) & (c < self.width)
                self.image[r[inside], c[inside]] = colour


def frame(bounds, track, boat, target=None, values=None, course=None) -> np.ndarray:
    """(h, w, 3) uint8 over ``bounds``: ``values`` (ny, nx) map or None, ``course`` (n, 2) or None,
    ``track`` (k, 2), ``boat`` (2,) and ``target`` (2,) or None, all ENU [m]."""
    canvas = Canvas(bounds)
    if values is not None:
        canvas.map(values)
    if course is not None:
        canvas.polyline(course, COURSE)
    canvas.polyline(track, TRACK)
    if target is not None:
        canvas.cross(target, TARGET)
    canvas.dots(boat, TRACK, radius=2)
    return canvas.image


class SceneView:
    """MuJoCo's 3-D view of a VesselSim's boat, the camera following its hull (``render_view="scene"``).

    Needs an OpenGL context, which MuJoCo picks when it is first imported: set ``MUJOCO_GL=egl``
    (or ``osmesa``) in the environment on a headless machine. ``height``, ``width`` [pixels].
    """

    def __init__(self, sim, height: int = 240, width: int = FRAME_WIDTH):
        import mujoco

        try:
            self.renderer = mujoco.Renderer(sim.model, height, width)
        except Exception as exc:  # no display and no MUJOCO_GL: say what to do, not a GL trace
            raise RuntimeError(f"render_view='scene' needs an OpenGL context (set MUJOCO_GL=egl before "
                               f"asvsim is imported): {exc}") from exc
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "hull")
        self.camera.distance, self.camera.elevation, self.camera.azimuth = 8.0, -25.0, 200.0

    def frame(self, sim) -> np.ndarray:
        """(height, width, 3) uint8 of the boat now."""
        self.renderer.update_scene(sim.data, camera=self.camera)
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()
