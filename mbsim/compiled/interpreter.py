"""Compiled updates of the library's models, and the interpreter that runs them.

A model that can describe its ``update`` as arithmetic on message slots returns
a :class:`mbsim.compiled.CompiledUpdate` (an opcode below, integer arena
offsets, float parameters); :class:`mbsim.compiled.ModelSequence` strings the
updates of consecutive such models into one program that :func:`run_program`
executes in one compiled call, instead of one Python call (and ~10 numpy calls)
per model. These kernels are the models' only implementation: a library
model's Python ``update`` runs its own kernel alone
(:class:`mbsim.compiled.planner.OwnUpdate`), and the profiles' Python
evaluation calls :func:`trapezoid_value` / :func:`cubic_value`.

Under ``NUMBA_DISABLE_JIT=1`` every kernel runs as Python (for a debugger);
storage outside the arena is then viewed through ctypes instead of a pointer
intrinsic (:func:`_floats_at`).

Layout of one model's data, by opcode (``I``: its int64 offsets into the
arena, ``F``: its float64 parameters; a message field is addressed by the
arena offset of its first element, a message's write time by its slot start):

* ``OP_NOTHING``: no data; nothing to do (a dynamic object's tick).
* ``OP_SET_COPY``: ``I = [n_set, (dst, size, f0) * n_set, n_copy, (src, dst,
  size) * n_copy, n_stamp, time slot * n_stamp]``: ``arena[dst:dst+size] =
  F[f0:f0+size]``, then the copies, then every listed message stamped.
* ``OP_POINT_MASS_GRAVITY``: ``I = [n, r * n, m * n, force * n, time * n,
  gradient, (sigma * n, inertia * n, torque * n, torque time * n) if gradient]``,
  ``F = [mu]`` (:func:`mbsim.compiled.scene_kernels.point_mass_forces`, and
  with ``gradient`` 1 :func:`mbsim.compiled.scene_kernels.gradient_torques`).
* ``OP_ZONAL_GRAVITY``: ``I`` as ``OP_POINT_MASS_GRAVITY``, ``F = [mu, R, J2,
  J3, J4, pole (3)]`` (:func:`mbsim.compiled.scene_kernels.zonal_forces`).
* ``OP_ATTITUDE_ERROR``: ``I`` = sigma_BN, omega_BN_B, sigma_R0N, omega_RN_N,
  domega_RN_N, sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B, guid time;
  ``F = sigma_R0R`` (3).
* ``OP_MRP_FEEDBACK``: ``I`` = sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B,
  inertia (9, row-major; -1: ``F[8:17]``), n_rw, Gs_B (3 x n_rw, row-major),
  Js, wheel speeds, availability (-1: none), torque out, its time,
  integral-feedback out, its time, last-update-time slot, int_sigma's
  address (3 float64: the model's, or the dynamic object's state),
  its rate's address, continuous (1: the rate is written, 0: int_sigma is
  advanced by the time since the last update); ``F = [K, P, Ki, law type,
  known torque (3), integral limit, I_sc_B (9, if given)]``.
* ``OP_RW_MOTOR_TORQUE``: ``I = [n, L_r, u (n), u time, (input, time) * n]``,
  ``F = [torque_map (n x 3, row-major), u_max (n)]``.
* ``OP_TRAPEZOID``: ``I = [derivative, out, time]``, ``F = [initial, final,
  sign, a_max, t_start, t_end, t1, t2, d_accel, v_peak]``
  (:func:`trapezoid_value`).
* ``OP_REACTION_WHEEL``: ``I = [command, speed, torque, its time, jitter (0 | 1),
  (force, its time, torque, its time) if jitter]``, ``F = [u_max, Omega_max,
  c_coulomb, c_viscous, omega_0, U_s, U_d, d_W (3)]``
  (:class:`mbsim.effects.reaction_wheel.ReactionWheel`).
* ``OP_OU_PROCESS``: ``I = [x address, rate address, diffusion address, value,
  its time]`` (1 float64 each: the state's, or the dynamic object's vectors),
  ``F = [tau, sigma sqrt(2 / tau), mean]``
  (:class:`mbsim.effects.stochastic.OrnsteinUhlenbeckProcess`).
* ``OP_DIPOLE_FIELD``: ``I = [n, r * n, B * n, time * n]``, ``F`` as
  :func:`mbsim.compiled.scene_kernels.dipole_field`.
* ``OP_TORQUE_RODS``: ``I = [n, commands, B_N, sigma_BN, torque, its time]``,
  ``F = [axes (3 x n, row-major), m_max (n)]``
  (:class:`mbsim.effects.magnetorquer.MagnetorquerRods`).
* ``OP_CUBIC``: ``I = [derivative, out, time]``, ``F = [initial, final,
  t_start, duration]`` (:func:`cubic_value`).
* ``OP_JOINT_MOTION``: ``I = [profile opcode (OP_TRAPEZOID or OP_CUBIC), out,
  time, piece]``, ``F`` that profile's: its position, rate and acceleration
  into ``arena[out:out+3]`` (a PrescribedJointMotionMsg), on the piece that
  contains ``arena[piece]`` (s; NaN: the update time).
* ``OP_JOINT_PID``: ``I = [desired, desired_dot, measured, measured_dot, u,
  time, integral address, rate address, previous address]``; continuous
  (previous address 0): the integral and its rate are the dynamic object's
  state; discrete: the integral is the model's, advanced by the trapezoidal
  rule from the 2 float64 ``[t_prev (NaN: none), e_prev]`` at the previous
  address; ``F = [K_p, K_d, K_i, max_output (inf: none)]``.
* ``OP_RECORD``: ``I = [slot, size, address, capacity, count, max_samples]``:
  the message slot (size floats) copied into row ``arena[count]`` of the
  recorder's (capacity, size) float64 storage at ``address``, its time
  replaced by t, unless the count reached capacity or max_samples (>= 0).
"""

