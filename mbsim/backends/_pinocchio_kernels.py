"""Compiled kernels of the Pinocchio backend: the arithmetic around pin's calls.

Pinocchio's Python API hands out one small object per joint (``data.oMi[j]``,
``data.v[j]``, ``fext[j]``); reading or writing them one by one costs ~1 us
each. The backend instead views each of these ``std::vector`` s as one numpy
array (see ``PinocchioBackend._vector_view``) and these kernels do the frame
and state conversions over all joints in one call.

Layouts (pin's, in its own memory): ``oMi`` (njoints, 12) = [rotation
column-major (9), translation (3)] per joint, the joint's pose in the world;
``vJ`` (njoints, 6) = [linear, angular] spatial velocity of the joint in its
own axes; ``fext`` (njoints, 6) = [force, torque] in joint axes about its
origin. Free joints (k,): ``free_quat`` row of their quaternion in ``quat``
(nquat, 4, w x y z, normalised), ``free_lin`` first dof of the translation,
``free_arm`` the translation's armature.
"""

from __future__ import annotations

import math

import numpy as np
from numba import typeof, types
from numba.experimental import structref

from mbsim.compiled.borrow import borrowed, borrowed_type
from mbsim.compiled.interpreter import run_due_tasks, run_program
from mbsim.compiled.jit import jit, jit_inline
from mbsim.compiled.scene_kernels import (
    RkArrays,
    assemble_loads,
    constraint_rows,
    copy_into,
    finish_scene_derivative,
    fixed_substeps,
    next_tick_ns,
    publish_kinematics_of,
    rk_stage_state,
    rk_step_end,
    shift_to_origin,
    solve_constraints,
    write_com_slot,
)

__all__ = ["set_state", "frames", "loads", "accelerations", "free_rows_to_world",
           "mass_matrix_to_world", "system_com", "SceneBundle", "scene_bundle",
           "before_kinematics", "stage_state", "step_end", "between", "after_dynamics",
           "finish", "publish"]


@jit
def _rotate(q: np.ndarray, x: float, y: float, z: float, sign: float, out: np.ndarray) -> None:
    """out (3,) = R(q) [x, y, z] (sign +1) or R(q)^T [x, y, z] (sign -1), q = w x y z."""
    w, a, b, c = q[0], sign * q[1], sign * q[2], sign * q[3]
    # v' = v + 2 w (u x v) + 2 u x (u x v), u = (a, b, c)
    tx, ty, tz = 2.0 * (b * z - c * y), 2.0 * (c * x - a * z), 2.0 * (a * y - b * x)
    out[0] = x + w * tx + (b * tz - c * ty)
    out[1] = y + w * ty + (c * tx - a * tz)
    out[2] = z + w * tz + (a * ty - b * tx)


@jit
def set_state(q: np.ndarray, v: np.ndarray, q_pin: np.ndarray, v_pin: np.ndarray,
              scalar_q: np.ndarray, scalar_q0: np.ndarray, quat_idx: np.ndarray,
              quat: np.ndarray, free_quat: np.ndarray, free_lin: np.ndarray,
              omega_x_v: np.ndarray) -> None:
    """mbsim's (MuJoCo's) q (nq,), v (nv,) -> pin's q_pin, v_pin.

    Hinges and slides ``scalar_q`` (s,) are shifted by their reference
    ``scalar_q0``; each quaternion at ``quat_idx`` (nquat, 4, w x y z in q) is
    normalised into ``quat`` and stored x y z w in q_pin; a free joint's linear
    velocity goes to body axes, v_B = R^T v_N, and ``omega_x_v`` (k, 3) gets
    omega x v_B for the acceleration conversion.
    """
    copy_into(q_pin, q)
    for i in range(scalar_q.size):
        q_pin[scalar_q[i]] -= scalar_q0[i]
    for r in range(quat_idx.shape[0]):
        w, x, y, z = q[quat_idx[r, 0]], q[quat_idx[r, 1]], q[quat_idx[r, 2]], q[quat_idx[r, 3]]
        n = math.sqrt(w * w + x * x + y * y + z * z)
        quat[r, 0], quat[r, 1], quat[r, 2], quat[r, 3] = w / n, x / n, y / n, z / n
        q_pin[quat_idx[r, 0]] = x / n
        q_pin[quat_idx[r, 1]] = y / n
        q_pin[quat_idx[r, 2]] = z / n
        q_pin[quat_idx[r, 3]] = w / n
    copy_into(v_pin, v)
    for i in range(free_lin.size):
        d = free_lin[i]
        _rotate(quat[free_quat[i]], v[d], v[d + 1], v[d + 2], -1.0, v_pin[d : d + 3])
        wx, wy, wz = v_pin[d + 3], v_pin[d + 4], v_pin[d + 5]
        vx, vy, vz = v_pin[d], v_pin[d + 1], v_pin[d + 2]
        omega_x_v[i, 0] = wy * vz - wz * vy
        omega_x_v[i, 1] = wz * vx - wx * vz
        omega_x_v[i, 2] = wx * vy - wy * vx


