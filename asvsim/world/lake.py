"""The synthetic default lake, modelled on the paper's Puddingstone Reservoir trial site.

The paper's mission box is 34.0875-34.0890 N, 117.8082-117.8102 W: at that
latitude 0.0015 deg of latitude is 166 m and 0.0020 deg of longitude 184 m (the
paper rounds this to "about 170 m x 165 m"). Its depth reaches about 19 m, with
three shallow areas on the west (left) side and a deep area on the east.

The depth [m, positive down] on a regular ENU grid about the box centre is

    D(x, y) = base(x) + basin(x, y) - sum_i shoal_i(x, y) + roughness(x, y),

then clipped below at ``MIN_DEPTH_M`` and scaled so that its maximum is
``MAX_DEPTH_M`` exactly:

* base: a plane deepening eastward from 5 m to 9 m;
* basin: one Gaussian bowl, 9 m deep, in the east;
* shoal_i: three Gaussian mounds, 3.5-5 m high, on the west side;
* roughness: a smooth random field (white noise through a Gaussian filter of
  ``ROUGHNESS_CORR_M``, rescaled to standard deviation ``ROUGHNESS_STD_M``):
  the small-scale texture a survey shows, shorter than the GP lengthscales.

The whole box is water (it is a mission area inside the reservoir), so the
box edge is the geofence. ``layout(seed)`` jitters the features for the seeded
variants ``lake:SEED``; seed None gives the reference layout (``lake``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter

from asvsim.core import rng
from asvsim.world.bathymetry import Bathymetry
from asvsim.core.geo import Datum, LocalFrame

#: The paper's mission box (degrees; west longitudes negative).
LAT_RANGE = (34.0875, 34.0890)
LON_RANGE = (-117.8102, -117.8082)
#: The datum is the box centre.
DATUM = Datum(lat0=0.5 * sum(LAT_RANGE), lon0=0.5 * sum(LON_RANGE))
#: Grid spacing: one ping's travel at the paper's 1.5 m/s and 1 Hz.
SPACING_M = 1.5
MAX_DEPTH_M = 19.0
MIN_DEPTH_M = 0.8
ROUGHNESS_STD_M = 0.35
ROUGHNESS_CORR_M = 4.0


@dataclass(frozen=True)
class Feature:
    """A Gaussian bump: centre (x, y) [m], radius sigma [m], amplitude [m]."""

    x: float
    y: float
    sigma: float
    amplitude: float

    def __call__(self, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
        return self.amplitude * np.exp(-0.5 * ((gx - self.x) ** 2 + (gy - self.y) ** 2) / self.sigma ** 2)


@dataclass(frozen=True)
class Layout:
    """Where the lake's features lie. Coordinates in metres from the box centre."""

    basin: Feature
    shoals: tuple[Feature, Feature, Feature]
    roughness_seed: int


REFERENCE = Layout(
    basin=Feature(x=45.0, y=-5.0, sigma=32.0, amplitude=9.0),
    shoals=(Feature(-58.0, 48.0, 15.0, 4.5),
            Feature(-66.0, -6.0, 13.0, 5.0),
            Feature(-42.0, -56.0, 14.0, 3.5)),
    roughness_seed=0,
)


def layout(seed: int | None) -> Layout:
    """The reference layout (seed None) or a jittered one: centres +/-10 m, sizes and depths +/-25%."""
    if seed is None:
        return REFERENCE
    g = rng.stream(seed, "worlds.lake.layout")

    def jitter(f: Feature) -> Feature:
        dx, dy = g.uniform(-10.0, 10.0, size=2)
        s, a = g.uniform(0.75, 1.25, size=2)
        return Feature(f.x + dx, f.y + dy, f.sigma * s, f.amplitude * a)

    return Layout(basin=jitter(REFERENCE.basin), shoals=tuple(jitter(f) for f in REFERENCE.shoals),
                  roughness_seed=seed)


def box_extent(datum: Datum = DATUM) -> tuple[float, float, float, float]:
    """The paper's box in ENU metres about ``datum``: (xmin, xmax, ymin, ymax)."""
    frame = LocalFrame(datum)
    lat = [LAT_RANGE[0], LAT_RANGE[1], datum.lat0, datum.lat0]
    lon = [datum.lon0, datum.lon0, LON_RANGE[0], LON_RANGE[1]]
    e, n, _ = frame.to_enu(lat, lon, [0.0] * 4)
    return float(e[2]), float(e[3]), float(n[0]), float(n[1])


