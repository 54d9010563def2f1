r"""Reaction-wheel momentum unloading with magnetorquer rods (the peer's
``mtbMomentumManagementSimple`` with ``torque2Dipole`` and ``dipoleMapping``).

With the wheels' momentum :math:`\mathbf h_B = \sum_i \hat{\mathbf g}_{s,i} J_{s,i}
\Omega_i` and the measured field :math:`\mathbf B_B`, the desired torque is
:math:`\boldsymbol\tau_d = -K\,\mathbf h_B`; the dipole

.. math:: \mathbf m_B = \frac{\mathbf B_B \times \boldsymbol\tau_d}{|\mathbf B_B|^2},
          \qquad \mathbf m_B \times \mathbf B_B = \boldsymbol\tau_d - \hat{\mathbf B}
          (\hat{\mathbf B}\cdot\boldsymbol\tau_d)

delivers its part across the field (no dipole torques along it). The attitude
controller holds the attitude against this torque, so the wheels give the
momentum up: :math:`\dot{\mathbf h}_B \approx -K\,\mathbf h_\perp`. The rods'
commands are the least-squares ``pinv(axes_B) m_B``, scaled down together when
one exceeds its limit (the direction of the dipole is kept).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mbsim.errors import ConfigurationError, NonFiniteError
from mbsim.fsw import _checks
from mbsim.fsw.messages import MtbCmdMsg, RWSpeedMsg
from mbsim.messages import InMsg
from mbsim.model import Model
from mbsim.sensors.magnetometer import TamSensorMsg

__all__ = ["MtbMomentumManagement"]


class MtbMomentumManagement(Model):
    """Wheel momentum unloading by torque rods (module docstring for the law).

    Inputs: ``rw_speeds_in_msg`` (RWSpeedMsg.of(n_wheels)): wheel speeds Omega
    (rad/s); ``tam_in_msg`` (TamSensorMsg): measured field B_B (T). Output:
    ``dipole_cmd_out_msg`` (MtbCmdMsg.of(n_rods)): rod dipoles (A m^2), zero
    until the first update.

    Args:
        K: Unloading gain (1/s), > 0.
        Gs_B: (3, n_wheels) wheel spin axes (columns, body axes).
        Js: Wheel spin inertias (kg m^2), > 0, scalar or (n_wheels,).
        axes_B: (3, n_rods) rod axes (columns, body axes), spanning 3-space.
        m_max: Rod dipole limits (A m^2), > 0, scalar or (n_rods,).
        name: Model name.
    """

    def __init__(self, K: float, Gs_B: ArrayLike, Js: ArrayLike, axes_B: ArrayLike,
                 m_max: ArrayLike, name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        self.K = _checks.scalar(owner, "K", K, positive=True)
        self.Gs_B = _checks.unit_vectors(owner, "Gs_B", Gs_B, what="wheel")
        self.axes_B = _checks.unit_vectors(owner, "axes_B", axes_B, what="rod")
        n_w, n_r = self.Gs_B.shape[1], self.axes_B.shape[1]
        self.Js = _checks.array(owner, "Js", Js, (n_w,), broadcast=True, positive=True)
        if np.linalg.matrix_rank(self.axes_B) < 3:
            raise ConfigurationError(f"{owner}: axes_B must span three dimensions, got "
                                     f"{self.axes_B.tolist()}")
        self._map = np.linalg.pinv(self.axes_B)  # (n_rods, 3)
        self.m_max = _checks.array(owner, "m_max", m_max, (n_r,), broadcast=True, positive=True)
        self.rw_speeds_in_msg = InMsg(RWSpeedMsg.of(n_w), self, "rw_speeds_in_msg")
        self.tam_in_msg = InMsg(TamSensorMsg, self, "tam_in_msg")
        self.dipole_cmd_out_msg = MtbCmdMsg.of(n_r)(f"{self.name}.dipole_cmd_out_msg")
        # No dipole before the first update (the rods read it from the start).
        self.dipole_cmd_out_msg.write(None, 0.0)

    def update(self, t: float) -> None:
        h_B = self.Gs_B @ (self.Js * self.rw_speeds_in_msg.read().wheel_speeds)
        B_B = self.tam_in_msg.read().B_B
        b2 = float(B_B @ B_B)
        if not b2 > 0.0:  # no field (or NaN): no dipole can be chosen
            raise NonFiniteError(f"{self.name}: the measured field {B_B.tolist()} T (tam_in_msg) "
                                 f"has no direction at t = {t:.9g} s", time=t, model=self.name)
        u = self._map @ (np.cross(B_B, -self.K * h_B) / b2)
        worst = float(np.max(np.abs(u) / self.m_max))
        self.dipole_cmd_out_msg.payload.dipoles[:] = u / worst if worst > 1.0 else u
        self.dipole_cmd_out_msg.stamp(t)
