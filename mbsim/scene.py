"""The Scene: a vehicle description loaded into a backend, exposed through messages.

The scene is the paper's ``MJScene`` with a pluggable solver. It is a
:class:`~mbsim.dynamic_object.DynamicObject` whose configuration block is the
multibody state (see :mod:`mbsim.backends.base` for the state convention)::

    y_c  = [ q (nq) | v (nv) ]        dy_c = [ v (nv) | qacc (nv) ]

Per derivative evaluation the scene (1) sets the backend state and computes
forward kinematics, (2) publishes every frame and joint message a handle was
asked for, (3) runs its dynamics task, (4) gathers every actuator input, joint
damping and stiffness into generalized forces and frame wrenches and (5) calls
the backend's forward dynamics. Gathering and publishing are one array
operation per kind of message (see :class:`mbsim.messages.MessageGroup`).

The configuration update ``q ⊕ h v`` follows MuJoCo's convention for every
backend (translation in the world frame, rotation by the body-frame rate,
``mj_integratePos``), because mbsim's state convention is MuJoCo's.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from typing import Any, Callable, Iterator, NoReturn

import mujoco
import numpy as np

from mbsim.compiled import scene_kernels as _k
from mbsim import compiled as compiled_updates
from mbsim.compiled.planner import NO_PROGRAM
from mbsim.attitude import mrp_to_quat
from mbsim.backends import get_backend_class
from mbsim.backends.base import MultibodyBackend
from mbsim.dynamic_object import NS_PER_S, DynamicObject
from mbsim.errors import ConfigurationError, IntegrationError, unknown_name
from mbsim.integrators import Integrator
from mbsim.messages import (
    ActivationMsg,
    CenterOfMassStateMsg,
    ForceAtSiteMsg,
    FrameStateMsg,
    JointConstraintForceMsg,
    InertialForceAtSiteMsg,
    InMsg,
    MassPropertiesMsg,
    KernelSlots,
    MessageGroup,
    ScalarJointStateMsg,
    SingleActuatorMsg,
    TorqueAtSiteMsg,
    mass_matrix_msg_type,
    wiring_version,
)
from mbsim.vehicle import VehicleDescription, load_vehicle

__all__ = [
    "Scene",
    "Body",
    "Frame",
    "ScalarJoint",
    "FreeJoint",
    "Equality",
    "SingleActuator",
    "ForceActuator",
    "InertialForceActuator",
    "TorqueActuator",
    "ForceTorqueActuator",
]


class Frame:
    """A frame fixed to a body: its origin, its centre of mass, or a site.

    ``state_out_msg`` (FrameStateMsg) holds the frame's pose and twist relative
    to the inertial frame N, updated at every evaluation.
    """

    def __init__(self, scene: Scene, name: str, body_id: int, index: int) -> None:
        self.scene = scene
        self.name = name
        self.body_id = body_id
        self.index = index  # row in the backend's frame set
        self.state_out_msg = FrameStateMsg(f"{name}.state_out_msg")

    def get_name(self) -> str:
        return self.name

    def __repr__(self) -> str:
        return f"<Frame {self.name!r}>"


class ScalarJoint:
    """A hinge (rad) or slide (m) joint.

    ``state_out_msg`` and ``state_dot_out_msg`` (ScalarJointStateMsg) hold the
    joint coordinate and its rate.
    """

    def __init__(self, scene: Scene, joint_id: int) -> None:
        v = scene.vehicle
        self.scene = scene
        self.id = joint_id
        self.name = v.joints.names[joint_id]
        self.type = v.joints.type[joint_id]
        self.qpos_adr = int(v.joints.qpos_adr[joint_id])
        self.dof_adr = int(v.joints.dof_adr[joint_id])
        self.state_out_msg = ScalarJointStateMsg(f"{self.name}.state_out_msg")
        self.state_dot_out_msg = ScalarJointStateMsg(f"{self.name}.state_dot_out_msg")
        # Linked: the joint is locked at the message's state (the paper's Listing 2).
        self.constrained_state_in_msg = InMsg(ScalarJointStateMsg, self,
                                              "constrained_state_in_msg", optional=True)
        self.constraint_force_out_msg = JointConstraintForceMsg(
            f"{self.name}.constraint_force_out_msg")
        self.constraint_force_out_msg.write(time=0.0, force=0.0)

    def get_name(self) -> str:
        return self.name

    def set_position(self, value: float) -> None:
        """Joint coordinate (rad or m); before or after ``initialize()``."""
        self.scene._set_q(self.qpos_adr, [value], f"joint {self.name!r} position")

    def set_velocity(self, value: float) -> None:
        """Joint rate (rad/s or m/s)."""
        self.scene._set_v(self.dof_adr, [value], f"joint {self.name!r} velocity")

    def __repr__(self) -> str:
        return f"<ScalarJoint {self.name!r} ({self.type})>"


class FreeJoint:
    """The free joint of a root body: pose and twist of the body origin B in N."""

    def __init__(self, scene: Scene, joint_id: int) -> None:
        v = scene.vehicle
        self.scene = scene
        self.id = joint_id
        self.name = v.joints.names[joint_id] or f"free joint of {v.bodies.names[v.joints.body[joint_id]]}"
        self.qpos_adr = int(v.joints.qpos_adr[joint_id])
        self.dof_adr = int(v.joints.dof_adr[joint_id])

    def set_position(self, r_BN_N: Any) -> None:
        """Body origin position in N (m), shape (3,)."""
        self.scene._set_q(self.qpos_adr, r_BN_N, f"{self.name} position r_BN_N", size=3)

    def set_velocity(self, v_BN_N: Any) -> None:
        """Body origin velocity in N (m/s), shape (3,)."""
        self.scene._set_v(self.dof_adr, v_BN_N, f"{self.name} velocity v_BN_N", size=3)

    def set_attitude(self, sigma_BN: Any) -> None:
        """Attitude as MRP sigma_BN, shape (3,)."""
        sigma = _vector(sigma_BN, 3, f"{self.name} attitude sigma_BN")
        self.scene._set_q(self.qpos_adr + 3, mrp_to_quat(sigma), f"{self.name} attitude", size=4)

    def set_attitude_rate(self, omega_BN_B: Any) -> None:
        """Angular velocity in body axes (rad/s), shape (3,)."""
        self.scene._set_v(self.dof_adr + 3, omega_BN_B, f"{self.name} rate omega_BN_B", size=3)


class Body:
    """A body of the vehicle, by name (``scene.get_body``).

    ``mass_properties_out_msg`` (MassPropertiesMsg) holds its mass, CoM and
    inertia. Bodies with a free joint also take initial states directly
    (``set_position``, ``set_velocity``, ``set_attitude``, ``set_attitude_rate``).
    """

    def __init__(self, scene: Scene, body_id: int) -> None:
        self.scene = scene
        self.id = body_id
        self.name = scene.vehicle.bodies.names[body_id]
        self.mass_properties_out_msg = MassPropertiesMsg(f"{self.name}.mass_properties_out_msg")
        mass, com, inertia = scene.backend.body_mass_properties(body_id)
        self.mass_properties_out_msg.write(time=0.0, mass=mass, c_B=com, I_B=inertia)
        # Time-varying mass properties (the paper's Eq. 3): absolute values, or rates
        # that make the body's mass, CoM and inertia integrated states of the scene.
        self.mass_properties_in_msg = InMsg(MassPropertiesMsg, self, "mass_properties_in_msg",
                                            optional=True)
        self.derivative_mass_properties_in_msg = InMsg(
            MassPropertiesMsg, self, "derivative_mass_properties_in_msg", optional=True)

    def get_name(self) -> str:
        return self.name

    def get_origin(self) -> Frame:
        """The body frame B at the body origin."""
        return self.scene._frame(f"{self.name}.origin", self.id, np.zeros(3), _IDENTITY_QUAT)

    def get_center_of_mass(self) -> Frame:
        """A frame at the body's CoM with the body's axes."""
        com = self.scene.backend.body_mass_properties(self.id)[1]
        return self.scene._frame(f"{self.name}.com", self.id, com, _IDENTITY_QUAT)

    def get_site(self, name: str) -> Frame:
        """A site of this body (MJCF ``<site>``)."""
        sites = self.scene.vehicle.sites
        own = [n for n, b in zip(sites.names, sites.body) if b == self.id and n]
        if name not in own:
            raise unknown_name(f"site of body {self.name!r}", name, own)
        i = sites.names.index(name)
        return self.scene._frame(name, self.id, sites.pos[i], sites.quat[i])

    def get_scalar_joint(self, name: str) -> ScalarJoint:
        """A hinge or slide joint of this body."""
        joints = self.scene.vehicle.joints
        own = [joints.names[j] for j in self.scene.vehicle.bodies.joints[self.id]
               if joints.type[j] in ("hinge", "slide")]
        if name not in own:
            raise unknown_name(f"scalar joint of body {self.name!r}", name, own)
        return self.scene._scalar_joint(joints.names.index(name))

    def get_free_joint(self) -> FreeJoint:
        joints = self.scene.vehicle.joints
        free = [j for j in self.scene.vehicle.bodies.joints[self.id] if joints.type[j] == "free"]
        if not free:
            raise ConfigurationError(f"body {self.name!r} has no free joint")
        return FreeJoint(self.scene, free[0])

    def set_position(self, r_BN_N: Any) -> None:
        self.get_free_joint().set_position(r_BN_N)

    def set_velocity(self, v_BN_N: Any) -> None:
        self.get_free_joint().set_velocity(v_BN_N)

    def set_attitude(self, sigma_BN: Any) -> None:
        self.get_free_joint().set_attitude(sigma_BN)

    def set_attitude_rate(self, omega_BN_B: Any) -> None:
        self.get_free_joint().set_attitude_rate(omega_BN_B)

    def __repr__(self) -> str:
        return f"<Body {self.name!r}>"


class Equality:
    """A weld or connect constraint of the vehicle file (docking), by name.

    Switch it with ``set_active(bool)`` or by linking ``active_in_msg``
    (ActivationMsg, read at every task tick). Solved by MuJoCo's constraint
    solver: it needs ``backend="mujoco"``.
    """

    def __init__(self, scene: Scene, eq_id: int) -> None:
        self.scene = scene
        self.id = eq_id
        self.name = scene.vehicle.equalities.names[eq_id] or f"equality{eq_id}"
        self.type = scene.vehicle.equalities.type[eq_id]
        self._active = bool(scene.vehicle.equalities.active[eq_id])
        self.active_in_msg = InMsg(ActivationMsg, self, "active_in_msg", optional=True)

    def get_name(self) -> str:
        return self.name

    def is_active(self) -> bool:
        return self._active

    def set_active(self, active: bool) -> None:
        self._active = bool(active)
        if self._active or self.scene.backend.supports_equalities:
            self.scene.backend.set_equality_active(self.id, self._active)

    def __repr__(self) -> str:
        return f"<Equality {self.name!r} ({self.type}, {'on' if self._active else 'off'})>"


class _Actuator:
    def __init__(self, scene: Scene, name: str) -> None:
        self.scene = scene
        self.name = name

    def get_name(self) -> str:
        return self.name

    def input_messages(self) -> Iterator[InMsg]:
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


_IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def _vector(value: Any, size: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != size:
        raise ConfigurationError(f"{what}: expected {size} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{what}: non-finite value {arr.tolist()}")
    return arr


_NO_INDEX = np.zeros(0, dtype=np.int64)


def _explicit_gravity(source: str | os.PathLike, is_string: bool) -> np.ndarray | None:
    """The ``<option gravity>`` written in the file, or None when it is not written.

    MuJoCo's compiled model cannot tell an explicit gravity from its default
    (0, 0, -9.81), and a spacecraft file that never mentions gravity should not
    warn; hence this look at the text itself.
    """
    try:
        text = source if is_string else open(source, encoding="utf-8", errors="replace").read()
    except OSError:
        return None
    for match in re.finditer(r"<option\b[^>]*>", str(text)):
        g = re.search(r"\bgravity\s*=\s*[\"']([^\"']*)[\"']", match.group(0))
        if g:
            try:
                return np.array([float(x) for x in g.group(1).split()])
            except ValueError:
                return None
    return None


class Scene(DynamicObject):
    """A multibody vehicle propagated by a backend, wired by messages.

    Build with :meth:`from_file` or :meth:`from_xml_string`; add to a simulation
    task (its period is the integration interval); add effect models with
    :meth:`add_model_to_dynamics_task`.

    Args:
        vehicle: The compiled vehicle description.
        backend: ``"mujoco"`` or ``"pinocchio"`` (any registered backend name).
        name: Model name.
        integrator: Defaults to RK4.
    """

    def __init__(self, vehicle: VehicleDescription, backend: str = "mujoco",
                 name: str = "scene", integrator: Integrator | None = None) -> None:
        super().__init__(name, integrator)
        self.vehicle = vehicle
        self.backend: MultibodyBackend = get_backend_class(backend)(vehicle)
        self.backend_name = backend
        self.nq, self.nv = vehicle.nq, vehicle.nv
        self.n_yc, self.n_tc = self.nq + self.nv, 2 * self.nv
        self._mj_model = vehicle.mj_model  # for mj_integratePos only (reads joint layout)
        self._q0 = np.array(vehicle.qpos0, dtype=float)
        self._v0 = np.zeros(self.nv)
        self._bodies: dict[int, Body] = {}
        self._frames: dict[str, Frame] = {}
        self._frame_list: list[Frame] = []
        self._joints: dict[int, ScalarJoint] = {}
        self._actuators: dict[str, _Actuator] = {}
        self._plan_version = -1
        self._args: tuple | None = None  # see _kernel_args
        self._compiled: object | None = None  # ditto
        self._plan: tuple | None = None  # see _evaluation_plan
        # The integrator arrays of the last compiled interval; placeholders of the
        # same types before one, so that derivative() alone compiles the same bundle.
        self._rk_arrays: tuple = ((np.zeros((1, 1)), np.zeros(1), np.zeros(1), False),
                                  (np.zeros((1, 1)), np.zeros(1), np.zeros(1), np.zeros(1)))
        self._dirty = True
        #: Rate w (1/s) at which a locked joint's position error is taken out
        #: between integration steps: the integrator's drift, or the gap to a new
        #: lock value, decays as exp(-w t). It does not enter the ODE, so it
        #: never limits the step.
        self.constraint_frequency = 1.0
        self._mass_states: dict[int, Any] = {}
        self._equalities: dict[int, Equality] = {}
        self.com_state_out_msg = CenterOfMassStateMsg(f"{name}.com_state_out_msg")
        self.mass_matrix_out_msg = mass_matrix_msg_type(self.nv)(f"{name}.mass_matrix_out_msg")
        com = self.com_state_out_msg.payload
        # Views into the two messages written at every tick (see _publish).
        self._tick_outputs = (com.mass, com.r_CN_N, com.v_CN_N, self.mass_matrix_out_msg.payload.M)
        self._setup_joint_tables()
        self._load_xml_actuators()
        eqs = vehicle.equalities
        for i, kind in enumerate(eqs.type):
            if kind in ("weld", "connect") and eqs.active[i] and not self.backend.supports_equalities:
                self.backend.set_equality_active(i, True)  # raises, naming the fix

    # -- construction ------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | os.PathLike, backend: str = "mujoco", **kwargs: Any) -> Scene:
        """Load an MJCF vehicle file."""
        scene = cls(load_vehicle(path), backend, **kwargs)
        scene._warn_gravity(_explicit_gravity(path, False))
        return scene

    @classmethod
    def from_xml_string(cls, xml: str, backend: str = "mujoco", **kwargs: Any) -> Scene:
        """Load an MJCF vehicle description given as a string."""
        scene = cls(load_vehicle(xml, is_string=True), backend, **kwargs)
        scene._warn_gravity(_explicit_gravity(xml, True))
        return scene

    def _warn_gravity(self, gravity: np.ndarray | None) -> None:
        if gravity is not None and np.any(gravity != 0):
            warnings.warn(
                f"{self.vehicle.source}: <option gravity=\"{' '.join(map(str, gravity))}\"> is not "
                "applied; mbsim models gravity as an effect (mbsim.effects.NBodyGravity or "
                "UniformGravity in the scene's dynamics task)", stacklevel=3)

    def _setup_joint_tables(self) -> None:
        j = self.vehicle.joints
        nv = self.nv
        # Passive joint forces, applied by mbsim identically on every backend.
        self._damping = np.zeros(nv)
        stiff_q, stiff_v, stiff_k, stiff_ref = [], [], [], []
        names_v, names_q = [""] * nv, [""] * self.nq
        for i, kind in enumerate(j.type):
            name = j.names[i] or f"joint{i}"
            qa, da = int(j.qpos_adr[i]), int(j.dof_adr[i])
            ndof = {"free": 6, "ball": 3}.get(kind, 1)
            self._damping[da : da + ndof] = j.damping[i]
            if kind == "free":
                for k, c in enumerate("xyz"):
                    names_v[da + k], names_v[da + 3 + k] = f"{name}.v_{c}", f"{name}.omega_{c}"
                    names_q[qa + k] = f"{name}.r_{c}"
                for k, c in enumerate("wxyz"):
                    names_q[qa + 3 + k] = f"{name}.quat_{c}"
            elif kind == "ball":
                for k, c in enumerate("xyz"):
                    names_v[da + k] = f"{name}.omega_{c}"
                for k, c in enumerate("wxyz"):
                    names_q[qa + k] = f"{name}.quat_{c}"
            else:
                names_v[da], names_q[qa] = name, name
                if j.stiffness[i] != 0:
                    stiff_q.append(qa), stiff_v.append(da)
                    stiff_k.append(j.stiffness[i]), stiff_ref.append(j.springref[i])
        if any(j.stiffness[i] != 0 for i, k in enumerate(j.type) if k in ("free", "ball")):
            warnings.warn(f"{self.vehicle.source}: stiffness on free or ball joints is not applied",
                          stacklevel=3)
        self._stiff_q = np.array(stiff_q, dtype=int)
        self._stiff_v = np.array(stiff_v, dtype=int)
        self._stiff_k = np.array(stiff_k)
        self._stiff_ref = np.array(stiff_ref)
        self._names_v, self._names_q = names_v, names_q
        free = [i for i, k in enumerate(j.type) if k == "free"]
        self._free_pos = np.array([[j.qpos_adr[i] + k for k in range(3)] for i in free],
                                  dtype=int).reshape(-1, 3)
        self._free_vel = np.array([[j.dof_adr[i] + k for k in range(3)] for i in free],
                                  dtype=int).reshape(-1, 3)
        # The co-moving origin (see _kinematics) needs every moving tree to hang
        # on a free joint and no constraint to the world body.
        roots = {int(self.vehicle.bodies.root[j.body[i]]) for i in range(len(j.type))}
        free_roots = {int(j.body[i]) for i in free}
        eqs = self.vehicle.equalities
        to_world = any(0 in (int(a), int(b)) for a, b in zip(eqs.obj1, eqs.obj2))
        self._galilean = bool(free) and roots <= free_roots and not to_world
        self._origin = np.zeros(3)  # position and velocity of the co-moving origin in N
        self._origin_v = np.zeros(3)
        self._q_shifted = np.zeros(self.nq)
        self._v_shifted = np.zeros(nv)
        # Joint stops: every limited hinge and slide (ranges as MuJoCo compiled them).
        limited = [i for i, k in enumerate(j.type) if k in ("hinge", "slide") and j.limited[i]]
        if any(j.limited[i] for i, k in enumerate(j.type) if k == "ball"):
            warnings.warn(f"{self.vehicle.source}: ball joint ranges are not enforced",
                          stacklevel=3)
        self._lim_q = np.array([j.qpos_adr[i] for i in limited], dtype=int)
        self._lim_v = np.array([j.dof_adr[i] for i in limited], dtype=int)
        self._lim_lo = np.array([j.range[i][0] for i in limited])
        self._lim_hi = np.array([j.range[i][1] for i in limited])
        self._constraint_force = np.zeros(nv)
        self._impulse = np.zeros(nv)

    def _load_xml_actuators(self) -> None:
        a = self.vehicle.actuators
        m = self.vehicle.mj_model
        for i, name in enumerate(a.names):
            name = name or f"actuator{i}"
            is_motor = (m.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_NONE
                        and m.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
                        and m.actuator_gainprm[i, 0] == 1.0
                        and m.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE)
            ctrl = tuple(a.ctrl_range[i]) if a.ctrl_limited[i] else None
            if not is_motor or a.transmission[i] not in ("joint", "site") or (
                    a.transmission[i] == "site" and a.refsite[i] >= 0):
                warnings.warn(
                    f"{self.vehicle.source}: actuator {name!r} is not a <motor> on a joint or "
                    "site (without refsite); mbsim does not apply it. Model it with an mbsim "
                    "controller and add_joint_single_actuator.", stacklevel=3)
                continue
            if a.transmission[i] == "joint":
                jid = int(a.target[i])
                if self.vehicle.joints.type[jid] not in ("hinge", "slide"):
                    warnings.warn(f"{self.vehicle.source}: actuator {name!r} drives a "
                                  f"{self.vehicle.joints.type[jid]} joint; not applied", stacklevel=3)
                    continue
                act = SingleActuator(self, name, dof=int(self.vehicle.joints.dof_adr[jid]),
                                     gear=a.gear[i, 0], ctrl_range=ctrl)
            else:
                sid = int(a.target[i])
                site = self.vehicle.sites
                frame = self._frame(site.names[sid], int(site.body[sid]), site.pos[sid],
                                    site.quat[sid], published=False)
                act = SingleActuator(self, name, frame=frame, gear=a.gear[i], ctrl_range=ctrl)
            self._actuators[name] = act

    # -- handles -------------------------------------------------------------------
    def get_body(self, name: str) -> Body:
        """The body called ``name``; unknown names raise with the closest names."""
        body_id = self.vehicle.index("body", name)
        if body_id not in self._bodies:
            self._bodies[body_id] = Body(self, body_id)
        return self._bodies[body_id]

    def get_equality(self, name: str) -> Equality:
        """A weld or connect constraint of the vehicle file (see :class:`Equality`)."""
        eq_id = self.vehicle.index("equality", name)
        if self.vehicle.equalities.type[eq_id] not in ("weld", "connect"):
            raise ConfigurationError(
                f"equality {name!r} is a {self.vehicle.equalities.type[eq_id]} constraint; mbsim "
                "applies weld and connect only (lock joints with constrained_state_in_msg)")
        if eq_id not in self._equalities:
            self._equalities[eq_id] = Equality(self, eq_id)
        return self._equalities[eq_id]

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

    def _frame(self, name: str, body_id: int, pos: Any, quat: Any, published: bool = True
               ) -> Frame:
        """The frame called ``name``, created on first use.

        Frames the scene needs only internally (the sites of XML actuators) are
        not published until a handle to them is asked for: their state message
        would cost an attitude conversion per evaluation for nobody.
        """
        frame = self._frames.get(name)
        if frame is None:
            frame = Frame(self, name, body_id, len(self._frame_list))
            frame._pos = np.array(pos, dtype=float)
            frame._quat = np.array(quat, dtype=float)
            frame._published = published
            self._frames[name] = frame
            self._frame_list.append(frame)
            self._handles_changed()
        elif published and not frame._published:
            frame._published = True
            self._handles_changed()
        return frame

    def _scalar_joint(self, joint_id: int) -> ScalarJoint:
        if joint_id not in self._joints:
            self._joints[joint_id] = ScalarJoint(self, joint_id)
            self._handles_changed()
        return self._joints[joint_id]

    def _handles_changed(self) -> None:
        self._dirty = True
        if self._initialized:
            # A handle asked for during a run publishes at once, not at the next tick.
            self._rebuild()
            self._kinematics(self.time)

    def _add_actuator(self, act: _Actuator) -> _Actuator:
        if act.name in self._actuators:
            raise ConfigurationError(f"an actuator named {act.name!r} exists already in {self.name}")
        self._actuators[act.name] = act
        self._dirty = True
        if self._initialized:
            # Added during a run: its input must be ready before the next evaluation.
            self._rebuild()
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
                                     "(body.get_site(name), body.get_origin(), body.get_center_of_mass())")

    def add_force_actuator(self, name: str, frame: Frame) -> ForceActuator:
        """A force in frame axes at the frame origin, from ``force_in_msg``."""
        self._check_frame("add_force_actuator", name, frame)
        return self._add_actuator(ForceActuator(self, name, frame))

    def add_inertial_force_actuator(self, name: str, frame: Frame) -> InertialForceActuator:
        """A force in inertial (N) components at the frame origin, from ``force_in_msg``."""
        self._check_frame("add_inertial_force_actuator", name, frame)
        return self._add_actuator(InertialForceActuator(self, name, frame))

    def add_torque_actuator(self, name: str, frame: Frame) -> TorqueActuator:
        """A torque in frame axes on the frame's body, from ``torque_in_msg``."""
        self._check_frame("add_torque_actuator", name, frame)
        return self._add_actuator(TorqueActuator(self, name, frame))

    def add_force_torque_actuator(self, name: str, frame: Frame) -> ForceTorqueActuator:
        self._check_frame("add_force_torque_actuator", name, frame)
        return self._add_actuator(ForceTorqueActuator(self, name, frame))

    def input_messages(self) -> Iterator[InMsg]:
        yield from super().input_messages()
        for act in self._actuators.values():
            yield from act.input_messages()
        for handle in [*self._joints.values(), *self._bodies.values(), *self._equalities.values()]:
            for value in vars(handle).values():
                if isinstance(value, InMsg):
                    yield value

    def output_messages(self) -> Iterator[Any]:
        """Every message the scene writes: system outputs and those of its handles."""
        yield from super().output_messages()
        for frame in self._frame_list:
            yield frame.state_out_msg
        for joint in self._joints.values():
            yield from (joint.state_out_msg, joint.state_dot_out_msg, joint.constraint_force_out_msg)
        for body in self._bodies.values():
            yield body.mass_properties_out_msg

    # -- initial states ---------------------------------------------------------
    def _set_q(self, adr: int, values: Any, what: str, size: int = 1) -> None:
        values = _vector(values, size, what)
        if self._initialized:
            self.y[adr : adr + size] = values
            self._publish(self.time)
        else:
            self._q0[adr : adr + size] = values

    def _set_v(self, adr: int, values: Any, what: str, size: int = 1) -> None:
        values = _vector(values, size, what)
        if self._initialized:
            self.y[self.nq + adr : self.nq + adr + size] = values
            self._publish(self.time)
        else:
            self._v0[adr : adr + size] = values

    @property
    def q(self) -> np.ndarray:
        """Current configuration (nq,), a copy."""
        return (self.y[: self.nq] if self._initialized else self._q0).copy()

    @property
    def v(self) -> np.ndarray:
        """Current velocity (nv,), a copy."""
        return (self.y[self.nq : self.nq + self.nv] if self._initialized else self._v0).copy()

    # -- plans: resolved once per wiring change -------------------------------------
    def _rebuild(self) -> None:
        frames = self._frame_list
        be = self.backend
        if len(frames) != be.nframes:
            be.set_frames(np.array([f.body_id for f in frames], dtype=int),
                          np.array([f._pos for f in frames]).reshape(-1, 3),
                          np.array([f._quat for f in frames]).reshape(-1, 4))
        nf = len(frames)
        shown = [f for f in frames if f._published]
        frame_group = MessageGroup("*", [f.state_out_msg for f in shown])
        self._frame_rows = np.array([f.index for f in shown], dtype=np.int64)
        joints = list(self._joints.values())
        self._joint_q = np.array([j.qpos_adr for j in joints], dtype=np.int64)
        self._joint_v = np.array([j.dof_adr for j in joints], dtype=np.int64)
        self._kin_slots = KernelSlots({}, {
            "frames": frame_group,
            "pos": MessageGroup("state", [j.state_out_msg for j in joints]),
            "vel": MessageGroup("state", [j.state_dot_out_msg for j in joints])})

        acts = list(self._actuators.values())
        for act in acts:
            for inp in act.input_messages():
                inp.check()
        joint_acts = [a for a in acts if isinstance(a, SingleActuator) and a.frame is None]
        site_acts = [a for a in acts if isinstance(a, SingleActuator) and a.frame is not None]
        force_acts = [a for a in acts if isinstance(a, (ForceActuator, ForceTorqueActuator))]
        torque_acts = [a for a in acts if isinstance(a, (TorqueActuator, ForceTorqueActuator))]
        inertial_acts = [a for a in acts if isinstance(a, InertialForceActuator)]
        # Joint locks: the joints whose constrained_state_in_msg is linked.
        locked = [j for j in joints if j.constrained_state_in_msg.is_linked()]
        slots = self._load_slots = KernelSlots({
            "joint": MessageGroup("input", [a.actuator_in_msg for a in joint_acts]),
            "site": MessageGroup("input", [a.actuator_in_msg for a in site_acts]),
            "force": MessageGroup("force_S", [a.force_in_msg for a in force_acts]),
            "torque": MessageGroup("torque_S", [a.torque_in_msg for a in torque_acts]),
            "inertial": MessageGroup("force_N", [a.force_in_msg for a in inertial_acts]),
            "lock": MessageGroup("state", [j.constrained_state_in_msg for j in locked]),
        }, {"constraint_force": MessageGroup("force", [j.constraint_force_out_msg
                                                       for j in joints])})
        # Joint actuators: tau[dof] += gear * u.
        self._ja_dof = np.array([a.dof for a in joint_acts], dtype=np.int64)
        self._ja_gear = np.array([float(a.gear) for a in joint_acts])
        self._ja_lo, self._ja_hi = self._ctrl_bounds(joint_acts)
        # Frame loads, one row per actuator input (see _kernels.assemble_loads).
        kinds = ([_k.LOAD_SITE] * len(site_acts) + [_k.LOAD_FORCE] * len(force_acts)
                 + [_k.LOAD_TORQUE] * len(torque_acts)
                 + [_k.LOAD_INERTIAL_FORCE] * len(inertial_acts))
        by_kind = site_acts + force_acts + torque_acts + inertial_acts
        self._load_kind = np.array(kinds, dtype=np.int64)
        self._load_frame = np.array([a.frame.index for a in by_kind], dtype=np.int64)
        self._load_gear = np.zeros((len(by_kind), 6))
        self._load_gear[: len(site_acts)] = np.array([a.gear for a in site_acts]).reshape(-1, 6)
        self._load_lo = np.full(len(by_kind), -np.inf)
        self._load_hi = np.full(len(by_kind), np.inf)
        self._load_lo[: len(site_acts)], self._load_hi[: len(site_acts)] = self._ctrl_bounds(site_acts)
        self._load_starts = np.concatenate([slots.starts[k] for k in
                                            ("site", "force", "torque", "inertial")]).astype(np.int64)
        self._frame_wrench = np.zeros((nf, 6))
        self._tau = np.zeros(self.nv)
        self._lock_q = np.array([j.qpos_adr for j in locked], dtype=np.int64)
        self._lock_v = np.array([j.dof_adr for j in locked], dtype=np.int64)
        self._lim_free = ~np.isin(self._lim_v, self._lock_v)  # a lock overrides the stops
        self._contact = np.zeros(len(self._lim_v), dtype=np.int64)  # see _kernels.constraint_rows
        self._has_constraints = bool(len(locked) or len(self._lim_v))
        rows = len(locked) + len(self._lim_v)
        self._c_dofs = np.zeros(rows, dtype=np.int64)
        self._c_target = np.zeros(rows)
        self._c_sign = np.zeros(rows)
        self._c_unit = np.zeros((rows, self.nv))
        bodies = list(self._bodies.values())
        self._mass_abs = [b for b in bodies if b.mass_properties_in_msg.is_linked()]
        for b in bodies:
            linked = b.derivative_mass_properties_in_msg.is_linked()
            if linked and b.id not in self._mass_states:
                if self._initialized:
                    raise ConfigurationError(
                        f"{b.name}.derivative_mass_properties_in_msg: link mass-property rates "
                        "before initialize(); they add integrated states")
                m, c, inertia = self.backend.body_mass_properties(b.id)
                self._mass_states[b.id] = (b, self.register_state(
                    f"{b.name}.mass_properties", 13, np.concatenate([[m], c, inertia.ravel()])))
            if b.mass_properties_in_msg.is_linked() and linked:
                raise ConfigurationError(
                    f"body {b.name!r}: link mass_properties_in_msg or "
                    "derivative_mass_properties_in_msg, not both")
        self._plan_version = wiring_version()
        self._dirty = False
        self._args = self._plan = None

    @staticmethod
    def _ctrl_bounds(acts: list[SingleActuator]) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array([a.ctrl_range[0] if a.ctrl_range else -np.inf for a in acts], dtype=float)
        hi = np.array([a.ctrl_range[1] if a.ctrl_range else np.inf for a in acts], dtype=float)
        return lo, hi

    def _ensure_plan(self) -> None:
        if self._dirty or self._plan_version != wiring_version():
            self._rebuild()

    # -- DynamicObject hooks ---------------------------------------------------------
    def _bind_states(self) -> None:
        super()._bind_states()
        self._args = self._plan = None  # new state vector

    def reset(self, t: float) -> None:
        eqs = self.vehicle.equalities
        for i, kind in enumerate(eqs.type):
            if kind not in ("weld", "connect") and eqs.active[i]:
                warnings.warn(f"{self.vehicle.source}: {kind} equality {eqs.names[i]!r} is not "
                              "applied; lock joints with constrained_state_in_msg", stacklevel=2)
        self._rebuild()
        super().reset(t)

    def _begin_interval(self) -> None:
        self._ensure_plan()
        if len(self._lim_q):
            # Stops in contact at the interval's start (the state may have been set
            # or restored since the last step); each accepted step updates them.
            q = self.y[self._lim_q]
            contact = self._contact
            contact[:] = 0
            contact[q >= self._lim_hi - _k.STOP_BAND] = -1
            contact[q <= self._lim_lo + _k.STOP_BAND] = 1
            contact[~self._lim_free] = 0
        for eq in self._equalities.values():
            if eq.active_in_msg.is_linked():
                active = bool(eq.active_in_msg.read().active)
                if active != eq.is_active():
                    eq.set_active(active)

    def _config_initial(self, y_c: np.ndarray) -> None:
        q = y_c[: self.nq]
        q[:] = self._q0
        mujoco.mj_normalizeQuat(self._mj_model, q)
        y_c[self.nq :] = self._v0

    def _config_manifold(self) -> tuple[list[int], list[int], list[int], list[int]]:
        # y_c = [qpos (nq) | qvel (nv)], tangent = [qvel-like (nv) | qacc-like (nv)]:
        # MuJoCo's layout, where free and ball joints carry a quaternion in qpos
        # and a body-frame angular velocity in qvel.
        j, nq, nv = self.vehicle.joints, self.nq, self.nv
        eu_y, eu_t, rot_q, rot_v = [], [], [], []
        for i, kind in enumerate(j.type):
            qa, da = int(j.qpos_adr[i]), int(j.dof_adr[i])
            if kind == "free":
                eu_y += [qa, qa + 1, qa + 2]
                eu_t += [da, da + 1, da + 2]
                rot_q.append(qa + 3)
                rot_v.append(da + 3)
            elif kind == "ball":
                rot_q.append(qa)
                rot_v.append(da)
            else:
                eu_y.append(qa)
                eu_t.append(da)
        return eu_y + list(range(nq, nq + nv)), eu_t + list(range(nv, 2 * nv)), rot_q, rot_v

    def _config_names(self) -> list[str]:
        return [f"{n} (position)" for n in self._names_v] + [f"{n} (rate)" for n in self._names_v]

    def _config_names_y(self) -> list[str]:
        return list(self._names_q) + [f"{n} (rate)" for n in self._names_v]

    def _kernel_args(self) -> tuple:
        """Argument tuples of the per-evaluation kernels, built once per plan and
        state binding: the attribute, slice and dict lookups they replace would
        cost more than the kernels' arithmetic. Rebuilt when the plan, the frame
        set or the state vector changes (``self._args = None``)."""
        nq, nv = self.nq, self.nv
        q, v = self.y[:nq], self.y[nq : nq + nv]
        be, ks, ls = self.backend, self._kin_slots, self._load_slots
        shift = (q, v, self._free_pos, self._free_vel, self._q_shifted, self._v_shifted,
                 self._origin, self._origin_v)
        publish = (be.frame_r_N, be.frame_v_N, be.frame_dcm_NF, be.frame_omega_F,
                   self._frame_rows, self._origin, self._origin_v, q, v, self._joint_q,
                   self._joint_v, ks.array, ks.starts["frames"], ks.times["frames"],
                   ks.starts["pos"], ks.times["pos"], ks.starts["vel"], ks.times["vel"])
        loads = (ls.array, q, v, ls.starts["joint"], self._ja_dof, self._ja_gear, self._ja_lo,
                 self._ja_hi, self._damping, self._stiff_q, self._stiff_v, self._stiff_k,
                 self._stiff_ref, self._load_kind, self._load_frame, self._load_starts,
                 self._load_gear, self._load_lo, self._load_hi, be.frame_dcm_NF, self._tau,
                 self._frame_wrench)
        rows = (self._lock_v, self._lim_v, self._contact)
        buffers = (self._c_dofs, self._c_target, self._c_sign, self._c_unit)
        solve_tail = (self._constraint_force, ls.array, self._joint_v,
                      ls.starts["constraint_force"], ls.times["constraint_force"])
        self._args = (q, v, shift, publish, loads, rows, buffers, solve_tail)
        # One compiled call per evaluation (or per fixed-step interval) where the
        # backend offers it and nothing needs Python between its phases.
        # (Model-owned states need nothing: their models write their rates.)
        plain = not (self._mass_states or self._mass_abs or self._kin_slots.needs_push
                     or self._load_slots.needs_pull or self._load_slots.needs_push)
        com = (self._origin, self._origin_v, np.array([be.total_mass()]),
               self.com_state_out_msg.buffer)
        constraints = (self._has_constraints, rows, buffers,
                       np.zeros((max(1, len(self._c_unit)), nv)), solve_tail)
        self._compiled = (be.compiled_scene(self._galilean, shift, publish, loads, com,
                                            constraints) if plain else None)
        return self._args

    def _compiled_program(self, split: bool = False) -> tuple | None:
        """The compiled scene and the dynamics-task program's arguments, when the
        dynamics task is one compiled program (the evaluation is then one
        compiled call on MuJoCo); with ``split`` also when it is not (an empty
        program then stands in, and the task runs between the scene's
        ``before_models`` and ``after_models``). Else None."""
        if self._args is None:
            self._kernel_args()
        if self._compiled is None or not compiled_updates.enabled:
            return None
        program = self._dynamics_sequence.program_args()
        if program is None:
            if not split:
                return None
            program = NO_PROGRAM
        return self._compiled, program

    def _bundle(self, tableau: tuple | None, work: tuple | None, split: bool = False
                ) -> tuple | None:
        """(compiled scene, its argument bundle) for these integrator arrays (None:
        the last ones, or placeholders), or None when no compiled evaluation
        applies (``split``: see :meth:`_compiled_program`)."""
        compiled = self._compiled_program(split)
        if compiled is None:
            return None
        scene, program = compiled
        if tableau is None:
            tableau, work = self._rk_arrays
        elif self._rk_arrays[0] is not tableau or self._rk_arrays[1] is not work:
            self._rk_arrays = (tableau, work)
            self._plan = None
        mf = self.manifold
        return scene, scene.bundle(program, self._args[1], self.ydot,
                                   (mf.eu_y, mf.eu_t, mf.rot_q, mf.rot_v), self.y, tableau, work)

    def _evaluation_plan(self) -> tuple:
        """How :meth:`derivative` evaluates, and until when: ``(wiring version,
        dynamics-task changes, kind, first call, second call, bundle)`` with kind
        0 (Python), 1 (one compiled call) or 2 (two around the Python models).
        Reset to None wherever the arguments it was built from change."""
        seq = self._dynamics_sequence
        compiled = self._bundle(None, None, split=True)
        token = (wiring_version(), seq.changes)
        if compiled is None:
            return (*token, 0, None, None, None)
        scene, bundle = compiled
        if seq.program_args() is not None:
            return (*token, 1, scene.derivative, None, bundle)
        return (*token, 2, scene.before_models, scene.after_models, bundle)

    def derivative(self, t: float, y: np.ndarray) -> np.ndarray:
        # The plan is checked with two integer compares: the per-evaluation
        # Python cost is what the compiled evaluation is ~4 us against.
        plan, seq = self._plan, self._dynamics_sequence
        if plan is None or plan[0] != wiring_version() or plan[1] != seq.changes:
            plan = self._plan = self._evaluation_plan()
        kind = plan[2]
        if not kind:
            return super().derivative(t, y)
        self.y[:] = y
        if kind == 1:
            checksum = plan[3](plan[5], t)
        else:  # Python models in the dynamics task: between two compiled calls
            plan[3](plan[5], t)
            seq.run(t)
            checksum = plan[4](plan[5], t)
        if not math.isfinite(checksum):
            self._diagnose_non_finite(t, y)
        return self.ydot

    def run_ticks(self, until_ns: int, schedule: Callable[[], tuple | None]) -> bool:
        """The simulation's tick loop in one compiled call, when this scene can
        run it: a fixed-step Runge-Kutta integrator, a compiled evaluation and
        publish, no joint constraints, no equality switched by a message, no
        per-write recorder on the tick outputs. ``schedule()`` gives the tasks
        (None: they are not all compiled) as ``(periods, ticks, firsts, stops,
        program)``, the arguments of ``_mujoco_kernels.run_ticks``; ``ticks``
        (k,) is advanced in place. False: nothing was run; the simulation then
        runs its Python loop."""
        integ = self.integrator
        if (self._has_constraints or getattr(integ, "adaptive", True)
                or not hasattr(integ, "_tableau")
                or integ._prepared_for != (id(self.manifold), self.n_y, self.n_t)
                or self.com_state_out_msg._recorders or self.mass_matrix_out_msg._recorders
                or any(eq.active_in_msg.is_linked() for eq in self._equalities.values())):
            return False
        self._ensure_plan()
        compiled = self._bundle(integ._tableau, integ._work)
        if compiled is None or not hasattr(compiled[0], "run_ticks"):
            return False
        plan = schedule()
        if plan is None:
            return False
        periods, ticks, firsts, stops, tasks = plan
        scene, bundle = compiled
        status, scene_ns, n_eval, n_steps = scene.run_ticks(
            bundle, self._y_prop, integ.max_step or 0.0, self._tick_outputs[3],
            self.mass_matrix_out_msg.buffer, self.time_ns, until_ns, periods, ticks, firsts,
            stops, tasks)
        integ.n_evaluations += n_eval
        integ.n_steps += n_steps
        self.time_ns = scene_ns
        if status:  # a non-finite evaluation in the interval after scene_ns
            t0, t1 = scene_ns / NS_PER_S, int(np.min(ticks * periods)) / NS_PER_S
            self._non_finite_stage(t0, (t1 - t0) / integ._substeps(t1 - t0), status,
                                   integ._tableau)
        return True

    def propagate_rk(self, t0: float, h: float, n: int, y: np.ndarray, tableau: tuple,
                     work: tuple) -> int | None:
        """The integrators' compiled fixed-step hook (``mbsim.integrators``)."""
        if self._has_constraints and n != 1:
            return None  # each step ends in a projection (accept_step), in Python
        compiled = self._bundle(tableau, work)
        if compiled is None or not hasattr(compiled[0], "propagate_rk"):
            return None
        scene, bundle = compiled
        done = scene.propagate_rk(bundle, y, t0, h, n)
        if done < 0:
            return n * len(tableau[1])
        self._non_finite_stage(t0, h, done, tableau)

    def _non_finite_stage(self, t0: float, h: float, evaluation: int, tableau: tuple) -> NoReturn:
        """Evaluation ``evaluation`` (from 1) of Runge-Kutta steps of size ``h``
        from ``t0`` was non-finite, its state left in ``self.y``: raise naming
        the culprit (NonFiniteError), or the overflow of the checksum itself."""
        s, C = len(tableau[1]), tableau[2]
        step, stage = divmod(evaluation - 1, s)
        t = t0 + step * h + (C[stage] * h if stage else 0.0)
        self._diagnose_non_finite(t, self.y.copy())
        raise IntegrationError(f"{self.name}: the state derivative at t = {t:.9g} s overflows "
                               f"float64 (components beyond ~1e307); state: "
                               f"{self._state_summary(self.y)}")

    def _kinematics(self, t: float) -> None:
        _, _, shift, publish, *_ = self._args or self._kernel_args()
        # The co-moving origin's shift (see _set_backend_state), the backend's
        # kinematics and the frame and joint messages: one compiled call on MuJoCo.
        self.backend.scene_kinematics(self._galilean, shift, publish, t)
        if self._kin_slots.needs_push:
            self._kin_slots.push()

    def _set_backend_state(self, q: np.ndarray, v: np.ndarray) -> None:
        if self._galilean:
            # Floating, co-moving origin: the backend sees the vehicle relative to
            # its first free body, in position and in velocity. The backends'
            # forces do not depend on where the vehicle is or how fast it moves
            # as a whole (gravity is an effect; every tree is free), so the
            # accelerations are unchanged, but round-off is not: at 7.5 km/s
            # spatial-vector algebra (Pinocchio's ABA) loses ~1e-7 rad/s^2 in the
            # body rates, at 10^7 m world-frame lever arms lose ~1e-9 m.
            # Positions and velocities get the offsets back when published.
            _k.shift_to_origin(q, v, self._free_pos, self._free_vel, self._q_shifted,
                               self._v_shifted, self._origin, self._origin_v)
            self.backend.set_state(self._q_shifted, self._v_shifted)
        else:
            self.backend.set_state(q, v)

    def event_error(self, y0: np.ndarray, y1: np.ndarray, scale: np.ndarray) -> float:
        """Arrivals at joint stops within a step, scaled by the tolerance (see
        :func:`mbsim.compiled.scene_kernels.stop_crossing_error`): an adaptive integrator
        shortens the step until the arrival is located to its tolerance, so the
        impact at the step's end finds the joint (almost) on its limit."""
        if not len(self._lim_q):
            return 0.0
        return _k.stop_crossing_error(y1[: self.nq], self._lim_q, self._lim_v, self._lim_lo,
                                      self._lim_hi, self._lim_free, self._contact, scale)

    def accept_step(self, t: float, y: np.ndarray, h: float) -> None:
        """Correct an accepted step's end state onto the joint constraints.

        Within a step, locks and stops in contact hold their joints' rates
        exactly (see :meth:`_apply_constraints`); here, between steps, what the
        integration left over is removed: a joint past (or within 1e-12 of) its
        stop is put on the limit and marked in contact for the next step, a
        locked joint's position error e becomes e exp(-w h) (w =
        ``constraint_frequency``), and one impulse zeroes the constrained
        joints' rates: an inelastic impact for a joint moving into its stop, a
        latch for a joint locked while moving; a stop that would have to pull
        lets its joint go. The impulse changes the other joints' rates by
        M^-1 E^T lambda, so momentum goes where the tree sends it.
        """
        if not self._has_constraints:
            return
        nq, nv = self.nq, self.nv
        q, v = y[:nq], y[nq : nq + nv]
        decay = math.exp(-float(self.constraint_frequency) * h)
        slots = self._load_slots
        if slots.needs_pull:
            slots.pull()
        dofs, target, sign, unit = buffers = (self._args or self._kernel_args())[6]
        n = _k.step_projection(q, v, slots.array, self._lock_q, self._lock_v,
                               slots.starts["lock"], decay, self._lim_q, self._lim_v,
                               self._lim_lo, self._lim_hi, self._lim_free, self._contact,
                               *buffers)
        if not n:
            return
        self._set_backend_state(q, v)
        self.backend.forward_kinematics()  # the mass matrix at the end of the step
        minv = self.backend.solve_mass_matrix(unit[:n])
        _k.solve_constraints(minv, n, dofs, target, sign, v, self._impulse, self._impulse,
                             _NO_INDEX, _NO_INDEX, _NO_INDEX, t)

    def _before_models(self, t: float) -> None:
        if self._mass_states or self._mass_abs:
            self._apply_mass_inputs(t)
        self._kinematics(t)

    def _publish(self, t: float) -> None:
        self._ensure_plan()
        compiled = (None if self.com_state_out_msg._recorders
                    else self._bundle(None, None, split=True))
        if compiled is not None and hasattr(compiled[0], "publish"):
            scene, bundle = compiled
            scene.publish(bundle, t)  # kinematics and CoM; mass inputs make this None
            self.backend.mass_matrix(self._tick_outputs[3])
            self.mass_matrix_out_msg.stamp(t)
            return
        if self._mass_states or self._mass_abs:
            self._apply_mass_inputs(t)
        self._kinematics(t)
        be = self.backend
        r_C, v_C = be.system_com()
        mass, r_out, v_out, M = self._tick_outputs
        mass[...] = be.total_mass()
        np.add(r_C, self._origin, out=r_out)
        np.add(v_C, self._origin_v, out=v_out)
        self.com_state_out_msg.stamp(t)
        be.mass_matrix(M)
        self.mass_matrix_out_msg.stamp(t)

    # -- time-varying mass properties ---------------------------------------------
    def _apply_mass_inputs(self, t: float) -> None:
        for body in self._mass_abs:
            p = body.mass_properties_in_msg.read()
            self._set_mass_properties(body, float(p.mass), p.c_B, p.I_B, t)
        for body, state in self._mass_states.values():
            x = state.value
            self._set_mass_properties(body, float(x[0]), x[1:4], x[4:].reshape(3, 3), t)

    def _set_mass_properties(self, body: Body, mass: float, com_B: np.ndarray,
                             inertia: np.ndarray, t: float) -> None:
        # Compare with the backend, not with the output message: a checkpoint
        # restores messages, the backend's model only through this call.
        m0, c0, i0 = self.backend.body_mass_properties(body.id)
        if mass == m0 and np.array_equal(com_B, c0) and np.array_equal(inertia, i0):
            return
        self.backend.set_body_mass_properties(body.id, mass, com_B, inertia)
        if not np.array_equal(com_B, c0):
            frame = self._frames.get(f"{body.name}.com")
            if frame is not None:  # the CoM frame moves with the CoM
                frame._pos = np.array(com_B, dtype=float)
                self._refresh_frames()
        body.mass_properties_out_msg.write(time=t, mass=mass, c_B=com_B, I_B=inertia)

    def _refresh_frames(self) -> None:
        self._args = self._plan = None  # the backend reallocates its frame outputs
        frames = self._frame_list
        self.backend.set_frames(np.array([f.body_id for f in frames], dtype=int),
                                np.array([f._pos for f in frames]).reshape(-1, 3),
                                np.array([f._quat for f in frames]).reshape(-1, 4))

    def _mass_rates(self) -> None:
        for body, state in self._mass_states.values():
            rate = body.derivative_mass_properties_in_msg.read()
            d = state.derivative
            d[0] = rate.mass
            d[1:4] = rate.c_B
            if np.any(rate.I_B) or rate.mass == 0.0:
                d[4:] = rate.I_B.ravel()
            else:
                # A mass rate alone scales the inertia with the mass (uniform depletion).
                d[4:] = state.value[4:] * (float(rate.mass) / state.value[0])

    # -- joint locks and stops -------------------------------------------------------
    def _apply_constraints(self, qacc: np.ndarray, t: float) -> None:
        """Exact joint locks and one-sided stops on the scene's forward dynamics.

        Each active constraint holds one joint's rate (zero joint
        acceleration), and the generalized forces lambda on the constrained
        joints follow from the mass matrix: qacc = qacc_free + M^-1 E^T lambda
        with (E M^-1 E^T) lambda = -E qacc_free. Locks are bilateral. A stop
        is active while the joint is at or beyond its range and the stop
        pushes (lambda >= 0 at the lower, <= 0 at the upper end); rows that
        would pull are released and the rest solved again. Position and rate
        errors are removed between steps (:meth:`accept_step`), so the
        constraints add no stiffness to the ODE and do not limit the step, and
        in steady contact the joint sits on the limit to round-off, unlike a
        penalty (soft) contact. ``qacc`` is updated in place.
        """
        *_, rows, buffers, solve_tail = self._args or self._kernel_args()
        n = _k.constraint_rows(*rows, *buffers)
        dofs, target, sign, unit = buffers
        minv = self.backend.solve_mass_matrix(unit[:n]) if n else unit
        _k.solve_constraints(minv, n, dofs, target, sign, qacc, *solve_tail, t)
        if self._load_slots.needs_push:
            self._load_slots.push()

    def _after_models(self, t: float) -> float:
        if self._load_slots.needs_pull:
            self._load_slots.pull()
        if self._mass_abs:
            self._apply_mass_inputs(t)  # values the dynamics task just wrote (fuel tanks)
        # After the mass inputs: a moved CoM reallocates the frames (and the arguments).
        _, v, _, _, loads, *_ = self._args or self._kernel_args()
        qacc = self.backend.scene_dynamics(loads)
        if self._has_constraints:
            self._apply_constraints(qacc, t)
        if self._mass_states:
            self._mass_rates()
        return _k.finish_scene_derivative(v, qacc, self.ydot)

    # -- system outputs ---------------------------------------------------------
    def total_mass(self) -> float:
        return self.backend.total_mass()
