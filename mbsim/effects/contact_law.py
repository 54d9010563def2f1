r"""The compliant contact law of :class:`~mbsim.effects.contact.CompliantContact`.

At a contact point with penetration depth :math:`\delta` (m, > 0 when the two
geoms overlap) and penetration rate :math:`\dot\delta` (m/s), the normal force
(N) is Hunt and Crossley's,

.. math:: F_n = \max\big(0,\; k\,\delta^p\,(1 + d\,\dot\delta)\big),

a spring of stiffness k (N/m^p) and exponent p (1: linear, 3/2: Hertz's
sphere) whose damping grows with the depth, so that the force is zero at the
first touch and at separation: the ODE's right-hand side stays continuous and
an adaptive integrator does not have to resolve a jump (a Kelvin-Voigt
spring-damper, k delta + c delta_dot, jumps by c v0 at the touch). The clamp
keeps the surfaces from pulling. Friction is Coulomb's, regularised near zero
slip so that the force is a smooth function of the state,

.. math:: \mathbf F_t = -\mu F_n\,\frac{\mathbf v_t}{\sqrt{|\mathbf v_t|^2 + v_\epsilon^2}},

with :math:`\mathbf v_t` (m/s) the tangential slip velocity. For
:math:`|\mathbf v_t| \gg v_\epsilon` this is :math:`\mu F_n` opposing the slip
(relative deviation :math:`v_\epsilon^2 / 2|\mathbf v_t|^2`); below
:math:`v_\epsilon` it is a viscous friction :math:`\mu F_n / v_\epsilon`, so a
body on a slope creeps at a speed that shrinks with :math:`v_\epsilon`.

**Restitution.** Two bodies meeting at speed :math:`v_0` along the normal, with
an effective mass m, follow :math:`m\ddot\delta = -k\delta^p(1 + d\dot\delta)`.
With :math:`w = \dot\delta`, :math:`m w\,dw/d\delta = -k\delta^p(1 + d w)`
separates; integrating from the touch (:math:`\delta = 0`, :math:`w = v_0`) to the
separation (:math:`\delta = 0`, :math:`w = -e v_0`) gives, whatever k, p and m,

.. math:: d v_0\,(1 + e) = \ln\frac{1 + d v_0}{1 - e\,d v_0},

so the coefficient of restitution e depends on :math:`d v_0` alone
(:func:`restitution`; :func:`damping_for_restitution` inverts it): 1 at
:math:`d = 0`, about :math:`1 - \tfrac23 d v_0` for small :math:`d v_0`, and lower for
faster impacts, as measured for most materials. (:math:`1 - e d v_0 > 0`: the
clamp never acts in such a collision.)

**Stiffness-limited step.** Linearised about the current state the contact is a
spring :math:`k_l = p k \delta^{p-1}(1 + d\dot\delta)` with a damper
:math:`c_l = k d \delta^p` along the normal, of eigenvalues
:math:`\lambda = -\omega_l(\zeta \pm \sqrt{\zeta^2 - 1})`,
:math:`\omega_l = \sqrt{k_l/m_n}`, :math:`\zeta = c_l/(2\sqrt{k_l m_n})`, and a
viscous decay of the slip at the rate :math:`\lambda_t = g / m_t`, with the
friction's slope :math:`g = \mu F_n / \sqrt{|\mathbf v_t|^2 + v_\epsilon^2}`
(:math:`\mu F_n / v_\epsilon` when sticking); :math:`m_n`, :math:`m_t` are the
effective masses along the normal and the tangents. Explicit Runge-Kutta
methods are stable for :math:`h|\lambda| \lesssim 2` (Euler on the real axis 2,
RK4 about 2.8), so the step limit is the smaller of :func:`stable_step`,
:math:`2/|\lambda|_{max}` (:math:`2/\omega_l` for an underdamped contact), and
:func:`friction_step`, :math:`2/\lambda_t`. Beyond it a fixed-step
integrator does not blow up in the friction (the force is bounded by
:math:`\mu F_n`) but chatters: the slip flips sign within steps instead of
decaying, and a rolling body never quite rolls. To resolve a contact, take
10-20 steps per contact duration, about :math:`\pi/\omega_l` at the deepest point.

**Choosing parameters.** Pick the largest penetration you accept under the
steady load W (N) the contact carries, :math:`\delta_s = (W/k)^{1/p}` (a lander
of weight m g on four feet, p = 1: :math:`k = m g / (4\delta_s)`); the stiffer,
the smaller the step (:math:`\omega = \sqrt{k/m}` for p = 1). Pick d from the
restitution wanted at the expected impact speed (:func:`damping_for_restitution`),
:math:`\mu` from the materials, and :math:`v_\epsilon` well below the slip speeds
of interest (the sliding deceleration is :math:`\mu g` to :math:`v_\epsilon^2/2v^2`)
but not so small that sticking becomes stiff: sticking is a viscous law of
slope :math:`\mu F_n / v_\epsilon`, whose time constant
:math:`m v_\epsilon/(\mu F_n)` also bounds the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from mbsim.compiled.jit import jit
from mbsim.errors import ConfigurationError

__all__ = ["ContactParameters", "restitution", "damping_for_restitution", "stable_step",
           "friction_step", "contact_force"]


def _positive(what: str, name: str, value: float) -> float:
    x = float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise ConfigurationError(f"{what}: {name} must be a finite number > 0, got {value!r}")
    return x


def _nonnegative(what: str, name: str, value: float) -> float:
    x = float(value)
    if not (math.isfinite(x) and x >= 0.0):
        raise ConfigurationError(f"{what}: {name} must be a finite number >= 0, got {value!r}")
    return x


@dataclass(frozen=True)
class ContactParameters:
    """The law's parameters for one pair of geoms (or the defaults).

    Attributes:
        stiffness: k (N/m^p), > 0.
        exponent: p (-), >= 1 (1 linear, 1.5 Hertz).
        damping: Hunt-Crossley damping factor d (s/m), >= 0.
        friction: Coulomb coefficient mu (-), >= 0.
        slip_velocity: Regularisation speed v_eps (m/s), > 0.
    """

    stiffness: float = 1.0e4
    exponent: float = 1.0
    damping: float = 0.2
    friction: float = 0.5
    slip_velocity: float = 1.0e-3

    @classmethod
    def checked(cls, what: str, stiffness: float, exponent: float, damping: float,
                friction: float, slip_velocity: float) -> ContactParameters:
        """Parameters validated, errors naming ``what`` (the pair) and the parameter."""
        p = float(exponent)
        if not (math.isfinite(p) and p >= 1.0):
            raise ConfigurationError(f"{what}: exponent must be a finite number >= 1 (1 linear, "
                                     f"1.5 Hertz), got {exponent!r}")
        return cls(_positive(what, "stiffness", stiffness), p,
                   _nonnegative(what, "damping", damping),
                   _nonnegative(what, "friction", friction),
                   _positive(what, "slip_velocity", slip_velocity))


def _restitution_residual(e: float, x: float) -> float:
    """The restitution relation with x = d v0, as f(e) = 0 (module docstring)."""
    return math.log1p(x) - math.log1p(-e * x) - x * (1.0 + e)


def restitution(damping: float, speed: float) -> float:
    """The law's coefficient of restitution (-) for damping factor d (s/m) and
    impact speed v0 (m/s): the root of the relation in the module docstring."""
    x = _nonnegative("restitution", "damping", damping) * _positive("restitution", "speed",
                                                                     speed)
    if x == 0.0:
        return 1.0
    # f(0) = log1p(x) - x < 0 and f -> +inf as e -> 1/x (or f(1) > 0 for x < 1)
    hi = min(1.0, (1.0 - 1e-15) / x)
    return float(brentq(_restitution_residual, 0.0, hi, args=(x,), xtol=1e-15, rtol=1e-14))


def damping_for_restitution(e: float, speed: float) -> float:
    """The damping factor d (s/m) that gives restitution ``e`` (-, 0 < e <= 1)
    at impact speed ``speed`` (m/s)."""
    e = float(e)
    if not 0.0 < e <= 1.0:
        raise ConfigurationError(f"damping_for_restitution: e must be in (0, 1], got {e!r}")
    v0 = _positive("damping_for_restitution", "speed", speed)
    if e == 1.0:
        return 0.0
    if e > 1.0 - 1e-6:
        raise ConfigurationError(f"damping_for_restitution: e = {e!r} is within 1e-6 of 1, "
                                 "beyond this inversion's accuracy; use damping = 0 for e = 1")
    # The residual in x = d v0 is -x^2 (1 - e^2) / 2 for small x (the root is near
    # 3 (1 - e) / 2 for e near 1) and +inf as x -> 1/e.
    x = brentq(lambda x: _restitution_residual(e, x), 1e-3 * (1.0 - e), (1.0 - 1e-15) / e,
               xtol=1e-15, rtol=1e-14)
    return float(x / v0)


@jit
def stable_step(stiffness: float, damping: float, m_eff: float) -> float:
    """``2 / |lambda|_max`` (s) of a linear spring ``stiffness`` (N/m) with a damper
    ``damping`` (N s/m) on a mass ``m_eff`` (kg): the largest step an explicit
    Runge-Kutta method takes stably (module docstring)."""
    omega = math.sqrt(stiffness / m_eff)
    zeta = damping / (2.0 * math.sqrt(stiffness * m_eff))
    if zeta > 1.0:
        return 2.0 / (omega * (zeta + math.sqrt(zeta * zeta - 1.0)))
    return 2.0 / omega


@jit
def friction_step(slope: float, m_eff: float) -> float:
    """``2 / lambda`` (s) of the regularised friction's viscous decay of slip,
    ``lambda = slope / m_eff``, with ``slope = mu F_n / sqrt(|v_t|^2 + v_eps^2)``
    (N s/m) and the effective mass ``m_eff`` (kg) along the slip; inf without
    friction (module docstring)."""
    if slope <= 0.0:
        return math.inf
    return 2.0 * m_eff / slope


@jit
def contact_force(depth: float, v_rel: tuple[float, float, float],
                  normal: tuple[float, float, float], params: np.ndarray
                  ) -> tuple[float, float, float, float, tuple[float, float, float]]:
    """The law at one contact.

    Args:
        depth: delta, m, > 0 in penetration.
        v_rel: m/s, velocity of the second geom's contact point relative to the
            first's.
        normal: unit normal from the first geom to the second.
        params: (5,) stiffness, exponent, damping, friction, slip_velocity
            (:class:`ContactParameters`' order and units).
    Returns:
        ``(F_n, k_l, c_l, g, F)``: the normal force (N), the normal law's
        linearised stiffness (N/m) and damping (N s/m), the friction's slope
        ``mu F_n / sqrt(|v_t|^2 + v_eps^2)`` (N s/m), and the force (N) on the
        second geom (the first takes -F), in the axes of ``v_rel``.
    """
    k, p, d, mu, v_eps = params[0], params[1], params[2], params[3], params[4]
    (vx, vy, vz), (nx, ny, nz) = v_rel, normal
    v_n = vx * nx + vy * ny + vz * nz
    spring = k * depth ** p
    rate = 1.0 - d * v_n  # 1 + d delta_dot, delta_dot = -v_n
    f_n = max(0.0, spring * rate)
    tx, ty, tz = vx - v_n * nx, vy - v_n * ny, vz - v_n * nz
    slope = mu * f_n / math.sqrt(tx * tx + ty * ty + tz * tz + v_eps * v_eps)
    k_l = max(p * k * depth ** (p - 1.0) * rate, k * 2.220446049250313e-16)
    force = (f_n * nx - slope * tx, f_n * ny - slope * ty, f_n * nz - slope * tz)
    return f_n, k_l, spring * d, slope, force
