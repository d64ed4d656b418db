"""The boat in water, wind and current: MuJoCo rigid body + our hydrodynamics.

One free MuJoCo body (``hull``) carries the rigid-body dynamics (mass, inertia,
rigid-body Coriolis, gravity, quaternion integration). Every physics step we
compute, with plain floats from qpos/qvel, the water and air loads at the body
origin (CO: midships on the design waterline) and write them as generalised
forces: ``qfrc_applied[0:3]`` = world-frame force at the body origin,
``qfrc_applied[3:6]`` = body-frame torque (MuJoCo's free-joint convention,
checked in tests). Loads, all on the velocity relative to the water
nu_r = nu - nu_c:

* hydrostatics from the immersed hull geometry (table over heave/roll/pitch),
* added mass: the isotropic part and the rotational part are folded into the
  MuJoCo body (a point mass at the CO whose weight we cancel, plus inertia), so
  MuJoCo integrates them implicitly with their Coriolis terms; the remaining
  anisotropic translational part is applied from a filtered acceleration,
* linear + quadratic damping, strip-theory cross-flow drag, Munk moments in
  roll and pitch,
* two thrusters with lag and asymmetric thrust, Blendermann wind loads.

See docs/physics.md for the derivations and the choice of the timestep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from asvsim.errors import SimulationDiverged
from asvsim.physics.config import VesselConfig
from asvsim.core.frames import euler_zyx, quat_rotation_rows
from asvsim.physics.environment import Current, Wind
from asvsim.physics.hydrodynamics import crossflow, wind_constants, wind_loads
from asvsim.physics.hydrostatics import build_table, trilinear
from asvsim.physics.thrusters import lag_factor
from asvsim.errors import ModelError
from asvsim.physics.vessel_params import (GRAVITY, HullData, VesselParams, design_draft,
                                          load_model, vessel_params)

AIR_DENSITY = 1.224          # [kg/m^3], standard sea-level air (Blendermann, Isherwood)
# Weight of the newest acceleration in the added-mass filter. The lagged force
# iteration converges iff alpha (1 + dA/m_eff) < 2; 0.5 keeps a wide margin
# for residual added mass up to 3x the body's effective mass.
ADDED_MASS_FILTER = 0.5
# Speeds [m/s, rad/s] beyond which the state is declared diverged (a 2 m boat never gets near).
DIVERGED_SPEED = 100.0
# MuJoCo's own instability warnings (NaN, Inf or |value| > 1e10 in qpos, qvel, qacc): indices
# into MjData.warning, and names for messages
_BADQPOS, _BADQVEL, _BADQACC = (int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS,
                                                  mujoco.mjtWarning.mjWARN_BADQVEL,
                                                  mujoco.mjtWarning.mjWARN_BADQACC))
_BAD_STATE_NAMES = {_BADQPOS: "qpos", _BADQVEL: "qvel", _BADQACC: "qacc"}




@dataclass(frozen=True, eq=False)
class VesselState:
    """Snapshot of the true state. World ENU, body FLU, SI; positions of the body origin."""

    time: float
    position: np.ndarray        # (3,) [m]
    quat_wxyz: np.ndarray       # (4,) body -> world
    rpy: np.ndarray             # (3,) roll, pitch, yaw [rad] (ZYX; yaw 0 east, CCW)
    velocity_world: np.ndarray  # (3,) [m/s]
    nu: np.ndarray              # (6,) body [u, v, w, p, q, r] [m/s, rad/s]
    thrust: np.ndarray          # (2,) actual thrust left, right [N]


@dataclass(frozen=True, slots=True)
class StepConstants:
    """What the per-step force code needs and a run never changes, as plain floats (FLU, SI).

    Built once per VesselSim; ``_run`` reads it into local names (slot reads cost about what one
    tuple unpack does), so the step loop runs on locals.
    """

    dt: float                  # physics step [s]
    inv_dt: float              # 1 / dt [1/s]
    d_u: float                 # linear damping, surge, sway, heave [N s/m]
    d_v: float
    d_w: float
    d_p: float                 # linear damping, roll, pitch, yaw [N m s]
    d_q: float
    d_r: float
    x_uu: float                # surge quadratic drag, X = -x_uu |u| u [N s^2/m^2]
    n_rr: float                # yaw quadratic drag, N = -n_rr |r| r [N m s^2]
    crossflow_gain: float      # 0.5 rho C_d T [kg/m^2] (strip-theory cross-flow)
    hull_x_aft: float          # body-x extent of the pontoons [m] (strip integration range)
    hull_x_fore: float
    residual_u: float          # added mass not folded into the MuJoCo body, surge, sway, heave [kg]
    residual_v: float
    residual_w: float
    munk_roll: float           # A33 - A22 [kg]: Munk moment in roll, K = -munk_roll v_r w_r
    munk_pitch: float          # A33 - A11 [kg]: Munk moment in pitch, M = munk_pitch u_r w_r
    rho_g: float               # water density times gravity [N/m^3]
    point_weight: float        # weight of the folded added-mass point mass, cancelled [N]
    thruster_lag: float        # exp(-dt / tau): shaft-speed lag over one step
    thrust_forward: float      # thrust at full forward / reverse shaft speed [N]
    thrust_reverse: float
    left_y: float              # thruster positions, body y and z [m]
    left_z: float
    right_y: float
    right_z: float
    wind_kf: float             # Blendermann constants (asvsim.physics.hydrodynamics.wind_loads)
    wind_kl: float
    wind_ratio: float
    wind_delta: float
    wind_s_l: float
    wind_length: float
    wind_height: float         # height of the wind's centre of effort above the origin [m]
    cos_capsize: float         # cos(capsize_tilt_deg): tilt beyond it ends the run
    pitch_max: float           # the hydrostatics table's pitch range [rad]
    table: tuple               # the hydrostatics table (asvsim.physics.hydrostatics, as_tuple())


#: The default boat (a frozen config, so one instance can be every call's default).
DEFAULT_VESSEL = VesselConfig()


def _check_command(name: str, value: float) -> float:
    try:
        c = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"thruster command {name} must be a number, got {value!r}") from None
    if not (-1.0 <= c <= 1.0):     # also rejects NaN
        raise ValueError(f"thruster command {name} must be finite and in [-1, 1], got {value!r}")
    return c


class VesselSim:
    """Deterministic 6-DOF simulation of one boat; see the module docstring."""

    def __init__(self, cfg: VesselConfig = DEFAULT_VESSEL, seed: int = 0) -> None:
        if not isinstance(cfg, VesselConfig):
            raise TypeError(f"cfg must be a VesselConfig, got {type(cfg).__name__}")
        self.cfg = cfg
        self.model, self.hull = load_model(cfg.model)
        m = self.model
        m.opt.timestep = cfg.timestep
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        m.opt.gravity[:] = (0.0, 0.0, -GRAVITY)
        m.opt.density = 0.0      # water and air loads are ours, not MuJoCo's fluid model
        m.opt.viscosity = 0.0
        # a NaN, Inf or huge value must stop the run (SimulationDiverged), not silently reset it
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
        residual, point_mass = _fold_added_mass(m, self.hull)
        self.data = mujoco.MjData(m)
        mujoco.mj_setConst(m, self.data)     # derived constants after the mass change
        # MuJoCo's warning counts, live (a memoryview indexes faster than the numpy view)
        self._warnings = memoryview(self.data.warning.number)
        self._table = build_table(self.hull.geometry)
        self._params = vessel_params(self.hull)
        self._wind = Wind(cfg.wind, seed)
        self._current = Current(cfg.current)
        self._site_cache = {}
        for name in ("imu", "gnss", "sounder", "thruster_left", "thruster_right"):
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
            rot = np.array(quat_rotation_rows(*m.site_quat[sid].tolist()))
            self._site_cache[name] = (tuple(m.site_pos[sid].tolist()),
                                      None if np.allclose(rot, np.eye(3)) else rot)
        dt = cfg.timestep
        self._env_every = {"wind": max(1, round(cfg.wind.update_period_s / dt)),
                           "current": max(1, round(cfg.current.update_period_s / dt))}
        self._env_period = math.gcd(*self._env_every.values())   # steps between environment updates
        # start upright, floating at the design draft, at rest
        g = self.hull.geometry
        z0 = -(g.keel_z + design_draft(self.hull))
        half = 0.5 * cfg.initial_yaw
        d = self.data
        d.qpos[:] = (cfg.initial_xy[0], cfg.initial_xy[1], z0, math.cos(half), 0.0, 0.0, math.sin(half))
        d.qvel[:] = 0.0
        self._steps = 0
        self._shaft = [0.0, 0.0]              # normalised shaft speeds (left, right)
        self._acc = [0.0, 0.0, 0.0]           # filtered body-frame relative acceleration [m/s^2]
        self._prev = [0.0] * 6                # qvel of the previous step (for accelerations)
        self._env = [0.0, 0.0, 0.0, 0.0]      # wind (wx, wy), current (cx, cy) held between updates
        self._constants = self._step_constants(residual, point_mass)

    def _step_constants(self, residual: np.ndarray, point_mass: float) -> StepConstants:
        """The per-step code's constants for this hull and config (see StepConstants)."""
        h, cfg = self.hull, self.cfg
        D = h.linear_damping
        A = h.added_mass
        xa, xb = h.hull_x_range
        tl, tr = h.thruster_pos
        kf, kl, ratio, delta, s_l, length = wind_constants(h.wind, h.geometry.length, AIR_DENSITY)
        return StepConstants(
            dt=cfg.timestep, inv_dt=1.0 / cfg.timestep,
            d_u=float(D[0]), d_v=float(D[1]), d_w=float(D[2]), d_p=float(D[3]), d_q=float(D[4]), d_r=float(D[5]),
            x_uu=h.surge_quadratic, n_rr=h.yaw_quadratic, crossflow_gain=h.crossflow_gain,
            hull_x_aft=xa, hull_x_fore=xb,
            residual_u=float(residual[0]), residual_v=float(residual[1]), residual_w=float(residual[2]),
            munk_roll=float(A[2] - A[1]), munk_pitch=float(A[2] - A[0]),
            rho_g=h.rho * GRAVITY, point_weight=point_mass * GRAVITY,
            thruster_lag=lag_factor(cfg.timestep, h.thruster_tau),
            thrust_forward=h.max_forward, thrust_reverse=h.max_reverse,
            left_y=float(tl[1]), left_z=float(tl[2]), right_y=float(tr[1]), right_z=float(tr[2]),
            wind_kf=kf, wind_kl=kl, wind_ratio=ratio, wind_delta=delta, wind_s_l=s_l, wind_length=length,
            wind_height=h.wind["wind_height"],
            cos_capsize=math.cos(math.radians(cfg.capsize_tilt_deg)), pitch_max=self._table.pitch_max,
            table=self._table.as_tuple(),
        )

    # -- public API ----------------------------------------------------------
    @property
    def dt(self) -> float:
        """Physics timestep [s]."""
        return self.cfg.timestep

    @property
    def time(self) -> float:
        """Simulated time [s] (step count times dt, so it does not drift)."""
        return self._steps * self.cfg.timestep

    @property
    def params(self) -> VesselParams:
        """3-DOF manoeuvring model of this boat (FLU, SI)."""
        return self._params

    def step(self, left: float, right: float) -> None:
        """One physics step with thruster commands in [-1, 1] (fraction of max shaft speed)."""
        # fast path for the common case; NaN and non-numbers fall through to the named checks
        try:
            ok = -1.0 <= left <= 1.0 and -1.0 <= right <= 1.0
        except TypeError:
            ok = False
        if not ok:
            _check_command("left", left)
            _check_command("right", right)
        self._run(1, float(left), float(right))

    def advance(self, left: float, right: float, duration: float) -> None:
        """Step for ``duration`` seconds (a whole number of steps) with constant commands."""
        cl, cr = _check_command("left", left), _check_command("right", right)
        if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration must be a finite number >= 0 s, got {duration!r}")
        n = round(duration / self.dt)
        if abs(n * self.dt - duration) > 1e-9 + 1e-6 * self.dt:
            raise ValueError(f"duration {duration!r} s is not a whole number of timesteps ({self.dt} s)")
        self._run(n, cl, cr)

    def advance_sampling_imu(self, n_steps: int, left: float, right: float, imu_at: range,
                             out: list) -> None:
        """``n_steps`` physics steps with constant commands in [-1, 1], appending to ``out`` the
        IMU truth (:meth:`imu_truth_floats`, the same floats) of the state reached after j steps
        for each j in ``imu_at`` (1 <= j < n_steps, increasing).

        The multi-rate loop runs the steps between two of its events in one call this way
        instead of one :meth:`step` and one :meth:`imu_truth_floats` call each (about a third
        of a step's cost). ``out`` is the caller's, so the readings taken before a
        SimulationDiverged stay in it.
        """
        cl, cr = _check_command("left", left), _check_command("right", right)
        if not (isinstance(n_steps, int) and n_steps >= 0):
            raise ValueError(f"n_steps must be a whole number >= 0, got {n_steps!r}")
        if len(imu_at) and not (imu_at.step > 0 and imu_at[0] >= 1 and imu_at[-1] < n_steps):
            raise ValueError(f"imu_at must be increasing steps in [1, {n_steps}), got {imu_at!r}")
        self._run(n_steps, cl, cr, iter(imu_at), out)

    @property
    def step_count(self) -> int:
        """Physics steps taken since the start."""
        return self._steps

    @property
    def state(self) -> VesselState:
        """Frozen snapshot of the true state now."""
        px, py, pz, qw, qx, qy, qz = self.data.qpos.tolist()
        vel = self.data.qvel.tolist()
        R = quat_rotation_rows(qw, qx, qy, qz)
        (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = R
        vx, vy, vz = vel[0:3]
        roll, pitch, yaw = euler_zyx(R)
        nu = (r11 * vx + r21 * vy + r31 * vz, r12 * vx + r22 * vy + r32 * vz,
              r13 * vx + r23 * vy + r33 * vz, vel[3], vel[4], vel[5])
        return VesselState(time=self.time, position=np.array((px, py, pz)),
                           quat_wxyz=np.array((qw, qx, qy, qz)), rpy=np.array((roll, pitch, yaw)),
                           velocity_world=np.array((vx, vy, vz)), nu=np.array(nu),
                           thrust=np.array([self._thrust(n) for n in self._shaft]))

    def _thrust(self, n: float) -> float:
        return self.hull.max_forward * n * n if n >= 0.0 else -self.hull.max_reverse * n * n

    def site_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position_world (3,) [m], R_world_from_site (3,3)); our sites are aligned with the body (FLU)."""
        (rx, ry, rz), Rs = self._site_floats(name)
        px, py, pz, qw, qx, qy, qz = self.data.qpos.tolist()
        rows = quat_rotation_rows(qw, qx, qy, qz)
        pos = np.array([p0 + a * rx + b * ry + c * rz for p0, (a, b, c) in zip((px, py, pz), rows, strict=True)])
        R = np.array(rows)
        return pos, (R if Rs is None else R @ Rs)

    def site_velocity(self, name: str) -> np.ndarray:
        """World velocity (3,) [m/s] of a site: v_origin + R (omega x r)."""
        (rx, ry, rz), _ = self._site_floats(name)
        rows = quat_rotation_rows(*self.data.qpos[3:7].tolist())
        vx, vy, vz, p, q, r = self.data.qvel.tolist()
        cx, cy, cz = q * rz - r * ry, r * rx - p * rz, p * ry - q * rx
        return np.array([v0 + a * cx + b * cy + c * cz for v0, (a, b, c) in zip((vx, vy, vz), rows, strict=True)])

    def _site_floats(self, name: str) -> tuple[tuple[float, float, float], np.ndarray | None]:
        """A site's body position as floats and its rotation (None when aligned with the body)."""
        try:
            return self._site_cache[name]
        except KeyError:
            raise ValueError(f"unknown site {name!r}; known: {', '.join(self._site_cache)}") from None

    def imu_truth(self) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free (angular velocity (3,) [rad/s], specific force (3,) [m/s^2]) at site 'imu', site axes.

        The arrays of :meth:`imu_truth_floats` (which the 100 Hz loop calls instead).
        """
        w, f = self.imu_truth_floats()
        return np.array(w), np.array(f)

    def imu_truth_floats(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """:meth:`imu_truth` as two tuples of plain floats: no array is made on the IMU path.

        The angular velocity is the current one; the specific force a - g uses the
        acceleration of the last step (``_imu_truth``). At rest it reads (0, 0, +9.81).
        """
        rows = quat_rotation_rows(*self.data.qpos[3:7].tolist())
        vel = self.data.qvel.tolist()
        prev = vel if self._steps == 0 else self._prev
        return _imu_truth(rows, vel, prev, 1.0 / self.cfg.timestep, self._site_cache["imu"])

    def wind_velocity_world(self) -> np.ndarray:
        """Wind velocity (2,) [m/s] ENU at the boat now (as used by the physics)."""
        self._refresh_env_if_fresh()
        return np.array(self._env[0:2])

    def current_velocity_world(self) -> np.ndarray:
        """Current velocity (2,) [m/s] ENU at the boat now (as used by the physics)."""
        self._refresh_env_if_fresh()
        return np.array(self._env[2:4])

    def _refresh_env_if_fresh(self) -> None:
        if self._steps == 0:
            self._update_env(0, self._env_every)

    def _update_env(self, step: int, every: dict) -> None:
        """Slow-rate environment: gusts and current lookup on their own update grids."""
        t = step * self.cfg.timestep
        q = self.data.qpos
        if step % every["wind"] == 0:
            self._env[0], self._env[1] = self._wind.advance_to(t)
        if step % every["current"] == 0:
            self._env[2], self._env[3] = self._current.velocity(float(q[0]), float(q[1]), t)

    # -- the physics step ----------------------------------------------------
    def _run(self, n_steps: int, cl: float, cr: float, imu_at=None, imu_out=None) -> None:
        """``n_steps`` steps at commands (cl, cr); the IMU truth after j steps, for each j of the
        increasing iterator ``imu_at``, is appended to ``imu_out``."""
        c = self._constants  # read into locals once per call: the loop below runs on plain floats
        dt, inv_dt, lag = c.dt, c.inv_dt, c.thruster_lag
        d1, d2, d3 = c.d_u, c.d_v, c.d_w
        d4, d5, d6 = c.d_p, c.d_q, c.d_r
        xuu, nrr, kcf = c.x_uu, c.n_rr, c.crossflow_gain
        xa, xb = c.hull_x_aft, c.hull_x_fore
        ra1, ra2, ra3 = c.residual_u, c.residual_v, c.residual_w
        munk_k, munk_m = c.munk_roll, c.munk_pitch
        rho_g, point_weight = c.rho_g, c.point_weight
        t_fwd, t_rev = c.thrust_forward, c.thrust_reverse
        yl, zl, yr, zr = c.left_y, c.left_z, c.right_y, c.right_z
        kwf, kwl, wratio = c.wind_kf, c.wind_kl, c.wind_ratio
        wdelta, ws_l, wlen = c.wind_delta, c.wind_s_l, c.wind_length
        wz, cos_capsize, pitch_max, tab = c.wind_height, c.cos_capsize, c.pitch_max, c.table
        model, data = self.model, self.data
        qpos, qvel, qfrc = data.qpos, data.qvel, data.qfrc_applied
        mj_step = mujoco.mj_step
        atan2, asin, isfinite, rotation_rows = math.atan2, math.asin, math.isfinite, quat_rotation_rows
        nl, nr = self._shaft
        fu, fv, fw = self._acc
        pvx, pvy, pvz, pp, pq, pr = self._prev
        env = self._env
        every = self._env_every
        step = self._steps
        alpha = ADDED_MASS_FILTER
        first = step == 0
        env_period = self._env_period
        env_due = (-step) % env_period          # steps until the next environment update
        imu_site = self._site_cache["imu"]
        imu_next = -1 if imu_at is None else next(imu_at, -1)   # this call's step of the next reading
        for j in range(n_steps):
            if env_due == 0:
                self._update_env(step, every)
                env_due = env_period
            env_due -= 1
            wx, wy, cx, cy = env
            px, py, pz, qw, qx, qy, qz = qpos.tolist()
            vx, vy, vz, p, q, r = qvel.tolist()
            # NaN fails every comparison; the sum is not finite if any of x, y, quaternion is not
            if not (abs(vx) + abs(vy) + abs(vz) + abs(p) + abs(q) + abs(r) < DIVERGED_SPEED
                    and abs(pz) < 100.0 and isfinite(px + py + qw + qx + qy + qz)):
                self._steps = step
                raise SimulationDiverged(
                    f"state diverged at t = {step * dt:.3f} s: position ({px}, {py}, {pz}) m, "
                    f"quaternion ({qw}, {qx}, {qy}, {qz}), velocity ({vx}, {vy}, {vz}) m/s, "
                    f"rates ({p}, {q}, {r}) rad/s{self._mujoco_flags()}")
            (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = rotation_rows(qw, qx, qy, qz)
            if r33 < cos_capsize:
                self._steps = step
                roll, pitch, _ = map(math.degrees, euler_zyx(rotation_rows(qw, qx, qy, qz)))
                raise SimulationDiverged(
                    f"capsized at t = {step * dt:.3f} s: roll {roll:.1f} deg, pitch {pitch:.1f} deg "
                    f"(tilt beyond capsize_tilt_deg = {self.cfg.capsize_tilt_deg})")
            # body velocity relative to the water
            u = r11 * vx + r21 * vy + r31 * vz
            v = r12 * vx + r22 * vy + r32 * vz
            w = r13 * vx + r23 * vy + r33 * vz
            ur = u - (r11 * cx + r21 * cy)
            vr = v - (r12 * cx + r22 * cy)
            wr = w - (r13 * cx + r23 * cy)
            if j == imu_next:
                vel = (vx, vy, vz, p, q, r)
                imu_out.append(_imu_truth(((r11, r12, r13), (r21, r22, r23), (r31, r32, r33)), vel,
                                          vel if first else (pvx, pvy, pvz, pp, pq, pr), inv_dt, imu_site))
                imu_next = next(imu_at, -1)
            # filtered relative acceleration for the residual added mass, from the
            # last step's velocity change (exactly MuJoCo's Euler acceleration)
            if not first:
                ax, ay, az = (vx - pvx) * inv_dt, (vy - pvy) * inv_dt, (vz - pvz) * inv_dt
                fu += alpha * (r11 * ax + r21 * ay + r31 * az - (q * wr - r * vr) - fu)
                fv += alpha * (r12 * ax + r22 * ay + r32 * az - (r * ur - p * wr) - fv)
                fw += alpha * (r13 * ax + r23 * ay + r33 * az - (p * vr - q * ur) - fw)
            first = False
            pvx, pvy, pvz, pp, pq, pr = vx, vy, vz, p, q, r
            # thrusters: exact first-order lag of the shaft speed, propeller law
            nl = cl + (nl - cl) * lag
            nr = cr + (nr - cr) * lag
            tl = t_fwd * nl * nl if nl >= 0.0 else -t_rev * nl * nl
            tr = t_fwd * nr * nr if nr >= 0.0 else -t_rev * nr * nr
            # cross-flow drag (strip theory) and wind (relative air, body axes)
            ci, cj = crossflow(vr, r, xa, xb)
            wxb, wyb, wnb = wind_loads(r11 * wx + r21 * wy - u, r12 * wx + r22 * wy - v,
                                       kwf, kwl, wratio, wdelta, ws_l, wlen)
            a1u, a2v, a3w = ra1 * ur, ra2 * vr, ra3 * wr
            X = (tl + tr - d1 * ur - xuu * abs(ur) * ur + wxb
                 - ra1 * fu - (q * a3w - r * a2v))
            Y = -d2 * vr - kcf * ci + wyb - ra2 * fv - (r * a1u - p * a3w)
            Z = -d3 * wr - ra3 * fw - (p * a2v - q * a1u)
            # hydrostatics: buoyancy rho g V (world up) at the immersed centroid S / V
            roll = atan2(r32, r33)
            pitch = asin(-r31) if -1.0 < r31 < 1.0 else math.copysign(0.5 * math.pi, -r31)
            if abs(pitch) > pitch_max:
                self._steps = step
                raise SimulationDiverged(f"pitch-poled at t = {step * dt:.3f} s: pitch "
                                         f"{math.degrees(pitch):.1f} deg beyond the hull table")
            vol, sx, sy, sz = trilinear(tab, pz, roll, pitch)
            K = (-d4 * p - munk_k * vr * wr + rho_g * (sy * r33 - sz * r32)
                 - wz * wyb)
            M = (-d5 * q + munk_m * ur * wr + rho_g * (sz * r31 - sx * r33)
                 + zl * tl + zr * tr + wz * wxb)
            N = (-d6 * r - nrr * abs(r) * r - kcf * cj + rho_g * (sx * r32 - sy * r31)
                 - yl * tl - yr * tr + wnb)
            qfrc[0] = r11 * X + r12 * Y + r13 * Z
            qfrc[1] = r21 * X + r22 * Y + r23 * Z
            qfrc[2] = r31 * X + r32 * Y + r33 * Z + rho_g * vol + point_weight
            qfrc[3] = K
            qfrc[4] = M
            qfrc[5] = N
            mj_step(model, data)
            step += 1
        self._steps = step
        self._shaft = [nl, nr]
        self._acc = [fu, fv, fw]
        self._prev = [pvx, pvy, pvz, pp, pq, pr]
        # MuJoCo's flags, once per call (autoreset is off, so nothing was reset): a bad qacc
        # leaves a bad qvel that the next step's check above catches; this catches the last
        # step, and finite values MuJoCo alone calls bad (|qpos| > 1e10)
        warnings = self._warnings
        if warnings[_BADQPOS] or warnings[_BADQVEL] or warnings[_BADQACC]:
            raise SimulationDiverged(
                f"MuJoCo found the state unstable in the steps from t = {(step - n_steps) * dt:.3f} s "
                f"to t = {step * dt:.3f} s{self._mujoco_flags()}")

    def _mujoco_flags(self) -> str:
        """MuJoCo's instability warnings so far, for an error message ('' when there are none)."""
        counts, info = self._warnings, self.data.warning.lastinfo
        flags = [f"bad {name} at index {info[i]} ({counts[i]} times)"
                 for i, name in _BAD_STATE_NAMES.items() if counts[i]]
        return "; MuJoCo flagged " + ", ".join(flags) if flags else ""


