"""System identification: the controllers' 3-DOF model fitted to manoeuvres of the 6-DOF boat.

The training manoeuvres (turning circles both ways at two strengths, a zig-zag, steady speeds
and a crash stop; ``training_runs``) are sampled every ``SAMPLE_DT``; accelerations are central
differences of the samples, and the thrusts are the thruster law applied to the shaft speeds,
which follow the held commands through the exact first-order lag. Each row of the model of
``asvsim.control.model`` (FLU, SI) is then linear in its parameters and is fitted by bounded
linear least squares (scipy ``lsq_linear``; masses > 0, damping >= 0, couplings free):

    surge:  X                     = m11 u' - k_vr v r + d11 u + d11q |u| u
    sway:   -m11 u r              = m22 v' + m26 r' + d22 v + d26 r + d22q |v| v
    yaw:    N - m26 (v' + u r)    = m66 r' - n_uv u v + d62 v + d66 r + d66q |r| r

The sway row has no input, so its scale comes from the surge fit's m11 (the centripetal
term m11 u r); its m26 enters the yaw row as a known term (the mass matrix is symmetric).
k_vr (m22 in theory) is reported as a check, the model uses the sway row's m22; the surge
r^2 term m26 r^2 is below 1 N on both boats and is left out of the surge fit. Confidence: 95 % intervals
1.96 sigma sqrt(diag((A^T A)^-1)) with sigma^2 = RSS / (n - p); the samples are correlated in
time, so these intervals are optimistic (a lower bound on the uncertainty).

Validation: the fitted model, run open loop from the manoeuvre's start (from rest) with the
recorded commands, against a held-out zig-zag of the 6-DOF boat (``validate``).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from asvsim.control.config import MODEL_VALUES, ModelConfig
from asvsim.control.model import ManeuveringModel, dynamics
from asvsim.physics.thrusters import thrust
from asvsim.platforms import manoeuvres as mv

SAMPLE_DT = 0.05     # [s]: the samples' spacing; central differences over 0.1 s
Z95 = 1.96


@dataclass(frozen=True)
class RowFit:
    """One equation's fit: parameter names, values, 95 % half-widths, RMS residual and the RMS
    of its left-hand side (so rms / target_rms is the unexplained fraction)."""

    names: tuple[str, ...]
    values: tuple[float, ...]
    ci95: tuple[float, ...]
    rms: float
    target_rms: float

    def as_dict(self) -> dict:
        return dict(zip(self.names, self.values))


@dataclass(frozen=True)
class Identification:
    """The identified model and the three row fits it came from."""

    model: ManeuveringModel
    surge: RowFit
    sway: RowFit
    yaw: RowFit


def _fit(columns: dict[str, np.ndarray], target: np.ndarray, positive: set, nonnegative: set) -> RowFit:
    names = tuple(columns)
    A = np.column_stack([columns[n] for n in names])
    lo = [1e-6 if n in positive else 0.0 if n in nonnegative else -np.inf for n in names]
    # columns differ by orders of magnitude (r' vs |u| u): solve on unit-norm columns
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    sol = lsq_linear(A / scale, target, bounds=(np.array(lo) * scale, np.inf), method="bvls")
    x = sol.x / scale
    resid = target - A @ x
    dof = max(len(target) - len(names), 1)
    sigma2 = float(resid @ resid) / dof
    cov = sigma2 * np.linalg.pinv(A.T @ A)
    return RowFit(names=names, values=tuple(float(v) for v in x),
                  ci95=tuple(float(Z95 * math.sqrt(max(c, 0.0))) for c in np.diag(cov)),
                  rms=float(np.sqrt(np.mean(resid ** 2))), target_rms=float(np.sqrt(np.mean(target ** 2))))


def thrusts(track: mv.Track, hull) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) thrust [N] at each sample: shaft speeds through the exact lag of the held
    commands (from rest), then the thruster law."""
    lag = math.exp(-(track.time[1] - track.time[0]) / hull.thruster_tau)
    n = np.zeros((len(track.time), 2))
    for k in range(1, len(track.time)):
        n[k] = track.commands[k - 1] + (n[k - 1] - track.commands[k - 1]) * lag
    t = thrust(n, hull.max_forward, hull.max_reverse)
    return t[:, 0], t[:, 1]


