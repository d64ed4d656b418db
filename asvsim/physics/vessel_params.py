"""Boat models: load the MJCF, read its hydrodynamic parameters, derive the matrices.

A boat is one MJCF file (``asvsim/models/asv.xml``, ``asvsim/models/otter.xml``) holding the
rigid body (free body ``hull`` with its mass, centre of mass and inertia), the
sites ``imu``, ``gnss``, ``sounder``, ``thruster_left``, ``thruster_right`` and,
in ``<custom><numeric .../></custom>``, the water-side parameters (hull
geometry, added mass, damping, thrusters, windage), all in body frame FLU at the
body origin (the "CO": midships on the design waterline), SI units.

:class:`HullData` is what the simulator needs; :class:`VesselParams` is the
3-DOF manoeuvring model (surge, sway, yaw) handed to controllers.
"""

from __future__ import annotations

import importlib.resources
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from asvsim.core.frames import skew
from asvsim.errors import ModelError
from asvsim.physics.hydrostatics import PontoonGeometry

GRAVITY = 9.81
REQUIRED_SITES = ("imu", "gnss", "sounder", "thruster_left", "thruster_right")

# name -> number of values; every one must be present in the MJCF's <custom>
NUMERICS = {
    "water_density": 1,            # [kg/m^3]
    "hull_length": 1,              # pontoon length L [m]
    "hull_x_center": 1,            # body x of the pontoons' mid-length [m]
    "pontoon_beam": 1,             # reference beam B of one pontoon [m]
    "pontoon_y": -1,               # body y of each pontoon centreline [m] (any count)
    "keel_z": 1,                   # body z of the keel [m]
    "pontoon_height": 1,           # keel to deck [m]
    "chine_height": 1,             # height above the keel where the sides become vertical [m]
    "section_exponent": 1,         # breadth ~ (zeta / chine)^n below the chine [-]
    "planform": -1,                # waterline breadth / B, polynomial coefficients in xi = 2x/L
    "added_mass": 6,               # A11..A66 >= 0 [kg, kg m^2], diagonal at the CO
    "linear_damping": 6,           # D11..D66 >= 0 [N s/m, N m s/rad], diagonal at the CO
    "surge_quadratic_damping": 1,  # X_uu >= 0 [N s^2/m^2]: X = -X_uu |u_r| u_r
    "yaw_quadratic_damping": 1,    # N_rr >= 0 [N m s^2]: N = -N_rr |r| r
    "crossflow_cd": 1,             # 2-D cross-flow drag coefficient (Hoerner) [-]
    "crossflow_draft": 1,          # summed lateral draft of the pontoons for strip theory [m]
    "thruster_max_forward": 1,     # [N] per thruster at full ahead
    "thruster_max_reverse": 1,     # [N] per thruster at full astern (magnitude)
    "thruster_time_constant": 1,   # shaft-speed lag tau [s]
    "wind_frontal_area": 1,        # A_F [m^2] projected above-water area, head-on
    "wind_lateral_area": 1,        # A_L [m^2] projected above-water area, side-on
    "wind_cd_transverse": 1,       # Blendermann C_Dt: beam-wind force coefficient on A_L [-]
    "wind_cd_longitudinal": 1,     # Blendermann C_Dl,AF: head-wind force coefficient on A_F [-]
    "wind_cross_force": 1,         # Blendermann cross-force parameter delta [-]
    "wind_lateral_centroid_x": 1,  # s_L: body x of the lateral area's centroid [m]
    "wind_height": 1,              # body z of the centre of wind pressure [m]
}
NONNEGATIVE = ("added_mass", "linear_damping", "surge_quadratic_damping", "yaw_quadratic_damping",
               "crossflow_cd", "crossflow_draft", "wind_frontal_area", "wind_lateral_area",
               "wind_cd_transverse", "wind_cd_longitudinal", "wind_cross_force")
POSITIVE = ("water_density", "thruster_max_forward", "thruster_max_reverse", "thruster_time_constant")


