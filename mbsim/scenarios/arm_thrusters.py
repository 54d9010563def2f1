r"""Six-DOF control with thrusters on robotic arms (paper: Appendix C, Listings 8, 9, Figs. 10, 11).

Vehicle (``arm_thrusters.xml``): a 330 kg hub B with two arms. Arm k has a
base body A_k on two hinges (A's x, then y) at the anchor J_k = (+-0.79, 0, 0) m,
a 1 m boom, and a tip body on two hinges (z, then y) whose axes meet at the
tip centre O_k = (+-1.79, 0, 0) m. Thruster k (the XML motor ``F_thruster_k``)
pushes along the tip's -x axis and sits on the tip's x axis, so its line of
action always passes through O_k: the tip joints are a two-axis gimbal, and
the thrust's moment depends on O_k only. Every joint has a motor (Listing 9)
and a hub torque actuator acts on the hub origin frame.

Control (flight software at 10 Hz, ``mbsim.fsw.arm_thruster_control``; B hub
frame, N inertial, C system CoM, all torques about C):

1. Outer loop, ``HubPoseFeedback``: PD on the hub origin position, MRP PD on
   the attitude (target r = 0, sigma_RN = 0)::

       F_N = -m (w_t^2 r_BN_N + 2 z_t w_t v_BN_N),            F_B = [BN] F_N
       L_B = -K sigma_BN - [P] omega_BN_B + omega x [I] omega
       K = 4 w_a^2 tr[I]/3,  [P] = 2 z_a sqrt(K [I]/4)

   m = 350 kg and [I] (about C, arms straight) come from the vehicle file;
   w_t = 0.08 rad/s, w_a = 0.1 rad/s, z_t = z_a = 1 (critical damping: the
   error falls 100-fold in about 6.6 / w, i.e. 83 s and 66 s).

2. Allocation, ``ArmThrusterAllocation`` (r_k = O_k - C, m = (r_1 + r_2)/2,
   l = (r_1 - r_2)/2, u = l/|l|)::

       tau'  = L_B - m x F_B
       L_res = (tau' . u) u          (two forces through O_1, O_2 have no moment
                                      about their common line: the hub makes it)
       D     = tau' x l / |l|^2,     F_k0 = (F_B +- D)/2     (exact, minimum norm)
       F_1 = F_10 - beta u,  F_2 = F_20 + beta u              (null-space preload)
       beta = smallest value that puts each F_k in a 45 deg cone about its
              arm's inward axis with an axial part >= 0.25 N
       T_k = |F_k| (>= 0.25 N > 0),  d_k = F_k / T_k;  both scaled if max T_k > 5 N

   The preload pair lies on the line O_1 O_2 and adds neither force nor
   torque; it keeps every thrust vector away from zero, so the pointing
   direction is always defined and continuous, and keeps the gimbals within
   45 deg of straight. Then sum F_k = F_B and sum r_k x F_k + L_res = L_B.
   Joint commands: the base joints hold 0 (booms along +-x_B: the largest
   moment arm, plumes clear of the hub); the tip angles point -x_tip along
   d_k, (t3, t4) = (atan2(e_y, e_x), -asin(e_z)) with e = -[A_k B] d_k; rate
   commands are the backward differences of the angle commands.

3. Inner loop, ``ArmJointControl``: for each joint
   ``u = K_p (theta* - theta) + K_d (theta_dot* - theta_dot) + u_ff`` with
   K_p = J w_j^2, K_d = 2 z_j J w_j (J the joint's inertia with the hub held,
   from the vehicle file; w_j = 2 rad/s, z_j = 1), and on the base joints the
   static feedforward u_ff = -a . ((O_k - J_k) x T_k d_k) that holds the arm
   against its thrust. Hub torque::

       T_h = L_res + sum_base (u - u_ff) a

   cancels the reaction -u a of the base motors on the hub for their
   joint-motion part, so arm motions do not torque the hub; the holding part
   is left to react, which is how the thrust moment reaches the hub as if the
   arm were rigid (what the allocation assumes).

Integration: RKF45, rtol 1e-6, atol 1e-7 (one value fits every component: all
are metres, radians and their rates of order 1 or less, no orbital state),
task 0.1 s. The commands are constant over each 0.1 s interval, the motion
within it smooth: one step per interval meets these tolerances (the
integration error at 60 s is ~5e-10 m against a 1e-10 reference). Start:
hub 1 m from the target along (0.6, -0.48, 0.64), rotated 10 deg about
(1, -2, 2)/3, at rest, arms straight. Goal: position error < 1 cm and
attitude error < 0.1 deg within 10 min, and held.

Run:  mbsim run arm_thrusters [--backend pinocchio] [--out DIR] [--quick]
Writes DIR/arm_thrusters.parquet (the time series: t, the hub origin's r_BN_N_1..3,
v_BN_N_1..3, sigma_BN_1..3, omega_BN_B_1..3, the thrusts T_1, T_2, the joint angles
theta_1..8 in the order of JOINT_NAMES and the hub torque L_hub_B_1..3),
DIR/arm_thrusters_errors.png (Fig. 11), DIR/arm_thrusters_actuators.png (thrusts
and joint angles) and DIR/arm_thrusters.json (metrics).

Dispersions, from Python: mbsim.scenarios.arm_thrusters.build() and run() take the
initial state, the vehicle file, the mass properties the flight software assumes,
the loop bandwidths, the limits and the integrator tolerances as keyword arguments
(SI units in build's docstring); their defaults are the values above.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim import RKF45, Scene, Simulation
from mbsim.attitude import quat_to_dcm
from mbsim.campaign import Retain, ScenarioCampaign, Uniform, UniformAttitude
from mbsim.errors import ConfigurationError
from mbsim.fsw.arm_thruster_control import (
    ArmJointControl,
    ArmLayout,
    ArmThrusterAllocation,
    HubPoseFeedback,
)
from mbsim.scenario import scenario_main
from mbsim.vehicle import VehicleDescription

MODEL = Path(__file__).resolve().parents[1] / "vehicles" / "arm_thrusters.xml"
FSW_PERIOD = 0.1  # s
R0_N = np.array([0.6, -0.48, 0.64])  # m, |R0_N| = 1
ROT_AXIS = np.array([1.0, -2.0, 2.0]) / 3.0
ROT_ANGLE = math.radians(10.0)
SIGMA0 = math.tan(ROT_ANGLE / 4.0) * ROT_AXIS
POS_TOL = 0.01  # m
ATT_TOL = 0.1  # deg
OMEGA_T, ZETA_T = 0.08, 1.0  # translational loop
OMEGA_A, ZETA_A = 0.1, 1.0  # attitude loop
OMEGA_J, ZETA_J = 2.0, 1.0  # joint loops
MAX_THRUST, MIN_THRUST, CONE = 5.0, 0.25, math.radians(45.0)
MAX_JOINT_TORQUE = 50.0  # N m
# Integrator tolerances (every component is m, rad, m/s or rad/s, of order <= 1).
RTOL, ATOL = 1e-6, 1e-7

ARM_JOINTS = (("base", "x"), ("base", "y"), ("tip", "z"), ("tip", "y"))  # Listing 8 order
JOINT_NAMES = tuple(f"arm_{k}_{part}_joint_{axis}" for k in (1, 2) for part, axis in ARM_JOINTS)
# Units of the saved time series (the columns of OUT/arm_thrusters.parquet).
SERIES_UNITS = {"r_BN_N": "m", "v_BN_N": "m/s", "sigma_BN": "-", "omega_BN_B": "rad/s",
                "T": "N", "theta": "rad", "L_hub_B": "N m"}


def vehicle_geometry(vehicle: VehicleDescription) -> dict:
    """Arm layouts, mass properties and joint inertias, from the vehicle's tables.

    Everything is evaluated in the reference configuration (all joint angles 0,
    hub frame = world frame there). Checks the layout the controller assumes.
    """
    b = vehicle.bodies
    nb = len(b.names)
    R, p = np.zeros((nb, 3, 3)), np.zeros((nb, 3))
    R[0] = np.eye(3)
    for i in range(1, nb):  # parents precede children in MuJoCo's body order
        R[i] = R[b.parent[i]] @ quat_to_dcm(b.quat[i])
        p[i] = p[b.parent[i]] + R[b.parent[i]] @ b.pos[i]
    hub = vehicle.index("body", "hub")
    if not (np.allclose(R[hub], np.eye(3)) and np.allclose(p[hub], 0.0)):
        raise ValueError("arm_thrusters: the hub must start at the world origin, unrotated")
    com = p + np.einsum("nij,nj->ni", R, b.com)
    mass = float(b.mass.sum())
    c = (b.mass[:, None] * com).sum(axis=0) / mass

    def inertia_about(point: np.ndarray, bodies: list[int]) -> np.ndarray:
        out = np.zeros((3, 3))
        for i in bodies:
            d = com[i] - point
            out += R[i] @ b.inertia[i] @ R[i].T + b.mass[i] * (d @ d * np.eye(3) - np.outer(d, d))
        return out

    def subtree(root: int) -> list[int]:
        ids = [root]
        for i in range(root + 1, nb):
            if b.parent[i] in ids:
                ids.append(i)
        return ids

    arms, joint_inertia = [], []
    j = vehicle.joints
    for k in (1, 2):
        base, tip = vehicle.index("body", f"arm_{k}_base"), vehicle.index("body", f"arm_{k}_tip")
        site = vehicle.index("site", f"thruster_{k}")
        expected = {base: ((1, 0, 0), (0, 1, 0)), tip: ((0, 0, 1), (0, 1, 0))}
        for body, axes in expected.items():
            ids = b.joints[body]
            if (len(ids) != 2 or any(j.type[i] != "hinge" for i in ids)
                    or not np.allclose(j.axis[list(ids)], axes)
                    or not np.allclose(j.anchor[list(ids)], 0)):
                raise ValueError(f"arm_thrusters: body {b.names[body]!r} must have hinges about "
                                 f"{axes} through its origin")
        s = vehicle.sites
        if (s.body[site] != tip or not np.allclose(s.pos[site][1:], 0)
                or not np.allclose(s.quat[site], [1, 0, 0, 0])):
            raise ValueError(f"arm_thrusters: thruster_{k} must lie on the x axis of arm_{k}_tip")
        if b.parent[base] != hub or b.parent[tip] != base:
            raise ValueError(f"arm_thrusters: arm {k} must be hub -> arm_{k}_base -> arm_{k}_tip")
        arms.append(ArmLayout.of(b.pos[base], quat_to_dcm(b.quat[base]), b.pos[tip]))
        for body, axes in expected.items():
            for axis in axes:
                a = R[body] @ np.array(axis, dtype=float)
                joint_inertia.append(float(a @ inertia_about(p[body], subtree(body)) @ a))
    return {"arms": arms, "mass": mass, "r_CB_B": c, "I_sc_B": inertia_about(c, list(range(nb))),
            "joint_inertia": np.array(joint_inertia)}


def build(backend: str = "mujoco", *, vehicle: str | Path = MODEL,
          r_BN_N: ArrayLike = R0_N, v_BN_N: ArrayLike = (0.0, 0.0, 0.0),
          sigma_BN: ArrayLike = SIGMA0, omega_BN_B: ArrayLike = (0.0, 0.0, 0.0),
          mass: float | None = None, I_sc_B: ArrayLike | None = None,
          omega_t: float = OMEGA_T, zeta_t: float = ZETA_T,
          omega_a: float = OMEGA_A, zeta_a: float = ZETA_A,
          omega_j: float = OMEGA_J, zeta_j: float = ZETA_J,
          max_thrust: float = MAX_THRUST, min_thrust: float = MIN_THRUST, cone: float = CONE,
          max_joint_torque: float = MAX_JOINT_TORQUE, rtol: float = RTOL, atol: float = ATOL,
          fsw_period: float = FSW_PERIOD) -> dict:
    """The scenario's simulation and the recorders the figures and metrics use.

    Every keyword defaults to the value of the module docstring. The target is the
    origin of N, at rest, sigma_RN = 0; the arms start straight, at rest.

    Args:
        backend: ``"mujoco"`` or ``"pinocchio"``.
        vehicle: MJCF file with the layout :func:`vehicle_geometry` checks.
        r_BN_N: Initial hub origin position, N components (m).
        v_BN_N: Initial hub origin velocity, N components (m/s).
        sigma_BN: Initial hub MRP attitude, B relative to N (-).
        omega_BN_B: Initial hub angular velocity, B components (rad/s).
        mass: System mass the flight software assumes (kg); None: the vehicle file's.
        I_sc_B: System inertia about its centre of mass the flight software assumes, B
            components (kg m^2); None: the vehicle file's (arms straight).
        omega_t, zeta_t: Translational loop bandwidth (rad/s) and damping ratio (-).
        omega_a, zeta_a: Attitude loop bandwidth (rad/s) and damping ratio (-).
        omega_j, zeta_j: Joint loops' bandwidth (rad/s) and damping ratio (-).
        max_thrust: Largest thrust of each thruster (N).
        min_thrust: Smallest thrust of each thruster (N), > 0.
        cone: Largest angle of a thrust from its arm's inward axis (rad).
        max_joint_torque: Joint motor torque limit (N m).
        rtol: RKF45 relative tolerance (-).
        atol: RKF45 absolute tolerance (m, rad and their rates).
        fsw_period: Flight-software period (s).
    """
    sim = Simulation()
    sim.add_task("fsw", fsw_period)
    scene = Scene.from_file(vehicle, backend=backend, integrator=RKF45(rtol=rtol, atol=atol))
    sim.add_model_to_task("fsw", scene, priority=100)
    geo = vehicle_geometry(scene.vehicle)
    if mass is not None:
        geo["mass"] = float(mass)
    if I_sc_B is not None:
        geo["I_sc_B"] = np.asarray(I_sc_B, dtype=float)
        if geo["I_sc_B"].shape != (3, 3):
            raise ConfigurationError(f"arm_thrusters: I_sc_B must be a 3 x 3 inertia (kg m^2), "
                                     f"got shape {geo['I_sc_B'].shape}")

    hub = scene.get_body("hub")  # Listing 8
    hub_origin = hub.get_origin()
    joints = [scene.get_body(name.rsplit("_joint", 1)[0]).get_scalar_joint(name)
              for name in JOINT_NAMES]

    outer = HubPoseFeedback(geo["mass"], geo["I_sc_B"], omega_t, zeta_t, omega_a, zeta_a,
                            name="hub_pose_feedback")
    outer.sc_states_in_msg.subscribe_to(hub_origin.state_out_msg)
    alloc = ArmThrusterAllocation(geo["arms"], geo["r_CB_B"], max_thrust=max_thrust,
                                  min_thrust=min_thrust, max_cone_angle=cone,
                                  name="arm_thruster_allocation")
    alloc.cmd_force_in_msg.subscribe_to(outer.cmd_force_out_msg)
    alloc.cmd_torque_in_msg.subscribe_to(outer.cmd_torque_out_msg)
    J = geo["joint_inertia"]
    joint_ctl = ArmJointControl(geo["arms"], K_p=J * omega_j ** 2, K_d=2 * zeta_j * J * omega_j,
                                max_torque=max_joint_torque, name="arm_joint_control")
    for i, joint in enumerate(joints):
        alloc.joint_in_msgs[i].subscribe_to(joint.state_out_msg)
        joint_ctl.joint_in_msgs[i].subscribe_to(joint.state_out_msg)
        joint_ctl.joint_dot_in_msgs[i].subscribe_to(joint.state_dot_out_msg)
        joint_ctl.joint_cmd_in_msgs[i].subscribe_to(alloc.joint_cmd_out_msgs[i])
        joint_ctl.joint_cmd_dot_in_msgs[i].subscribe_to(alloc.joint_cmd_dot_out_msgs[i])
    for k in range(2):
        joint_ctl.thr_force_in_msgs[k].subscribe_to(alloc.thr_force_out_msgs[k])
    joint_ctl.hub_torque_in_msg.subscribe_to(alloc.hub_torque_out_msg)

    for i, joint in enumerate(joints):  # Listing 9
        act = scene.add_joint_single_actuator(f"{joint.get_name()}_act", joint)
        act.actuator_in_msg.subscribe_to(joint_ctl.joint_torque_out_msgs[i])
    for k in (1, 2):
        scene.get_single_actuator(f"F_thruster_{k}").actuator_in_msg.subscribe_to(
            alloc.thr_force_out_msgs[k - 1])
    hub_torque_act = scene.add_torque_actuator("hub_torque_act", hub_origin)
    hub_torque_act.torque_in_msg.subscribe_to(joint_ctl.hub_torque_out_msg)
    for priority, model in ((3, outer), (2, alloc), (1, joint_ctl)):
        sim.add_model_to_task("fsw", model, priority=priority)

    hub.set_position(r_BN_N)
    hub.set_velocity(v_BN_N)
    hub.set_attitude(sigma_BN)
    hub.set_attitude_rate(omega_BN_B)

    recorders: dict[str, Any] = {  # a recorder, or a list of them, per quantity
        "hub": hub_origin.state_out_msg.recorder(),
        "thrust": [m.recorder() for m in alloc.thr_force_out_msgs],
        "joints": [j.state_out_msg.recorder() for j in joints],
        "hub_torque": joint_ctl.hub_torque_out_msg.recorder(),
    }
    for rec in [recorders["hub"], *recorders["thrust"], *recorders["joints"],
                recorders["hub_torque"]]:
        sim.add_model_to_task("fsw", rec, priority=-100)
    return {"sim": sim, "scene": scene, "recorders": recorders, "geometry": geo,
            "models": {"outer": outer, "allocation": alloc, "joint_control": joint_ctl},
            "joints": joints}


def settling_time(t: np.ndarray, error: np.ndarray, threshold: float) -> float | None:
    """First time from which ``error`` stays below ``threshold`` to the end (None if never)."""
    above = np.flatnonzero(error >= threshold)
    if not len(above):
        return float(t[0])
    if above[-1] == len(t) - 1:
        return None
    return float(t[above[-1] + 1])


def pose_errors(series: dict) -> tuple[np.ndarray, np.ndarray]:
    """The hub's position error (m) and attitude error (principal angle, deg) over time."""
    position = np.linalg.norm(series["r_BN_N"], axis=1)
    attitude = np.degrees(4.0 * np.arctan(np.linalg.norm(series["sigma_BN"], axis=1)))
    return position, attitude