def _samples(tracks: list[mv.Track], hull, lever: float) -> dict[str, np.ndarray]:
    """Interior samples of all tracks: velocities, central-difference accelerations, X and N."""
    out: dict[str, list] = {k: [] for k in ("u", "v", "r", "du", "dv", "dr", "X", "N")}
    for tr in tracks:
        h2 = tr.time[2:] - tr.time[:-2]
        tl, trr = thrusts(tr, hull)
        for name in ("u", "v", "r"):
            a = getattr(tr, name)
            out[name].append(a[1:-1])
            out["d" + name].append((a[2:] - a[:-2]) / h2)
        out["X"].append((tl + trr)[1:-1])
        out["N"].append(lever * (trr - tl)[1:-1])
    return {k: np.concatenate(v) for k, v in out.items()}


def fit(tracks: list[mv.Track], base: ManeuveringModel, hull) -> Identification:
    """Fit the three rows to ``tracks``; thruster lever and limits are kept from ``base``."""
    s = _samples(tracks, hull, base.lever)
    u, v, r = s["u"], s["v"], s["r"]
    surge = _fit({"m11": s["du"], "k_vr": -v * r, "d11": u, "d11q": np.abs(u) * u}, s["X"],
                 positive={"m11"}, nonnegative={"d11", "d11q"})
    m11 = surge.as_dict()["m11"]
    sway = _fit({"m22": s["dv"], "m26": s["dr"], "d22": v, "d26": r, "d22q": np.abs(v) * v},
                -m11 * u * r, positive={"m22"}, nonnegative={"d22", "d22q"})
    m26 = sway.as_dict()["m26"]
    yaw = _fit({"m66": s["dr"], "n_uv": -u * v, "d62": v, "d66": r, "d66q": np.abs(r) * r},
               s["N"] - m26 * (s["dv"] + u * r), positive={"m66"}, nonnegative={"d66", "d66q"})
    p = {**surge.as_dict(), **sway.as_dict(), **yaw.as_dict()}
    model = dataclasses.replace(base, m11=m11, m22=p["m22"], m66=p["m66"], d11=p["d11"], d22=p["d22"],
                                d66=p["d66"], d11q=p["d11q"], d22q=p["d22q"], d66q=p["d66q"],
                                m26=p["m26"], d26=p["d26"], d62=p["d62"], n_uv=p["n_uv"])
    return Identification(model=model, surge=surge, sway=sway, yaw=yaw)


def training_runs(make_plant, profile: mv.Profile) -> list[mv.Track]:
    """The training manoeuvres, from the boat's standard commands but none of its held-out zig-zag:
    turns both ways at the profile's strength and a sharper one, a zig-zag at a higher cruise and
    a larger difference with 10 deg switches, steady speeds, and a crash stop."""
    left, right = profile.turn
    cruise, diff = profile.zigzag
    runs = [mv.turning_circle(make_plant(), a, b, duration=25.0, sample_dt=SAMPLE_DT)[1]
            for a, b in ((left, right), (right, left), (left, 0.3 * right))]
    runs.append(mv.zigzag(make_plant(), min(1.1 * cruise, 1.0 - 1.6 * diff), 1.6 * diff, switch_deg=10.0,
                          switches=4, approach_s=8.0, sample_dt=SAMPLE_DT)[1])
    for c in profile.speeds[::2]:
        runs.append(mv.crash_stop(make_plant(), c, approach_s=8.0, sample_dt=SAMPLE_DT)[1])
    return runs


def simulate(model: ManeuveringModel, track: mv.Track, hull) -> np.ndarray:
    """Yaw rate (n,) [rad/s] of ``model`` run open loop from rest on ``track``'s commands (RK4
    over each sample interval, thrust from the same lagged shaft speeds)."""
    tl, tr = thrusts(track, hull)
    x = np.zeros(6)
    out = np.zeros(len(track.time))
    for k in range(1, len(track.time)):
        h = track.time[k] - track.time[k - 1]
        a, b = 0.5 * (tl[k - 1] + tl[k]), 0.5 * (tr[k - 1] + tr[k])   # thrust over the interval
        k1 = np.array(dynamics(model, x, a, b))
        k2 = np.array(dynamics(model, x + 0.5 * h * k1, a, b))
        k3 = np.array(dynamics(model, x + 0.5 * h * k2, a, b))
        k4 = np.array(dynamics(model, x + h * k3, a, b))
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k] = x[5]
    return out


def switch_intervals(track: mv.Track) -> list[tuple[float, float]]:
    """(start, end) times [s] of each zig-zag half cycle: where the differential command is held."""
    diff = track.commands[:, 0] - track.commands[:, 1]
    changes = np.flatnonzero(np.sign(diff[1:]) != np.sign(diff[:-1])) + 1
    times = track.time[changes]
    return list(itertools.pairwise(times[1:]))


