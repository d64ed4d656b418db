"""Hydrostatics of a twin-pontoon hull from its immersed geometry.

Geometry (body frame FLU, metres). Each pontoon is a prism along body x of
length ``L`` centred at ``x_center``, with its keel at body z ``keel_z`` and its
deck ``height`` above the keel. At height ``zeta`` above the keel and
longitudinal position ``x`` its breadth is

    b(x, zeta) = B * p(xi) * min(1, zeta / zeta_c) ** n,   xi = 2 (x - x_center) / L,

where ``p`` is the planform polynomial (waterline breadth / B) and the section
narrows below the chine height ``zeta_c`` as a power law (n = 0: box section;
n = 1: V section). Above the chine the sides are vertical up to the deck.

The hydrostatic wrench at *any* attitude is the buoyancy of the immersed part:
force rho g V along world up, acting at the centre of the immersed volume. It
depends only on the height ``z0`` of the body origin and the tilt (roll, pitch),
not on yaw or horizontal position, so it is tabulated once per hull over
(z0, roll, pitch) by integrating over small volume elements and is then read
per physics step by trilinear interpolation (:class:`HydrostaticTable`). The
closed-form upright properties (volume, centre of buoyancy, waterplane) are
here too, as the independent check of the table and for the linear restoring
matrix given to controllers and tests.
"""

from __future__ import annotations

