"""Compiled kernels of the per-evaluation path (numba, cached on disk).

Why they exist: one derivative evaluation of a small vehicle touches some thirty
arrays of 3 to 12 elements. A numpy call on such an array costs ~1 us of
interpreter and dispatch overhead, more than its arithmetic and more than the
backend's own forward dynamics (2-5 us). Each kernel here does one phase of an
evaluation in one compiled call, its loops over frames, joints and actuators
included, so the framework costs a handful of calls per evaluation whatever
the vehicle's size. The Python code that calls them (``mbsim.scene``,
``mbsim.integrators``) owns the logic; the kernels are plain arithmetic.

Conventions shared by every kernel:

* Arrays are C-contiguous ``float64`` or ``int64``; shapes are documented per
  argument (``nf`` frames, ``nv`` velocities, ``nt`` tangent size).
* Messages are addressed in a float64 ``arena`` array: element ``k`` of
  message ``i`` of a group is ``arena[starts[i] + k]`` and its write time is
  ``arena[times[i]]`` (see :class:`mbsim.messages.KernelSlots`).
* Comparisons are written so that a NaN input stays NaN (``u < lo`` is False
  for NaN): the evaluation's non-finite guard must see it, never a clamped value.

Each kernel is compiled on its first call (all of them: ~5 s, once after
install or after a change to this file) and the machine code is cached next to
the sources (``__pycache__``); later processes load the cache in well under a
second.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numba
import numpy as np
from numba import typeof, types
from numba.experimental import structref

from mbsim.compiled.borrow import borrowed, borrowed_type
from mbsim.compiled.jit import jit, jit_inline
from mbsim.compiled.layouts import Publish

__all__: list[str] = []


# -- attitude ------------------------------------------------------------------

#: |denominator| below which add_mrp3 (and mbsim.attitude.add_mrp) compose Euler parameters.
MRP_DEN_TOL = 0.1


@jit
def _mrp_to_quat(x: float, y: float, z: float) -> tuple:
    s2 = x * x + y * y + z * z
    d = 1.0 + s2
    w, a, b, c = (1.0 - s2) / d, 2.0 * x / d, 2.0 * y / d, 2.0 * z / d
    if w < 0.0:
        return -w, -a, -b, -c
    return w, a, b, c


@jit
def add_mrp3(a1: float, a2: float, a3: float, b1: float, b2: float, b3: float) -> tuple:
    """``mbsim.attitude.add_mrp`` of one pair: sigma_FN (a tuple) of [FN] = [FB][BN]
    with a = sigma_BN, b = sigma_FB, |sigma_FN| <= 1. Where the formula's
    denominator is below 0.1 (near a 360 deg composite rotation) it composes
    Euler parameters instead, which has no singularity."""
    n1 = a1 * a1 + a2 * a2 + a3 * a3
    n2 = b1 * b1 + b2 * b2 + b3 * b3
    den = 1.0 + n1 * n2 - 2.0 * (a1 * b1 + a2 * b2 + a3 * b3)
    if abs(den) < MRP_DEN_TOL:
        # Near 360 deg: the Euler-parameter product beta_a (x) beta_b, as attitude does.
        p0, p1, p2, p3 = _mrp_to_quat(b1, b2, b3)  # beta_FB
        q0, q1, q2, q3 = _mrp_to_quat(a1, a2, a3)  # beta_BN
        w = p0 * q0 - (p1 * q1 + p2 * q2 + p3 * q3)
        x = p0 * q1 + q0 * p1 + (q2 * p3 - q3 * p2)
        y = p0 * q2 + q0 * p2 + (q3 * p1 - q1 * p3)
        z = p0 * q3 + q0 * p3 + (q1 * p2 - q2 * p1)
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        w, x, y, z = w / norm, x / norm, y / norm, z / norm
        if w < 0.0:
            w, x, y, z = -w, -x, -y, -z
        x, y, z = x / (1.0 + w), y / (1.0 + w), z / (1.0 + w)
    else:
        c1, c2, c3 = b2 * a3 - b3 * a2, b3 * a1 - b1 * a3, b1 * a2 - b2 * a1  # b x a
        x = ((1.0 - n1) * b1 + (1.0 - n2) * a1 - 2.0 * c1) / den
        y = ((1.0 - n1) * b2 + (1.0 - n2) * a2 - 2.0 * c2) / den
        z = ((1.0 - n1) * b3 + (1.0 - n2) * a3 - 2.0 * c3) / den
    n = x * x + y * y + z * z
    if n > 1.0:
        x, y, z = -x / n, -y / n, -z / n
    return x, y, z


@jit
def mrp_from_dcm_NF(N: np.ndarray, out: np.ndarray) -> None:
    """sigma_FN (3,) of a frame F whose [NF] is ``N`` (3, 3), |sigma| <= 1.

    Shepperd's method on [FN] = N^T: with b the Euler parameters, the matrix
    4 b b^T is linear in the DCM; its row with the largest diagonal entry gives
    b without cancellation at any angle (spinning wheels pass 180 deg all the time).
    """
    n00, n11, n22 = N[0, 0], N[1, 1], N[2, 2]
    tr = n00 + n11 + n22
    d0, d1, d2, d3 = 1.0 + tr, 1.0 + 2.0 * n00 - tr, 1.0 + 2.0 * n11 - tr, 1.0 + 2.0 * n22 - tr
    a1, a2, a3 = N[2, 1] - N[1, 2], N[0, 2] - N[2, 0], N[1, 0] - N[0, 1]
    s12, s23, s31 = N[1, 0] + N[0, 1], N[2, 1] + N[1, 2], N[0, 2] + N[2, 0]
    if d0 >= d1 and d0 >= d2 and d0 >= d3:
        f = 0.5 / math.sqrt(d0)
        w, x, y, z = d0 * f, a1 * f, a2 * f, a3 * f
    elif d1 >= d2 and d1 >= d3:
        f = 0.5 / math.sqrt(d1)
        w, x, y, z = a1 * f, d1 * f, s12 * f, s31 * f
    elif d2 >= d3:
        f = 0.5 / math.sqrt(d2)
        w, x, y, z = a2 * f, s12 * f, d2 * f, s23 * f
    else:
        f = 0.5 / math.sqrt(d3)
        w, x, y, z = a3 * f, s31 * f, s23 * f, d3 * f
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    out[0] = x / (1.0 + w)
    out[1] = y / (1.0 + w)
    out[2] = z / (1.0 + w)


# -- scene: kinematics out, loads in ------------------------------------------------

@jit
def shift_to_origin(q: np.ndarray, v: np.ndarray, free_pos: np.ndarray, free_vel: np.ndarray,
                    q_s: np.ndarray, v_s: np.ndarray, origin: np.ndarray,
                    origin_v: np.ndarray) -> None:
    """The state seen from the first free body (the co-moving origin).

    ``q_s`` (nq,), ``v_s`` (nv,) = q, v with every free joint's position
    ``q[free_pos[i]]`` and velocity ``v[free_vel[i]]`` ((k, 3) indices) taken
    relative to the first one's, which go to ``origin``, ``origin_v`` (3,).
    """
    copy_into(q_s, q)
    copy_into(v_s, v)
    for k in range(3):
        origin[k] = q[free_pos[0, k]]
        origin_v[k] = v[free_vel[0, k]]
    for i in range(free_pos.shape[0]):
        for k in range(3):
            q_s[free_pos[i, k]] -= origin[k]
            v_s[free_vel[i, k]] -= origin_v[k]


@jit
def publish_kinematics(r_N: np.ndarray, v_N: np.ndarray, dcm_NF: np.ndarray,
                       omega_F: np.ndarray, rows: np.ndarray, origin: np.ndarray,
                       origin_v: np.ndarray, q: np.ndarray, v: np.ndarray,
                       joint_q: np.ndarray, joint_v: np.ndarray, arena: np.ndarray,
                       frame_starts: np.ndarray, frame_times: np.ndarray,
                       pos_starts: np.ndarray, pos_times: np.ndarray,
                       vel_starts: np.ndarray, vel_times: np.ndarray, t: float) -> None:
    """Write frame and scalar-joint state messages.

    Frames: backend outputs ``r_N``, ``v_N`` (nf, 3), ``dcm_NF`` (nf, 3, 3),
    ``omega_F`` (nf, 3) of the frames ``rows`` (m,), shifted back by the
    co-moving ``origin`` and ``origin_v`` (3,), into FrameStateMsg slots laid out
    [r_BN_N, v_BN_N, sigma_BN, omega_BN_B]. Joints: ``q[joint_q]`` and
    ``v[joint_v]`` (k,) into ScalarJointStateMsg slots.
    """
    for i in range(rows.size):
        f, s = rows[i], frame_starts[i]
        for k in range(3):
            arena[s + k] = r_N[f, k] + origin[k]
            arena[s + 3 + k] = v_N[f, k] + origin_v[k]
            arena[s + 9 + k] = omega_F[f, k]
        mrp_from_dcm_NF(dcm_NF[f], arena[s + 6 : s + 9])
        arena[frame_times[i]] = t
    for i in range(joint_q.size):
        arena[pos_starts[i]] = q[joint_q[i]]
        arena[pos_times[i]] = t
        arena[vel_starts[i]] = v[joint_v[i]]
        arena[vel_times[i]] = t


@jit_inline
def publish_kinematics_of(p: Publish, t: float) -> None:
    """:func:`publish_kinematics` of a :class:`mbsim.compiled.layouts.Publish`
    ``p``, written out: numba cannot append ``t`` to a named tuple's star-arguments."""
    publish_kinematics(p.r_N, p.v_N, p.dcm_NF, p.omega_F, p.frame_rows, p.origin, p.origin_v,
                       p.q, p.v, p.joint_q, p.joint_v, p.arena, p.frame_starts, p.frame_times,
                       p.pos_starts, p.pos_times, p.vel_starts, p.vel_times, t)