def final_position_error_m(setup: dict) -> float:
    """|r_BN_N| of the hub origin at the end of the run (m)."""
    return float(np.linalg.norm(setup["recorders"]["hub"].r_BN_N[-1]))


def final_attitude_error_deg(setup: dict) -> float:
    """The hub's principal attitude angle from the target at the end of the run (deg)."""
    hub = setup["recorders"]["hub"]
    return float(pose_errors({"r_BN_N": hub.r_BN_N[-1:], "sigma_BN": hub.sigma_BN[-1:]})[1][0])


#: ``mbsim campaign arm_thrusters``: initial hub position +-0.2 m per axis about the
#: nominal, attitude within 5 deg of it, rates +-1 mrad/s, thrust limit 5 N +-10 %;
#: the hub's position and attitude every second.
CAMPAIGN = ScenarioCampaign(
    dispersions={"r_BN_N": Uniform(R0_N - 0.2, R0_N + 0.2, shape=(3,)),
                 "sigma_BN": UniformAttitude(math.radians(5.0), about=SIGMA0),
                 "omega_BN_B": Uniform(-1e-3, 1e-3, shape=(3,)),
                 "max_thrust": Uniform(0.9 * MAX_THRUST, 1.1 * MAX_THRUST)},
    retain=[Retain("recorders.hub.msg", ("r_BN_N", "sigma_BN"), period=1.0)],
    metrics={"final_position_error_m": final_position_error_m,
             "final_attitude_error_deg": final_attitude_error_deg},
    full=600.0, quick=60.0)


