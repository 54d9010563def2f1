"""Compiled kernels of :class:`~mbsim.effects.contact.CompliantContact`: the
private model's poses from the frame messages, and the contacts' wrenches.

Between the two, Python calls MuJoCo's ``mj_kinematics`` and ``mj_collision``
on the private collision model (:mod:`mbsim.effects.contact_geometry`).
"""

from __future__ import annotations

import numpy as np

from mbsim.compiled.jit import jit
from mbsim.compiled.scene_kernels import _mrp_to_quat
from mbsim.effects.contact_law import contact_force, friction_step, stable_step

__all__ = ["pose_bodies", "contact_wrenches"]


@jit
def pose_bodies(state: np.ndarray, qpos: np.ndarray) -> None:
    """The free bodies' ``qpos`` (nb * 7,) of the private model: r_BN_N and
    MuJoCo's quaternion of B relative to N, from the frame states (nb, 12)
    (r_BN_N, v_BN_N, sigma_BN, omega_BN_B)."""
    for b in range(state.shape[0]):
        j = 7 * b
        qpos[j:j + 3] = state[b, 0:3]
        w, x, y, z = _mrp_to_quat(state[b, 6], state[b, 7], state[b, 8])
        qpos[j + 3], qpos[j + 4], qpos[j + 5], qpos[j + 6] = w, x, y, z


