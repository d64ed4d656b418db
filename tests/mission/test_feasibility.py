"""Issue 14, items 2 and 3: a trial that cannot work is refused before it starts, naming the
setting or the world; degenerate worlds are refused or warned about; summary.json is strict
JSON and records a moved default start.

The worlds are small .npz grids (1 m spacing) built here; counts the messages quote are
recomputed by brute force over the grid's cell centres."""

import json
import logging
import math
import os
import re
import resource
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pytest

from asvsim.errors import ConfigError, WorldError
from asvsim.mission.config import PlanningConfig, TrialConfig, load_config
from asvsim.mission.feasibility import DP_SECONDS_PER_GAIN, SLOW_PLAN_S, check_trial
from asvsim.mission.run import run_trial
from asvsim.world.catalogue import load_world
from asvsim.world.geofence import Geofence
from planning import CandidateGrid, grid_memory_bytes
from planning.grid import GRID_BYTES_PER_NODE

GiB = 2**30


def _npz(path, depth, spacing=1.0):
    ny, nx = depth.shape
    np.savez(path, x=np.arange(nx) * spacing, y=np.arange(ny) * spacing, depth=depth)
    return str(path)


@pytest.fixture(scope="module")
def worlds(tmp_path_factory):
    """name -> file: the issue's 10 x 10 m of water in a 100 x 100 m box, an all-zero and a
    constant field, 1 x 1 m of water, and a ring of water around a land block at the centre."""
    root = tmp_path_factory.mktemp("worlds")
    small = np.full((101, 101), np.nan)
    small[45:56, 45:56] = 5.0
    tiny = np.full((101, 101), np.nan)
    tiny[50:52, 50:52] = 5.0
    ring = np.full((41, 41), 3.0) + np.linspace(0, 2, 41)[None, :]
    ring[15:26, 15:26] = np.nan
    return {"small": _npz(root / "small.npz", small), "tiny": _npz(root / "tiny.npz", tiny),
            "zero": _npz(root / "zero.npz", np.zeros((31, 31))),
            "constant": _npz(root / "constant.npz", np.full((31, 31), 4.0)),
            "ring": _npz(root / "ring.npz", ring)}


def _check(world, platform="kinematic", memory_bytes=64 * GiB, **kw):
    cfg = TrialConfig(world=world, platform=platform, samples=50, **kw)
    return check_trial(cfg, load_world(world), memory_bytes=memory_bytes)


def _free_cells(world_name, shape):
    """Brute force: cell centres of the (ny, nx) grid over the box that lie in water."""
    b = load_world(world_name).bathymetry
    xmin, xmax, ymin, ymax = b.bounds
    ny, nx = shape
    xs = xmin + (np.arange(nx) + 0.5) * (xmax - xmin) / nx
    ys = ymin + (np.arange(ny) + 0.5) * (ymax - ymin) / ny
    return int(sum(bool(b.in_water(x, y)) for x in xs for y in ys))


def test_informative_on_a_small_pond_names_n_waypoints_and_the_free_cells(worlds):
    free = _free_cells(worlds["small"], (12, 12))
    assert 0 < free < 10
    with pytest.raises(ConfigError) as info:
        _check(worlds["small"])
    message = str(info.value)
    assert "planning.n_waypoints = 10" in message and f"the {free} cells" in message
    assert f"at most {free}" in message
    # The count is the cause: as many waypoints as cells is a route.
    assert _check(worlds["small"], planning=PlanningConfig(n_waypoints=free)).planner is not None


def test_lawnmower_high_on_a_small_pond_is_refused_within_seconds_naming_the_margin(worlds):
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"planning\.lawnmower_margin_m = 5 m"):
        _check(worlds["small"], planner="lawnmower-high")
    assert time.perf_counter() - t0 < 30  # was 487 s before the check (the issue)


@pytest.mark.parametrize("shape, n, key", [((1, 1), 10, "planning.n_waypoints = 10"),
                                           ((1, 1), 1, None)])
def test_a_one_cell_grid_is_refused_unless_one_waypoint_fits(worlds, shape, n, key):
    planning = PlanningConfig(grid_shape=shape, n_waypoints=n)
    if key is None:  # the grid's one centre is lake water: one waypoint is a route
        assert _check("lake", planning=planning).planner.grid.size == 1
        return
    with pytest.raises(ConfigError, match=key):
        _check("lake", planning=planning)


