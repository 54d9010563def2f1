r"""A joint motor: torque saturation and optional first-order torque lag.

It sits between a controller's torque command and a scene joint actuator:
``controller -> JointMotor.torque_cmd_in_msg``, ``JointMotor.torque_out_msg ->
scene joint actuator``. Run it in the scene's dynamics task; with a lag it
owns a continuous state that is integrated with the multibody state.
"""

from __future__ import annotations

import math

from mbsim.effects.gravity_models import _positive, _real
from mbsim.errors import ConfigurationError
from mbsim.messages import InMsg, SingleActuatorMsg
from mbsim.model import Model

__all__ = ["JointMotor"]


class JointMotor(Model):
    r"""Saturated joint torque, optionally lagged by a first-order motor response.

    Without lag (``time_constant=None``):

    .. math:: \tau = \mathrm{sat}(u) = \min(\max(u, -\tau_{max}), \tau_{max})

    With lag (time constant :math:`T > 0`), the delivered torque
    :math:`\tau` is a model-owned continuous state:

    .. math:: \dot\tau = (\mathrm{sat}(u) - \tau) / T, \qquad \text{output } \mathrm{sat}(\tau)

    so a step command u_0 from rest gives :math:`\tau(t) = u_0 (1 - e^{-t/T})`.
    The output is saturated again because explicit integrator stages can
    overshoot the command slightly.

    Units: N m for hinge joints, N for slide joints (the same as the command).

    Inputs:
        ``torque_cmd_in_msg`` (SingleActuatorMsg): commanded torque u.
    Outputs:
        ``torque_out_msg`` (SingleActuatorMsg): delivered torque, to feed a
            scene joint actuator's ``actuator_in_msg``.

    Args:
        max_torque: Saturation limit tau_max (N m or N, > 0; ``math.inf`` for none).
        time_constant: Lag time constant T (s), > 0, or None for no lag.
        name: Model name.
        initial_torque: Initial delivered torque (N m or N; lag state), e.g. to start a
            run in steady state.

    The lag state is ``self.torque_state`` (a ContinuousState); it requires
    the integrator step to resolve T (explicit Runge-Kutta methods become
    unstable for steps longer than about 2.8 T).
    """

    def __init__(self, max_torque: float = math.inf, time_constant: float | None = None,
                 name: str | None = None, *, initial_torque: float = 0.0) -> None:
        super().__init__(name)
        self.max_torque = _positive("max_torque", max_torque, allow_inf=True)
        if time_constant is not None:
            time_constant = _positive("time_constant", time_constant)
        self.time_constant = time_constant
        initial_torque = _real("initial_torque", initial_torque)
        self.torque_cmd_in_msg = InMsg(SingleActuatorMsg, self, "torque_cmd_in_msg")
        self.torque_out_msg = SingleActuatorMsg(f"{self.name}.torque_out_msg")
        self._out = self.torque_out_msg.payload.input
        self.torque_state = None
        if time_constant is not None:
            self.torque_state = self.register_state("torque", (), initial_torque)
            self._inv_tau = 1.0 / time_constant
        elif initial_torque != 0.0:
            raise ConfigurationError("initial_torque needs a time_constant (the lag state)")
        self.torque_out_msg.write(None, 0.0, input=self._sat(initial_torque))

    def _sat(self, u: float) -> float:
        m = self.max_torque
        return m if u > m else (-m if u < -m else u)  # NaN passes through to the guard

    def reset(self, t: float) -> None:
        # The command may not be written yet: publish the state (or zero) only.
        x = float(self.torque_state.value) if self.torque_state is not None else 0.0
        self._out[...] = self._sat(x)
        self.torque_out_msg.stamp(t)

    def update(self, t: float) -> None:
        u = self._sat(float(self.torque_cmd_in_msg.read().input))
        state = self.torque_state
        if state is None:
            self._out[...] = u
        else:
            x = state.value
            state.derivative[...] = (u - x) * self._inv_tau
            self._out[...] = self._sat(float(x))
        self.torque_out_msg.stamp(t)

    def __repr__(self) -> str:
        return (f"<JointMotor {self.name!r} max_torque={self.max_torque} "
                f"time_constant={self.time_constant}>")

