"""Pluggable integrators for dynamic objects (the scene, or any DynamicObject).

States live on a manifold: attitude quaternions are never advanced by adding to
them. An integrator therefore works with two sizes: the coordinates ``y``
(``system.n_y``) and the tangent vectors ``dy`` (``system.n_t``) in which
derivatives, stage combinations and errors live. The system describes the
map between them once, as a :class:`Manifold`; the integrators apply it in
compiled kernels (``mbsim.compiled.scene_kernels``), so a stage costs one call.

The system protocol (implemented by :class:`mbsim.dynamic_object.DynamicObject`):

* ``n_y``, ``n_t``: sizes.
* ``manifold``: a :class:`Manifold` of those sizes.
* ``derivative(t, y) -> (n_t,)`` array (may be a reused buffer: copy it).
* ``event_error(y0, y1, scale) -> float``: events inside a step (a joint
  reaching its stop) in units of the tolerance ``scale`` (n_t,); adaptive
  methods reject steps where it exceeds 1, which locates the events.
* ``accept_step(t, y, h)``: called with the end state of every accepted step
  (of size h); may project it in place onto the system's constraints (joint
  locks and stops).
* ``tangent_names()``: a name for every tangent component (error messages).
* for stochastic states, ``n_w`` (the number of Wiener processes) and
  ``diffusion_increment(dW, out)``: ``out`` (n_t,) = G dW for Wiener increments
  dW (n_w,), with the diffusion G of the last ``derivative`` evaluation
  (:class:`EulerMaruyama`).
* optionally ``propagate_rk(t0, h, n, y, tableau, work) -> int | None``: take
  ``n`` fixed steps of size ``h`` of the explicit Runge-Kutta method
  ``tableau = (A, B, C, lie_correction)`` from ``(t0, y)`` in place, with the
  work arrays ``work = (K, dy, y_stage, scratch)`` of :class:`ExplicitRungeKutta`
  (K holding the last step's stages after it), in one compiled call when the
  system can, returning the evaluations done; None: it cannot, step in Python.
  ``n = 1`` is one step with no ``accept_step`` (the caller's loop does it):
  systems with constraints to project between steps take only that.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from mbsim.compiled import scene_kernels as _k
from mbsim.compiled.jit import as_python
from mbsim.errors import ConfigurationError, IntegrationError
from mbsim.seeding import seed_sequence

__all__ = [
    "Integrator",
    "ExplicitRungeKutta",
    "ExplicitEuler",
    "RK4",
    "RKF45",
    "DOP853",
    "EulerMaruyama",
    "Manifold",
    "OdeSystem",
]

_rk_steps = as_python(_k.rk_steps)  # the one stage loop, here around system.derivative


def _coverage(indices: np.ndarray, n: int) -> str:
    """What keeps ``indices`` from covering 0..n-1 exactly once (first few of each)."""
    counts = np.bincount(indices[(indices >= 0) & (indices < n)], minlength=n)
    faults = {"missing": np.flatnonzero(counts == 0), "repeated": np.flatnonzero(counts > 1),
              "out of range": np.unique(indices[(indices < 0) | (indices >= n)])}
    return ", ".join(f"{kind} {idx[:5].tolist()}" for kind, idx in faults.items() if len(idx))


@dataclass(frozen=True)
class Manifold:
    """How a state ``y`` (n_y,) and its tangent ``dy`` (n_t,) correspond.

    * Euclidean components: ``y[eu_y[k]]`` has tangent ``dy[eu_t[k]]``;
      ``y ⊕ h dy`` adds, and a component's magnitude (for relative
      tolerances) is ``|y|``.
    * Rotations: ``y[rot_q[b] : rot_q[b] + 4]`` is a unit quaternion (w x y z)
      of a frame relative to its parent, with tangent ``dy[rot_v[b] : + 3]``,
      the angular velocity in the frame's own axes (MuJoCo's free and ball
      joints): ``y ⊕ h dy`` is ``q ⊗ exp(h dy / 2)``; its magnitude is 1 rad.
      With ``lie_correction`` the Runge-Kutta stages pass these rates through
      ``dexp^-1`` (Munthe-Kaas); without it a method drops to second order in
      attitude whenever the body rate changes.

    Every y and every tangent index appears exactly once. All arrays int64.
    """

    eu_y: np.ndarray
    eu_t: np.ndarray
    rot_q: np.ndarray
    rot_v: np.ndarray

    @classmethod
    def euclidean(cls, n: int) -> Manifold:
        """R^n: y and dy alike."""
        idx = np.arange(n, dtype=np.int64)
        empty = np.zeros(0, dtype=np.int64)
        return cls(idx, idx.copy(), empty, empty.copy())

    @classmethod
    def of(cls, n_y: int, n_t: int, eu_y: Any, eu_t: Any, rot_q: Any, rot_v: Any) -> Manifold:
        """Check and build; a ConfigurationError (a ValueError) names the first
        inconsistency: ``eu_y``/``eu_t`` (k,) pair Euclidean state and tangent
        indices, ``rot_q``/``rot_v`` (b,) the first indices of each rotation's
        quaternion (4 in y) and rate (3 in dy)."""
        arrays = [np.asarray(a, dtype=np.int64).reshape(-1) for a in (eu_y, eu_t, rot_q, rot_v)]
        eu_y, eu_t, rot_q, rot_v = arrays
        if len(eu_y) != len(eu_t) or len(rot_q) != len(rot_v):
            raise ConfigurationError(
                f"Manifold: {len(eu_y)} eu_y for {len(eu_t)} eu_t, {len(rot_q)} rot_q for "
                f"{len(rot_v)} rot_v; give each state index its tangent index")
        ys = np.concatenate([eu_y, (rot_q[:, None] + np.arange(4)).reshape(-1)])
        ts = np.concatenate([eu_t, (rot_v[:, None] + np.arange(3)).reshape(-1)])
        if sorted(ys.tolist()) != list(range(n_y)):
            raise ConfigurationError(
                f"Manifold: state indices do not cover 0..{n_y - 1} exactly once "
                f"({_coverage(ys, n_y)}); list each in eu_y or in one rot_q quaternion")
        if sorted(ts.tolist()) != list(range(n_t)):
            raise ConfigurationError(
                f"Manifold: tangent indices do not cover 0..{n_t - 1} exactly once "
                f"({_coverage(ts, n_t)}); list each in eu_t or in one rot_v rate")
        return cls(eu_y, eu_t, rot_q, rot_v)

    def step(self, y: np.ndarray, dy: np.ndarray, h: float, out: np.ndarray) -> None:
        """``out = y ⊕ h dy``; shapes (n_y,), (n_t,), (n_y,)."""
        _k.manifold_step(y, dy, float(h), out, self.eu_y, self.eu_t, self.rot_q, self.rot_v)


class OdeSystem(Protocol):
    n_y: int
    n_t: int
    manifold: Manifold

    def derivative(self, t: float, y: np.ndarray) -> np.ndarray: ...
    def event_error(self, y0: np.ndarray, y1: np.ndarray, scale: np.ndarray) -> float: ...
    def accept_step(self, t: float, y: np.ndarray, h: float) -> None: ...
    def tangent_names(self) -> list[str]: ...


class Integrator(ABC):
    """Base class of integrators.

    Contract for implementers:

    1. ``propagate(system, t0, t1, y)`` advances ``y`` (shape (system.n_y,), in
       place) from ``t0`` to exactly ``t1`` (s). The simulation calls it once
       per interval between task ticks, so a step never crosses a tick. The
       base class implements it: fixed-step methods take equal substeps of at
       most ``max_step`` (one step per interval by default); adaptive methods
       (``adaptive = True``) run the step-size control loop.
    2. A subclass implements one method, ``step(system, t, y, h, y_out)``: one
       step of size ``h`` from ``(t, y)``, writing the result into ``y_out``
       and returning the error norm (<= 1 means acceptable) for adaptive
       methods, or None. It must call ``system.derivative`` only through
       ``self._f`` so evaluations are counted.
    3. ``order`` is the order of the propagated solution; adaptive methods
       also set ``error_order`` (the lower order of the embedded pair), which
       the step controller uses.
    4. ``prepare(system)`` is called before the first step on a system (and when
       its size changes) to allocate work arrays; allocate nothing in ``step``.
    5. ``state_dict``/``load_state_dict`` carry anything that influences the
       next step (the adaptive step size), so a restored run is bit-identical.

    Statistics: ``n_evaluations``, ``n_steps``, ``n_rejected``.
    """

    order: int = 1
    error_order: int | None = None
    adaptive: bool = False

    def __init__(self, max_step: float | None = None) -> None:
        if max_step is not None and not (max_step > 0 and math.isfinite(max_step)):
            raise ConfigurationError(
                f"max_step must be a positive number of seconds, got {max_step}")
        self.max_step = max_step
        self.n_evaluations = 0
        self.n_steps = 0
        self.n_rejected = 0
        self._prepared_for: tuple[int, int, int] | None = None

    def _f(self, system: OdeSystem, t: float, y: np.ndarray) -> np.ndarray:
        self.n_evaluations += 1
        return system.derivative(t, y)

    def prepare(self, system: OdeSystem) -> None:
        self._y_tmp = np.empty(system.n_y)
        self._prepared_for = (id(system.manifold), system.n_y, system.n_t)

    def is_prepared_for(self, system: OdeSystem) -> bool:
        """Whether the work arrays of :meth:`prepare` fit ``system``'s state as it is now."""
        return self._prepared_for == (id(system.manifold), system.n_y, system.n_t)

    def fixed_step_arrays(self, system: OdeSystem) -> tuple[tuple, tuple] | None:
        """``(tableau, work)`` of a fixed-step Runge-Kutta method prepared for
        ``system``: the arrays a system's compiled ``propagate_rk`` takes (see
        :class:`ExplicitRungeKutta`). None for other methods, or before ``prepare``."""
        return None

    def propagate(self, system: OdeSystem, t0: float, t1: float, y: np.ndarray) -> None:
        """Advance ``y`` in place from ``t0`` to ``t1`` (seconds)."""
        if not self.is_prepared_for(system):
            self.prepare(system)
        interval = t1 - t0
        if interval <= 0.0:
            return
        n = self.substeps(interval)
        h = interval / n
        out = self._y_tmp
        for i in range(n):
            t = t0 + i * h
            self.step(system, t, y, h, out)
            y[:] = out
            system.accept_step(t + h, y, h)
            self.n_steps += 1

    def substeps(self, interval: float) -> int:
        """Equal fixed steps of at most ``max_step`` in ``interval`` (s), as
        ``mbsim.compiled.scene_kernels.fixed_substeps`` counts them."""
        return int(_k.fixed_substeps(float(interval), self.max_step or 0.0))

    @abstractmethod
    def step(self, system: OdeSystem, t: float, y: np.ndarray, h: float, y_out: np.ndarray
             ) -> float | None:
        """One step of size ``h`` from ``(t, y)`` into ``y_out``; see the contract."""

    def state_dict(self) -> dict[str, Any]:
        return {"n_evaluations": self.n_evaluations, "n_steps": self.n_steps,
                "n_rejected": self.n_rejected}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.n_evaluations = state["n_evaluations"]
        self.n_steps = state["n_steps"]
        self.n_rejected = state["n_rejected"]

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class TableauArray(np.ndarray):
    """Coefficients of a Butcher tableau: ``A`` (s, s), ``B``, ``C`` (s,), ``E`` (s,)
    (:class:`ExplicitRungeKutta`). A plain float64 array otherwise; its own type
    keeps ``help()`` of a method on the method, not on numpy's array."""


