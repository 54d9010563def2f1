r"""Contact between a vehicle's geoms: a compliant law, the same on every backend.

:class:`CompliantContact` finds the overlapping geoms of the vehicle file
(:mod:`mbsim.effects.contact_geometry`: MuJoCo's collision functions on a
private model, posed from frame messages) and applies the law of
:mod:`mbsim.effects.contact_law` at every contact point: a clamped
Kelvin-Voigt normal force and regularised Coulomb friction. It reads only
messages (each colliding body's origin FrameStateMsg and MassPropertiesMsg)
and writes only messages (a force and a torque per body, to a scene
force-torque actuator at the body's origin), so both backends give the same
answer. Contact between vehicles is contact between their bodies in one
vehicle file (a docking probe and a drogue, a lander and the surface).

At a contact point p between geom 1 (on body A, or static) and geom 2 (body
B), with MuJoCo's normal n from geom 1 to geom 2 and depth delta:

* the velocity of B's material point at p relative to A's,
  ``v_rel = v_B + omega_B x (p - r_B) - (v_A + omega_A x (p - r_A))`` (N axes),
  gives the penetration rate ``delta_dot = -v_rel . n`` (exact for a point on a
  plane; to first order in the depth for curved surfaces) and the slip
  ``v_t = v_rel - (v_rel . n) n``;
* the law's force F (:mod:`mbsim.effects.contact_law`: Hunt-Crossley normal
  force, regularised Coulomb friction) acts on B at p, and -F on A at p: momentum and angular
  momentum are conserved to round-off;
* each body's total is published as a force and a torque about its origin, in
  body axes: ``force_out_msgs[i]`` (ForceAtSiteMsg) and ``torque_out_msgs[i]``
  (TorqueAtSiteMsg) of the body ``body_names[i]``.

The law acts at every point MuJoCo reports: a box flat on a plane touches at
its four corners, each a spring of stiffness k.

Stiffness (:mod:`mbsim.effects.contact_law`, "Stiffness-limited step"): at
each evaluation with contacts the model computes each contact's step limit,
of its normal law and of its friction, with the effective masses of the two
bodies at the point along the normal and the tangents as free bodies,
``1/m_eff = sum 1/m + (r x e) . I_C^-1 (r x e)`` (r from the body's CoM to p, e
the direction); joints only add effective mass, so the limit is a lower bound
for articulated bodies. :attr:`CompliantContact.stiffness_limited_step` is the
smallest seen; when contact first begins in a run the model warns
(:class:`~mbsim.errors.ContactStiffnessWarning`) if the scene's fixed-step
integrator may step beyond it, or that it limits an adaptive one.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mbsim.compiled.planner import PythonOnly
from mbsim.effects.contact_geometry import CollisionWorld, geom_name
from mbsim.effects.contact_kernels import contact_wrenches, pose_bodies
from mbsim.effects.contact_law import ContactParameters
from mbsim.errors import (
    ConfigurationError,
    ContactOverlapWarning,
    ContactStiffnessWarning,
    unknown_name,
)
from mbsim.messages import (
    ForceAtSiteMsg,
    FrameStateMsg,
    InMsg,
    KernelSlots,
    MassPropertiesMsg,
    MessageGroup,
    TorqueAtSiteMsg,
    wiring_version,
)
from mbsim.model import Model

if TYPE_CHECKING:
    from mbsim.actuators import ForceTorqueActuator
    from mbsim.scene import Scene

__all__ = ["CompliantContact", "ContactPoints", "ContactParameters"]


@dataclass(frozen=True)
class ContactPoints:
    """The contacts of the last evaluation (n points), with the law's forces.

    Attributes:
        geom1, geom2: (n,) names of the two geoms (``#id`` when unnamed).
        pos_N: (n, 3) m, contact points in N.
        normal_N: (n, 3) unit normals in N, from geom1 to geom2.
        depth: (n,) m, penetration depths.
        normal_force: (n,) N, F_n >= 0.
        force_N: (n, 3) N, the force on geom2 in N (geom1 takes -force_N).
        stable_step: (n,) s, each contact's stiffness-limited step (of its
            normal law and its friction, :mod:`mbsim.effects.contact_law`).
    """

    geom1: tuple[str, ...]
    geom2: tuple[str, ...]
    pos_N: np.ndarray
    normal_N: np.ndarray
    depth: np.ndarray
    normal_force: np.ndarray
    force_N: np.ndarray
    stable_step: np.ndarray


class CompliantContact(Model):
    """Compliant contact between the geoms of a scene's vehicle (module docstring).

    Run it in the scene's dynamics task: ``scene.add_model_to_dynamics_task(contact)``.
    Constructing it adds one force-torque actuator per colliding moving body
    (named ``{name}_{body}``), at the body's origin.

    Args:
        scene: The scene whose vehicle's geoms collide.
        name: Model name.
        stiffness: Default k (N/m^p), > 0.
        exponent: Default p (-), >= 1.
        damping: Default Hunt-Crossley damping factor d (s/m), >= 0.
        friction: Default mu (-), >= 0.
        slip_velocity: Default v_eps (m/s), > 0.

    Per pair of geoms: :meth:`set_pair_parameters`. Choosing the values:
    :mod:`mbsim.effects.contact_law`.
    """

    def __init__(self, scene: Scene, name: str = "contact", *,
                 stiffness: float = ContactParameters.stiffness,
                 exponent: float = ContactParameters.exponent,
                 damping: float = ContactParameters.damping,
                 friction: float = ContactParameters.friction,
                 slip_velocity: float = ContactParameters.slip_velocity) -> None:
        super().__init__(name)
        self.scene = scene
        self.default_parameters = ContactParameters.checked(
            f"{self.name} (defaults)", stiffness, exponent, damping, friction, slip_velocity)
        self._world = CollisionWorld(scene.vehicle)
        if len(self._world.bodies) == 0:
            raise ConfigurationError(
                f"{self.name}: {scene.vehicle.source} has no moving body with a colliding geom "
                "(a geom with contype or conaffinity set, on a body that is not welded to "
                "the world)")
        m = scene.vehicle.mj_model
        self._geom_names = tuple(geom_name(m, g) for g in range(m.ngeom))
        names = scene.vehicle.bodies.names
        self.body_names = [names[b] for b in self._world.bodies]
        self.state_in_msgs: list[InMsg] = []
        self.mass_in_msgs: list[InMsg] = []
        self.force_out_msgs: list[ForceAtSiteMsg] = []
        self.torque_out_msgs: list[TorqueAtSiteMsg] = []
        self.actuators: list[ForceTorqueActuator] = []
        for i, body_name in enumerate(self.body_names):
            body = scene.get_body(body_name)
            state_in = InMsg(FrameStateMsg, self, f"state_in_msgs[{i}]")
            state_in.subscribe_to(body.get_origin().state_out_msg)
            mass_in = InMsg(MassPropertiesMsg, self, f"mass_in_msgs[{i}]")
            mass_in.subscribe_to(body.mass_properties_out_msg)
            force = ForceAtSiteMsg(f"{self.name}.force_out_msgs[{i}] ({body_name})")
            torque = TorqueAtSiteMsg(f"{self.name}.torque_out_msgs[{i}] ({body_name})")
            act = scene.add_force_torque_actuator(f"{self.name}_{body_name}", body.get_origin())
            act.force_in_msg.subscribe_to(force)
            act.torque_in_msg.subscribe_to(torque)
            self.state_in_msgs.append(state_in)
            self.mass_in_msgs.append(mass_in)
            self.force_out_msgs.append(force)
            self.torque_out_msgs.append(torque)
            self.actuators.append(act)
        # Parameters per (geom1, geom2) pair of the vehicle: an index into _params.
        self._params = [self.default_parameters]
        self._pair_index = np.zeros((m.ngeom, m.ngeom), dtype=np.int32)
        self._table = self._param_table()
        self._version = -1
        self._min_step = math.inf
        self._warned = False
        self._started = False  # the first evaluation of a run has been checked for overlaps
        nb = len(self.body_names)
        self._state = np.zeros((nb, 12))  # the frame states, gathered by pose_bodies
        self._mass = np.zeros((nb, 13))  # mass, c_B, I_B
        self._hits = np.zeros((0, 2), dtype=np.int64)  # grown to MuJoCo's contact count
        self._hit_real = np.zeros((0, 12))
        self._n_hit = -1  # contacts in overlap at the last evaluation; -1: none yet

    # -- configuration -------------------------------------------------------------
    def set_pair_parameters(self, geom1: str, geom2: str, *, stiffness: float | None = None,
                            exponent: float | None = None, damping: float | None = None,
                            friction: float | None = None, slip_velocity: float | None = None
                            ) -> ContactParameters:
        """The law's parameters for the geoms named ``geom1`` and ``geom2`` (either
        order); a parameter not given keeps the model's default. Units: as the
        constructor's. Returns the pair's parameters. Refused for geoms that never
        touch (filtered out as MuJoCo would, or both static)."""
        ids = []
        for geom in (geom1, geom2):
            if geom not in self._geom_names:
                raise unknown_name("geom", geom, [n for n in self._geom_names
                                                  if not n.startswith("#")])
            ids.append(self._geom_names.index(geom))
        g1, g2 = ids
        reason = self._world.why_not_colliding(g1, g2)
        if reason is not None:
            raise ConfigurationError(f"{self.name}: geoms {geom1!r} and {geom2!r} never touch "
                                     f"({reason}); their parameters would have no effect")
        d = self.default_parameters
        params = ContactParameters.checked(
            f"{self.name} pair ({geom1!r}, {geom2!r})",
            d.stiffness if stiffness is None else stiffness,
            d.exponent if exponent is None else exponent,
            d.damping if damping is None else damping,
            d.friction if friction is None else friction,
            d.slip_velocity if slip_velocity is None else slip_velocity)
        self._params.append(params)
        self._pair_index[g1, g2] = self._pair_index[g2, g1] = len(self._params) - 1
        self._table = self._param_table()
        return params

    def _param_table(self) -> np.ndarray:
        """(n_params, 5): stiffness, exponent, damping, friction, slip_velocity per set."""
        return np.array([[p.stiffness, p.exponent, p.damping, p.friction, p.slip_velocity]
                         for p in self._params])

    # -- reports -------------------------------------------------------------------
    @property
    def stiffness_limited_step(self) -> float:
        """The smallest ``2 / |lambda|_max`` (s) of the contacts evaluated since
        ``reset`` (inf before the first contact): the largest step an explicit
        integrator takes stably through them (:mod:`mbsim.effects.contact_law`)."""
        return self._min_step

    @property
    def points(self) -> ContactPoints:
        """The contacts of the last evaluation (at a tick: of the accepted state)."""
        if self._n_hit < 0:
            raise ConfigurationError(f"{self.name} has not been evaluated yet: run or "
                                     "initialize the simulation first")
        n, names = self._n_hit, self._geom_names
        hits, real = self._hits[:n], self._hit_real[:n].copy()
        return ContactPoints(tuple(names[g] for g in hits[:, 0]),
                             tuple(names[g] for g in hits[:, 1]),
                             real[:, 0:3], real[:, 3:6], real[:, 6], real[:, 7], real[:, 8:11],
                             real[:, 11])

    def compiled_update(self) -> PythonOnly:
        """Contact is not fused into compiled programs: between its two compiled
        kernels (the poses; the law and the wrenches) it calls MuJoCo's collision
        detection (``mj_kinematics``, ``mj_collision`` on the private model) from
        Python, at every evaluation."""
        return PythonOnly(
            f"contact detection is MuJoCo's mj_collision on a private model of "
            f"{len(self.body_names)} bodies, called from Python between the model's two "
            "compiled kernels (the poses; the law and the wrenches); its stiffness-limited "
            "step is warned of when contact begins (stiffness_limited_step)")

    # -- evaluation ----------------------------------------------------------------
    def _rebind(self) -> None:
        for inp in self.state_in_msgs:
            inp.require_written()
        self._slots = slots = KernelSlots(
            {"state": MessageGroup("*", self.state_in_msgs),
             "mass": MessageGroup("*", self.mass_in_msgs)},
            {"force": MessageGroup("force_S", self.force_out_msgs),
             "torque": MessageGroup("torque_S", self.torque_out_msgs)})
        self._out_slots = (slots.starts["force"], slots.starts["torque"], slots.times["force"],
                           slots.times["torque"])
        self._version = wiring_version()

    def reset(self, t: float) -> None:
        # The frame states may not be published yet: only zero the outputs.
        for msgs, field in ((self.force_out_msgs, "force_S"), (self.torque_out_msgs, "torque_S")):
            for msg in msgs:
                getattr(msg.payload, field)[...] = 0.0
                msg.stamp(t)
        self._version = -1
        self._min_step = math.inf
        self._warned = False
        self._started = False
        self._n_hit = -1

    def update(self, t: float) -> None:
        if self._version != wiring_version():
            self._rebind()
        slots, world = self._slots, self._world
        if slots.needs_pull:
            slots.pull()
        pose_bodies(slots.array, slots.starts["state"], slots.starts["mass"], self._state,
                    self._mass, world.data.qpos)
        R_NB, c = world.collide()
        dist = c.dist
        if len(self._hits) < len(dist):
            self._hits = np.zeros((2 * len(dist), 2), dtype=np.int64)
            self._hit_real = np.zeros((2 * len(dist), 12))
        self._n_hit, h = contact_wrenches(
            self._state, R_NB, self._mass, c.geom, c.pos, c.frame, dist, world.geom_of,
            world.slot_of, self._pair_index, self._table, self._hits, self._hit_real,
            slots.array, *self._out_slots, t)
        if slots.needs_push:
            slots.push()
        if h < self._min_step:
            self._min_step = h
        if not self._started:
            self._started = True
            self._warn_overlaps()
        if self._n_hit and not self._warned:
            self._warned = True
            self._warn_step(h)

    def _warn_overlaps(self) -> None:
        """Warn, at the first evaluation of a run, of geoms that start deep in each
        other (by over a tenth of the smaller one's bounding radius): most likely
        parts of the vehicle that are not meant to touch, which the law would
        push apart with a large force."""
        m = self.scene.vehicle.mj_model
        n = self._n_hit
        g1, g2 = self._hits[:n, 0], self._hits[:n, 1]
        size = np.where(m.geom_rbound > 0.0, m.geom_rbound, np.inf)  # a plane's is 0
        deep = self._hit_real[:n, 6] > 0.1 * np.minimum(size[g1], size[g2])
        names, bodies = self._geom_names, self.scene.vehicle.bodies.names
        pairs = {(int(a), int(b)): float(d) for a, b, d in zip(g1[deep], g2[deep],
                                                               self._hit_real[:n, 6][deep])}
        for (a, b), depth in pairs.items():
            ba, bb = bodies[m.geom_bodyid[a]], bodies[m.geom_bodyid[b]]
            warnings.warn(
                f"{self.name}: geoms {names[a]!r} (body {ba!r}) and {names[b]!r} (body {bb!r}) "
                f"overlap by {depth:.3g} m at the start; if they are not meant to touch, give "
                f"one contype=\"0\" conaffinity=\"0\" or add <exclude body1=\"{ba}\" "
                f"body2=\"{bb}\"/> to the file's <contact>", ContactOverlapWarning,
                stacklevel=3)

    def _warn_step(self, h: float) -> None:
        """Warn, at the first contact of a run, of the step it needs."""
        integrator = self.scene.integrator
        kind = type(integrator).__name__
        if integrator.adaptive:
            warnings.warn(
                f"{self.name}: contact began; while it lasts the stiffness-limited step "
                f"2/|lambda| = {h:.3g} s bounds {kind}'s adaptive step (choosing the "
                "parameters: mbsim.effects.contact_law)", ContactStiffnessWarning, stacklevel=2)
        elif integrator.max_step is None or integrator.max_step > h:
            given = ("no max_step (one step per task interval)" if integrator.max_step is None
                     else f"max_step = {integrator.max_step:.3g} s")
            warnings.warn(
                f"{self.name}: contact began with a stiffness-limited step 2/|lambda| = "
                f"{h:.3g} s, and {kind} has {given}: give it max_step well below {h:.3g} s "
                "(10-20 steps per contact duration), or soften the contact (mbsim.effects."
                "contact_law)", ContactStiffnessWarning, stacklevel=2)

    def __repr__(self) -> str:
        return f"<CompliantContact {self.name!r} bodies={self.body_names}>"