@jit
def frames(oMi: np.ndarray, vJ: np.ndarray, frame_joint: np.ndarray, frame_p_JF: np.ndarray,
           frame_R_JF: np.ndarray, r_N: np.ndarray, dcm_NF: np.ndarray, v_N: np.ndarray,
           omega_F: np.ndarray) -> None:
    """Frames (nf,) fixed to joints ``frame_joint`` at ``frame_p_JF`` (nf, 3) with
    axes ``frame_R_JF`` (nf, 3, 3): world position, axes, origin velocity
    (world axes) and angular velocity (frame axes), from pin's oMi and vJ."""
    for i in range(frame_joint.size):
        j = frame_joint[i]
        X, t = oMi[j], vJ[j]
        p, RJF = frame_p_JF[i], frame_R_JF[i]
        # R_NJ[a, b] = X[3 b + a] (column-major)
        vx = t[0] + t[4] * p[2] - t[5] * p[1]  # v_J + w_J x p_JF
        vy = t[1] + t[5] * p[0] - t[3] * p[2]
        vz = t[2] + t[3] * p[1] - t[4] * p[0]
        for a in range(3):
            r_N[i, a] = X[9 + a] + X[a] * p[0] + X[3 + a] * p[1] + X[6 + a] * p[2]
            v_N[i, a] = X[a] * vx + X[3 + a] * vy + X[6 + a] * vz
            for b in range(3):
                dcm_NF[i, a, b] = X[a] * RJF[0, b] + X[3 + a] * RJF[1, b] + X[6 + a] * RJF[2, b]
            omega_F[i, a] = RJF[0, a] * t[3] + RJF[1, a] * t[4] + RJF[2, a] * t[5]


@jit
def loads(frame_wrench_N: np.ndarray, frame_joint: np.ndarray, frame_p_JF: np.ndarray,
          oMi: np.ndarray, fext: np.ndarray, tau: np.ndarray, tau_pin: np.ndarray,
          quat: np.ndarray, free_quat: np.ndarray, free_lin: np.ndarray,
          free_arm: np.ndarray, omega_x_v: np.ndarray) -> None:
    """Frame wrenches (nf, 6) [force, torque] in world axes at the frame origins
    -> ``fext`` about the joint origins in joint axes; ``tau`` (nv,) -> ``tau_pin``
    with free joints' forces in body axes, less MuJoCo's armature difference."""
    fext[:] = 0.0
    for i in range(frame_joint.size):
        j = frame_joint[i]
        X, p, w = oMi[j], frame_p_JF[i], frame_wrench_N[i]
        fx = X[0] * w[0] + X[1] * w[1] + X[2] * w[2]  # R^T f: row b of R^T = column b of R
        fy = X[3] * w[0] + X[4] * w[1] + X[5] * w[2]
        fz = X[6] * w[0] + X[7] * w[1] + X[8] * w[2]
        nx = X[0] * w[3] + X[1] * w[4] + X[2] * w[5]
        ny = X[3] * w[3] + X[4] * w[4] + X[5] * w[5]
        nz = X[6] * w[3] + X[7] * w[4] + X[8] * w[5]
        fext[j, 0] += fx
        fext[j, 1] += fy
        fext[j, 2] += fz
        fext[j, 3] += nx + p[1] * fz - p[2] * fy
        fext[j, 4] += ny + p[2] * fx - p[0] * fz
        fext[j, 5] += nz + p[0] * fy - p[1] * fx
    copy_into(tau_pin, tau)
    for i in range(free_lin.size):
        d = free_lin[i]
        # MuJoCo's armature resists the world-frame acceleration R (a_B + omega x v_B),
        # pin's resists a_B: remove the difference.
        _rotate(quat[free_quat[i]], tau[d], tau[d + 1], tau[d + 2], -1.0, tau_pin[d : d + 3])
        for k in range(3):
            tau_pin[d + k] -= free_arm[i] * omega_x_v[i, k]