@jit_inline
def write_com_slot(r_C: np.ndarray, v_C: np.ndarray, origin: np.ndarray,
                   origin_v: np.ndarray, total: np.ndarray, slot: np.ndarray, t: float) -> None:
    """The system CoM ``r_C``, ``v_C`` (3,), seen from the co-moving ``origin``
    and ``origin_v`` (3,), with the total mass ``total`` (1,) into a
    CenterOfMassStateMsg slot (8,) = [time, mass, r_CN_N, v_CN_N], stamped ``t``."""
    slot[1] = total[0]
    for k in range(3):
        slot[2 + k] = r_C[k] + origin[k]
        slot[5 + k] = v_C[k] + origin_v[k]
    slot[0] = t


@jit
def _clamped(u: float, lo: float, hi: float) -> float:
    if u < lo:
        return lo
    if u > hi:
        return hi
    return u  # NaN passes through


#: A joint within this distance (rad or m) of its limit at the end of a step is
#: put on it. Far below any integration tolerance.
STOP_BAND = 1e-12

#: Kinds of frame-load rows in :func:`assemble_loads`.
LOAD_SITE, LOAD_FORCE, LOAD_TORQUE, LOAD_INERTIAL_FORCE = 0, 1, 2, 3


@jit
def assemble_loads(arena: np.ndarray, q: np.ndarray, v: np.ndarray,
                   ja_starts: np.ndarray, ja_dof: np.ndarray, ja_gear: np.ndarray,
                   ja_lo: np.ndarray, ja_hi: np.ndarray, damping: np.ndarray,
                   stiff_q: np.ndarray, stiff_v: np.ndarray, stiff_k: np.ndarray,
                   stiff_ref: np.ndarray, load_kind: np.ndarray, load_frame: np.ndarray,
                   load_starts: np.ndarray, load_gear: np.ndarray, load_lo: np.ndarray,
                   load_hi: np.ndarray, dcm_NF: np.ndarray, tau: np.ndarray,
                   wrench: np.ndarray) -> None:
    """Generalized forces ``tau`` (nv,) and frame wrenches ``wrench`` (nf, 6).

    tau = sum of joint actuators (input at ``ja_starts`` clamped to
    [ja_lo, ja_hi], times ``ja_gear`` on dof ``ja_dof``, all (a,)) - damping (nv,) v
    - stiffness (s,) (q - ref). Each frame-load row r (all (L,)) adds to
    ``wrench[load_frame[r]]`` = [force, torque] in world axes: a site actuator
    (kind 0: clamped scalar input times ``load_gear[r]`` (L, 6), frame axes), a
    force or a torque in frame axes (kinds 1, 2: 3 values), or a force in world
    axes (kind 3). Frame axes are rotated by ``dcm_NF`` (nf, 3, 3).
    """
    tau[:] = 0.0
    for k in range(ja_starts.size):
        tau[ja_dof[k]] += ja_gear[k] * _clamped(arena[ja_starts[k]], ja_lo[k], ja_hi[k])
    for i in range(tau.size):
        tau[i] -= damping[i] * v[i]
    for k in range(stiff_q.size):
        tau[stiff_v[k]] -= stiff_k[k] * (q[stiff_q[k]] - stiff_ref[k])
    wrench[:] = 0.0
    for r in range(load_kind.size):
        f, s, kind = load_frame[r], load_starts[r], load_kind[r]
        if kind == LOAD_INERTIAL_FORCE:
            for k in range(3):
                wrench[f, k] += arena[s + k]
            continue
        # The load in frame axes, [force (f0 f1 f2), torque (m0 m1 m2)].
        if kind == LOAD_SITE:
            u = _clamped(arena[s], load_lo[r], load_hi[r])
            g = load_gear[r]
            f0, f1, f2, m0, m1, m2 = g[0] * u, g[1] * u, g[2] * u, g[3] * u, g[4] * u, g[5] * u
        elif kind == LOAD_FORCE:
            f0, f1, f2, m0, m1, m2 = arena[s], arena[s + 1], arena[s + 2], 0.0, 0.0, 0.0
        else:
            f0, f1, f2, m0, m1, m2 = 0.0, 0.0, 0.0, arena[s], arena[s + 1], arena[s + 2]
        R = dcm_NF[f]
        for i in range(3):
            wrench[f, i] += R[i, 0] * f0 + R[i, 1] * f1 + R[i, 2] * f2
            wrench[f, 3 + i] += R[i, 0] * m0 + R[i, 1] * m1 + R[i, 2] * m2


