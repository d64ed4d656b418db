"""Worlds by name: the truth field, its datum, the evaluation grid and the default start.

World specifications (``load_world``):

========================  ====================================================
``lake``                  the default lake (``asvsim.world.lake``), the paper's site
``lake:SEED``             a seeded variant of it (features jittered)
``dynamic``, ``dynamic:SEED``  the lake with drifting features, piecewise static:
                          a new frame every ``dynamic_period_samples`` samples
``topobathy``             matplotlib's Salish Sea sample, scaled to lake size
``ocean``, ``ocean:SEED``  the paper's simulation regime (``asvsim.world.ocean``): a
                          synthetic mesoscale salinity map, 351 x 391 px (x east by y
                          north), 1 px = 1 m, grey levels 0-255, land along a coast,
                          a shore start, the paper's initial GP hyperparameters;
                          ``ocean`` is ``ocean:2016``'s map under its own name
``PATH.npz``, ``PATH.csv``  the user's grid or soundings (``asvsim.world.files``)
``PATH.tif|.bag|.nc|.xyz``  a bathymetry raster in any CRS (``asvsim.world.raster``)
========================  ====================================================

The user's files are read with the options of a :class:`~asvsim.world.config.SiteConfig`
(datum, CRS, vertical sign, cell size, CSV columns); its ``boundary`` (GeoJSON or a ``.plan``
geofence) makes everything outside the lake's polygon land, for any world, and so bounds the
trial's geofence; the world keeps it (``World.boundary``) for export.

Metrics are computed on the *evaluation grid*: the truth grid's nodes taken
every ``stride``-th row and column, with the smallest stride that keeps at most
``eval_max_nodes`` nodes, and only the nodes over water. (The lake's 1.5 m grid
becomes a 4.5 m one; the GP lengthscales are about 30 m, so nothing is lost.)
The full truth grid is scored with ``eval_max_nodes`` >= nx * ny (137 241 for
the ocean, stride 1; its 90 k water nodes cost 1.4 MB of points).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvsim.core.geo import Datum, LocalFrame
from asvsim.errors import WorldError
from asvsim.world import lake, ocean
from asvsim.world.bathymetry import Bathymetry
from asvsim.world.boundary import Boundary, read_boundary
from asvsim.world.config import SiteConfig
from asvsim.world.fields import PiecewiseStaticField, StaticField
from asvsim.world.files import load_csv, load_npz, load_topobathy
from asvsim.world.raster import is_raster, load_raster

#: Names accepted by ``load_world`` besides file paths, for help texts.
WORLD_CHOICES = ("lake", "lake:SEED", "dynamic", "dynamic:SEED", "topobathy", "ocean", "ocean:SEED",
                 "FILE.npz", "FILE.csv", "FILE.tif|.bag|.nc|.xyz")


@dataclass(frozen=True, eq=False)
class EvalGrid:
    """The nodes the MSE is computed over.

    x (nx,), y (ny,): axes [m]; stride: of the truth grid; mask (ny, nx): water;
    points (n, 2): the water nodes [m], row-major (south to north, west to east).
    """

    x: np.ndarray
    y: np.ndarray
    stride: int
    mask: np.ndarray
    points: np.ndarray

    @classmethod
    def of(cls, bathymetry: Bathymetry, max_nodes: int) -> EvalGrid:
        """The sub-sampled grid of ``bathymetry`` with at most ``max_nodes`` nodes."""
        ny, nx = bathymetry.depth.shape
        stride = max(1, math.ceil(math.sqrt(nx * ny / max_nodes)))
        while math.ceil(nx / stride) * math.ceil(ny / stride) > max_nodes:
            stride += 1
        x, y = bathymetry.x[::stride], bathymetry.y[::stride]
        mask = np.isfinite(bathymetry.depth[::stride, ::stride])
        gx, gy = np.meshgrid(x, y)
        return cls(x, y, stride, mask, np.column_stack([gx[mask], gy[mask]]))

    def values(self, bathymetry: Bathymetry) -> np.ndarray:
        """Depths (n,) of ``bathymetry`` at the water nodes (exact node values, no interpolation)."""
        return bathymetry.depth[::self.stride, ::self.stride][self.mask]

    def to_map(self, values: np.ndarray) -> np.ndarray:
        """(ny, nx) map with ``values`` at the water nodes and NaN on land."""
        out = np.full(self.mask.shape, np.nan)
        out[self.mask] = values
        return out


@dataclass(frozen=True)
class GPDefaults:
    """A world's own initial GP hyperparameters, in its value units and metres.

    signal_var: sf2 [value^2]; noise_var: sn2 [value^2]; lengthscales_m: (east,
    north) [m]. A world whose truth is not in metres of depth (the ocean's grey
    levels) needs its own: the lake's e^4 m^2 and e^-8 degrees mean nothing there.
    """

    signal_var: float
    noise_var: float
    lengthscales_m: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("signal_var", "noise_var"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise WorldError(f"GPDefaults.{name} must be a finite number > 0, got {value!r}")
        ls = self.lengthscales_m
        if not (isinstance(ls, tuple) and len(ls) == 2
                and all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in ls)):
            raise WorldError(f"GPDefaults.lengthscales_m must be a tuple of two finite numbers > 0 "
                             f"(east, north) [m], got {ls!r}")


@dataclass(frozen=True, eq=False)
class World:
    """A loaded world. ``field`` gives the truth frame per sample; frame 0 is ``bathymetry``.

    default_start: (2,) [m], used when the trial names none; start_moved_from: the grid
    centre [m] (2,) when it was land and the default start was moved to the nearest water
    node from there, else None. gp_defaults: the
    world's own initial GP hyperparameters (the ocean: the paper's sn2 = e^-2,
    sf2 = e^2, l = e^1 px), or None for worlds in metres of depth, which keep
    ``GPConfig``'s defaults (the paper's lake trial). boundary: the lake polygon the world
    was cut to (SiteConfig.boundary), or None.
    """

    name: str
    field: StaticField | PiecewiseStaticField
    datum: Datum
    eval_grid: EvalGrid
    default_start: np.ndarray
    gp_defaults: GPDefaults | None = None
    boundary: Boundary | None = None
    start_moved_from: np.ndarray | None = None

    @property
    def bathymetry(self) -> Bathymetry:
        """Frame 0 of the truth (the only frame of a static world)."""
        return self.field.bathymetry

    @property
    def dynamic(self) -> bool:
        return self.field.period_samples is not None

    def truth(self, sample: int) -> Bathymetry:
        """The truth frame in force after ``sample`` samples."""
        return self.field.frame(self.field.frame_index(sample))

    def check_start(self, xy) -> np.ndarray:
        """``xy`` as a (2,) array [m], or WorldError if it is on land or outside the world."""
        p = np.asarray(xy, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise WorldError(f"start_xy must be two finite numbers (x, y) [m], got {xy!r}")
        if not bool(self.bathymetry.in_water(p[0], p[1])):
            xmin, xmax, ymin, ymax = self.bathymetry.bounds
            raise WorldError(f"start_xy ({p[0]:g}, {p[1]:g}) m is on land or outside world {self.name!r} "
                             f"(x {xmin:g}..{xmax:g}, y {ymin:g}..{ymax:g})")
        return p


def _grid_centre(bathymetry: Bathymetry) -> np.ndarray:
    """The centre (2,) [m] of the grid's box."""
    xmin, xmax, ymin, ymax = bathymetry.bounds
    return np.array([0.5 * (xmin + xmax), 0.5 * (ymin + ymax)])