@jit
def accelerations(ddq: np.ndarray, qacc: np.ndarray, quat: np.ndarray, free_quat: np.ndarray,
                  free_lin: np.ndarray, omega_x_v: np.ndarray) -> None:
    """pin's ddq (nv,) -> mbsim's qacc: a free joint's a_N = R (a_B + omega x v_B)."""
    copy_into(qacc, ddq)
    for i in range(free_lin.size):
        d = free_lin[i]
        _rotate(quat[free_quat[i]], ddq[d] + omega_x_v[i, 0], ddq[d + 1] + omega_x_v[i, 1],
                ddq[d + 2] + omega_x_v[i, 2], 1.0, qacc[d : d + 3])


@jit
def free_rows_to_world(x: np.ndarray, quat: np.ndarray, free_quat: np.ndarray,
                       free_lin: np.ndarray) -> None:
    """Rotate the free joints' linear rows of x (nv, m) into world axes, in place."""
    tmp = np.empty(3)
    for i in range(free_lin.size):
        d = free_lin[i]
        for c in range(x.shape[1]):
            _rotate(quat[free_quat[i]], x[d, c], x[d + 1, c], x[d + 2, c], 1.0, tmp)
            x[d, c], x[d + 1, c], x[d + 2, c] = tmp[0], tmp[1], tmp[2]


@jit
def mass_matrix_to_world(M: np.ndarray, quat: np.ndarray, free_quat: np.ndarray,
                         free_lin: np.ndarray) -> None:
    """pin's mass matrix (nv, nv), upper triangle filled -> mbsim's, in place:
    symmetric, with the free joints' translation rows and columns in world
    axes (T M T^T, T = R on those blocks). The same map takes pin's M^-1 to
    mbsim's, T being orthogonal."""
    nv = M.shape[0]
    for i in range(nv):
        for j in range(i + 1, nv):
            M[j, i] = M[i, j]
    free_rows_to_world(M, quat, free_quat, free_lin)
    tmp = np.empty(3)
    for i in range(free_lin.size):
        d = free_lin[i]
        for r in range(nv):
            _rotate(quat[free_quat[i]], M[r, d], M[r, d + 1], M[r, d + 2], 1.0, tmp)
            M[r, d], M[r, d + 1], M[r, d + 2] = tmp[0], tmp[1], tmp[2]


@jit
def system_com(moving: float, com: np.ndarray, vcom: np.ndarray, static: np.ndarray,
               r_C: np.ndarray, v_C: np.ndarray) -> None:
    """System CoM position ``r_C`` (3,) and velocity ``v_C`` (3,) from pin's
    ``centerOfMass``: the moving mass ``moving`` (kg, ``data.mass[0]``) at
    ``com`` (3,) with velocity ``vcom`` (3,), and the bodies welded to the
    world (which pin skips) ``static`` (4,) = [mass, mass times their CoM (3)].
    No mass at all: the origin and zero velocity, as
    ``mbsim.messages.CenterOfMassStateMsg`` defines it (pin's CoM of no moving
    mass is NaN, so it is not read then)."""
    total = moving + static[0]
    for k in range(3):
        if total == 0.0:
            r_C[k], v_C[k] = 0.0, 0.0
        elif moving == 0.0:
            r_C[k], v_C[k] = static[1 + k] / total, 0.0
        else:
            r_C[k] = (moving * com[k] + static[1 + k]) / total
            v_C[k] = moving * vcom[k] / total


