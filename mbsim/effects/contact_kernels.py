"""Compiled kernels of :class:`~mbsim.effects.contact.CompliantContact`: the
private model's poses from the frame messages, and the contacts' wrenches.

Between the two, Python calls MuJoCo's ``mj_kinematics`` and ``mj_collision``
on the private collision model (:mod:`mbsim.effects.contact_geometry`). The
3-vectors are tuples of floats: nothing is allocated per contact.
"""

from __future__ import annotations

import numpy as np

from mbsim.compiled.jit import jit
from mbsim.compiled.scene_kernels import _mrp_to_quat
from mbsim.effects.contact_law import contact_force, friction_step, stable_step

__all__ = ["pose_bodies", "contact_wrenches"]

Vec = tuple[float, float, float]


@jit
def pose_bodies(arena: np.ndarray, state_starts: np.ndarray, mass_starts: np.ndarray,
                state: np.ndarray, mass: np.ndarray, qpos: np.ndarray) -> None:
    """The bodies' frame states and mass properties from their messages, and
    the free bodies' ``qpos`` (nb * 7,) of the private model from them.

    Args:
        arena: The array the message slots are addressed in (KernelSlots).
        state_starts, mass_starts: (nb,) offsets of each body's FrameStateMsg
            and MassPropertiesMsg fields (all of them, in declaration order).
        state: (nb, 12) out: r_BN_N m, v_BN_N m/s, sigma_BN, omega_BN_B rad/s.
        mass: (nb, 13) out: mass kg, c_B (3) m, I_B (9) kg m^2.
        qpos: (nb * 7,) out: r_BN_N and MuJoCo's quaternion of B relative to N.
    """
    for b in range(state.shape[0]):
        state[b] = arena[state_starts[b]:state_starts[b] + 12]
        mass[b] = arena[mass_starts[b]:mass_starts[b] + 13]
        j = 7 * b
        qpos[j:j + 3] = state[b, 0:3]
        w, x, y, z = _mrp_to_quat(state[b, 6], state[b, 7], state[b, 8])
        qpos[j + 3], qpos[j + 4], qpos[j + 5], qpos[j + 6] = w, x, y, z


@jit
def _vec(a: np.ndarray) -> Vec:
    return a[0], a[1], a[2]


@jit
def _cross(a: Vec, b: Vec) -> Vec:
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


@jit
def _times(R: np.ndarray, v: Vec) -> Vec:
    """R v for a 3 x 3 matrix R."""
    return (R[0, 0] * v[0] + R[0, 1] * v[1] + R[0, 2] * v[2],
            R[1, 0] * v[0] + R[1, 1] * v[1] + R[1, 2] * v[2],
            R[2, 0] * v[0] + R[2, 1] * v[1] + R[2, 2] * v[2])


@jit
def _transpose_times(R: np.ndarray, v: Vec) -> Vec:
    """R^T v for a 3 x 3 matrix R."""
    return (R[0, 0] * v[0] + R[1, 0] * v[1] + R[2, 0] * v[2],
            R[0, 1] * v[0] + R[1, 1] * v[1] + R[2, 1] * v[2],
            R[0, 2] * v[0] + R[1, 2] * v[1] + R[2, 2] * v[2])


@jit
def _arm(b: int, p: Vec, state: np.ndarray) -> Vec:
    """p - r_BN_N of body b (m, N)."""
    return p[0] - state[b, 0], p[1] - state[b, 1], p[2] - state[b, 2]


@jit
def _point_velocity(b: int, p: Vec, state: np.ndarray, R_NB: np.ndarray) -> Vec:
    """Inertial velocity (m/s) of body b's material point at p (m, in N); zero
    for a static geom (b = -1)."""
    if b < 0:
        return 0.0, 0.0, 0.0
    w = _cross(_times(R_NB[b], (state[b, 9], state[b, 10], state[b, 11])), _arm(b, p, state))
    return state[b, 3] + w[0], state[b, 4] + w[1], state[b, 5] + w[2]


@jit
def _inverse_mass(b: int, p: Vec, e: Vec, state: np.ndarray, R_NB: np.ndarray,
                  mass: np.ndarray, I_inv: np.ndarray) -> float:
    """1 / m_eff (1/kg) of free body b at p (m, N) along the unit vector e:
    1/m + u . I_C^-1 u, u = r x e in body axes, r from the CoM to p; 0 for a
    static geom (b = -1). ``mass``: (nb, 13) mass, c_B, I_B per body."""
    if b < 0:
        return 0.0
    a = _transpose_times(R_NB[b], _arm(b, p, state))
    u = _cross((a[0] - mass[b, 1], a[1] - mass[b, 2], a[2] - mass[b, 3]),
               _transpose_times(R_NB[b], e))
    Iu = _times(I_inv[b], u)
    return 1.0 / mass[b, 0] + u[0] * Iu[0] + u[1] * Iu[1] + u[2] * Iu[2]