class ExplicitRungeKutta(Integrator):
    """An explicit Runge-Kutta method given by its Butcher tableau.

    Subclasses set ``A`` (s, s), ``B`` (s,), ``C`` (s,) and, if adaptive, ``E``
    (s,) = B - B_embedded, plus ``order``/``error_order``. Stages combine
    tangent vectors and map them onto the manifold with ``system.integrate``;
    with ``lie_correction`` (the default) each stage's rotational rate is passed
    through ``dexp^-1`` (Munthe-Kaas), which keeps the method's order on
    rotating bodies; MuJoCo 4's own ``mj_RungeKutta`` gives the same RK4 steps
    to round-off (tested). ``lie_correction=False`` gives the plain scheme of
    earlier MuJoCo releases, second order in attitude when the body rate varies.

    Args:
        rtol, atol: Relative and absolute tolerances (adaptive methods), scalars
            or arrays of shape (system.n_t,), applied per component:
            ``|err_i| <= atol_i + rtol_i * |y_i|`` for every i (max norm), so a
            large orbital velocity does not loosen a small joint rate's error.
        max_step: Largest step (s). Fixed-step methods subdivide each interval
            into equal steps no larger than this; adaptive ones cap their step.
        min_step: Floor of the adaptive step (s); below it the run stops with
            an IntegrationError naming the worst state component.
        lie_correction: See above.

    All arguments are keywords (``RK4(max_step=0.01)``): a fixed-step method
    given rtol, atol or min_step raises, rather than ignore them.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    E: np.ndarray | None = None  # B - B_embedded, the error weights
    safety = 0.9
    min_factor = 0.2
    max_factor = 5.0

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name in ("A", "B", "C", "E", "_E3"):
            value = cls.__dict__.get(name)
            if value is not None:
                setattr(cls, name, np.array(value, dtype=float).view(TableauArray))

    def __init__(self, *, rtol: float | np.ndarray | None = None,
                 atol: float | np.ndarray | None = None, max_step: float | None = None,
                 min_step: float | None = None, lie_correction: bool = True) -> None:
        super().__init__(max_step)
        given = [k for k, v in (("rtol", rtol), ("atol", atol), ("min_step", min_step))
                 if v is not None]
        if given and not self.adaptive:
            raise ConfigurationError(
                f"{type(self).__name__} is a fixed-step method: {', '.join(given)} would have "
                "no effect; give max_step (s), the largest step, or use an adaptive method "
                "(RKF45, DOP853)")
        rtol = 1e-6 if rtol is None else rtol
        atol = 1e-9 if atol is None else atol
        min_step = 1e-9 if min_step is None else min_step
        for label, tol in (("rtol", rtol), ("atol", atol)):
            arr = np.asarray(tol, dtype=float)
            if not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise ConfigurationError(f"{label} must be finite and >= 0, got {tol}")
        if self.adaptive and np.all(np.asarray(rtol) == 0) and np.all(np.asarray(atol) == 0):
            raise ConfigurationError("rtol and atol cannot both be zero")
        if not min_step > 0:
            raise ConfigurationError(f"min_step must be > 0, got {min_step}")
        self.rtol = rtol
        self.atol = atol
        self.min_step = min_step
        self.lie_correction = lie_correction
        self.h_next: float | None = None
        self._stages = len(self.B)
        self._event_only = False  # the last step's error was an event's, not the dynamics'


    def prepare(self, system: OdeSystem) -> None:
        super().prepare(system)
        n_t = system.n_t
        self._K = np.zeros((self._stages, n_t))
        self._dy = np.zeros(n_t)
        self._y_stage = np.zeros(system.n_y)
        self._scale = np.zeros(n_t)
        self._err = np.zeros(n_t)
        self._atol = np.broadcast_to(np.asarray(self.atol, dtype=float), (n_t,)).copy()
        self._rtol = np.broadcast_to(np.asarray(self.rtol, dtype=float), (n_t,)).copy()
        mf = system.manifold
        self._manifold = (mf.eu_y, mf.eu_t, mf.rot_q, mf.rot_v)
        self._correct = self.lie_correction and len(mf.rot_v) > 0
        self._tableau = (np.ascontiguousarray(self.A, dtype=float),
                         np.ascontiguousarray(self.B, dtype=float),
                         np.ascontiguousarray(self.C, dtype=float), self._correct)
        self._work = (self._K, self._dy, self._y_stage, self._y_tmp)
        # One step into the caller's y_out: a scratch of its own (y_out may be _y_tmp).
        self._step_work = (self._K, self._dy, self._y_stage, np.zeros(system.n_y))
        self._rk = _k.rk_arrays(self._tableau, self._K, self._dy, self._step_work[3],
                                self._manifold)

    def fixed_step_arrays(self, system: OdeSystem) -> tuple[tuple, tuple] | None:
        """``(tableau, work)`` with tableau = (A, B, C, Lie correction) and work =
        (K (s, n_t), dy (n_t,), y_stage, y_out (n_y,)), as :meth:`propagate`
        passes them to ``system.propagate_rk``; None when adaptive or not
        prepared for ``system``."""
        if self.adaptive or not self.is_prepared_for(system):
            return None
        return self._tableau, self._work

    def step(self, system: OdeSystem, t: float, y: np.ndarray, h: float, y_out: np.ndarray
             ) -> float | None:
        compiled = getattr(system, "propagate_rk", None)
        y_out[:] = y
        done = None if compiled is None else compiled(t, h, 1, y_out, self._tableau,
                                                      self._step_work)
        if done is not None:  # the same stages in one compiled call
            self.n_evaluations += done
        else:  # the same stage loop, as Python around system.derivative
            _rk_steps(self._stage, system, y_out, t, h, 1, self._rk, self._K, self._y_stage,
                      False)
        if self.E is None:
            return None
        eu_y, eu_t = self._manifold[:2]
        _k.error_scale(y, y_out, self._atol, self._rtol, eu_y, eu_t, self._scale)
        err = self._error_norm(h)
        event = system.event_error(y, y_out, self._scale)
        self._event_only = event > 1.0 >= err
        return event if event > err else err

    def _stage(self, system: OdeSystem, y: np.ndarray, t: float, k_out: np.ndarray,
               first: bool) -> float:
        """One stage's evaluation for ``rk_steps``: k_out (n_t,) = f(t, y)."""
        k_out[:] = self._f(system, t, y)
        return 0.0  # (a non-finite derivative raised in system.derivative)

    def _error_norm(self, h: float) -> float:
        """Max-norm of the scaled error estimate; ``self._err`` keeps the components."""
        if self.E is None:  # step() returns before this for methods without error weights
            raise ConfigurationError(f"{type(self).__name__} has no error weights E")
        return _k.scaled_error(self.E, self._K, h, self._scale, self._err)

    def propagate(self, system: OdeSystem, t0: float, t1: float, y: np.ndarray) -> None:
        if not self.adaptive:
            compiled = getattr(system, "propagate_rk", None)
            if compiled is not None and t1 > t0:
                if not self.is_prepared_for(system):
                    self.prepare(system)
                n = self.substeps(t1 - t0)
                h = (t1 - t0) / n
                done = compiled(t0, h, n, y, self._tableau, self._work)
                if done is not None:
                    self.n_evaluations += done
                    self.n_steps += n
                    if n == 1:  # a system with projections takes single steps only
                        system.accept_step(t0 + h, y, h)
                    return
            super().propagate(system, t0, t1, y)
            return
        if not self.is_prepared_for(system):
            self.prepare(system)
        if t1 <= t0:
            return
        h_cap = t1 - t0 if self.max_step is None else min(self.max_step, t1 - t0)
        h = min(self.h_next or h_cap, h_cap)
        if self.error_order is None:
            raise ConfigurationError(
                f"{type(self).__name__} is adaptive: it must set error_order")
        exponent = -1.0 / (self.error_order + 1)
        t, out = t0, self._y_tmp
        while True:
            remaining = t1 - t
            last = h >= remaining * (1.0 - 1e-12)
            h_step = remaining if last else h
            err = self.step(system, t, y, h_step, out)
            if err is None:
                raise ConfigurationError(
                    f"{type(self).__name__} is adaptive: its step() must return the error norm")
            floor = max(self.min_step, 8 * math.ulp(max(abs(t), 1.0)))
            if err > 1.0 and self._event_only and h_step * max(
                    self.min_factor, self.safety * err ** exponent) < floor:
                err = 1.0  # an event located as closely as min_step allows: take the step
            if err <= 1.0:
                y[:] = out
                system.accept_step(t + h_step, y, h_step)
                self.n_steps += 1
                factor = self.max_factor if err == 0.0 else min(
                    self.max_factor, self.safety * err ** exponent)
                h_new = max(h_step * factor, h) if last else h_step * factor
                self.h_next = min(h_new, self.max_step or math.inf)
                if last:
                    return
                t += h_step
                h = min(self.h_next, h_cap)
            else:
                self.n_rejected += 1
                factor = self.min_factor if not math.isfinite(err) else max(
                    self.min_factor, self.safety * err ** exponent)
                h = h_step * factor
                if h < floor:
                    self._fail(system, t, h, y, out)

    def _fail(self, system: OdeSystem, t: float, h: float, y: np.ndarray, out: np.ndarray) -> None:
        worst = int(np.argmax(self._err))
        names = system.tangent_names()
        raise IntegrationError(
            f"{type(self).__name__} cannot meet rtol={self.rtol}, atol={self.atol} at "
            f"t = {t:.9g} s: the step fell to {h:.3g} s (min_step = {self.min_step:.3g} s). "
            f"Largest scaled error {self._err[worst]:.3g} in state component "
            f"{names[worst]!r}. Loosen the tolerances for that component (atol/rtol "
            f"accept per-component arrays), lower min_step, or check the model for "
            f"stiffness or discontinuities.")

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "h_next": self.h_next}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.h_next = state["h_next"]

    def __repr__(self) -> str:
        if self.adaptive:
            return f"{type(self).__name__}(rtol={self.rtol}, atol={self.atol})"
        return f"{type(self).__name__}(max_step={self.max_step})"