def test_a_grid_with_no_cell_on_water_names_grid_shape(worlds):
    with pytest.raises(ConfigError, match=r"planning\.grid_shape = \[12, 12\] .*: no candidate"):
        _check(worlds["tiny"])  # 1 m x 1 m of water: no centre of the 12 x 12 grid falls in it


def test_a_fine_grid_warns_with_the_dp_cost_or_is_refused_when_memory_is_short():
    planning = PlanningConfig(grid_shape=(100, 100))
    k = _free_cells("lake", (100, 100))
    seconds = DP_SECONDS_PER_GAIN * 10 * k * k
    assert seconds > SLOW_PLAN_S
    warnings = _check("lake", planning=planning).warnings
    assert len(warnings) == 1 and "planning.grid_shape = [100, 100]" in warnings[0]
    assert f"{k} candidate cells" in warnings[0] and f"{seconds:.3g} s" in warnings[0]
    need = 2 * 10 * k * k * 8  # the DP's two (n, k, k) float64 buffers
    with pytest.raises(ConfigError, match=r"planning\.grid_shape = \[100, 100\].*GiB"):
        check_trial(TrialConfig(platform="kinematic", samples=5, planning=planning),
                    load_world("lake"), memory_bytes=need - 1)
    # The paper's grid: neither.
    assert _check("lake").warnings == ()


@pytest.mark.parametrize("platform, floor", [("kinematic", "0 m"), ("mujoco", "0.1 m")])
def test_a_world_with_no_water_deeper_than_the_sounders_minimum_is_refused(worlds, platform, floor):
    with pytest.raises(WorldError, match=f"no reachable water is deeper than {floor}"):
        _check(worlds["zero"], platform=platform)


def test_water_smaller_than_the_boat_is_refused_on_the_boat(worlds):
    with pytest.raises(WorldError, match=r"reachable water \(1 m x 1 m\) is smaller than the boat "
                                         r"\(2 m x 0.8 m\)"):
        _check(worlds["tiny"], platform="mujoco", planner="random")


def test_the_ocean_a_non_depth_field_is_not_refused():
    checked = _check("ocean")
    assert checked.warnings == () and checked.planner is not None


def _strict(text):
    """json.loads that refuses NaN and Infinity (other JSON readers do)."""
    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def test_a_constant_field_warns_and_reports_nmse_as_null(worlds, tmp_path, caplog):
    world = worlds["constant"]
    warnings = _check(world).warnings
    assert len(warnings) == 1 and "constant (4 at every evaluation node)" in warnings[0]
    cfg = TrialConfig(world=world, platform="kinematic", samples=5, planner="random")
    with caplog.at_level(logging.WARNING):
        summary = run_trial(cfg, tmp_path / "run", progress=False, figures=False)
    assert any("NMSE" in r.getMessage() and "null" in r.getMessage() for r in caplog.records)
    on_disk = _strict((tmp_path / "run" / "summary.json").read_text())
    assert on_disk["final_nmse"] is None and on_disk["flat_prior_nmse"] is None
    assert on_disk["samples"] == 5 and math.isfinite(on_disk["final_mse"])
    assert summary == on_disk


def test_a_moved_default_start_is_logged_and_recorded_in_summary_not_config(worlds, tmp_path, caplog):
    world = load_world(worlds["ring"])
    b = world.bathymetry
    centre = [0.5 * (b.x[0] + b.x[-1]), 0.5 * (b.y[0] + b.y[-1])]
    assert not b.in_water(*centre)
    # Brute force: the water node nearest the centre (the first in row-major order on a tie).
    nodes = [(x, y) for y in b.y for x in b.x if b.in_water(x, y)]
    nearest = min(nodes, key=lambda p: (p[0] - centre[0]) ** 2 + (p[1] - centre[1]) ** 2)
    cfg = TrialConfig(world=worlds["ring"], platform="kinematic", samples=5, planner="random")
    with caplog.at_level(logging.WARNING):
        run_trial(cfg, tmp_path / "run", progress=False, figures=False)
    summary = _strict((tmp_path / "run" / "summary.json").read_text())
    assert summary["start_moved_from"] == centre
    assert [summary["start"]["x_m"], summary["start"]["y_m"]] == [float(v) for v in nearest]
    assert load_config(tmp_path / "run" / "config.toml").start_xy is None
    assert any("is land" in r.getMessage() for r in caplog.records)
    # A start given explicitly is recorded as given, and nothing was moved.
    explicit = TrialConfig(world=worlds["ring"], platform="kinematic", samples=5, planner="random",
                           start_xy=(2.0, 2.0))
    run_trial(explicit, tmp_path / "explicit", progress=False, figures=False)
    record = _strict((tmp_path / "explicit" / "summary.json").read_text())
    assert (record["start"]["x_m"], record["start"]["y_m"]) == (2.0, 2.0)
    assert record["start_moved_from"] is None


