"""The reaction-wheel scenario written with Basilisk's own API (bsk 2.12.1, MJScene).

The same vehicle file as mbsim's example (``mbsim/vehicles/reaction_wheels.xml``),
the same inputs (see /work/shared/NOTES.md and ``mbsim/scenarios/rw_attitude_control.py``):
orbit a = 10000 km, e = 0.01, i = 33.3 deg, RAAN = 48.2 deg, argp = 347.8 deg,
f = 85.3 deg; sigma_BN(0) = [0.1, 0.2, -0.3], omega_BN_B(0) = [0.001, -0.01,
0.03] rad/s; wheels at 100, 200, 300 rpm; point-mass Earth gravity on all four
bodies in the dynamics task; flight software at 10 Hz with Basilisk's C
modules (simpleNav, inertial3D, attTrackingError, mrpFeedback K = 3.5, P = 30,
no integral term, rwMotorTorque, clamped to +-0.2 N m); RK4 at 0.1 s.

Lean, as a benchmark should be: no visualization, one recorder (the guidance
error at 0.1 Hz). This file imports nothing from mbsim, so that its process
time is Basilisk's alone.
"""

from __future__ import annotations

from typing import Any

from bsk_common import (
    attitude_fsw,
    run,  # noqa: F401  (one sim.ExecuteSimulation to the duration)
)
from common import MODELS

MU_EARTH = 3.986004415e14  # m^3/s^2
U_MAX = 0.2  # N m
BUS_INERTIA = (900.0, 800.0, 600.0)  # kg m^2, diagonal
K, P = 3.5, 30.0
FSW_PERIOD = 0.1  # s
WHEEL_RPM = (100.0, 200.0, 300.0)


def import_basilisk() -> None:
    """Import every Basilisk module the scenario uses (timed by the worker)."""
    from Basilisk.architecture import messaging, sysModel  # noqa: F401
    from Basilisk.fswAlgorithms import attTrackingError, inertial3D, mrpFeedback, rwMotorTorque  # noqa: F401
    from Basilisk.simulation import (  # noqa: F401
        NBodyGravity,
        arrayMotorTorqueToSingleActuators,
        mujoco,
        pointMassGravityModel,
        saturationSingleActuator,
        scalarJointStatesToRWSpeed,
        simpleNav,
        svIntegrators,
    )
    from Basilisk.utilities import SimulationBaseClass, macros, orbitalMotion  # noqa: F401


