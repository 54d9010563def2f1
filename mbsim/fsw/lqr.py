"""Linear-quadratic attitude regulation: actuator commands from a state-feedback gain.

The gain comes from a linear plant (:func:`mbsim.linearization.linearize`)
whose state holds the body's attitude as a rotation vector in body axes and
its rate, ``x = [theta_BR (3), omega_BR_B (3)]``, and whose inputs are the
actuators' commands (reaction-wheel motor torques, N m): an LQR design
``K = R^-1 B^T P`` (``scipy.linalg.solve_continuous_are``) on the rows and
columns of those six states, see :func:`lqr_gain`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.fsw.messages import AttGuidMsg
from mbsim.messages import InMsg, SingleActuatorMsg
from mbsim.model import Model

__all__ = ["AttitudeLqr", "lqr_gain", "mrp_to_rotation_vector"]


def mrp_to_rotation_vector(sigma: np.ndarray) -> np.ndarray:
    """The rotation vector (3,) rad of the MRP ``sigma`` (3,): ``4 atan(|s|) s / |s|``."""
    s = float(np.linalg.norm(sigma))
    return sigma * (4.0 * math.atan(s) / s) if s > 1e-300 else 4.0 * sigma


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: ArrayLike, R: ArrayLike) -> np.ndarray:
    """``K`` (m, n) minimising ``int x^T Q x + u^T R u dt`` for ``dx/dt = A x + B u``:
    ``R^-1 B^T P`` with ``P`` the stabilising solution of the continuous algebraic
    Riccati equation. ``Q`` (n, n) and ``R`` (m, m) in the inverse squares of the
    state's and input's units."""
    Q, R = np.atleast_2d(np.asarray(Q, dtype=float)), np.atleast_2d(np.asarray(R, dtype=float))
    n, m = B.shape
    if A.shape != (n, n) or Q.shape != (n, n) or R.shape != (m, m):
        raise ConfigurationError(
            f"lqr_gain: A {A.shape}, B {B.shape}, Q {Q.shape}, R {R.shape}; give A (n, n), "
            "B (n, m), Q (n, n), R (m, m)")
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


class AttitudeLqr(Model):
    """State feedback ``u = clip(-K [theta_BR; omega_BR_B], -u_max, u_max)`` onto n actuators.

    ``theta_BR`` (rad, B) is the rotation vector of the tracking error's MRP
    ``sigma_BR`` (:func:`mrp_to_rotation_vector`), the coordinate of the linear
    plant's attitude about the reference, ``omega_BR_B`` (rad/s) its rate.
    Its arithmetic runs in Python (six multiply-adds per wheel at the
    flight-software rate); ``sim.describe()`` lists it so.

    Args:
        K: (n, 6) gain (N m per rad, N m per rad/s), e.g. from :func:`lqr_gain`.
        u_max: largest command per actuator (N m), scalar or (n,).

    Input:
        guid_in_msg (AttGuidMsg): sigma_BR, omega_BR_B.
    Outputs:
        actuator_out_msgs (list of n SingleActuatorMsg): ``input`` = u_i (N m).
    """

    def __init__(self, K: ArrayLike, u_max: ArrayLike = math.inf, name: str | None = None
                 ) -> None:
        super().__init__(name)
        gain = np.atleast_2d(np.asarray(K, dtype=float))
        if gain.ndim != 2 or gain.shape[1] != 6 or not np.all(np.isfinite(gain)):
            raise ConfigurationError(f"{self.name}: K must be a finite (n, 6) gain on "
                                     f"[theta_BR, omega_BR_B], got shape {gain.shape}")
        n = gain.shape[0]
        self.K = gain
        self.u_max = _checks.array(self.name, "u_max", u_max, (n,), broadcast=True,
                                   positive=True, allow_inf=True)
        self.guid_in_msg = InMsg(AttGuidMsg, owner=self, name="guid_in_msg")
        self.actuator_out_msgs = [SingleActuatorMsg(f"{self.name}.actuator_out_msgs[{i}]")
                                  for i in range(n)]

    def update(self, t: float) -> None:
        guid = self.guid_in_msg.read()
        x = np.r_[mrp_to_rotation_vector(guid.sigma_BR), guid.omega_BR_B]
        u = np.clip(-self.K @ x, -self.u_max, self.u_max)
        for msg, value in zip(self.actuator_out_msgs, u):
            msg.payload.input[...] = value
            msg.stamp(t)
