r"""A three-axis magnetometer (TAM): the field in body axes, with bias and noise.

.. math:: \tilde{\mathbf B}_B = [BN]\,\mathbf B_N + \mathbf b + \boldsymbol\nu,
          \qquad \boldsymbol\nu \sim \mathcal N(0, \sigma^2 I)

It samples at the rate of its task.
"""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike

from mbsim.attitude import mrp_to_dcm
from mbsim.effects.magnetic_field import MagneticFieldMsg
from mbsim.fsw import _checks
from mbsim.messages import Field, FrameStateMsg, InMsg, Message
from mbsim.sensors._seeded import SeededSensor

__all__ = ["Magnetometer", "TamSensorMsg"]


class TamSensorMsg(Message):
    """A magnetometer's measurement."""

    fields = (Field("B_B", (3,), "T", "B", "measured magnetic field in body axes"),)


class Magnetometer(SeededSensor):
    """Magnetometer on a body frame B.

    Inputs: ``state_in_msg`` (FrameStateMsg) of B and ``field_in_msg``
    (MagneticFieldMsg) at B (e.g. a :class:`~mbsim.effects.magnetic_field.TiltedDipoleField`
    target). Output: ``sensor_out_msg`` (TamSensorMsg).

    Args:
        noise: sigma (T, 1 sigma per axis), >= 0, scalar or (3,).
        bias: b (T), (3,) or scalar.
        seed: The noise's seed (:class:`mbsim.sensors._seeded.SeededSensor`).
        name: Model name.
    """

    def __init__(self, *, noise: ArrayLike = 0.0, bias: ArrayLike = 0.0, seed: Any = None,
                 name: str | None = None) -> None:
        super().__init__(seed, name)
        self.noise = _checks.array(self.name, "noise", noise, (3,), broadcast=True,
                                   nonnegative=True)
        self.bias = _checks.array(self.name, "bias", bias, (3,), broadcast=True)
        self.state_in_msg = InMsg(FrameStateMsg, self, "state_in_msg")
        self.field_in_msg = InMsg(MagneticFieldMsg, self, "field_in_msg")
        self.sensor_out_msg = TamSensorMsg(f"{self.name}.sensor_out_msg")

    def update(self, t: float) -> None:
        truth = self.state_in_msg.read()
        B_N = self.field_in_msg.read().B_N
        self.sensor_out_msg.payload.B_B[:] = (mrp_to_dcm(truth.sigma_BN) @ B_N + self.bias
                                              + self.rng.standard_normal(3) * self.noise)
        self.sensor_out_msg.stamp(t)