def build(name: str, x: float, counter: Any = None) -> dict:
    """The simulation, initialized and with its initial state set (``x``: the duration,
    not needed to build).

    ``counter``: an optional Basilisk model added to the dynamics task, to count
    derivative evaluations (only in a separate, untimed run: a Python model in
    the dynamics task costs more than the evaluation itself).
    """
    from Basilisk.architecture import messaging
    from Basilisk.simulation import (
        NBodyGravity,
        arrayMotorTorqueToSingleActuators,
        mujoco,
        pointMassGravityModel,
        saturationSingleActuator,
        scalarJointStatesToRWSpeed,
        svIntegrators,
    )
    from Basilisk.utilities import SimulationBaseClass, macros, orbitalMotion

    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("process").addTask(sim.CreateNewTask("fsw", macros.sec2nano(FSW_PERIOD)))
    scene = mujoco.MJScene.fromFile(str(MODELS / "reaction_wheels.xml"))
    scene.ModelTag = "scene"
    sim.AddModelToTask("fsw", scene)  # first in the task: propagate, then flight software
    integrator = svIntegrators.svIntegratorRK4(scene)
    scene.setIntegrator(integrator)

    bus = scene.getBody("bus")
    wheels = [scene.getBody(f"rw{i}") for i in (1, 2, 3)]
    joints = [b.getScalarJoint(f"rw{i}Spin") for i, b in enumerate(wheels, 1)]
    acts = [scene.addJointSingleActuator(f"rw{i}Act", j) for i, j in enumerate(joints, 1)]

    gravity = NBodyGravity.NBodyGravity()
    gravity.ModelTag = "gravity"
    scene.AddModelToDynamicsTask(gravity)
    earth = pointMassGravityModel.PointMassGravityModel()
    earth.muBody = MU_EARTH
    gravity.addGravitySource("earth", earth, isCentralBody=True)
    gravity.addGravityTarget("bus", bus)
    for i, body in enumerate(wheels, 1):
        gravity.addGravityTarget(f"rw{i}", body)
    if counter is not None:
        scene.AddModelToDynamicsTask(counter)

    js = 50.0 / (6000.0 * macros.RPM)  # HR16 small: 50 N m s at 6000 rpm
    rw_config = messaging.RWArrayConfigMsgPayload()
    rw_config.numRW = 3
    rw_config.GsMatrix_B = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    rw_config.JsList = [js] * 3
    rw_config.uMax = [U_MAX] * 3
    rw_config_msg = messaging.RWArrayConfigMsg().write(rw_config)
    ixx, iyy, izz = BUS_INERTIA
    veh_config_msg = messaging.VehicleConfigMsg().write(
        messaging.VehicleConfigMsgPayload(ISCPntB_B=[ixx, 0, 0, 0, iyy, 0, 0, 0, izz]))

    speeds = scalarJointStatesToRWSpeed.ScalarJointStatesToRWSpeed()
    speeds.ModelTag = "wheel_speeds"
    speeds.setNumJoints(3)
    for i, joint in enumerate(joints):  # index, never iterate: SWIG iteration yields copies
        speeds.jointStateInMsgs[i].subscribeTo(joint.stateDotOutMsg)
    nav, guidance, error, control, torque_map = attitude_fsw(
        bus.getCenterOfMass().stateOutMsg, rw_config_msg, veh_config_msg, speeds.rwSpeedOutMsg,
        K, P)
    # Basilisk routes wheel torques as one array message; the scene takes one message per actuator.
    split = arrayMotorTorqueToSingleActuators.ArrayMotorTorqueToSingleActuators()
    split.ModelTag = "split_torques"
    split.setNumActuators(3)
    split.torqueInMsg.subscribeTo(torque_map.rwMotorTorqueOutMsg)
    limiters = []
    for i, act in enumerate(acts):
        limiter = saturationSingleActuator.SaturationSingleActuator()
        limiter.ModelTag = f"rw{i + 1}_limiter"
        limiter.setMinInput(-U_MAX)
        limiter.setMaxInput(U_MAX)
        limiter.actuatorInMsg.subscribeTo(split.actuatorOutMsgs[i])
        act.actuatorInMsg.subscribeTo(limiter.actuatorOutMsg)
        limiters.append(limiter)
    for model in (nav, guidance, error, speeds, control, torque_map, split, *limiters):
        sim.AddModelToTask("fsw", model)
    recorder = error.attGuidOutMsg.recorder(macros.sec2nano(10.0))
    sim.AddModelToTask("fsw", recorder)

    sim.InitializeSimulation()  # Basilisk takes initial states only after this
    oe = orbitalMotion.ClassicElements()
    oe.a, oe.e, oe.i = 10000e3, 0.01, 33.3 * macros.D2R
    oe.Omega, oe.omega, oe.f = 48.2 * macros.D2R, 347.8 * macros.D2R, 85.3 * macros.D2R
    r_N, v_N = orbitalMotion.elem2rv(MU_EARTH, oe)
    bus.setPosition(r_N)
    bus.setVelocity(v_N)
    bus.setAttitude([0.1, 0.2, -0.3])
    bus.setAttitudeRate([0.001, -0.01, 0.03])
    for joint, rpm in zip(joints, WHEEL_RPM):
        joint.setVelocity(rpm * macros.RPM)
    # Basilisk objects die with their last Python reference (and take the run down): keep them.
    keep = [integrator, gravity, earth, nav, guidance, error, speeds, control, torque_map, split,
            limiters, rw_config_msg, veh_config_msg, recorder, counter]
    return {"sim": sim, "scene": scene, "keep": keep, "integrator": "RK4 0.1 s"}