# -- one scene evaluation in three calls around pin's two ----------------------------

@structref.register
class SceneBundleType(types.StructRef):
    """Numba type of :class:`SceneBundle`."""

    def preprocess_fields(self, fields: tuple) -> tuple:
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class SceneBundle(structref.StructRefProxy):
    """The arrays of a scene evaluation, passed as one object (numba unboxes
    each array argument of a call, ~0.08 us apiece; a structref once).

    Fields: ``pre`` = (galilean, shift (``mbsim.compiled.scene_kernels.shift_to_origin``'s
    8 arrays), then :func:`set_state`'s arguments after q, v); ``mid`` =
    (has_frames, :func:`frames`' arguments, ``publish`` (the arguments of
    ``publish_kinematics`` but t), ``loads`` (of ``assemble_loads``), then
    :func:`loads`' arguments after frame_wrench_N but tau); ``post`` = (qacc,
    quat, free_quat, free_lin, omega_x_v, v, ydot, then views of pin's ``data.ddq``
    (nv,), ``data.Minv`` and ``data.M`` (nv, nv)); ``program`` (as
    ``mbsim.compiled.interpreter.run_program``'s arguments with n); ``cons`` = the
    joint constraints (active, the rows and buffers of
    ``mbsim.compiled.scene_kernels.constraint_rows``, an (nv, nv) M^-1 work array, a (rows,
    nv) one, the force arguments of ``solve_constraints``); ``rk`` the
    integrator's :class:`~mbsim.compiled.scene_kernels.RkArrays`; ``state`` the
    scene's state vector (ny,), which ``shift`` views; ``com`` = (pin's
    ``data.com[0]``, ``data.vcom[0]`` (3,) views, the welded bodies' mass and
    moment (4,), r_C, v_C (3,) work, origin, origin_v (3,), total mass (1,),
    the CenterOfMassStateMsg slot (8,)). The arrays are borrowed
    (:mod:`mbsim.compiled.borrow`); ``keep_alive`` holds them.
    """


structref.define_boxing(SceneBundleType, SceneBundle)

_BUNDLE_FIELDS = ("pre", "mid", "post", "program", "cons", "rk", "state", "com")


@jit
def _new_scene_bundle(typ: types.TypeRef, pre: tuple, mid: tuple, post: tuple,
                      program: tuple, cons: tuple, rk: RkArrays, state: np.ndarray,
                      com: tuple) -> SceneBundle:
    b = structref.new(typ)
    b.pre, b.mid, b.post = borrowed(pre), borrowed(mid), borrowed(post)
    b.program, b.cons, b.rk = program, borrowed(cons), rk
    b.state, b.com = borrowed(state), borrowed(com)
    return b


def scene_bundle(*values: object) -> SceneBundle:
    """A :class:`SceneBundle` of the values of its fields, in their order."""
    # (The program and the RkArrays stay owned, as in the MuJoCo bundle.)
    typ = SceneBundleType(fields=[
        (name, typeof(v) if name in ("program", "rk") else borrowed_type(typeof(v)))
        for name, v in zip(_BUNDLE_FIELDS, values, strict=True)])
    bundle = _new_scene_bundle(typ, *values)
    bundle.keep_alive = values  # its arrays are borrowed (mbsim.compiled.borrow)
    return bundle


@jit
def before_kinematics(b: SceneBundle) -> None:
    """Shift to the co-moving origin (if galilean) and pin's q, v (:func:`set_state`)."""
    galilean, shift, q_pin, v_pin, sq, sq0, qi, quat, fq, fl, oxv = b.pre
    if galilean:
        shift_to_origin(*shift)
        set_state(shift.q_shifted, shift.v_shifted, q_pin, v_pin, sq, sq0, qi, quat, fq, fl,
                  oxv)
    else:
        set_state(shift.q, shift.v, q_pin, v_pin, sq, sq0, qi, quat, fq, fl, oxv)


