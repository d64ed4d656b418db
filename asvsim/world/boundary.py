"""A lake's boundary from the user's files: a GeoJSON polygon or a QGroundControl ``.plan`` geofence.

Rings are held in WGS84 degrees as (n, 2) arrays of (lat, lon), open (the first vertex is not
repeated). GeoJSON stores positions as [lon, lat] (RFC 7946) and a ``.plan`` geofence as
[lat, lon]; both are read into the same :class:`Boundary`. Each polygon is an outer ring and
its holes (islands). Inside means the even-odd rule over every ring, so a hole's inside is
land. Every error is a WorldError naming the file and the problem: no polygon, a latitude or
longitude out of range, fewer than 3 vertices, a self-intersecting ring.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvsim.core.geo import LocalFrame
from asvsim.errors import WorldError


@dataclass(frozen=True, eq=False)
class Boundary:
    """Water polygons: ``polygons`` is a tuple of (outer ring, *holes), each ring (n, 2) (lat, lon) [deg]."""

    polygons: tuple[tuple[np.ndarray, ...], ...]
    source: str = "boundary"

    def rings(self) -> list[np.ndarray]:
        """Every ring (outer rings and holes), (n, 2) (lat, lon) [deg]."""
        return [ring for polygon in self.polygons for ring in polygon]

    def local_rings(self, frame: LocalFrame) -> list[np.ndarray]:
        """Every ring in the local ENU frame: (n, 2) (east, north) [m]."""
        out = []
        for ring in self.rings():
            e, n, _ = frame.to_enu(ring[:, 0], ring[:, 1], np.zeros(len(ring)))
            out.append(np.column_stack([e, n]))
        return out

    def contains(self, frame: LocalFrame, x, y) -> np.ndarray:
        """True where ENU (x, y) [m] is inside the water (even-odd rule over every ring)."""
        return inside_rings(self.local_rings(frame), x, y)

    def geojson_geometry(self) -> dict:
        """The boundary as a GeoJSON MultiPolygon (closed rings, [lon, lat])."""
        return {"type": "MultiPolygon",
                "coordinates": [[_closed(ring[:, ::-1]).tolist() for ring in polygon]
                                for polygon in self.polygons]}


def _closed(ring: np.ndarray) -> np.ndarray:
    return np.vstack([ring, ring[:1]])


def inside_rings(rings: list[np.ndarray], x, y) -> np.ndarray:
    """Even-odd point-in-polygon over ``rings`` ((n, 2) each, same units as x, y); arrays broadcast."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    inside = np.zeros(np.broadcast(x, y).shape, dtype=bool)
    for ring in rings:
        xa, ya = ring[:, 0], ring[:, 1]
        xb, yb = np.roll(xa, -1), np.roll(ya, -1)
        for x0, y0, x1, y1 in zip(xa, ya, xb, yb):
            # A horizontal ray to +x crosses the edge when y lies in [y0, y1) (half-open: a vertex counts once).
            straddles = (y0 <= y) != (y1 <= y)
            if y1 != y0:
                x_cross = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
                inside ^= straddles & (x < x_cross)
    return inside


