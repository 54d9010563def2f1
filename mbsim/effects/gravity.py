"""N-body gravity on many bodies: the paper's Listing 5.

``NBodyGravity`` applies m a(r) at the centre of mass of every target body,
where a is the sum of the accelerations of all sources. The inertial frame N
is centred on the central body; a non-central source S at r_SN_N (e.g. the Sun
from an ephemeris) accelerates the target by a_S(r - r_S) and the frame's
origin by a_S(-r_S), and only the difference (the tidal, or indirect, term)
acts in N:

    a_P = a_central(r_PN) + sum_S [ a_S(r_PN - r_SN) - a_S(-r_SN) ]

Gravity gradient. A point force at each body's centre of mass carries the
torque *between* bodies (a dumbbell of two bodies on a bar aligns with the
local vertical) but none about a body's own centre of mass. That part, the
leading term of the field's variation over the body, is applied per target and
per source S with mu_S (``gravity_gradient=True``, the default):

    tau_B = 3 mu_S / |r|^3 (r_hat_B x I_B r_hat_B),   r = r_PN - r_SN,  r_hat_B = [BN] r / |r|

about the body's centre of mass, in body axes B, with the body's current
inertia about its centre of mass I_B (from its mass-properties message, so a
changing inertia is followed). The source's frame term a_S(-r_SN) is uniform
and adds no torque. For a zonal source only its point-mass term's gradient is
modelled (the J2 term's is J2 (R/r)^2 ~ 1e-3 of it at low Earth orbit). Switch
it off (``gravity_gradient=False``) to compare with a peer that models point
forces only, as Basilisk's MJScene ``NBodyGravity`` does.

Inputs per target (added by ``add_gravity_target``): the CoM frame state
(``target_state_in_msgs[i]``, FrameStateMsg) and the body's mass properties
(``target_mass_in_msgs[i]``, MassPropertiesMsg). Outputs per target:
``force_out_msgs[i]`` (InertialForceAtSiteMsg, N, inertial components: gravity
is computed in N, so it is not rotated into the body frame and back), to which
a scene inertial force actuator at the CoM is subscribed; with the gradient on,
``torque_out_msgs[i]`` (TorqueAtSiteMsg, N m, body axes), read by a scene
torque actuator at the CoM. The model never touches a backend; all targets are
processed by array operations.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from mbsim.compiled.interpreter import OP_POINT_MASS_GRAVITY, OP_ZONAL_GRAVITY
from mbsim.compiled.planner import CompiledUpdate, PythonOnly
from mbsim.compiled.scene_kernels import (
    add_gradient_torques,
    gradient_torques,
    point_mass_forces,
    zonal_forces,
)
from mbsim.effects.gravity_models import PointMassGravityModel, ZonalHarmonicsGravityModel
from mbsim.errors import ConfigurationError
from mbsim.messages import (
    FrameStateMsg,
    InertialForceAtSiteMsg,
    InMsg,
    KernelSlots,
    MassPropertiesMsg,
    MessageGroup,
    TorqueAtSiteMsg,
)
from mbsim.model import Model

if TYPE_CHECKING:
    from mbsim.actuators import InertialForceActuator, TorqueActuator
    from mbsim.handles import Body

__all__ = ["NBodyGravity"]


class _GravityField(Protocol):
    """What a gravity source's model needs (e.g. a ``gravity_models.GravityModel``)."""

    def acceleration(self, r_PS_N: np.ndarray) -> np.ndarray:
        """Acceleration (m/s^2), shape (n, 3), at the points r_PS_N (n, 3)."""
        ...


@dataclass
class _Source:
    name: str
    model: _GravityField
    position: Callable[[float], np.ndarray] | None  # r_SN_N(t) (3,); None: the central body
    mu: float  # m^3/s^2, for the gravity gradient (NaN when it is off and the model has none)


