r"""Aerodynamic drag on cannonball (sphere-like) targets.

One :class:`CannonballDrag` model handles any number of targets (bodies or
frames) with array operations: per evaluation it gathers every target's
position, velocity and attitude with one :class:`~mbsim.messages.MessageGroup`
operation per field, computes all forces as (n, 3) arrays and scatters them
to the targets' force messages, with no Python loop over targets.
"""

from __future__ import annotations

import numpy as np

from mbsim.effects.atmosphere import AtmosphereModel
from mbsim.effects.gravity_models import (
    OMEGA_EARTH,
    _cross_rows,
    _nonnegative,
    _rotate_N_to_B,
    _unit_vector3,
)
from mbsim.effects.stochastic import ScalarSignalMsg
from mbsim.errors import ConfigurationError
from mbsim.messages import ForceAtSiteMsg, FrameStateMsg, InMsg, MessageGroup, wiring_version
from mbsim.model import Model

__all__ = ["CannonballDrag", "OMEGA_EARTH"]


class CannonballDrag(Model):
    r"""Cannonball drag on many targets.

    For each target i (a frame B, typically a body's centre-of-mass frame):

    .. math:: \mathbf F_{N} = -\tfrac12\,\rho(\mathbf r)\,C_D A\,|\mathbf v_{rel}|\,\mathbf v_{rel},
              \qquad \mathbf F_{B} = [BN]\,\mathbf F_{N}

    with :math:`\mathbf r = \mathbf r_{BN} - \mathbf r_{PN}` the position
    relative to the planet P and the velocity relative to the atmosphere

    .. math:: \mathbf v_{rel} = \mathbf v_{BN} - \mathbf v_{PN}
              - \boldsymbol\omega_P \times \mathbf r

    where :math:`\boldsymbol\omega_P = \omega_P \hat{\mathbf k}` when the
    atmosphere co-rotates with the planet (``co_rotating=True``), else zero.
    The force acts at the target frame's origin; ``[BN]`` comes from the
    target's ``sigma_BN``. Attitude-independent area (a cannonball): for
    attitude-dependent drag use flat-plate facets (not provided yet).

    Inputs:
        ``state_in_msgs[i]`` (FrameStateMsg): the target's frame state; the
            force is applied at this frame's origin, in its axes.
        ``planet_state_in_msg`` (FrameStateMsg, optional): the planet's
            position ``r_BN_N`` (m) and velocity ``v_BN_N`` (m/s) in N; unlinked,
            the planet is at N's origin, at rest.
        ``density_scale_in_msg`` (ScalarSignalMsg, optional): a factor (-) on the
            atmosphere's density, e.g. an
            :class:`~mbsim.effects.stochastic.OrnsteinUhlenbeckProcess` around 1
            (the peer's ``stochasticAtmDensity``); unlinked, the factor is 1.
    Outputs:
        ``force_out_msgs[i]`` (ForceAtSiteMsg): drag force (N) in the target
            frame's axes, to be read by a scene force actuator on that frame.

    Args:
        atmosphere: Density model, e.g. :class:`~mbsim.effects.atmosphere.ExponentialAtmosphere`.
        name: Model name.
        co_rotating: Whether the atmosphere rotates with the planet.
        omega_planet: Planet rotation rate (rad/s), >= 0; Earth's by default.
        pole_N: Planet rotation axis in N components (-, normalised here).

    Example::

        drag = CannonballDrag(ExponentialAtmosphere(3.7e-12, 400e3, 58.5e3))
        i = drag.add_target(cd=2.2, area=4.0, state_msg=hub.get_center_of_mass().state_out_msg)
        act = scene.add_force_actuator("drag", hub.get_center_of_mass())
        act.force_in_msg.subscribe_to(drag.force_out_msgs[i])
        scene.add_model_to_dynamics_task(drag)
    """

    def __init__(self, atmosphere: AtmosphereModel, name: str | None = None, *,
                 co_rotating: bool = True, omega_planet: float = OMEGA_EARTH,
                 pole_N: tuple[float, float, float] = (0.0, 0.0, 1.0)) -> None:
        super().__init__(name)
        if not callable(getattr(atmosphere, "density", None)):
            raise ConfigurationError(
                f"atmosphere must be a density model with a density(r_N) method "
                f"(e.g. ExponentialAtmosphere), got {type(atmosphere).__name__}")
        self.atmosphere = atmosphere
        self.co_rotating = bool(co_rotating)
        self.omega_planet = _nonnegative("omega_planet", omega_planet)
        self.pole_N = _unit_vector3("pole_N", pole_N)
        self._omega_N = self.omega_planet * self.pole_N
        self.planet_state_in_msg = InMsg(FrameStateMsg, self, "planet_state_in_msg", optional=True)
        self.density_scale_in_msg = InMsg(ScalarSignalMsg, self, "density_scale_in_msg",
                                          optional=True)
        self.state_in_msgs: list[InMsg] = []
        self.force_out_msgs: list[ForceAtSiteMsg] = []
        self._cd_area = np.zeros(0)  # C_D A per target (m^2)
        self._version = -1  # wiring version the gather plans were built for

    # -- configuration -------------------------------------------------------------
    def add_target(self, cd: float, area: float, state_msg: FrameStateMsg | None = None,
                   name: str | None = None) -> int:
        """Add a target; returns its index i into ``state_in_msgs``/``force_out_msgs``.

        Args:
            cd: Drag coefficient C_D (-), >= 0 (2.0-2.4 for satellites in free
                molecular flow).
            area: Reference (projected) area A (m^2), >= 0.
            state_msg: If given, ``state_in_msgs[i]`` is subscribed to it.
            name: Label of the target in message names (default ``target{i}``).
        """
        i = len(self.state_in_msgs)
        cd = _nonnegative("cd", cd)
        area = _nonnegative("area", area)
        label = name or f"target{i}"
        inp = InMsg(FrameStateMsg, self, f"state_in_msgs[{i}]")
        if state_msg is not None:
            inp.subscribe_to(state_msg)
        self.state_in_msgs.append(inp)
        out = ForceAtSiteMsg(f"{self.name}.force_out_msgs[{i}] ({label})")
        out.write(None, 0.0)  # zero force until the first evaluation
        self.force_out_msgs.append(out)
        self._cd_area = np.append(self._cd_area, cd * area)
        self._version = -1
        return i

    # -- evaluation --------------------------------------------------------------
    def _rebind(self) -> None:
        """Resolve the gather/scatter plans (after wiring changes; not per evaluation)."""
        for inp in self.state_in_msgs:
            inp.require_written()
        self._r = MessageGroup("r_BN_N", self.state_in_msgs)
        self._v = MessageGroup("v_BN_N", self.state_in_msgs)
        self._sigma = MessageGroup("sigma_BN", self.state_in_msgs)
        self._force = MessageGroup("force_S", self.force_out_msgs)
        self._version = wiring_version()

    def reset(self, t: float) -> None:
        # Inputs (the scene's frame states) may not be published yet: only zero the outputs.
        for out in self.force_out_msgs:
            out.payload.force_S[...] = 0.0
            out.stamp(t)
        self._version = -1

    def update(self, t: float) -> None:
        if not self.state_in_msgs:
            return
        if self._version != wiring_version():
            self._rebind()
        r = self._r.gather()
        v = self._v.gather()
        if self.planet_state_in_msg.is_linked():
            planet = self.planet_state_in_msg.read()
            r = r - planet.r_BN_N
            v = v - planet.v_BN_N
        if self.co_rotating and self.omega_planet > 0.0:
            v = v - _cross_rows(self._omega_N, r)
        rho = self.atmosphere.density(r)
        if self.density_scale_in_msg.is_linked():
            rho = rho * self.density_scale_in_msg.read().value
        speed = np.sqrt(np.einsum("ij,ij->i", v, v))
        force_N = (-0.5 * rho * speed * self._cd_area)[:, None] * v
        self._force.scatter(_rotate_N_to_B(self._sigma.gather(), force_N), t)

    def __repr__(self) -> str:
        return f"<CannonballDrag {self.name!r} targets={len(self.state_in_msgs)}>"