def _segments_cross(p: np.ndarray, q: np.ndarray, r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Whether segment p-q properly crosses or touches each segment r[k]-s[k] (orientation test)."""
    def orient(a, b, c):
        return np.sign((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                       - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))
    o1, o2 = orient(p, q, r), orient(p, q, s)
    o3, o4 = orient(r, s, p), orient(r, s, q)
    return (o1 != o2) & (o3 != o4)


def check_simple(ring: np.ndarray, where: str) -> None:
    """WorldError naming ``where`` if the ring has a repeated vertex or two non-adjacent edges meet."""
    n = len(ring)
    start, end = ring, np.roll(ring, -1, axis=0)
    for i in range(n):
        # Edges i and j are adjacent when j is i-1, i or i+1 (mod n); test the others.
        j = np.array([k for k in range(i + 2, n) if not (i == 0 and k == n - 1)], dtype=int)
        if j.size and np.any(_segments_cross(start[i], end[i], start[j], end[j])):
            k = int(j[np.argmax(_segments_cross(start[i], end[i], start[j], end[j]))])
            raise WorldError(f"{where}: the polygon intersects itself (edge {i} crosses edge {k})")


def _ring(coords, where: str, lon_first: bool) -> np.ndarray:
    try:
        arr = np.asarray(coords, dtype=float)
    except (TypeError, ValueError):
        raise WorldError(f"{where}: coordinates are not numbers") from None
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise WorldError(f"{where}: a ring must be a list of positions, got shape {arr.shape}")
    arr = arr[:, 1::-1] if lon_first else arr[:, :2]
    if len(arr) > 1 and np.array_equal(arr[0], arr[-1]):
        arr = arr[:-1]
    if len(arr) < 3:
        raise WorldError(f"{where}: a ring needs at least 3 distinct vertices, got {len(arr)}")
    bad_lat = ~((arr[:, 0] >= -90) & (arr[:, 0] <= 90))
    bad_lon = ~((arr[:, 1] >= -180) & (arr[:, 1] <= 180))
    if bad_lat.any() or bad_lon.any():
        k = int(np.argmax(bad_lat | bad_lon))
        raise WorldError(f"{where}: vertex {k} (lat {arr[k, 0]:g}, lon {arr[k, 1]:g}) is out of range "
                         "(latitude -90..90, longitude -180..180; are the columns swapped?)")
    check_simple(arr[:, ::-1], where)
    return arr


def _geojson_polygons(obj, where: str) -> list[list]:
    """The Polygon coordinate arrays in a GeoJSON object (FeatureCollection, Feature, geometry)."""
    kind = obj.get("type") if isinstance(obj, dict) else None
    if kind == "FeatureCollection":
        return [p for feature in obj.get("features", []) for p in _geojson_polygons(feature, where)]
    if kind == "Feature":
        return _geojson_polygons(obj.get("geometry") or {}, where)
    if kind == "Polygon":
        return [obj.get("coordinates", [])]
    if kind == "MultiPolygon":
        return list(obj.get("coordinates", []))
    return []


def read_geojson(path: Path) -> Boundary:
    """Every Polygon / MultiPolygon in a GeoJSON file ([lon, lat] positions, WGS84)."""
    data = _read_json(path)
    polygons = _geojson_polygons(data, str(path))
    if not polygons:
        raise WorldError(f"{path}: no Polygon or MultiPolygon geometry in the GeoJSON")
    return Boundary(tuple(tuple(_ring(ring, f"{path}, polygon {i}", lon_first=True) for ring in poly)
                          for i, poly in enumerate(polygons)), source=str(path))


def read_plan_geofence(path: Path) -> Boundary:
    """The inclusion polygons of a QGroundControl ``.plan`` file's ``geoFence`` ([lat, lon] vertices).

    Exclusion polygons become holes of the first inclusion polygon (islands).
    """
    data = _read_json(path)
    fence = data.get("geoFence") if isinstance(data, dict) else None
    entries = fence.get("polygons", []) if isinstance(fence, dict) else []
    if not entries:
        raise WorldError(f"{path}: the .plan has no geofence polygon (geoFence.polygons is missing or empty)")
    rings = [(bool(e.get("inclusion", True)),
              _ring(e.get("polygon", []), f"{path}, geoFence polygon {i}", lon_first=False))
             for i, e in enumerate(entries)]
    outers = [ring for inclusion, ring in rings if inclusion]
    holes = [ring for inclusion, ring in rings if not inclusion]
    if not outers:
        raise WorldError(f"{path}: the .plan's geofence has no inclusion polygon")
    polygons = [(outers[0], *holes)] + [(ring,) for ring in outers[1:]]
    return Boundary(tuple(polygons), source=str(path))


def _read_json(path: Path):
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise WorldError(f"{path}: boundary file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise WorldError(f"{path}: not a readable JSON file ({exc})") from None


def read_boundary(path: str | Path) -> Boundary:
    """A boundary from a ``.plan`` (its geofence) or a GeoJSON file (``.geojson``/``.json``)."""
    path = Path(path)
    if path.suffix.lower() == ".plan":
        return read_plan_geofence(path)
    return read_geojson(path)
