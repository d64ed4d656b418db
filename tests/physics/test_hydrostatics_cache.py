"""The hydrostatics table is built once per hull and grid, and reusing it changes nothing."""

from __future__ import annotations

import dataclasses

import numpy as np

from asvsim.physics.config import VesselConfig
from asvsim.physics.hydrostatics import build_table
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
