"""The cross-validation's Basilisk side: its back-substitution method (BSM), bsk 2.12.1.

Two setups, each built from an mbsim vehicle file through ``bsm_setup`` so that
both describe the same mechanics (docs/bsm_validation.md):

- :func:`rw_history`: the reaction-wheel scenario with ``spacecraft.Spacecraft``
  and ``ReactionWheelStateEffector`` (wheels from ``simIncludeRW``, the
  ``BalancedWheels`` model), the flight software of ``bsk_rw.py`` (simpleNav,
  inertial3D, attTrackingError, mrpFeedback, rwMotorTorque) at 10 Hz, point-mass
  Earth gravity, RK4 at 0.1 s; initial state and parameters from
  ``mbsim/scenarios/rw_attitude_control.py``.
- :func:`panel_history`: a hub with ``HingedRigidBodyStateEffector`` panels (spring
  and damper at each hinge), no gravity, RK4.

Each returns the state history sampled at every step (:data:`History`): the
hub frame B's r_BN_N (m), v_BN_N (m/s), sigma_BN, omega_BN_B (rad/s), and the
wheel speeds Omega (rad/s), motor torques u_s (N m, commanded at the sample
time, applied over the next step) and guidance errors
sigma_BR, omega_BR_B (rad/s), or the panel's theta (rad, mbsim's joint
coordinate) and theta_dot (rad/s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mbsim.effects.gravity_models import MU_EARTH
from mbsim.orbits import elements_to_rv
from mbsim.scenarios import rw_attitude_control as rw
from mbsim.vehicle import load_vehicle

from bsk_common import attitude_fsw
from bsk_rw import FSW_PERIOD, U_MAX, K, P
from bsm_setup import RigidHub, balanced_wheel_hub, hinged_panels

History = dict[str, np.ndarray]  # name -> (n,) or (n, k) samples; "t" in s
PANEL_MODEL = Path(__file__).resolve().parent / "hinged_panel.xml"
WHEELS = ("rw1", "rw2", "rw3")  # the wheel bodies of the scenario's vehicle


def _column(v: np.ndarray) -> list[list[float]]:
    return [[float(x)] for x in v]


def _spacecraft(hub: RigidHub, step: float) -> tuple[object, object, object]:
    """A Basilisk simulation with one task of ``step`` s, a Spacecraft with ``hub``'s
    mass properties, and the Spacecraft's RK4 integrator (keep a reference to it while
    the simulation runs: Basilisk objects die with their last Python reference)."""
    from Basilisk.simulation import spacecraft, svIntegrators
    from Basilisk.utilities import SimulationBaseClass, macros

    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("process").addTask(sim.CreateNewTask("task", macros.sec2nano(step)))
    sc = spacecraft.Spacecraft()
    sc.ModelTag = "spacecraft"
    sc.hub.mHub = hub.mass
    sc.hub.r_BcB_B = _column(hub.r_BcB_B)
    sc.hub.IHubPntBc_B = hub.I_Bc_B.tolist()
    integrator = svIntegrators.svIntegratorRK4(sc)
    sc.setIntegrator(integrator)
    sim.AddModelToTask("task", sc, 10)
    return sim, sc, integrator


def _set_hub_state(sc: object, r_BN_N: np.ndarray, v_BN_N: np.ndarray, sigma_BN: np.ndarray,
                   omega_BN_B: np.ndarray) -> None:
    """Set the states of the hub frame B (Basilisk's ``r_CN_NInit`` and ``v_CN_NInit``
    are the composite centre of mass's, mbsim sets the body origin's: set B's
    states after initialization instead)."""
    hub = sc.hub
    for name, value in ((hub.nameOfHubPosition, r_BN_N), (hub.nameOfHubVelocity, v_BN_N),
                        (hub.nameOfHubSigma, sigma_BN), (hub.nameOfHubOmega, omega_BN_B)):
        sc.dynManager.getStateObject(name).setState(_column(np.asarray(value, dtype=float)))


def _run(sim: object, duration: float) -> None:
    from Basilisk.utilities import macros

    sim.ConfigureStopTime(macros.sec2nano(duration))
    sim.ExecuteSimulation()


def _hub_history(rec: object) -> History:
    return {"t": rec.times() * 1e-9, "r_BN_N": np.array(rec.r_BN_N),
            "v_BN_N": np.array(rec.v_BN_N), "sigma_BN": np.array(rec.sigma_BN),
            "omega_BN_B": np.array(rec.omega_BN_B)}


def rw_history(duration: float = 600.0, hub: RigidHub | None = None,
               vehicle: Path = rw.MODEL) -> History:
    """The reaction-wheel scenario in BSM, sampled every 0.1 s up to ``duration`` (s).

    ``hub``: BSM's hub; None: the bus carrying the wheels' mass and whole inertia
    (``balanced_wheel_hub``, the setup that matches the hinged wheels). The naive
    setup passes the bus alone. ``vehicle``: the MJCF file both sides read.
    """
    from Basilisk.architecture import messaging
    from Basilisk.simulation import reactionWheelStateEffector
    from Basilisk.utilities import macros, simIncludeGravBody, simIncludeRW

    with_wheels, _, wheels = balanced_wheel_hub(load_vehicle(vehicle), "bus", WHEELS)
    sim, sc, integrator = _spacecraft(with_wheels if hub is None else hub, FSW_PERIOD)
    gravity = simIncludeGravBody.gravBodyFactory()
    earth = gravity.createEarth()
    earth.isCentralBody = True
    earth.mu = MU_EARTH
    gravity.addBodiesTo(sc)

    factory = simIncludeRW.rwFactory()
    for wheel, speed in zip(wheels, rw.WHEEL_SPEEDS):
        factory.create("custom", wheel.gsHat_B.tolist(), Omega=float(speed / macros.RPM),
                       rWB_B=wheel.rWB_B.tolist(), Js=wheel.Js, u_max=U_MAX,
                       RWModel=messaging.BalancedWheels)
        # the factory's Jt (Js / 2) and mass do not enter BalancedWheels' dynamics
    effector = reactionWheelStateEffector.ReactionWheelStateEffector()
    factory.addToSpacecraft("wheels", effector, sc)
    sim.AddModelToTask("task", effector, 20)  # before the hub: reads the held command

    rw_config_msg = factory.getConfigMessage()
    veh_config_msg = messaging.VehicleConfigMsg().write(
        messaging.VehicleConfigMsgPayload(ISCPntB_B=rw.BUS_INERTIA.ravel().tolist()))
    nav, guidance, error, control, torque_map = attitude_fsw(
        sc.scStateOutMsg, rw_config_msg, veh_config_msg, effector.rwSpeedOutMsg, K, P)
    effector.rwMotorCmdInMsg.subscribeTo(torque_map.rwMotorTorqueOutMsg)
    for model in (nav, guidance, error, control, torque_map):
        sim.AddModelToTask("task", model, 0)
    period = macros.sec2nano(FSW_PERIOD)
    recorders = (sc.scStateOutMsg.recorder(period), effector.rwSpeedOutMsg.recorder(period),
                 error.attGuidOutMsg.recorder(period))
    # The torque the effector applies (after its u_max clamp), each wheel's u_current.
    applied = [effector.rwOutMsgs[i].recorder(period) for i in range(len(wheels))]
    for rec in (*recorders, *applied):
        sim.AddModelToTask("task", rec, -10)

    sim.InitializeSimulation()
    r_N, v_N = elements_to_rv(MU_EARTH, rw.ORBIT)
    # sigma_BN, omega_BN_B (rad/s): rw_attitude_control.build's defaults
    _set_hub_state(sc, r_N, v_N, np.array([0.1, 0.2, -0.3]), np.array([0.001, -0.01, 0.03]))
    # The effector reports at t the torque it applied over the step ending at t, which
    # the flight software commanded one step before: run one step more and shift it.
    _run(sim, duration + FSW_PERIOD)
    state, speeds, guid = recorders
    out = _hub_history(state)
    out.update(Omega=np.array(speeds.wheelSpeeds)[:, :len(wheels)],
               sigma_BR=np.array(guid.sigma_BR), omega_BR_B=np.array(guid.omega_BR_B))
    out = {name: samples[:-1] for name, samples in out.items()}
    out["u_s"] = np.column_stack([np.array(rec.u_current)[1:] for rec in applied])
    return out


def panel_history(duration: float, step: float, sigma_BN: np.ndarray, omega_BN_B: np.ndarray,
                  theta: np.ndarray, theta_dot: np.ndarray, vehicle: Path = PANEL_MODEL,
                  panels: tuple[str, ...] = ("panel",)) -> History:
    """A hub with hinged panels (bodies ``panels`` of ``vehicle``) in BSM, free of
    external forces, RK4 at ``step`` (s), sampled every step up to ``duration`` (s).

    B starts at rest at N's origin with attitude ``sigma_BN`` and rate ``omega_BN_B``
    (rad/s), the panels at mbsim's joint coordinates ``theta`` (rad) and rates
    ``theta_dot`` (rad/s), one per panel; the history's theta and theta_dot have one
    column per panel.
    """
    from Basilisk.simulation import hingedRigidBodyStateEffector
    from Basilisk.utilities import macros

    hub, params = hinged_panels(load_vehicle(vehicle), "hub", panels)
    sim, sc, integrator = _spacecraft(hub, step)
    period = macros.sec2nano(step)
    effectors, hinges = [], []  # effectors: Basilisk objects die with their last reference
    for p, q, q_dot in zip(params, np.ravel(theta), np.ravel(theta_dot), strict=True):
        panel = hingedRigidBodyStateEffector.HingedRigidBodyStateEffector()
        panel.ModelTag = p.joint
        panel.mass = p.mass
        panel.IPntS_S = np.diag(p.IPntS_S).tolist()
        panel.d = p.d
        panel.k = p.k
        panel.c = p.c
        panel.thetaRef = p.theta_ref
        panel.r_HB_B = _column(p.r_HB_B)
        panel.dcm_HB = p.dcm_HB.tolist()
        panel.thetaInit = q - p.theta_offset
        panel.thetaDotInit = q_dot
        sc.addStateEffector(panel)
        sim.AddModelToTask("task", panel, 20)
        hinges.append(panel.hingedRigidBodyOutMsg.recorder(period))
        effectors.append(panel)
    state = sc.scStateOutMsg.recorder(period)
    for rec in (state, *hinges):
        sim.AddModelToTask("task", rec, -10)
    sim.InitializeSimulation()
    _set_hub_state(sc, np.zeros(3), np.zeros(3), sigma_BN, omega_BN_B)
    _run(sim, duration)
    out = _hub_history(state)
    out.update(theta=np.column_stack([np.array(r.theta) + p.theta_offset
                                      for r, p in zip(hinges, params)]),
               theta_dot=np.column_stack([np.array(r.thetaDot) for r in hinges]))
    return out