@jit
def _times(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R v for a 3 x 3 matrix and a 3-vector (explicit: no BLAS call on strided views)."""
    return np.array([R[0, 0] * v[0] + R[0, 1] * v[1] + R[0, 2] * v[2],
                     R[1, 0] * v[0] + R[1, 1] * v[1] + R[1, 2] * v[2],
                     R[2, 0] * v[0] + R[2, 1] * v[1] + R[2, 2] * v[2]])


@jit
def _transpose_times(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R^T v for a 3 x 3 matrix and a 3-vector."""
    return np.array([R[0, 0] * v[0] + R[1, 0] * v[1] + R[2, 0] * v[2],
                     R[0, 1] * v[0] + R[1, 1] * v[1] + R[2, 1] * v[2],
                     R[0, 2] * v[0] + R[1, 2] * v[1] + R[2, 2] * v[2]])


@jit
def _point_velocity(b: int, p: np.ndarray, state: np.ndarray, R_NB: np.ndarray,
                    out: np.ndarray) -> None:
    """Inertial velocity (m/s) of body b's material point at p (m, in N); zero
    for a static geom (b = -1)."""
    if b < 0:
        out[:] = 0.0
        return
    omega_N = _times(R_NB[b], state[b, 9:12])
    arm = p - state[b, 0:3]
    out[:] = state[b, 3:6] + np.cross(omega_N, arm)


@jit
def _inverse_mass(b: int, p: np.ndarray, n: np.ndarray, state: np.ndarray, R_NB: np.ndarray,
                  mass: np.ndarray, c_B: np.ndarray, I_inv: np.ndarray) -> float:
    """1 / m_eff (1/kg) of free body b at p (m, N) along the unit vector n:
    1/m + u . I_C^-1 u, u = r x n in body axes, r from the CoM to p; 0 for a
    static geom (b = -1)."""
    if b < 0:
        return 0.0
    arm_B = _transpose_times(R_NB[b], p - state[b, 0:3]) - c_B[b]
    u = np.cross(arm_B, _transpose_times(R_NB[b], n))
    return 1.0 / mass[b] + np.dot(u, _times(I_inv[b], u))


@jit
def contact_wrenches(state: np.ndarray, R_NB: np.ndarray, mass: np.ndarray, c_B: np.ndarray,
                     I_B: np.ndarray, pair_geom: np.ndarray, pos: np.ndarray, frame: np.ndarray,
                     dist: np.ndarray, geom_of: np.ndarray, slot_of: np.ndarray,
                     pair_index: np.ndarray, params: np.ndarray, hits: np.ndarray,
                     hit_real: np.ndarray, force_B: np.ndarray, torque_B: np.ndarray) -> int:
    """The law at MuJoCo's contacts, summed per body as wrenches about its origin.

    Args:
        state: (nb, 12) frame states of the bodies' origins (r_BN_N m, v_BN_N
            m/s, sigma_BN, omega_BN_B rad/s).
        R_NB: (nb, 3, 3) [NB] of each body (the private model's ``xmat``).
        mass, c_B, I_B: (nb,) kg, (nb, 3) m, (nb, 3, 3) kg m^2: mass
            properties (CoM from the origin and inertia about it, body axes).
        pair_geom, pos, frame, dist: MuJoCo's contacts (``d.contact`` geom
            (ncon, 2), pos (ncon, 3) m, frame (ncon, 9), dist (ncon,) m).
        geom_of, slot_of: (n_private_geoms,) the vehicle's geom and the moving
            body slot (-1: static) of each geom of the private model.
        pair_index: (ngeom, ngeom) row of ``params`` per pair of vehicle geoms.
        params: (n_sets, 5) the law's parameter sets.
        hits: (ncon, 2) int out: the vehicle geoms of each contact in overlap.
        hit_real: (ncon, 12) out per contact in overlap: pos_N (3), normal_N
            (3), depth, F_n, force_N on geom 2 (3), the stiffness-limited
            step (s) of the normal law and the friction (contact_law).
        force_B, torque_B: (nb, 3) out: each body's total force (N) and torque
            about its origin (N m), in body axes.
    Returns:
        The number of contacts in overlap (rows of ``hits``, ``hit_real``).
    """
    nb = state.shape[0]
    force_N = np.zeros((nb, 3))
    torque_N = np.zeros((nb, 3))
    I_inv = np.empty((nb, 3, 3))
    for b in range(nb):
        I_inv[b] = np.linalg.inv(I_B[b])
    v1, v2, f = np.empty(3), np.empty(3), np.empty(3)
    n_hit = 0
    for i in range(dist.shape[0]):
        if not dist[i] < 0.0:
            continue
        g1, g2 = pair_geom[i, 0], pair_geom[i, 1]
        s1, s2 = slot_of[g1], slot_of[g2]
        p, n = pos[i], frame[i, 0:3]
        _point_velocity(s1, p, state, R_NB, v1)
        _point_velocity(s2, p, state, R_NB, v2)
        depth = -dist[i]
        row = params[pair_index[geom_of[g1], geom_of[g2]]]
        f_n, k_l, c_l, slope = contact_force(depth, v2 - v1, n, row, f)
        inv_n = (_inverse_mass(s1, p, n, state, R_NB, mass, c_B, I_inv)
                 + _inverse_mass(s2, p, n, state, R_NB, mass, c_B, I_inv))
        inv_t = 0.0  # the lighter of MuJoCo's two tangent directions
        for j in (3, 6):
            t_dir = frame[i, j:j + 3]
            inv_t = max(inv_t, _inverse_mass(s1, p, t_dir, state, R_NB, mass, c_B, I_inv)
                        + _inverse_mass(s2, p, t_dir, state, R_NB, mass, c_B, I_inv))
        for s, sign in ((s2, 1.0), (s1, -1.0)):
            if s >= 0:
                force_N[s] += sign * f
                torque_N[s] += np.cross(p - state[s, 0:3], sign * f)
        hits[n_hit, 0], hits[n_hit, 1] = geom_of[g1], geom_of[g2]
        out = hit_real[n_hit]
        out[0:3], out[3:6], out[6], out[7], out[8:11] = p, n, depth, f_n, f
        out[11] = min(stable_step(k_l, c_l, 1.0 / inv_n), friction_step(slope, 1.0 / inv_t))
        n_hit += 1
    for b in range(nb):
        force_B[b] = _transpose_times(R_NB[b], force_N[b])
        torque_B[b] = _transpose_times(R_NB[b], torque_N[b])
    return n_hit