def validate(model: ManeuveringModel, track: mv.Track, hull) -> tuple[np.ndarray, np.ndarray]:
    """Yaw-rate peaks (6-DOF, model) [rad/s] per held-out zig-zag half cycle after the first switch."""
    r_model = simulate(model, track, hull)
    truth, pred = [], []
    for lo, hi in switch_intervals(track):
        inside = (track.time >= lo) & (track.time <= hi)
        truth.append(np.max(np.abs(track.r[inside])))
        pred.append(np.max(np.abs(r_model[inside])))
    return np.array(truth), np.array(pred)


#: The fitted values a ModelConfig carries (one list for the config and the fit).
MODEL_KEYS = MODEL_VALUES


@dataclass(frozen=True)
class IdentifyReport:
    """What ``asvsim identify`` measures: the fit, and the held-out zig-zag's yaw-rate peaks [rad/s]
    of the 6-DOF boat, the identified model and the boat's physical 3-DOF model."""

    result: Identification
    peaks_truth: tuple[float, ...]
    peaks_identified: tuple[float, ...]
    peaks_physical: tuple[float, ...]

    @property
    def worst_peak_error(self) -> float:
        """Largest relative yaw-rate peak error of the identified model on the held-out zig-zag."""
        return max(abs(p / t - 1.0) for p, t in zip(self.peaks_identified, self.peaks_truth))


def identify(model: str) -> IdentifyReport:
    """Identify the 3-DOF model of the boat ``model`` ("asv", "otter" or an MJCF path) and check it
    on the held-out zig-zag of its profile (``manoeuvres.profile_for``)."""
    from asvsim.physics.config import VesselConfig
    from asvsim.physics.vessel import VesselSim

    def make():
        return VesselSim(VesselConfig(model=model))
    sim = make()
    profile = mv.profile_for(model)
    physical = ManeuveringModel.from_vessel_params(sim.params)
    result = fit(training_runs(make, profile), physical, sim.hull)
    _, held_out = mv.zigzag(make(), *profile.zigzag, switches=4, approach_s=10.0, sample_dt=SAMPLE_DT)
    truth, ident_peaks = validate(result.model, held_out, sim.hull)
    _, phys_peaks = validate(physical, held_out, sim.hull)
    return IdentifyReport(result=result, peaks_truth=tuple(map(float, truth)),
                          peaks_identified=tuple(map(float, ident_peaks)), peaks_physical=tuple(map(float, phys_peaks)))


def model_config(model: ManeuveringModel) -> ModelConfig:
    """The ``[model]`` table (``ModelConfig``, source "identified") holding ``model``'s values."""
    return ModelConfig(source="identified", **{k: float(getattr(model, k)) for k in MODEL_KEYS})


def to_toml(report: IdentifyReport, model: str) -> str:
    """A controller TOML (``ControllerConfig``) with the identified ``[model]`` table; the fit's
    parameters, 95 % intervals, residuals and the held-out check as comments."""
    from asvsim.core.config import dumps_toml, to_mapping
    m = report.result.model
    lines = [f"# 3-DOF manoeuvring model of {model!r} identified by `asvsim identify`",
             "# (asvsim.platforms.identification; FLU, SI). Fit rows: value +- 95 % interval"]
    for name, row in (("surge", report.result.surge), ("sway", report.result.sway), ("yaw", report.result.yaw)):
        terms = ", ".join(f"{n} = {v:.5g} +- {c:.2g}" for n, v, c in zip(row.names, row.values, row.ci95))
        lines.append(f"#   {name}: {terms}; residual RMS {row.rms:.3g} of {row.target_rms:.3g}")
    lines.append("# held-out zig-zag yaw-rate peaks [rad/s]: 6-DOF "
                 + ", ".join(f"{p:.4f}" for p in report.peaks_truth) + "; identified "
                 + ", ".join(f"{p:.4f}" for p in report.peaks_identified)
                 + f" (worst {100 * report.worst_peak_error:.1f} %); physical 3-DOF "
                 + ", ".join(f"{p:.4f}" for p in report.peaks_physical))
    return "\n".join(lines) + "\n" + dumps_toml({"model": to_mapping(model_config(m))})


def run_command(model: str, out: str | None) -> str:
    """``asvsim identify``: identify, write the TOML to ``out`` atomically (when given), return it."""
    from asvsim.core.io import atomic_write_text, check_out_file
    if out is not None:
        check_out_file(out)  # before the manoeuvres, which take a while
    text = to_toml(identify(model), model)
    if out is not None:
        atomic_write_text(out, text)
    return text
