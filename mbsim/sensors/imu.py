r"""An inertial measurement unit: a rate gyro and an accelerometer.

Gyro, per axis of the sensor frame P (the frame whose state is read), at each
sample k of period dt:

.. math:: \tilde\omega_k = \omega_k + b_0 + b_{GM,k} + b_{RW,k} + \frac{N}{\sqrt{dt}}\,w_k

* N (rad/sqrt(s)), the angle random walk: white rate noise;
* :math:`b_0` (rad/s), a constant bias;
* :math:`b_{GM}`, the bias instability: a first-order Gauss-Markov process of
  correlation time T, updated exactly, :math:`b_{k+1} = e^{-dt/T} b_k +
  \sigma_b\sqrt{1 - e^{-2dt/T}}\,w`, with :math:`\sigma_b = 0.664\,B / 0.617`,
  so that its Allan deviation peaks at the flat floor 0.664 B that flicker
  noise of bias instability B (rad/s) would show (:mod:`mbsim.sensors.allan`);
* :math:`b_{RW}` (rad/s), the rate random walk K (rad/s/sqrt(s)):
  :math:`b_{k+1} = b_k + K\sqrt{dt}\,w`.

Accelerometer: the specific force (non-gravitational acceleration) averaged over
the last sample, in P axes at the sample,

.. math:: \tilde f_k = [PN]_k \Big(\frac{v_k - v_{k-1}}{dt} - \frac{g(r_k) + g(r_{k-1})}{2}\Big)
          + b_a + \frac{V}{\sqrt{dt}}\,w_k

(V, the velocity random walk, m/s/sqrt(s); :math:`b_a` (m/s^2) a constant bias),
with g the gravity model given (the trapezoid is exact to O(dt^2)). The first
sample has no previous one: ``accel_valid`` is 0 there, 1 after.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from mbsim.attitude import mrp_to_dcm
from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.messages import Field, FrameStateMsg, InMsg, Message
from mbsim.sensors._seeded import SeededSensor
from mbsim.sensors.allan import FLICKER_FLOOR, GM_PEAK

__all__ = ["Imu", "ImuSensorMsg"]


class _Gravity(Protocol):
    def acceleration(self, t: float, r_PN_N: np.ndarray) -> np.ndarray:
        """Gravitational acceleration (m/s^2, (n, 3)) at points r_PN_N (m, (n, 3))."""
        ...


class ImuSensorMsg(Message):
    """An IMU's measurements in its sensor frame P."""

    fields = (
        Field("omega_PN_P", (3,), "rad/s", "P", "measured angular velocity of P relative to N"),
        Field("accel_P", (3,), "m/s^2", "P", "measured specific force over the last sample"),
        Field("accel_valid", (), "-", "", "1 when accel_P holds a measurement, 0 at the first"),
    )