@jit
def stage_state(b: SceneBundle, y: np.ndarray, t: float, h: float, i: int) -> float:
    """Runge-Kutta stage i of a step of size ``h`` from ``(t, y)``: its state
    into the scene's (``mbsim.compiled.scene_kernels.rk_stage_state``), then
    :func:`before_kinematics`; returns the stage's time."""
    ti = rk_stage_state(b.rk, y, i, t, h, b.state)
    before_kinematics(b)
    return ti


@jit
def step_end(b: SceneBundle, y: np.ndarray, h: float) -> None:
    """The end of the step (``mbsim.compiled.scene_kernels.rk_step_end``) into ``y`` (ny,)."""
    rk_step_end(b.rk, y, h)


@jit
def publish(b: SceneBundle, moving: float, t: float) -> None:
    """A tick's outputs but the mass matrix, after ``pin.centerOfMass`` (which
    leaves the poses and velocities forwardKinematics does, and the moving
    mass ``moving`` = ``data.mass[0]``, kg): the frames and their messages,
    then the system CoM into its CenterOfMassStateMsg slot."""
    _kinematics_out(b.mid, t)
    com, vcom, static, r_C, v_C, origin, origin_v, total, slot = b.com
    system_com(moving, com, vcom, static, r_C, v_C)
    write_com_slot(r_C, v_C, origin, origin_v, total, slot, t)


#: What :func:`between` does, flags: the frames and their messages (after
#: ``pin.forwardKinematics``), the dynamics-task program, the loads (before
#: ``pin.aba``).
KINEMATICS, PROGRAM, LOADS = 1, 2, 4
ALL = KINEMATICS | PROGRAM | LOADS


@jit_inline
def _kinematics_out(mid: tuple, t: float) -> None:
    """The frames (from pin's oMi and v) and their messages, and the joints'."""
    has_frames, fr, pub, _, _ = mid
    if has_frames:
        frames(fr[0], fr[1], fr[2], fr[3], fr[4], fr[5], fr[6], fr[7], fr[8])
    publish_kinematics_of(pub, t)


@jit
def between(b: SceneBundle, t: float, what: int) -> None:
    """Between pin's calls, as the flags ``what`` say: the frames and their
    messages (KINEMATICS), the dynamics-task program (PROGRAM), the loads and
    pin's tau and fext (LOADS, :func:`loads`)."""
    if what & KINEMATICS:
        _kinematics_out(b.mid, t)
    if what & PROGRAM:
        p = b.program
        run_program(p[0], p[1], p[2], p[3], p[4], p[5], 0, p[6], t)
    if what & LOADS:
        _, _, _, L, ld = b.mid
        assemble_loads(*L)
        loads(L.frame_wrench, ld[0], ld[1], ld[2], ld[3], L.tau, ld[4], ld[5], ld[6], ld[7],
              ld[8], ld[9])


# -- the tick loop's compiled parts (PinocchioBackend's _CompiledScene.run_ticks) --------

@jit
def next_interval(b: SceneBundle, y: np.ndarray, ticks: np.ndarray, periods: np.ndarray,
                  scene_ns: int, max_step: float) -> tuple:
    """The next tick ``t_ns`` (integer ns) of the tasks (``ticks``, ``periods``
    (k,), s); when it is after the scene's time ``scene_ns``, the number ``n``
    of equal fixed steps to it of at most ``max_step`` (s; <= 0: one), their
    size ``h`` (s), and ``y`` (ny,) = the scene's state; else n = 0.
    Returns ``(t_ns, n, h)``."""
    t_ns = next_tick_ns(ticks, periods)
    if t_ns == scene_ns:
        return t_ns, 0, 0.0
    interval = t_ns / 1000000000 - scene_ns / 1000000000
    n = fixed_substeps(interval, max_step)
    copy_into(y, b.state)
    return t_ns, n, interval / n