# -- scene: joint locks and stops ------------------------------------------------------

@jit
def prescribed_at(state: float, state_dot: float, state_ddot: float, dt: float
                  ) -> tuple[float, float]:
    """A prescribed joint's position and rate ``dt`` (s) after its message's
    write time: the message's motion continued at its constant acceleration
    (exact for a message written at the time it is used, ``dt`` = 0)."""
    return (state + dt * (state_dot + 0.5 * dt * state_ddot), state_dot + dt * state_ddot)


@jit
def constraint_rows(lock_v: np.ndarray, presc_v: np.ndarray, presc_starts: np.ndarray,
                    lim_v: np.ndarray, contact: np.ndarray, arena: np.ndarray,
                    dofs: np.ndarray, target: np.ndarray, sign: np.ndarray,
                    unit: np.ndarray) -> int:
    """The constraint rows of a derivative evaluation; returns their number n.

    Every lock (dofs ``lock_v`` (l,)), every prescribed joint (dofs
    ``presc_v`` (p,), its PrescribedJointMotionMsg at ``arena[presc_starts]``)
    and every stop in contact (``contact`` (s,): +1 on its lower limit, -1 on
    its upper one, 0 off; decided at the start of the step, see
    :func:`step_projection`, so that round-off in the stage states cannot
    switch a stop off and on within a step). Each row sets its joint's
    acceleration: ``dofs[i]``, ``target[i]`` (0 for locks and stops, the
    message's ``state_ddot`` for a prescribed joint), ``sign[i]`` (0:
    bilateral, +1: a lower stop that may only push up, -1: an upper one) and
    ``unit[i]`` (nv,) = e_dof, the right-hand side of the M^-1 rows. Position
    and rate errors are corrected between steps, so the constraints add no
    stiffness to the ODE.
    """
    n = 0
    for i in range(lock_v.size):
        dofs[n], sign[n], target[n] = lock_v[i], 0.0, 0.0
        n += 1
    for i in range(presc_v.size):
        dofs[n], sign[n], target[n] = presc_v[i], 0.0, arena[presc_starts[i] + 2]
        n += 1
    for i in range(lim_v.size):
        if contact[i] != 0:
            dofs[n], sign[n], target[n] = lim_v[i], float(contact[i]), 0.0
            n += 1
    for i in range(n):
        unit[i, :] = 0.0
        unit[i, dofs[i]] = 1.0
    return n


@jit
def step_projection(q: np.ndarray, v: np.ndarray, arena: np.ndarray, lock_q: np.ndarray,
                    lock_v: np.ndarray, lock_starts: np.ndarray, presc_q: np.ndarray,
                    presc_v: np.ndarray, presc_starts: np.ndarray, presc_times: np.ndarray,
                    t: float, decay: float, lim_q: np.ndarray, lim_v: np.ndarray,
                    lim_lo: np.ndarray, lim_hi: np.ndarray, lim_free: np.ndarray,
                    contact: np.ndarray, dofs: np.ndarray, target: np.ndarray,
                    sign: np.ndarray, unit: np.ndarray) -> int:
    """Rows of the velocity correction at the end (time ``t``, s) of an accepted step; returns n.

    Locks (``lock_*`` (l,)): joint q at ``lock_q`` held at the message value at
    ``lock_starts``; its position error is multiplied by ``decay`` (in place,
    exp(-w h): unconditionally stable whatever the next step), and its row's
    target rate is 0. Prescribed joints (``presc_*`` (p,)): the same toward
    the motion of their message (``state``, ``state_dot``, ``state_ddot`` at
    ``presc_starts``, written at ``arena[presc_times]``) continued to ``t`` at
    constant acceleration (:func:`prescribed_at`), the row's target rate the
    motion's rate at ``t``. Stops: a joint past its range, or within
    ``STOP_BAND`` of it, is put on the limit (``q`` in place), marked in
    ``contact`` (s,) (+1 lower, -1 upper, 0 off: the stops the next step
    holds) and gets a row with target rate 0, unilateral: the solve drops the
    rows of joints moving away from their stop (stopping them would need a
    pull). If there is no lock, no prescribed joint and no stop moving into
    its limit, the rates need no correction: then it returns -n - 1.
    """
    n, moving_in = 0, False
    for i in range(lock_q.size):
        j, held = lock_q[i], arena[lock_starts[i]]
        q[j] = held + (q[j] - held) * decay
        dofs[n], sign[n], target[n] = lock_v[i], 0.0, 0.0
        n += 1
    for i in range(presc_q.size):
        j, s = presc_q[i], presc_starts[i]
        held, rate = prescribed_at(arena[s], arena[s + 1], arena[s + 2],
                                   t - arena[presc_times[i]])
        q[j] = held + (q[j] - held) * decay
        dofs[n], sign[n], target[n] = presc_v[i], 0.0, rate
        n += 1
    for i in range(lim_q.size):
        contact[i] = 0
        if not lim_free[i]:
            continue
        j, d = lim_q[i], lim_v[i]
        if q[j] >= lim_hi[i] - STOP_BAND:
            q[j] = lim_hi[i]
            contact[i] = -1
            dofs[n], sign[n], target[n] = d, -1.0, 0.0
            moving_in = moving_in or v[d] > 0.0
            n += 1
        elif q[j] <= lim_lo[i] + STOP_BAND:
            q[j] = lim_lo[i]
            contact[i] = 1
            dofs[n], sign[n], target[n] = d, 1.0, 0.0
            moving_in = moving_in or v[d] < 0.0
            n += 1
    for i in range(n):
        unit[i, :] = 0.0
        unit[i, dofs[i]] = 1.0
    if lock_q.size == 0 and presc_q.size == 0 and not moving_in:
        return -n - 1
    return n