from __future__ import annotations

import ctypes
import math

import numba
import numpy as np
from numba import carray, types
from numba.extending import intrinsic

from mbsim.compiled.jit import jit, jit_inline
from mbsim.compiled.scene_kernels import (
    add_mrp3,
    dipole_field,
    gradient_torques,
    point_mass_forces,
    rotate_N_to_B3,
    tick_ns,
    zonal_forces,
)

__all__ = ["OP_NOTHING", "OP_SET_COPY", "OP_POINT_MASS_GRAVITY", "OP_ATTITUDE_ERROR",
           "OP_MRP_FEEDBACK", "OP_RW_MOTOR_TORQUE", "OP_RECORD", "OP_TRAPEZOID", "OP_CUBIC",
           "OP_JOINT_PID", "OP_ZONAL_GRAVITY", "OP_REACTION_WHEEL", "OP_OU_PROCESS",
           "OP_DIPOLE_FIELD", "OP_TORQUE_RODS", "OP_JOINT_MOTION", "run_program",
           "run_due_tasks", "trapezoid_value", "cubic_value", "profile_value", "profile_values"]

OP_NOTHING = 0  # a model whose update does nothing (a dynamic object: it propagates instead)
OP_SET_COPY = 1
OP_POINT_MASS_GRAVITY = 2
OP_ATTITUDE_ERROR = 3
OP_MRP_FEEDBACK = 4
OP_RW_MOTOR_TORQUE = 5
OP_RECORD = 6
OP_TRAPEZOID = 7
OP_CUBIC = 8
OP_JOINT_PID = 9
OP_ZONAL_GRAVITY = 10
OP_REACTION_WHEEL = 11
OP_OU_PROCESS = 12
OP_DIPOLE_FIELD = 13
OP_TORQUE_RODS = 14
OP_JOINT_MOTION = 15

