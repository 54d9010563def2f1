"""Actuators of a scene, and the load table their inputs are gathered by.

An actuator is an input message on a joint or a frame; :class:`LoadTable`
sorts a scene's actuators by kind into the tables of
``mbsim.compiled.scene_kernels.assemble_loads``, which turns every input into
generalized forces and frame wrenches per evaluation.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, TypeVar, cast

import numpy as np

from mbsim.compiled import scene_kernels as _k
from mbsim.errors import ConfigurationError, unknown_name
from mbsim.handles import Frame, ScalarJoint
from mbsim.messages import (
    ForceAtSiteMsg,
    InertialForceAtSiteMsg,
    InMsg,
    KernelSlots,
    MessageGroup,
    SingleActuatorMsg,
    TorqueAtSiteMsg,
)

if TYPE_CHECKING:
    from mbsim.scene import Scene

__all__ = ["SingleActuator", "ForceActuator", "InertialForceActuator", "TorqueActuator",
           "ForceTorqueActuator", "LoadTable", "SceneActuators", "xml_actuators"]


class _Actuator:
    def __init__(self, scene: Scene, name: str) -> None:
        self.scene = scene
        self.name = name
        self._unused = False

    def get_name(self) -> str:
        return self.name

    def declare_unused(self) -> None:
        """Declare that nothing drives this actuator, typically a ``<motor>`` of
        the vehicle file that a scenario leaves idle: while its inputs are
        unlinked it applies no load (whatever its control range) and
        ``initialize()`` does not ask for them. Linking an input drives it again."""
        self._unused = True
        self.scene._dirty = True  # its load table leaves the actuator out

    @property
    def idle(self) -> bool:
        """Declared unused and not linked: no inputs, no load."""
        return self._unused and not any(inp.is_linked() for inp in self._inputs())

    def input_messages(self) -> Iterator[InMsg]:
        """The inputs the actuator reads: none when :attr:`idle`."""
        if not self.idle:
            yield from self._inputs()

    def _inputs(self) -> Iterator[InMsg]:
        for value in vars(self).values():
            if isinstance(value, InMsg):
                yield value

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}>"


class SingleActuator(_Actuator):
    """One scalar input ``actuator_in_msg`` (SingleActuatorMsg).

    On a joint: a generalized force ``gear * input`` on the joint's dof (N m for
    hinges, N for slides). On a site (MJCF ``<motor site=... gear=...>``): the
    wrench ``gear * input`` in site axes (force N, torque N m) at the site.
    """

    def __init__(self, scene: Scene, name: str, *, dof: int = -1, frame: Frame | None = None,
                 gear: Any = 1.0, ctrl_range: tuple[float, float] | None = None) -> None:
        super().__init__(scene, name)
        self.dof = dof
        self.frame = frame
        self.gear = np.array(gear, dtype=float)
        self.ctrl_range = ctrl_range
        self.actuator_in_msg = InMsg(SingleActuatorMsg, self, "actuator_in_msg")


class ForceActuator(_Actuator):
    """``force_in_msg`` (ForceAtSiteMsg): a force in frame axes applied at the frame origin."""

    def __init__(self, scene: Scene, name: str, frame: Frame) -> None:
        super().__init__(scene, name)
        self.frame = frame
        self.force_in_msg = InMsg(ForceAtSiteMsg, self, "force_in_msg")


class InertialForceActuator(_Actuator):
    """``force_in_msg`` (InertialForceAtSiteMsg): a force in N components at the frame origin."""

    def __init__(self, scene: Scene, name: str, frame: Frame) -> None:
        super().__init__(scene, name)
        self.frame = frame
        self.force_in_msg = InMsg(InertialForceAtSiteMsg, self, "force_in_msg")


class TorqueActuator(_Actuator):
    """``torque_in_msg`` (TorqueAtSiteMsg): a torque in frame axes on the frame's body."""

    def __init__(self, scene: Scene, name: str, frame: Frame) -> None:
        super().__init__(scene, name)
        self.frame = frame
        self.torque_in_msg = InMsg(TorqueAtSiteMsg, self, "torque_in_msg")


class ForceTorqueActuator(_Actuator):
    """``force_in_msg`` and ``torque_in_msg``, both in frame axes, at the frame origin."""

    def __init__(self, scene: Scene, name: str, frame: Frame) -> None:
        super().__init__(scene, name)
        self.frame = frame
        self.force_in_msg = InMsg(ForceAtSiteMsg, self, "force_in_msg")
        self.torque_in_msg = InMsg(TorqueAtSiteMsg, self, "torque_in_msg")


