r"""Coarse Sun sensors: photodiodes with a cosine response, a field of view and eclipses.

Sensor i with unit normal :math:`\hat{\mathbf n}_i` (body axes) reads

.. math:: y_i = \max\big(0,\; s\,\nu\,c_i + \varepsilon_i\big), \qquad
          c_i = \hat{\mathbf n}_i\cdot\hat{\mathbf s}_B \text{ if } c_i \ge \cos\phi_{fov}
          \text{ else } 0

with :math:`\hat{\mathbf s}_B` the Sun direction in B, s the output at normal
incidence (``scale``), :math:`\phi_{fov}` the half-angle field of view,
:math:`\varepsilon_i \sim \mathcal N(0, \sigma^2)` and :math:`\nu \in \{0, 1\}`
the cylindrical-shadow factor of the central body (a sphere of ``occulter_radius``
at N's origin; :func:`mbsim.effects.srp.in_cylindrical_shadow`). The output is
clipped at zero, as a photodiode's current. No 1/r^2 scaling with the Sun's
distance. It samples at the rate of its task.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim.attitude import mrp_to_dcm
from mbsim.effects.gravity_models import R_EARTH
from mbsim.effects.srp import in_cylindrical_shadow
from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.fsw.messages import SizedMessage
from mbsim.messages import Field, FrameStateMsg, InMsg
from mbsim.sensors._seeded import SeededSensor

__all__ = ["CoarseSunSensors", "CSSArrayMsg"]


class CSSArrayMsg(SizedMessage):
    """Coarse Sun sensor outputs; ``CSSArrayMsg.of(n)`` for n sensors."""

    @staticmethod
    def make_fields(n: int) -> tuple[Field, ...]:
        return (Field("values", (n,), "-", "", "output of each sensor (scale at normal "
                                               "incidence)"),)


class CoarseSunSensors(SeededSensor):
    """A set of coarse Sun sensors on a body (module docstring for the model).

    Input: ``state_in_msg`` (FrameStateMsg) of the body frame B. Output:
    ``sensor_out_msg`` (CSSArrayMsg.of(n)).

    Args:
        normals_B: (n, 3) sensor normals in B (-, each normalised here).
        sun_position: ``sun_position(t) -> r_SN_N`` (m, (3,)).
        fov: Half-angle field of view phi_fov (rad), in (0, pi].
        scale: Output s at normal incidence (-), > 0.
        noise: sigma (units of the output, 1 sigma), >= 0.
        eclipse: Whether the central body's shadow darkens the sensors.
        occulter_radius: Radius of the central body (m), > 0.
        seed: The noise's seed (:class:`mbsim.sensors._seeded.SeededSensor`).
        name: Model name.
    """

    def __init__(self, normals_B: ArrayLike, sun_position: Callable[[float], np.ndarray], *,
                 fov: float = math.pi / 2, scale: float = 1.0, noise: float = 0.0,
                 eclipse: bool = True, occulter_radius: float = R_EARTH, seed: Any = None,
                 name: str | None = None) -> None:
        super().__init__(seed, name)
        owner = self.name
        self.normals_B = _checks.unit_vectors(owner, "normals_B", normals_B, rows=True,
                                              what="sensor")
        if not callable(sun_position):
            raise ConfigurationError(f"{owner}: sun_position must be a callable t -> r_SN_N")
        self.sun_position = sun_position
        self.fov = _checks.scalar(owner, "fov", fov, positive=True)
        if self.fov > math.pi:
            raise ConfigurationError(f"{owner}: fov must be <= pi rad, got {fov!r}")
        self.scale = _checks.scalar(owner, "scale", scale, positive=True)
        self.noise = _checks.scalar(owner, "noise", noise, nonnegative=True)
        self.eclipse = bool(eclipse)
        self.occulter_radius = _checks.scalar(owner, "occulter_radius", occulter_radius,
                                              positive=True)
        self.state_in_msg = InMsg(FrameStateMsg, self, "state_in_msg")
        self.sensor_out_msg = CSSArrayMsg.of(len(self.normals_B))(f"{self.name}.sensor_out_msg")

    def update(self, t: float) -> None:
        truth = self.state_in_msg.read()
        r = truth.r_BN_N
        r_sun = np.asarray(self.sun_position(t), dtype=float)
        s_B = mrp_to_dcm(truth.sigma_BN) @ (r_sun - r)
        cos = self.normals_B @ (s_B / np.linalg.norm(s_B))
        cos = np.where(cos >= math.cos(self.fov), cos, 0.0)
        lit = not (self.eclipse and in_cylindrical_shadow(r.reshape(1, 3), r_sun, np.zeros(3),
                                                          self.occulter_radius)[0])
        y = self.scale * cos * float(lit) + self.noise * self.rng.standard_normal(len(cos))
        self.sensor_out_msg.payload.values[:] = np.maximum(y, 0.0)
        self.sensor_out_msg.stamp(t)