class Imu(SeededSensor):
    """Rate gyro and accelerometer (module docstring for the models).

    Run it in a task of period ``period``. Input: ``state_in_msg``
    (FrameStateMsg) of the sensor frame P (a site or a body's frame). Output:
    ``sensor_out_msg`` (ImuSensorMsg).

    Args:
        period: Sample period dt (s), > 0: its task's period (checked at each sample).
        gravity: The gravity model the accelerometer removes, with
            ``acceleration(t, r_PN_N)`` (e.g. the scene's
            :class:`~mbsim.effects.gravity.NBodyGravity`); None for a vehicle in
            no gravity field.
        arw: Angle random walk N (rad/sqrt(s)), >= 0, scalar or per axis (3,).
        gyro_bias: Constant gyro bias b_0 (rad/s), (3,) or scalar.
        bias_instability: B (rad/s), >= 0, scalar or (3,).
        bias_correlation_time: T (s), > 0, of the bias-instability process.
        rrw: Rate random walk K (rad/s/sqrt(s)), >= 0, scalar or (3,).
        vrw: Velocity random walk V (m/s/sqrt(s)), >= 0, scalar or (3,).
        accel_bias: Constant accelerometer bias b_a (m/s^2), (3,) or scalar.
        seed: The noise's seed (:class:`mbsim.sensors._seeded.SeededSensor`).
        name: Model name.
    """

    def __init__(self, period: float, gravity: _Gravity | None, *, arw: ArrayLike = 0.0,
                 gyro_bias: ArrayLike = 0.0, bias_instability: ArrayLike = 0.0,
                 bias_correlation_time: float = 100.0, rrw: ArrayLike = 0.0,
                 vrw: ArrayLike = 0.0, accel_bias: ArrayLike = 0.0, seed: Any = None,
                 name: str | None = None) -> None:
        super().__init__(seed, name)
        owner, vec = self.name, (3,)
        self.period = _checks.scalar(owner, "period", period, positive=True)
        if gravity is not None and not callable(getattr(gravity, "acceleration", None)):
            raise ConfigurationError(f"{owner}: gravity needs an acceleration(t, r_PN_N) method "
                                     f"(e.g. NBodyGravity), got {type(gravity).__name__}")
        self.gravity = gravity
        self.arw = _checks.array(owner, "arw", arw, vec, broadcast=True, nonnegative=True)
        self.gyro_bias = _checks.array(owner, "gyro_bias", gyro_bias, vec, broadcast=True)
        self.bias_instability = _checks.array(owner, "bias_instability", bias_instability, vec,
                                              broadcast=True, nonnegative=True)
        self.bias_correlation_time = _checks.scalar(owner, "bias_correlation_time",
                                                    bias_correlation_time, positive=True)
        self.rrw = _checks.array(owner, "rrw", rrw, vec, broadcast=True, nonnegative=True)
        self.vrw = _checks.array(owner, "vrw", vrw, vec, broadcast=True, nonnegative=True)
        self.accel_bias = _checks.array(owner, "accel_bias", accel_bias, vec, broadcast=True)
        dt = self.period
        self._decay = math.exp(-dt / self.bias_correlation_time)
        sigma_b = FLICKER_FLOOR * self.bias_instability / GM_PEAK
        # Per-sample standard deviations, rows in the order drawn: white rate,
        # Gauss-Markov drive, rate random walk, white specific force.
        self._sigmas = np.stack([self.arw / math.sqrt(dt),
                                 sigma_b * math.sqrt(1.0 - self._decay**2),
                                 self.rrw * math.sqrt(dt), self.vrw / math.sqrt(dt)])
        self.state_in_msg = InMsg(FrameStateMsg, self, "state_in_msg")
        self.sensor_out_msg = ImuSensorMsg(f"{self.name}.sensor_out_msg")
        self._start_biases(np.zeros(3), np.zeros(3))

    def _start_biases(self, b_gm: np.ndarray, b_rw: np.ndarray) -> None:
        self._b_gm, self._b_rw = b_gm, b_rw
        self._previous: tuple[float, np.ndarray, np.ndarray] | None = None  # t, r_N, v_N

    def reset(self, t: float) -> None:
        super().reset(t)
        # The bias instability starts stationary (drawn from its own law).
        sigma_b = FLICKER_FLOOR * self.bias_instability / GM_PEAK
        self._start_biases(sigma_b * self.rng.standard_normal(3), np.zeros(3))

    def update(self, t: float) -> None:
        truth = self.state_in_msg.read()
        previous = self._previous
        if previous is not None and abs((t - previous[0]) - self.period) > 1e-9 * self.period:
            raise ConfigurationError(
                f"{self.name}: sampled {t - previous[0]!r} s after the last sample, but its "
                f"period is {self.period!r} s: add it to a task of that period")
        w = self.rng.standard_normal((4, 3)) * self._sigmas
        out = self.sensor_out_msg.payload
        out.omega_PN_P[:] = truth.omega_BN_B + self.gyro_bias + self._b_gm + self._b_rw + w[0]
        self._b_gm = self._decay * self._b_gm + w[1]
        self._b_rw = self._b_rw + w[2]
        r, v = truth.r_BN_N.copy(), truth.v_BN_N.copy()
        if previous is None:
            out.accel_P[:] = 0.0
            out.accel_valid[...] = 0.0
        else:
            a_N = (v - previous[2]) / self.period
            if self.gravity is not None:
                g = self.gravity.acceleration(t, r.reshape(1, 3))[0]
                g_prev = self.gravity.acceleration(previous[0], previous[1].reshape(1, 3))[0]
                a_N = a_N - 0.5 * (g + g_prev)
            out.accel_P[:] = mrp_to_dcm(truth.sigma_BN) @ a_N + self.accel_bias + w[3]
            out.accel_valid[...] = 1.0
        self._previous = (t, r, v)
        self.sensor_out_msg.stamp(t)

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "b_gm": self._b_gm.copy(), "b_rw": self._b_rw.copy(),
                "previous": self._previous}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self._b_gm, self._b_rw = state["b_gm"].copy(), state["b_rw"].copy()
        self._previous = state["previous"]