@jit
def stop_crossing_error(q1: np.ndarray, lim_q: np.ndarray, lim_v: np.ndarray,
                        lim_lo: np.ndarray, lim_hi: np.ndarray, lim_free: np.ndarray,
                        contact: np.ndarray, scale: np.ndarray) -> float:
    """How far a step overshot the stops it reached, in units of the tolerance.

    For each free stop not in contact at the step's start (``contact``) whose
    joint is beyond its range at the step's end (``q1``): the penetration
    divided by ``scale`` of its tangent component (the dof ``lim_v``); returns
    the max (0 if no stop was reached). An adaptive integrator rejects the
    step when this exceeds 1, which locates the arrival at the stop to its
    tolerance.
    """
    worst = 0.0
    for i in range(lim_q.size):
        if not lim_free[i] or contact[i] != 0:
            continue
        b = q1[lim_q[i]]
        depth = b - lim_hi[i] if b > lim_hi[i] else (lim_lo[i] - b if b < lim_lo[i] else 0.0)
        e = depth / scale[lim_v[i]]
        if e > worst:
            worst = e
    return worst


#: Relative pivot (of its diagonal) below which a constraint row counts as
#: dependent on the rows before it: rounding of M^-1 is ~1e-15 relative.
DEPENDENT_ROW = 1e-10


@jit
def solve_constraints(minv_rows: np.ndarray, rows: np.ndarray, n: int, dofs: np.ndarray,
                      target: np.ndarray, sign: np.ndarray, qacc: np.ndarray,
                      force: np.ndarray, arena: np.ndarray, joint_v: np.ndarray,
                      force_starts: np.ndarray, force_times: np.ndarray, t: float) -> None:
    """Exact constraint forces on the active rows, by an active-set loop.

    Row i of the constraint Jacobian J is ``rows[i]`` (nv,): e_dofs[i] for a
    joint's row (``dofs[i]`` >= 0: a lock, a prescribed joint or a stop), any
    row for an equality's (``dofs[i]`` = -1); ``minv_rows`` (>= n, nv): row i
    = M^-1 rows[i]. Solves (J M^-1 J^T) lam = target - J qacc_free (Cholesky;
    the matrix is symmetric positive definite for independent rows), drops
    stop rows that would pull (sign * lam < 0) and solves again, then
    ``qacc`` (nv,) += M^-1 J^T lam and ``force`` (nv,) = J^T lam. The joints'
    rows' lam go to the messages of the joints with dofs ``joint_v``.

    The same equations on velocities (``qacc`` -> v, ``target`` -> rates) give
    the impulse that corrects the rows' rates: an inelastic impact at a stop
    or at a weld's capture, a lock taking out its drift.
    """
    force[:] = 0.0
    keep = np.ones(n, dtype=np.bool_)
    idx = np.empty(n, dtype=np.int64)
    A = np.empty((n, n))
    lam = np.empty(n)
    m = 0
    while True:
        m = 0
        for i in range(n):
            if keep[i]:
                idx[m] = i
                m += 1
        if m == 0:
            break
        for a in range(m):
            ra = idx[a]
            for b in range(m):
                A[a, b] = _row_dot(rows[ra], dofs[ra], minv_rows[idx[b]])
            lam[a] = target[ra] - _row_dot(rows[ra], dofs[ra], qacc)
        # Cholesky A = L L^T in place (lower triangle), then two triangular solves.
        # A row that depends on the rows before it (a pivot below DEPENDENT_ROW of
        # its diagonal: a planar loop's out-of-plane row, a zero row) gets lam = 0.
        for j in range(m):
            s = A[j, j]
            for k in range(j):
                s -= A[j, k] * A[j, k]
            if s <= DEPENDENT_ROW * A[j, j]:
                for k in range(j):
                    A[j, k] = 0.0
                for i in range(j + 1, m):
                    A[i, j] = 0.0
                A[j, j], lam[j] = 1.0, 0.0
                continue
            A[j, j] = math.sqrt(s)
            for i in range(j + 1, m):
                s = A[i, j]
                for k in range(j):
                    s -= A[i, k] * A[j, k]
                A[i, j] = s / A[j, j]
        for i in range(m):
            s = lam[i]
            for k in range(i):
                s -= A[i, k] * lam[k]
            lam[i] = s / A[i, i]
        for i in range(m - 1, -1, -1):
            s = lam[i]
            for k in range(i + 1, m):
                s -= A[k, i] * lam[k]
            lam[i] = s / A[i, i]
        pulls = False
        for a in range(m):
            if sign[idx[a]] * lam[a] < 0.0:
                keep[idx[a]] = False
                pulls = True
        if not pulls:
            for a in range(m):
                minv_row, row = minv_rows[idx[a]], rows[idx[a]]
                for j in range(qacc.size):
                    qacc[j] += lam[a] * minv_row[j]
                    force[j] += lam[a] * row[j]
            break
    for i in range(force_starts.size):
        f = 0.0
        for a in range(m):
            if dofs[idx[a]] == joint_v[i]:
                f += lam[a]
        arena[force_starts[i]] = f
        arena[force_times[i]] = t


