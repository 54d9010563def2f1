"""N-body gravity on many bodies: the paper's Listing 5.

``NBodyGravity`` applies m a(r) at the centre of mass of every target body,
where a is the sum of the accelerations of all sources. The inertial frame N
is centred on the central body; a non-central source S at r_SN_N (e.g. the Sun
from an ephemeris) accelerates the target by a_S(r - r_S) and the frame's
origin by a_S(-r_S), and only the difference (the tidal, or indirect, term)
acts in N:

    a_P = a_central(r_PN) + sum_S [ a_S(r_PN - r_SN) - a_S(-r_SN) ]

Because gravity acts on each body separately, gravity gradient torques on
extended vehicles emerge without a separate model.

Inputs per target (added by ``add_gravity_target``): the CoM frame state
(``target_state_in_msgs[i]``, FrameStateMsg) and the body's mass properties
(``target_mass_in_msgs[i]``, MassPropertiesMsg). Output per target:
``force_out_msgs[i]`` (InertialForceAtSiteMsg, N, inertial components: gravity
is computed in N, so it is not rotated into the body frame and back), to which
a scene inertial force actuator at the CoM is subscribed. The model never
touches a backend; all targets are processed by array operations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from mbsim.compiled.interpreter import OP_POINT_MASS_GRAVITY, OP_ZONAL_GRAVITY
from mbsim.compiled.planner import CompiledUpdate, PythonOnly
from mbsim.compiled.scene_kernels import point_mass_forces, zonal_forces
from mbsim.effects.gravity_models import PointMassGravityModel, ZonalHarmonicsGravityModel
from mbsim.errors import ConfigurationError
from mbsim.messages import (
    FrameStateMsg,
    InertialForceAtSiteMsg,
    InMsg,
    KernelSlots,
    MassPropertiesMsg,
    MessageGroup,
)
from mbsim.model import Model

if TYPE_CHECKING:
    from mbsim.actuators import InertialForceActuator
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


class NBodyGravity(Model):
    """Point-mass or harmonic gravity from several sources on many bodies.

    Run it in the scene's dynamics task: ``scene.add_model_to_dynamics_task(gravity)``.
    """

    def __init__(self, name: str = "gravity") -> None:
        super().__init__(name)
        self._sources: list[_Source] = []
        self.target_names: list[str] = []
        self.target_state_in_msgs: list[InMsg] = []
        self.target_mass_in_msgs: list[InMsg] = []
        self.force_out_msgs: list[InertialForceAtSiteMsg] = []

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
        self._sources.append(_Source(name, model, position))

    def add_gravity_target(self, name: str, body: Body) -> InertialForceActuator:
        """Apply gravity at ``body``'s centre of mass; returns the scene force actuator."""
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
        # Listing 5's case, one point-mass central body, is one compiled call
        # from the target messages to the force messages; so is one zonal body.
        only = self._sources[0].model if len(self._sources) == 1 else None
        self._point_mass = only if type(only) is PointMassGravityModel else None
        self._zonal = only if type(only) is ZonalHarmonicsGravityModel else None
        self._slots = s = KernelSlots({"r": self._r, "mass": self._mass}, {"force": self._force})
        self._point_args = (s.starts["r"], s.starts["mass"], s.starts["force"], s.times["force"])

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
        for inp in self.target_state_in_msgs:
            cu.field(inp, "r_BN_N")
        for inp in self.target_mass_in_msgs:
            cu.field(inp, "mass")
        for msg in self.force_out_msgs:
            cu.field(msg, "force_N")
        for msg in self.force_out_msgs:
            cu.stamp(msg)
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
            elif zonal is not None:
                zonal_forces(zonal.kernel_params(), slots.array, *self._point_args, t)
            if slots.needs_push:
                slots.push()
            return
        F_N = self._F_N
        F_N[:] = self.acceleration(t, self._r.gather())
        np.multiply(F_N, self._mass.gather()[:, None], out=F_N)
        self._force.scatter(F_N, t)