def xml_actuators(scene: Scene) -> list[SingleActuator]:
    """The vehicle file's actuators that mbsim applies: ``<motor>`` on a hinge
    or slide, or on a site without refsite. Warns about every other one."""
    vehicle = scene.vehicle
    a, joints, sites = vehicle.actuators, vehicle.joints, vehicle.sites
    acts = []
    for i, name in enumerate(a.names):
        name = name or f"actuator{i}"
        ctrl = tuple(a.ctrl_range[i]) if a.ctrl_limited[i] else None
        if not a.motor[i] or a.transmission[i] not in ("joint", "site") or (
                a.transmission[i] == "site" and a.refsite[i] >= 0):
            warnings.warn(
                f"{vehicle.source}: actuator {name!r} is not a <motor> on a joint or "
                "site (without refsite); mbsim does not apply it. Model it with an mbsim "
                "controller and add_joint_single_actuator.", stacklevel=3)
            continue
        if a.transmission[i] == "joint":
            jid = int(a.target[i])
            if joints.type[jid] not in ("hinge", "slide"):
                warnings.warn(f"{vehicle.source}: actuator {name!r} drives a "
                              f"{joints.type[jid]} joint; not applied", stacklevel=3)
                continue
            acts.append(SingleActuator(scene, name, dof=int(joints.dof_adr[jid]),
                                       gear=a.gear[i, 0], ctrl_range=ctrl))
        else:
            sid = int(a.target[i])
            frame = scene._frame(sites.names[sid], int(sites.body[sid]), sites.pos[sid],
                                 sites.quat[sid], published=False)
            acts.append(SingleActuator(scene, name, frame=frame, gear=a.gear[i],
                                       ctrl_range=ctrl))
    for act in acts:
        act.actuator_in_msg.hint = (
            "or, if nothing drives this motor of the vehicle file, declare it unused: "
            f"scene.get_single_actuator({act.name!r}).declare_unused()")
    return acts


def _load_frame(act: SingleActuator | ForceActuator | InertialForceActuator | TorqueActuator
                | ForceTorqueActuator) -> Frame:
    """The frame a load acts at (a SingleActuator here is a site motor)."""
    if act.frame is None:  # LoadTable puts joint actuators (no frame) in their own table
        raise RuntimeError(f"{act.name} is a joint actuator, not a frame load")
    return act.frame


_A = TypeVar("_A", bound=_Actuator)


class SceneActuators:
    """The actuator part of :class:`~mbsim.scene.Scene`'s API (Listing 7): adding
    actuators to the scene's bodies and joints and finding them by name. The
    scene keeps them in ``_actuators`` and re-plans its load table when one is
    added (``_dirty``)."""

    _actuators: dict[str, _Actuator]
    _dirty: bool
    name: str

    @property
    def _scene(self) -> Scene:
        return cast("Scene", self)  # (the only class this part is mixed into)

    def get_single_actuator(self, name: str) -> SingleActuator:
        act = self._actuators.get(name)
        if not isinstance(act, SingleActuator):
            singles = [n for n, a in self._actuators.items() if isinstance(a, SingleActuator)]
            raise unknown_name("single actuator", name, singles)
        return act

    def get_actuator(self, name: str) -> _Actuator:
        if name not in self._actuators:
            raise unknown_name("actuator", name, list(self._actuators))
        return self._actuators[name]

    @property
    def actuators(self) -> list[_Actuator]:
        return list(self._actuators.values())

    def _add_actuator(self, act: _A) -> _A:
        if act.name in self._actuators:
            raise ConfigurationError(
                f"an actuator named {act.name!r} exists already in {self.name}")
        self._actuators[act.name] = act
        # Added during a run, the scene re-plans before its next evaluation
        # (_begin_interval), by when its input must be linked: not here.
        self._dirty = True
        return act

    def add_joint_single_actuator(self, name: str, joint: ScalarJoint) -> SingleActuator:
        """A generalized force (N m or N) on a hinge or slide, from ``actuator_in_msg``."""
        if not isinstance(joint, ScalarJoint) or joint.scene is not self:
            raise ConfigurationError(f"add_joint_single_actuator({name!r}): pass a ScalarJoint of "
                                     "this scene (body.get_scalar_joint(name))")
        return self._add_actuator(SingleActuator(self, name, dof=joint.dof_adr))

    def _check_frame(self, what: str, name: str, frame: Frame) -> None:
        if not isinstance(frame, Frame) or frame.scene is not self:
            raise ConfigurationError(f"{what}({name!r}): pass a Frame of this scene "
                                     "(body.get_site(name), body.get_origin(), "
                                     "body.get_center_of_mass())")

    def add_force_actuator(self, name: str, frame: Frame) -> ForceActuator:
        """A force in frame axes at the frame origin, from ``force_in_msg``."""
        self._check_frame("add_force_actuator", name, frame)
        return self._add_actuator(ForceActuator(self._scene, name, frame))

    def add_inertial_force_actuator(self, name: str, frame: Frame) -> InertialForceActuator:
        """A force in inertial (N) components at the frame origin, from ``force_in_msg``."""
        self._check_frame("add_inertial_force_actuator", name, frame)
        return self._add_actuator(InertialForceActuator(self._scene, name, frame))

    def add_torque_actuator(self, name: str, frame: Frame) -> TorqueActuator:
        """A torque in frame axes on the frame's body, from ``torque_in_msg``."""
        self._check_frame("add_torque_actuator", name, frame)
        return self._add_actuator(TorqueActuator(self._scene, name, frame))

    def add_force_torque_actuator(self, name: str, frame: Frame) -> ForceTorqueActuator:
        self._check_frame("add_force_torque_actuator", name, frame)
        return self._add_actuator(ForceTorqueActuator(self._scene, name, frame))


