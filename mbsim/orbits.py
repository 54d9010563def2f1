"""Classical orbital elements and inertial position/velocity (two-body problem).

Elements: semi-major axis ``a`` (m; negative for hyperbolas), eccentricity ``e``,
inclination ``i``, right ascension of the ascending node ``raan``, argument of
periapsis ``argp`` and true anomaly ``f`` (rad). Vectors are in the inertial
frame N centred on the attracting body; ``mu`` in m^3/s^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["OrbitalElements", "elements_to_rv", "rv_to_elements"]


@dataclass(frozen=True)
class OrbitalElements:
    """Classical orbital elements of a two-body orbit (SI units, angles in rad)."""

    a: float  #: semi-major axis (m), negative for a hyperbola
    e: float  #: eccentricity (-), >= 0
    i: float  #: inclination (rad)
    raan: float  #: right ascension of the ascending node (rad)
    argp: float  #: argument of periapsis (rad)
    f: float  #: true anomaly (rad)


def _rotation_PN(raan: float, i: float, argp: float) -> np.ndarray:
    """[NP]: perifocal (P: periapsis, in-plane normal, angular momentum) to N."""
    cO, sO = np.cos(raan), np.sin(raan)
    ci, si = np.cos(i), np.sin(i)
    cw, sw = np.cos(argp), np.sin(argp)
    return np.array([
        [cO * cw - sO * sw * ci, -cO * sw - sO * cw * ci, sO * si],
        [sO * cw + cO * sw * ci, -sO * sw + cO * cw * ci, -cO * si],
        [sw * si, cw * si, ci],
    ])


def elements_to_rv(mu: float, oe: OrbitalElements) -> tuple[np.ndarray, np.ndarray]:
    """``(r_BN_N (3,) m, v_BN_N (3,) m/s)`` of an orbit given by its elements,
    about a body of gravitational parameter ``mu`` (m^3/s^2)."""
    if not mu > 0:
        raise ValueError(f"mu must be > 0 m^3/s^2, got {mu}")
    if oe.e < 0 or (oe.e < 1) != (oe.a > 0):
        raise ValueError(f"inconsistent elements: a = {oe.a} m with e = {oe.e}")
    p = oe.a * (1 - oe.e**2)
    r = p / (1 + oe.e * np.cos(oe.f))
    r_P = r * np.array([np.cos(oe.f), np.sin(oe.f), 0.0])
    v_P = np.sqrt(mu / p) * np.array([-np.sin(oe.f), oe.e + np.cos(oe.f), 0.0])
    NP = _rotation_PN(oe.raan, oe.i, oe.argp)
    return NP @ r_P, NP @ v_P


def rv_to_elements(mu: float, r_N: np.ndarray, v_N: np.ndarray) -> OrbitalElements:
    """The elements of the orbit through ``r_N`` (m) with velocity ``v_N`` (m/s)
    about a body of gravitational parameter ``mu`` (m^3/s^2).

    Angles undefined for circular or equatorial orbits (argp, raan) are set to 0
    and the remaining angle is measured from the node or the x axis.
    """
    r_N, v_N = np.asarray(r_N, dtype=float), np.asarray(v_N, dtype=float)
    r = np.linalg.norm(r_N)
    h = np.cross(r_N, v_N)
    e_vec = np.cross(v_N, h) / mu - r_N / r
    e = float(np.linalg.norm(e_vec))
    a = 1.0 / (2.0 / r - v_N @ v_N / mu)
    i = float(np.arccos(np.clip(h[2] / np.linalg.norm(h), -1.0, 1.0)))
    node = np.cross([0.0, 0.0, 1.0], h)
    n = np.linalg.norm(node)
    has_node = n > 1e-12 * np.linalg.norm(h)  # false for an equatorial orbit
    raan = float(np.arctan2(node[1], node[0]) % (2 * np.pi)) if has_node else 0.0
    node_hat = node / n if has_node else np.array([1.0, 0.0, 0.0])
    w_hat = h / np.linalg.norm(h)

    def angle(u: np.ndarray, w: np.ndarray) -> float:
        return float(np.arctan2(np.cross(u, w) @ w_hat, u @ w) % (2 * np.pi))

    if e > 1e-12:
        argp, f = angle(node_hat, e_vec), angle(e_vec, r_N)
    else:
        argp, f = 0.0, angle(node_hat, r_N)
    return OrbitalElements(a=float(a), e=e, i=i, raan=raan, argp=argp, f=f)
