"""The branching-panel deployment written with Basilisk's own API (bsk 2.12.1, MJScene).

Same vehicle file as mbsim's example (``mbsim/vehicles/branching_panels.xml``)
and the same scenario (``mbsim/scenarios/branching_panels.py``): three legs of
``leg`` seconds (5400 s in the paper; shorter legs run the profiles faster,
v_max x 5400/leg, a_max x (5400/leg)^2, as the example does); in leg k the
panels of LEGS[k] follow trapezoidal profiles from their stowed angles to 0
with joint PIDs (K_p = 0.1, K_d = 0.002, K_i = 1e-4) in the dynamics task,
the others locked through ``constrainedStateInMsg``; at the end of a leg its
panels are latched where they stand. RKF45, rtol 1e-5, atol 1e-6, task 10 s.

Basilisk's own ways, where they differ from mbsim's (documented, not hidden):
the profiles go through ``ScalarJointStateInterpolator`` (linear between
samples; 1000 per profile here, the shipped example uses 100); locks and the
file's joint ranges are MuJoCo's soft constraints, with the shipped example's
softened lock settings (solref (5, 1), solimp (0.8, 0.95, 0.001, 0.5, 2)),
without which the run takes ten times the evaluations; Basilisk's
JointPIDController takes K_i (see NOTES.md on whether it integrates).
No visualization, one recorder. Imports nothing from mbsim.

``python_pid=True`` replaces the six compiled PIDs by a Python model,
``PythonJointPID`` (a ``sysModel.SysModel``), wired and scheduled exactly as
the C++ ones (same messages, same dynamics task, same priority): the peer's
"deploy panels with a Python PID model" case, on this scenario. Everything
else is identical.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from bsk_common import run as _run_to
from common import MODELS

PANELS = ("10", "1p", "1n", "20", "2p", "2n")
LEGS = (("10", "20"), ("1p", "2p"), ("1n", "2n"))
STOWED = {"10": math.pi / 2, "1p": math.pi, "1n": math.pi, "20": math.pi, "2p": math.pi,
          "2n": math.pi}
V_MAX, A_MAX = math.radians(0.05), math.radians(1e-4)
KP, KD, KI = 0.1, 0.002, 1e-4
TASK = 10.0  # s
SAMPLES = 1000


def import_basilisk() -> None:
    from Basilisk.architecture import messaging  # noqa: F401
    from Basilisk.simulation import MJJointPIDController, mujoco, svIntegrators  # noqa: F401
    from Basilisk.utilities import SimulationBaseClass, macros  # noqa: F401


_PYTHON_PID: Any = None


def python_pid_class() -> Any:
    """``PythonJointPID``: Basilisk's JointPIDController written as a Python SysModel.

    The law is the compiled controller's, term by term and in its order of
    operations (Basilisk's ``PIDController.h``)::

        u = Kp (q_des - q) + Kd (qd_des - qd) + Ki integral

    and so is the integral: the C++ controller registers an ``integralError``
    state (set to 0) but never sets its derivative, so the integral stays 0
    and the Ki term contributes nothing (NOTES.md; checked on bsk 2.12.1:
    ``getIntegralError()`` is 0.0 after a run, and K_i = 0 gives the same run
    bit for bit). This model keeps that behaviour without the state:
    ``integral`` is a plain attribute, 0 from ``Reset`` on, never integrated
    (a true integral would need a ``StatefulSysModel`` and ``setDerivative`` at
    every evaluation, which would cost the Python model more, and would no
    longer be the C++ law). With the same arithmetic the run is the C++ run's,
    bit for bit.

    Inputs are read the way Basilisk's own Python PID example
    (``examples/mujoco/scenarioDeployPanels.py``) reads them, by calling the
    readers at each update; the output payload is allocated once. ``calls``
    counts updates: in the dynamics task, one per derivative evaluation.
    """
    global _PYTHON_PID
    if _PYTHON_PID is not None:
        return _PYTHON_PID
    from Basilisk.architecture import messaging, sysModel

    class PythonJointPID(sysModel.SysModel):
        def __init__(self, kp: float, kd: float, ki: float) -> None:
            super().__init__()
            self.Kp, self.Kd, self.Ki = kp, kd, ki
            self.integral = 0.0
            self.calls = 0
            self.desiredPosInMsg = messaging.ScalarJointStateMsgReader()
            self.desiredVelInMsg = messaging.ScalarJointStateMsgReader()
            self.measuredPosInMsg = messaging.ScalarJointStateMsgReader()
            self.measuredVelInMsg = messaging.ScalarJointStateMsgReader()
            self.outputOutMsg = messaging.SingleActuatorMsg()
            self._payload = messaging.SingleActuatorMsgPayload()

        def Reset(self, current_nanos: int) -> None:
            self.integral = 0.0
            self.calls = 0

        def UpdateState(self, current_nanos: int) -> None:
            self.calls += 1
            position_error = self.desiredPosInMsg().state - self.measuredPosInMsg().state
            velocity_error = self.desiredVelInMsg().state - self.measuredVelInMsg().state
            payload = self._payload
            payload.input = (self.Kp * position_error + self.Kd * velocity_error
                             + self.Ki * self.integral)
            self.outputOutMsg.write(payload, current_nanos, self.moduleID)

    _PYTHON_PID = PythonJointPID
    return PythonJointPID


def trapezoid(start: float, stop: float, v_max: float, a_max: float, n: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (from the profile's start), positions and rates of a rest-to-rest move."""
    dist = abs(stop - start)
    t_acc = v_max / a_max
    if a_max * t_acc**2 > dist:  # never reaches v_max: triangular
        t_acc, t_cruise = math.sqrt(dist / a_max), 0.0
    else:
        t_cruise = (dist - a_max * t_acc**2) / v_max
    peak = a_max * t_acc
    t = np.linspace(0.0, 2 * t_acc + t_cruise, n)
    rate = np.minimum.reduce([a_max * t, np.full(n, peak), a_max * (t[-1] - t)])
    # position: the integral of the rate, piecewise exactly
    s = np.where(t < t_acc, 0.5 * a_max * t**2,
                 np.where(t < t_acc + t_cruise, 0.5 * a_max * t_acc**2 + peak * (t - t_acc),
                          dist - 0.5 * a_max * (t[-1] - t) ** 2))
    sign = 1.0 if stop >= start else -1.0
    return t, start + sign * s, sign * rate


def build(name: str, leg: float, counter: Any = None, python_pid: bool = False) -> dict:
    """The initialized scenario; ``python_pid`` selects ``PythonJointPID`` for the
    compiled JointPIDController (nothing else changes)."""
    from Basilisk.architecture import messaging
    from Basilisk.simulation import MJJointPIDController, mujoco, svIntegrators
    from Basilisk.utilities import SimulationBaseClass, macros

    speed = 5400.0 / leg
    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("process").addTask(sim.CreateNewTask("dynamics", macros.sec2nano(TASK)))
    scene = mujoco.MJScene.fromFile(str(MODELS / "branching_panels.xml"))
    scene.ModelTag = "scene"
    sim.AddModelToTask("dynamics", scene)
    integrator = svIntegrators.svIntegratorRKF45(scene)
    integrator.relTol, integrator.absTol = 1e-5, 1e-6
    scene.setIntegrator(integrator)
    if counter is not None:
        scene.AddModelToDynamicsTask(counter)

    pid_class = python_pid_class() if python_pid else None
    joints = {p: scene.getBody(f"panel_{p}").getScalarJoint(f"panel_{p}_deploy") for p in PANELS}
    keep: list[Any] = [integrator, counter]
    pids: list[Any] = []
    for k, panels in enumerate(LEGS):
        for p in panels:
            act = scene.addJointSingleActuator(f"panel_{p}_deploy", joints[p])
            t, pos, rate = trapezoid(STOWED[p], 0.0, V_MAX * speed, A_MAX * speed**2, SAMPLES)
            t_ns = (t + k * leg) * 1e9
            interps = []
            for values in (pos, rate):
                interp = mujoco.ScalarJointStateInterpolator()
                interp.setDataPoints(np.column_stack([t_ns, values]), 1)
                interps.append(interp)
            if pid_class is not None:
                pid = pid_class(KP, KD, KI)
            else:
                pid = MJJointPIDController.JointPIDController()
                pid.setProportionalGain(KP)
                pid.setDerivativeGain(KD)
                pid.setIntegralGain(KI)
            pid.ModelTag = f"pid_{p}"
            pid.desiredPosInMsg.subscribeTo(interps[0].interpolatedOutMsg)
            pid.desiredVelInMsg.subscribeTo(interps[1].interpolatedOutMsg)
            pid.measuredPosInMsg.subscribeTo(joints[p].stateOutMsg)
            pid.measuredVelInMsg.subscribeTo(joints[p].stateDotOutMsg)
            act.actuatorInMsg.subscribeTo(pid.outputOutMsg)
            scene.AddModelToDynamicsTask(interps[0], 50)
            scene.AddModelToDynamicsTask(interps[1], 49)
            scene.AddModelToDynamicsTask(pid, 25)
            keep += [act, pid, *interps]  # a model without a Python reference segfaults
            pids.append(pid)
    setup = {"sim": sim, "scene": scene, "joints": joints, "keep": keep, "locks": {},
             "leg": leg, "simulated_s": 3 * leg,
             "integrator": "RKF45 rtol 1e-05 atol 1e-06, task 10 s"}
    if pid_class is not None:
        # Every PID runs at every evaluation of the dynamics task: the count of its
        # updates is the run's derivative evaluations (no separate counting run).
        setup["evaluations"] = lambda: pids[0].calls
    for p in PANELS:
        _lock(setup, p, STOWED[p], messaging)
    recorder = joints["10"].stateOutMsg.recorder()
    sim.AddModelToTask("dynamics", recorder)
    keep.append(recorder)
    sim.InitializeSimulation()  # Basilisk takes initial states and constraint settings only now
    for p in PANELS:
        eq = joints[p].getConstrainedEquality()
        eq.setSolref(5, 1)
        eq.setSolimp(0.8, 0.95, 0.001, 0.5, 2)
        joints[p].setPosition(STOWED[p])
    return setup


def _lock(setup: dict, panel: str, angle: float, messaging: Any) -> None:
    msg = messaging.ScalarJointStateMsg()
    payload = messaging.ScalarJointStateMsgPayload()
    payload.state = angle
    msg.write(payload, 0, -1)
    setup["joints"][panel].constrainedStateInMsg.subscribeTo(msg)
    setup["locks"][panel] = msg  # a message must outlive its subscribers


def run(setup: dict, leg: float) -> float:
    """The three legs; wall time of the simulation (the legs' ExecuteSimulation)."""
    from Basilisk.architecture import messaging

    wall = 0.0
    for k, panels in enumerate(LEGS):
        for p in panels:
            setup["joints"][p].constrainedStateInMsg.unsubscribe()
        wall += _run_to(setup, (k + 1) * leg)
        for p in panels:  # latched where they stand
            _lock(setup, p, float(setup["joints"][p].stateOutMsg.read().state), messaging)
    return wall
