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

The scene wires its parts to the DynamicObject hooks: the handles
(:mod:`mbsim.handles`), the actuators and their load table
(:mod:`mbsim.actuators`), joint locks and stops (:mod:`mbsim.joint_constraints`),
time-varying mass properties (:mod:`mbsim.mass_inputs`), the plan of the
compiled evaluation (:mod:`mbsim.scene_plan`) and the generalized forces it
publishes at ticks (:mod:`mbsim.generalized_forces`); what it reads of the
vehicle file is in :mod:`mbsim.vehicle`.

The configuration update ``q ⊕ h v`` follows MuJoCo's convention for every
backend (translation in the world frame, rotation by the body-frame rate,
``mj_integratePos``), because mbsim's state convention is MuJoCo's.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from mbsim.actuators import (
    ForceActuator,
    ForceTorqueActuator,
    InertialForceActuator,
    LoadTable,
    SceneActuators,
    SingleActuator,
    TorqueActuator,
    _Actuator,
    xml_actuators,
)
from mbsim.backends import get_backend_class
from mbsim.backends.base import MultibodyBackend, check_mass_properties
from mbsim.compiled import scene_kernels as _k
from mbsim.compiled.layouts import MASS_CHANGED_AFTER, MASS_CHANGED_BEFORE
from mbsim.composition import SiteEquality, compose_vehicles
from mbsim.dynamic_object import DynamicObject
from mbsim.equality_constraints import EqualityRows, equality_frames
from mbsim.errors import ConfigurationError
from mbsim.generalized_forces import GeneralizedForces
from mbsim.handles import Body, Equality, Frame, FreeJoint, ScalarJoint, vector
from mbsim.integrators import Integrator
from mbsim.joint_constraints import JointConstraints
from mbsim.linearization import STEP, LinearPlant, linearize
from mbsim.mass_inputs import MassInputs
from mbsim.messages import (
    CenterOfMassStateMsg,
    InMsg,
    KernelSlots,
    Message,
    MessageGroup,
    mass_matrix_msg_type,
    wiring_version,
)
from mbsim.scene_plan import ONE_CALL, ScenePlan
from mbsim.vehicle import VehicleDescription, explicit_gravity, joint_layout, load_vehicle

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


def _normalize_quaternions(q: np.ndarray, rot_q: Sequence[int]) -> None:
    """Each quaternion ``q[i : i + 4]`` (i in ``rot_q``) made unit, in place, to the
    bit as MuJoCo 4.1's ``mj_normalizeQuat`` does it: the norm summed in pairs,
    the quaternion scaled by its reciprocal, left alone within 1e-15 of unit
    length, the identity when the norm is below 1e-15."""
    for i in rot_q:
        w, x, y, z = q[i : i + 4]
        norm = math.sqrt((w * w + x * x) + (y * y + z * z))
        if norm < 1e-15:
            q[i : i + 4] = (1.0, 0.0, 0.0, 0.0)
        elif abs(norm - 1.0) > 1e-15:
            q[i : i + 4] *= 1.0 / norm


