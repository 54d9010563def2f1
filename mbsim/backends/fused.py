"""The optional fused fast path of a backend: a scene evaluation in compiled calls.

A backend that only implements the service contract of
:class:`~mbsim.backends.base.MultibodyBackend` (its numbered items) is complete:
:class:`mbsim.scene.Scene` then composes every evaluation in Python from
``scene_kinematics``, the dynamics-task models and ``scene_dynamics``. A
backend may in addition return, from ``compiled_scene(galilean, shift,
publish, loads, com, constraints)``, an object satisfying :class:`FusedScene`,
which does the same work in as few compiled calls as the backend allows
(``None``, the base class's answer: the backend has none; a
:class:`mbsim.compiled.planner.PythonOnly` naming the reason, for a
configuration its kernels do not cover, or :func:`no_jit`'s when numba runs
every kernel as Python). ``ScenePlan.python_reason()`` shows the reason. The
results must be those of the composed path bit for bit.

``compiled_scene``'s arguments are the scene's kernel argument tuples, arrays
the scene keeps and the fused scene may keep views of:

``galilean`` (bool)
    the backend sees the state shifted to the co-moving origin
    (``mbsim.compiled.scene_kernels.shift_to_origin(*shift)``);
``shift``
    ``(q (nq,), v (nv,), free_pos (k, 3), free_vel (k, 3), q_shifted (nq,),
    v_shifted (nv,), origin (3,) m, origin_v (3,) m/s)``, the indices of each
    free joint's position in q and velocity in v;
``publish``
    the arguments of ``mbsim.compiled.scene_kernels.publish_kinematics``
    (before ``t``), which start with the backend's own ``frame_r_N``,
    ``frame_v_N``, ``frame_dcm_NF`` and ``frame_omega_F``;
``loads``
    the arguments of ``mbsim.compiled.scene_kernels.assemble_loads``, ending
    with ``tau`` (nv,) and the frame wrenches (nf, 6) it fills;
``com``
    ``(origin (3,), origin_v (3,), total mass (1,) kg, the CenterOfMassStateMsg
    slot (8,) = [time, mass, r_CN_N, v_CN_N])``;
``constraints``
    ``(active, rows, buffers, M^-1 work rows (k, nv), force outputs)``: the
    joint locks and stops of ``Scene._apply_constraints``, applied when
    ``active`` is true;
``mass_inputs`` (optional)
    a :class:`mbsim.compiled.layouts.MassChecks`: the bodies whose
    ``mass_properties_in_msg`` each evaluation compares with the backend's
    values; on a difference the fused call stops, sets ``status``
    (MASS_CHANGED_BEFORE: before the kinematics, AFTER: after the
    dynamics-task program) and returns a NaN checksum, ``publish`` publishes
    nothing, ``propagate_rk`` returns its evaluations (the state and the
    messages as at its start) and ``run_ticks`` the status
    MASS_CHANGED_AT_TICK or _IN_INTERVAL, with the state at its last tick:
    the scene applies the change in Python (one source for its validation
    and arithmetic) and goes on from there.
    A backend that does not compare them returns a PythonOnly when any body
    is listed.

Which of the three optional methods an object has is said by its boolean
class attributes ``propagates_rk``, ``publishes`` and ``runs_ticks``, so that
callers read a flag instead of probing with ``hasattr``. The protocols
:class:`PropagatesRk`, :class:`Publishes` and :class:`RunsTicks` state those
methods; an object whose flag is true satisfies the matching protocol, one whose
flag is false lacks the method.
"""

from __future__ import annotations

from typing import Protocol, TypeVar, runtime_checkable

import numba
import numpy as np

from mbsim.compiled.planner import PythonOnly

__all__ = ["FusedScene", "PropagatesRk", "Publishes", "RunsTicks", "no_jit"]


def no_jit() -> PythonOnly | None:
    """What ``compiled_scene`` returns under ``NUMBA_DISABLE_JIT=1``, else None.

    Numba then runs every kernel as Python (to debug them step by step): the
    service calls still work, but a fused scene's bundle (a structref) exists
    only in compiled code, so the scene composes the service calls.
    """
    off = numba.config.DISABLE_JIT  # type: ignore[attr-defined]  # set at import from the environment
    return PythonOnly("NUMBA_DISABLE_JIT=1: no fused path") if off else None

#: The backend's own bundle type (opaque to the scene).
BundleT = TypeVar("BundleT")