import array
import functools
import hashlib
import io
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvsim.core import frames
from asvsim.core.frames import up_in_body
from asvsim.core.io import atomic_write_bytes

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PontoonGeometry:
    """Twin (or n-) pontoon hull; all lengths in metres, body frame FLU."""

    length: float
    x_center: float
    beam: float
    y_centers: tuple[float, ...]
    keel_z: float
    height: float
    chine_height: float
    section_exponent: float
    planform: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("length", "beam", "height", "chine_height"):
            if not getattr(self, name) > 0:
                raise ValueError(f"hull {name} must be > 0, got {getattr(self, name)!r}")
        if self.chine_height > self.height:
            raise ValueError(f"hull chine_height {self.chine_height} exceeds height {self.height}")
        if self.section_exponent < 0:
            raise ValueError(f"hull section_exponent must be >= 0, got {self.section_exponent}")
        if not self.y_centers:
            raise ValueError("hull needs at least one pontoon (y_centers is empty)")
        xi = np.linspace(-1.0, 1.0, 201)
        if np.any(self.planform_at(xi) < 0) or not np.any(self.planform_at(xi) > 0):
            raise ValueError(f"hull planform {self.planform} must be >= 0 over the length and not all zero")

    # -- shape ---------------------------------------------------------------
    def planform_at(self, xi: np.ndarray) -> np.ndarray:
        """Waterline breadth / B at normalised positions xi in [-1, 1]."""
        return np.polynomial.polynomial.polyval(xi, np.asarray(self.planform, dtype=float))

    def section_area_fraction(self, h: float | np.ndarray) -> np.ndarray:
        """H(h) = integral_0^h min(1, zeta/zeta_c)^n d zeta [m]: upright section area / (B p)."""
        h = np.clip(np.asarray(h, dtype=float), 0.0, self.height)
        zc, n = self.chine_height, self.section_exponent
        below = zc / (n + 1.0) * (np.minimum(h, zc) / zc) ** (n + 1.0)
        return below + np.maximum(h - zc, 0.0)

    def _section_first_moment(self, h: float) -> float:
        """integral_0^h zeta * min(1, zeta/zeta_c)^n d zeta [m^2]."""
        zc, n = self.chine_height, self.section_exponent
        hb = min(h, zc)
        below = zc ** 2 / (n + 2.0) * (hb / zc) ** (n + 2.0)
        above = 0.5 * (h ** 2 - zc ** 2) if h > zc else 0.0
        return below + above

    def _planform_moment(self, k: int, power: int = 1) -> float:
        """integral_{-1}^{1} xi^k p(xi)^power d xi (exact polynomial integral)."""
        poly = np.polynomial.Polynomial(self.planform) ** power * np.polynomial.Polynomial([0] * k + [1])
        integ = poly.integ()
        return float(integ(1.0) - integ(-1.0))

    # -- closed-form upright properties (waterline ``h`` above the keel) ------
    def upright_volume(self, h: float) -> float:
        """Immersed volume [m^3] when upright with the waterline h above the keel."""
        half = 0.5 * self.length
        return len(self.y_centers) * self.beam * half * self._planform_moment(0) * float(
            self.section_area_fraction(h))

    def upright_draft(self, volume: float) -> float:
        """Waterline height above the keel [m] that displaces ``volume`` [m^3] (bisection)."""
        if not 0 < volume < self.upright_volume(self.height):
            raise ValueError(f"displacement {volume!r} m^3 does not fit the hull "
                             f"(0 .. {self.upright_volume(self.height):.4g} m^3)")
        lo, hi = 0.0, self.height
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.upright_volume(mid) < volume else (lo, mid)
        return 0.5 * (lo + hi)

    def upright_properties(self, h: float) -> dict[str, float]:
        """Closed-form upright hydrostatics at waterline height h above the keel.

        Returns volume [m^3], centre of buoyancy (x_b, z_b) [m, body], waterplane
        area [m^2], centre of flotation x_f [m, body], and the waterplane second
        moments I_T (about the centreline) and I_L (about x_f) [m^4]. Requires the
        waterline at or above the chine (vertical sides), as at any sane design draft.
        """
        if h < self.chine_height:
            raise ValueError(f"waterline {h:.4g} m is below the chine {self.chine_height} m")
        half, B, npont = 0.5 * self.length, self.beam, len(self.y_centers)
        p0, p1, p2 = (self._planform_moment(k) for k in range(3))
        volume = self.upright_volume(h)
        area = npont * B * half * p0
        x_f = self.x_center + half * p1 / p0
        # the planform acts on every layer alike, so x_b equals x_f
        z_b = self.keel_z + self._section_first_moment(h) / float(self.section_area_fraction(h))
        i_l = npont * B * half ** 3 * p2 - area * (x_f - self.x_center) ** 2
        local = npont * B ** 3 * half * self._planform_moment(0, power=3) / 12.0
        i_t = local + B * half * p0 * sum(y * y for y in self.y_centers)
        return {"volume": volume, "x_b": x_f, "z_b": z_b, "area": area, "x_f": x_f,
                "I_T": i_t, "I_L": i_l}

    # -- volume elements -----------------------------------------------------
    def elements(self, n_x: int = 20, n_y: int = 4, n_z: int = 12) -> tuple[np.ndarray, ...]:
        """Small boxes filling the hull: centres (N,3) [m], volumes (N,) [m^3], sizes (N,3) [m].

        Layer volumes integrate the power-law section exactly, so the upright
        volume of the element set equals :meth:`upright_volume` at layer boundaries.
        """
        dx = self.length / n_x
        xs = self.x_center - 0.5 * self.length + (np.arange(n_x) + 0.5) * dx
        width = self.beam * self.planform_at(2.0 * (xs - self.x_center) / self.length)
        # layers finer below the chine, where the section changes shape
        n_low = max(2, n_z // 3) if self.chine_height < self.height else 0
        edges = np.unique(np.concatenate([
            np.linspace(0.0, self.chine_height, n_low + 1),
            np.linspace(self.chine_height, self.height, max(1, n_z - n_low) + 1)]))
        area_frac = np.diff(self.section_area_fraction(edges))      # integral of the shape factor
        dz = np.diff(edges)
        mean_shape = area_frac / dz                                  # layer's mean breadth factor
        zc = self.keel_z + 0.5 * (edges[:-1] + edges[1:])
        centres, vols, sizes = [], [], []
        frac = (np.arange(n_y) + 0.5) / n_y - 0.5
        for y0 in self.y_centers:
            b = width[:, None] * mean_shape[None, :]                  # (n_x, n_layers)
            X = np.broadcast_to(xs[:, None, None], (n_x, zc.size, n_y))
            Y = y0 + b[:, :, None] * frac[None, None, :]
            Z = np.broadcast_to(zc[None, :, None], X.shape)
            centres.append(np.stack([X, Y, Z], axis=-1).reshape(-1, 3))
            vols.append(np.broadcast_to((b * dx * dz[None, :] / n_y)[:, :, None], X.shape).ravel())
            sz = np.stack([np.full(X.shape, dx), np.broadcast_to((b / n_y)[:, :, None], X.shape),
                           np.broadcast_to(dz[None, :, None], X.shape)], axis=-1)
            sizes.append(sz.reshape(-1, 3))
        return np.concatenate(centres), np.concatenate(vols), np.concatenate(sizes)

    def bounding_radius(self) -> float:
        """Largest distance of the hull from the body origin [m] (a bound for the table's z range)."""
        c, _, s = self.elements(n_x=8, n_y=2, n_z=4)
        return float(np.max(np.linalg.norm(np.abs(c) + 0.5 * s, axis=1)))


def immersed_moments(centres: np.ndarray, vols: np.ndarray, sizes: np.ndarray,
                     z0: np.ndarray, roll: float, pitch: float) -> np.ndarray:
    """Immersed volume and its first moment for origin heights z0 at one tilt.

    Returns (len(z0), 4): [V, Sx, Sy, Sz] with V [m^3] and S = integral of r dV
    over the immersed part [m^4], r in body coordinates. Each element counts the
    fraction of its vertical extent below the still water plane (z = 0 world),
    a linear ramp that is exact for an upright box and smooth when tilted.
    """
    up = up_in_body(roll, pitch)
    ez = centres @ up                                    # element height above the origin
    extent = np.abs(sizes) @ np.abs(up)                  # element's vertical extent
    frac = np.clip(0.5 - (np.asarray(z0, dtype=float)[:, None] + ez[None, :]) / extent[None, :], 0.0, 1.0)
    weights = np.column_stack([vols, vols[:, None] * centres])
    return frac @ weights


@dataclass(frozen=True, eq=False)
class HydrostaticTable:
    """[V, Sx, Sy, Sz] tabulated on a regular (z0, roll, pitch) grid, read by trilinear interpolation.

    ``flat`` is a compact array of doubles (fast scalar indexing in the physics step) laid out
    as ((iz * n_roll + iroll) * n_pitch + ipitch) * 4 + channel.
    """

    z_min: float
    dz: float
    n_z: int
    roll_max: float
    roll_step: float
    n_roll: int
    pitch_max: float
    pitch_step: float
    n_pitch: int
    flat: array.array

    def lookup(self, z0: float, roll: float, pitch: float) -> tuple[float, float, float, float]:
        """(V, Sx, Sy, Sz) at origin height z0 [m], roll and pitch [rad] (clamped to the table)."""
        return trilinear(self.as_tuple(), z0, roll, pitch)

    def as_tuple(self) -> tuple:
        """The scalars :func:`trilinear` needs, in its order."""
        return (self.z_min, 1.0 / self.dz, self.n_z, self.roll_max, 1.0 / self.roll_step, self.n_roll,
                self.pitch_max, 1.0 / self.pitch_step, self.n_pitch, self.flat)


def trilinear(tab: tuple, z0: float, roll: float, pitch: float) -> tuple[float, float, float, float]:
    """Trilinear interpolation in a :class:`HydrostaticTable` given as ``as_tuple()`` (plain floats)."""
    z_min, inv_dz, n_z, r_max, inv_dr, n_r, p_max, inv_dp, n_p, flat = tab
    fz = (z0 - z_min) * inv_dz
    if fz < 0.0:
        fz = 0.0
    elif fz > n_z - 1.000001:
        fz = n_z - 1.000001
    iz = int(fz)
    tz = fz - iz
    fr = (roll + r_max) * inv_dr
    if fr < 0.0:
        fr = 0.0
    elif fr > n_r - 1.000001:
        fr = n_r - 1.000001
    ir = int(fr)
    tr = fr - ir
    fp = (pitch + p_max) * inv_dp
    if fp < 0.0:
        fp = 0.0
    elif fp > n_p - 1.000001:
        fp = n_p - 1.000001
    ip = int(fp)
    tp = fp - ip
    # corner indices (channels of a grid point are contiguous) and weights, unrolled for speed
    sr = 4 * n_p
    sz = sr * n_r
    k0 = iz * sz + ir * sr + ip * 4
    k1 = k0 + 4
    k2 = k0 + sr
    k3 = k2 + 4
    k4 = k0 + sz
    k5 = k4 + 4
    k6 = k4 + sr
    k7 = k6 + 4
    uz, ur, up = 1.0 - tz, 1.0 - tr, 1.0 - tp
    a = uz * ur
    b = uz * tr
    c = tz * ur
    d = tz * tr
    w0, w1, w2, w3 = a * up, a * tp, b * up, b * tp
    w4, w5, w6, w7 = c * up, c * tp, d * up, d * tp
    f = flat
    return (w0 * f[k0] + w1 * f[k1] + w2 * f[k2] + w3 * f[k3]
            + w4 * f[k4] + w5 * f[k5] + w6 * f[k6] + w7 * f[k7],
            w0 * f[k0 + 1] + w1 * f[k1 + 1] + w2 * f[k2 + 1] + w3 * f[k3 + 1]
            + w4 * f[k4 + 1] + w5 * f[k5 + 1] + w6 * f[k6 + 1] + w7 * f[k7 + 1],
            w0 * f[k0 + 2] + w1 * f[k1 + 2] + w2 * f[k2 + 2] + w3 * f[k3 + 2]
            + w4 * f[k4 + 2] + w5 * f[k5 + 2] + w6 * f[k6 + 2] + w7 * f[k7 + 2],
            w0 * f[k0 + 3] + w1 * f[k1 + 3] + w2 * f[k2 + 3] + w3 * f[k3 + 3]
            + w4 * f[k4 + 3] + w5 * f[k5 + 3] + w6 * f[k6 + 3] + w7 * f[k7 + 3])


#: Hulls whose tables are kept in a process: a table is a few MB, and a sweep uses one or two boats.
TABLE_CACHE_SIZE = 8
#: Environment variable naming the directory of the tables kept between processes ("" = none).
CACHE_DIR_VARIABLE = "ASVSIM_CACHE_DIR"


# A trial start would otherwise pay the build (~1-2 s; a sweep worker runs many trials):
# the table is a pure function of the arguments (a frozen geometry and numbers), so it
# is built once per hull and grid per process and shared read-only. build_table.cache_info()
# counts the builds (misses) and the reuses (hits).
@functools.lru_cache(maxsize=TABLE_CACHE_SIZE)
def build_table(geom: PontoonGeometry, dz: float = 0.02, roll_max_deg: float = 90.0,
                roll_step_deg: float = 3.0, pitch_max_deg: float = 60.0,
                pitch_step_deg: float = 3.0) -> HydrostaticTable:
    """Tabulate [V, S] for ``geom`` (cached per geometry and grid, in the process and on disk).

    The z0 range spans the hull's bounding radius, so the table holds the fully
    emerged (V = 0) and fully immersed states at its ends and clamping in z0 is
    exact. Roll covers +-90 degrees (on its beam ends) and pitch +-60 degrees;
    the simulator stops with an error before leaving that range. A lone process
    (one trial, a sweep worker) reads a table an earlier process computed from
    :func:`table_cache_dir`, bit for bit the same as building it again.
    """
    radius = geom.bounding_radius()
    n_z = math.ceil(2 * radius / dz) + 1
    z = -radius + dz * np.arange(n_z)
    roll_max, pitch_max = math.radians(roll_max_deg), math.radians(pitch_max_deg)
    n_roll = round(2 * roll_max / math.radians(roll_step_deg)) + 1
    n_pitch = round(2 * pitch_max / math.radians(pitch_step_deg)) + 1
    roll_step, pitch_step = 2 * roll_max / (n_roll - 1), 2 * pitch_max / (n_pitch - 1)
    grid = (dz, roll_max_deg, roll_step_deg, pitch_max_deg, pitch_step_deg)
    stored = _stored_path(geom, grid)
    data = _load(stored, (n_z, n_roll, n_pitch, 4))
    if data is None:
        data = _tabulate(geom, z, (roll_max, roll_step, n_roll), (pitch_max, pitch_step, n_pitch))
        _store(stored, data)
    return HydrostaticTable(z_min=float(z[0]), dz=dz, n_z=n_z, roll_max=roll_max, roll_step=roll_step,
                            n_roll=n_roll, pitch_max=pitch_max, pitch_step=pitch_step, n_pitch=n_pitch,
                            flat=_doubles(data))


def _doubles(data: np.ndarray) -> array.array:
    """``data`` as a flat array of doubles, C order (from its bytes: element by element is slow)."""
    flat = array.array("d")
    flat.frombytes(np.ascontiguousarray(data, dtype=np.float64).tobytes())
    return flat


def _tabulate(geom: PontoonGeometry, z: np.ndarray, rolls: tuple, pitches: tuple) -> np.ndarray:
    """(n_z, n_roll, n_pitch, 4) [V, S] at origin heights ``z`` and (max, step, count) of roll and pitch."""
    (roll_max, roll_step, n_roll), (pitch_max, pitch_step, n_pitch) = rolls, pitches
    centres, vols, sizes = geom.elements()
    data = np.empty((len(z), n_roll, n_pitch, 4))
    full = np.concatenate([[vols.sum()], vols @ centres])           # fully immersed [V, S]
    mirrored = sorted(geom.y_centers) == sorted(-y for y in geom.y_centers)
    for i in range(n_roll):
        roll = -roll_max + i * roll_step
        if mirrored and i > n_roll // 2:
            # port/starboard mirror image: V, Sx, Sz even in roll, Sy odd
            data[:, i] = data[:, n_roll - 1 - i] * np.array([1.0, 1.0, -1.0, 1.0])
            continue
        for j in range(n_pitch):
            pitch = -pitch_max + j * pitch_step
            up = up_in_body(roll, pitch)
            heights = centres @ up
            reach = np.abs(sizes) @ np.abs(up)
            # only origin heights where some element straddles the water need the sum
            lo = np.searchsorted(z, -np.max(heights + reach), side="left")
            hi = np.searchsorted(z, -np.min(heights - reach), side="right")
            data[:lo, i, j] = full
            data[hi:, i, j] = 0.0
            if hi > lo:
                data[lo:hi, i, j] = immersed_moments(centres, vols, sizes, z[lo:hi], roll, pitch)
    return data


def table_cache_dir() -> Path | None:
    """Directory of the tables kept between processes, or None if that is switched off.

    ``$ASVSIM_CACHE_DIR/hydrostatics`` if the variable is set (to "" for none), else
    ``$XDG_CACHE_HOME/asvsim/hydrostatics`` (``~/.cache`` when XDG_CACHE_HOME is unset).
    """
    chosen = os.environ.get(CACHE_DIR_VARIABLE)
    if chosen is not None:
        return Path(chosen) / "hydrostatics" if chosen else None
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "asvsim" / "hydrostatics"


def _stored_path(geom: PontoonGeometry, grid: tuple) -> Path | None:
    """The file of this hull's table on this grid, named by everything its numbers depend on.

    The key hashes the geometry and grid (repr: exact floats), numpy's version (its BLAS
    does the sums) and the source of the code that computes the table, so that a change
    to any of them builds a new table instead of reading a stale one.
    """
    folder = table_cache_dir()
    if folder is None:
        return None
    key = hashlib.sha256(repr((geom, grid, np.__version__)).encode())
    for source in (__file__, frames.__file__):
        key.update(Path(source).read_bytes())
    return folder / f"{key.hexdigest()[:40]}.npy"


def _load(path: Path | None, shape: tuple) -> np.ndarray | None:
    """The stored table at ``path`` if it is whole and has ``shape``; None to build it instead."""
    if path is None:
        return None
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):   # absent, unreadable or not an .npy: build it
        return None
    if data.shape != shape or data.dtype != np.float64 or not np.isfinite(data).all():
        return None
    return data


def _store(path: Path | None, data: np.ndarray) -> None:
    """Keep ``data`` at ``path`` for later processes (atomically); a read-only cache is no error."""
    if path is None:
        return
    buffer = io.BytesIO()
    np.save(buffer, data, allow_pickle=False)
    try:
        atomic_write_bytes(path, buffer.getvalue())
    except OSError as exc:
        _log.info("hydrostatics table not kept in %s: %s", path.parent, exc)
