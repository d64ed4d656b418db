"""The paper's own regime as a world: a synthetic mesoscale surface-salinity map with a coast.

The paper's simulation (section 5) runs on a ROMS surface-salinity map of the
Southern California Bight, 31.3-43 N by 232.5-243 E, on a 351 x 391 pixel grid
(about 2.85 km per pixel), remapped to grey levels 0-255, land masked. The
region spans 11.7 deg of latitude (about 1300 km) and 10.5 deg of longitude
(about 930 km at 37 N), so its long side is north-south: we read "351 x 391"
as width x height, the usual image convention, i.e. **351 pixels east-west (x)
by 391 pixels north-south (y)**. One pixel is one metre here (so the code stays
SI and one sample per pixel is one sample per metre): x = 0..350 m, y = 0..390 m,
the origin at the south-west pixel, so the paper's pixel coordinates read as metres.

The map is synthesised (no download), deterministically per seed; every part
draws from its own stream of :func:`asvsim.core.rng.stream`:

* **coast** (``worlds.ocean.coast``): land east of a coastline x_c(y) that runs
  from the south edge at 0.80-0.92 of the width to the north edge at
  0.30-0.45 of it (California's coast runs north-north-west), pushed east by a
  bight of 0.05-0.12 of the width (Gaussian in y, centred at 0.15-0.35 of the
  height: the Southern California Bight lies at 34 N, a quarter of the way up),
  plus two-scale wiggles (1-D white noise through Gaussian filters of 20 px and
  4 px, scaled to 8 px and 2 px standard deviation). 2-4 elliptical islands
  (semi-axes 3-7 px along y, 1.5-3.5 px along x) lie 25-70 px off the coast
  between 0.10 and 0.40 of the height, the bight's band (the Channel Islands). Land is roughly a third of the grid, as in
  the real region.
* **mesoscale** (``worlds.ocean.mesoscale``): a stationary Gaussian random field
  with the squared-exponential covariance

      C(dx, dy) = exp(-dx^2 / (2 l_x^2) - dy^2 / (2 l_y^2)),
      l_x = e^3.4 = 30.0 px,  l_y = e^3.2 = 24.5 px,

  i.e. the power spectrum S(k_x, k_y) = 2 pi l_x l_y exp(-2 pi^2 (l_x^2 k_x^2 +
  l_y^2 k_y^2)) (k in cycles per pixel). Why this spectrum: the paper fits a
  squared-exponential ARD kernel to its map and finds l_x = e^3.4, l_y = e^3.2
  px with a noise variance of e^-4.6, about 1e-4 of its signal variance: the
  ROMS map is smooth at the pixel scale and its covariance is what an SE kernel
  with those lengthscales describes, which is what a GP fitted to this field
  finds (tested: LOO-CV on a 400-pixel subsample). A power-law (k^-2..k^-3)
  spectrum, as observed for sea-surface salinity at submesoscales, would give
  a fitted GP a shorter lengthscale and a noise variance far above the paper's.
  30 px is 85 km: the California Current's eddy scale. Synthesis: white noise
  on a grid padded by 4 sigma, convolved with the Gaussian whose self-
  convolution is C (sigma = l / sqrt 2 per axis), cropped.
* **large-scale gradient**: salinity rises toward the mainland coast, where
  upwelling brings up saltier water across the ~350 km coastal transition zone
  of the California Current System: 1.5 mesoscale standard deviations x
  exp(-d / 120 px), d the distance to the mainland (our judgement of its size).
  It hardly moves the fitted lengthscales (tested, see above).

The salinity anomaly (mesoscale + gradient) is remapped as the paper did: its
minimum over the water becomes 255 and its maximum 0 (darker = saltier), values
stay floats (no 8-bit rounding). Water not 8-connected to the main water body
(as :class:`~asvsim.world.geofence.Geofence` connects nodes) becomes land, so
all water is reachable from any water start. NaN marks land, as for the lakes.

The start (``worlds.ocean.start``) is a water node within 2 px (Chebyshev) of
the mainland, drawn uniformly: the paper launches "from a random shore
location". ``ocean`` alone is the seed :data:`DEFAULT_SEED`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation, distance_transform_edt, gaussian_filter, label

from asvsim.core import rng
from asvsim.core.geo import Datum
from asvsim.world.bathymetry import Bathymetry

#: Grid size [px]: east-west (x) and north-south (y); 1 px = 1 m.
WIDTH_PX = 351
HEIGHT_PX = 391
#: The seed of ``ocean`` without one: the paper's year, outside the swept 0..9, so
#: ``ocean`` and ``ocean:0..9`` are eleven distinct worlds (as ``lake`` and ``lake:0..9``).
DEFAULT_SEED = 2016
#: The datum: the centre of the paper's ROMS region. The world is 351 m wide
#: (1 px = 1 m), so it only anchors GNSS latitudes and longitudes.
DATUM = Datum(lat0=37.15, lon0=-122.25)
#: Mesoscale lengthscales (x, y) [px]: the paper's fitted e^3.4 and e^3.2.
LENGTHSCALES_PX = (math.exp(3.4), math.exp(3.2))
#: Large-scale coastward gradient: amplitude [mesoscale std] and e-folding distance [px].
GRADIENT_AMPLITUDE = 1.5
GRADIENT_DECAY_PX = 120.0
#: The paper's initial hyperparameters for this map: sf2, sn2 [grey^2], l [px = m].
SIGNAL_VAR = math.exp(2.0)
NOISE_VAR = math.exp(-2.0)
LENGTHSCALE_PX = math.exp(1.0)
#: Greatest Chebyshev distance [px] from a shore start to the mainland.
SHORE_PX = 2


@dataclass(frozen=True, eq=False)
class Ocean:
    """A synthesised ocean: the grey-level map (``Bathymetry.depth``, 0-255, NaN land) and its start [m]."""

    bathymetry: Bathymetry
    start: np.ndarray
    mainland: np.ndarray   # (ny, nx) bool: land connected to the coast (islands excluded)


def _filtered_noise(g: np.random.Generator, n: int, sigma: float) -> np.ndarray:
    """(n,) zero-mean, unit-std 1-D noise smoothed by a Gaussian of ``sigma`` samples.

    The noise is padded by the filter's reach, so its wrap-around never reaches the kept part.
    """
    pad = int(math.ceil(4.0 * sigma))
    out = gaussian_filter(g.standard_normal(n + 2 * pad), sigma, mode="wrap")[pad:pad + n]
    return (out - out.mean()) / out.std()


def coastline(g: np.random.Generator) -> np.ndarray:
    """x [px] of the mainland coast in each row (ny,); land lies east of it (see the module docstring)."""
    t = np.arange(HEIGHT_PX) / (HEIGHT_PX - 1)          # 0 at the south edge, 1 at the north edge
    south, north = g.uniform(0.80, 0.92), g.uniform(0.30, 0.45)
    bight_t, bight_depth = g.uniform(0.15, 0.35), g.uniform(0.05, 0.12)
    fraction = south + (north - south) * t + bight_depth * np.exp(-0.5 * ((t - bight_t) / 0.08) ** 2)
    wiggle = 8.0 * _filtered_noise(g, HEIGHT_PX, 20.0) + 2.0 * _filtered_noise(g, HEIGHT_PX, 4.0)
    return fraction * (WIDTH_PX - 1) + wiggle


def island_mask(g: np.random.Generator, coast_x: np.ndarray) -> np.ndarray:
    """(ny, nx) bool: 2-4 elliptical islands 25-70 px off the coast, in the rows of the bight's band."""
    gx, gy = np.meshgrid(np.arange(WIDTH_PX), np.arange(HEIGHT_PX))
    out = np.zeros((HEIGHT_PX, WIDTH_PX), dtype=bool)
    for _ in range(int(g.integers(2, 5))):
        cy = g.uniform(0.10, 0.40) * (HEIGHT_PX - 1)
        cx = coast_x[int(round(cy))] - g.uniform(25.0, 70.0)
        ay, ax = g.uniform(3.0, 7.0), g.uniform(1.5, 3.5)
        out |= ((gx - cx) / ax) ** 2 + ((gy - cy) / ay) ** 2 <= 1.0
    return out