@runtime_checkable
class FusedScene(Protocol[BundleT]):
    """A scene evaluation fused into compiled calls (see the module docstring).

    Every method takes the ``bundle`` returned by :meth:`bundle`, a backend
    object (of type ``BundleT``) packing all arrays, and ``t`` the time in s. The
    ``checksum`` they return is the sum of the state derivative ``ydot``: it is
    non-finite exactly when a component is NaN or infinite, and the scene then
    names the culprit in Python.
    """

    # Class attributes of the implementations, constant for the class.
    #: Whether the object has ``propagate_rk`` (:class:`PropagatesRk`).
    propagates_rk: bool
    #: Whether the object has ``publish`` (:class:`Publishes`).
    publishes: bool
    #: Whether the object has ``run_ticks`` (:class:`RunsTicks`).
    runs_ticks: bool
    #: How an evaluation runs, in a few words (``Simulation.describe``).
    summary: str
    #: How ``run_ticks`` runs the tick loop, in a few words (with ``runs_ticks``).
    tick_loop: str

    def bundle(self, program: tuple, v: np.ndarray, ydot: np.ndarray, manifold: tuple,
               state: np.ndarray, tableau: tuple, work: tuple) -> BundleT:
        """Pack the kernel arguments once, for every later call on them.

        ``program``: the dynamics-task program, the arguments ``(ops, i_start,
        ints, f_start, floats, arena, n)`` of
        ``mbsim.compiled.interpreter.run_program`` (``mbsim.compiled.planner.NO_PROGRAM``
        when the task's models run in Python between :meth:`before_models`
        and :meth:`after_models`); ``v`` (nv,) the velocity view of ``state``;
        ``ydot`` (n_t,) the derivative output; ``manifold`` ``(eu_y, eu_t,
        rot_q, rot_v)`` int64 index arrays of :class:`mbsim.integrators.Manifold`;
        ``state`` (n_y,) the scene's state vector, which ``shift[0:2]`` view;
        ``tableau`` ``(A (s, s), B (s,), C (s,), lie_correction)`` and ``work``
        ``(K (s, n_t), dy (n_t,), y_stage (n_y,), scratch (n_y,))`` of
        :class:`mbsim.integrators.ExplicitRungeKutta` (placeholders when no
        fixed-step integrator is prepared). An implementation may return the
        same bundle while the arrays are the same objects.
        """
        ...

    def derivative(self, bundle: BundleT, t: float) -> float:
        """One whole evaluation at ``state``: the kinematics (``scene_kinematics``),
        the dynamics-task ``program``, the dynamics (``scene_dynamics``) and the
        active joint constraints; writes ``ydot`` = [v, qacc] and returns its
        checksum."""
        ...

    def before_models(self, bundle: BundleT, t: float) -> None:
        """The kinematics part of :meth:`derivative`, published for the
        dynamics-task models that run in Python next."""
        ...

    def after_models(self, bundle: BundleT, t: float) -> float:
        """The rest of :meth:`derivative` after those models (the program is
        ``NO_PROGRAM``): loads, dynamics, constraints, ``ydot``; returns the
        checksum."""
        ...


@runtime_checkable
class PropagatesRk(FusedScene[BundleT], Protocol):
    """A fused scene with ``propagates_rk = True``."""

    def propagate_rk(self, bundle: BundleT, y: np.ndarray, t0: float, h: float, n: int) -> int:
        """``n`` fixed steps of size ``h`` (s) of the bundle's Runge-Kutta
        ``tableau`` from ``(t0, y)``, ``y`` (n_y,) updated in place, as
        ``ExplicitRungeKutta.step`` takes them (no ``accept_step`` between
        steps). Returns -1, or the number of evaluations done when the last of
        them was non-finite (its state left in ``state``)."""
        ...


@runtime_checkable
class Publishes(FusedScene[BundleT], Protocol):
    """A fused scene with ``publishes = True``."""

    def publish(self, bundle: BundleT, t: float) -> None:
        """A tick's outputs but the mass matrix: the kinematics at ``state``
        (published as by ``scene_kinematics``), then the system CoM into
        ``com``'s message slot (the total mass and the CoM position and
        velocity plus the co-moving origin's)."""
        ...


@runtime_checkable
class RunsTicks(FusedScene[BundleT], Protocol):
    """A fused scene with ``runs_ticks = True``."""

    def run_ticks(self, bundle: BundleT, y: np.ndarray, max_step: float, M: np.ndarray,
                  M_slot: np.ndarray, scene_ns: int, until_ns: int, periods: np.ndarray,
                  ticks: np.ndarray, firsts: np.ndarray, stops: np.ndarray,
                  tasks: tuple) -> tuple[int, int, int, int]:
        """``mbsim.simulation.Simulation.run`` for this scene and fully compiled
        tasks, tick by tick up to ``until_ns`` (int ns): the scene propagated
        from ``scene_ns`` (ns) to each tick in equal fixed steps of at most
        ``max_step`` (s; <= 0: one step) on ``y`` (n_y,), the integrator's
        copy of ``state``; its outputs published (:meth:`Publishes.publish`
        and the mass matrix ``M`` (nv, nv) with its message slot ``M_slot``);
        then each task k (float64 (k,) ``periods`` in s, ``ticks`` advanced in
        place) due at the tick runs ``run_program(*tasks, firsts[k], stops[k],
        t)``. Returns ``(status, scene_ns, evaluations, steps)``: status 0
        when done, else the evaluations of the interval ending at the next
        tick after which one was non-finite (its state left in ``state``)."""
        ...