@jit
def _row_dot(row: np.ndarray, dof: int, x: np.ndarray) -> float:
    """row . x, for a joint's unit row (``dof`` >= 0) x[dof]."""
    if dof >= 0:
        return x[dof]
    s = 0.0
    for k in range(x.size):
        s += row[k] * x[k]
    return s


# -- integrators: Runge-Kutta stages on the state manifold ------------------------------

@jit
def manifold_step(y: np.ndarray, dy: np.ndarray, h: float, out: np.ndarray,
                  eu_y: np.ndarray, eu_t: np.ndarray, rot_q: np.ndarray,
                  rot_v: np.ndarray) -> None:
    """``out`` (n_y,) = y ⊕ h dy (see :class:`mbsim.integrators.Manifold`).

    Euclidean components: out[eu_y] = y[eu_y] + h dy[eu_t]. Unit quaternion
    blocks y[rot_q[b] : +4] (w x y z) with body-frame rotation vectors
    dy[rot_v[b] : +3]: normalised, then q ⊗ exp(h dy / 2) (MuJoCo's
    ``mju_quatIntegrate``, hence ``mj_integratePos``, to round-off).
    """
    for k in range(eu_y.size):
        out[eu_y[k]] = y[eu_y[k]] + h * dy[eu_t[k]]
    for b in range(rot_q.size):
        i, j = rot_q[b], rot_v[b]
        w0, x0, y0, z0 = y[i], y[i + 1], y[i + 2], y[i + 3]
        norm = math.sqrt(w0 * w0 + x0 * x0 + y0 * y0 + z0 * z0)
        if norm > 1e-15:
            w0, x0, y0, z0 = w0 / norm, x0 / norm, y0 / norm, z0 / norm
        else:
            w0, x0, y0, z0 = 1.0, 0.0, 0.0, 0.0
        ax, ay, az = dy[j], dy[j + 1], dy[j + 2]
        speed = math.sqrt(ax * ax + ay * ay + az * az)
        if speed < 1e-15:
            out[i], out[i + 1], out[i + 2], out[i + 3] = w0, x0, y0, z0
            continue
        half = 0.5 * h * speed
        s = math.sin(half) / speed
        rw, rx, ry, rz = math.cos(half), ax * s, ay * s, az * s
        out[i] = w0 * rw - x0 * rx - y0 * ry - z0 * rz
        out[i + 1] = w0 * rx + x0 * rw + y0 * rz - z0 * ry
        out[i + 2] = w0 * ry - x0 * rz + y0 * rw + z0 * rx
        out[i + 3] = w0 * rz + x0 * ry - y0 * rx + z0 * rw


@jit
def lie_correct(dy: np.ndarray, h: float, k: np.ndarray, rot_v: np.ndarray) -> None:
    """Munthe-Kaas stage correction, in place on the stage derivative ``k`` (nt,).

    For each rotation block b, theta = h dy[rot_v[b] : +3] is the stage's
    algebra increment and k's body rate w becomes d(theta)/dt = J_r^-1(theta) w:
    w + 1/2 theta x w + c (theta (theta . w) - |theta|^2 w), with
    c = 1/|theta|^2 - (1 + cos|theta|) / (2 |theta| sin|theta|) (-> 1/12).
    """
    for b in range(rot_v.size):
        j = rot_v[b]
        tx, ty, tz = h * dy[j], h * dy[j + 1], h * dy[j + 2]
        wx, wy, wz = k[j], k[j + 1], k[j + 2]
        n2 = tx * tx + ty * ty + tz * tz
        if n2 < 1e-8:
            c = 1.0 / 12.0 + n2 / 720.0
        else:
            nn = math.sqrt(n2)
            c = 1.0 / n2 - (1.0 + math.cos(nn)) / (2.0 * nn * math.sin(nn))
        dot = tx * wx + ty * wy + tz * wz
        k[j] = wx + 0.5 * (ty * wz - tz * wy) + c * (tx * dot - n2 * wx)
        k[j + 1] = wy + 0.5 * (tz * wx - tx * wz) + c * (ty * dot - n2 * wy)
        k[j + 2] = wz + 0.5 * (tx * wy - ty * wx) + c * (tz * dot - n2 * wz)


@jit
def rk_combine(y: np.ndarray, K: np.ndarray, a: np.ndarray, n: int, h: float,
               dy: np.ndarray, out: np.ndarray, eu_y: np.ndarray, eu_t: np.ndarray,
               rot_q: np.ndarray, rot_v: np.ndarray, correct_last: bool) -> None:
    """dy (nt,) = sum_{j<n} a[j] K[j] (K: (s, nt)); out = y ⊕ h dy.

    With ``correct_last``, first applies :func:`lie_correct` to stage K[n-1],
    whose algebra increment is still in ``dy`` (the combination that produced
    that stage's state): one call per stage instead of two.
    """
    if correct_last:
        lie_correct(dy, h, K[n - 1], rot_v)
    for i in range(dy.size):
        s = 0.0
        for j in range(n):
            s += a[j] * K[j, i]
        dy[i] = s
    manifold_step(y, dy, h, out, eu_y, eu_t, rot_q, rot_v)


@jit
def tick_ns(k: int, period: float) -> int:
    """Time (integer ns) of tick ``k`` of a task of ``period`` (s): k period
    rounded once, so that rounding does not accumulate over the ticks (tick 50
    of a period T/50 is at T, as ``until = T`` is, not 25 ns after it). The
    Python tick loop and the compiled one both count ticks with it."""
    return round(k * period * 1e9)


@jit_inline
def next_tick_ns(ticks: np.ndarray, periods: np.ndarray) -> int:
    """Time (integer ns) of the next tick of any task: the smallest
    :func:`tick_ns` of the tasks' tick counts ``ticks`` and ``periods`` (k,)."""
    t_ns = tick_ns(ticks[0], periods[0])
    for k in range(1, ticks.size):
        t_ns = min(t_ns, tick_ns(ticks[k], periods[k]))
    return t_ns