@dataclass(frozen=True, eq=False)
class HullData:
    """Everything the simulator needs about one boat (FLU, SI, at the body origin unless stated)."""

    name: str
    path: Path
    geometry: PontoonGeometry
    rho: float
    mass: float                    # rigid-body mass [kg]
    com: np.ndarray                # rigid-body centre of mass (3,) [m]
    inertia_com: np.ndarray        # rigid-body inertia about the CoM, body axes (3,3) [kg m^2]
    added_mass: np.ndarray         # (6,)
    linear_damping: np.ndarray     # (6,)
    surge_quadratic: float
    yaw_quadratic: float
    crossflow_cd: float
    crossflow_draft: float
    thruster_pos: np.ndarray       # (2,3) left, right [m]
    max_forward: float
    max_reverse: float
    thruster_tau: float
    wind: dict                     # the wind_* numerics

    @property
    def crossflow_gain(self) -> float:
        """0.5 rho C_d T [kg/m^2]: strip-theory cross-flow force per metre is -gain * s|s|."""
        return 0.5 * self.rho * self.crossflow_cd * self.crossflow_draft

    @property
    def hull_x_range(self) -> tuple[float, float]:
        """Body-x extent of the pontoons [m] (the strip-theory integration range)."""
        g = self.geometry
        return g.x_center - 0.5 * g.length, g.x_center + 0.5 * g.length


@dataclass(frozen=True, eq=False)
class VesselParams:
    """3-DOF manoeuvring model (surge u, sway v, yaw rate r), body frame FLU, SI, at the body origin.

    M: rigid-body plus added mass (3,3) [kg, kg m, kg m^2]; D: linear damping (3,3)
    [N s/m, N s, N m s]; quadratic_damping: (X_uu, Y_vv, N_rr) for forces
    -X_uu|u|u, -Y_vv|v|v, -N_rr|r|r (pure-motion strip-theory values included);
    thruster_x / thruster_y: (2,) positions of (left, right) thrusters, +y left [m];
    thrust is along +x, so differential thrust gives yaw moment -(y_l T_l + y_r T_r).
    """

    M: np.ndarray
    D: np.ndarray
    quadratic_damping: np.ndarray
    thruster_x: np.ndarray
    thruster_y: np.ndarray
    max_forward_thrust: float
    max_reverse_thrust: float
    thruster_time_constant: float
    mass: float
    length: float

    def steady_surge_speed(self, total_thrust: float) -> float:
        """Speed [m/s] where X_u u + X_uu u^2 equals ``total_thrust`` [N] >= 0 (straight ahead, calm)."""
        d1, d2 = float(self.D[0, 0]), float(self.quadratic_damping[0])
        if d2 == 0.0:
            return total_thrust / d1
        return (-d1 + np.sqrt(d1 * d1 + 4.0 * d2 * total_thrust)) / (2.0 * d2)


def resolve_model_path(model: str) -> Path:
    """``"asv"``/``"otter"`` (shipped models) or a path to an MJCF file; ModelError if absent."""
    if not isinstance(model, str) or not model:
        raise ModelError(f"model must be a model name or an MJCF path, got {model!r}")
    if model.endswith(".xml") or "/" in model:
        path = Path(model)
    else:
        path = Path(str(importlib.resources.files("asvsim.models").joinpath(model + ".xml")))
    if not path.is_file():
        raise ModelError(f"model {model!r}: MJCF file {path} not found")
    return path