class NBodyGravity(Model):
    """Point-mass or harmonic gravity from several sources on many bodies.

    Run it in the scene's dynamics task: ``scene.add_model_to_dynamics_task(gravity)``.

    Args:
        name: Model name.
        gravity_gradient: Whether each target also gets the gravity-gradient
            torque about its centre of mass (module docstring); then every source
            needs its gravitational parameter as ``model.mu`` (m^3/s^2).
    """

    def __init__(self, name: str = "gravity", *, gravity_gradient: bool = True) -> None:
        super().__init__(name)
        if not isinstance(gravity_gradient, bool):
            raise ConfigurationError(f"{name}: gravity_gradient must be True or False, "
                                     f"got {gravity_gradient!r}")
        self._gradient = gravity_gradient
        self._sources: list[_Source] = []
        self.target_names: list[str] = []
        self.target_state_in_msgs: list[InMsg] = []
        self.target_mass_in_msgs: list[InMsg] = []
        self.force_out_msgs: list[InertialForceAtSiteMsg] = []
        self.torque_out_msgs: list[TorqueAtSiteMsg] = []
        self.torque_actuators: list[TorqueActuator] = []

    @property
    def gravity_gradient(self) -> bool:
        """Whether the gravity-gradient torques are applied (fixed at construction:
        the torque actuators are made with the targets)."""
        return self._gradient

    def add_gravity_source(self, name: str, model: _GravityField, is_central_body: bool = False,
                           position: Callable[[float], np.ndarray] | None = None) -> None:
        """Add a source. The central body sits at N's origin; any other source
        needs ``position(t) -> r_SN_N`` (m, shape (3,)), e.g. from an ephemeris."""
        if not hasattr(model, "acceleration"):
            raise ConfigurationError(
                f"gravity source {name!r}: the model needs an "
                "acceleration(r_PS_N) method (see mbsim.effects.gravity_models)")
        if any(s.name == name for s in self._sources):
            raise ConfigurationError(f"{self.name} has a gravity source named {name!r} already")
        if is_central_body:
            if any(s.position is None for s in self._sources):
                raise ConfigurationError(f"{self.name}: only one source can be the central body")
            if position is not None:
                raise ConfigurationError(f"gravity source {name!r}: the central body is at N's "
                                         "origin; do not give it a position")
        elif position is None:
            raise ConfigurationError(f"gravity source {name!r} is not the central body: give "
                                     "position=callable(t) -> r_SN_N")
        mu = getattr(model, "mu", None)
        if self._gradient and not (isinstance(mu, (int, float)) and 0.0 < mu < math.inf):
            raise ConfigurationError(
                f"gravity source {name!r}: the gravity-gradient torque needs the source's "
                f"gravitational parameter as model.mu (m^3/s^2, > 0), got {mu!r}; give the "
                f"model a mu, or build NBodyGravity(gravity_gradient=False)")
        self._sources.append(_Source(name, model, position,
                                     float(mu) if mu is not None else math.nan))

    def add_gravity_target(self, name: str, body: Body) -> InertialForceActuator:
        """Apply gravity at ``body``'s centre of mass; returns the scene force actuator.

        With the gravity gradient on, the torque about the centre of mass goes to
        a scene torque actuator ``torque_actuators[i]`` too."""
        if name in self.target_names:
            raise ConfigurationError(f"{self.name} has a gravity target named {name!r} already")
        i = len(self.target_names)
        com = body.get_center_of_mass()
        state_in = InMsg(FrameStateMsg, self, f"target_state_in_msgs[{i}]")
        state_in.subscribe_to(com.state_out_msg)
        mass_in = InMsg(MassPropertiesMsg, self, f"target_mass_in_msgs[{i}]")
        mass_in.subscribe_to(body.mass_properties_out_msg)
        force_out = InertialForceAtSiteMsg(f"{self.name}.{name}.force_out_msg")
        act = body.scene.add_inertial_force_actuator(f"{self.name}_{name}", com)
        act.force_in_msg.subscribe_to(force_out)
        if self._gradient:
            torque_out = TorqueAtSiteMsg(f"{self.name}.{name}.torque_out_msg")
            torque_act = body.scene.add_torque_actuator(f"{self.name}_{name}_gradient", com)
            torque_act.torque_in_msg.subscribe_to(torque_out)
            self.torque_out_msgs.append(torque_out)
            self.torque_actuators.append(torque_act)
        self.target_names.append(name)
        self.target_state_in_msgs.append(state_in)
        self.target_mass_in_msgs.append(mass_in)
        self.force_out_msgs.append(force_out)
        return act

    def reset(self, t: float) -> None:
        if not self._sources:
            raise ConfigurationError(f"{self.name} has no gravity source: add_gravity_source(...)")
        self._r = MessageGroup("r_BN_N", self.target_state_in_msgs)
        self._mass = MessageGroup("mass", self.target_mass_in_msgs)
        self._force = MessageGroup("force_N", self.force_out_msgs)
        self._F_N = np.zeros((len(self.force_out_msgs), 3))
        self._sigma = MessageGroup("sigma_BN", self.target_state_in_msgs)
        self._inertia = MessageGroup("I_B", self.target_mass_in_msgs)
        self._torque = MessageGroup("torque_S", self.torque_out_msgs)
        self._tau_B = np.zeros((len(self.torque_out_msgs), 3))
        # Listing 5's case, one point-mass central body, is one compiled call
        # from the target messages to the force messages; so is one zonal body.
        only = self._sources[0].model if len(self._sources) == 1 else None
        self._point_mass = only if type(only) is PointMassGravityModel else None
        self._zonal = only if type(only) is ZonalHarmonicsGravityModel else None
        groups = {"r": self._r, "mass": self._mass}
        if self._gradient:
            groups.update(sigma=self._sigma, inertia=self._inertia)
        self._slots = s = KernelSlots(groups, {"force": self._force, "torque": self._torque})
        self._point_args = (s.starts["r"], s.starts["mass"], s.starts["force"], s.times["force"])
        none = np.zeros(0, dtype=np.int64)  # no gradient: no targets' attitudes or inertias
        self._gradient_args = (s.starts["r"], s.starts.get("sigma", none),
                               s.starts.get("inertia", none), s.starts["torque"],
                               s.times["torque"])

    def compiled_update(self) -> CompiledUpdate | PythonOnly:
        """One point-mass (Listing 5) or zonal source; several sources run in Python."""
        if not self.force_out_msgs:
            return PythonOnly("it has no gravity targets")
        point_mass, zonal = self._point_mass, self._zonal
        if point_mass is None and zonal is None:
            return PythonOnly("it has several gravity sources, or one that is neither "
                              "point-mass nor zonal; one such source is compiled")
        op = OP_POINT_MASS_GRAVITY if point_mass is not None else OP_ZONAL_GRAVITY
        cu = CompiledUpdate(op, self).int(len(self.force_out_msgs))
        # The layout's two parts (interpreter docs): the forces, then the gradient
        # flag and, if it is set, the torques. Each part: inputs, outputs, write times.
        parts: list[list[tuple[list, str]]] = [
            [(self.target_state_in_msgs, "r_BN_N"), (self.target_mass_in_msgs, "mass"),
             (self.force_out_msgs, "force_N")]]
        if self._gradient:
            parts.append([(self.target_state_in_msgs, "sigma_BN"),
                          (self.target_mass_in_msgs, "I_B"), (self.torque_out_msgs, "torque_S")])
        for k, part in enumerate(parts):
            if k:
                cu.int(1)
            for messages, field in part:
                for msg in messages:
                    cu.field(msg, field)
            for out in part[-1][0]:
                cu.stamp(out)
        if not self._gradient:
            cu.int(0)
        if point_mass is not None:
            return cu.floats(point_mass.mu)
        if zonal is None:  # excluded above: one of the two is set
            raise RuntimeError(f"{self.name}: no compiled gravity source")
        return cu.floats(zonal.kernel_params())

    def acceleration(self, t: float, r_PN_N: np.ndarray) -> np.ndarray:
        """Gravitational acceleration (m/s^2) in N at points r_PN_N (n, 3)."""
        if len(self._sources) == 1:  # the common case: one central body, no copy
            return self._sources[0].model.acceleration(r_PN_N)
        a = np.zeros_like(r_PN_N)
        for s in self._sources:
            if s.position is None:
                a += s.model.acceleration(r_PN_N)
            else:
                r_SN = np.asarray(s.position(t), dtype=float).reshape(1, 3)
                a += s.model.acceleration(r_PN_N - r_SN)
                a -= s.model.acceleration(-r_SN)
        return a

    def update(self, t: float) -> None:
        if not self.force_out_msgs:
            return
        point_mass, zonal = self._point_mass, self._zonal
        if point_mass is not None or zonal is not None:
            slots = self._slots
            if slots.needs_pull:
                slots.pull()
            if point_mass is not None:
                point_mass_forces(point_mass.mu, slots.array, *self._point_args, t)
                mu = point_mass.mu
            elif zonal is not None:
                zonal_forces(zonal.kernel_params(), slots.array, *self._point_args, t)
                mu = zonal.mu
            if self._gradient:
                gradient_torques(mu, slots.array, *self._gradient_args, t)
            if slots.needs_push:
                slots.push()
            return
        F_N = self._F_N
        r_PN_N = self._r.gather()
        F_N[:] = self.acceleration(t, r_PN_N)
        np.multiply(F_N, self._mass.gather()[:, None], out=F_N)
        self._force.scatter(F_N, t)
        if self._gradient:
            self._scatter_gradient_torques(t, r_PN_N)

    def _scatter_gradient_torques(self, t: float, r_PN_N: np.ndarray) -> None:
        """Every source's gravity-gradient torque on every target (several sources)."""
        tau_B = self._tau_B
        tau_B[:] = 0.0
        sigma_BN = np.ascontiguousarray(self._sigma.gather())
        J = np.ascontiguousarray(self._inertia.gather().reshape(-1, 9))
        for s in self._sources:
            r_PS = r_PN_N
            if s.position is not None:
                r_PS = r_PN_N - np.asarray(s.position(t), dtype=float).reshape(1, 3)
            add_gradient_torques(s.mu, np.ascontiguousarray(r_PS), sigma_BN, J, tau_B)
        self._torque.scatter(tau_B, t)