@jit
def fixed_substeps(interval: float, max_step: float) -> int:
    """Equal fixed steps of at most ``max_step`` (s; <= 0: no limit, one step)
    in ``interval`` (s). Intervals are differences of float seconds: a relative
    slack keeps an interval of exactly k max_steps at k substeps."""
    if max_step <= 0.0:
        return 1
    return max(1, math.ceil(interval / max_step * (1.0 - 1e-9)))


@jit
def copy_into(dst: np.ndarray, src: np.ndarray) -> None:
    """dst[:] = src, both (n,): an element loop (numba's slice assignment checks
    for overlap, and may copy)."""
    for i in range(dst.size):
        dst[i] = src[i]


@structref.register
class RkArraysType(types.StructRef):
    """Numba type of :class:`RkArrays`."""

    def preprocess_fields(self, fields: tuple) -> tuple:
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class RkArrays(structref.StructRefProxy):
    """A fixed-step Runge-Kutta method's arrays, one object for :func:`rk_steps`:
    the tableau ``A`` (s, s), ``B``, ``C`` (s,), ``correct`` (Lie correction),
    the stages ``K`` (s, nt), work arrays ``dy`` (nt,), ``out`` (ny,) and the
    manifold ``eu_y``, ``eu_t``, ``rot_q``, ``rot_v``
    (``mbsim.integrators.Manifold``). One argument instead of twelve: a call
    from Python unboxes a structref once (~0.3 us) where twelve arguments cost
    ~1.2 us. Its arrays are borrowed (:mod:`mbsim.compiled.borrow`);
    ``keep_alive`` holds them."""

    # The fields, as compiled code reads them (the proxy itself has none).
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    correct: bool
    K: np.ndarray
    dy: np.ndarray
    out: np.ndarray
    eu_y: np.ndarray
    eu_t: np.ndarray
    rot_q: np.ndarray
    rot_v: np.ndarray
    keep_alive: tuple


structref.define_boxing(RkArraysType, RkArrays)

_RK_FIELDS = ("A", "B", "C", "correct", "K", "dy", "out", "eu_y", "eu_t", "rot_q", "rot_v")


@jit
def _new_rk_arrays(typ: types.TypeRef, A: np.ndarray, B: np.ndarray, C: np.ndarray,
                   correct: bool, K: np.ndarray, dy: np.ndarray, out: np.ndarray,
                   eu_y: np.ndarray, eu_t: np.ndarray, rot_q: np.ndarray,
                   rot_v: np.ndarray) -> RkArrays:
    rk: RkArrays = structref.new(typ)  # type: ignore[call-arg]
    rk.A, rk.B, rk.C, rk.correct = borrowed(A), borrowed(B), borrowed(C), correct
    rk.K, rk.dy, rk.out = borrowed(K), borrowed(dy), borrowed(out)
    rk.eu_y, rk.eu_t, rk.rot_q, rk.rot_v = (borrowed(eu_y), borrowed(eu_t), borrowed(rot_q),
                                            borrowed(rot_v))
    return rk


def rk_arrays(tableau: tuple, K: np.ndarray, dy: np.ndarray, out: np.ndarray,
              manifold: tuple) -> RkArrays:
    """An :class:`RkArrays` of ``tableau`` = (A, B, C, correct), the work arrays
    and ``manifold`` = (eu_y, eu_t, rot_q, rot_v)."""
    values = (*tableau, K, dy, out, *manifold)
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]  # kernels as Python
        return SimpleNamespace(**dict(zip(_RK_FIELDS, values, strict=True)))  # type: ignore[return-value]
    typ = RkArraysType(fields=[(name, borrowed_type(typeof(v)))
                               for name, v in zip(_RK_FIELDS, values, strict=True)])
    rk = _new_rk_arrays(typ, *values)  # type: ignore[arg-type]
    rk.keep_alive = values
    return rk


@jit_inline
def rk_stage_state(rk: RkArrays, y: np.ndarray, i: int, t: float, h: float,
                   ys: np.ndarray) -> float:
    """Stage i's state of a step of size ``h`` from ``(t, y)`` into ``ys`` (ny,):
    y itself for i = 0, else y ⊕ h sum_j A[i, j] K[j] (:func:`rk_combine`; from
    the third stage on, the one before it Lie-corrected first); returns its time."""
    if i == 0:
        copy_into(ys, y)
        return t
    rk_combine(y, rk.K, rk.A[i], i, h, rk.dy, ys, rk.eu_y, rk.eu_t, rk.rot_q, rk.rot_v,
               rk.correct and i >= 2)
    return t + rk.C[i] * h


@jit_inline
def rk_step_end(rk: RkArrays, y: np.ndarray, h: float) -> None:
    """y (ny,) = y ⊕ h sum_j B[j] K[j]: the end of a step of size ``h``."""
    s = rk.B.size
    rk_combine(y, rk.K, rk.B, s, h, rk.dy, rk.out, rk.eu_y, rk.eu_t, rk.rot_q, rk.rot_v,
               rk.correct and s >= 2)
    copy_into(y, rk.out)


@jit_inline
def rk_steps(evaluate: Callable, ctx: Any, y: np.ndarray, t0: float, h: float, n_steps: int,
             rk: RkArrays, K: np.ndarray, ys: np.ndarray, current: bool) -> int:
    """``n_steps`` explicit Runge-Kutta steps of size ``h`` from ``(t0, y)``, in
    place: the one stage loop of every path (``mbsim.integrators.ExplicitRungeKutta``
    runs it as Python around ``system.derivative``; the backends' fused paths run
    it compiled, or as Python around their solver's calls).

    ``rk``: the method's arrays (:class:`RkArrays`), ``K`` its stages (s, nt)
    (``rk.K``, given apart so that a Python caller indexes it directly). Stage
    i's state goes into ``ys`` (ny,) (:func:`rk_stage_state`), then
    ``evaluate(ctx, ys, t_i, K[i], first)`` writes its derivative into ``K[i]``
    and returns a checksum, non-finite to stop; ``first`` is True for the first
    evaluation when ``current`` (its kinematics were published already: a
    tick's outputs). Returns -1, or the number of evaluations done when one was
    non-finite (y is then the state at the start of its step).
    """
    s = K.shape[0]
    n_eval = 0
    for step in range(n_steps):
        t = t0 + step * h
        for i in range(s):
            ti = rk_stage_state(rk, y, i, t, h, ys)
            n_eval += 1
            if not math.isfinite(evaluate(ctx, ys, ti, K[i], current and n_eval == 1)):
                return n_eval
        rk_step_end(rk, y, h)
    return -1


