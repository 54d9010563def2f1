r"""Stochastic model states: an Ornstein-Uhlenbeck process as a dispersion signal.

The process is a model-owned state with a diffusion (:class:`mbsim.model.ContinuousState`,
``noise=1``), integrated by :class:`mbsim.integrators.EulerMaruyama`. Its value
scales what another model computes, e.g. the atmospheric density of
:class:`mbsim.effects.drag.CannonballDrag` (``density_scale_in_msg``), as the
peer's ``stochasticAtmDensity`` does.
"""

from __future__ import annotations

import math

from mbsim.compiled.interpreter import OP_OU_PROCESS
from mbsim.compiled.planner import CompiledUpdate, OwnUpdate
from mbsim.effects.gravity_models import _nonnegative, _positive, _real
from mbsim.messages import Field, Message
from mbsim.model import Model

__all__ = ["OrnsteinUhlenbeckProcess", "ScalarSignalMsg"]


class ScalarSignalMsg(Message):
    """A scalar signal: a multiplier or a dispersion (units of its source, ``-`` for a factor)."""

    fields = (Field("value", (), "-", "", "signal value"),)


class OrnsteinUhlenbeckProcess(Model):
    r"""A stationary Gauss-Markov (Ornstein-Uhlenbeck) process around a mean.

    .. math:: \mathrm d x = -\frac{x}{\tau}\,\mathrm dt + \sigma\sqrt{2/\tau}\;\mathrm dW,
              \qquad \text{output } \mu + x

    so that the stationary x has mean 0, variance :math:`\sigma^2` and
    autocorrelation :math:`e^{-|\Delta t|/\tau}`. Run it in the dynamics task of
    a dynamic object integrated by :class:`~mbsim.integrators.EulerMaruyama`
    (e.g. ``DynamicObject("density_dispersion", EulerMaruyama(max_step, seed))``
    in a task); its steps should resolve tau (Euler-Maruyama's stationary
    variance is :math:`\sigma^2 / (1 - h / 2\tau)`, its lag-h autocorrelation
    :math:`1 - h/\tau`).

    Output: ``value_out_msg`` (ScalarSignalMsg): mu + x, in the units of ``mean``
    (``-`` for a multiplier such as a density factor).

    Args:
        tau: Correlation time tau (s), > 0.
        sigma: Stationary standard deviation sigma (units of ``mean``), >= 0. For a
            multiplier keep it well below ``mean``: the process is Gaussian and
            not bounded below.
        mean: Mean mu (e.g. 1.0 for a multiplier).
        initial: Initial deviation x(0) from the mean (units of ``mean``); 0 by
            default (draw it from N(0, sigma^2) to start stationary).
        name: Model name.
    """

    def __init__(self, tau: float, sigma: float, mean: float = 1.0, *, initial: float = 0.0,
                 name: str | None = None) -> None:
        super().__init__(name)
        self.tau = _positive("tau", tau)
        self.sigma = _nonnegative("sigma", sigma)
        self.mean = _real("mean", mean)
        self.state = self.register_state("x", (), _real("initial", initial), noise=1)
        self.value_out_msg = ScalarSignalMsg(f"{self.name}.value_out_msg")
        self.value_out_msg.write(None, 0.0, value=self.mean + float(self.state.value))
        self._own = OwnUpdate(self)  # update runs the kernel, OP_OU_PROCESS

    def reset(self, t: float) -> None:
        self._own.invalidate()

    def update(self, t: float) -> None:
        self._own(t)

    def compiled_update(self) -> CompiledUpdate:
        s = self.state
        # The state's value, rate and diffusion by address: its own arrays, or
        # (once bound) the dynamic object's vectors, rebound only at reset.
        cu = CompiledUpdate(OP_OU_PROCESS, self)
        cu.int(s.value.ctypes.data, s.derivative.ctypes.data, s.diffusion.ctypes.data)
        cu.keep.extend((s.value, s.derivative, s.diffusion))
        cu.field(self.value_out_msg, "value").stamp(self.value_out_msg)
        return cu.floats(self.tau, self.sigma * math.sqrt(2.0 / self.tau), self.mean)

    def __repr__(self) -> str:
        return (f"<OrnsteinUhlenbeckProcess {self.name!r} tau={self.tau} sigma={self.sigma} "
                f"mean={self.mean}>")
