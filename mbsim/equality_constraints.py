"""Weld and connect equalities as exact constraint rows, on every backend.

An equality ties a frame A on one body to a frame B on another (or on the
world): a *connect* makes their origins coincide (3 rows), a *weld* also
their axes (3 more). The frames come from the vehicle file, as MuJoCo
defines them (``eq_data``): a body weld puts A on body1 at the weld point of
body2 in body1's axes (``data[3:6]``) with body2's reference orientation in
body1 (``relpose``, ``data[6:10]``), and B on body2 at its ``anchor``
(``data[0:3]``); a body connect puts A on body1 at ``anchor`` (``data[0:3]``)
and B on body2 at the same point at the reference configuration
(``data[3:6]``); with sites, A and B are the two sites' frames. A weld with
``torquescale="0"`` constrains the position only, as in MuJoCo.

The rows are the difference of the frames' velocity Jacobians
(:meth:`mbsim.backends.base.MultibodyBackend.frame_jacobians`): within a
step their relative acceleration is held at zero, ``J qacc = -J-dot v``, in
the same solve as the joint locks and stops (:mod:`mbsim.joint_constraints`);
at the end of each step one impulse sets their relative velocity to
-(1 - exp(-w h)) e / h, which the next step holds, so that the pose error e
(the origin offset r_A - r_B, and the rotation vector of R_NA R_NB^T, both
in N) decays as exp(-w t), w = ``scene.constraint_frequency``. Every
correction is an internal impulse, so the system's momentum is conserved to
round-off; at a capture (an equality engaged while the bodies move) the
first impulse is the inelastic impact of the two bodies.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mbsim.attitude import dcm_to_mrp, skew

if TYPE_CHECKING:
    from mbsim.backends.base import MultibodyBackend
    from mbsim.compiled.layouts import ConstraintBuffers
    from mbsim.handles import Frame
    from mbsim.vehicle import VehicleDescription

__all__ = ["EqualityRows", "equality_frames"]

_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def equality_frames(vehicle: VehicleDescription, eq_id: int
                    ) -> tuple[tuple[int, np.ndarray, np.ndarray],
                               tuple[int, np.ndarray, np.ndarray], bool]:
    """Frames A and B of weld or connect ``eq_id``, each (body id, position in
    the body frame (3,), orientation quaternion w x y z (4,)), and whether the
    axes are tied too (a weld with nonzero torquescale)."""
    m, eqs = vehicle.mj_model, vehicle.equalities
    data, kind = np.asarray(eqs.data[eq_id], dtype=float), eqs.type[eq_id]
    obj1, obj2 = int(eqs.obj1[eq_id]), int(eqs.obj2[eq_id])
    rotation = kind == "weld" and data[10] != 0.0
    if int(m.eq_objtype[eq_id]) == mujoco.mjtObj.mjOBJ_SITE:
        a, b = ((int(m.site_bodyid[s]), np.array(m.site_pos[s]), np.array(m.site_quat[s]))
                for s in (obj1, obj2))
        return a, b, rotation
    if kind == "weld":
        return (obj1, data[3:6].copy(), data[6:10].copy()), (obj2, data[0:3].copy(),
                                                                _IDENTITY.copy()), rotation
    return (obj1, data[0:3].copy(), _IDENTITY.copy()), (obj2, data[3:6].copy(),
                                                        _IDENTITY.copy()), False


def _rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """theta (3,) with ``rotation`` (3, 3) = exp([theta]_x): for R_NA R_NB^T, the
    rotation that takes frame B's axes onto A's, in N components."""
    sigma = dcm_to_mrp(rotation.T)  # the MRP of that rotation
    s = float(np.linalg.norm(sigma))
    return sigma * (4.0 if s < 1e-8 else 4.0 * np.arctan(s) / s)


class EqualityRows:
    """The constraint rows of a scene's weld and connect equalities.

    Args:
        pairs: Per equality, its frames A and B (scene frames, computed by the
            backend with every evaluation's kinematics) and whether its axes
            are tied (6 rows; else 3).
        nv: Velocity size of the scene.
    """

    def __init__(self, pairs: list[tuple[Frame, Frame, bool]], nv: int) -> None:
        self._pairs = pairs
        self._frames = np.array([f.index for a, b, _ in pairs for f in (a, b)], dtype=np.int64)
        self._jac = np.zeros((len(self._frames), 6, nv))
        self._bias = np.zeros((len(self._frames), 6))
        #: The most rows the equalities can add.
        self.max_rows = sum(6 if rot else 3 for _, _, rot in pairs)

    def _sizes(self, active: list[bool]) -> list[tuple[int, int]]:
        """(pair, row count) of the active equalities."""
        return [(k, 6 if rot else 3) for k, (_, _, rot) in enumerate(self._pairs) if active[k]]

    def append_rows(self, backend: MultibodyBackend, active: list[bool],
                    buffers: ConstraintBuffers, n: int) -> int:
        """After the ``n`` rows in ``buffers``, the rows of the ``active``
        equalities (at the state ``backend`` holds, its kinematics done):
        J = J_A - J_B, target = -(J-dot v)_A + (J-dot v)_B; returns the count."""
        sizes = self._sizes(active)
        if not sizes:
            return n
        backend.frame_jacobians(self._frames, self._jac, self._bias)
        jac, bias = self._jac, self._bias
        r, dcm, omega_F = backend.frame_r_N, backend.frame_dcm_NF, backend.frame_omega_F
        for k, size in sizes:
            a, b = 2 * k, 2 * k + 1
            fa, fb = self._frames[a], self._frames[b]
            # B's rows at its material point now at A's origin (d from B's origin):
            # the two bodies' impulses then act at one point, so they conserve the
            # angular momentum too while a pose error remains.
            d = r[fa] - r[fb]
            omega_B = dcm[fb] @ omega_F[fb]
            jac[b, :3] -= skew(d) @ jac[b, 3:]
            bias[b, :3] += np.cross(bias[b, 3:], d) + np.cross(omega_B, np.cross(omega_B, d))
            buffers.unit[n : n + size] = jac[a, :size] - jac[b, :size]
            buffers.target[n : n + size] = bias[b, :size] - bias[a, :size]
            buffers.sign[n : n + size] = 0.0
            buffers.dofs[n : n + size] = -1
            n += size
        return n

    def pose_errors(self, backend: MultibodyBackend, active: list[bool]) -> np.ndarray:
        """The active equalities' errors (rows,): the offset r_A - r_B (m, N axes)
        and, for welds, the rotation vector of R_NA R_NB^T (rad, N axes), at the
        state ``backend`` holds (after ``forward_kinematics``)."""
        parts = []
        r, dcm = backend.frame_r_N, backend.frame_dcm_NF
        for k, size in self._sizes(active):
            fa, fb = self._frames[2 * k], self._frames[2 * k + 1]
            parts.append(r[fa] - r[fb])
            if size == 6:
                parts.append(_rotation_vector(dcm[fa] @ dcm[fb].T))
        return np.concatenate(parts) if parts else np.zeros(0)
