r"""Gravity field models: point mass and zonal harmonics (J2, J3, J4).

These are *field* models, not message models: they map positions to
accelerations, vectorised over any number of field points, and are used by
the message-level effect (:class:`mbsim.effects.gravity.NBodyGravity`).

Notation: ``r_PS_N`` is the position of the field point P relative to the
centre of the source body S, in inertial (N) components (m). Accelerations
are the inertial acceleration of P due to S (m/s^2), in N components.

Constants (SI) are module-level; sources are given next to each.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mbsim.compiled.scene_kernels import zonal_accelerations
from mbsim.errors import ConfigurationError

__all__ = [
    "GravityModel",
    "PointMassGravityModel",
    "ZonalHarmonicsGravityModel",
    "MU_EARTH",
    "R_EARTH",
    "J2_EARTH",
    "J3_EARTH",
    "J4_EARTH",
    "OMEGA_EARTH",
    "MU_SUN",
    "MU_MOON",
    "AU",
    "G0",
]

FloatArray = NDArray[np.float64]

# Earth: the JGM-3 / EGM-96 values (Vallado, "Fundamentals of Astrodynamics and
# Applications", 4th ed., table D-1), as used by Basilisk.
MU_EARTH = 3.986004415e14  #: Earth gravitational parameter (m^3/s^2)
R_EARTH = 6378136.3  #: Earth equatorial radius matching the J_n below (m)
J2_EARTH = 1.08262668e-3  #: Earth J2 (unnormalised, -)
J3_EARTH = -2.53265649e-6  #: Earth J3 (unnormalised, -)
J4_EARTH = -1.61962159e-6  #: Earth J4 (unnormalised, -)
OMEGA_EARTH = 7.2921159e-5  #: Earth rotation rate about its pole (rad/s), IERS
# Sun and Moon: JPL DE405 (Standish 1998), as tabulated by Montenbruck & Gill.
MU_SUN = 1.32712440018e20  #: Sun gravitational parameter (m^3/s^2)
MU_MOON = 4.902800066e12  #: Moon gravitational parameter (m^3/s^2)
AU = 1.495978707e11  #: astronomical unit (m), IAU 2012 resolution B2 (exact)
G0 = 9.80665  #: standard gravity (m/s^2), used for specific impulse


# ---------------------------------------------------------------------------
# Parameter checks shared by the effect models of this package. They raise
# ConfigurationError (a ValueError) naming the parameter, at construction.
# ---------------------------------------------------------------------------

def _real(name: str, value: Any) -> float:
    """``value`` as a finite float, or ConfigurationError naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ConfigurationError(f"{name} must be finite, got {value!r}")
    return x


def _positive(name: str, value: Any, allow_inf: bool = False) -> float:
    """A float > 0 (finite unless ``allow_inf``)."""
    if allow_inf and isinstance(value, (int, float)) and value == math.inf:
        return math.inf
    x = _real(name, value)
    if not x > 0.0:
        raise ConfigurationError(f"{name} must be > 0, got {value!r}")
    return x


def _nonnegative(name: str, value: Any) -> float:
    """A finite float >= 0."""
    x = _real(name, value)
    if x < 0.0:
        raise ConfigurationError(f"{name} must be >= 0, got {value!r}")
    return x


def _in_unit_interval(name: str, value: Any) -> float:
    """A float in [0, 1]."""
    x = _real(name, value)
    if not 0.0 <= x <= 1.0:
        raise ConfigurationError(f"{name} must be in [0, 1], got {value!r}")
    return x