class Scene(SceneActuators, DynamicObject):
    """A multibody vehicle propagated by a backend, wired by messages.

    Build with :meth:`from_file` or :meth:`from_xml_string`; add to a simulation
    task (its period is the integration interval); add effect models with
    :meth:`add_model_to_dynamics_task`.

    Outputs. A message's ``payload`` holds its fields as views into the
    message's memory (copy a value to keep it), ``time`` its last write (s).
    *Current* outputs are written at every evaluation (each integrator stage,
    before the dynamics task runs) and at ticks; *tick-sampled* ones only at
    ticks (``initialize()``, the end of each integration interval, a ``set_*``
    call after ``initialize()``): a dynamics-task model reads at every stage of
    an interval the value of the tick that began it.

    * ``frame.state_out_msg`` (FrameStateMsg; frames from ``body.get_origin()``,
      ``get_center_of_mass()``, ``get_site(name)``): current.
    * ``joint.state_out_msg``, ``joint.state_dot_out_msg`` (ScalarJointStateMsg,
      rad or m, rad/s or m/s): current.
    * ``joint.constraint_force_out_msg`` (JointConstraintForceMsg, N m or N): at
      every evaluation *after* the dynamics task, whose models read the
      previous evaluation's force.
    * ``body.mass_properties_out_msg`` (MassPropertiesMsg): written when the
      body's mass properties change: from its rate states or its
      ``mass_properties_in_msg`` before the dynamics task (current), and again
      after it when a model of the task (a FuelTank) wrote that input; models
      of the task that run before such a writer read its previous value.
    * ``com_state_out_msg`` (CenterOfMassStateMsg: total mass kg, r_CN_N m,
      v_CN_N m/s): tick-sampled.
    * ``mass_matrix_out_msg`` (field ``M`` (nv, nv) in kg, kg m, kg m^2, for
      the velocity ``v`` below): tick-sampled.
    * ``generalized_forces_out_msg`` (fields ``tau_actuator``, ``tau_passive``,
      ``tau_external``, ``tau_constraint``, ``tau_bias``, ``qacc``, each (nv,)
      in N m or N per dof of ``v``, with ``M qacc = tau_actuator + tau_passive
      + tau_external + tau_constraint - tau_bias``; a free joint's rows are
      [force in world axes, torque about the body origin in body axes]; see
      :func:`mbsim.messages.generalized_forces_msg_type`): tick-sampled, at
      the end of each integration interval after the dynamics task's run at
      the accepted state (not at ``initialize()`` or a ``set_*`` call, when
      the task has not run: its ``time`` says which tick it holds). Computed
      in Python, only once the attribute was first read; the compiled tick
      loop then gives way to the Python one.
    * ``y`` (the state, :meth:`state_names`), ``q``, ``v`` (copies): current;
      during an evaluation the stage's state, between runs the accepted one.
      ``y = [q (nq) | v (nv) | mass-property states | model states]``: q and v
      as :mod:`mbsim.backends.base` defines them, then 13 states
      [mass, c_B, I_B] per body with a ``derivative_mass_properties_in_msg``,
      then the dynamics-task models' continuous states.

    State names (:meth:`state_names` for ``y``, :meth:`tangent_names` for its
    derivative, both used by error messages): a free joint by its body,
    ``bus.r_x`` (m), ``bus.quat_w`` .. ``bus.quat_z``, ``bus.v_x`` (m/s),
    ``bus.omega_x`` (rad/s) and, in the tangent, ``bus.theta_x`` (the rotation
    vector, rad); a ball joint ``j.quat_w``, ``j.theta_x``, ``j.omega_x``; a
    hinge or slide ``j.q`` and ``j.q_dot``; a model's state ``model.state``
    (``model.state[i]`` per element; a body's mass-property states are the
    scene's, ``scene.bus.mass_properties[i]``).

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
        self._q0 = np.array(vehicle.qpos0, dtype=float)
        self._v0 = np.zeros(self.nv)
        self._bodies: dict[int, Body] = {}
        self._frames: dict[str, Frame] = {}
        self._frame_list: list[Frame] = []
        self._joints: dict[int, ScalarJoint] = {}
        self._equalities: dict[int, Equality] = {}
        self._actuators: dict[str, _Actuator] = {}
        self._plan_version = -1
        self._dirty = True
        self._plan = ScenePlan(self)
        #: Rate w (1/s) at which a locked joint's position error is taken out
        #: between integration steps: the integrator's drift, or the gap to a new
        #: lock value, decays as exp(-w t). It does not enter the ODE, so it
        #: never limits the step.
        self.constraint_frequency = 1.0
        self.com_state_out_msg = CenterOfMassStateMsg(f"{name}.com_state_out_msg")
        self.mass_matrix_out_msg = mass_matrix_msg_type(self.nv)(f"{name}.mass_matrix_out_msg")
        com = self.com_state_out_msg.payload
        # Views into the two messages written at every tick (see _publish).
        self._tick_outputs = (com.mass, com.r_CN_N, com.v_CN_N, self.mass_matrix_out_msg.payload.M)
        self._forces: GeneralizedForces | None = None  # see generalized_forces_out_msg
        self._layout = joint_layout(vehicle)
        # The co-moving origin (see _set_backend_state): its position and velocity
        # in N, and the state relative to it.
        self._origin, self._origin_v = np.zeros(3), np.zeros(3)
        self._q_shifted, self._v_shifted = np.zeros(self.nq), np.zeros(self.nv)
        self._constraints = JointConstraints(self._layout, self.nv)
        self._mass_inputs = MassInputs(self.backend, self._mass_changed)
        for act in xml_actuators(self):
            self._actuators[act.name] = act
        # Weld and connect equalities: mbsim's exact rows on frames of their bodies.
        eqs = vehicle.equalities
        self._eq_ids = [i for i, kind in enumerate(eqs.type) if kind in ("weld", "connect")]
        #: Whether each of them (in _eq_ids' order) is engaged (Equality.set_active).
        self._eq_active = [bool(eqs.active[i]) for i in self._eq_ids]
        self._eq_engaged = [False] * len(self._eq_ids)  # as of the last interval's start
        pairs = []
        for i in self._eq_ids:
            a, b, rotation = equality_frames(vehicle, i)
            name = eqs.names[i] or f"equality{i}"
            pairs.append((self._frame(f"{name}.frame_A", *a, published=False),
                          self._frame(f"{name}.frame_B", *b, published=False), rotation))
        self._equality_rows = EqualityRows(pairs, self.nv) if pairs else None

    # -- construction ------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | os.PathLike, backend: str = "mujoco", **kwargs: Any) -> Scene:
        """Load an MJCF vehicle file."""
        scene = cls(load_vehicle(path), backend, **kwargs)
        scene._warn_gravity(explicit_gravity(path, False))
        return scene

    @classmethod
    def from_files(cls, parts: Sequence[str | os.PathLike | tuple[str | os.PathLike, str]],
                   backend: str = "mujoco", equalities: Sequence[SiteEquality] = (),
                   **kwargs: Any) -> Scene:
        """Several vehicle files in one scene, each under a name prefix, with
        equalities between them (:func:`mbsim.composition.compose_vehicles`)."""
        scene = cls(compose_vehicles(parts, equalities), backend, **kwargs)
        for part in parts:
            scene._warn_gravity(explicit_gravity(part[0] if isinstance(part, tuple) else part,
                                                 False))
        return scene

    @classmethod
    def from_xml_string(cls, xml: str, backend: str = "mujoco", **kwargs: Any) -> Scene:
        """Load an MJCF vehicle description given as a string."""
        scene = cls(load_vehicle(xml, is_string=True), backend, **kwargs)
        scene._warn_gravity(explicit_gravity(xml, True))
        return scene

    def _warn_gravity(self, gravity: np.ndarray | None) -> None:
        if gravity is not None and np.any(gravity != 0):
            warnings.warn(
                f"{self.vehicle.source}: <option gravity=\"{' '.join(map(str, gravity))}\"> is not "
                "applied; mbsim models gravity as an effect (mbsim.effects.NBodyGravity in the "
                "scene's dynamics task)", stacklevel=3)
    # -- handles -------------------------------------------------------------------
    def get_body(self, name: str) -> Body:
        """The body called ``name``; unknown names raise with the closest names."""
        body_id = self.vehicle.index("body", name)
        if body_id not in self._bodies:
            self._bodies[body_id] = Body(self, body_id)
        return self._bodies[body_id]

    def _set_equality_active(self, eq_id: int, active: bool) -> None:
        """Engage or release equality ``eq_id`` (:meth:`Equality.set_active`)."""
        k = self._eq_ids.index(eq_id)
        if self._eq_active[k] != active:
            self._eq_active[k] = active
            self._plan.invalidate()  # the fused evaluation has no equality rows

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

    def _frame(self, name: str, body_id: int, pos: Any, quat: Any, published: bool = True
               ) -> Frame:
        """The frame called ``name``, created on first use.

        Frames the scene needs only internally (the sites of XML actuators) are
        not published until a handle to them is asked for: their state message
        would cost an attitude conversion per evaluation for nobody.
        """
        frame = self._frames.get(name)
        if frame is None:
            frame = Frame(self, name, body_id, len(self._frame_list), pos, quat, published)
            self._frames[name] = frame
            self._frame_list.append(frame)
            self._handles_changed()
        elif published and not frame.published:
            frame.published = True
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
            yield from (joint.state_out_msg, joint.state_dot_out_msg,
                        joint.constraint_force_out_msg)
        for body in self._bodies.values():
            yield body.mass_properties_out_msg
        if self._forces is not None:
            yield self._forces.msg

    # -- initial states ---------------------------------------------------------
    def _set_q(self, adr: int, values: Any, what: str, size: int = 1) -> None:
        values = vector(values, size, what)
        if self._initialized:
            self.y[adr : adr + size] = values
            self._publish(self.time)
        else:
            self._q0[adr : adr + size] = values

    def _set_v(self, adr: int, values: Any, what: str, size: int = 1) -> None:
        values = vector(values, size, what)
        if self._initialized:
            self.y[self.nq + adr : self.nq + adr + size] = values
            self._publish(self.time)
        else:
            self._v0[adr : adr + size] = values

    def _set_mass_properties(self, body: Body, mass: float, c_B: Any, I_B: Any) -> None:
        mass, c_B, I_B = check_mass_properties(body.name, mass, c_B, I_B)
        self._mass_inputs.set_current(body, mass, c_B, I_B, self.time)
        if self._initialized:
            self._publish(self.time)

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
        """Every part's tables for the handles and links as they are now."""
        frames = self._frame_list
        if len(frames) != self.backend.nframes:
            self._set_frames()
        joints = list(self._joints.values())
        self._plan_publishing(frames, joints)
        loads = self._load_table = LoadTable(list(self._actuators.values()))
        # Joint locks and prescribed joints: those whose constrained_state_in_msg
        # or prescribed_motion_in_msg is linked.
        locked = [j for j in joints if j.constrained_state_in_msg.is_linked()]
        prescribed = [j for j in joints if j.prescribed_motion_in_msg.is_linked()]
        both = [j.name for j in locked if j in prescribed]
        if both:
            raise ConfigurationError(
                f"joint(s) {', '.join(both)}: both constrained_state_in_msg and "
                "prescribed_motion_in_msg are linked; a joint is either locked or "
                "prescribed: unsubscribe one")
        self._load_slots = KernelSlots(
            {**loads.input_groups(), **JointConstraints.input_groups(locked, prescribed)},
            {"constraint_force": MessageGroup("force", [j.constraint_force_out_msg
                                                        for j in joints])})
        loads.bind(self._load_slots, len(frames), self.nv)
        self._constraints.bind(locked, prescribed, self._load_slots, self._joint_v,
                               self._equality_rows, self._eq_active)
        self._mass_inputs.bind(list(self._bodies.values()), self._initialized,
                               self.register_state)
        self._plan_version = wiring_version()
        self._dirty = False
        self._plan.invalidate()

    def _plan_publishing(self, frames: list[Frame], joints: list[ScalarJoint]) -> None:
        """The messages each evaluation's kinematics writes: published frames, joints."""
        shown = [f for f in frames if f.published]
        frame_group = MessageGroup("*", [f.state_out_msg for f in shown])
        self._frame_rows = np.array([f.index for f in shown], dtype=np.int64)
        self._joint_q = np.array([j.qpos_adr for j in joints], dtype=np.int64)
        self._joint_v = np.array([j.dof_adr for j in joints], dtype=np.int64)
        self._kin_slots = KernelSlots({}, {
            "frames": frame_group,
            "pos": MessageGroup("state", [j.state_out_msg for j in joints]),
            "vel": MessageGroup("state", [j.state_dot_out_msg for j in joints])})

    def _set_frames(self) -> None:
        """The frame set into the backend, which reallocates its frame outputs
        (the kernel arguments view them)."""
        self._plan.invalidate()
        frames = self._frame_list
        self.backend.set_frames(np.array([f.body_id for f in frames], dtype=int),
                                np.array([f.pos_F_B for f in frames]).reshape(-1, 3),
                                np.array([f.quat_FB for f in frames]).reshape(-1, 4))

    def _mass_changed(self, body: Body, com_moved: bool) -> None:
        self._plan.refresh_total_mass()
        frame = self._frames.get(f"{body.name}.com")
        if com_moved and frame is not None:  # the CoM frame moves with the CoM
            frame.pos_F_B = self.backend.body_com_B[body.id].copy()
            self._set_frames()

    def _ensure_plan(self) -> None:
        if self._dirty or self._plan_version != wiring_version():
            self._rebuild()

    # -- DynamicObject hooks ---------------------------------------------------------
    def _bind_states(self) -> None:
        super()._bind_states()
        self._plan.invalidate()  # new state vector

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
        self._constraints.begin_interval(self.y[: self.nq])
        for eq in self._equalities.values():
            if eq.active_in_msg.is_linked():
                active = bool(eq.active_in_msg.read().active)
                if active != eq.is_active():
                    eq.set_active(active)
        # Equalities engaged since the last interval (or at the start): their impact.
        if any(a and not b for a, b in zip(self._eq_active, self._eq_engaged)):
            nq, nv = self.nq, self.nv
            self._constraints.engage(self.time, self.y[:nq], self.y[nq : nq + nv],
                                     self.backend, self._set_backend_state)
        self._eq_engaged = list(self._eq_active)

    def _config_initial(self, y_c: np.ndarray) -> None:
        q = y_c[: self.nq]
        q[:] = self._q0
        _normalize_quaternions(q, self._layout.rot_q)
        y_c[self.nq :] = self._v0

    def _config_manifold(self) -> tuple[list[int], list[int], list[int], list[int]]:
        jl = self._layout
        return list(jl.eu_y), list(jl.eu_t), list(jl.rot_q), list(jl.rot_v)

    def _config_names(self) -> list[str]:
        return list(self._layout.names_dq) + list(self._layout.names_v)

    def _config_names_y(self) -> list[str]:
        return list(self._layout.names_q) + list(self._layout.names_v)

    def derivative(self, t: float, y: np.ndarray) -> np.ndarray:
        # The plan is checked with two integer compares: the per-evaluation
        # Python cost is what the compiled evaluation is ~4 us against.
        plan, seq = self._plan.evaluation, self._dynamics_sequence
        if plan is None or plan[0] != wiring_version() or plan[1] != seq.changes:
            plan = self._plan.evaluation_plan()
        _, _, kind, first, second, bundle = plan
        if not kind:
            return super().derivative(t, y)
        self.y[:] = y
        if kind == ONE_CALL:
            checksum = first(bundle, t)
        else:  # AROUND_MODELS: the Python models of the dynamics task between two calls
            first(bundle, t)
            seq.run(t)
            checksum = second(bundle, t)
        if not math.isfinite(checksum):
            # Or a mass input changed (rare): the Python path applies it, from
            # where the fused call stopped.
            stage = self._plan.take_mass_change()
            if stage == MASS_CHANGED_BEFORE:
                return super().derivative(t, y)
            if stage != MASS_CHANGED_AFTER or not math.isfinite(self._after_models(t)):
                self._diagnose_non_finite(t, y)
        return self.ydot

    def run_ticks(self, until_ns: int, schedule: Callable[[], tuple | None]) -> bool:
        """The simulation's tick loop in one compiled call, when this scene can
        run it: a fixed-step Runge-Kutta integrator, a compiled evaluation and
        publish, no joint constraints, no equality switched by a message, no
        per-write recorder on the tick outputs, no generalized_forces_out_msg.
        ``schedule()`` gives the tasks (None: they are not all compiled) as
        ``(periods, ticks, firsts, stops, program)``, the arguments of
        ``_mujoco_kernels.run_ticks``; ``ticks`` (k,) is advanced in place.
        False: not run to ``until_ns`` (nothing, or up to a tick at which a
        mass input changed: ``ticks`` and the scene's time say how far); the
        simulation then runs its Python loop."""
        return self._plan.run_ticks(until_ns, schedule)

    def propagate_to(self, t_ns: int) -> None:
        start = self.time_ns
        super().propagate_to(t_ns)
        if self._forces is not None and self.time_ns != start:
            # After propagate_to's run of the dynamics task at the accepted state.
            self._forces.publish(self.time)

    def propagate_rk(self, t0: float, h: float, n: int, y: np.ndarray, tableau: tuple,
                     work: tuple) -> int | None:
        """The integrators' compiled fixed-step hook (``mbsim.integrators``)."""
        return self._plan.propagate_rk(t0, h, n, y, tableau, work)

    def _kinematics(self, t: float) -> None:
        args = self._plan.args or self._plan.kernel_args()
        # The co-moving origin's shift (see _set_backend_state), the backend's
        # kinematics and the frame and joint messages: one compiled call on MuJoCo.
        self.backend.scene_kinematics(self._layout.galilean, args.shift, args.publish, t)
        if self._kin_slots.needs_push:
            self._kin_slots.push()

    def _set_backend_state(self, q: np.ndarray, v: np.ndarray) -> None:
        if self._layout.galilean:
            # Floating, co-moving origin: the backend sees the vehicle relative to
            # its first free body, in position and in velocity. The backends'
            # forces do not depend on where the vehicle is or how fast it moves
            # as a whole (gravity is an effect; every tree is free), so the
            # accelerations are unchanged, but round-off is not: at 7.5 km/s
            # spatial-vector algebra (Pinocchio's ABA) loses ~1e-7 rad/s^2 in the
            # body rates, at 10^7 m world-frame lever arms lose ~1e-9 m.
            # Positions and velocities get the offsets back when published.
            jl = self._layout
            _k.shift_to_origin(q, v, jl.free_pos, jl.free_vel, self._q_shifted,
                               self._v_shifted, self._origin, self._origin_v)
            self.backend.set_state(self._q_shifted, self._v_shifted)
        else:
            self.backend.set_state(q, v)

    def event_error(self, y0: np.ndarray, y1: np.ndarray, scale: np.ndarray) -> float:
        """Arrivals at joint stops within a step, scaled by the tolerance (see
        :func:`mbsim.compiled.scene_kernels.stop_crossing_error`): an adaptive integrator
        shortens the step until the arrival is located to its tolerance, so the
        impact at the step's end finds the joint (almost) on its limit."""
        return self._constraints.event_error(y1[: self.nq], scale)

    def accept_step(self, t: float, y: np.ndarray, h: float) -> None:
        """Correct an accepted step's end state onto the joint locks and stops
        (see :meth:`mbsim.joint_constraints.JointConstraints.accept_step`; a
        lock's position error decays at ``constraint_frequency``)."""
        if not self._constraints.active:
            return
        nq, nv = self.nq, self.nv
        self._constraints.accept_step(t, y[:nq], y[nq : nq + nv], h, self.constraint_frequency,
                                      self.backend, self._set_backend_state)

    def _before_models(self, t: float) -> None:
        if self._mass_inputs.active:
            self._mass_inputs.apply(t)
        self._kinematics(t)

    def _publish(self, t: float) -> None:
        self._ensure_plan()
        if self._plan.publish(t):  # kinematics and CoM; False after a changed mass input
            self.backend.mass_matrix(self._tick_outputs[3])
            self.mass_matrix_out_msg.stamp(t)
            return
        if self._mass_inputs.active:
            self._mass_inputs.apply(t)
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

    def _after_models(self, t: float) -> float:
        if self._load_slots.needs_pull:
            self._load_slots.pull()
        if self._mass_inputs.has_absolute:
            self._mass_inputs.apply(t)  # values the dynamics task just wrote (fuel tanks)
        # After the mass inputs: a moved CoM reallocates the frames (and the arguments).
        args = self._plan.args or self._plan.kernel_args()
        qacc = self.backend.scene_dynamics(args.loads)
        if self._constraints.active:
            self._constraints.apply(qacc, t, self.backend)
            if self._load_slots.needs_push:
                self._load_slots.push()
        if self._mass_inputs.has_rates:
            self._mass_inputs.write_rates()
        return _k.finish_scene_derivative(args.v, qacc, self.ydot)

    # -- system outputs ---------------------------------------------------------
    def describe(self) -> list[str]:
        lines = super().describe()
        lines[0] = lines[0][:-2] + f", {self.backend_name} backend):"
        return lines + [f"  {line}" for line in self._plan.describe()]

    def slow_paths(self) -> list[str]:
        plan = self._plan
        own = ([f"{self.name}'s evaluation runs in Python: {plan.python_reason()}"]
               if plan.falls_back() else [])
        return super().slow_paths() + own

    def total_mass(self) -> float:
        return self.backend.total_mass()

    def linearize(self, inputs: Sequence[_Actuator] = (),
                  outputs: Sequence[tuple[Message, str]] = (), *, y: Any = None,
                  t: float | None = None, method: str = "fd", step: float = STEP) -> LinearPlant:
        """The linear plant A, B, C, D about the current (or a given) state ``y``
        at ``t`` (s): see :func:`mbsim.linearization.linearize` for ``inputs``
        (actuator handles), ``outputs`` ((message, field) pairs), ``method``
        ("fd" or "analytic") and ``step``."""
        return linearize(self, inputs, outputs, y=y, t=t, method=method, step=step)

    @property
    def generalized_forces_out_msg(self) -> Message:
        """The scene's generalized forces by kind at each tick (see the class
        docstring); created, and from then on computed, on first use."""
        if self._forces is None:
            self._forces = GeneralizedForces(self)
        return self._forces.msg
