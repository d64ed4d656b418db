"""The hydrostatics table is built once per hull and grid (in a process, and on disk for later
processes), and reusing it changes nothing."""

from __future__ import annotations

import dataclasses

import numpy as np

from asvsim.physics.config import VesselConfig
from asvsim.physics.hydrostatics import CACHE_DIR_VARIABLE, build_table, table_cache_dir
from asvsim.physics.vessel import VesselSim
from asvsim.physics.vessel_params import load_model

COARSE = {"dz": 0.1, "roll_step_deg": 15.0, "pitch_step_deg": 15.0}   # a cheap grid to build


def _turn(sim: VesselSim, steps: int = 300) -> np.ndarray:
    for _ in range(steps):
        sim.step(0.9, 0.4)
    return np.concatenate([sim.data.qpos, sim.data.qvel])


def test_a_second_boat_start_reuses_the_table_and_moves_identically():
    cfg = VesselConfig(model="asv")
    first = VesselSim(cfg, seed=3)
    before = build_table.cache_info()
    second = VesselSim(cfg, seed=3)
    after = build_table.cache_info()
    assert after.misses == before.misses, "the second start must not build the table again"
    assert after.hits == before.hits + 1
    assert second._table is first._table
    # same seed and commands: bit-identical states, whichever start built the table
    assert np.array_equal(_turn(first), _turn(second))


def test_a_cached_table_is_the_table_a_fresh_build_gives():
    geom = load_model("otter")[1].geometry
    cached = build_table(geom, **COARSE)
    assert build_table(geom, **COARSE) is cached
    fresh = build_table.__wrapped__(geom, **COARSE)      # the uncached builder
    assert fresh is not cached
    for field in dataclasses.fields(fresh):              # HydrostaticTable compares by identity
        if field.name != "flat":
            assert getattr(fresh, field.name) == getattr(cached, field.name), field.name
    assert fresh.flat.tobytes() == cached.flat.tobytes()  # every double of the grid, bit for bit


def test_the_cache_is_keyed_by_the_grid_as_well_as_the_hull():
    geom = load_model("otter")[1].geometry
    coarse, finer = build_table(geom, **COARSE), build_table(geom, **{**COARSE, "dz": 0.05})
    assert (coarse.dz, finer.dz) == (0.1, 0.05)
    assert finer.n_z > coarse.n_z


def _stored(folder) -> list:
    return sorted((folder / "hydrostatics").glob("*.npy"))


def test_a_table_kept_on_disk_is_read_back_by_a_later_build(tmp_path, monkeypatch):
    geom = load_model("otter")[1].geometry
    monkeypatch.setenv(CACHE_DIR_VARIABLE, "")               # switched off: built, nothing kept
    built = build_table.__wrapped__(geom, **COARSE)
    monkeypatch.setenv(CACHE_DIR_VARIABLE, str(tmp_path))
    kept = build_table.__wrapped__(geom, **COARSE)           # built again and kept
    (path,) = _stored(tmp_path)
    assert kept.flat.tobytes() == built.flat.tobytes()
    # a later build reads the file, not the hull: doctor it and the doctored numbers come back
    doctored = 2.0 * np.load(path)
    np.save(path, doctored)
    assert build_table.__wrapped__(geom, **COARSE).flat.tobytes() == doctored.tobytes()
    build_table.__wrapped__(geom, **{**COARSE, "dz": 0.05})  # another grid: another file
    assert len(_stored(tmp_path)) == 2


def test_a_damaged_or_mismatched_file_is_rebuilt_and_replaced(tmp_path, monkeypatch):
    geom = load_model("otter")[1].geometry
    monkeypatch.setenv(CACHE_DIR_VARIABLE, str(tmp_path))
    good = build_table.__wrapped__(geom, **COARSE).flat.tobytes()
    (path,) = _stored(tmp_path)
    for damage in (b"not an npy file", None):
        if damage is None:
            np.save(path, np.zeros((2, 2)))                  # a whole .npy of the wrong shape
        else:
            path.write_bytes(damage)
        assert build_table.__wrapped__(geom, **COARSE).flat.tobytes() == good
        assert np.load(path).tobytes() == good               # replaced by the rebuilt table


def test_the_cache_folder_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_DIR_VARIABLE, str(tmp_path))
    assert table_cache_dir() == tmp_path / "hydrostatics"
    monkeypatch.setenv(CACHE_DIR_VARIABLE, "")
    assert table_cache_dir() is None
    monkeypatch.delenv(CACHE_DIR_VARIABLE)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert table_cache_dir() == tmp_path / "xdg" / "asvsim" / "hydrostatics"