def _imu_truth(rows: tuple, vel, prev, inv_dt: float, site: tuple):
    """(angular velocity, specific force) at the IMU site, site axes, as tuples of floats.

    rows: R_world_from_body by rows; vel, prev: qvel now and one step before (world linear
    [m/s], body angular [rad/s]); inv_dt: 1 / timestep [1/s]; site: (body position (3,) [m],
    rotation from the body axes or None). The specific force is a - g with a the last
    step's acceleration (v_now - v_before) / dt, which for the semi-implicit Euler integrator
    is exactly the acceleration MuJoCo applied, plus the site's rotational terms
    dw x r + w x (w x r). A rotated site goes through numpy's product (its rounding kept).
    """
    (rx, ry, rz), imu_rot = site
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = rows
    vx, vy, vz, p, q, r = vel
    ax, ay, az = (vx - prev[0]) * inv_dt, (vy - prev[1]) * inv_dt, (vz - prev[2]) * inv_dt + GRAVITY
    dp, dq, dr = (p - prev[3]) * inv_dt, (q - prev[4]) * inv_dt, (r - prev[5]) * inv_dt
    # omega x r and omega x (omega x r) at the site
    cx, cy, cz = q * rz - r * ry, r * rx - p * rz, p * ry - q * rx
    fx = r11 * ax + r21 * ay + r31 * az + (dq * rz - dr * ry) + (q * cz - r * cy)
    fy = r12 * ax + r22 * ay + r32 * az + (dr * rx - dp * rz) + (r * cx - p * cz)
    fz = r13 * ax + r23 * ay + r33 * az + (dp * ry - dq * rx) + (p * cy - q * cx)
    if imu_rot is not None:
        return (tuple((imu_rot.T @ np.array((p, q, r))).tolist()),
                tuple((imu_rot.T @ np.array((fx, fy, fz))).tolist()))
    return (p, q, r), (fx, fy, fz)


