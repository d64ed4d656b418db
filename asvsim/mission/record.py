"""The boat in 3D: ``asvsim trial --record boat.mp4`` renders the MuJoCo scene offscreen while the trial runs.

A chase camera follows the hull (behind it, looking along its heading, from above); the
water surface and the lake floor are drawn from the world's bathymetry as visual-only
geoms added to the rendered *scene* each frame, so the simulated model and its data are
never changed: recording leaves every trial output byte-identical. The GL backend must be
chosen before mujoco is first imported (asvsim.core.gl.choose_gl_backend; the command
does so).

Frames are taken every ``every_s`` simulated seconds (default 1 s) and played at ``fps``
(default 20, so 20x real time). Shadows and reflections are off: with Mesa's software
rasteriser they cost about 30x per frame.
"""

from __future__ import annotations

import math
import os
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from asvsim.core.gl import INSTALL_HINT, choose_gl_backend
from asvsim.errors import ConfigError, RenderError
from asvsim.mission.start import trial_start
from asvsim.mission.video import VideoWriter, video_kind

#: Frame size [px] (within MuJoCo's default offscreen buffer of 640 x 480; multiples of 16 for mp4).
RECORD_W, RECORD_H = 640, 368
RECORD_EVERY_S = 1.0
RECORD_FPS = 20.0
#: Largest number of floor cells per side (the bathymetry is strided down to it).
FLOOR_CELLS = 40
WATER_RGBA = (0.15, 0.4, 0.65, 0.35)
SHALLOW_RGBA, DEEP_RGBA, LAND_RGBA = (0.80, 0.74, 0.55, 1.0), (0.10, 0.18, 0.30, 1.0), (0.55, 0.50, 0.35, 1.0)
#: Direction [ENU] the sun's light travels (from the south-east, high).
SUN_DIR = (-0.3, 0.3, -0.9)
#: Land cells stand this high [m] above the water, so the shore reads as a bank.
LAND_HEIGHT_M = 0.5


