"""RTK GNSS receiver: accuracy per fix state, the state machine, latency, glitches, the datum."""

import math

import numpy as np
import pytest

from asvsim.errors import ConfigError
from asvsim.core.config import from_mapping
from asvsim.core.geo import Datum, LocalFrame
from asvsim.sensors.config import GnssConfig
from asvsim.sensors.config import CEP_TO_SIGMA
from asvsim.sensors.gnss import FixType, GnssReceiver
from asvsim.core.rng import stream

FRAME = LocalFrame(Datum(34.08825, -117.8092, 0.0))
QUIET = dict(lock_loss_rate_per_h=0.0, corrections_loss_rate_per_h=0.0, outage_rate_per_h=0.0)


def run(cfg: GnssConfig, n: int, seed: int = 0, truth=(12.0, -7.0, 0.3)):
    """n epochs at a fixed antenna: (fixes, ENU errors (n, 3) with NaN rows without a fix)."""
    rx = GnssReceiver(cfg, FRAME, stream(seed, "sensors.gnss"))
    fixes = [rx.measure(k * rx.period, truth) for k in range(n)]
    enu = np.array([FRAME.to_enu(f.latitude_deg, f.longitude_deg, f.height_m) for f in fixes])
    return fixes, enu - np.asarray(truth)


def test_fixed_accuracy_is_the_datasheet_cep():
    cfg = GnssConfig(**QUIET)
    fixes, err = run(cfg, 20_000)
    assert all(f.fix is FixType.FIXED for f in fixes)
    sigma = (0.01 + 1e-6 * cfg.baseline_m) * CEP_TO_SIGMA
    assert err[:, :2].std(axis=0) == pytest.approx([sigma, sigma], rel=0.03)
    # Half the fixes fall inside the CEP circle.
    assert np.mean(np.hypot(err[:, 0], err[:, 1]) < 0.01 + 1e-6 * cfg.baseline_m) == pytest.approx(0.5, abs=0.015)
    assert all(f.h_acc_m == pytest.approx(sigma) for f in fixes)
    assert err[:, 2].std() == pytest.approx(cfg.vertical_factor * sigma, rel=0.03)


@pytest.mark.parametrize("state,overrides,cep", [
    (FixType.FLOAT, dict(lock_loss_rate_per_h=1e9, float_to_fixed_mean_s=1e6, float_tau_s=1.0), 0.2),
    (FixType.SINGLE, dict(corrections_loss_rate_per_h=1e9, corrections_loss_mean_s=1e6, single_tau_s=1.0), 1.5),
])
def test_degraded_states_have_their_accuracy(state, overrides, cep):
    cfg = GnssConfig(**{**QUIET, **overrides})
    fixes, err = run(cfg, 20_000)
    held = np.array([f.fix is state for f in fixes])
    assert held[1:].all()  # the first epoch may still be fixed: the event is drawn at it
    e = err[1:, :2]
    expected = math.hypot(cep * CEP_TO_SIGMA, cfg.fixed_sigma)
    # 20000 epochs over tau = 1 s (10 epochs): about 1000 independent values per axis.
    assert e.std(axis=0) == pytest.approx([expected, expected], rel=0.1)
    assert fixes[-1].h_acc_m == pytest.approx(expected)


def test_float_error_is_correlated_over_its_time_constant():
    cfg = GnssConfig(**{**QUIET, "lock_loss_rate_per_h": 1e9, "float_to_fixed_mean_s": 1e6, "float_tau_s": 2.0})
    _, err = run(cfg, 40_000)
    e = err[1:, 0]
    lag = 20  # 2 s at 10 Hz
    rho = np.mean(e[lag:] * e[:-lag]) / np.mean(e * e)
    assert rho == pytest.approx(math.exp(-1.0), abs=0.06)


def test_scheduled_outage_then_single_float_fixed_reacquisition():
    cfg = GnssConfig(**QUIET, scheduled_outages=((10.0, 30.0),), reacquire_single_s=1.0, reacquire_float_s=3.0)
    fixes, err = run(cfg, 500)
    states = {round(f.time, 1): f.fix for f in fixes}
    assert states[9.9] is FixType.FIXED
    assert all(states[round(t, 1)] is FixType.NONE for t in np.arange(10.0, 40.0, 0.1))
    assert states[40.0] is FixType.SINGLE and states[40.9] is FixType.SINGLE
    assert states[41.0] is FixType.FLOAT and states[43.9] is FixType.FLOAT
    assert states[44.0] is FixType.FIXED
    none = [f for f in fixes if f.fix is FixType.NONE]
    assert all(math.isnan(f.latitude_deg) and f.h_acc_m == math.inf for f in none)


def test_random_outages_take_their_share_of_time():
    rate, mean = 360.0, 5.0  # per hour, seconds: expected share rate*mean/(3600 + rate*mean)
    cfg = GnssConfig(**{**QUIET, "outage_rate_per_h": rate, "outage_mean_s": mean,
                        "reacquire_single_s": 0.0, "reacquire_float_s": 0.0})
    rx = GnssReceiver(cfg, FRAME, stream(2, "sensors.gnss"))
    share = np.mean([rx.measure(k * 0.1, (0, 0, 0)).fix is FixType.NONE for k in range(36_000)])
    expected = rate * mean / (3600.0 + rate * mean)
    assert share == pytest.approx(expected, rel=0.2)  # about 240 outages in the hour


def test_latency_datum_tag_and_scheduled_glitch():
    cfg = GnssConfig(**QUIET, latency_s=0.07, scheduled_glitches=((3.0, 5.0, -2.0),))
    fixes, err = run(cfg, 60)
    assert all(f.receive_time - f.time == pytest.approx(0.07) for f in fixes)
    assert all(f.datum == "WGS84" for f in fixes)
    k = 30
    assert err[k, :2] == pytest.approx([5.0, -2.0], abs=0.05)
    others = np.delete(err[:, :2], k, axis=0)
    assert np.all(np.abs(others) < 0.06)


def test_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="gnss.fixed_cep_m"):
        from_mapping(GnssConfig, {"fixed_cep_m": -1.0}, prefix="gnss")
    with pytest.raises(ValueError, match="scheduled_outages"):
        GnssConfig(scheduled_outages=((5.0, -1.0),))
    with pytest.raises(ConfigError, match=r"^gnss\.scheduled_glitches\[0\]"):
        from_mapping(GnssConfig, {"scheduled_glitches": [[-1.0, 5.0, 0.0]]}, prefix="gnss")
    with pytest.raises(ConfigError, match="unknown key gnss.rate"):
        from_mapping(GnssConfig, {"rate": 5}, prefix="gnss")