@jit
def contact_wrenches(state: np.ndarray, R_NB: np.ndarray, mass: np.ndarray,
                     pair_geom: np.ndarray, pos: np.ndarray, frame: np.ndarray,
                     dist: np.ndarray, geom_of: np.ndarray, slot_of: np.ndarray,
                     pair_index: np.ndarray, params: np.ndarray, hits: np.ndarray,
                     hit_real: np.ndarray, arena: np.ndarray, force_starts: np.ndarray,
                     torque_starts: np.ndarray, force_times: np.ndarray,
                     torque_times: np.ndarray, t: float) -> tuple[int, float]:
    """The law at MuJoCo's contacts, summed per body as wrenches about its origin.

    Args:
        state: (nb, 12) frame states of the bodies' origins (r_BN_N m, v_BN_N
            m/s, sigma_BN, omega_BN_B rad/s).
        R_NB: (nb, 3, 3) [NB] of each body (the private model's ``xmat``).
        mass: (nb, 13) mass properties: mass kg, c_B (3) m (CoM from the
            origin), I_B (9) kg m^2 (about the CoM), body axes.
        pair_geom, pos, frame, dist: MuJoCo's contacts (``d.contact`` geom
            (ncon, 2), pos (ncon, 3) m, frame (ncon, 9), dist (ncon,) m).
        geom_of, slot_of: (n_private_geoms,) the vehicle's geom and the moving
            body slot (-1: static) of each geom of the private model.
        pair_index: (ngeom, ngeom) row of ``params`` per pair of vehicle geoms.
        params: (n_sets, 5) the law's parameter sets.
        hits: (>= ncon, 2) int out: the vehicle geoms of each contact in overlap.
        hit_real: (>= ncon, 12) out per contact in overlap: pos_N (3), normal_N
            (3), depth, F_n, force_N on geom 2 (3), the stiffness-limited
            step (s) of the normal law and the friction (contact_law).
        arena, force_starts, torque_starts, force_times, torque_times: out:
            each body's total force (N) and torque about its origin (N m), in
            body axes, written to its ForceAtSiteMsg and TorqueAtSiteMsg slots
            (3 floats at the starts) and stamped with ``t`` (s) at the times.
    Returns:
        The number of contacts in overlap (rows of ``hits``, ``hit_real``) and
        their smallest stiffness-limited step (s; inf without any).
    """
    nb = state.shape[0]
    wrench_N = np.zeros((nb, 6))  # force N, torque N m about the origin, N axes
    I_inv = np.empty((nb, 3, 3))
    for b in range(nb):
        I_inv[b] = np.linalg.inv(mass[b, 4:13].reshape(3, 3))
    n_hit, h_min = 0, np.inf
    for i in range(dist.shape[0]):
        if not dist[i] < 0.0:
            continue
        g1, g2 = pair_geom[i, 0], pair_geom[i, 1]
        s1, s2 = slot_of[g1], slot_of[g2]
        p, n = _vec(pos[i]), _vec(frame[i, 0:3])
        v1 = _point_velocity(s1, p, state, R_NB)
        v2 = _point_velocity(s2, p, state, R_NB)
        depth = -dist[i]
        f_n, k_l, c_l, slope, f = contact_force(
            depth, (v2[0] - v1[0], v2[1] - v1[1], v2[2] - v1[2]), n,
            params[pair_index[geom_of[g1], geom_of[g2]]])
        inv_n = (_inverse_mass(s1, p, n, state, R_NB, mass, I_inv)
                 + _inverse_mass(s2, p, n, state, R_NB, mass, I_inv))
        inv_t = 0.0  # the lighter of MuJoCo's two tangent directions
        for j in (3, 6):
            t_dir = _vec(frame[i, j:j + 3])
            inv_t = max(inv_t, _inverse_mass(s1, p, t_dir, state, R_NB, mass, I_inv)
                        + _inverse_mass(s2, p, t_dir, state, R_NB, mass, I_inv))
        for s, sign in ((s2, 1.0), (s1, -1.0)):
            if s >= 0:
                fs = (sign * f[0], sign * f[1], sign * f[2])
                tau = _cross(_arm(s, p, state), fs)
                for k in range(3):
                    wrench_N[s, k] += fs[k]
                    wrench_N[s, 3 + k] += tau[k]
        h = min(stable_step(k_l, c_l, 1.0 / inv_n), friction_step(slope, 1.0 / inv_t))
        h_min = min(h_min, h)
        hits[n_hit, 0], hits[n_hit, 1] = geom_of[g1], geom_of[g2]
        out = hit_real[n_hit]
        out[0], out[1], out[2], out[3], out[4], out[5] = p[0], p[1], p[2], n[0], n[1], n[2]
        out[6], out[7], out[8], out[9], out[10], out[11] = depth, f_n, f[0], f[1], f[2], h
        n_hit += 1
    for b in range(nb):
        F = _transpose_times(R_NB[b], (wrench_N[b, 0], wrench_N[b, 1], wrench_N[b, 2]))
        T = _transpose_times(R_NB[b], (wrench_N[b, 3], wrench_N[b, 4], wrench_N[b, 5]))
        o, q = force_starts[b], torque_starts[b]
        arena[o], arena[o + 1], arena[o + 2] = F
        arena[q], arena[q + 1], arena[q + 2] = T
        arena[force_times[b]] = t
        arena[torque_times[b]] = t
    return n_hit, h_min