def _vector3(name: str, value: Any) -> FloatArray:
    """A finite (3,) float array."""
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a 3-vector of numbers, got {value!r}") from None
    if v.shape != (3,):
        raise ConfigurationError(f"{name} must have shape (3,), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ConfigurationError(f"{name} must be finite, got {v.tolist()}")
    return v


def _unit_vector3(name: str, value: Any) -> FloatArray:
    """A (3,) vector normalised to unit length; zero vectors are rejected."""
    v = _vector3(name, value)
    norm = float(np.linalg.norm(v))
    if norm < 1e-12:
        raise ConfigurationError(f"{name} must be a non-zero direction, got {v.tolist()}")
    return v / norm


def _points(r: ArrayLike) -> FloatArray:
    """Field points as a float (n, 3) array (a single (3,) point becomes (1, 3))."""
    a = np.asarray(r, dtype=float)
    return a.reshape(1, 3) if a.shape == (3,) else a


# ---------------------------------------------------------------------------
# Field models
# ---------------------------------------------------------------------------

class GravityModel:
    """Base class of gravity field models.

    Subclasses implement :meth:`acceleration` (and :meth:`potential`, used by
    tests and energy checks), vectorised over field points.

    Attributes:
        mu: Gravitational parameter of the source body (m^3/s^2).
    """

    mu: float

    def acceleration(self, r_PS_N: ArrayLike) -> FloatArray:
        """Acceleration of P due to S (m/s^2), shape (n, 3), for r_PS_N of shape (n, 3)."""
        raise NotImplementedError

    def potential(self, r_PS_N: ArrayLike) -> FloatArray:
        """Gravitational potential U (m^2/s^2, with a = grad U), shape (n,)."""
        raise NotImplementedError


class PointMassGravityModel(GravityModel):
    r"""Newtonian point-mass (or spherical) gravity.

    .. math:: \mathbf a = -\mu\, \mathbf r / r^3, \qquad U = \mu / r

    Args:
        mu: Gravitational parameter (m^3/s^2), > 0.
    """

    def __init__(self, mu: float = MU_EARTH) -> None:
        self.mu = _positive("mu", mu)

    def acceleration(self, r_PS_N: ArrayLike) -> FloatArray:
        r = _points(r_PS_N)
        r2 = np.einsum("ij,ij->i", r, r)
        # mu / r^3 per point, broadcast over the components.
        return r * (-self.mu / (r2 * np.sqrt(r2)))[:, None]

    def potential(self, r_PS_N: ArrayLike) -> FloatArray:
        r = _points(r_PS_N)
        return self.mu / np.linalg.norm(r, axis=-1)

    def __repr__(self) -> str:
        return f"PointMassGravityModel(mu={self.mu!r})"


class ZonalHarmonicsGravityModel(GravityModel):
    r"""Point mass plus zonal harmonics J2, J3, J4 of an axisymmetric body.

    Potential (unnormalised zonal coefficients J_n, Legendre polynomials P_n,
    :math:`u = \hat{\mathbf k}\cdot\mathbf r / r` the sine of the latitude
    above the equator of the pole :math:`\hat{\mathbf k}`):

    .. math:: U = \frac{\mu}{r}\Big[1 - \sum_{n=2}^{4} J_n \Big(\frac{R}{r}\Big)^n P_n(u)\Big]

    Its gradient, in closed form for each n (using
    :math:`P'_{n+1} = (n+1) P_n + u P'_n`):

    .. math:: \mathbf a_n = \frac{\mu}{r^2} J_n \Big(\frac{R}{r}\Big)^n
              \big[P'_{n+1}(u)\,\hat{\mathbf r} - P'_n(u)\,\hat{\mathbf k}\big]

    with :math:`P'_2 = 3u`, :math:`P'_3 = (15u^2 - 3)/2`,
    :math:`P'_4 = (35u^3 - 15u)/2`, :math:`P'_5 = (315u^4 - 210u^2 + 15)/8`.
    For n = 2 this is the familiar :math:`-\tfrac32 J_2 \frac{\mu}{r^2}(\frac{R}{r})^2
    [(1 - 5u^2)\hat{\mathbf r} + 2u\hat{\mathbf k}]`.

    A zonal field is symmetric about the pole, so the body's rotation about it
    does not matter: only the pole direction in N is needed (precession of the
    pole is neglected).

    Args:
        mu: Gravitational parameter (m^3/s^2), > 0; default Earth's (MU_EARTH).
        radius: Reference (equatorial) radius R of the J_n (m), > 0; default
            Earth's (R_EARTH).
        J: Zonal coefficients starting at J2: ``[J2]``, ``[J2, J3]`` or
            ``[J2, J3, J4]`` (unnormalised, dimensionless); the degree is
            ``len(J) + 1``. Default Earth's J2, J3, J4: degree 4.
        pole_N: Direction of the body's spin axis in N components (-,
            normalised here); default N's z axis.
    """

    def __init__(self, mu: float = MU_EARTH, radius: float = R_EARTH,
                 J: Sequence[float] = (J2_EARTH, J3_EARTH, J4_EARTH),
                 pole_N: ArrayLike = (0.0, 0.0, 1.0)) -> None:
        self.mu = _positive("mu", mu)
        self.radius = _positive("radius", radius)
        try:
            coeffs = [float(j) for j in J]
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"J must be a sequence [J2, J3, J4] of numbers, got {J!r}") from None
        if not 1 <= len(coeffs) <= 3:
            raise ConfigurationError(
                f"J must hold 1 to 3 coefficients [J2, J3, J4], got {len(coeffs)}")
        for n, j in enumerate(coeffs, start=2):
            _real(f"J[{n - 2}] (J{n})", j)
        self.J = tuple(coeffs + [0.0] * (3 - len(coeffs)))
        self.pole_N = _unit_vector3("pole_N", pole_N)

    def acceleration(self, r_PS_N: ArrayLike) -> FloatArray:
        return self._acceleration(r_PS_N, point_mass=True)

    def harmonic_acceleration(self, r_PS_N: ArrayLike) -> FloatArray:
        """The zonal part alone: acceleration minus the point-mass term (m/s^2), (n, 3).

        Computed directly, not as a difference, so it keeps full relative
        precision (J4's term is 1e-8 of the point-mass term at 3 radii).
        """
        return self._acceleration(r_PS_N, point_mass=False)

    def kernel_params(self) -> FloatArray:
        """``[mu, R, J2, J3, J4, pole_N (3)]``: the parameters of its compiled
        evaluation (:func:`mbsim.compiled.scene_kernels.zonal_acceleration`)."""
        return np.array([self.mu, self.radius, *self.J, *self.pole_N])

    def _acceleration(self, r_PS_N: ArrayLike, point_mass: bool) -> FloatArray:
        r = np.ascontiguousarray(_points(r_PS_N))
        out = np.empty(r.shape)
        zonal_accelerations(self.kernel_params(), r, out, point_mass)
        return out

    def harmonic_potential(self, r_PS_N: ArrayLike) -> FloatArray:
        """The zonal part of the potential alone (m^2/s^2), shape (n,)."""
        r = _points(r_PS_N)
        rn = np.linalg.norm(r, axis=-1)
        u = (r @ self.pole_N) / rn
        q = self.radius / rn
        J2, J3, J4 = self.J
        p2 = (3.0 * u**2 - 1.0) / 2.0
        p3 = (5.0 * u**3 - 3.0 * u) / 2.0
        p4 = (35.0 * u**4 - 30.0 * u**2 + 3.0) / 8.0
        return -self.mu / rn * (J2 * q**2 * p2 + J3 * q**3 * p3 + J4 * q**4 * p4)

    def potential(self, r_PS_N: ArrayLike) -> FloatArray:
        r = _points(r_PS_N)
        return self.mu / np.linalg.norm(r, axis=-1) + self.harmonic_potential(r)

    def __repr__(self) -> str:
        return (f"ZonalHarmonicsGravityModel(mu={self.mu!r}, radius={self.radius!r}, "
                f"J={list(self.J)!r}, pole_N={self.pole_N.tolist()!r})")


