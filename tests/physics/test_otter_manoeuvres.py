"""models/otter.xml against Fossen's Otter (tests/physics/fossen_otter.py) on the standard manoeuvres.

Fossen's model as his toolbox publishes it differs from ours by deliberate choices; each is a
``Features`` switch of the reference, and with all of them switched the two boats must agree
within the issue-16 tolerances (5 % speeds, 15 % yaw rate and diameter, 20 % zig-zag
overshoot). The sizes of the differences are in docs/physics.md ("Manoeuvring").
"""

from __future__ import annotations

import pytest

from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import AIR_DENSITY, VesselSim
from asvsim.platforms import manoeuvres as mv
from tests.physics.fossen_otter import Features, FossenPlant


def ours_as_features(hull) -> Features:
    """Our modelling choices, as reference features: no yaw Munk moment, no second payload
    weight, the exact cross-flow integral, and our own head wind in surge."""
    air = 0.5 * AIR_DENSITY * hull.wind["wind_frontal_area"] * hull.wind["wind_cd_longitudinal"]
    return Features(munk_yaw=False, payload_weight=False, crossflow_exact=True, surge_air_drag=air)


@pytest.fixture(scope="module")
def ours():
    return mv.sheet(lambda: VesselSim(VesselConfig(model="otter")), mv.profile_for("otter"))


@pytest.mark.slow
def test_otter_manoeuvres_match_the_reference_with_our_features(ours):
    hull = VesselSim(VesselConfig(model="otter")).hull
    ref = mv.sheet(lambda: FossenPlant(ours_as_features(hull), dt=0.02), mv.profile_for("otter"))
    assert ours.speeds == pytest.approx(ref.speeds, rel=0.05)
    assert ours.turn.yaw_rate == pytest.approx(ref.turn.yaw_rate, rel=0.15)
    assert ours.turn.diameter == pytest.approx(ref.turn.diameter, rel=0.15)
    assert ours.turn.speed == pytest.approx(ref.turn.speed, rel=0.05)
    assert ours.turn.drift_deg == pytest.approx(ref.turn.drift_deg, rel=0.15)
    assert ours.zigzag.overshoots_deg == pytest.approx(ref.zigzag.overshoots_deg, rel=0.2)
    assert ours.zigzag.period == pytest.approx(ref.zigzag.period, rel=0.05)
    assert ours.crash.stop_time == pytest.approx(ref.crash.stop_time, rel=0.05)
    assert ours.crash.head_reach == pytest.approx(ref.crash.head_reach, rel=0.05)


@pytest.mark.slow
def test_the_published_gaps_are_the_munk_moment_and_the_payload_weight(ours):
    """As published his Otter turns 1.5x faster (yaw Munk moment) and runs 4-9 % faster (the
    payload's weight counted again, trimming the boat bow down); dropping each in the reference
    gives our figures back."""
    profile = mv.profile_for("otter")
    published = mv.turning_circle(FossenPlant(Features(), dt=0.05), *profile.turn, duration=30.0)[0]
    no_munk = mv.turning_circle(FossenPlant(Features(munk_yaw=False), dt=0.05), *profile.turn, duration=30.0)[0]
    assert abs(ours.turn.yaw_rate) < 0.7 * abs(published.yaw_rate)
    assert ours.turn.yaw_rate == pytest.approx(no_munk.yaw_rate, rel=0.15)
    assert ours.turn.diameter == pytest.approx(no_munk.diameter, rel=0.15)
    for command, speed in zip(profile.speeds[::2], ours.speeds[::2]):
        with_weight = mv.steady_speed(FossenPlant(Features(), dt=0.05), command, 10.0)
        without = mv.steady_speed(FossenPlant(Features(payload_weight=False), dt=0.05), command, 10.0)
        assert with_weight > 1.04 * speed
        assert speed == pytest.approx(without, rel=0.05)