def yaw_of(quat) -> float:
    """Yaw [rad] (ENU, about z, 0 = east) of a MuJoCo quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def floor_boxes(bathymetry, cells: int = FLOOR_CELLS) -> list[tuple[np.ndarray, np.ndarray, tuple]]:
    """(centre [m], half-sizes [m], rgba) of the boxes drawing the lake floor and the land.

    A water cell is a 0.1 m slab whose top is at z = -depth (shallow: sand, deep: dark
    blue); a land cell (NaN) a block up to LAND_HEIGHT_M.
    """
    b = bathymetry
    ny, nx = b.depth.shape
    s = max(1, math.ceil(max(nx, ny) / cells))
    depth = b.depth[::s, ::s]
    deepest = float(np.nanmax(depth)) if np.isfinite(depth).any() else 1.0
    hx, hy = 0.5 * s * b.dx, 0.5 * s * b.dy
    boxes = []
    for j, y in enumerate(b.y[::s]):
        for i, x in enumerate(b.x[::s]):
            d = float(depth[j, i])
            if math.isfinite(d):
                f = min(max(d / deepest, 0.0), 1.0) if deepest > 0 else 0.0
                rgba = tuple((1 - f) * a + f * c for a, c in zip(SHALLOW_RGBA, DEEP_RGBA))
                boxes.append((np.array([x, y, -d - 0.05]), np.array([hx, hy, 0.05]), rgba))
            else:
                boxes.append((np.array([x, y, 0.5 * LAND_HEIGHT_M - 1.0]),
                              np.array([hx, hy, 0.5 * LAND_HEIGHT_M + 1.0]), LAND_RGBA))
    return boxes


class BoatCamera:
    """Offscreen renders of ``model``'s scene with a chase camera, the water and ``bathymetry``'s floor."""

    def __init__(self, model, bathymetry, width: int = RECORD_W, height: int = RECORD_H):
        import mujoco

        self._mujoco = mujoco
        try:
            self.renderer = mujoco.Renderer(model, height, width, max_geom=10000)
        except Exception as exc:  # noqa: BLE001 - the GL context: any failure means no usable backend here
            raise RenderError(f"offscreen rendering with MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r} "
                              f"failed ({exc}); {INSTALL_HINT}") from None
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.elevation = 7.0, -20.0
        xmin, xmax, ymin, ymax = bathymetry.bounds
        water = (np.array([0.5 * (xmin + xmax), 0.5 * (ymin + ymax), -0.01]),
                 np.array([0.5 * (xmax - xmin), 0.5 * (ymax - ymin), 0.01]), WATER_RGBA)
        # Opaque floor first, the transparent water last.
        self._geoms = [*floor_boxes(bathymetry), water]
        self._identity = np.eye(3).ravel()

    def render(self, data) -> np.ndarray:
        """(height, width, 3) uint8: the scene of ``data`` seen from behind the hull."""
        self.camera.lookat[:] = data.qpos[:3]
        self.camera.azimuth = math.degrees(yaw_of(data.qpos[3:7]))
        self.renderer.update_scene(data, self.camera)
        scene = self.renderer.scene
        self._add_sun(scene)
        for pos, size, rgba in self._geoms:
            if scene.ngeom >= scene.maxgeom:
                break
            self._mujoco.mjv_initGeom(scene.geoms[scene.ngeom], self._mujoco.mjtGeom.mjGEOM_BOX, size, pos,
                                      self._identity, np.asarray(rgba, dtype=np.float32))
            scene.ngeom += 1
        return self.renderer.render()

    def _add_sun(self, scene) -> None:
        """A directional light from above (the model itself has only MuJoCo's dim headlight)."""
        if scene.nlight >= len(scene.lights):
            return
        sun = scene.lights[scene.nlight]
        sun.type = self._mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        sun.dir[:] = SUN_DIR
        sun.pos[:] = (0.0, 0.0, 100.0)
        sun.ambient[:], sun.diffuse[:], sun.specular[:] = (0.35,) * 3, (0.7,) * 3, (0.1,) * 3
        sun.castshadow = 0
        scene.nlight += 1

    def close(self) -> None:
        self.renderer.close()


class BoatRecorder:
    """A MujocoPlatform observer writing a frame to ``video`` every ``every_s`` simulated seconds."""

    def __init__(self, video: VideoWriter, bathymetry, every_s: float = RECORD_EVERY_S):
        if not every_s > 0:
            raise ConfigError(f"--record-every: must be > 0, got {every_s}")
        self.video, self.bathymetry, self.every_s = video, bathymetry, float(every_s)
        self.camera: BoatCamera | None = None
        self._next = 0.0

    def __call__(self, sim) -> None:
        if sim.time + 1e-9 < self._next:
            return
        if self.camera is None:
            self.camera = BoatCamera(sim.model, self.bathymetry)
        self.video.add(self.camera.render(sim.data))
        self._next += self.every_s * math.floor((sim.time + 1e-9 - self._next) / self.every_s + 1)

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()


@contextmanager
def boat_video(path: str | Path, bathymetry, every_s: float = RECORD_EVERY_S, fps: float = RECORD_FPS):
    """A BoatRecorder writing ``path`` (.mp4 / .gif); the video is finished on exit (none on an error)."""
    video_kind(path, "--record")
    choose_gl_backend()
    with VideoWriter(path, fps) as video:
        recorder = BoatRecorder(video, bathymetry, every_s)
        try:
            yield recorder
        finally:
            recorder.close()


def check_watchable(cfg, option: str) -> None:
    """A ConfigError unless ``cfg`` runs on the MuJoCo boat (``option``: the flag that asked to watch it)."""
    if cfg.platform != "mujoco":
        raise ConfigError(f"{option}: needs platform = \"mujoco\" (the boat in 3D), got {cfg.platform!r}")


@contextmanager
def watched_platform(cfg, world, observer, option: str):
    """The trial's MuJoCo platform with ``observer`` attached (``option``: the flag that asked, for errors).

    The platform is closed on exit.
    """
    from asvsim.mission.loop import make_platform

    check_watchable(cfg, option)
    start = trial_start(cfg, world)
    platform = make_platform(cfg, world, start)
    platform.observer = observer
    try:
        yield platform
    finally:
        platform.close()