def _rotate_N_to_B(sigma_BN: FloatArray, v_N: FloatArray) -> FloatArray:
    r"""``[BN] v_N`` per row for MRPs sigma_BN (n, 3) and vectors v_N (n, 3).

    The same as ``mrp_to_dcm(sigma_BN) @ v_N`` (:mod:`mbsim.attitude`, AMSS eq.
    3.154) expanded with ``s x (s x v) = s (s.v) - s^2 v``, so that no (n, 3, 3)
    matrices are built on the per-evaluation path::

        v_B = (1 - 8 s^2 d) v + 8 (s.v) d s - 4 (1 - s^2) d (s x v),  d = 1 / (1 + s^2)^2
    """
    s, v = sigma_BN, v_N
    ss = np.einsum("ij,ij->i", s, s)
    sv = np.einsum("ij,ij->i", s, v)
    d = 1.0 / ((1.0 + ss) * (1.0 + ss))
    sxv = s[:, _ROLL1] * v[:, _ROLL2] - s[:, _ROLL2] * v[:, _ROLL1]
    return ((1.0 - 8.0 * d * ss)[:, None] * v + (8.0 * d * sv)[:, None] * s
            - (4.0 * (1.0 - ss) * d)[:, None] * sxv)


# Index permutations for a row-wise cross product a x b = a[1,2,0] b[2,0,1] - a[2,0,1] b[1,2,0]
# (np.cross costs three times as much on small arrays).
_ROLL1 = np.array([1, 2, 0])
_ROLL2 = np.array([2, 0, 1])


def _cross_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of (n, 3) arrays (or a (3,) with an (n, 3))."""
    return a[..., _ROLL1] * b[..., _ROLL2] - a[..., _ROLL2] * b[..., _ROLL1]
