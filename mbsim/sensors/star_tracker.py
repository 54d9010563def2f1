r"""A star tracker: attitude with noise about and across its boresight, Sun exclusion.

The measured attitude of the body B is the truth turned by a small rotation
:math:`\delta\boldsymbol\theta`, drawn in the tracker frame C (z_C along the
boresight) with standard deviation sigma_cross about x_C and y_C and
sigma_boresight about z_C:

.. math:: [\tilde B N] = [\tilde B B][BN], \qquad
          [\tilde B B] = \exp(-[\delta\boldsymbol\theta_B\times]), \qquad
          \delta\boldsymbol\theta_B = [BC]\,\delta\boldsymbol\theta_C

It samples at the rate of its task. When the Sun is within ``sun_exclusion`` of
the boresight the tracker is blind: ``valid`` is 0 and ``sigma_BN`` holds the
last valid measurement (zero before the first).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim.attitude import add_mrp, mrp_to_dcm
from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.fsw.navigation import _rotation_vector_to_mrp
from mbsim.messages import Field, FrameStateMsg, InMsg, Message
from mbsim.sensors._seeded import SeededSensor

__all__ = ["StarTracker", "STSensorMsg"]


class STSensorMsg(Message):
    """A star tracker's attitude measurement."""

    fields = (
        Field("sigma_BN", (3,), "-", "B/N", "measured MRP attitude of the body"),
        Field("valid", (), "-", "", "1: a measurement of this sample; 0: blinded by the Sun"),
    )


class StarTracker(SeededSensor):
    """Star tracker on a body (module docstring for the model).

    Input: ``state_in_msg`` (FrameStateMsg) of the body frame B. Output:
    ``sensor_out_msg`` (STSensorMsg).

    Args:
        sigma_cross: Noise (rad, 1 sigma) about the two axes across the boresight, >= 0.
        sigma_boresight: Noise (rad, 1 sigma) about the boresight, >= 0.
        boresight_B: Boresight direction in B (-, normalised here).
        sun_exclusion: Sun exclusion half-angle (rad), in [0, pi); 0: none.
        sun_position: ``sun_position(t) -> r_SN_N`` (m, (3,)), e.g. from
            :func:`mbsim.effects.ephemeris.sun_position`; needed with a Sun exclusion.
        seed: The noise's seed (:class:`mbsim.sensors._seeded.SeededSensor`).
        name: Model name.
    """

    def __init__(self, *, sigma_cross: float = 0.0, sigma_boresight: float = 0.0,
                 boresight_B: ArrayLike = (0.0, 0.0, 1.0), sun_exclusion: float = 0.0,
                 sun_position: Callable[[float], np.ndarray] | None = None, seed: Any = None,
                 name: str | None = None) -> None:
        super().__init__(seed, name)
        owner = self.name
        self.sigma_cross = _checks.scalar(owner, "sigma_cross", sigma_cross, nonnegative=True)
        self.sigma_boresight = _checks.scalar(owner, "sigma_boresight", sigma_boresight,
                                              nonnegative=True)
        z = _checks.array(owner, "boresight_B", boresight_B, (3,))
        if not np.linalg.norm(z) > 0:
            raise ConfigurationError(f"{owner}: boresight_B must be a non-zero direction")
        self.boresight_B = z / np.linalg.norm(z)
        self.sun_exclusion = _checks.scalar(owner, "sun_exclusion", sun_exclusion,
                                            nonnegative=True)
        if not self.sun_exclusion < math.pi:
            raise ConfigurationError(f"{owner}: sun_exclusion must be < pi rad, got "
                                     f"{sun_exclusion!r}")
        if self.sun_exclusion > 0 and not callable(sun_position):
            raise ConfigurationError(f"{owner}: a sun_exclusion needs sun_position(t) -> r_SN_N")
        self.sun_position = sun_position
        # [BC]: columns x_C, y_C across the boresight, z_C along it.
        e = np.eye(3)[int(np.argmin(np.abs(self.boresight_B)))]
        x = e - (e @ self.boresight_B) * self.boresight_B
        x /= np.linalg.norm(x)
        self._BC = np.column_stack([x, np.cross(self.boresight_B, x), self.boresight_B])
        self._sigmas = np.array([self.sigma_cross, self.sigma_cross, self.sigma_boresight])
        self.state_in_msg = InMsg(FrameStateMsg, self, "state_in_msg")
        self.sensor_out_msg = STSensorMsg(f"{self.name}.sensor_out_msg")

    def sun_angle(self, t: float, r_BN_N: np.ndarray, sigma_BN: np.ndarray) -> float:
        """Angle (rad) between the boresight and the Sun seen from r_BN_N (m) at t (s)."""
        if self.sun_position is None:
            raise ConfigurationError(f"{self.name}: no sun_position given")
        s_N = np.asarray(self.sun_position(t), dtype=float) - r_BN_N
        s_B = mrp_to_dcm(sigma_BN) @ s_N
        return math.acos(max(-1.0, min(1.0, float(s_B @ self.boresight_B)
                                       / float(np.linalg.norm(s_B)))))

    def update(self, t: float) -> None:
        truth = self.state_in_msg.read()
        d_theta_B = self._BC @ (self.rng.standard_normal(3) * self._sigmas)
        out = self.sensor_out_msg.payload
        blind = (self.sun_exclusion > 0.0
                 and self.sun_angle(t, truth.r_BN_N, truth.sigma_BN) < self.sun_exclusion)
        if blind:
            out.valid[...] = 0.0
        else:
            out.sigma_BN[:] = add_mrp(truth.sigma_BN, _rotation_vector_to_mrp(d_theta_B))
            out.valid[...] = 1.0
        self.sensor_out_msg.stamp(t)