def _numerics(model: mujoco.MjModel, path: Path) -> dict[str, np.ndarray]:
    out = {}
    for name, size in NUMERICS.items():
        idx = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
        if idx < 0:
            raise ModelError(f"{path}: missing <numeric name=\"{name}\"> in <custom>")
        adr, n = model.numeric_adr[idx], model.numeric_size[idx]
        data = np.array(model.numeric_data[adr:adr + n], dtype=float)
        if size > 0 and data.size != size:
            raise ModelError(f"{path}: numeric {name} needs {size} values, has {data.size}")
        if data.size == 0 or not np.all(np.isfinite(data)):
            raise ModelError(f"{path}: numeric {name} must be finite and non-empty, got {data.tolist()}")
        if name in NONNEGATIVE and np.any(data < 0):
            raise ModelError(f"{path}: numeric {name} must be >= 0, got {data.tolist()}")
        if name in POSITIVE and np.any(data <= 0):
            raise ModelError(f"{path}: numeric {name} must be > 0, got {data.tolist()}")
        out[name] = data
    return out


def load_model(model: str) -> tuple[mujoco.MjModel, HullData]:
    """Compile the boat's MJCF and read its parameters; ModelError names the file and the problem."""
    path = resolve_model_path(model)
    try:
        mj = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise ModelError(f"{path}: MJCF does not compile: {exc}") from None
    body = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "hull")
    if body < 0:
        raise ModelError(f"{path}: no body named 'hull'")
    jnt = mj.body_jntadr[body]
    if mj.body_jntnum[body] != 1 or mj.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE or mj.nv != 6:
        raise ModelError(f"{path}: body 'hull' must be the model's only body with one free joint")
    for site in REQUIRED_SITES:
        sid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, site)
        if sid < 0 or mj.site_bodyid[sid] != body:
            raise ModelError(f"{path}: body 'hull' has no site named {site!r}")
    nums = _numerics(mj, path)
    try:
        geometry = PontoonGeometry(
            length=float(nums["hull_length"][0]), x_center=float(nums["hull_x_center"][0]),
            beam=float(nums["pontoon_beam"][0]), y_centers=tuple(float(y) for y in nums["pontoon_y"]),
            keel_z=float(nums["keel_z"][0]), height=float(nums["pontoon_height"][0]),
            chine_height=float(nums["chine_height"][0]), section_exponent=float(nums["section_exponent"][0]),
            planform=tuple(float(c) for c in nums["planform"]))
    except ValueError as exc:
        raise ModelError(f"{path}: {exc}") from None
    iq = np.zeros(9)
    mujoco.mju_quat2Mat(iq, mj.body_iquat[body])
    rot = iq.reshape(3, 3)
    inertia = rot @ np.diag(mj.body_inertia[body]) @ rot.T
    thr = np.array([mj.site_pos[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, s)]
                    for s in ("thruster_left", "thruster_right")])
    if not thr[0, 1] > thr[1, 1]:
        raise ModelError(f"{path}: site thruster_left must lie to the left (+y) of thruster_right")
    hull = HullData(
        name=path.stem, path=path, geometry=geometry, rho=float(nums["water_density"][0]),
        mass=float(mj.body_mass[body]), com=mj.body_ipos[body].copy(), inertia_com=inertia,
        added_mass=nums["added_mass"], linear_damping=nums["linear_damping"],
        surge_quadratic=float(nums["surge_quadratic_damping"][0]),
        yaw_quadratic=float(nums["yaw_quadratic_damping"][0]),
        crossflow_cd=float(nums["crossflow_cd"][0]), crossflow_draft=float(nums["crossflow_draft"][0]),
        thruster_pos=thr, max_forward=float(nums["thruster_max_forward"][0]),
        max_reverse=float(nums["thruster_max_reverse"][0]),
        thruster_tau=float(nums["thruster_time_constant"][0]),
        wind={k: float(v[0]) for k, v in nums.items() if k.startswith("wind_")})
    if not 0 < hull.mass / hull.rho < geometry.upright_volume(geometry.height):
        raise ModelError(f"{path}: mass {hull.mass} kg does not float in this hull")
    return mj, hull


def rigid_mass_matrix(hull: HullData) -> np.ndarray:
    """6x6 rigid-body mass matrix at the body origin, FLU (Fossen's M_RB with r_g = CoM)."""
    m, S = hull.mass, skew(hull.com)
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S
    M[3:, :3] = m * S
    M[3:, 3:] = hull.inertia_com - m * S @ S
    return M


