"""A propellant tank whose mass drains at the flow its consumers report.

The tank owns the propellant mass m_p as a continuous state (run it in the
scene's dynamics task), dm_p/dt = -sum_k mdot_k over its ``mass_flow_in_msgs``
(MassFlowMsg, kg/s, e.g. from :class:`mbsim.effects.Thruster`), clamped at an
empty tank. It publishes the mass properties of the body that carries it
(``mass_properties_out_msg``, MassPropertiesMsg, body frame B), to which the
body's ``mass_properties_in_msg`` is subscribed:

    m   = m_dry + m_p
    c_B = (m_dry c_dry + m_p c_tank) / m
    I_B = I_dry + m_dry [c_dry - c]x^T [c_dry - c]x            (parallel axis)
          + (m_p / m_p0) I_p0 + m_p [c_tank - c]x^T [c_tank - c]x

with the propellant's own inertia I_p0 (about the tank centre) scaling with
its mass (uniform depletion). Inertias are about the respective CoM, B axes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mbsim.attitude import skew
from mbsim.effects.thruster import MassFlowMsg
from mbsim.errors import ConfigurationError
from mbsim.messages import InMsg, MassPropertiesMsg
from mbsim.model import Model

__all__ = ["FuelTank"]


class FuelTank(Model):
    """Propellant tank on a body.

    Args:
        dry_mass: body mass without propellant (kg, > 0).
        dry_com_B: dry CoM in the body frame (m).
        dry_inertia_B: dry inertia about the dry CoM, body axes (kg m^2).
        propellant_mass: initial propellant m_p0 (kg, > 0).
        tank_position_B: centre of the propellant in the body frame (m).
        propellant_inertia_B: propellant inertia about its centre at m_p0 (kg m^2).
    """

    def __init__(self, dry_mass: float, propellant_mass: float,
                 dry_com_B: ArrayLike = (0.0, 0.0, 0.0),
                 dry_inertia_B: ArrayLike = ((0.0, 0.0, 0.0),) * 3,
                 tank_position_B: ArrayLike = (0.0, 0.0, 0.0),
                 propellant_inertia_B: ArrayLike = ((0.0, 0.0, 0.0),) * 3,
                 name: str | None = None) -> None:
        super().__init__(name)
        for label, value in (("dry_mass", dry_mass), ("propellant_mass", propellant_mass)):
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigurationError(f"{self.name}: {label} must be > 0 kg, got {value!r}")
        self.dry_mass, self.m_p0 = float(dry_mass), float(propellant_mass)
        self.dry_com_B = self._array("dry_com_B", dry_com_B, (3,))
        self.dry_inertia_B = self._array("dry_inertia_B", dry_inertia_B, (3, 3))
        self.tank_position_B = self._array("tank_position_B", tank_position_B, (3,))
        self.propellant_inertia_B = self._array("propellant_inertia_B", propellant_inertia_B,
                                                (3, 3))
        self.propellant = self.register_state("propellant_mass", (), self.m_p0)
        self.mass_flow_in_msgs: list[InMsg] = []
        self.mass_properties_out_msg = MassPropertiesMsg(f"{self.name}.mass_properties_out_msg")
        self._publish(self.m_p0, 0.0)

    def _array(self, label: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.shape != shape or not np.all(np.isfinite(arr)):
            raise ConfigurationError(
                f"{self.name}: {label} must be a finite array of shape {shape}")
        return arr

    def add_consumer(self, mass_flow_msg: MassFlowMsg) -> None:
        """Drain the tank at the flow ``mass_flow_msg`` reports (kg/s)."""
        inp = InMsg(MassFlowMsg, self, f"mass_flow_in_msgs[{len(self.mass_flow_in_msgs)}]")
        inp.subscribe_to(mass_flow_msg)
        self.mass_flow_in_msgs.append(inp)

    def _publish(self, m_p: float, t: float) -> None:
        m = self.dry_mass + m_p
        c = (self.dry_mass * self.dry_com_B + m_p * self.tank_position_B) / m
        d_dry, d_tank = skew(self.dry_com_B - c), skew(self.tank_position_B - c)
        inertia = (self.dry_inertia_B + self.dry_mass * d_dry.T @ d_dry
                   + (m_p / self.m_p0) * self.propellant_inertia_B + m_p * d_tank.T @ d_tank)
        self.mass_properties_out_msg.write(time=t, mass=m, c_B=c, I_B=inertia)

    def update(self, t: float) -> None:
        m_p = max(float(self.propellant.value), 0.0)
        mdot = sum(float(inp.read().mdot) for inp in self.mass_flow_in_msgs)
        self.propellant.derivative[...] = -mdot if m_p > 0.0 else 0.0
        self._publish(m_p, t)