def _peak_bytes(fn):
    """(fn's exception or result, the peak of numpy/Python allocations [bytes] while it ran)."""
    tracemalloc.start()
    try:
        try:
            outcome = fn()
        except ConfigError as exc:
            outcome = exc
        return outcome, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_grid_whose_plan_cannot_fit_is_refused_before_the_grid_is_built():
    world = load_world("lake")
    share = float(np.mean(Geofence(world.bathymetry, world.default_start).reachable))
    cfg = TrialConfig(platform="kinematic", samples=5, planning=PlanningConfig(grid_shape=(2000, 2000)))
    error, peak = _peak_bytes(lambda: check_trial(cfg, world, memory_bytes=64 * GiB))
    cells = int(0.5 * 2000 * 2000 * share)  # the lower estimate of the cells on water
    need = 2 * 10 * cells * cells * 8  # the DP's two (n, k, k) float64 buffers
    assert isinstance(error, ConfigError)
    assert str(error).startswith(f"planning.grid_shape = [2000, 2000]: the plan's dynamic programme "
                                 f"over about {cells} cells and 10 waypoints needs "
                                 f"{need / GiB:.3g} GiB, more than the 64 GiB")
    assert peak < 16 * 2**20  # building the grid would take 4e6 nodes x >= 100 B


@pytest.mark.parametrize("planner, n_waypoints", [("informative", 1), ("informative-path", 10)])
def test_a_grid_too_large_to_build_is_refused_before_it_is_built(planner, n_waypoints):
    # One waypoint: the DP needs no buffers; the path planner has no DP: the grid itself is the limit.
    cfg = TrialConfig(platform="kinematic", samples=5, planner=planner,
                      planning=PlanningConfig(grid_shape=(2000, 2000), n_waypoints=n_waypoints))
    error, peak = _peak_bytes(lambda: check_trial(cfg, load_world("lake"), memory_bytes=GiB // 2))
    assert str(error).startswith("planning.grid_shape = [2000, 2000]: building the candidate grid of "
                                 f"4000000 nodes needs {4e6 * GRID_BYTES_PER_NODE / GiB:.3g} GiB")
    assert peak < 16 * 2**20


@pytest.mark.parametrize("layout", ["centres", "edge"])
def test_the_grid_memory_estimate_bounds_what_building_a_grid_takes(layout):
    world = load_world("lake")
    fence = Geofence(world.bathymetry, world.default_start)
    grid, peak = _peak_bytes(lambda: CandidateGrid(world.bathymetry.bounds, shape=(200, 250),
                                                   mask=fence.contains, layout=layout))
    assert grid.size > 0
    assert 0.5 * grid_memory_bytes((200, 250)) < peak <= grid_memory_bytes((200, 250))


def test_a_capacity_whose_learner_cannot_fit_is_refused_naming_capacity():
    world = load_world("lake")
    nodes = len(world.eval_grid.points)
    m = 10**9
    need = 2 * (m + 1) ** 2 * 8 + 2 * (nodes * m + m * m) * 8  # SOGP's C, Q; the scorer's K, G twice
    with pytest.raises(ConfigError, match=rf"^capacity = {m}: the SOGP of {m} basis vectors and its "
                                          rf"scoring over {nodes} evaluation nodes needs "
                                          + re.escape(f"{need / GiB:.3g} GiB, more than the 64 GiB")):
        check_trial(TrialConfig(platform="kinematic", samples=5, capacity=m), world, memory_bytes=64 * GiB)
    # The boundary: the default capacity fits in exactly what it needs, not a byte less.
    m = 100
    need = 2 * (m + 1) ** 2 * 8 + 2 * (nodes * m + m * m) * 8
    cfg = TrialConfig(platform="kinematic", samples=5, planner="lawnmower-low")
    check_trial(cfg, world, memory_bytes=need)
    with pytest.raises(ConfigError, match="^capacity = 100: "):
        check_trial(cfg, world, memory_bytes=need - 1)


def test_the_memory_limit_is_the_address_space_limit_when_lower_than_the_physical_memory():
    limit = 3 * GiB  # below any machine's physical memory the suite runs on, above a Python's needs
    code = "from asvsim.mission.feasibility import memory_limit; print(memory_limit())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)))
    physical = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    assert int(out.stdout) == min(limit, physical)