def _ctrl_bounds(acts: list[SingleActuator]) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([a.ctrl_range[0] if a.ctrl_range else -np.inf for a in acts], dtype=float)
    hi = np.array([a.ctrl_range[1] if a.ctrl_range else np.inf for a in acts], dtype=float)
    return lo, hi


class LoadTable:
    """A scene's actuators by kind, as ``assemble_loads`` reads them.

    Joint actuators add ``gear * u`` to ``tau[dof]``; every frame load (site
    motors, forces, torques, inertial forces) is one row of ``load_kind``,
    ``load_frame``, ``load_starts`` (its input's slot), ``load_gear`` and the
    control bounds. Build it from the actuators (their inputs are checked; idle
    ones, declared unused, are left out),
    take :meth:`input_groups` into the scene's KernelSlots, then :meth:`bind`
    to those slots.
    """

    def __init__(self, actuators: list[_Actuator]) -> None:
        actuators = [a for a in actuators if not a.idle]
        for act in actuators:
            for inp in act.input_messages():
                inp.check()
        singles = [a for a in actuators if isinstance(a, SingleActuator)]
        self._joint = [a for a in singles if a.frame is None]
        self._site = [a for a in singles if a.frame is not None]
        self._force = [a for a in actuators if isinstance(a, (ForceActuator, ForceTorqueActuator))]
        self._torque = [a for a in actuators
                        if isinstance(a, (TorqueActuator, ForceTorqueActuator))]
        self._inertial = [a for a in actuators if isinstance(a, InertialForceActuator)]

    def input_groups(self) -> dict[str, MessageGroup]:
        """The actuator inputs, one group per kind."""
        return {
            "joint": MessageGroup("input", [a.actuator_in_msg for a in self._joint]),
            "site": MessageGroup("input", [a.actuator_in_msg for a in self._site]),
            "force": MessageGroup("force_S", [a.force_in_msg for a in self._force]),
            "torque": MessageGroup("torque_S", [a.torque_in_msg for a in self._torque]),
            "inertial": MessageGroup("force_N", [a.force_in_msg for a in self._inertial]),
        }

    def bind(self, slots: KernelSlots, nframes: int, nv: int) -> None:
        """The tables, for the slots of :meth:`input_groups` in ``slots``."""
        joint, site = self._joint, self._site
        self.ja_starts = slots.starts["joint"]
        self.ja_dof = np.array([a.dof for a in joint], dtype=np.int64)
        self.ja_gear = np.array([float(a.gear) for a in joint])
        self.ja_lo, self.ja_hi = _ctrl_bounds(joint)
        kinds = ([_k.LOAD_SITE] * len(site) + [_k.LOAD_FORCE] * len(self._force)
                 + [_k.LOAD_TORQUE] * len(self._torque)
                 + [_k.LOAD_INERTIAL_FORCE] * len(self._inertial))
        by_kind = site + self._force + self._torque + self._inertial
        self.load_kind = np.array(kinds, dtype=np.int64)
        self.load_frame = np.array([_load_frame(a).index for a in by_kind], dtype=np.int64)
        self.load_gear = np.zeros((len(by_kind), 6))
        self.load_gear[: len(site)] = np.array([a.gear for a in site]).reshape(-1, 6)
        self.load_lo = np.full(len(by_kind), -np.inf)
        self.load_hi = np.full(len(by_kind), np.inf)
        self.load_lo[: len(site)], self.load_hi[: len(site)] = _ctrl_bounds(site)
        self.load_starts = np.concatenate([slots.starts[k] for k in
                                           ("site", "force", "torque", "inertial")]
                                          ).astype(np.int64)
        self.frame_wrench = np.zeros((nframes, 6))
        self.tau = np.zeros(nv)