def system_mass_matrix(hull: HullData) -> np.ndarray:
    """Rigid-body plus added mass, 6x6 at the body origin, FLU."""
    return rigid_mass_matrix(hull) + np.diag(hull.added_mass)


def design_draft(hull: HullData) -> float:
    """Upright waterline height above the keel [m] at which buoyancy carries the rigid mass."""
    return hull.geometry.upright_draft(hull.mass / hull.rho)


@dataclass(frozen=True)
class Footprint:
    """A boat's size in the water, upright at its design draft.

    length_m, width_m: the hull's extent [m] (pontoon length; outer pontoon edge to edge);
    transducer_depth_m: the sounder site's depth below the waterline [m], the shallowest
    bottom its cone can return from.
    """

    length_m: float
    width_m: float
    transducer_depth_m: float


def footprint(model: str) -> Footprint:
    """The :class:`Footprint` of the boat ``model`` (a name or an MJCF path, as VesselConfig.model)."""
    mj, hull = load_model(model)
    g = hull.geometry
    sounder = mj.site_pos[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, "sounder")]
    waterline_z = g.keel_z + design_draft(hull)
    return Footprint(length_m=g.length, width_m=max(g.y_centers) - min(g.y_centers) + g.beam,
                     transducer_depth_m=float(waterline_z - sounder[2]))


def restoring_matrix(hull: HullData) -> np.ndarray:
    """Linear restoring matrix G (6x6, FLU, at the body origin) at the upright design draft.

    Closed-form hydrostatics of the geometry: G33 = rho g A_w; roll/pitch
    stiffness rho g V GM about the centre of flotation, with
    GM = z_B + I/V - z_G; the heave-pitch coupling from the centre of flotation
    lying off the origin (G35 = G53 = -rho g A_w x_f, G55 += rho g A_w x_f^2).
    Valid with the origin at the equilibrium waterline (as in our models).
    """
    g, h = hull.geometry, design_draft(hull)
    up = g.upright_properties(h)
    rg = hull.rho * GRAVITY
    vol, area, x_f = up["volume"], up["area"], up["x_f"]
    z_b = up["z_b"] - (g.keel_z + h)          # heights relative to the actual waterline
    z_g = hull.com[2] - (g.keel_z + h)
    G = np.zeros((6, 6))
    G[2, 2] = rg * area
    G[3, 3] = rg * vol * (z_b + up["I_T"] / vol - z_g)
    G[4, 4] = rg * vol * (z_b + up["I_L"] / vol - z_g) + rg * area * x_f ** 2
    G[2, 4] = G[4, 2] = -rg * area * x_f
    return G


def crossflow_pure_coefficients(hull: HullData) -> tuple[float, float]:
    """(Y_vv, N_rr) of strip-theory cross-flow for pure sway and pure yaw [N s^2/m^2, N m s^2]."""
    xa, xb = hull.hull_x_range
    k = hull.crossflow_gain
    return k * (xb - xa), k * (abs(xb) ** 4 + abs(xa) ** 4) / 4.0


def vessel_params(hull: HullData) -> VesselParams:
    """The 3-DOF (u, v, r) manoeuvring model of ``hull`` for controllers and NMPC."""
    idx = [0, 1, 5]
    M = system_mass_matrix(hull)[np.ix_(idx, idx)]
    D = np.diag(hull.linear_damping[idx])
    yvv, nrr = crossflow_pure_coefficients(hull)
    quad = np.array([hull.surge_quadratic, yvv, hull.yaw_quadratic + nrr])
    return VesselParams(M=M, D=D, quadratic_damping=quad, thruster_x=hull.thruster_pos[:, 0].copy(),
                        thruster_y=hull.thruster_pos[:, 1].copy(), max_forward_thrust=hull.max_forward,
                        max_reverse_thrust=hull.max_reverse, thruster_time_constant=hull.thruster_tau,
                        mass=hull.mass, length=hull.geometry.length)
