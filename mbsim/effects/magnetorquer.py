r"""Magnetorquer rods: torque from commanded dipoles in the local magnetic field.

Rod i along the unit axis :math:`\hat{\mathbf a}_i` (body axes) holds the dipole
:math:`m_i = \mathrm{sat}(u_i, m_{max,i})` (A m^2) of its command u_i; the body gets

.. math:: \boldsymbol\tau_B = \Big(\sum_i m_i \hat{\mathbf a}_i\Big) \times [BN]\,\mathbf B_N

Run it in the scene's dynamics task with the field model that feeds it (the
torque follows the attitude within a step).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

from mbsim.compiled.interpreter import OP_TORQUE_RODS
from mbsim.compiled.planner import CompiledUpdate, OwnUpdate
from mbsim.effects.magnetic_field import MagneticFieldMsg
from mbsim.fsw import _checks
from mbsim.fsw.messages import MtbCmdMsg
from mbsim.messages import FrameStateMsg, InMsg, TorqueAtSiteMsg
from mbsim.model import Model

if TYPE_CHECKING:
    from mbsim.actuators import TorqueActuator
    from mbsim.handles import Body

__all__ = ["MagnetorquerRods"]


class MagnetorquerRods(Model):
    """Magnetorquer rods on a body (module docstring for the model).

    Inputs: ``dipole_cmd_in_msg`` (MtbCmdMsg.of(n)): commanded dipoles u (A m^2);
    ``field_in_msg`` (MagneticFieldMsg) at the body; ``state_in_msg``
    (FrameStateMsg, subscribed here to the body's centre-of-mass frame).
    Output: ``torque_out_msg`` (TorqueAtSiteMsg, N m, body axes), read by the
    scene torque actuator ``actuator`` made here.

    Args:
        body: The body carrying the rods.
        axes_B: (3, n) rod axes (columns, body axes, each normalised here).
        m_max: Dipole limit of each rod (A m^2), > 0, scalar or (n,).
        name: Model name.
    """

    def __init__(self, body: Body, axes_B: ArrayLike, m_max: ArrayLike,
                 name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        self.axes_B = _checks.unit_vectors(owner, "axes_B", axes_B, what="rod")
        self.n_rods = self.axes_B.shape[1]
        self.m_max = _checks.array(owner, "m_max", m_max, (self.n_rods,), broadcast=True,
                                   positive=True)
        com = body.get_center_of_mass()
        self.dipole_cmd_in_msg = InMsg(MtbCmdMsg.of(self.n_rods), self, "dipole_cmd_in_msg")
        self.field_in_msg = InMsg(MagneticFieldMsg, self, "field_in_msg")
        self.state_in_msg = InMsg(FrameStateMsg, self, "state_in_msg")
        self.state_in_msg.subscribe_to(com.state_out_msg)
        self.torque_out_msg = TorqueAtSiteMsg(f"{self.name}.torque_out_msg")
        self.actuator: TorqueActuator = body.scene.add_torque_actuator(f"{self.name}_torque", com)
        self.actuator.torque_in_msg.subscribe_to(self.torque_out_msg)
        self._own = OwnUpdate(self)  # update runs the kernel, OP_TORQUE_RODS

    def reset(self, t: float) -> None:
        self._own.invalidate()

    def update(self, t: float) -> None:
        self._own(t)

    def compiled_update(self) -> CompiledUpdate:
        cu = CompiledUpdate(OP_TORQUE_RODS, self).int(self.n_rods)
        cu.field(self.dipole_cmd_in_msg, "dipoles").field(self.field_in_msg, "B_N")
        cu.field(self.state_in_msg, "sigma_BN")
        cu.field(self.torque_out_msg, "torque_S").stamp(self.torque_out_msg)
        return cu.floats(self.axes_B, self.m_max)
