"""The multibody backend interface, and the one state convention all backends share.

State convention
----------------
The state is MuJoCo's ``qpos``/``qvel`` layout, whichever backend runs:

``q`` (nq,)
    free joint: ``[r_BN_N (3), quat_BN (4)]``, the body origin in the world and
    the unit quaternion ``w, x, y, z`` rotating body-frame vectors into the world
    (MuJoCo ``xquat``); ball joint: quaternion ``w, x, y, z`` of the child
    relative to the parent; hinge (rad) and slide (m): one scalar each, measured
    from the joint's ``ref`` (the body sits at its file pose when q = qpos0).
``v`` (nv,)
    free joint: ``[v_BN_N (3), omega_BN_B (3)]``, the world-frame velocity of the
    body ORIGIN and the body-frame angular velocity; ball joint: the child's
    angular velocity relative to the parent, in child axes; hinge/slide: the rate.
``tau`` (nv,)
    generalized forces dual to ``v`` (power = tau . v): free joint
    ``[force in world axes, torque in body axes]`` (MuJoCo ``qfrc_applied``).
``qacc`` (nv,)
    ``dv/dt`` in the same layout (for the free joint the derivative of the world
    components of the origin velocity, i.e. the origin's acceleration).

Quaternions in ``q`` are normalised by the backends before use, as MuJoCo does.
Wrenches on frames are ``[force (3), torque (3)]`` in world axes, applied at the
frame origin. Units are SI throughout.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np

from mbsim.backends.fused import FusedScene
from mbsim.compiled import scene_kernels as _k
from mbsim.compiled.layouts import Loads, MassChecks, Publish, Shift
from mbsim.compiled.planner import PythonOnly
from mbsim.errors import ConfigurationError, UnsupportedFeatureError
from mbsim.vehicle import VehicleDescription

__all__ = ["MultibodyBackend", "quat_to_dcm", "check_mass_properties"]

def quat_to_dcm(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) ``w, x, y, z``."""
    w, x, y, z = np.moveaxis(quat, -1, 0)
    out = np.empty(quat.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def check_mass_properties(
    body: str, mass: float, com_B: np.ndarray, inertia_C_B: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray]:
    """Validated copies of a body's mass properties: mass (kg), CoM ``com_B``
    (3,) m in the body frame, inertia ``inertia_C_B`` (3, 3) kg m^2 about the
    CoM in body axes. A ConfigurationError (a ValueError) names ``body``.

    The inertia (3, 3) about the CoM must be symmetric positive definite and its
    principal moments must satisfy the triangle inequality (no moment exceeds
    the sum of the other two), as any physical mass distribution does.
    """
    com = np.array(com_B, dtype=float)
    inertia = np.array(inertia_C_B, dtype=float)
    if not (np.isfinite(mass) and mass > 0):
        raise ConfigurationError(
            f"body {body!r}: mass must be positive and finite, got {mass!r}; give it in kg")
    if com.shape != (3,) or not np.all(np.isfinite(com)):
        raise ConfigurationError(f"body {body!r}: CoM must be 3 finite numbers (m, body frame), "
                                 f"got {com_B!r}")
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise ConfigurationError(f"body {body!r}: inertia must be a finite 3x3 tensor (kg m^2, "
                                 f"about the CoM in body axes), got {inertia_C_B!r}")
    scale = np.abs(inertia).max()
    if not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12 * scale):
        raise ConfigurationError(f"body {body!r}: inertia tensor is not symmetric; give "
                                 "I[i][j] == I[j][i] (products of inertia once each)")
    inertia = 0.5 * (inertia + inertia.T)
    moments = np.linalg.eigvalsh(inertia)
    if moments[0] <= 0:
        raise ConfigurationError(f"body {body!r}: inertia is not positive definite (principal "
                                 f"moments {moments}); every principal moment must be > 0")
    if moments[2] > (moments[0] + moments[1]) * (1 + 1e-12):
        raise ConfigurationError(
            f"body {body!r}: principal moments {moments} violate the triangle inequality (the "
            "largest exceeds the sum of the other two), which no mass distribution does; "
            "check the inertia's units and axes")
    return float(mass), com, inertia


