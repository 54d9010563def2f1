"""Joint locks and joint stops: exact constraints on a scene's forward dynamics.

Each active constraint holds one joint's rate (zero joint acceleration), and
the generalized forces lambda on the constrained joints follow from the mass
matrix: qacc = qacc_free + M^-1 E^T lambda with (E M^-1 E^T) lambda = -E
qacc_free. Locks (a linked ``constrained_state_in_msg``) are bilateral. A stop
(the range of a limited hinge or slide) is active while the joint is at or
beyond its range and the stop pushes (lambda >= 0 at the lower, <= 0 at the
upper end); rows that would pull are released and the rest solved again.
Position and rate errors are removed between steps
(:meth:`JointConstraints.accept_step`), so the constraints add no stiffness
to the ODE and do not limit the step, and in steady contact the joint sits on
the limit to round-off, unlike a penalty (soft) contact.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from mbsim.compiled import scene_kernels as _k
from mbsim.compiled.layouts import ConstraintBuffers, ConstraintRows, SolveTail
from mbsim.messages import KernelSlots, MessageGroup
from mbsim.vehicle import JointLayout

if TYPE_CHECKING:
    from mbsim.backends.base import MultibodyBackend
    from mbsim.equality_constraints import EqualityRows
    from mbsim.handles import ScalarJoint

__all__ = ["JointConstraints"]

_NO_INDEX = np.zeros(0, dtype=np.int64)


class JointConstraints:
    """The locks and stops of one scene, and their state between steps.

    The stops are every limited hinge and slide of ``layout``; the locks are
    set by :meth:`bind`, once per plan. ``rows``, ``buffers`` and
    ``solve_tail`` are the arguments of the compiled constraint kernels.
    """

    def __init__(self, layout: JointLayout, nv: int) -> None:
        self._nv = nv
        self._equalities: EqualityRows | None = None
        self._equality_active: list[bool] = []
        self._lim_q, self._lim_v = layout.lim_q, layout.lim_v
        self._lim_lo, self._lim_hi = layout.lim_lo, layout.lim_hi
        self.force = np.zeros(nv)  #: (nv,) the constraint forces of the last evaluation
        self._impulse = np.zeros(nv)

    @staticmethod
    def input_groups(locked: list[ScalarJoint], prescribed: list[ScalarJoint]
                     ) -> dict[str, MessageGroup]:
        """The kernels' inputs: "lock", the lock values of the ``locked`` joints
        (their linked constrained_state_in_msg), and "prescribed", every field
        of the ``prescribed`` joints' linked prescribed_motion_in_msg."""
        return {"lock": MessageGroup("state", [j.constrained_state_in_msg for j in locked]),
                "prescribed": MessageGroup("*", [j.prescribed_motion_in_msg
                                                 for j in prescribed])}

    def bind(self, locked: list[ScalarJoint], prescribed: list[ScalarJoint],
             slots: KernelSlots, joint_v: np.ndarray,
             equalities: EqualityRows | None = None,
             equality_active: list[bool] | None = None) -> None:
        """The rows for the ``locked`` and ``prescribed`` joints, whose messages
        are ``slots``' groups of :meth:`input_groups` and whose forces go to its
        group "constraint_force" (at the scene's published joints, dofs
        ``joint_v``), and for the ``equalities`` whose flag in
        ``equality_active`` (a list the scene updates) is set."""
        self._slots = slots
        self._equalities = equalities
        self._equality_active = equality_active or []
        self._lock_q = np.array([j.qpos_adr for j in locked], dtype=np.int64)
        self._lock_v = np.array([j.dof_adr for j in locked], dtype=np.int64)
        self._presc_q = np.array([j.qpos_adr for j in prescribed], dtype=np.int64)
        self._presc_v = np.array([j.dof_adr for j in prescribed], dtype=np.int64)
        # A lock or a prescribed motion overrides the joint's stops.
        self._lim_free = ~np.isin(self._lim_v, np.concatenate([self._lock_v, self._presc_v]))
        # Stops in contact: +1 on the lower limit, -1 on the upper (see constraint_rows).
        self._contact = np.zeros(len(self._lim_v), dtype=np.int64)
        #: Whether any constraint may act (each evaluation then solves for them).
        n_eq = equalities.max_rows if equalities is not None else 0
        self.active = bool(len(locked) or len(prescribed) or len(self._lim_v) or n_eq)
        n = len(locked) + len(prescribed) + len(self._lim_v) + n_eq
        self.rows = ConstraintRows(self._lock_v, self._presc_v, slots.starts["prescribed"],
                                   self._lim_v, self._contact)
        self.buffers = ConstraintBuffers(np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n),
                                         np.zeros((n, self._nv)))
        self.solve_tail = SolveTail(self.force, slots.array, joint_v,
                                    slots.starts["constraint_force"],
                                    slots.times["constraint_force"])

    def begin_interval(self, q: np.ndarray) -> None:
        """The stops in contact at the interval's start, configuration ``q``: the
        state may have been set or restored since the last step; each accepted
        step updates them."""
        if not len(self._lim_q):
            return
        qs = q[self._lim_q]
        contact = self._contact
        contact[:] = 0
        contact[qs >= self._lim_hi - _k.STOP_BAND] = -1
        contact[qs <= self._lim_lo + _k.STOP_BAND] = 1
        contact[~self._lim_free] = 0

    def apply(self, qacc: np.ndarray, t: float, backend: MultibodyBackend,
              force: np.ndarray | None = None) -> None:
        """The locks and the stops in contact on ``qacc`` (in place), at the
        state ``backend`` holds; the forces into :attr:`force` and its messages,
        or with ``force`` (nv,) into that alone (a tick's diagnostic, which must
        not rewrite the evaluations' messages)."""
        buffers = self.buffers
        n = _k.constraint_rows(*self.rows, self._slots.array, *buffers)
        if self._equalities is not None:
            n = self._equalities.append_rows(backend, self._equality_active, buffers, n)
        minv = backend.solve_mass_matrix(buffers.unit[:n]) if n else buffers.unit
        tail = (self.solve_tail if force is None
                else SolveTail(force, force, _NO_INDEX, _NO_INDEX, _NO_INDEX))
        _k.solve_constraints(minv, buffers.unit, n, buffers.dofs, buffers.target,
                             buffers.sign, qacc, *tail, t)

    def accept_step(self, t: float, q: np.ndarray, v: np.ndarray, h: float, frequency: float,
                    backend: MultibodyBackend,
                    set_state: Callable[[np.ndarray, np.ndarray], None]) -> None:
        """Correct an accepted step's end state ``q``, ``v`` (in place) onto the constraints.

        Within a step, locks and stops in contact hold their joints' rates
        exactly (:meth:`apply`); here, between steps, what the integration left
        over is removed: a joint past (or within 1e-12 of) its stop is put on
        the limit and marked in contact for the next step, a locked joint's
        position error e becomes e exp(-w h) (w = ``frequency``, 1/s), so does a
        prescribed joint's error from its motion at ``t`` (s), and one impulse
        sets the constrained joints' rates (zero; a prescribed joint's rate at
        ``t``): an inelastic impact for a joint moving into its stop, a latch
        for a joint locked while moving; a stop that would
        have to pull lets its joint go. The impulse changes the other joints'
        rates by M^-1 E^T lambda, so momentum goes where the tree sends it.
        ``set_state(q, v)`` puts the end state into ``backend``.
        """
        slots = self._slots
        if slots.needs_pull:
            slots.pull()
        buffers = self.buffers
        decay = math.exp(-float(frequency) * h)
        n = _k.step_projection(q, v, slots.array, self._lock_q, self._lock_v,
                               slots.starts["lock"], self._presc_q, self._presc_v,
                               slots.starts["prescribed"], slots.times["prescribed"], t,
                               decay, self._lim_q, self._lim_v,
                               self._lim_lo, self._lim_hi, self._lim_free, self._contact,
                               *buffers)
        welded = any(self._equality_active)
        if n < 0:  # the joints' rates need no correction
            if not welded:
                return
            n = -n - 1
        set_state(q, v)
        backend.forward_kinematics()  # the mass matrix at the end of the step
        if welded:
            # The equalities' pose error e is taken out by their rates, J v =
            # -(1 - decay) e / h, held through the next step: e decays as the
            # locks' does, and every correction is an internal impulse.
            eqs, active = self._equalities, self._equality_active
            assert eqs is not None
            error = eqs.pose_errors(backend, active)
            m = eqs.append_rows(backend, active, buffers, n)
            buffers.target[n:m] = -(1.0 - decay) / h * error
            n = m
        minv = backend.solve_mass_matrix(buffers.unit[:n])
        _k.solve_constraints(minv, buffers.unit, n, buffers.dofs, buffers.target,
                             buffers.sign, v, self._impulse, self._impulse, _NO_INDEX,
                             _NO_INDEX, _NO_INDEX, t)

    def engage(self, t: float, q: np.ndarray, v: np.ndarray, backend: MultibodyBackend,
               set_state: Callable[[np.ndarray, np.ndarray], None]) -> None:
        """The inelastic impact of engaging equalities at state ``q``, ``v`` (v in
        place): one impulse zeroes every active equality's relative velocity."""
        eqs, buffers = self._equalities, self.buffers
        if eqs is None:
            return
        set_state(q, v)
        backend.forward_kinematics()
        n = eqs.append_rows(backend, self._equality_active, buffers, 0)
        if n:
            buffers.target[:n] = 0.0
            minv = backend.solve_mass_matrix(buffers.unit[:n])
            _k.solve_constraints(minv, buffers.unit, n, buffers.dofs, buffers.target,
                                 buffers.sign, v, self._impulse, self._impulse, _NO_INDEX,
                                 _NO_INDEX, _NO_INDEX, t)

    def event_error(self, q1: np.ndarray, scale: np.ndarray) -> float:
        """Arrivals at stops within a step ending at ``q1``, scaled by the
        tolerance (see ``mbsim.compiled.scene_kernels.stop_crossing_error``)."""
        if not len(self._lim_q):
            return 0.0
        return _k.stop_crossing_error(q1, self._lim_q, self._lim_v, self._lim_lo, self._lim_hi,
                                      self._lim_free, self._contact, scale)
