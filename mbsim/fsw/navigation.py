"""Navigation: truth plus optional noise and bias (Basilisk's ``simpleNav``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim.attitude import add_mrp
from mbsim.compiled.planner import CompiledUpdate, PythonOnly, set_copy_update
from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.fsw.messages import NavAttMsg, NavTransMsg
from mbsim.messages import FrameStateMsg, InMsg
from mbsim.model import Model

__all__ = ["SimpleNav"]


class SimpleNav(Model):
    r"""Navigation solution = truth + bias + white Gaussian noise.

    At every update, with ``n ~ N(0, 1)`` drawn independently per axis::

        r_BN_N     = r_true     + b_r + s_r * n        (m, N components)
        v_BN_N     = v_true     + b_v + s_v * n        (m/s, N components)
        omega_BN_B = omega_true + b_w + s_w * n        (rad/s, B components)
        theta      =              b_a + s_a * n        (rad, B components)
        sigma_BN   = add_mrp(sigma_true, sigma(theta)),  sigma(theta) = tan(|theta|/4) theta/|theta|

    i.e. the attitude error is the small rotation ``[B'B]`` with principal
    rotation vector ``theta`` composed onto the true attitude,
    ``[B'N] = [B'B][BN]``. Each ``s_*`` is a per-axis 1-sigma (scalar or (3,)),
    each ``b_*`` a constant bias ((3,) or scalar). With all of them zero the
    outputs are the truth bit for bit (no composition is made).

    Unlike Basilisk's ``simpleNav`` (a bounded Gauss-Markov random walk with a
    6x6 covariance), the noise here is white and uncorrelated between axes.

    Randomness: ``np.random.default_rng`` seeded from ``seed``; ``reset``
    restarts the stream, so two runs with the same seed see the same noise.
    ``seed=None`` draws fresh entropy once, at construction.

    Input:
        sc_state_in_msg (FrameStateMsg): true state of the body frame B.
    Outputs:
        att_out_msg (NavAttMsg): sigma_BN, omega_BN_B.
        trans_out_msg (NavTransMsg): r_BN_N, v_BN_N.
    """

    def __init__(self, *, position_noise: ArrayLike = 0.0, velocity_noise: ArrayLike = 0.0,
                 attitude_noise: ArrayLike = 0.0, rate_noise: ArrayLike = 0.0,
                 position_bias: ArrayLike = 0.0, velocity_bias: ArrayLike = 0.0,
                 attitude_bias: ArrayLike = 0.0, rate_bias: ArrayLike = 0.0,
                 seed: int | None = None, name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        vec = (3,)
        self.position_noise = _checks.array(owner, "position_noise", position_noise, vec,
                                            broadcast=True, nonnegative=True)
        self.velocity_noise = _checks.array(owner, "velocity_noise", velocity_noise, vec,
                                            broadcast=True, nonnegative=True)
        self.attitude_noise = _checks.array(owner, "attitude_noise", attitude_noise, vec,
                                            broadcast=True, nonnegative=True)
        self.rate_noise = _checks.array(owner, "rate_noise", rate_noise, vec,
                                        broadcast=True, nonnegative=True)
        self.position_bias = _checks.array(owner, "position_bias", position_bias, vec,
                                           broadcast=True)
        self.velocity_bias = _checks.array(owner, "velocity_bias", velocity_bias, vec,
                                           broadcast=True)
        self.attitude_bias = _checks.array(owner, "attitude_bias", attitude_bias, vec,
                                           broadcast=True)
        self.rate_bias = _checks.array(owner, "rate_bias", rate_bias, vec, broadcast=True)
        if seed is not None and (isinstance(seed, bool) or not hasattr(seed, "__index__")
                                 or int(seed) < 0):
            raise ConfigurationError(
                f"{owner}: seed must be a non-negative integer or None, got {seed!r}")
        self.seed = seed
        self._seed_sequence = np.random.SeedSequence(seed)
        self._rng = np.random.default_rng(self._seed_sequence)
        # (4, 3): rows position, velocity, attitude, rate, in the order drawn.
        self._sigmas = np.stack([self.position_noise, self.velocity_noise,
                                 self.attitude_noise, self.rate_noise])
        self._biases = np.stack([self.position_bias, self.velocity_bias,
                                 self.attitude_bias, self.rate_bias])
        self._noisy = bool(self._sigmas.any())
        self._perturbed = self._noisy or bool(self._biases.any())
        self._attitude_perturbed = bool(self.attitude_noise.any() or self.attitude_bias.any())
        self._errors = self._biases.copy()

        self.sc_state_in_msg = InMsg(FrameStateMsg, owner=self, name="sc_state_in_msg")
        self.att_out_msg = NavAttMsg(f"{self.name}.att_out_msg")
        self.trans_out_msg = NavTransMsg(f"{self.name}.trans_out_msg")

    def reset(self, t: float) -> None:
        self._rng = np.random.default_rng(self._seed_sequence)

    def update(self, t: float) -> None:
        truth = self.sc_state_in_msg.read()
        att, trans = self.att_out_msg.payload, self.trans_out_msg.payload
        if not self._perturbed:
            att.sigma_BN[:] = truth.sigma_BN
            att.omega_BN_B[:] = truth.omega_BN_B
            trans.r_BN_N[:] = truth.r_BN_N
            trans.v_BN_N[:] = truth.v_BN_N
        else:
            err = self._errors
            if self._noisy:
                np.multiply(self._rng.standard_normal((4, 3)), self._sigmas, out=err)
                err += self._biases
            np.add(truth.r_BN_N, err[0], out=trans.r_BN_N)
            np.add(truth.v_BN_N, err[1], out=trans.v_BN_N)
            np.add(truth.omega_BN_B, err[3], out=att.omega_BN_B)
            if self._attitude_perturbed:
                att.sigma_BN[:] = add_mrp(truth.sigma_BN, _rotation_vector_to_mrp(err[2]))
            else:
                att.sigma_BN[:] = truth.sigma_BN
        self.att_out_msg.stamp(t)
        self.trans_out_msg.stamp(t)

    def compiled_update(self) -> CompiledUpdate | PythonOnly:
        """The unperturbed case (truth copied through); noise and biases run in Python."""
        if self._perturbed:
            return PythonOnly("noise or biases are configured: they are drawn in Python")
        truth, att, trans = self.sc_state_in_msg, self.att_out_msg, self.trans_out_msg
        return set_copy_update(self, copies=[
            (truth, "sigma_BN", att, "sigma_BN"), (truth, "omega_BN_B", att, "omega_BN_B"),
            (truth, "r_BN_N", trans, "r_BN_N"), (truth, "v_BN_N", trans, "v_BN_N")],
            stamps=[att, trans])

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self._rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._rng.bit_generator.state = state["rng"]


def _rotation_vector_to_mrp(theta: np.ndarray) -> np.ndarray:
    """MRP of the principal rotation vector ``theta`` (rad): tan(phi/4) e."""
    phi = float(np.sqrt(theta @ theta))
    if phi == 0.0:
        return np.zeros(3)
    return (np.tan(phi / 4.0) / phi) * theta