class MultibodyBackend(abc.ABC):
    """A rigid multibody tree that computes kinematics and forward dynamics.

    A backend receives the tree and its inertias, nothing else: gravity,
    actuators, joint springs, dampers, limits and equality constraints are
    effect models of mbsim that arrive as generalized forces and frame wrenches.
    All arrays follow the state convention of this module's docstring.

    Contract for implementers
    -------------------------
    1. Set the class attribute ``name`` (the registry key) and implement
       ``_build()``: it builds the backend's model from ``self.vehicle``, which
       ``__init__`` has stored along with ``nq``, ``nv``, ``nbody`` and the mass
       property tables. Never modify ``vehicle.mj_model``: copy it first.
       Joint armature is part of the tree and must act as MuJoCo's does (added
       to the diagonal of the mass matrix).
    2. ``__init__`` then sets the state ``(qpos0, 0)`` and declares zero
       frames, so the backend is usable at once.
    3. ``set_frames`` (implemented here) validates and stores the frame
       definitions in ``frame_body`` (nf,), ``frame_pos_F_B`` (nf, 3),
       ``frame_dcm_BF`` (nf, 3, 3), allocates the outputs, then calls
       ``_frames_changed()`` for the backend's precomputation, then
       ``forward_kinematics()``. Each call replaces the whole frame set.
    4. ``set_state(q, v)`` copies the state in; it must not keep references
       to ``q`` or ``v``.
    5. ``forward_kinematics()`` fills, in place and for the state last set,
       ``frame_r_N`` (nf, 3), ``frame_dcm_NF`` (nf, 3, 3), ``frame_v_N``
       (nf, 3) and ``frame_omega_F`` (nf, 3). These arrays are allocated only
       by ``set_frames``; callers may keep views of them.
    6. ``forward_dynamics(tau, frame_wrench_N)`` is called after
       ``forward_kinematics()`` for the same state and may reuse its results.
       It returns ``qacc`` (nv,) in a preallocated array, overwritten by the
       next call. It must not allocate per frame or call Python per body where
       the backend offers array access.
    7. ``mass_matrix``, ``bias_forces`` and ``system_com`` are evaluated at the
       state last set, after ``forward_kinematics()``; they satisfy
       ``mass_matrix() @ qacc + bias_forces() == tau`` when no frame wrench
       acts. For a free joint the mass matrix is the Hessian of the kinetic
       energy in mbsim's velocity (``[v_BN_N, omega_BN_B]``):
       ``M = T M_body T^T`` with ``T = diag(R_NB, I)`` and ``M_body`` the
       matrix of the body-frame twist; the bias then also holds the term from
       differentiating the rotation, ``-M [R (omega x v_B); 0]``.
    8. ``set_body_mass_properties`` (implemented here) validates, updates the
       tables ``body_mass``, ``body_com_B``, ``body_inertia_C_B``, then calls
       ``_mass_properties_changed(body_id)``, which must keep the current state
       and leave every result consistent with it.
    9. No method may print, and every error names the body, joint or frame.
    10. The per-evaluation methods (``set_state``, ``forward_kinematics``,
        ``forward_dynamics``, ``solve_mass_matrix``) run thousands of times a
        second: keep their arithmetic in compiled kernels (``mbsim.compiled.scene_kernels``
        conventions; the MuJoCo and Pinocchio backends each have a kernel
        module), since a numpy call on a 3-vector costs more than a small
        vehicle's whole forward dynamics.

    These ten items are the whole contract: with them the scene composes each
    evaluation in Python (``tests/test_backend_contract.py`` runs a backend
    that has nothing else). The scene's tick diagnostic
    ``generalized_forces_out_msg`` also calls ``frame_wrench_forces``, whose
    default here derives from the items above; the exact weld and connect
    equalities call ``frame_jacobians``, which has none. A backend may add the
    optional fused fast path, ``compiled_scene`` returning a
    :class:`mbsim.backends.fused.FusedScene`, specified separately in
    :mod:`mbsim.backends.fused`.
    """

    name: ClassVar[str]

    vehicle: VehicleDescription
    nq: int  #: configuration size
    nv: int  #: velocity size
    nbody: int  #: MuJoCo body count, world body 0 included

    body_mass: np.ndarray  #: (nbody,) kg, current values
    body_com_B: np.ndarray  #: (nbody, 3) CoM in body frame
    body_inertia_C_B: np.ndarray  #: (nbody, 3, 3) inertia about the CoM, body axes

    frame_body: np.ndarray  #: (nf,) int, body each frame is fixed to
    frame_pos_F_B: np.ndarray  #: (nf, 3) frame origin in the body frame
    frame_dcm_BF: np.ndarray  #: (nf, 3, 3) frame axes in body components
    frame_r_N: np.ndarray  #: (nf, 3) frame origin in the world
    frame_dcm_NF: np.ndarray  #: (nf, 3, 3) maps frame components to world components
    frame_v_N: np.ndarray  #: (nf, 3) world-frame velocity of the frame origin
    frame_omega_F: np.ndarray  #: (nf, 3) frame angular velocity in frame axes

    def __init__(self, vehicle: VehicleDescription) -> None:
        self.vehicle = vehicle
        self.nq, self.nv, self.nbody = vehicle.nq, vehicle.nv, vehicle.nbody
        self.body_mass = np.array(vehicle.bodies.mass)
        self.body_com_B = np.array(vehicle.bodies.com)
        self.body_inertia_C_B = np.array(vehicle.bodies.inertia)
        self._build()
        self.set_state(np.array(vehicle.qpos0), np.zeros(self.nv))
        self.set_frames(np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros((0, 4)))

    @property
    def nframes(self) -> int:
        return len(self.frame_body)

    # -- frames ---------------------------------------------------------------

    def set_frames(self, body_ids: np.ndarray, pos_F_B: np.ndarray, quat_FB: np.ndarray) -> None:
        """Declare the frames: frame i is fixed to body ``body_ids[i]`` (nf,) at
        ``pos_F_B[i]`` (nf, 3), with axes rotated by ``quat_FB[i]`` (nf, 4,
        w x y z, frame to body). Replaces any earlier set and reallocates the
        ``frame_*`` outputs, which hold the current state's kinematics on return.
        """
        body_ids = np.array(body_ids, dtype=int).reshape(-1)
        nf = len(body_ids)
        pos = np.array(pos_F_B, dtype=float).reshape(nf, 3)
        quat = np.array(quat_FB, dtype=float).reshape(nf, 4)
        bad = np.flatnonzero((body_ids < 0) | (body_ids >= self.nbody))
        if len(bad):
            raise ConfigurationError(f"frame {bad[0]}: body id {body_ids[bad[0]]} not in "
                                     f"[0, {self.nbody}); give a body of the vehicle (0: world)")
        norm = np.linalg.norm(quat, axis=1)
        bad = np.flatnonzero(~(norm > 0.5))
        if len(bad):
            raise ConfigurationError(f"frame {bad[0]}: quaternion {quat[bad[0]]} is not a unit "
                                     "quaternion; give w, x, y, z of norm 1")
        self.frame_body = body_ids
        self.frame_pos_F_B = pos
        self.frame_dcm_BF = quat_to_dcm(quat / norm[:, None])
        self.frame_r_N = np.zeros((nf, 3))
        self.frame_dcm_NF = np.zeros((nf, 3, 3))
        self.frame_v_N = np.zeros((nf, 3))
        self.frame_omega_F = np.zeros((nf, 3))
        self._frames_changed()
        self.forward_kinematics()

    # -- mass properties --------------------------------------------------------

    def set_body_mass_properties(
        self, body_id: int, mass: float, com_B: np.ndarray, inertia_C_B: np.ndarray
    ) -> None:
        """Change a body's mass (kg), CoM ``com_B`` (3,) in the body frame and
        inertia ``inertia_C_B`` (3, 3) about the CoM in body axes. Keeps the state."""
        if not 0 < body_id < self.nbody:
            raise ConfigurationError(f"body id {body_id} is not a movable body id in "
                                     f"[1, {self.nbody}); the world (0) has no mass properties")
        name = self.vehicle.bodies.names[body_id] or f"#{body_id}"
        mass, com, inertia = check_mass_properties(name, mass, com_B, inertia_C_B)
        self.body_mass[body_id] = mass
        self.body_com_B[body_id] = com
        self.body_inertia_C_B[body_id] = inertia
        self._mass_properties_changed(body_id)

    def body_mass_properties(self, body_id: int) -> tuple[float, np.ndarray, np.ndarray]:
        """``(mass, com_B (3,), inertia_C_B (3, 3))`` of a body, as currently set."""
        return (
            float(self.body_mass[body_id]),
            self.body_com_B[body_id].copy(),
            self.body_inertia_C_B[body_id].copy(),
        )

    def total_mass(self) -> float:
        """Mass of all bodies, kg."""
        return float(self.body_mass.sum())

    # -- to implement -----------------------------------------------------------

    @abc.abstractmethod
    def _build(self) -> None:
        """Build the backend's model from ``self.vehicle`` (contract item 1)."""

    @abc.abstractmethod
    def _frames_changed(self) -> None:
        """Precompute what the frame set needs (contract item 3)."""

    @abc.abstractmethod
    def _mass_properties_changed(self, body_id: int) -> None:
        """Push the body's new mass properties into the model (contract item 8)."""

    @abc.abstractmethod
    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the configuration ``q`` (nq,) and velocity ``v`` (nv,)."""

    @abc.abstractmethod
    def forward_kinematics(self) -> None:
        """Fill the ``frame_*`` outputs for the state last set."""

    @abc.abstractmethod
    def forward_dynamics(self, tau: np.ndarray, frame_wrench_N: np.ndarray) -> np.ndarray:
        """``qacc`` (nv,) under generalized forces ``tau`` (nv,) and wrenches
        ``frame_wrench_N`` (nf, 6) = [force, torque] in world axes at each frame origin."""

    @abc.abstractmethod
    def mass_matrix(self, out: np.ndarray | None = None) -> np.ndarray:
        """The (nv, nv) mass matrix in mbsim's convention, armature included."""

    def frame_jacobians(self, frames: np.ndarray, jac: np.ndarray, bias: np.ndarray) -> None:
        """Velocity Jacobians and bias accelerations of the frames ``frames`` (k,)
        (rows of the frame set), at the state last set, after ``forward_kinematics()``.

        ``jac`` (k, 6, nv) gets ``[d v_N / d v; d omega_N / d v]``: the frame
        origin's velocity and the frame's angular velocity, both in world (N)
        components, per unit of mbsim's generalized velocity; ``bias`` (k, 6)
        gets their rates at zero generalized acceleration (``J-dot v``), so
        that ``[a_N; alpha_N] = jac @ qacc + bias``. The exact equality
        constraints (:mod:`mbsim.equality_constraints`) are built on them.
        """
        raise UnsupportedFeatureError(
            f"the {self.name} backend has no frame_jacobians, which weld and connect "
            "equalities need; use backend='mujoco' or 'pinocchio'")

    def solve_mass_matrix(self, rhs: np.ndarray) -> np.ndarray:
        """``M^-1 rhs^T`` as rows: for ``rhs`` (k, nv) returns (k, nv) with row i =
        ``M^-1 rhs[i]``, at the state last set (after ``forward_kinematics``);
        the result may be a reused array, overwritten by the next call.

        Used by mbsim's exact constraint solver (joint locks and limits).
        Backends with a factorised mass matrix at hand override this.
        """
        return np.linalg.solve(self.mass_matrix(), np.asarray(rhs, dtype=float).T).T

    # -- the scene's per-evaluation kinematics --------------------------------------

    def scene_kinematics(self, galilean: bool, shift: Shift, publish: Publish, t: float) -> None:
        """One evaluation's kinematics for :class:`mbsim.scene.Scene`, given its
        kernel arguments: with ``galilean``,
        ``mbsim.compiled.scene_kernels.shift_to_origin(*shift)``
        and ``set_state`` of the shifted state (``shift.q_shifted``, ``v_shifted``),
        else of ``shift.q``, ``shift.v``; ``forward_kinematics()``; then
        ``mbsim.compiled.scene_kernels.publish_kinematics(*publish, t)``. A backend whose
        kinematics is a compiled kernel overrides this to do all of it in one
        call: from Python each call costs about a microsecond.
        """
        if galilean:
            _k.shift_to_origin(*shift)
            self.set_state(shift.q_shifted, shift.v_shifted)
        else:
            self.set_state(shift.q, shift.v)
        self.forward_kinematics()
        _k.publish_kinematics(*publish, t)

    def scene_dynamics(self, loads: Loads) -> np.ndarray:
        """One evaluation's forward dynamics for the scene:
        ``mbsim.compiled.scene_kernels.assemble_loads(*loads)`` (which fills
        ``loads.tau`` and ``loads.frame_wrench``), then ``forward_dynamics``
        under them; returns qacc. Fused like :meth:`scene_kinematics` where the
        backend can."""
        _k.assemble_loads(*loads)
        return self.forward_dynamics(loads.tau, loads.frame_wrench)

    def compiled_scene(self, galilean: bool, shift: Shift, publish: Publish, loads: Loads,
                       com: tuple, constraints: tuple, mass_inputs: MassChecks | None = None
                       ) -> FusedScene | PythonOnly | None:
        """The optional fused fast path for the scene's kernel arguments (see
        :mod:`mbsim.backends.fused` for them); None: this backend has none, a
        PythonOnly: not for these arguments (its reason says why); the scene
        then composes the service methods."""
        return None

    @abc.abstractmethod
    def bias_forces(self) -> np.ndarray:
        """Coriolis and centrifugal generalized forces (nv,), no gravity."""

    def frame_wrench_forces(self, frame_wrench_N: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out`` (nv,) = J^T w: the generalized forces of the wrenches
        ``frame_wrench_N`` (nf, 6) (as ``forward_dynamics`` takes them) at the
        state last set, after ``forward_kinematics()``; returns ``out``.

        This default takes M (qacc(w) - qacc(0)) from two forward dynamics,
        whose rounding grows with M's condition number and which counts any
        equality force the wrenches cause; the backends override it with their
        Jacobians.
        """
        tau = np.zeros(self.nv)
        unloaded = self.forward_dynamics(tau, np.zeros_like(frame_wrench_N)).copy()
        loaded = self.forward_dynamics(tau, frame_wrench_N)
        out[:] = self.mass_matrix() @ (loaded - unloaded)
        return out

    @abc.abstractmethod
    def system_com(self) -> tuple[np.ndarray, np.ndarray]:
        """``(r_CN_N (3,), v_CN_N (3,))``: position and velocity of the system CoM
        (arrays the backend may reuse: copy to keep)."""