def mesoscale_field(g: np.random.Generator, lengthscales_px=LENGTHSCALES_PX) -> np.ndarray:
    """(ny, nx) Gaussian random field, unit variance, SE covariance with ``lengthscales_px`` (x, y).

    White noise convolved with a Gaussian of sigma = l / sqrt(2) per axis: the
    kernel's self-convolution is the SE covariance with lengthscale l. The noise
    grid is padded by the kernel's reach (4 sigma), so the crop never sees the
    filter's wrapped edges. Variance is normalised by the kernel's energy
    (1 / (4 pi sigma_x sigma_y)), not by the sample's spread, so each seed keeps
    its own sampling variability.
    """
    sx, sy = (float(v) / math.sqrt(2.0) for v in lengthscales_px)
    pad = int(math.ceil(4.0 * max(sx, sy)))
    noise = g.standard_normal((HEIGHT_PX + 2 * pad, WIDTH_PX + 2 * pad))
    field = gaussian_filter(noise, sigma=(sy, sx), mode="wrap", truncate=4.0)
    return field[pad:pad + HEIGHT_PX, pad:pad + WIDTH_PX] * math.sqrt(4.0 * math.pi * sx * sy)


def to_grey(anomaly: np.ndarray, water: np.ndarray) -> np.ndarray:
    """The paper's remap: the water's maximum anomaly -> 0 (dark = salty), its minimum -> 255; NaN on land."""
    lo, hi = float(anomaly[water].min()), float(anomaly[water].max())
    # The clip only removes round-off (255.00000000000003) at the extremes.
    return np.where(water, np.clip(255.0 * (hi - anomaly) / (hi - lo), 0.0, 255.0), np.nan)