class ExplicitEuler(ExplicitRungeKutta):
    """Forward Euler, first order. For tests and teaching, rarely for production."""

    order = 1
    A = np.zeros((1, 1))
    B = np.array([1.0])
    C = np.array([0.0])


class RK4(ExplicitRungeKutta):
    """The classical fourth-order Runge-Kutta method, fixed step."""

    order = 4
    A = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]])
    B = np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6])
    C = np.array([0, 0.5, 0.5, 1.0])


class RKF45(ExplicitRungeKutta):
    """Runge-Kutta-Fehlberg 4(5), adaptive; propagates the fifth-order solution."""

    order = 5
    error_order = 4
    adaptive = True
    A = np.array([
        [0, 0, 0, 0, 0, 0],
        [1 / 4, 0, 0, 0, 0, 0],
        [3 / 32, 9 / 32, 0, 0, 0, 0],
        [1932 / 2197, -7200 / 2197, 7296 / 2197, 0, 0, 0],
        [439 / 216, -8, 3680 / 513, -845 / 4104, 0, 0],
        [-8 / 27, 2, -3544 / 2565, 1859 / 4104, -11 / 40, 0],
    ])
    B = np.array([16 / 135, 0, 6656 / 12825, 28561 / 56430, -9 / 50, 2 / 55])
    _B4 = np.array([25 / 216, 0, 1408 / 2565, 2197 / 4104, -1 / 5, 0])
    E = B - _B4
    C = np.array([0, 1 / 4, 3 / 8, 12 / 13, 1, 1 / 2])