def grid_axes(spacing: float = SPACING_M) -> tuple[np.ndarray, np.ndarray]:
    """Regular x (east) and y (north) axes [m] covering the box, centred on the datum."""
    xmin, xmax, ymin, ymax = box_extent()
    nx = int(np.floor((xmax - xmin) / spacing)) + 1
    ny = int(np.floor((ymax - ymin) / spacing)) + 1
    x = (np.arange(nx) - 0.5 * (nx - 1)) * spacing
    y = (np.arange(ny) - 0.5 * (ny - 1)) * spacing
    return x, y


def smooth_noise(shape: tuple[int, int], corr_cells: float, g: np.random.Generator) -> np.ndarray:
    """Zero-mean, unit-std Gaussian random field: white noise through a Gaussian filter."""
    field = gaussian_filter(g.standard_normal(shape), sigma=corr_cells, mode="reflect")
    field -= field.mean()
    return field / field.std()


def depth_field(lay: Layout, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Depth (ny, nx) [m, positive down] of ``lay`` on the grid axes ``x``, ``y``."""
    gx, gy = np.meshgrid(x, y)
    width = x[-1] - x[0]
    base = 5.0 + 4.0 * (gx - x[0]) / width
    raw = base + lay.basin(gx, gy) - sum(s(gx, gy) for s in lay.shoals)
    g = rng.stream(lay.roughness_seed, "worlds.lake.roughness")
    raw = raw + ROUGHNESS_STD_M * smooth_noise(gx.shape, ROUGHNESS_CORR_M / (x[1] - x[0]), g)
    raw = np.maximum(raw, MIN_DEPTH_M)
    return raw * (MAX_DEPTH_M / raw.max())


def make_lake(seed: int | None = None) -> Bathymetry:
    """The default lake (seed None) or its seeded variant, on the 1.5 m grid."""
    x, y = grid_axes()
    name = "lake" if seed is None else f"lake:{seed}"
    return Bathymetry(x, y, depth_field(layout(seed), x, y), name=name)


#: Dynamic lake: feature drift per frame [m] and the depth modulation of each feature.
DRIFT_M_PER_FRAME = 3.0
MODULATION = 0.2
MODULATION_PERIOD_FRAMES = 8.0


def drifted_layout(seed: int | None, frame: int) -> Layout:
    """Frame ``frame`` of the dynamic lake: ``layout(seed)`` with every feature moved and modulated.

    Each feature i moves in a straight line at DRIFT_M_PER_FRAME per frame in a
    random direction theta_i, reflecting off the box edges (so it stays inside),
    and its amplitude is scaled by 1 + MODULATION (sin(2 pi frame / P + phi_i) - sin phi_i);
    directions and phases come from the stream ``worlds.dynamic.drift``. Frame 0
    equals ``layout(seed)``; the roughness does not move.
    """
    if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or frame < 0:
        raise ValueError(f"frame must be a non-negative integer, got {frame!r}")
    base = layout(seed)
    g = rng.stream(0 if seed is None else seed, "worlds.dynamic.drift")
    features = (base.basin,) + base.shoals
    theta = g.uniform(0.0, 2.0 * np.pi, size=len(features))
    phase = g.uniform(0.0, 2.0 * np.pi, size=len(features))
    xmin, xmax, ymin, ymax = box_extent()
    moved = []
    for f, th, ph in zip(features, theta, phase):
        px = _reflect(f.x + frame * DRIFT_M_PER_FRAME * np.cos(th), xmin, xmax)
        py = _reflect(f.y + frame * DRIFT_M_PER_FRAME * np.sin(th), ymin, ymax)
        scale = 1.0 + MODULATION * (np.sin(2.0 * np.pi * frame / MODULATION_PERIOD_FRAMES + ph) - np.sin(ph))
        moved.append(Feature(px, py, f.sigma, f.amplitude * scale))
    return Layout(basin=moved[0], shoals=tuple(moved[1:]), roughness_seed=base.roughness_seed)


def _reflect(v: float, lo: float, hi: float) -> float:
    """``v`` folded into [lo, hi] by mirror reflection at the ends (a bouncing trajectory)."""
    span = hi - lo
    t = (v - lo) % (2.0 * span)
    return float(lo + (t if t <= span else 2.0 * span - t))


def make_dynamic_frame(seed: int | None, frame: int) -> Bathymetry:
    """Frame ``frame`` of the dynamic lake as a Bathymetry on the lake grid."""
    x, y = grid_axes()
    name = "dynamic" if seed is None else f"dynamic:{seed}"
    return Bathymetry(x, y, depth_field(drifted_layout(seed, frame), x, y), name=f"{name}#{frame}")
