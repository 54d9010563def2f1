"""MuJoCo backend: the vehicle's own compiled model, reduced to its smooth dynamics.

mbsim applies gravity, actuators, joint springs and dampers, limits and
equalities itself, identically for every backend, so this backend switches all
of them off in its private copy of the model (gravity zero, contact,
constraints, actuation, springs, dampers and sensors disabled, no fluid
forces). What remains is the tree, its inertias and joint armature, which
MuJoCo adds to the mass-matrix diagonal. Its ``qpos``/``qvel`` layout is
mbsim's state convention, so states pass through unchanged.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from mbsim.backends import _mujoco_kernels as _k
from mbsim.backends.base import MultibodyBackend
from mbsim.backends.fused import no_jit
from mbsim.compiled.layouts import Loads, MassChecks, Publish, Shift
from mbsim.compiled.planner import PythonOnly
from mbsim.compiled.scene_kernels import rk_arrays
from mbsim.errors import ConfigurationError

__all__ = ["MujocoBackend", "set_body_inertia", "smooth_dynamics_model"]

_D = mujoco.mjtDisableBit
_DISABLED = (
    _D.mjDSBL_CONSTRAINT
    | _D.mjDSBL_CONTACT
    | _D.mjDSBL_EQUALITY
    | _D.mjDSBL_LIMIT
    | _D.mjDSBL_FRICTIONLOSS
    | _D.mjDSBL_ACTUATION
    | _D.mjDSBL_SPRING
    | _D.mjDSBL_DAMPER
    | _D.mjDSBL_GRAVITY
    | _D.mjDSBL_SENSOR
)

def smooth_dynamics_model(m: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``m`` whose forward dynamics is the bare tree: no gravity,
    passive forces, actuation, constraints or sensors (armature kept)."""
    m = copy.deepcopy(m)
    m.opt.gravity[:] = 0.0
    m.opt.wind[:] = 0.0
    m.opt.density = 0.0
    m.opt.viscosity = 0.0
    m.opt.disableflags |= int(_DISABLED)
    # Sleeping bodies would stop integrating; the other enable flags only add work.
    m.opt.enableflags = 0
    return m


def set_body_inertia(m: mujoco.MjModel, d: mujoco.MjData, body_id: int, mass: float,
                     com_B: np.ndarray, inertia_C_B: np.ndarray) -> None:
    """A body's mass (kg), CoM ``com_B`` (3,) m and inertia ``inertia_C_B`` (3, 3)
    kg m^2 about the CoM into MuJoCo's model, which stores principal moments and
    the rotation to their axes; ``d`` keeps its state (kinematics not recomputed)."""
    moments, axes = np.linalg.eigh(inertia_C_B)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    m.body_mass[body_id] = mass
    m.body_ipos[body_id] = com_B
    m.body_inertia[body_id] = moments
    mujoco.mju_mat2Quat(m.body_iquat[body_id], axes.ravel())
    # sameframe would make MuJoCo copy the body pose into the CoM pose.
    m.body_sameframe[body_id] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
    # mj_setConst recomputes derived constants at qpos0 and leaves d there.
    qpos, qvel = d.qpos.copy(), d.qvel.copy()
    mujoco.mj_setConst(m, d)
    d.qpos[:], d.qvel[:] = qpos, qvel