def _default_start(bathymetry: Bathymetry) -> np.ndarray:
    """The grid centre if it is water (the paper starts the boat mid-lake), else the nearest water node."""
    centre = _grid_centre(bathymetry)
    if bool(bathymetry.in_water(*centre)):
        return centre
    gx, gy = np.meshgrid(bathymetry.x, bathymetry.y)
    wet = bathymetry.in_water(gx, gy)
    if not wet.any():
        raise WorldError(f"{bathymetry.name}: no grid node has water all around it (too little water)")
    d2 = np.where(wet, (gx - centre[0]) ** 2 + (gy - centre[1]) ** 2, np.inf)
    j, i = np.unravel_index(int(np.argmin(d2)), d2.shape)
    return np.array([gx[j, i], gy[j, i]])


def _seed_of(spec: str, prefix: str) -> int | None:
    if spec == prefix:
        return None
    text = spec[len(prefix) + 1:]
    if not text.isdigit():
        raise WorldError(f"world {spec!r}: the seed after '{prefix}:' must be a non-negative integer")
    return int(text)


def _with_boundary(bathy: Bathymetry, datum: Datum, boundary: Boundary) -> Bathymetry:
    """``bathy`` with every node outside ``boundary`` turned to land."""
    gx, gy = np.meshgrid(bathy.x, bathy.y)
    depth = np.where(boundary.contains(LocalFrame(datum), gx, gy), bathy.depth, np.nan)
    if not np.isfinite(depth).any():
        raise WorldError(f"{boundary.source}: the boundary holds no water of world {bathy.name!r} "
                         "(is it the right lake?)")
    return Bathymetry(bathy.x, bathy.y, depth, name=bathy.name)


