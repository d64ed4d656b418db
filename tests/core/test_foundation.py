"""Shared infrastructure: config loading, random streams, atomic files, geodesy, bathymetry grid."""

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pytest

from asvsim.world.bathymetry import Bathymetry
from asvsim.errors import ConfigError
from asvsim.core.config import bounds, dumps_toml, from_mapping, load_toml, to_mapping
from asvsim.core.geo import Datum, LocalFrame
from asvsim.core.io import atomic_write_text
from asvsim.core.rng import stream


@dataclass(frozen=True)
class Inner:
    gain: float = field(default=1.0, metadata=bounds(gt=0))
    mode: Literal["a", "b"] = "a"


@dataclass(frozen=True)
class Outer:
    name: str = "x"
    steps: int = field(default=3, metadata=bounds(ge=1))
    inner: Inner = Inner()
    pair: tuple[float, float] = (0.0, 1.0)


def test_config_builds_nested_and_names_bad_keys(tmp_path):
    cfg = from_mapping(Outer, {"steps": 5, "inner": {"gain": 2}, "pair": [1, 2]})
    assert cfg == Outer(steps=5, inner=Inner(gain=2.0), pair=(1.0, 2.0))
    with pytest.raises(ConfigError, match=r"inner\.gian"):
        from_mapping(Outer, {"inner": {"gian": 2}})
    with pytest.raises(ConfigError, match=r"inner\.gain.*> 0"):
        from_mapping(Outer, {"inner": {"gain": -1}})
    with pytest.raises(ConfigError, match=r"inner\.mode"):
        from_mapping(Outer, {"inner": {"mode": "c"}})
    with pytest.raises(ConfigError, match=r"steps.*integer"):
        from_mapping(Outer, {"steps": 1.5})
    with pytest.raises(ConfigError, match=r"inner\.gain.*finite"):
        from_mapping(Outer, {"inner": {"gain": float("nan")}})
    path = tmp_path / "c.toml"
    path.write_text(dumps_toml(to_mapping(cfg)))
    assert load_toml(Outer, path) == cfg
    path.write_text("steps = [")
    with pytest.raises(ConfigError, match="c.toml"):
        load_toml(Outer, path)


def test_streams_are_keyed_by_name_not_order():
    a1 = stream(7, "sensors.imu").normal(size=5)
    stream(7, "sensors.gnss").normal(size=5)
    a2 = stream(7, "sensors.imu").normal(size=5)
    np.testing.assert_array_equal(a1, a2)
    assert not np.allclose(stream(7, "sensors.gnss").normal(size=5), a1)
    assert not np.allclose(stream(8, "sensors.imu").normal(size=5), a1)
    with pytest.raises(ValueError, match="seed"):
        stream(-1, "x")


def test_atomic_write_leaves_no_temp_files(tmp_path):
    target = tmp_path / "sub" / "a.txt"
    atomic_write_text(target, "hello")
    assert target.read_text() == "hello"
    assert [p.name for p in target.parent.iterdir()] == ["a.txt"]


def test_local_frame_matches_spherical_approximation_and_round_trips():
    frame = LocalFrame(Datum(34.0882, -117.8092))
    lat, lon = 34.0892, -117.8082
    e, n, u = frame.to_enu(lat, lon, 0.0)
    # Independent small-offset check: meridian and prime-vertical radii of curvature of WGS84.
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    phi = np.radians(34.0882)
    rn = a / np.sqrt(1 - e2 * np.sin(phi) ** 2)
    rm = a * (1 - e2) / (1 - e2 * np.sin(phi) ** 2) ** 1.5
    assert e == pytest.approx(np.radians(0.001) * rn * np.cos(phi), rel=2e-4)
    assert n == pytest.approx(np.radians(0.001) * rm, rel=2e-4)
    lat2, lon2, _ = frame.to_geodetic(e, n, u)
    assert lat2 == pytest.approx(lat, abs=1e-10) and lon2 == pytest.approx(lon, abs=1e-10)
    with pytest.raises(ValueError, match="lat0"):
        Datum(95.0, 0.0)


def test_bathymetry_interpolates_bilinearly_and_fences_land():
    x = np.array([0.0, 1.0, 2.0])
    y = np.array([0.0, 2.0])
    depth = np.array([[1.0, 2.0, np.nan], [3.0, 4.0, 5.0]])
    bathy = Bathymetry(x, y, depth)
    assert bathy.depth_at(0.5, 1.0) == pytest.approx(2.5)
    assert np.isnan(bathy.depth_at(1.5, 1.0))  # stencil touches land
    assert np.isnan(bathy.depth_at(-0.1, 0.0))  # outside the grid
    assert bathy.in_water(0.2, 0.2) and not bathy.in_water(5.0, 0.0)
    with pytest.raises(ValueError, match="shape"):
        Bathymetry(x, y, depth.T)
    with pytest.raises(ValueError, match="all NaN"):
        Bathymetry(x, y, np.full((2, 3), np.nan))


def test_atomic_write_gives_usual_permissions(tmp_path):
    import os
    umask = os.umask(0)
    os.umask(umask)
    target = atomic_write_text(tmp_path / "b.txt", "x")
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_non_finite_numbers_are_rejected_even_without_declared_bounds():
    from asvsim.core.config import check_bounds

    with pytest.raises(ConfigError, match=r"pair\[1\].*finite"):
        from_mapping(Outer, {"pair": [0.0, float("inf")]})
    with pytest.raises(ConfigError, match=r"pair.*finite"):
        check_bounds(Outer(pair=(float("nan"), 1.0)))
    check_bounds(Outer())  # the defaults are valid


def test_configs_built_in_code_get_their_types_checked():
    import numpy as np

    from asvsim.core.config import check_bounds

    with pytest.raises(ConfigError, match=r"inner_gain|gain.*number"):
        check_bounds(Inner(gain="4"))
    with pytest.raises(ConfigError, match=r"gain.*number"):
        check_bounds(Inner(gain=True))
    with pytest.raises(ConfigError, match=r"gain.*finite"):
        check_bounds(Inner(gain=np.float32("nan")))
    check_bounds(Inner(gain=np.float32(2.0)))  # numpy scalars are numbers


def test_json_results_are_strict_with_null_for_undefined_numbers(tmp_path):
    """summary.json and the other JSON results: NaN and infinities become null (strict JSON,
    which other readers accept), numpy scalars plain numbers; the rest is kept as it is."""
    import json
    import math

    from asvsim.core.io import atomic_write_json

    path = atomic_write_json(tmp_path / "s.json", {"nmse": math.nan, "top": [np.float64(np.inf), -math.inf],
                                                   "n": np.int64(3), "x": (0.5, None), "ok": True})
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"nmse": None, "top": [None, None], "n": 3, "x": [0.5, None], "ok": True}
