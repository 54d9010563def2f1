"""VideoRecorder: what a video of a scene needs, sampled at the ticks of one task.

It adds message recorders (:class:`mbsim.Recorder`) to the task, so a run that was
one compiled call stays one: the configuration q is assembled after the run from
messages the scene publishes anyway,

- a free joint from its body's origin frame state (r_BN_N, sigma_BN -> quaternion),
- a hinge or slide from its joint state,
- a ball joint from the origin frames of its body and of the parent body
  (``beta_child = beta_parent (x) beta_file (x) q_ball``, with ``beta_file`` the
  body's orientation in the file),

and the loads from the messages the scene's frame actuators read: a site motor's
``gear * input`` (its force and torque parts), a force or torque actuator's vector.
Joint actuators are drawn as their hinge axes, not as loads. Recording samples no
integrator stage and adds no tick, so the run is the same with or without it.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from mbsim.actuators import (
    ForceActuator,
    ForceTorqueActuator,
    InertialForceActuator,
    SingleActuator,
    TorqueActuator,
)
from mbsim.attitude import mrp_to_quat, quat_conjugate, quat_multiply
from mbsim.errors import ConfigurationError, UnsupportedFeatureError
from mbsim.messages import FrameStateMsg, Message
from mbsim.recorder import Recorder
from mbsim.video.recording import Load, Recording

if TYPE_CHECKING:
    from mbsim.scene import Scene
    from mbsim.simulation import Simulation

__all__ = ["VideoRecorder", "Position"]

#: Where a body is (for a direction arrow): a FrameStateMsg (its r_BN_N, m, recorded),
#: a constant position in N (3,) m, or a function of time (s) giving it.
Position = FrameStateMsg | np.ndarray | tuple | list | Callable[[float], Any]

# After every other model of the task: the commands written at a tick are recorded.
_PRIORITY = -(2**31)


class VideoRecorder:
    """Records a scene's configuration and the overlays' data at the ticks of a task.

    Create it after the scene is wired and before the run (it records the messages
    the actuators read at that time); after the run, :meth:`recording` gives the
    :class:`~mbsim.video.Recording` that :func:`~mbsim.video.render_video` replays.

    Args:
        sim: The simulation.
        scene: The scene recorded.
        task: Name of the task whose ticks are sampled; None: the task that runs the
            scene. A task of its own sets another rate, but its ticks end
            integration intervals too.
        earth: Where the Earth is (:data:`Position`), for an arrow from the first free
            body towards it; None: no arrow.
        sun: Where the Sun is, likewise.
    """

    def __init__(self, sim: Simulation, scene: Scene, *, task: str | None = None,
                 earth: Position | None = None, sun: Position | None = None) -> None:
        self.scene = scene
        self._sim = sim
        self._task = task if task is not None else _task_of(sim, scene)
        vehicle = scene.vehicle
        if scene.nq == 0:
            raise ConfigurationError(f"video: the vehicle {vehicle.source} has no joints, "
                                     "so nothing in it moves; there is nothing to record")
        self._joints: list[tuple[str, int, Any]] = []  # (kind, q address, recorders)
        self._origins: dict[int, Recorder] = {}
        j, bodies = vehicle.joints, vehicle.bodies
        for i, kind in enumerate(j.type):
            body = int(j.body[i])
            adr = int(j.qpos_adr[i])
            if kind in ("hinge", "slide"):
                self._joints.append((kind, adr, self._add(scene._scalar_joint(i).state_out_msg)))
            elif kind == "free":
                self._joints.append((kind, adr, self._origin(body)))
            else:
                if len(bodies.joints[body]) != 1:
                    raise UnsupportedFeatureError(
                        f"video: body {bodies.names[body]!r} has a ball joint and other joints; "
                        "a recording assembles a ball joint from its body's frame, so give the "
                        "ball joint a body of its own")
                parent = int(bodies.parent[body])
                self._joints.append((kind, adr, (self._origin(parent) if parent else None,
                                                 self._origin(body),
                                                 np.asarray(bodies.quat[body], float))))
        free = [int(j.body[i]) for i, kind in enumerate(j.type) if kind == "free"]
        self._hub = self._origin(free[0]) if free else None
        self._loads = [load for act in scene.actuators for load in self._load_recorders(act)]
        self._places: dict[str, Any] = {}
        for name, where in (("Earth", earth), ("Sun", sun)):
            if where is None:
                continue
            if self._hub is None:
                raise ConfigurationError(f"video: a direction to the {name} starts at the "
                                         "first free body, and the vehicle has none")
            self._places[name] = self._add(where) if isinstance(where, FrameStateMsg) else where

    def _add(self, msg: Message) -> Recorder:
        rec = msg.recorder()
        self._sim.add_model_to_task(self._task, rec, priority=_PRIORITY)
        return rec

    def _origin(self, body: int) -> Recorder:
        if body not in self._origins:
            name = self.scene.vehicle.bodies.names[body]
            self._origins[body] = self._add(self.scene.get_body(name).get_origin().state_out_msg)
        return self._origins[body]

    def _load_recorders(self, act: Any) -> list[tuple[Load, Recorder, str, np.ndarray]]:
        """(the load, without values; its recorder; the field; the map from the field)."""
        parts: list[tuple[str, bool, Any, np.ndarray]] = []  # kind, world axes, input, map
        if isinstance(act, SingleActuator):
            if act.frame is None:
                return []  # a joint actuator: its hinge axis is drawn
            gear = act.gear.reshape(6)
            for kind, g in (("force", gear[:3]), ("torque", gear[3:])):
                if np.any(g != 0):
                    parts.append((kind, False, act.actuator_in_msg, g.reshape(1, 3)))
        elif isinstance(act, (ForceActuator, ForceTorqueActuator, InertialForceActuator)):
            parts.append(("force", isinstance(act, InertialForceActuator), act.force_in_msg,
                          np.eye(3)))
        if isinstance(act, (TorqueActuator, ForceTorqueActuator)):
            parts.append(("torque", False, act.torque_in_msg, np.eye(3)))
        out = []
        for kind, world, inp, mapping in parts:
            if inp.source is None:
                continue  # nothing drives it: it applies no load
            frame = act.frame
            name = act.name if len(parts) == 1 else f"{act.name}.{kind}"
            load = Load(name=name, kind=kind, world_axes=world,
                        body=self.scene.vehicle.bodies.names[frame.body_id],
                        pos_F_B=np.array(frame.pos_F_B, float),
                        quat_FB=np.array(frame.quat_FB, float), values=np.zeros((0, 3)))
            field = type(inp.source).fields[0].name
            out.append((load, self._add(inp.source), field, mapping))
        return out

    def _times(self) -> np.ndarray:
        kind, _, first = self._joints[0]
        return (first if kind in ("hinge", "slide", "free") else first[1]).times

    def samples(self) -> int:
        """The number of states recorded so far."""
        return len(self._times())

    def recording(self) -> Recording:
        """What was recorded so far (copies)."""
        scene = self.scene
        t = self._times()
        n = len(t)
        q = np.zeros((n, scene.nq))
        quat_starts = []
        for kind, adr, rec in self._joints:
            if kind in ("hinge", "slide"):
                q[:, adr] = rec.state
            elif kind == "free":
                q[:, adr : adr + 3] = rec.r_BN_N
                q[:, adr + 3 : adr + 7] = mrp_to_quat(rec.sigma_BN)
                quat_starts.append(adr + 3)
            else:
                parent, child, beta_file = rec
                beta_p = mrp_to_quat(parent.sigma_BN) if parent else np.array([1.0, 0, 0, 0])
                # beta_child = beta_p (x) beta_file (x) q_ball; quat_multiply(a, b) = b (x) a
                frame = quat_multiply(beta_file, beta_p)
                q[:, adr : adr + 4] = quat_multiply(mrp_to_quat(child.sigma_BN),
                                                    quat_conjugate(frame))
                quat_starts.append(adr)
        loads = []
        for load, rec, field, mapping in self._loads:
            values = getattr(rec, field).reshape(n, -1)
            values = values * mapping if mapping.shape == (1, 3) else values @ mapping.T
            loads.append(dataclasses.replace(load, values=values))
        directions = {}
        for name, where in self._places.items():
            assert self._hub is not None
            directions[name] = _unit(_positions(where, t) - self._hub.r_BN_N, name)
        source = scene.vehicle.source
        vehicle = os.path.abspath(source) if os.path.isfile(source) else ""
        return Recording(t=t, q_names=tuple(scene.state_names()[: scene.nq]), q=q,
                         quat_starts=tuple(quat_starts), vehicle=vehicle, loads=loads,
                         directions=directions)


def _task_of(sim: Simulation, scene: Scene) -> str:
    for task in sim.tasks:
        if any(m is scene for m in task.models):
            return task.name
    raise ConfigurationError(f"video: scene {scene.name!r} is in no task of the simulation; "
                             "add it (sim.add_model_to_task) before recording it")


def _positions(where: Any, t: np.ndarray) -> np.ndarray:
    """(n, 3) m: a Position at the times ``t`` (s)."""
    if isinstance(where, Recorder):
        return where.r_BN_N
    if callable(where):
        return np.array([np.asarray(where(float(ti)), dtype=float) for ti in t]).reshape(-1, 3)
    r = np.asarray(where, dtype=float)
    if r.shape != (3,):
        raise ConfigurationError(f"video: a position must be 3 numbers (m, in N), got {where!r}")
    return np.broadcast_to(r, (len(t), 3))


def _unit(d: np.ndarray, name: str) -> np.ndarray:
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    if np.any(norm == 0) or not np.all(np.isfinite(norm)):
        raise ConfigurationError(f"video: the direction to the {name} is undefined (the body "
                                 "is at the hub's origin, or its position is not finite)")
    return d / norm
