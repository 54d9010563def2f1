r"""Orbital-element feedback: a force from osculating element errors (the peer's
``OrbitalElementControl``, with ``orbElemConvert`` / ``orbElemOffset``).

Element errors of the current orbit from the target,

.. math:: \delta\mathbf{oe} = \big[(a - a_t)/a_t,\; e - e_t,\; i - i_t,\;
          \Omega - \Omega_t,\; \omega - \omega_t,\; M - M_t\big]

(angles wrapped to [-pi, pi], M the mean anomaly), give the control output
:math:`\mathbf y = K\,\delta\mathbf{oe} + K_I \int \delta\mathbf{oe}\,dt` and the force

.. math:: \mathbf f_H = -[B(\mathbf{oe})]^T \mathbf y, \qquad \mathbf f_N = [NH]\,\mathbf f_H

with H the LVLH frame of the current orbit (radial, along-track, orbit normal)
and B the 6 x 3 matrix of Gauss's variational equations
(:func:`gauss_control_matrix`): d(oe)/dt = B a_H for a perturbing
acceleration a_H (M: its change beyond the mean motion). The gains carry the
vehicle's mass (f is a force, N). With :math:`K` symmetric positive
semi-definite, :math:`V = \tfrac12 \delta\mathbf{oe}^T K\,\delta\mathbf{oe}`
decreases: :math:`\dot V = -\tfrac1m |B^T K\,\delta\mathbf{oe}|^2` (AMSS ch. 14).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.fsw.messages import ClassicElementsMsg, CmdForceInertialMsg
from mbsim.messages import FrameStateMsg, InMsg
from mbsim.model import Model
from mbsim.orbits import OrbitalElements, elements_to_rv, rv_to_elements

__all__ = ["OrbitalElementControl", "OsculatingElements", "gauss_control_matrix",
           "mean_anomaly", "true_anomaly", "lvlh_dcm"]


def mean_anomaly(f: float, e: float) -> float:
    """Mean anomaly (rad) of the true anomaly f (rad) on an ellipse of eccentricity e < 1."""
    E = 2.0 * math.atan2(math.sqrt(1.0 - e) * math.sin(f / 2.0),
                         math.sqrt(1.0 + e) * math.cos(f / 2.0))
    return E - e * math.sin(E)


def true_anomaly(M: float, e: float) -> float:
    """True anomaly (rad) of the mean anomaly M (rad), e < 1 (Newton on Kepler's equation)."""
    E = M if e < 0.8 else math.pi
    for _ in range(50):
        step = (E - e * math.sin(E) - M) / (1.0 - e * math.cos(E))
        E -= step
        if abs(step) < 1e-15:
            break
    return 2.0 * math.atan2(math.sqrt(1.0 + e) * math.sin(E / 2.0),
                            math.sqrt(1.0 - e) * math.cos(E / 2.0))


def gauss_control_matrix(mu: float, oe: OrbitalElements) -> np.ndarray:
    """Gauss's variational equations, (6, 3): rows d/dt of [a / a, e, i, raan,
    argp, M (beyond n)] per unit acceleration (m/s^2) along [radial,
    along-track, orbit normal] (Schaub & Junkins, AMSS, ch. 12); elliptic, non-equatorial,
    non-circular orbits (the rows of argp and M divide by e, raan's by sin i)."""
    a, e, i, w, f = oe.a, oe.e, oe.i, oe.argp, oe.f
    if not (0.0 < e < 1.0 and math.sin(i) != 0.0 and a > 0.0):
        raise ConfigurationError(
            f"gauss_control_matrix: classical elements are singular or not elliptic here "
            f"(a = {a!r} m, e = {e!r}, i = {i!r} rad): argp and M need 0 < e < 1, raan "
            f"needs sin i != 0")
    eta = math.sqrt(1.0 - e * e)
    p = a * (1.0 - e * e)
    h = math.sqrt(mu * p)
    r = p / (1.0 + e * math.cos(f))
    th = w + f
    sf, cf, st, ct = math.sin(f), math.cos(f), math.sin(th), math.cos(th)
    return np.array([
        [2.0 * a * e * sf / h, 2.0 * a * p / (h * r), 0.0],
        [p * sf / h, ((p + r) * cf + r * e) / h, 0.0],
        [0.0, 0.0, r * ct / h],
        [0.0, 0.0, r * st / (h * math.sin(i))],
        [-p * cf / (h * e), (p + r) * sf / (h * e), -r * st * math.cos(i) / (h * math.sin(i))],
        [eta * (p * cf - 2.0 * r * e) / (h * e), -eta * (p + r) * sf / (h * e), 0.0],
    ])


def lvlh_dcm(r_N: np.ndarray, v_N: np.ndarray) -> np.ndarray:
    """[HN] (3, 3): rows radial, along-track, orbit normal of the orbit through
    r_N (m) with velocity v_N (m/s)."""
    ir = r_N / np.linalg.norm(r_N)
    h = np.cross(r_N, v_N)
    ih = h / np.linalg.norm(h)
    return np.array([ir, np.cross(ih, ir), ih])


def _elements(payload: Any) -> OrbitalElements:
    return OrbitalElements(float(payload.a), float(payload.e), float(payload.i),
                           float(payload.raan), float(payload.argp), float(payload.f))


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class OsculatingElements(Model):
    """The osculating elements of a frame's orbit, optionally offset (a reference
    orbit next to a chief's).

    Input: ``state_in_msg`` (FrameStateMsg), relative to the central body at
    N's origin. Output: ``elements_out_msg`` (ClassicElementsMsg): the elements
    plus ``offset`` = [da (m), de, di, draan, dargp, dM (rad)], the anomaly offset
    applied to the mean anomaly.

    Args:
        mu: Gravitational parameter of the central body (m^3/s^2), > 0.
        offset: (6,) element offsets (default zero).
        name: Model name.
    """

    def __init__(self, mu: float, offset: ArrayLike = (0.0,) * 6,
                 name: str | None = None) -> None:
        super().__init__(name)
        self.mu = _checks.scalar(self.name, "mu", mu, positive=True)
        self.offset = _checks.array(self.name, "offset", offset, (6,))
        self.state_in_msg = InMsg(FrameStateMsg, self, "state_in_msg")
        self.elements_out_msg = ClassicElementsMsg(f"{self.name}.elements_out_msg")

    def update(self, t: float) -> None:
        s = self.state_in_msg.read()
        oe = rv_to_elements(self.mu, s.r_BN_N, s.v_BN_N)
        if not 0.0 <= oe.e < 1.0:
            raise ConfigurationError(f"{self.name}: the orbit at t = {t:.9g} s is not elliptic "
                                     f"(e = {oe.e:.6g})")
        da, de, di, dO, dw, dM = self.offset
        e = oe.e + de
        f = oe.f if dM == 0.0 and de == 0.0 else true_anomaly(mean_anomaly(oe.f, oe.e) + dM, e)
        self.elements_out_msg.write(time=t, a=oe.a + da, e=e, i=oe.i + di, raan=oe.raan + dO,
                                    argp=oe.argp + dw, f=f)


class OrbitalElementControl(Model):
    """Orbital-element feedback to an inertial force (module docstring for the law).

    Inputs: ``target_oe_in_msg`` and ``current_oe_in_msg`` (ClassicElementsMsg).
    Output: ``force_out_msg`` (CmdForceInertialMsg, N, N components).

    With an integral gain the integral of the errors is a continuous state
    (``integral``, (6,), the units of the errors times s): run the model in a
    scene's dynamics task then, so that it is integrated with the vehicle.

    Args:
        mu: Gravitational parameter of the central body (m^3/s^2), > 0.
        K: (6, 6) proportional gain (N m/s per unit error: the inverse units of B).
        Ki: (6, 6) integral gain (K's units per s), or None for none.
        name: Model name.
    """

    def __init__(self, mu: float, K: ArrayLike, Ki: ArrayLike | None = None,
                 name: str | None = None) -> None:
        super().__init__(name)
        self.mu = _checks.scalar(self.name, "mu", mu, positive=True)
        self.K = _checks.array(self.name, "K", K, (6, 6))
        self.Ki = None if Ki is None else _checks.array(self.name, "Ki", Ki, (6, 6))
        self.integral = self.register_state("integral", 6) if self.Ki is not None else None
        self.target_oe_in_msg = InMsg(ClassicElementsMsg, self, "target_oe_in_msg")
        self.current_oe_in_msg = InMsg(ClassicElementsMsg, self, "current_oe_in_msg")
        self.force_out_msg = CmdForceInertialMsg(f"{self.name}.force_out_msg")

    def reset(self, t: float) -> None:
        if self.integral is not None and not self.integral.is_bound:
            raise ConfigurationError(
                f"{self.name}: with an integral gain Ki its integral is a continuous state; "
                f"add the model to a scene's dynamics task (scene.add_model_to_dynamics_task)")

    def element_errors(self) -> np.ndarray:
        """delta oe (6,) of the current elements from the target (module docstring)."""
        oe = _elements(self.current_oe_in_msg.read())
        ref = _elements(self.target_oe_in_msg.read())
        return np.array([(oe.a - ref.a) / ref.a, oe.e - ref.e, _wrap(oe.i - ref.i),
                         _wrap(oe.raan - ref.raan), _wrap(oe.argp - ref.argp),
                         _wrap(mean_anomaly(oe.f, oe.e) - mean_anomaly(ref.f, ref.e))])

    def update(self, t: float) -> None:
        err = self.element_errors()
        y = self.K @ err
        if self.integral is not None and self.Ki is not None:
            self.integral.derivative[:] = err
            y = y + self.Ki @ self.integral.value
        oe = _elements(self.current_oe_in_msg.read())
        r_N, v_N = elements_to_rv(self.mu, oe)
        f_H = -gauss_control_matrix(self.mu, oe).T @ y
        self.force_out_msg.write(time=t, force_request_N=lvlh_dcm(r_N, v_N).T @ f_H)