@jit
def error_scale(y: np.ndarray, y_new: np.ndarray, atol: np.ndarray, rtol: np.ndarray,
                eu_y: np.ndarray, eu_t: np.ndarray, scale: np.ndarray) -> None:
    """scale (nt,) = atol + rtol max(|y|, |y_new|) per tangent component; a
    rotation's magnitude is 1 rad (a quaternion has none)."""
    for i in range(scale.size):
        scale[i] = atol[i] + rtol[i]
    for k in range(eu_y.size):
        mag = max(abs(y[eu_y[k]]), abs(y_new[eu_y[k]]))
        scale[eu_t[k]] = atol[eu_t[k]] + rtol[eu_t[k]] * mag


@jit
def scaled_error(E: np.ndarray, K: np.ndarray, h: float, scale: np.ndarray,
                 err: np.ndarray) -> float:
    """err (nt,) = |h sum_j E[j] K[j]| / scale; returns the max (0 if empty)."""
    worst = 0.0
    for i in range(err.size):
        s = 0.0
        for j in range(E.size):
            s += E[j] * K[j, i]
        e = abs(h * s) / scale[i]
        err[i] = e
        if e > worst or e != e:  # a NaN stays the result
            worst = e
    return worst


@jit
def scaled_error_dop853(E5: np.ndarray, E3: np.ndarray, K: np.ndarray, h: float,
                        scale: np.ndarray, err: np.ndarray) -> float:
    """Hairer's DOP853 estimate per component, scaled: e5^2 / sqrt(e5^2 + 0.01 e3^2)
    with e5, e3 = |h sum_j E[j] K[j]| / scale; into ``err``, returns the max."""
    worst = 0.0
    for i in range(err.size):
        s5, s3 = 0.0, 0.0
        for j in range(E5.size):
            s5 += E5[j] * K[j, i]
            s3 += E3[j] * K[j, i]
        e5, e3 = abs(h * s5) / scale[i], abs(h * s3) / scale[i]
        denom = math.sqrt(e5 * e5 + 0.01 * e3 * e3)
        e = e5 * e5 / denom if denom > 0.0 else (0.0 if denom == 0.0 else denom)
        err[i] = e
        if e > worst or e != e:
            worst = e
    return worst


# -- effects ---------------------------------------------------------------------------

@jit
def point_mass_forces(mu: float, arena: np.ndarray, r_starts: np.ndarray,
                      m_starts: np.ndarray, f_starts: np.ndarray, f_times: np.ndarray,
                      t: float) -> None:
    """Point-mass gravity on n targets, message to message: force (3 floats at
    ``f_starts``) = -mu m r / |r|^3 with r (3 at ``r_starts``) and m (at
    ``m_starts``), all (n,) offsets in ``arena``; stamps ``f_times`` with t."""
    for i in range(r_starts.size):
        s = r_starts[i]
        x, y, z = arena[s], arena[s + 1], arena[s + 2]
        r2 = x * x + y * y + z * z
        f = -mu * arena[m_starts[i]] / (r2 * math.sqrt(r2))
        o = f_starts[i]
        arena[o], arena[o + 1], arena[o + 2] = f * x, f * y, f * z
        arena[f_times[i]] = t


@jit
def zonal_acceleration(F: np.ndarray, x: float, y: float, z: float,
                       point_mass: bool) -> tuple[float, float, float]:
    """Zonal-harmonics gravity (m/s^2) at r = (x, y, z) (m) from the source's
    centre; ``F = [mu, R, J2, J3, J4, pole (3, unit)]``
    (:class:`mbsim.effects.gravity_models.ZonalHarmonicsGravityModel`), the
    point-mass term included if ``point_mass``. A zero J3 or J4 adds nothing."""
    mu, R, J2, J3, J4, k0, k1, k2 = F[0], F[1], F[2], F[3], F[4], F[5], F[6], F[7]
    r2 = x * x + y * y + z * z
    rn = math.sqrt(r2)
    h0, h1, h2 = x / rn, y / rn, z / rn
    u = h0 * k0 + h1 * k1 + h2 * k2  # sine of the latitude
    u2 = u * u
    q = R / rn
    q2 = q * q
    # Coefficients of r_hat and of the pole, summed over the harmonics.
    c_r = J2 * q2 * (15.0 * u2 - 3.0) / 2.0
    c_k = -J2 * q2 * 3.0 * u
    if J3 != 0.0:
        q3 = q2 * q
        c_r = c_r + J3 * q3 * (35.0 * u2 * u - 15.0 * u) / 2.0
        c_k = c_k - J3 * q3 * (15.0 * u2 - 3.0) / 2.0
    if J4 != 0.0:
        q4 = q2 * q2
        c_r = c_r + J4 * q4 * (315.0 * u2 * u2 - 210.0 * u2 + 15.0) / 8.0
        c_k = c_k - J4 * q4 * (35.0 * u2 * u - 15.0 * u) / 2.0
    if point_mass:
        c_r = c_r - 1.0
    g = mu / r2
    a_r, a_k = g * c_r, g * c_k
    return a_r * h0 + a_k * k0, a_r * h1 + a_k * k1, a_r * h2 + a_k * k2