def _fold_added_mass(model: mujoco.MjModel, hull: HullData) -> tuple[np.ndarray, float]:
    """Put the isotropic and rotational added mass into the MuJoCo body; return what is left.

    A diagonal added-mass matrix at the CO splits into a point mass a = min(A11,
    A22, A33) at the CO (translational block a I, no coupling), a rotational
    inertia diag(A44, A55, A66), and the residual translational part
    (A11 - a, A22 - a, A33 - a) returned here. The point mass has no weight in
    reality; the caller cancels a g with an upward force at the CO.
    """
    A = hull.added_mass
    a = float(min(A[0], A[1], A[2]))
    m0, c0, I0 = hull.mass, hull.com, hull.inertia_com
    mass = m0 + a
    com = m0 * c0 / mass                          # the point mass sits at the origin
    d0, d1 = c0 - com, -com
    inertia = (I0 + m0 * (d0 @ d0 * np.eye(3) - np.outer(d0, d0))
               + a * (d1 @ d1 * np.eye(3) - np.outer(d1, d1)) + np.diag(A[3:6]))
    evals, evecs = np.linalg.eigh(inertia)
    if np.linalg.det(evecs) < 0:
        evecs[:, 0] = -evecs[:, 0]
    if evals.min() <= 0 or 2 * evals.max() > evals.sum() * (1 + 1e-9):
        raise ModelError(f"{hull.path}: rigid plus added inertia {np.round(evals, 4).tolist()} "
                         "is not a physical inertia (triangle inequality)")
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, evecs.ravel())
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hull")
    model.body_mass[body] = mass
    model.body_ipos[body] = com
    model.body_iquat[body] = quat
    model.body_inertia[body] = evals
    residual = A[0:3] - a
    # the lagged residual force converges iff alpha (1 + dA / m) < 2 (see ADDED_MASS_FILTER)
    if ADDED_MASS_FILTER * (1.0 + residual.max() / mass) >= 1.9:
        raise ModelError(f"{hull.path}: anisotropic added mass {residual.tolist()} kg is too large "
                         f"against the body mass {mass:.4g} kg for the lagged added-mass filter")
    return residual, a