def _load_file(spec: str, site: SiteConfig, boundary: Boundary | None) -> tuple[Bathymetry, Datum]:
    """A user's file world: its grid and datum (``site.datum`` replaces the file's own)."""
    if is_raster(spec):
        return load_raster(spec, site)
    if spec.lower().endswith(".csv"):
        return load_csv(spec, site, boundary)
    bathy, datum = load_npz(spec)
    return bathy, Datum(*site.datum) if site.datum is not None else datum


def load_world(spec: str, eval_max_nodes: int = 2048, dynamic_period_samples: int = 200,
               site: SiteConfig | None = None) -> World:
    """The world named by ``spec`` (see the module docstring); WorldError names a bad one.

    ``site``: how the user's files are read, and the lake boundary for any world.
    """
    site = SiteConfig() if site is None else site
    if not isinstance(spec, str) or not spec:
        raise WorldError(f"world must be a non-empty string, got {spec!r}")
    if eval_max_nodes < 4:
        raise WorldError(f"eval_max_nodes must be >= 4, got {eval_max_nodes}")
    start, gp_defaults = None, None
    boundary = read_boundary(site.boundary) if site.boundary is not None else None
    if spec == "lake" or spec.startswith("lake:"):
        field, datum = StaticField(lake.make_lake(_seed_of(spec, "lake"))), lake.DATUM
    elif spec == "ocean" or spec.startswith("ocean:"):
        made = ocean.make_ocean(_seed_of(spec, "ocean"))
        field, datum, start = StaticField(made.bathymetry), ocean.DATUM, made.start
        gp_defaults = GPDefaults(signal_var=ocean.SIGNAL_VAR, noise_var=ocean.NOISE_VAR,
                                 lengthscales_m=(ocean.LENGTHSCALE_PX, ocean.LENGTHSCALE_PX))
    elif spec == "dynamic" or spec.startswith("dynamic:"):
        seed = _seed_of(spec, "dynamic")
        field = PiecewiseStaticField(lambda k: lake.make_dynamic_frame(seed, k), dynamic_period_samples)
        datum = lake.DATUM
    elif spec == "topobathy":
        bathy, datum = load_topobathy()
        field = StaticField(bathy)
    elif spec.lower().endswith((".npz", ".csv")) or is_raster(spec):
        bathy, datum = _load_file(spec, site, boundary)
        field = StaticField(bathy)
    else:
        hint = " (no such file)" if not Path(spec).exists() else ""
        raise WorldError(f"unknown world {spec!r}{hint}; expected one of {', '.join(WORLD_CHOICES)}")
    if boundary is not None:
        if field.period_samples is not None:
            raise WorldError(f"world {spec!r}: a boundary (site.boundary) cannot cut a dynamic world")
        field = StaticField(_with_boundary(field.bathymetry, datum, boundary))
    eval_grid = EvalGrid.of(field.bathymetry, eval_max_nodes)
    if eval_grid.points.shape[0] == 0:
        raise WorldError(f"world {spec!r}: no water node on the evaluation grid")
    moved_from = None
    if start is None:
        start = _default_start(field.bathymetry)
        centre = _grid_centre(field.bathymetry)
        moved_from = None if np.array_equal(start, centre) else centre
    return World(name=spec, field=field, datum=datum, eval_grid=eval_grid, default_start=start,
                 gp_defaults=gp_defaults, boundary=boundary, start_moved_from=moved_from)