@jit
def zonal_accelerations(F: np.ndarray, r: np.ndarray, out: np.ndarray, point_mass: bool) -> None:
    """``out[i]`` = :func:`zonal_acceleration` at ``r[i]``; r, out (n, 3)."""
    for i in range(r.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = zonal_acceleration(F, r[i, 0], r[i, 1], r[i, 2],
                                                             point_mass)


@jit
def zonal_forces(F: np.ndarray, arena: np.ndarray, r_starts: np.ndarray, m_starts: np.ndarray,
                 f_starts: np.ndarray, f_times: np.ndarray, t: float) -> None:
    """Zonal-harmonics gravity on n targets, message to message (the layout of
    :func:`point_mass_forces`): force = a(r) m, :func:`zonal_acceleration`
    with its point-mass term."""
    for i in range(r_starts.size):
        s = r_starts[i]
        ax, ay, az = zonal_acceleration(F, arena[s], arena[s + 1], arena[s + 2], True)
        m = arena[m_starts[i]]
        o = f_starts[i]
        arena[o], arena[o + 1], arena[o + 2] = ax * m, ay * m, az * m
        arena[f_times[i]] = t


@jit
def rotate_N_to_B3(s1: float, s2: float, s3: float, x: float, y: float, z: float
                   ) -> tuple[float, float, float]:
    """[BN] v for sigma_BN = (s1, s2, s3) and v = (x, y, z): AMSS eq. 3.154
    expanded as in ``mbsim.effects.gravity_models._rotate_N_to_B``."""
    ss = s1 * s1 + s2 * s2 + s3 * s3
    d = 1.0 / ((1.0 + ss) * (1.0 + ss))
    a, b, c = 1.0 - 8.0 * d * ss, 8.0 * d * (s1 * x + s2 * y + s3 * z), 4.0 * (1.0 - ss) * d
    return (a * x + b * s1 - c * (s2 * z - s3 * y), a * y + b * s2 - c * (s3 * x - s1 * z),
            a * z + b * s3 - c * (s1 * y - s2 * x))


@jit
def gravity_gradient_torque(mu: float, x: float, y: float, z: float, s1: float, s2: float,
                            s3: float, J: np.ndarray) -> tuple[float, float, float]:
    """Gravity-gradient torque (N m, B components) about a body's centre of mass:

        tau_B = 3 mu / r^5 (r_B x J r_B),  r_B = [BN] r

    with r = (x, y, z) (m, N components) the centre of mass relative to a point
    mass mu (m^3/s^2), sigma_BN = (s1, s2, s3) and J (9,) the inertia about the
    centre of mass (kg m^2, B components, row-major)."""
    u0, u1, u2 = rotate_N_to_B3(s1, s2, s3, x, y, z)
    j0 = J[0] * u0 + J[1] * u1 + J[2] * u2
    j1 = J[3] * u0 + J[4] * u1 + J[5] * u2
    j2 = J[6] * u0 + J[7] * u1 + J[8] * u2
    r2 = x * x + y * y + z * z
    k = 3.0 * mu / (r2 * r2 * math.sqrt(r2))
    return k * (u1 * j2 - u2 * j1), k * (u2 * j0 - u0 * j2), k * (u0 * j1 - u1 * j0)


@jit
def gradient_torques(mu: float, arena: np.ndarray, r_starts: np.ndarray, s_starts: np.ndarray,
                     J_starts: np.ndarray, tau_starts: np.ndarray, tau_times: np.ndarray,
                     t: float) -> None:
    """:func:`gravity_gradient_torque` on n targets, message to message: r (3 at
    ``r_starts``), sigma_BN (3 at ``s_starts``) and the inertia (9 at
    ``J_starts``) in, the torque (3 at ``tau_starts``) out, ``tau_times`` stamped."""
    for i in range(r_starts.size):
        r, s, j = r_starts[i], s_starts[i], J_starts[i]
        t0, t1, t2 = gravity_gradient_torque(mu, arena[r], arena[r + 1], arena[r + 2], arena[s],
                                             arena[s + 1], arena[s + 2], arena[j : j + 9])
        o = tau_starts[i]
        arena[o], arena[o + 1], arena[o + 2] = t0, t1, t2
        arena[tau_times[i]] = t


@jit
def add_gradient_torques(mu: float, r_PS: np.ndarray, sigma_BN: np.ndarray, J: np.ndarray,
                         tau_B: np.ndarray) -> None:
    """``tau_B[i] +=`` :func:`gravity_gradient_torque` of row i: r_PS (n, 3) (m),
    sigma_BN (n, 3), J (n, 9) (kg m^2), tau_B (n, 3) (N m)."""
    for i in range(r_PS.shape[0]):
        t0, t1, t2 = gravity_gradient_torque(mu, r_PS[i, 0], r_PS[i, 1], r_PS[i, 2],
                                             sigma_BN[i, 0], sigma_BN[i, 1], sigma_BN[i, 2], J[i])
        tau_B[i, 0] += t0
        tau_B[i, 1] += t1
        tau_B[i, 2] += t2


@jit
def dipole_field(F: np.ndarray, t: float, x: float, y: float, z: float
                 ) -> tuple[float, float, float]:
    """Tilted-dipole field (T, N components) at r = (x, y, z) (m, N) at time t (s):
    (R / r)^3 (3 (g . r_hat) r_hat - g) with g = R_z(theta0 + omega t) g_E;
    ``F = [g_E (3, T), R (m), omega (rad/s), theta0 (rad)]``
    (:class:`mbsim.effects.magnetic_field.TiltedDipoleField`)."""
    angle = F[5] + F[4] * t
    c, s = math.cos(angle), math.sin(angle)
    gx, gy, gz = c * F[0] - s * F[1], s * F[0] + c * F[1], F[2]
    rn = math.sqrt(x * x + y * y + z * z)
    ux, uy, uz = x / rn, y / rn, z / rn
    q = F[3] / rn
    k = q * q * q
    d = 3.0 * (ux * gx + uy * gy + uz * gz)
    return k * (d * ux - gx), k * (d * uy - gy), k * (d * uz - gz)


@jit
def dipole_fields(F: np.ndarray, t: float, r_N: np.ndarray, out: np.ndarray) -> None:
    """:func:`dipole_field` at the rows of r_N (n, 3) (m) into out (n, 3) (T)."""
    for i in range(r_N.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = dipole_field(F, t, r_N[i, 0], r_N[i, 1], r_N[i, 2])


@jit
def finish_scene_derivative(v: np.ndarray, qacc: np.ndarray, ydot: np.ndarray) -> float:
    """ydot[:nv] = v, ydot[nv:2nv] = qacc; returns sum(ydot), the evaluation's
    non-finite checksum (a NaN or inf anywhere makes it non-finite)."""
    nv = v.size
    for i in range(nv):
        ydot[i] = v[i]
        ydot[nv + i] = qacc[i]
    total = 0.0
    for i in range(ydot.size):
        total += ydot[i]
    return total