def run(backend: str = "mujoco", duration: float = 600.0, **parameters: Any) -> dict:
    """Run the scenario for ``duration`` (s); returns metrics and time histories.

    ``parameters`` go to :func:`build` (keyword arguments, SI units).
    """
    setup = build(backend, **parameters)
    sim, scene, rec = setup["sim"], setup["scene"], setup["recorders"]
    start = time.perf_counter()
    sim.run(duration)
    wall = time.perf_counter() - start
    hub = rec["hub"]
    t = hub.times
    series = {"t": t, "r_BN_N": hub.r_BN_N, "v_BN_N": hub.v_BN_N, "sigma_BN": hub.sigma_BN,
              "omega_BN_B": hub.omega_BN_B,
              "T": np.column_stack([r.input for r in rec["thrust"]]),
              "theta": np.column_stack([r.state for r in rec["joints"]]),
              "L_hub_B": rec["hub_torque"].torque_S}
    pos_err, att_err = pose_errors(series)
    thrust = series["T"]
    t_pos, t_att = settling_time(t, pos_err, POS_TOL), settling_time(t, att_err, ATT_TOL)
    integ = scene.integrator
    return {
        "backend": backend,
        "simulated_s": duration,
        "initial_position_error_m": float(pos_err[0]),
        "initial_attitude_error_deg": float(att_err[0]),
        "final_position_error_m": float(pos_err[-1]),
        "final_attitude_error_deg": float(att_err[-1]),
        "position_threshold_m": POS_TOL,
        "attitude_threshold_deg": ATT_TOL,
        "time_to_position_threshold_s": t_pos,
        "time_to_attitude_threshold_s": t_att,
        "time_to_both_thresholds_s": None if t_pos is None or t_att is None else max(t_pos, t_att),
        "max_thrust_N": float(thrust.max()),
        "min_thrust_N": float(thrust.min()),
        "max_hub_torque_N_m": float(np.abs(series["L_hub_B"]).max()),
        "derivative_evaluations": integ.n_evaluations,
        "integrator_steps": integ.n_steps,
        "rejected_steps": integ.n_rejected,
        "fsw_ticks": len(t),
        "wall_s": wall,
        "us_per_evaluation": 1e6 * wall / max(1, integ.n_evaluations),
        "series": series,
    }