def _dop853_tableau() -> dict[str, np.ndarray]:
    # The Dormand-Prince 8(5,3) coefficients as SciPy ships them (Hairer's dop853).
    # Their 13th error weight (the FSAL stage) is zero, so 12 stages suffice.
    from scipy.integrate._ivp import dop853_coefficients as c

    n = c.N_STAGES
    return {"A": np.array(c.A[:n, :n]), "B": np.array(c.B), "C": np.array(c.C[:n]),
            "E3": np.array(c.E3[:n]), "E5": np.array(c.E5[:n])}


class DOP853(ExplicitRungeKutta):
    """Dormand-Prince 8(5,3), adaptive, high order: for tight tolerances.

    Its error estimate combines the 5th- and 3rd-order embedded solutions as in
    Hairer's DOP853: err = err5^2 / sqrt(err5^2 + 0.01 err3^2), component-wise
    scaled, then the max norm.
    """

    order = 8
    error_order = 7
    adaptive = True
    _t = _dop853_tableau()
    A, B, C = _t["A"], _t["B"], _t["C"]
    E = _t["E5"]
    _E3 = _t["E3"]
    del _t

    def _error_norm(self, h: float) -> float:
        return _k.scaled_error_dop853(self.E, self._E3, self._K, h, self._scale, self._err)