def _wet_nodes(water: np.ndarray) -> np.ndarray:
    """(ny, nx) bool: nodes where ``Bathymetry.in_water`` holds (the whole bilinear stencil is water)."""
    b = _bathymetry(np.where(water, 0.0, np.nan), "probe")
    gx, gy = np.meshgrid(b.x, b.y)
    return b.in_water(gx, gy)


def main_water(water: np.ndarray) -> np.ndarray:
    """(ny, nx) bool: the stencils of the largest 8-connected set of wet nodes of ``water``.

    The rest of ``water`` becomes land. Afterwards the wet nodes are exactly
    that set (a node east or north of it that stays wet is 8-adjacent to it,
    hence in it), so the geofence's reachable water is all the water, whatever
    the start.
    """
    labels, _ = label(_wet_nodes(water), structure=np.ones((3, 3), dtype=int))
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    j, i = np.nonzero(labels == int(np.argmax(sizes)))
    # The stencil of node (i, j) is cells i0..i0+1 x j0..j0+1, clipped at the far edges as in depth_at.
    i0, j0 = np.minimum(i, WIDTH_PX - 2), np.minimum(j, HEIGHT_PX - 2)
    keep = np.zeros(water.shape, dtype=bool)
    for di in (0, 1):
        for dj in (0, 1):
            keep[j0 + dj, i0 + di] = True
    return keep


def mainland_mask(land: np.ndarray) -> np.ndarray:
    """Land 8-connected to the grid's east edge: the coast and the pockets filled next to it, not the islands."""
    labels, _ = label(land, structure=np.ones((3, 3), dtype=int))
    east = np.unique(labels[:, -1])
    return np.isin(labels, east[east > 0])


def shore_start(wet: np.ndarray, mainland: np.ndarray, g: np.random.Generator) -> np.ndarray:
    """A wet node [m] within SHORE_PX (Chebyshev) of the mainland, drawn uniformly by ``g``."""
    near = binary_dilation(mainland, structure=np.ones((2 * SHORE_PX + 1,) * 2, dtype=bool))
    j, i = np.nonzero(wet & near)
    if j.size == 0:
        raise ValueError("the ocean has no wet node next to the mainland")
    k = int(g.integers(j.size))
    return np.array([float(i[k]), float(j[k])])


def _bathymetry(values: np.ndarray, name: str) -> Bathymetry:
    return Bathymetry(np.arange(WIDTH_PX, dtype=float), np.arange(HEIGHT_PX, dtype=float), values, name=name)


def make_ocean(seed: int | None = None) -> Ocean:
    """The ocean of ``seed`` (None: DEFAULT_SEED, named ``ocean``): grey-level map, start and mainland."""
    name = "ocean" if seed is None else f"ocean:{seed}"
    seed = DEFAULT_SEED if seed is None else seed
    g_coast = rng.stream(seed, "worlds.ocean.coast")
    coast_x = coastline(g_coast)
    coast = np.arange(WIDTH_PX)[None, :] > coast_x[:, None]
    water = main_water(~(coast | island_mask(g_coast, coast_x)))
    to_coast = distance_transform_edt(~coast)
    anomaly = (mesoscale_field(rng.stream(seed, "worlds.ocean.mesoscale"))
               + GRADIENT_AMPLITUDE * np.exp(-to_coast / GRADIENT_DECAY_PX))
    mainland = mainland_mask(~water)
    start = shore_start(_wet_nodes(water), mainland, rng.stream(seed, "worlds.ocean.start"))
    return Ocean(bathymetry=_bathymetry(to_grey(anomaly, water), name), start=start, mainland=mainland)