def plot(result: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["series"]
    t = s["t"]
    position_error, attitude_error = pose_errors(s)
    paths = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    def positive(e: np.ndarray) -> np.ndarray:  # exact zeros have no logarithm
        return np.where(e > 0, e, np.nan)

    ax1.semilogy(t, positive(position_error), label=r"$|\mathbf{r}_{BN}|$")
    ax1.axhline(POS_TOL, color="k", ls="--", lw=0.8, label=f"{POS_TOL * 100:.0f} cm")
    ax2.semilogy(t, positive(attitude_error), color="C1",
                 label="principal angle")
    ax2.axhline(ATT_TOL, color="k", ls="--", lw=0.8, label=f"{ATT_TOL} deg")
    ax1.set(xlabel="Time [s]", ylabel="Translational error [m]", title="Hub position error")
    ax2.set(xlabel="Time [s]", ylabel="Attitude error [deg]", title="Hub attitude error")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="upper right")
    fig.suptitle(f"Arm-mounted thrusters, six-DOF regulation ({result['backend']} backend)")
    fig.tight_layout()
    paths.append(out / "arm_thrusters_errors.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    for k in range(2):
        ax1.plot(t, s["T"][:, k], label=f"$F_{k + 1}$")
    ax1.set(xlabel="Time [s]", ylabel="Thrust [N]", title="Thruster forces")
    styles = ("-", "--")
    for i, name in enumerate(JOINT_NAMES):
        arm = i // 4
        label = name.replace("_joint_", " ").replace("arm_", "arm ").replace("_", " ")
        ax2.plot(t, np.degrees(s["theta"][:, i]), ls=styles[arm], color=f"C{i % 4}",
                 label=label)
    ax2.set(xlabel="Time [s]", ylabel="Joint angle [deg]", title="Joint angles")
    ax1.grid(alpha=0.3)
    ax1.legend(loc="upper right")
    ax2.grid(alpha=0.3)
    ax2.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8)
    fig.tight_layout()
    paths.append(out / "arm_thrusters_actuators.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def _summary(m: dict) -> str:
    reached = m["time_to_both_thresholds_s"]
    goal = (f"below {POS_TOL * 100:.0f} cm and {ATT_TOL} deg from t = {reached:.1f} s"
            if reached is not None else f"not yet below {POS_TOL * 100:.0f} cm and {ATT_TOL} deg")
    return (f"position error {m['final_position_error_m']:.3e} m, attitude error "
            f"{m['final_attitude_error_deg']:.3e} deg at t = {m['simulated_s']:.0f} s; {goal}")


def main(argv: Sequence[str] | None = None) -> int:
    return scenario_main(argv, name="arm_thrusters", doc=__doc__, run=run,
                         units=SERIES_UNITS, plot=plot, summary=_summary, full=600.0, quick=60.0,
                         quick_help="60 s instead of 10 min (for tests)")

if __name__ == "__main__":
    raise SystemExit(main())