class EulerMaruyama(Integrator):
    r"""Euler-Maruyama for Ito stochastic differential equations, fixed step.

    For ``dy = f(t, y) dt + G(t, y) dW`` (the diffusions G of the stochastic
    model states, :class:`mbsim.model.ContinuousState`), each step of size h is

    .. math:: y_{k+1} = y_k \oplus \big(h f(t_k, y_k) + G(t_k, y_k)\,\Delta W_k\big),
              \qquad \Delta W_k \sim \mathcal N(0, h I)

    strong order 1/2 (1 for additive noise, G independent of y), weak order 1;
    without stochastic states it is the explicit Euler method. Its steps are
    taken in Python around the system's evaluation (one evaluation per step):
    give the stochastic states a dynamic object of their own (a
    :class:`mbsim.dynamic_object.DynamicObject` in a task) to keep a vehicle's
    scene on its Runge-Kutta method; that vehicle's models then read the
    process's value held over each of its task's intervals.

    Args:
        max_step: Largest step (s); each interval between ticks is split into
            equal steps no larger (one step per interval by default).
        seed: Entropy of the draws (an int, a sequence of ints, or a
            ``numpy.random.SeedSequence``); the same seed gives the same run.
            None: fresh entropy from the operating system (``seed_sequence.entropy``
            tells it, to repeat the run).

    The generator's state is part of :meth:`state_dict` (checkpoints resume the
    same draws).
    """

    order = 1
    stochastic = True

    def __init__(self, max_step: float | None = None,
                 seed: int | Any | np.random.SeedSequence | None = None) -> None:
        super().__init__(max_step)
        self.seed_sequence = seed_sequence("EulerMaruyama", seed)
        self.rng = np.random.Generator(np.random.PCG64(self.seed_sequence))

    def prepare(self, system: OdeSystem) -> None:
        super().prepare(system)
        self._dy = np.zeros(system.n_t)
        self._noise = np.zeros(system.n_t)
        self._n_w = int(getattr(system, "n_w", 0))
        self._increment: Any = getattr(system, "diffusion_increment", None)
        if self._n_w and self._increment is None:
            raise ConfigurationError(f"EulerMaruyama: the system has n_w = {self._n_w} Wiener "
                                     "processes but no diffusion_increment(dW, out)")

    def step(self, system: OdeSystem, t: float, y: np.ndarray, h: float, y_out: np.ndarray
             ) -> float | None:
        dy = self._dy
        np.multiply(self._f(system, t, y), h, out=dy)
        if self._n_w:
            dW = self.rng.standard_normal(self._n_w) * math.sqrt(h)
            self._increment(dW, self._noise)
            dy += self._noise
        system.manifold.step(y, dy, 1.0, y_out)
        return None

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.rng.bit_generator.state = state["rng"]

    def __repr__(self) -> str:
        return f"EulerMaruyama(max_step={self.max_step}, seed={self.seed_sequence.entropy})"