@jit
def _set_copy(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    k = 1
    for _ in range(I[0]):
        dst, size, f0 = I[k], I[k + 1], I[k + 2]
        for j in range(size):
            arena[dst + j] = F[f0 + j]
        k += 3
    n_copy = I[k]
    k += 1
    for _ in range(n_copy):
        src, dst, size = I[k], I[k + 1], I[k + 2]
        for j in range(size):
            arena[dst + j] = arena[src + j]
        k += 3
    n_stamp = I[k]
    for j in range(n_stamp):
        arena[I[k + 1 + j]] = t


@jit
def _gravity_gradient(I: np.ndarray, mu: float, arena: np.ndarray, t: float) -> None:
    """The gravity-gradient part of the gravity opcodes' layout, if present."""
    n = I[0]
    if I[1 + 4 * n] == 0:
        return
    k = 2 + 4 * n
    gradient_torques(mu, arena, I[1 : 1 + n], I[k : k + n], I[k + n : k + 2 * n],
                     I[k + 2 * n : k + 3 * n], I[k + 3 * n : k + 4 * n], t)


@jit
def _point_mass_gravity(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    n = I[0]
    point_mass_forces(F[0], arena, I[1 : 1 + n], I[1 + n : 1 + 2 * n],
                      I[1 + 2 * n : 1 + 3 * n], I[1 + 3 * n : 1 + 4 * n], t)
    _gravity_gradient(I, F[0], arena, t)


@jit
def _zonal_gravity(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    n = I[0]
    zonal_forces(F, arena, I[1 : 1 + n], I[1 + n : 1 + 2 * n], I[1 + 2 * n : 1 + 3 * n],
                 I[1 + 3 * n : 1 + 4 * n], t)
    _gravity_gradient(I, F[0], arena, t)


@jit
def _attitude_error(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    sBN, wBN, sR0N, wRN, dwRN = I[0], I[1], I[2], I[3], I[4]
    sBR, wBR, wRN_B, dwRN_B, time = I[5], I[6], I[7], I[8], I[9]
    r1, r2, r3 = arena[sR0N], arena[sR0N + 1], arena[sR0N + 2]
    if F[0] != 0.0 or F[1] != 0.0 or F[2] != 0.0:
        r1, r2, r3 = add_mrp3(r1, r2, r3, -F[0], -F[1], -F[2])
    s1, s2, s3 = arena[sBN], arena[sBN + 1], arena[sBN + 2]
    x, y, z = add_mrp3(-r1, -r2, -r3, s1, s2, s3)  # sub_mrp(sigma_BN, sigma_RN)
    arena[sBR], arena[sBR + 1], arena[sBR + 2] = x, y, z
    moving = False
    for j in range(3):
        if arena[wRN + j] != 0.0 or arena[dwRN + j] != 0.0:
            moving = True
    if moving:
        q2 = s1 * s1 + s2 * s2 + s3 * s3
        k = 1.0 / (1.0 + q2) ** 2
        a, b = 8.0 * k, 4.0 * (1.0 - q2) * k
        # [BN] rows (mbsim.attitude.mrp_to_dcm), applied to both reference rates.
        rows = ((1.0 + a * (s1 * s1 - q2), a * s1 * s2 + b * s3, a * s1 * s3 - b * s2),
                (a * s1 * s2 - b * s3, 1.0 + a * (s2 * s2 - q2), a * s2 * s3 + b * s1),
                (a * s1 * s3 + b * s2, a * s2 * s3 - b * s1, 1.0 + a * (s3 * s3 - q2)))
        for i in range(3):
            c0, c1, c2 = rows[i]
            arena[wRN_B + i] = c0 * arena[wRN] + c1 * arena[wRN + 1] + c2 * arena[wRN + 2]
            arena[dwRN_B + i] = c0 * arena[dwRN] + c1 * arena[dwRN + 1] + c2 * arena[dwRN + 2]
    else:
        for i in range(3):
            arena[wRN_B + i] = 0.0
            arena[dwRN_B + i] = 0.0
    for i in range(3):
        arena[wBR + i] = arena[wBN + i] - arena[wRN_B + i]
    arena[time] = t


@jit
def _clamp(v: float, limit: float) -> float:
    """``v`` clipped to [-limit, limit] (limit >= 0, inf: none); NaN passes, as
    np.clip leaves it, so that the non-finite guard sees it."""
    if v > limit:
        return limit
    if v < -limit:
        return -limit
    return v


@jit
def _mrp_feedback(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    sBR, wBR, wRN, dwRN, inertia, n_rw = I[0], I[1], I[2], I[3], I[4], I[5]
    Gs, Js, speeds, avail = I[6], I[7], I[8], I[9]
    out, out_t, fb, fb_t, t_prior = I[10], I[11], I[12], I[13], I[14]
    continuous = I[17] != 0
    K, P, Ki, law, limit = F[0], F[1], F[2], F[3], F[7]
    J = F[8:17] if inertia < 0 else arena[inertia : inertia + 9]
    x = _floats_at(I[15], 3)  # int_sigma, unclamped (N m s)
    w0, w1, w2 = (
        arena[wBR] + arena[wRN],
        arena[wBR + 1] + arena[wRN + 1],
        arena[wBR + 2] + arena[wRN + 2],
    )
    # The time since the previous update; the first update adds nothing.
    dt = 0.0 if np.isnan(arena[t_prior]) else t - arena[t_prior]
    arena[t_prior] = t
    if Ki > 0.0:
        if continuous:
            # Its rate K sigma_BR, frozen per axis at the limit while pushing outward.
            dx = _floats_at(I[16], 3)
            for i in range(3):
                rate = K * arena[sBR + i]
                if abs(x[i]) >= limit and rate * x[i] > 0.0:
                    rate = 0.0
                dx[i] = rate
        else:
            # Basilisk's rectangle rule, clamped in place.
            for i in range(3):
                x[i] = _clamp(x[i] + (K * dt) * arena[sBR + i], limit)
        b0, b1, b2 = arena[wBR], arena[wBR + 1], arena[wBR + 2]
        Ki_z0 = Ki * (_clamp(x[0], limit) + (J[0] * b0 + J[1] * b1 + J[2] * b2))
        Ki_z1 = Ki * (_clamp(x[1], limit) + (J[3] * b0 + J[4] * b1 + J[5] * b2))
        Ki_z2 = Ki * (_clamp(x[2], limit) + (J[6] * b0 + J[7] * b1 + J[8] * b2))
    else:
        if continuous:  # no integral term: the state stays where it is
            dx = _floats_at(I[16], 3)
            dx[0], dx[1], dx[2] = 0.0, 0.0, 0.0
        Ki_z0 = Ki_z1 = Ki_z2 = Ki * 0.0  # z = 0 (Ki * 0 keeps the sign of Ki, as before)
    L0 = K * arena[sBR] + P * arena[wBR] + P * Ki_z0
    L1 = K * arena[sBR + 1] + P * arena[wBR + 1] + P * Ki_z1
    L2 = K * arena[sBR + 2] + P * arena[wBR + 2] + P * Ki_z2
    h0 = J[0] * w0 + J[1] * w1 + J[2] * w2  # the bus's momentum, then the wheels'
    h1 = J[3] * w0 + J[4] * w1 + J[5] * w2
    h2 = J[6] * w0 + J[7] * w1 + J[8] * w2
    g0, g1, g2 = 0.0, 0.0, 0.0
    for r in range(n_rw):
        a0, a1, a2 = arena[Gs + r], arena[Gs + n_rw + r], arena[Gs + 2 * n_rw + r]
        h_s = arena[Js + r] * ((w0 * a0 + w1 * a1 + w2 * a2) + arena[speeds + r])
        if avail >= 0 and arena[avail + r] != 0.0:
            h_s = 0.0
        g0 += a0 * h_s
        g1 += a1 * h_s
        g2 += a2 * h_s
    if n_rw:
        h0, h1, h2 = h0 + g0, h1 + g1, h2 + g2
    r0, r1, r2 = arena[wRN], arena[wRN + 1], arena[wRN + 2]
    if law == 0.0:
        u0, u1, u2 = r0 + Ki_z0, r1 + Ki_z1, r2 + Ki_z2
    else:
        u0, u1, u2 = w0, w1, w2
    L0 -= u1 * h2 - u2 * h1
    L1 -= u2 * h0 - u0 * h2
    L2 -= u0 * h1 - u1 * h0
    c0 = (w1 * r2 - w2 * r1) - arena[dwRN]
    c1 = (w2 * r0 - w0 * r2) - arena[dwRN + 1]
    c2 = (w0 * r1 - w1 * r0) - arena[dwRN + 2]
    L0 = (L0 + (J[0] * c0 + J[1] * c1 + J[2] * c2)) + F[4]
    L1 = (L1 + (J[3] * c0 + J[4] * c1 + J[5] * c2)) + F[5]
    L2 = (L2 + (J[6] * c0 + J[7] * c1 + J[8] * c2)) + F[6]
    arena[out], arena[out + 1], arena[out + 2] = -L0, -L1, -L2
    arena[fb], arena[fb + 1], arena[fb + 2] = Ki_z0 * -P, Ki_z1 * -P, Ki_z2 * -P
    arena[out_t] = t
    arena[fb_t] = t


@jit
def _rw_motor_torque(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    n, Lr, u = I[0], I[1], I[2]
    for r in range(n):
        v = F[3 * r] * arena[Lr] + F[3 * r + 1] * arena[Lr + 1] + F[3 * r + 2] * arena[Lr + 2]
        v = _clamp(v, F[3 * n + r])
        arena[u + r] = v
        arena[I[4 + 2 * r]] = v
        arena[I[5 + 2 * r]] = t
    arena[I[3]] = t


@jit
def _reaction_wheel(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    u_max, omega_max, c_c, c_v, omega_0 = F[0], F[1], F[2], F[3], F[4]
    w = arena[I[1]]
    u = _clamp(arena[I[0]], u_max)
    if abs(w) >= omega_max and u * w > 0.0:
        u = 0.0  # the motor cannot drive the wheel past its speed limit
    if abs(w) < omega_0:
        friction = (c_c / omega_0 + c_v) * w
    else:
        # sign(w) written so that a NaN speed stays NaN for the non-finite guard
        friction = c_c * (1.0 if w > 0.0 else (-1.0 if w < 0.0 else w)) + c_v * w
    arena[I[2]] = u - friction
    arena[I[3]] = t
    if I[4] != 0:
        fs, fd = F[5] * w * w, F[6] * w * w
        force, torque = I[5], I[7]
        for j in range(3):
            arena[force + j] = fs * F[7 + j]
            arena[torque + j] = fd * F[7 + j]
        arena[I[6]] = t
        arena[I[8]] = t


if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]  # set at import from the environment
    # NUMBA_DISABLE_JIT=1 runs the kernels as Python (to debug them step by
    # step), where an intrinsic cannot run: the same view through ctypes.
    def _floats_at(address: int, n: int) -> np.ndarray:
        """The n float64 at ``address`` (storage outside the arena), as a (n,) view."""
        return np.ctypeslib.as_array((ctypes.c_double * int(n)).from_address(int(address)))
else:
    @intrinsic
    def _float_pointer(typingctx, address):  # noqa: ANN001 (numba intrinsic signature)
        """int64 address -> float64*."""
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))
        return types.CPointer(types.float64)(types.int64), codegen

    @jit_inline
    def _floats_at(address: int, n: int) -> np.ndarray:
        """The n float64 at ``address`` (storage outside the arena), as a (n,) view."""
        # mypy sees the intrinsic's (typingctx, address): the compiler supplies typingctx
        return carray(_float_pointer(address), (n,))  # type: ignore[call-arg]


@jit
def _ou_process(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    x = _floats_at(I[0], 1)[0]
    _floats_at(I[1], 1)[0] = -x / F[0]
    _floats_at(I[2], 1)[0] = F[1]
    arena[I[3]] = F[2] + x
    arena[I[4]] = t


@jit
def _dipole_field(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    n = I[0]
    for i in range(n):
        r, b = I[1 + i], I[1 + n + i]
        arena[b], arena[b + 1], arena[b + 2] = dipole_field(F, t, arena[r], arena[r + 1],
                                                            arena[r + 2])
        arena[I[1 + 2 * n + i]] = t


@jit
def _torque_rods(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    n, cmd, field, sigma, out = I[0], I[1], I[2], I[3], I[4]
    m0, m1, m2 = 0.0, 0.0, 0.0
    for k in range(n):
        m = _clamp(arena[cmd + k], F[3 * n + k])
        m0 += F[k] * m
        m1 += F[n + k] * m
        m2 += F[2 * n + k] * m
    b0, b1, b2 = rotate_N_to_B3(arena[sigma], arena[sigma + 1], arena[sigma + 2], arena[field],
                                arena[field + 1], arena[field + 2])
    arena[out] = m1 * b2 - m2 * b1  # m_B x B_B
    arena[out + 1] = m2 * b0 - m0 * b2
    arena[out + 2] = m0 * b1 - m1 * b0
    arena[I[5]] = t


@jit
def _record(I: np.ndarray, arena: np.ndarray, t: float) -> None:
    slot, size, capacity, count, limit = I[0], I[1], I[3], I[4], I[5]
    n = int(arena[count])
    if n >= capacity or (limit >= 0 and n >= limit):
        return
    rows = _floats_at(I[2], capacity * size)  # (capacity, size), row-major
    for j in range(size):
        rows[n * size + j] = arena[slot + j]
    rows[n * size] = t
    arena[count] = n + 1


@jit
def trapezoid_value(F: np.ndarray, derivative: int, t: float, t_piece: float) -> float:
    """A trapezoidal profile's position (0), rate (1) or acceleration (2) at ``t``
    (s) on the piece (rest before, acceleration, coast, deceleration, rest after)
    that contains ``t_piece`` (s; ``t`` itself, except within a segment between
    switch times, ``mbsim.model.Model`` item 7); ``F`` as ``OP_TRAPEZOID`` lays
    it out (``mbsim.fsw.profiles.TrapezoidalProfile``)."""
    initial, final, s, a, t_start, t_end, t1, t2, d_accel, v_peak = (
        F[0], F[1], F[2], F[3], F[4], F[5], F[6], F[7], F[8], F[9])
    if t_piece < t_start or t_piece >= t_end:
        if derivative:
            return 0.0
        return initial if t_piece < t_start else final
    if t_piece < t1:
        tau = t - t_start
        if derivative == 0:
            return initial + s * 0.5 * a * tau * tau
        return s * a * tau if derivative == 1 else s * a
    if t_piece < t2:
        if derivative == 0:
            return initial + s * (d_accel + v_peak * (t - t1))
        return s * v_peak if derivative == 1 else 0.0
    # Written from the end, so that the profile lands on final at t_end without rounding.
    rem = t_end - t
    if derivative == 0:
        return final - s * 0.5 * a * rem * rem
    return s * a * rem if derivative == 1 else -s * a


@jit
def cubic_value(F: np.ndarray, derivative: int, t: float, t_piece: float) -> float:
    """A cubic profile's position (0), rate (1) or acceleration (2) at ``t`` (s)
    on the piece (rest before, the cubic, rest after) that contains ``t_piece``
    (s, as in :func:`trapezoid_value`); ``F`` as ``OP_CUBIC`` lays it out
    (``mbsim.fsw.profiles.CubicProfile``)."""
    initial, final, t_start, T = F[0], F[1], F[2], F[3]
    if t_piece < t_start or t_piece >= t_start + T:
        if derivative:
            return 0.0
        return initial if t_piece < t_start else final
    d = final - initial
    s = (t - t_start) / T
    if derivative == 0:
        return initial + d * s * s * (3.0 - 2.0 * s)
    if derivative == 1:
        return 6.0 * d * s * (1.0 - s) / T
    return 6.0 * d * (1.0 - 2.0 * s) / (T * T)


@jit
def profile_value(op: int, F: np.ndarray, derivative: int, t: float, t_piece: float) -> float:
    """The profile of opcode ``op`` (``OP_TRAPEZOID``, ``OP_CUBIC``) at ``t`` (s),
    on its piece that contains ``t_piece`` (s)."""
    if op == OP_TRAPEZOID:
        return trapezoid_value(F, derivative, t, t_piece)
    return cubic_value(F, derivative, t, t_piece)


@jit
def profile_values(op: int, F: np.ndarray, derivative: int, times: np.ndarray,
                   out: np.ndarray) -> None:
    """``out[i]`` = :func:`profile_value` at ``times[i]`` (s), element by element."""
    for i in range(times.size):
        out[i] = profile_value(op, F, derivative, times[i], times[i])


@jit
def _joint_pid(I: np.ndarray, F: np.ndarray, arena: np.ndarray, t: float) -> None:
    e = arena[I[0]] - arena[I[2]]
    e_dot = arena[I[1]] - arena[I[3]]
    integral = _floats_at(I[6], 1)
    if I[8] == 0:  # continuous: the integrator integrates the rate e
        _floats_at(I[7], 1)[0] = e
    else:  # discrete: the trapezoidal rule over the time since the previous update
        prev = _floats_at(I[8], 2)
        if not np.isnan(prev[0]):
            integral[0] += 0.5 * (e + prev[1]) * (t - prev[0])
        prev[0], prev[1] = t, e
    arena[I[4]] = _clamp(F[0] * e + F[1] * e_dot + F[2] * integral[0], F[3])
    arena[I[5]] = t


@jit
def run_program(ops: np.ndarray, i_start: np.ndarray, ints: np.ndarray, f_start: np.ndarray,
                floats: np.ndarray, arena: np.ndarray, first: int, stop: int, t: float) -> None:
    """Run compiled updates k = first..stop-1 in order at time ``t`` (s).

    ``ops`` (n,) opcodes; model k's offsets are ``ints[i_start[k]:i_start[k+1]]``
    and its parameters ``floats[f_start[k]:f_start[k+1]]`` (``i_start``,
    ``f_start``: (n+1,)); ``arena`` is the arena block holding every message.
    """
    for k in range(first, stop):
        I = ints[i_start[k] : i_start[k + 1]]
        F = floats[f_start[k] : f_start[k + 1]]
        op = ops[k]
        if op == OP_SET_COPY:
            _set_copy(I, F, arena, t)
        elif op == OP_POINT_MASS_GRAVITY:
            _point_mass_gravity(I, F, arena, t)
        elif op == OP_ATTITUDE_ERROR:
            _attitude_error(I, F, arena, t)
        elif op == OP_MRP_FEEDBACK:
            _mrp_feedback(I, F, arena, t)
        elif op == OP_RW_MOTOR_TORQUE:
            _rw_motor_torque(I, F, arena, t)
        elif op == OP_RECORD:
            _record(I, arena, t)
        elif op == OP_TRAPEZOID:
            arena[I[1]] = trapezoid_value(F, I[0], t, t)
            arena[I[2]] = t
        elif op == OP_CUBIC:
            arena[I[1]] = cubic_value(F, I[0], t, t)
            arena[I[2]] = t
        elif op == OP_JOINT_PID:
            _joint_pid(I, F, arena, t)
        elif op == OP_ZONAL_GRAVITY:
            _zonal_gravity(I, F, arena, t)
        elif op == OP_REACTION_WHEEL:
            _reaction_wheel(I, F, arena, t)
        elif op == OP_OU_PROCESS:
            _ou_process(I, F, arena, t)
        elif op == OP_DIPOLE_FIELD:
            _dipole_field(I, F, arena, t)
        elif op == OP_TORQUE_RODS:
            _torque_rods(I, F, arena, t)
        elif op == OP_JOINT_MOTION:
            t_piece = arena[I[3]]
            if math.isnan(t_piece):
                t_piece = t
            for d in range(3):
                arena[I[1] + d] = profile_value(I[0], F, d, t, t_piece)
            arena[I[2]] = t
        elif op != OP_NOTHING:
            raise ValueError("mbsim: unknown model kernel opcode (stale compiled code?)")


@jit_inline
def run_due_tasks(tasks: tuple, firsts: np.ndarray, stops: np.ndarray, ticks: np.ndarray,
                  periods: np.ndarray, t_ns: int, t: float) -> None:
    """Each task k with a tick at ``t_ns`` (``t`` s), in order: its part
    ``firsts[k]:stops[k]`` of the tasks' combined program ``tasks`` (the
    arguments of ``run_program`` before them), then ``ticks[k] += 1``."""
    for k in range(ticks.size):
        if tick_ns(ticks[k], periods[k]) == t_ns:
            run_program(tasks[0], tasks[1], tasks[2], tasks[3], tasks[4], tasks[5],
                        firsts[k], stops[k], t)
            ticks[k] += 1