class MujocoBackend(MultibodyBackend):
    """Multibody backend on MuJoCo (``mj_fwdPosition``, ``mj_fwdVelocity``, ``mj_forwardSkip``).

    MuJoCo's constraint solver stays off: mbsim applies every constraint,
    the vehicle file's weld and connect equalities too
    (:mod:`mbsim.equality_constraints`), on this backend as on any other.
    """

    name = "mujoco"

    def _build(self) -> None:
        self.model = m = smooth_dynamics_model(self.vehicle.mj_model)
        self.data = d = mujoco.MjData(m)
        # Raw pointers for the compiled kernels, and views into mjData fetched
        # once: each attribute access of the bindings costs ~0.3 us.
        self._m, self._d = m._address, d._address
        self._qpos, self._qvel, self._qacc_d = d.qpos, d.qvel, d.qacc
        self._xpos, self._xmat = d.xpos, d.xmat.reshape(m.nbody, 3, 3)
        self._xipos = d.xipos
        self._cvel, self._subtree_com = d.cvel, d.subtree_com
        self._xfrc = d.xfrc_applied
        self._qfrc = d.qfrc_applied
        self._qacc = np.zeros(m.nv)
        self._bias = np.zeros(m.nv)
        self._jac_dot = np.zeros((6, m.nv))
        self._solve_out = np.zeros((0, m.nv))
        self._body_root = np.ascontiguousarray(self.vehicle.bodies.root, dtype=np.int64)
        self._r_C, self._v_C = np.zeros(3), np.zeros(3)
        # The scene's named argument tuples as plain ones, for the compiled calls of
        # scene_kinematics and scene_dynamics: numba types a named tuple argument in
        # Python (~1.5 us for Publish's 18 arrays), a plain one in C, and converting
        # at each call would cost ~0.2 us. The scene passes the same tuple objects
        # until it rebuilds them.
        self._plain_kin: tuple = (None, None)
        self._plain_loads: tuple = (None,)

    def _frames_changed(self) -> None:
        # cvel's linear part is the velocity of the point subtree_com[root].
        self._frame_root = np.ascontiguousarray(self.vehicle.bodies.root[self.frame_body],
                                                dtype=np.int64)
        self.frame_body = np.ascontiguousarray(self.frame_body, dtype=np.int64)

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        self._qpos[:] = q
        self._qvel[:] = v

    def forward_kinematics(self) -> None:
        _k.forward_kinematics(self._m, self._d, self._xpos, self._xmat, self._cvel,
                              self._subtree_com, self.frame_body, self._frame_root,
                              self.frame_pos_F_B, self.frame_dcm_BF, self.frame_r_N,
                              self.frame_dcm_NF, self.frame_v_N, self.frame_omega_F)

    def scene_kinematics(self, galilean: bool, shift: Shift, publish: Publish, t: float) -> None:
        # publish's frame arrays are this backend's outputs, as forward_kinematics
        # fills them.
        plain = self._plain_kin
        if plain[0] is not shift or plain[1] is not publish:
            plain = self._plain_kin = (shift, publish, tuple(shift), tuple(publish))
        _k.scene_kinematics(galilean, plain[2], self._m, self._d, self._qpos, self._qvel,
                            self._xpos, self._xmat, self._cvel, self._subtree_com,
                            self.frame_body, self._frame_root, self.frame_pos_F_B,
                            self.frame_dcm_BF, plain[3], t)

    def compiled_scene(self, galilean: bool, shift: Shift, publish: Publish, loads: Loads,
                       com: tuple, constraints: tuple, mass_inputs: MassChecks | None = None
                       ) -> _CompiledScene | PythonOnly:
        return no_jit() or _CompiledScene(self, galilean, shift, publish, loads, com, constraints,
                                          mass_inputs)

    def scene_dynamics(self, loads: Loads) -> np.ndarray:
        plain = self._plain_loads
        if plain[0] is not loads:
            plain = self._plain_loads = (loads, tuple(loads))
        _k.scene_dynamics(plain[1], self._m, self._d, self.frame_body, self.frame_r_N,
                          self._xipos, self._xfrc, self._qfrc, self._qacc_d, self._qacc)
        return self._qacc

    def forward_dynamics(self, tau: np.ndarray, frame_wrench_N: np.ndarray) -> np.ndarray:
        _k.forward_dynamics(self._m, self._d, tau, frame_wrench_N, self.frame_body,
                            self.frame_r_N, self._xipos, self._xfrc, self._qfrc,
                            self._qacc_d, self._qacc)
        return self._qacc

    def mass_matrix(self, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty((self.nv, self.nv))
        mujoco.mj_fullM(self.model, self.data, out)
        return out

    def frame_jacobians(self, frames: np.ndarray, jac: np.ndarray, bias: np.ndarray) -> None:
        # mj_jac / mj_jacDot are per qvel, which is mbsim's v; they read the
        # kinematics and cdof_dot that forward_kinematics computed.
        m, d, jd = self.model, self.data, self._jac_dot
        for r, f in enumerate(frames):
            body, point = int(self.frame_body[f]), self.frame_r_N[f]
            mujoco.mj_jac(m, d, jac[r, :3], jac[r, 3:], point, body)
            mujoco.mj_jacDot(m, d, jd[:3], jd[3:], point, body)
            np.dot(jd, d.qvel, out=bias[r])

    def solve_mass_matrix(self, rhs: np.ndarray) -> np.ndarray:
        # mj_fwdPosition factorised M (with armature) already: two sparse triangular solves.
        rhs = np.ascontiguousarray(rhs, dtype=float).reshape(-1, self.nv)
        n = len(rhs)
        if len(self._solve_out) < n:
            self._solve_out = np.zeros((n, self.nv))
        _k.solve_m(self._m, self._d, rhs, self._solve_out, n)
        return self._solve_out[:n]

    def bias_forces(self) -> np.ndarray:
        self._bias[:] = self.data.qfrc_bias
        return self._bias

    def frame_wrench_forces(self, frame_wrench_N: np.ndarray, out: np.ndarray) -> np.ndarray:
        # mj_applyFT is the map MuJoCo applies xfrc_applied with, here at the frame
        # origin instead of the body CoM. Python per loaded frame: a tick diagnostic.
        out[:] = 0.0
        m, d = self.model, self.data
        for i in np.flatnonzero(np.any(frame_wrench_N != 0.0, axis=1)):
            w = frame_wrench_N[i]
            mujoco.mj_applyFT(m, d, w[:3], w[3:], self.frame_r_N[i], int(self.frame_body[i]),
                              out)
        return out

    def system_com(self) -> tuple[np.ndarray, np.ndarray]:
        _k.system_com(self.body_mass, self._xipos, self._cvel, self._subtree_com,
                      self._body_root, self._r_C, self._v_C)
        return self._r_C, self._v_C

    def _mass_properties_changed(self, body_id: int) -> None:
        m, d, b = self.model, self.data, body_id
        if m.body_simple[b]:
            raise ConfigurationError(
                f"body {self.vehicle.bodies.names[b]!r} was compiled as 'simple'; "
                "load the vehicle with mbsim.vehicle.load_mjcf to change its mass properties"
            )
        set_body_inertia(m, d, b, self.body_mass[b], self.body_com_B[b],
                         self.body_inertia_C_B[b])
        self.forward_kinematics()


class _CompiledScene:
    """:class:`~mbsim.backends.fused.FusedScene` on MuJoCo, every method one
    compiled call (``_mujoco_kernels.derivative_bundle``, ``propagate_bundle``,
    ...) on one :class:`~mbsim.backends._mujoco_kernels.SceneBundle` of the
    scene's, the program's and the integrator's arrays."""

    # MuJoCo's C API is callable from compiled code: the whole loop compiles.
    propagates_rk = True
    publishes = True
    runs_ticks = True
    tick_loop = "compiled"
    summary = ("one compiled call per evaluation, per fixed-step interval and for the "
               "tick loop (MuJoCo's C API called from compiled code)")

    def __init__(self, be: MujocoBackend, galilean: bool, shift: Shift, publish: Publish,
                 loads: Loads, com: tuple, constraints: tuple,
                 mass_inputs: MassChecks | None) -> None:
        self._cons = constraints
        if mass_inputs is None:  # no body's mass properties set by message
            none = np.zeros(0, dtype=np.int64)
            mass_inputs = MassChecks(none, none, np.zeros(1, dtype=np.int64), np.zeros(0),
                                     np.zeros((0, 14)))
        # The backend's own copies are what the kernels compare the messages with.
        self._mass = (mass_inputs, be.body_mass, be.body_com_B, be.body_inertia_C_B)
        self._com = (be.body_mass, be._xipos, be._cvel, be._subtree_com, be._body_root,
                     be._r_C, be._v_C, *com)
        self._kin = (galilean, shift, be._m, be._d, be._qpos, be._qvel, be._xpos, be._xmat,
                     be._cvel, be._subtree_com, be.frame_body, be._frame_root,
                     be.frame_pos_F_B, be.frame_dcm_BF, publish)
        self._loads = loads
        self._dyn = (be._m, be._d, be.frame_body, be.frame_r_N, be._xipos, be._xfrc, be._qfrc,
                     be._qacc_d, be._qacc)
        # The last bundle, and the arrays it was built from.
        self._cached: tuple[tuple, _k.SceneBundle] | None = None

    def bundle(self, program: tuple, v: np.ndarray, ydot: np.ndarray, manifold: tuple,
               state: np.ndarray, tableau: tuple, work: tuple) -> _k.SceneBundle:
        """The bundle of these arrays (cached while they are the same objects)."""
        key = (program, tableau, work)
        cached = self._cached
        if cached is None or any(a is not b for a, b in zip(key, cached[0])):
            K, dy, _, out = work
            rk = rk_arrays(tableau, K, dy, out, manifold)
            bundle = _k.scene_bundle(self._kin, program, self._loads, self._dyn, v, ydot,
                                     state, rk, self._com, self._cons, self._mass)
            cached = self._cached = (key, bundle)
        return cached[1]

    @staticmethod
    def publish(bundle: _k.SceneBundle, t: float) -> None:
        _k.publish_bundle(bundle, t)

    @staticmethod
    def run_ticks(bundle: _k.SceneBundle, y: np.ndarray, max_step: float, M: np.ndarray,
                  M_slot: np.ndarray, scene_ns: int, until_ns: int, periods: np.ndarray,
                  ticks: np.ndarray, firsts: np.ndarray, stops: np.ndarray,
                  tasks: tuple) -> tuple[int, int, int, int]:
        return _k.run_ticks(bundle, y, max_step, M, M_slot, scene_ns, until_ns, periods, ticks,
                            firsts, stops, tasks)

    @staticmethod
    def derivative(bundle: _k.SceneBundle, t: float) -> float:
        return _k.derivative_bundle(bundle, t)

    @staticmethod
    def before_models(bundle: _k.SceneBundle, t: float) -> None:
        _k.before_models_bundle(bundle, t)

    @staticmethod
    def after_models(bundle: _k.SceneBundle, t: float) -> float:
        return _k.after_models_bundle(bundle, t)

    @staticmethod
    def propagate_rk(bundle: _k.SceneBundle, y: np.ndarray, t0: float, h: float, n: int) -> int:
        return _k.propagate_bundle(bundle, y, t0, h, n, False)
