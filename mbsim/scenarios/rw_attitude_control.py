"""Reaction-wheel attitude control on an articulated model
(paper: Appendix B, Listings 4-7, Fig. 8).

A free bus carries three wheel bodies on hinges (``reaction_wheels.xml``).
Point-mass Earth gravity acts on all four bodies in the scene's dynamics task.
Flight software at 10 Hz: simple navigation from the bus CoM frame, inertial
pointing (sigma_RN = 0), attitude tracking error, MRP feedback (K = 3.5,
P = 30, no integral term, with the wheel-momentum term from the measured wheel
speeds) and the wheel torque mapping -Gs u_s = L_r with 0.2 N m saturation.
The scene is integrated with RK4 at 0.1 s, as in the peer's (Basilisk's) run.

Run:  mbsim run rw_attitude_control [--backend pinocchio] [--out DIR] [--quick]
Writes DIR/rw_attitude_control.parquet (the time series: t, sigma_BR_1..3,
omega_BR_B_1..3, u_s_1..3, Omega_1..3), DIR/rw_attitude_control_errors.png
(Fig. 8), DIR/rw_attitude_control_wheels.png and DIR/rw_attitude_control.json
(metrics).

Dispersions, from Python: mbsim.scenarios.rw_attitude_control.build() and run() take
the initial state, the vehicle file, the inertia the flight software assumes, the
gains and the wheel parameters as keyword arguments (SI units in build's docstring);
their defaults are the paper's.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim import RK4, Scene, Simulation
from mbsim.campaign import Inertia, Retain, ScenarioCampaign, Uniform, UniformAttitude
from mbsim.effects.gravity import NBodyGravity
from mbsim.effects.gravity_models import MU_EARTH, GravityModel, PointMassGravityModel
from mbsim.errors import ConfigurationError
from mbsim.fsw import (
    AttitudeTrackingError,
    InertialPointing,
    MrpFeedback,
    RWArrayConfigMsg,
    RwMotorTorque,
    SimpleNav,
    VehicleConfigMsg,
)
from mbsim.fsw.adapters import ScalarJointStatesToRWSpeed
from mbsim.fsw.lqr import AttitudeLqr
from mbsim.model import Model
from mbsim.orbits import OrbitalElements, elements_to_rv
from mbsim.scenario import scenario_main

MODEL = Path(__file__).resolve().parents[1] / "vehicles" / "reaction_wheels.xml"
RPM = 2 * np.pi / 60
WHEEL_U_MAX = 0.2  # N m
WHEEL_JS = 50.0 / (6000 * RPM)  # kg m^2: HR16 small, 50 N m s at 6000 rpm
BUS_INERTIA = np.diag([900.0, 800.0, 600.0])  # kg m^2
ORBIT = OrbitalElements(a=10000e3, e=0.01, i=np.radians(33.3), raan=np.radians(48.2),
                        argp=np.radians(347.8), f=np.radians(85.3))
WHEEL_SPEEDS = tuple(rpm * RPM for rpm in (100.0, 200.0, 300.0))  # rad/s
# Units of the saved time series (the columns of OUT/rw_attitude_control.parquet).
SERIES_UNITS = {"sigma_BR": "-", "omega_BR_B": "rad/s", "u_s": "N m", "Omega": "rad/s"}


def build(backend: str = "mujoco", *, vehicle: str | Path = MODEL,
          orbit: OrbitalElements = ORBIT, sigma_BN: ArrayLike = (0.1, 0.2, -0.3),
          omega_BN_B: ArrayLike = (0.001, -0.01, 0.03), Omega: ArrayLike = WHEEL_SPEEDS,
          I_sc_B: ArrayLike = BUS_INERTIA, I_bus_B: ArrayLike | None = None,
          K: float = 3.5, P: float = 30.0, Ki: float = -1.0,
          Js: float = WHEEL_JS, u_max: float = WHEEL_U_MAX,
          sigma_RN: ArrayLike = (0.0, 0.0, 0.0), fsw_period: float = 0.1,
          gravity_field: GravityModel | None = None, K_lqr: ArrayLike | None = None) -> dict:
    """The scenario's simulation and the recorders the figures and metrics use.

    Every keyword defaults to the paper's value.

    Args:
        backend: ``"mujoco"`` or ``"pinocchio"``.
        vehicle: MJCF file of a bus ``bus`` with wheels ``rw1..rw3`` on hinges
            ``rw1Spin..rw3Spin``, spin axes along the bus axes 1, 2, 3.
        orbit: Initial osculating elements of the bus (a in m, angles in rad), about Earth.
        sigma_BN: Initial MRP attitude of the bus, B relative to N (-).
        omega_BN_B: Initial angular velocity of the bus, B relative to N, B components (rad/s).
        Omega: Initial wheel speeds relative to the bus (rad/s), one per wheel.
        I_sc_B: Bus inertia the flight software assumes, about its centre of mass, B
            components (kg m^2).
        I_bus_B: Bus body inertia of the dynamics, about its centre of mass, B components
            (kg m^2); None: the vehicle file's.
        K: MRP feedback proportional gain (N m).
        P: MRP feedback rate gain (N m s).
        Ki: MRP feedback integral gain (1/(kg m^2)); <= 0 disables the integral term.
        Js: Wheel spin-axis inertia the flight software assumes (kg m^2), each wheel.
        u_max: Wheel motor torque limit (N m), each wheel.
        sigma_RN: Reference attitude, R relative to N (-), held fixed (inertial pointing).
        fsw_period: Flight-software period and RK4 step (s).
        gravity_field: Earth's field, acting on the bus and each wheel (its targets, in
            that order); None: point-mass Earth (MU_EARTH).
        K_lqr: (3, 6) state-feedback gain on [theta_BR (rad), omega_BR_B (rad/s)] to
            the wheel motor torques (N m), :class:`mbsim.fsw.lqr.AttitudeLqr`, in
            place of the MRP feedback and torque mapping; None: the paper's loop.
    """
    sim = Simulation()
    sim.add_task("fsw", fsw_period)
    scene = Scene.from_file(vehicle, backend=backend, integrator=RK4())
    sim.add_model_to_task("fsw", scene, priority=100)  # Listing 4 onwards

    bus = scene.get_body("bus")
    wheel_bodies = [scene.get_body(f"rw{i}") for i in (1, 2, 3)]
    wheel_joints = [b.get_scalar_joint(f"rw{i}Spin") for i, b in enumerate(wheel_bodies, 1)]
    wheel_acts = [scene.add_joint_single_actuator(f"rw{i}Act", j)
                  for i, j in enumerate(wheel_joints, 1)]

    # Listing 5. No gravity-gradient torque about each body's own centre of mass:
    # the peer's (Basilisk MJScene) NBodyGravity applies point forces only, and
    # the run is compared with the peer's.
    gravity = NBodyGravity("gravity", gravity_gradient=False)
    field = PointMassGravityModel(mu=MU_EARTH) if gravity_field is None else gravity_field
    gravity.add_gravity_source("earth", field, is_central_body=True)
    gravity.add_gravity_target("bus", bus)
    for i, body in enumerate(wheel_bodies, 1):
        gravity.add_gravity_target(f"rw{i}", body)
    scene.add_model_to_dynamics_task(gravity)

    nav = SimpleNav(name="simple_nav")  # Listing 6
    nav.sc_state_in_msg.subscribe_to(bus.get_center_of_mass().state_out_msg)
    guidance = InertialPointing(sigma_RN=sigma_RN, name="inertial_pointing")
    error = AttitudeTrackingError(name="att_tracking_error")
    error.att_nav_in_msg.subscribe_to(nav.att_out_msg)
    error.att_ref_in_msg.subscribe_to(guidance.att_ref_out_msg)

    Gs_B = np.eye(3)
    rw_config = RWArrayConfigMsg.of(3)("rw_config")
    rw_config.write(time=0.0, Gs_B=Gs_B, Js=[Js] * 3, u_max=[u_max] * 3)
    veh_config = VehicleConfigMsg("vehicle_config")
    veh_config.write(time=0.0, I_sc_B=I_sc_B)
    wheel_speeds = ScalarJointStatesToRWSpeed(3, name="wheel_speeds")
    for inp, joint in zip(wheel_speeds.joint_state_in_msgs, wheel_joints):
        inp.subscribe_to(joint.state_dot_out_msg)
    control: tuple[Model, ...]
    if K_lqr is None:
        mrp = MrpFeedback(K=K, P=P, Ki=Ki, name="mrp_feedback")
        mrp.guid_in_msg.subscribe_to(error.att_guid_out_msg)
        mrp.veh_config_in_msg.subscribe_to(veh_config)
        mrp.rw_params_in_msg.subscribe_to(rw_config)
        mrp.rw_speeds_in_msg.subscribe_to(wheel_speeds.rw_speed_out_msg)
        torque_map = RwMotorTorque(Gs_B, u_max=u_max, name="rw_motor_torque")
        torque_map.veh_control_in_msg.subscribe_to(mrp.cmd_torque_out_msg)
        commands, control = torque_map.actuator_out_msgs, (mrp, torque_map)
    else:  # the wheel torques straight from a state-feedback gain (rw_lqr_attitude)
        lqr = AttitudeLqr(K_lqr, u_max=u_max, name="attitude_lqr")
        lqr.guid_in_msg.subscribe_to(error.att_guid_out_msg)
        commands, control = lqr.actuator_out_msgs, (lqr,)
    for act, msg in zip(wheel_acts, commands):  # Listing 7
        act.actuator_in_msg.subscribe_to(msg)
    for priority, model in enumerate(reversed((nav, guidance, error, wheel_speeds, *control))):
        sim.add_model_to_task("fsw", model, priority=priority)

    if I_bus_B is not None:
        bus.set_mass_properties(I_B=I_bus_B)
    r_N, v_N = elements_to_rv(MU_EARTH, orbit)
    bus.set_position(r_N)
    bus.set_velocity(v_N)
    bus.set_attitude(sigma_BN)
    bus.set_attitude_rate(omega_BN_B)
    speeds = np.asarray(Omega, dtype=float)
    if speeds.shape != (3,):
        raise ConfigurationError(f"rw_attitude_control: Omega must give 3 wheel speeds "
                                 f"(rad/s), got shape {speeds.shape}")
    for joint, speed in zip(wheel_joints, speeds):
        joint.set_velocity(speed)

    recorders: dict[str, Any] = {  # a recorder, or a list of them, per quantity
        "guidance": error.att_guid_out_msg.recorder(),
        "torques": [m.recorder() for m in commands],
        "speeds": [j.state_dot_out_msg.recorder() for j in wheel_joints],
    }
    for rec in [recorders["guidance"], *recorders["torques"], *recorders["speeds"]]:
        sim.add_model_to_task("fsw", rec, priority=-100)
    # For scenarios built on this one; "control": the attitude control law's models.
    models = {"gravity": gravity, "nav": nav, "wheel_speeds": wheel_speeds, "control": control}
    return {"sim": sim, "scene": scene, "recorders": recorders, "models": models}


def run(backend: str = "mujoco", duration: float = 600.0, **parameters: Any) -> dict:
    """Run the scenario for ``duration`` (s); returns metrics and time histories.

    ``parameters`` go to :func:`build` (keyword arguments, SI units).
    """
    setup = build(backend, **parameters)
    sim, scene, rec = setup["sim"], setup["scene"], setup["recorders"]
    start = time.perf_counter()
    sim.run(duration)
    wall = time.perf_counter() - start
    guid = rec["guidance"]
    sigma_BR, omega_BR_B = guid.sigma_BR, guid.omega_BR_B
    return {
        "backend": backend,
        "simulated_s": duration,
        **{name: metric(setup) for name, metric in CAMPAIGN.metrics.items()},
        "derivative_evaluations": scene.integrator.n_evaluations,
        "wall_s": wall,
        "us_per_evaluation": 1e6 * wall / max(1, scene.integrator.n_evaluations),
        "series": {
            "t": guid.times,
            "sigma_BR": sigma_BR,
            "omega_BR_B": omega_BR_B,
            "u_s": np.column_stack([r.input for r in rec["torques"]]),
            "Omega": np.column_stack([r.state for r in rec["speeds"]]),
        },
    }


def final_sigma_BR_norm(setup: dict) -> float:
    """|sigma_BR| at the end of the run (-)."""
    return float(np.linalg.norm(setup["recorders"]["guidance"].sigma_BR[-1]))


def final_omega_BR_norm(setup: dict) -> float:
    """|omega_BR| at the end of the run (rad/s)."""
    return float(np.linalg.norm(setup["recorders"]["guidance"].omega_BR_B[-1]))


def max_wheel_torque(setup: dict) -> float:
    """The largest wheel motor torque commanded during the run (N m)."""
    return float(max(np.abs(r.input).max() for r in setup["recorders"]["torques"]))


#: ``mbsim campaign rw_attitude_control``: initial attitude within 67 deg of the
#: nominal (|sigma| <= 0.3 about the identity), rates +-0.03 rad/s per axis, bus
#: inertia +-10 % per principal moment with its axes within 5 deg, wheel torque
#: limit 0.2 N m +-20 %; the tracking errors every second.
CAMPAIGN = ScenarioCampaign(
    dispersions={"sigma_BN": UniformAttitude(max_angle=4 * np.arctan(0.3)),
                 "omega_BN_B": Uniform(-0.03, 0.03, shape=(3,)),
                 "I_bus_B": Inertia(np.diag(BUS_INERTIA), scale=Uniform(0.9, 1.1, shape=(3,)),
                                    axes_max_angle=np.radians(5.0)),
                 "u_max": Uniform(0.8 * WHEEL_U_MAX, 1.2 * WHEEL_U_MAX)},
    retain=[Retain("recorders.guidance.msg", ("sigma_BR", "omega_BR_B"), period=1.0)],
    metrics={"final_sigma_BR_norm": final_sigma_BR_norm,
             "final_omega_BR_norm_rad_s": final_omega_BR_norm,
             "max_wheel_torque_N_m": max_wheel_torque},
    full=600.0, quick=60.0)


def plot(result: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["series"]
    t_min = s["t"] / 60.0
    paths = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    for i in range(3):
        ax1.plot(t_min, s["sigma_BR"][:, i], label=rf"$\sigma_{{BR,{i + 1}}}$")
        ax2.plot(t_min, s["omega_BR_B"][:, i], label=rf"$\omega_{{BR,{i + 1}}}$")
    ax1.set(xlabel="Time [min]", ylabel=r"Attitude error $\sigma_{BR}$ [-]",
            title="MRP attitude tracking error")
    ax2.set(xlabel="Time [min]", ylabel=r"Rate error $\omega_{BR}$ [rad/s]",
            title="Angular-rate tracking error")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    fig.suptitle(f"Reaction-wheel attitude control ({result['backend']} backend)")
    fig.tight_layout()
    paths.append(out / "rw_attitude_control_errors.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    for i in range(3):
        ax1.plot(t_min, s["u_s"][:, i], label=rf"$u_{{s,{i + 1}}}$")
        ax2.plot(t_min, s["Omega"][:, i] / RPM, label=rf"$\Omega_{i + 1}$")
    ax1.set(xlabel="Time [min]", ylabel="Motor torque [N m]", title="Wheel motor torques")
    ax2.set(xlabel="Time [min]", ylabel="Wheel speed [rpm]", title="Wheel speeds")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    fig.tight_layout()
    paths.append(out / "rw_attitude_control_wheels.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def _summary(m: dict) -> str:
    return (f"|sigma_BR| = {m['final_sigma_BR_norm']:.3e}, |omega_BR| = "
            f"{m['final_omega_BR_norm_rad_s']:.3e} rad/s at t = {m['simulated_s']:.0f} s")


def main(argv: Sequence[str] | None = None) -> int:
    return scenario_main(argv, name="rw_attitude_control", doc=__doc__, run=run,
                         units=SERIES_UNITS, plot=plot, summary=_summary, full=600.0, quick=60.0,
                         quick_help="60 s instead of 10 min (for tests)")

if __name__ == "__main__":
    raise SystemExit(main())
