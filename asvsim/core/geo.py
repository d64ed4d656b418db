"""Geodetic <-> local ENU conversion about a world's datum, via PROJ (pyproj).

PROJ's ``topocentric`` conversion is exact on the WGS84 ellipsoid (no flat-earth
approximation), which keeps GNSS positions honest to the millimetre over a lake.
Latitude and longitude are in degrees at this edge; heights in metres above the
ellipsoid; local coordinates in metres east, north and up of the datum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pyproj import Transformer

WGS84 = "WGS84"


@dataclass(frozen=True)
class Datum:
    """Origin of a world's local ENU frame: latitude, longitude (degrees), height (m)."""

    lat0: float
    lon0: float
    h0: float = 0.0

    def __post_init__(self) -> None:
        for name in ("lat0", "lon0", "h0"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"datum {name} must be finite, got {value!r}")
        if not -90.0 < self.lat0 < 90.0:
            raise ValueError(f"datum lat0 must be in (-90, 90) degrees, got {self.lat0}")
        if not -180.0 <= self.lon0 <= 180.0:
            raise ValueError(f"datum lon0 must be in [-180, 180] degrees, got {self.lon0}")


@dataclass(frozen=True)
class LocalFrame:
    """The local ENU frame at ``datum``; converts WGS84 geodetic <-> ENU metres."""

    datum: Datum
    _transformer: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Imported here, not at the top: a config that names the datum (asvsim.navigation.config)
        # must not pay pyproj's import.
        from pyproj import Transformer

        d = self.datum
        pipeline = (
            "+proj=pipeline +step +proj=axisswap +order=2,1 "
            "+step +proj=unitconvert +xy_in=deg +xy_out=rad "
            "+step +proj=cart +ellps=WGS84 "
            f"+step +proj=topocentric +ellps=WGS84 +lat_0={d.lat0!r} +lon_0={d.lon0!r} +h_0={d.h0!r}"
        )
        object.__setattr__(self, "_transformer", Transformer.from_pipeline(pipeline))

    def to_enu(self, lat, lon, h=0.0):
        """WGS84 (lat, lon in degrees, h in m) -> (east, north, up) in metres.

        Scalars in give floats out (the GNSS hot path); arrays in give arrays out.
        """
        return self._transformer.transform(*_as_floats_or_arrays(lat, lon, h))

    def to_geodetic(self, east, north, up=0.0):
        """(east, north, up) in metres -> WGS84 (lat, lon in degrees, h in m)."""
        return self._transformer.transform(*_as_floats_or_arrays(east, north, up),
                                           direction="INVERSE")


def _as_floats_or_arrays(*values):
    """Plain floats when every value is a scalar (pyproj is ~7x faster on them), else float arrays."""
    if all(isinstance(v, (int, float, np.floating, np.integer)) for v in values):
        return tuple(float(v) for v in values)
    return tuple(np.asarray(v, dtype=float) for v in values)
