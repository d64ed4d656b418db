"""Mission files for real boats and GIS: QGroundControl ``.plan``, MAVLink WPL, GeoJSON, GPX, GeoTIFF.

Each writer takes a :class:`Route` (waypoints in WGS84 degrees, the home position, the geofence)
and returns the file's text (a ``.plan``'s geofence is read back by asvsim.world.boundary).
Coordinates are written with 10 decimals of a degree (about 0.01 mm) in WPL and GPX, and as
exact float reprs in JSON.

QGroundControl ``.plan`` (its documented JSON format, version 1): mission items are
``SimpleItem`` MAV_CMD_NAV_WAYPOINT (command 16) in MAV_FRAME_GLOBAL_RELATIVE_ALT (frame 3) at
altitude 0, firmware ArduPilot (3), vehicle a surface boat (MAV_TYPE_SURFACE_BOAT, 11); the
geofence is the lake's polygons (inclusion) and islands (exclusion); no rally points.
MAVLink WPL (``QGC WPL 110``): tab-separated; line 0 is home, then one line per waypoint.

GeoTIFF maps are written in a CRS centred on the world's datum: PROJ's ellipsoidal
orthographic projection at (lat0, lon0), so ``.npz``/``.csv`` worlds, which have no CRS, export
too. Its easting/northing equal the local ENU frame's east/north to 12 um at 1 km from the datum
and 12 mm at 10 km (measured; the ENU grid lies in the tangent plane), so a map's pixels sit on
the evaluation grid's nodes.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from xml.etree import ElementTree as ET

import numpy as np

from asvsim.core.geo import Datum
from asvsim.core.io import atomic_write_bytes
from asvsim.world.boundary import Boundary

#: MAVLink numbers used in the mission files.
MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_TYPE_SURFACE_BOAT = 11
#: Decimals of a degree in the text formats (1e-10 deg is about 0.01 mm).
DECIMALS = 10
GPX_NS = "http://www.topografix.com/GPX/1/1"


@dataclass(frozen=True, eq=False)
class Route:
    """A route for the boat: ``waypoints`` (k, 2) (lat, lon) [deg], ``home`` (lat, lon) [deg],
    ``fence`` (the lake's polygons), ``cruise_speed`` [m/s]; ``meta`` (k,) dicts of per-waypoint
    properties for GeoJSON (plan_index, sample_index, ...)."""

    waypoints: np.ndarray
    home: tuple[float, float]
    fence: Boundary
    cruise_speed: float
    meta: tuple[dict, ...] = ()


def plan_text(route: Route) -> str:
    """The route as a QGroundControl ``.plan`` file (JSON)."""
    items = [{"AMSLAltAboveTerrain": None, "Altitude": 0, "AltitudeMode": 1, "autoContinue": True,
              "command": MAV_CMD_NAV_WAYPOINT, "doJumpId": k + 1, "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
              "params": [0, 0, 0, None, float(lat), float(lon), 0], "type": "SimpleItem"}
             for k, (lat, lon) in enumerate(route.waypoints)]
    polygons = [{"inclusion": i == 0, "polygon": ring.tolist(), "version": 1}
                for polygon in route.fence.polygons for i, ring in enumerate(polygon)]
    plan = {
        "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
        "geoFence": {"circles": [], "polygons": polygons, "version": 2},
        "mission": {"version": 2, "firmwareType": MAV_AUTOPILOT_ARDUPILOTMEGA,
                    "vehicleType": MAV_TYPE_SURFACE_BOAT, "cruiseSpeed": route.cruise_speed,
                    "hoverSpeed": route.cruise_speed, "globalPlanAltitudeMode": 1,
                    "plannedHomePosition": [float(route.home[0]), float(route.home[1]), 0], "items": items},
        "rallyPoints": {"points": [], "version": 2},
    }
    return json.dumps(plan, indent=4, allow_nan=False) + "\n"


def _deg(value: float) -> str:
    return f"{float(value):.{DECIMALS}f}"


def wpl_text(route: Route) -> str:
    """The route as a MAVLink waypoint file (``QGC WPL 110``; line 0 is home)."""
    def line(seq, current, frame, lat, lon):
        cells = [seq, current, frame, MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, _deg(lat), _deg(lon), "0.000000", 1]
        return "\t".join(str(c) for c in cells)
    lines = ["QGC WPL 110", line(0, 1, MAV_FRAME_GLOBAL, *route.home)]
    lines += [line(k + 1, 0, MAV_FRAME_GLOBAL_RELATIVE_ALT, lat, lon) for k, (lat, lon) in enumerate(route.waypoints)]
    return "\n".join(lines) + "\n"


def geojson_text(route: Route, samples: np.ndarray | None = None) -> str:
    """A GeoJSON FeatureCollection: the route (LineString from home), its waypoints, the samples, the boundary.

    ``samples``: (n, 3) (lat, lon, depth [m]) or None.
    """
    home = [float(route.home[1]), float(route.home[0])]
    coords = [home] + [[float(lon), float(lat)] for lat, lon in route.waypoints]
    features = [{"type": "Feature", "properties": {"kind": "route"},
                 "geometry": {"type": "LineString", "coordinates": coords}},
                {"type": "Feature", "properties": {"kind": "home"},
                 "geometry": {"type": "Point", "coordinates": home}}]
    meta = route.meta or tuple({} for _ in route.waypoints)
    features += [{"type": "Feature", "properties": {"kind": "waypoint", "order": k, **m},
                  "geometry": {"type": "Point", "coordinates": c}}
                 for k, (c, m) in enumerate(zip(coords[1:], meta))]
    if samples is not None:
        features += [{"type": "Feature", "properties": {"kind": "sample", "depth_m": float(d)},
                      "geometry": {"type": "Point", "coordinates": [float(lon), float(lat)]}}
                     for lat, lon, d in samples if math.isfinite(d)]
    features.append({"type": "Feature", "properties": {"kind": "boundary"},
                     "geometry": route.fence.geojson_geometry()})
    return json.dumps({"type": "FeatureCollection", "features": features}, indent=1, allow_nan=False) + "\n"


def gpx_text(route: Route) -> str:
    """The route as GPX 1.1: one ``rte`` of ``rtept`` waypoints (home first is not repeated)."""
    ET.register_namespace("", GPX_NS)
    gpx = ET.Element(f"{{{GPX_NS}}}gpx", {"version": "1.1", "creator": "asvsim"})
    rte = ET.SubElement(gpx, f"{{{GPX_NS}}}rte")
    ET.SubElement(rte, f"{{{GPX_NS}}}name").text = "asvsim route"
    for k, (lat, lon) in enumerate(route.waypoints):
        pt = ET.SubElement(rte, f"{{{GPX_NS}}}rtept", {"lat": _deg(lat), "lon": _deg(lon)})
        ET.SubElement(pt, f"{{{GPX_NS}}}name").text = f"WP{k + 1}"
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(gpx, encoding="unicode") + "\n"


def datum_crs(datum: Datum) -> str:
    """The PROJ string of the GeoTIFF maps' CRS: orthographic (ellipsoidal) at the datum, metres."""
    return f"+proj=ortho +lat_0={datum.lat0!r} +lon_0={datum.lon0!r} +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"


def write_geotiff(path, x: np.ndarray, y: np.ndarray, values: np.ndarray, datum: Datum) -> None:
    """Write a (ny, nx) map on ENU axes x (nx,), y (ny,) [m] as a float64 GeoTIFF (NaN nodata), atomically.

    Pixel centres sit on the grid's nodes; rows run north to south, as GeoTIFF's do.
    """
    from asvsim.world.raster import import_rasterio

    rasterio = import_rasterio()
    from rasterio.io import MemoryFile
    from rasterio.transform import from_origin

    dx, dy = float(x[1] - x[0]), float(y[1] - y[0])
    transform = from_origin(float(x[0]) - dx / 2, float(y[-1]) + dy / 2, dx, dy)
    profile = {"driver": "GTiff", "height": len(y), "width": len(x), "count": 1, "dtype": "float64",
               "crs": rasterio.crs.CRS.from_user_input(datum_crs(datum)), "transform": transform,
               "nodata": math.nan}
    with MemoryFile() as mem:
        with mem.open(**profile) as dst:
            dst.write(np.asarray(values, dtype=float)[::-1], 1)
        atomic_write_bytes(path, mem.read())
