"""A scenario's mbsim flight software on a Basilisk plant: Basilisk's MJScene, same file.

For scenarios whose control law has no Basilisk module (the arm-mounted
thrusters' cascaded controller), the Basilisk version is what a Basilisk user
would write: MJScene loads the same vehicle file, the same integrator and
tolerances propagate it, Basilisk's actuators take the commands, and one
Python ``SysModel`` in the flight-software task runs the control law. The law
itself is the example's own models (built by its ``build``, so gains, limits
and geometry are the example's), fed from Basilisk's frame and joint messages
and writing Basilisk's actuator messages. The example's mbsim scene is built
but never run; its initial state is copied onto Basilisk's scene.

The bridge refuses (Unavailable) what it cannot reproduce faithfully: more
than one task, models in the scene's dynamics task (they would run in Python
at every evaluation), ball joints, or inputs read from scene messages it does
not translate.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from bsk_common import run  # noqa: F401  (one sim.ExecuteSimulation to the duration)
from common import Unavailable, build_setup, load_example, run_parameter

_MODULES: dict[str, Any] = {}


def import_basilisk() -> None:
    from Basilisk.architecture import messaging, sysModel  # noqa: F401
    from Basilisk.simulation import mujoco, svIntegrators  # noqa: F401
    from Basilisk.utilities import SimulationBaseClass, macros  # noqa: F401


def _integrator(bsk_scene: Any, integ: Any) -> tuple[Any, str]:
    from Basilisk.simulation import svIntegrators

    name = type(integ).__name__
    if name == "RK4" and integ.max_step is None:
        return svIntegrators.svIntegratorRK4(bsk_scene), "RK4"
    if name == "RKF45" and np.ndim(integ.rtol) == 0 and np.ndim(integ.atol) == 0:
        out = svIntegrators.svIntegratorRKF45(bsk_scene)
        out.relTol, out.absTol = float(integ.rtol), float(integ.atol)
        return out, f"RKF45 rtol {integ.rtol:g} atol {integ.atol:g}"
    raise Unavailable(f"no Basilisk counterpart wired for mbsim's {integ!r}")


class _Plant:
    """Name-for-name lookups of mbsim scene objects in the Basilisk scene."""

    def __init__(self, mscene: Any, bscene: Any) -> None:
        self.m, self.b = mscene, bscene
        self.v = mscene.vehicle

    def body(self, body_id: int) -> Any:
        return self.b.getBody(self.v.bodies.names[body_id])

    def frame(self, frame: Any) -> Any:
        body = self.body(frame.body_id)
        prefix = self.v.bodies.names[frame.body_id] + "."
        if frame.name == prefix + "origin":
            return body.getOrigin()
        if frame.name == prefix + "com":
            return body.getCenterOfMass()
        return body.getSite(frame.name)

    def joint(self, joint_id: int) -> Any:
        body = self.body(int(self.v.joints.body[joint_id]))
        return body.getScalarJoint(self.v.joints.names[joint_id])


def _scene_messages(mscene: Any) -> tuple[dict, dict, set]:
    """Scene-written messages: frames, joints (translatable), and the rest."""
    try:
        frames = {id(f.state_out_msg): f for f in mscene._frame_list}
        joints = {}
        for j in mscene._joints.values():
            joints[id(j.state_out_msg)] = (j, "stateOutMsg")
            joints[id(j.state_dot_out_msg)] = (j, "stateDotOutMsg")
        constant = {id(b.mass_properties_out_msg) for b in mscene._bodies.values()}
    except AttributeError as exc:
        raise Unavailable(f"mbsim's Scene internals changed ({exc}); "
                          "update benchmarks/bsk_bridge.py") from exc
    others = {id(m) for m in mscene.output_messages()} - constant
    return frames, joints, others


def build(name: str, x: float, counter: Any = None) -> dict:
    """The Basilisk setup, initialized, for ``run`` to the duration ``x``."""
    if name not in _MODULES:
        module = load_example(name)
        if run_parameter(module)[0] != "duration":
            raise Unavailable("its run() stages the simulation itself (not one sim.run); "
                              "write a Basilisk port for it")
        _MODULES[name] = module
    return _build(_MODULES[name], counter)


def _build(module: Any, counter: Any = None) -> dict:
    from Basilisk.architecture import messaging, sysModel
    from Basilisk.simulation import mujoco
    from Basilisk.utilities import SimulationBaseClass, macros

    from mbsim.attitude import quat_to_mrp
    from mbsim.messages import Recorder
    from mbsim.scene import (
        ForceActuator,
        ForceTorqueActuator,
        InertialForceActuator,
        SingleActuator,
        TorqueActuator,
    )

    msim, mscene, _ = build_setup(module, "mujoco")
    if mscene.vehicle.composed_mjcf:
        raise Unavailable("its vehicle is composed of several files (Scene.from_files) with "
                          "mbsim's exact weld; the peer's MJScene loads one file and solves "
                          "welds softly")
    if len(msim.tasks) != 1:
        raise Unavailable("the bridge handles one task; write a Basilisk port for this scenario")
    if mscene.dynamics_models:
        names = ", ".join(m.name for m in mscene.dynamics_models)
        raise Unavailable(f"models in the dynamics task ({names}) would run in Python at every "
                          "evaluation; write a Basilisk port with Basilisk's C modules")
    task = msim.tasks[0]
    fsw = [m for m in task.models if m is not mscene and not isinstance(m, Recorder)]

    sim = SimulationBaseClass.SimBaseClass()
    period_ns = macros.sec2nano(task.period)
    sim.CreateNewProcess("process").addTask(sim.CreateNewTask("fsw", period_ns))
    bscene = mujoco.MJScene.fromFile(mscene.vehicle.source)
    bscene.ModelTag = "scene"
    sim.AddModelToTask("fsw", bscene)  # first: propagate, then flight software
    integrator, integ_label = _integrator(bscene, mscene.integrator)
    bscene.setIntegrator(integrator)
    if counter is not None:
        bscene.AddModelToDynamicsTask(counter)
    plant = _Plant(mscene, bscene)

    # Inputs: every FSW input on a scene message reads a bridge message instead,
    # which the SysModel fills from the Basilisk counterpart at each tick.
    frames, joints, others = _scene_messages(mscene)
    bridges: dict[int, tuple[Any, Any, str]] = {}
    for model in fsw:
        for inp in model.input_messages():
            src = inp.source
            if src is None:
                continue
            if id(src) not in bridges:
                if id(src) in frames:
                    bsk = plant.frame(frames[id(src)]).stateOutMsg
                    bridges[id(src)] = (type(src)(f"bridge.{src.name}"), bsk, "frame")
                elif id(src) in joints:
                    joint, attr = joints[id(src)]
                    bsk = getattr(plant.joint(joint.id), attr)
                    bridges[id(src)] = (type(src)(f"bridge.{src.name}"), bsk, "joint")
                elif id(src) in others:
                    raise Unavailable(f"{inp.label} reads {src.name}, "
                                      "which the bridge does not translate")
                else:
                    continue  # written by the script or by another FSW model
            inp.subscribe_to(bridges[id(src)][0])
    frame_in = [(b[0].payload, b[1]) for b in bridges.values() if b[2] == "frame"]
    joint_in = [(b[0].payload.state, b[1]) for b in bridges.values() if b[2] == "joint"]
    stamped = [b[0] for b in bridges.values()]

    # Outputs: one Basilisk actuator per mbsim scene actuator, fed from the same FSW message.
    outputs: list[tuple[Any, Any, Any, tuple | None]] = []  # (writer, payload, setter, range)
    keep: list[Any] = [integrator, counter]
    for act in mscene.actuators:
        links = [i for i in act.input_messages() if i.is_linked()]
        if not links:
            continue
        if isinstance(act, SingleActuator):
            if act.frame is None:
                if float(act.gear) != 1.0:
                    raise Unavailable(f"joint actuator {act.name} has gear {act.gear}")
                jid = int(np.flatnonzero(mscene.vehicle.joints.dof_adr == act.dof)[0])
                bact = bscene.addJointSingleActuator(act.name, plant.joint(jid))
            else:
                bact = bscene.getSingleActuator(act.name)  # the file's <motor site=...>
            pairs = [(bact.actuatorInMsg, messaging.SingleActuatorMsg(),
                      messaging.SingleActuatorMsgPayload(), "input", act.actuator_in_msg,
                      act.ctrl_range)]
        elif isinstance(act, (TorqueActuator, ForceActuator, ForceTorqueActuator)):
            site = plant.frame(act.frame)
            adders = {TorqueActuator: bscene.addTorqueActuator,
                      ForceActuator: bscene.addForceActuator,
                      ForceTorqueActuator: bscene.addForceTorqueActuator}
            bact = adders[type(act)](act.name, site)
            pairs = []
            if isinstance(act, (ForceActuator, ForceTorqueActuator)):
                pairs.append((bact.forceInMsg, messaging.ForceAtSiteMsg(),
                              messaging.ForceAtSiteMsgPayload(), "force_S", act.force_in_msg, None))
            if isinstance(act, (TorqueActuator, ForceTorqueActuator)):
                pairs.append((bact.torqueInMsg, messaging.TorqueAtSiteMsg(),
                              messaging.TorqueAtSiteMsgPayload(), "torque_S", act.torque_in_msg,
                              None))
        elif isinstance(act, InertialForceActuator):
            raise Unavailable(
                f"{act.name}: Basilisk's MJScene has no inertial-frame force actuator")
        else:
            raise Unavailable(f"{act.name}: actuator type {type(act).__name__} not bridged")
        for bsk_in, bsk_msg, payload, field, mbsim_in, ctrl in pairs:
            if mbsim_in.source is None:
                continue
            bsk_in.subscribeTo(bsk_msg)
            src = mbsim_in.source.payload._arrays[field]
            outputs.append((bsk_msg.addAuthor(), payload, (field, src), ctrl))
            keep += [bact, bsk_msg, payload]

    class FlightSoftware(sysModel.SysModel):
        """The example's FSW models, in their task order, between Basilisk messages."""

        def __init__(self) -> None:
            super().__init__()
            self.ModelTag = "mbsim_fsw"
            self.seconds = 0.0  # time spent here, to tell FSW cost from dynamics cost

        def Reset(self, current_nanos: int) -> None:
            for model in fsw:
                model.reset(current_nanos * 1e-9)

        def UpdateState(self, current_nanos: int) -> None:
            start = time.perf_counter()
            t = current_nanos * 1e-9
            for payload, bsk in frame_in:
                s = bsk.read()
                payload.r_BN_N[:] = s.r_BN_N
                payload.v_BN_N[:] = s.v_BN_N
                payload.sigma_BN[:] = s.sigma_BN
                payload.omega_BN_B[:] = s.omega_BN_B
            for arr, bsk in joint_in:
                arr[()] = bsk.read().state
            for msg in stamped:
                msg.stamp(t)
            for model in fsw:
                model.update(t)
            for writer, payload, (field, src), ctrl in outputs:
                value = src.tolist()
                if ctrl is not None:
                    value = min(max(value, ctrl[0]), ctrl[1])
                setattr(payload, field, value)
                writer(payload, self.moduleID, current_nanos)
            self.seconds += time.perf_counter() - start

    fsw_model = FlightSoftware()
    sim.AddModelToTask("fsw", fsw_model)
    first = next(iter(bridges.values()))[1] if bridges else bscene.stateOutMsg
    recorder = first.recorder(period_ns)  # the one recorder of a lean setup
    sim.AddModelToTask("fsw", recorder)
    sim.InitializeSimulation()

    # Initial state: the mbsim scene's, joint by joint (MuJoCo's layout on both sides).
    q, v, j = mscene.q, mscene.v, mscene.vehicle.joints
    for i, kind in enumerate(j.type):
        qa, da = int(j.qpos_adr[i]), int(j.dof_adr[i])
        if kind == "free":
            body = plant.body(int(j.body[i]))
            body.setPosition(q[qa : qa + 3].tolist())
            body.setAttitude(quat_to_mrp(q[qa + 3 : qa + 7]).tolist())
            body.setVelocity(v[da : da + 3].tolist())
            body.setAttitudeRate(v[da + 3 : da + 6].tolist())
        elif kind in ("hinge", "slide"):
            joint = plant.joint(i)
            joint.setPosition(float(q[qa]))
            joint.setVelocity(float(v[da]))
        else:
            raise Unavailable(f"joint {j.names[i]!r}: {kind} joints are not bridged")
    keep += [fsw_model, recorder, msim, fsw]
    return {"sim": sim, "scene": bscene, "keep": keep, "fsw": fsw_model, "integrator": integ_label}