@jit
def accept(b: SceneBundle, y: np.ndarray) -> None:
    """The end of an interval: the scene's state = ``y`` (ny,), pin's q, v from it."""
    copy_into(b.state, y)
    before_kinematics(b)


@jit
def tick_outputs(b: SceneBundle, M: np.ndarray, M_slot: np.ndarray, moving: float,
                 t: float) -> None:
    """A tick's outputs after ``pin.crba`` and ``pin.centerOfMass``: :func:`publish`,
    the mass matrix ``M`` (nv, nv) from pin's (``data.M``, which ``post`` views)
    in mbsim's axes with its message slot ``M_slot`` stamped, then the
    dynamics-task program at the accepted state."""
    publish(b, moving, t)
    _, quat, fq, fl, _, _, _, _, _, M_pin = b.post
    nv = M.shape[0]
    for i in range(nv):
        for j in range(nv):
            M[i, j] = M_pin[i, j]
    mass_matrix_to_world(M, quat, fq, fl)
    M_slot[0] = t
    between(b, t, PROGRAM)


@jit
def run_tasks(tasks: tuple, firsts: np.ndarray, stops: np.ndarray, ticks: np.ndarray,
              periods: np.ndarray, t_ns: int, t: float) -> None:
    """``mbsim.compiled.interpreter.run_due_tasks``, called from Python."""
    run_due_tasks(tasks, firsts, stops, ticks, periods, t_ns, t)


@jit
def after_dynamics(b: SceneBundle, t: float, out: np.ndarray) -> tuple:
    """After ``pin.aba`` (its ddq in pin's ``data.ddq``, which ``post`` views):
    qacc in mbsim's layout (:func:`accelerations`), then the active
    joint-constraint rows: ``(n, checksum)``. With n = 0 the evaluation is
    finished (:func:`finish`, ydot also into ``out`` (nt,)) and checksum is its
    non-finite checksum; with n > 0 the rows need ``pin.computeMinverse`` and
    :func:`finish`."""
    qacc, quat, fq, fl, oxv, v, ydot, ddq, _, _ = b.post
    accelerations(ddq, qacc, quat, fq, fl, oxv)
    active, rows, bufs, _, _, tail = b.cons
    n = 0
    if active:
        n = constraint_rows(rows.lock_v, rows.presc_v, rows.presc_starts, rows.lim_v,
                            rows.contact, tail.arena, bufs.dofs, bufs.target, bufs.sign,
                            bufs.unit)
    if n:
        return n, 0.0
    return 0, finish(b, 0, t, out)  # (M^-1 is not read without rows)


@jit
def finish(b: SceneBundle, n: int, t: float, out: np.ndarray) -> float:
    """The constraint forces on the ``n`` rows (when n > 0, after
    ``pin.computeMinverse``: pin's M^-1 (nv, nv), upper triangle, in
    ``data.Minv``, which ``post`` views), as ``JointConstraints.apply``; ydot =
    [v, qacc], also into ``out`` (nt,: a Runge-Kutta stage's row, or ydot
    itself); returns the non-finite checksum."""
    qacc, quat, fq, fl, oxv, v, ydot, _, minv_pin, _ = b.post
    active, rows, bufs, minv, minv_rows, tail = b.cons
    if active:
        if n:
            nv = minv.shape[0]
            for i in range(nv):
                for j in range(nv):
                    minv[i, j] = minv_pin[i, j]
            mass_matrix_to_world(minv, quat, fq, fl)
            unit = bufs.unit
            for r in range(n):  # rows of unit @ M^-1 (unit rows: exact)
                for j in range(nv):
                    s = 0.0
                    for k in range(nv):
                        s += unit[r, k] * minv[k, j]
                    minv_rows[r, j] = s
        # (n = 0 zeroes the constraint forces; minv_rows is not read then.)
        solve_constraints(minv_rows, bufs.unit, n, bufs.dofs, bufs.target, bufs.sign, qacc,
                          tail.force, tail.arena, tail.joint_v, tail.force_starts,
                          tail.force_times, t)
    checksum = finish_scene_derivative(v, qacc, ydot)
    copy_into(out, ydot)
    return checksum
