"""Pinocchio backend, built from MuJoCo's compiled model rather than Pinocchio's MJCF parser.

Why build the tree from ``mjModel``:

- one parser: MuJoCo's compiler has already resolved defaults, angle units,
  orientation specifiers and inertias inferred from geoms and densities, so
  both backends integrate the very same masses and inertia tensors;
- Pinocchio's parser (pin 4.1) silently drops or changes things mbsim needs
  (gravity option, joint-lock equalities, actuators, position limits of the
  free flyer); here nothing is lost, because mbsim reads all of it from the
  :class:`~mbsim.vehicle.VehicleDescription` and applies it as forces;
- the two trees are identical by construction, so the backends can be
  cross-validated to rounding error (``mbsim validate``).

Mapping of MuJoCo's kinematics, reproduced exactly:

- a body with joints j1..jk moves by ``Trans(pos) Rot(quat) J1 ... Jk`` with
  ``Ji = Trans(p_i) Motion_i(q_i - qpos0_i) Trans(-p_i)`` about the joint
  anchor ``p_i``; it becomes a chain of k Pinocchio joints whose intermediate
  links are massless, the body's inertia sitting on the last one;
- a body without joints is welded: its inertia is added to its parent's joint
  (or to the universe, where it only counts in the total mass and CoM);
- free -> JointModelFreeFlyer (MuJoCo ignores body pose and anchor of a free
  body: q is its world pose), ball -> JointModelSpherical, hinge ->
  JointModelR{X,Y,Z} or RevoluteUnaligned, slide -> JointModelP{X,Y,Z} or
  PrismaticUnaligned;
- MuJoCo's joint armature goes into ``model.armature``, which pin 4.1's
  ``aba``, ``crba`` and ``rnea`` all include (checked by the test suite). On a
  free joint's translation MuJoCo's armature opposes the world-frame
  acceleration, pin's the body-frame one; the backend adds the difference.

State mapping (mbsim = MuJoCo layout, see :mod:`mbsim.backends.base`): joint
order and q/v addresses coincide; free and ball quaternions are reordered
w,x,y,z -> x,y,z,w; hinges and slides are shifted by their ``ref``; the free
joint's linear velocity and force are rotated into the body frame, and its
linear acceleration back, ``a_N = R (a_B + omega x v_B)``.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pinocchio as pin

from mbsim.attitude import skew
from mbsim.backends import _pinocchio_kernels as _k
from mbsim.backends.base import MultibodyBackend, quat_to_dcm
from mbsim.backends.fused import no_jit
from mbsim.compiled.jit import entry_point
from mbsim.compiled.layouts import Loads, MassChecks, Publish, Shift
from mbsim.compiled.planner import PythonOnly
from mbsim.compiled.scene_kernels import rk_arrays
from mbsim.dynamic_object import NS_PER_S
from mbsim.errors import UnsupportedFeatureError

__all__ = ["PinocchioBackend"]


def _vector_view(items: list[np.ndarray], width: int, what: str) -> np.ndarray:
    """One (n, width) array over the pin ``std::vector`` whose elements' first
    members are ``items`` (views into pin's memory, one per element).

    Pinocchio keeps oMi, v and fext as contiguous vectors of fixed-size
    elements; reading them through one view replaces n Python-level accesses
    per evaluation. The layout is checked here, once: a Pinocchio that stored
    them otherwise fails loudly at backend construction, never silently.
    """
    addr = [int(x.ctypes.data) for x in items]
    stride = 8 * width
    if any(a != addr[0] + i * stride for i, a in enumerate(addr)):
        raise UnsupportedFeatureError(
            f"Pinocchio {pin.__version__}: {what} is not a contiguous vector of {width} doubles "
            "per element, so this backend cannot read it; use backend='mujoco', or the "
            "Pinocchio it is tested with (4.1)")
    buf = (ctypes.c_double * (len(addr) * width)).from_address(addr[0])
    view = np.ctypeslib.as_array(buf).reshape(len(addr), width)
    first = np.asarray(items[0]).reshape(-1, order="F")
    if not np.array_equal(view[0, : first.size], first):
        raise UnsupportedFeatureError(
            f"Pinocchio {pin.__version__}: {what} element layout not understood, so this backend "
            "cannot read it; use backend='mujoco', or the Pinocchio it is tested with (4.1)")
    return view


_UNIT_AXES = {(1.0, 0.0, 0.0): "X", (0.0, 1.0, 0.0): "Y", (0.0, 0.0, 1.0): "Z"}


def _joint_model(jtype: str, axis: np.ndarray) -> pin.JointModel:
    if jtype == "free":
        return pin.JointModelFreeFlyer()
    if jtype == "ball":
        return pin.JointModelSpherical()
    aligned = _UNIT_AXES.get((float(axis[0]), float(axis[1]), float(axis[2])))
    if jtype == "hinge":
        if aligned:
            return getattr(pin, f"JointModelR{aligned}")()
        return pin.JointModelRevoluteUnaligned(np.array(axis, dtype=float))
    if aligned:
        return getattr(pin, f"JointModelP{aligned}")()
    return pin.JointModelPrismaticUnaligned(np.array(axis, dtype=float))


class PinocchioBackend(MultibodyBackend):
    """Multibody backend on Pinocchio (``forwardKinematics``, ``aba`` with ``fext``)."""

    name = "pinocchio"

    def _build(self) -> None:
        bodies, joints = self.vehicle.bodies, self.vehicle.joints
        model = pin.Model()
        model.gravity = pin.Motion.Zero()
        # pose of each MuJoCo body frame in the frame of the pin joint that carries it
        self._body_joint = np.zeros(self.nbody, dtype=int)
        self._body_R_JB = np.tile(np.eye(3), (self.nbody, 1, 1))
        self._body_p_JB = np.zeros((self.nbody, 3))
        for b in range(1, self.nbody):
            p = bodies.parent[b]
            X = pin.SE3(self._body_R_JB[p], self._body_p_JB[p]) * pin.SE3(
                quat_to_dcm(bodies.quat[b]), bodies.pos[b]
            )
            j = int(self._body_joint[p])
            for k in bodies.joints[b]:
                jtype, anchor = joints.type[k], joints.anchor[k]
                if jtype == "free":
                    placement, X = pin.SE3.Identity(), pin.SE3.Identity()
                else:
                    placement = X * pin.SE3(np.eye(3), anchor)
                    X = pin.SE3(np.eye(3), -anchor)
                j = model.addJoint(j, _joint_model(jtype, joints.axis[k]), placement,
                                   joints.names[k] or f"joint{k}")
                if model.idx_qs[j] != joints.qpos_adr[k] or model.idx_vs[j] != joints.dof_adr[k]:
                    raise UnsupportedFeatureError(
                        f"joint {joints.names[k]!r}: Pinocchio reordered the state, which this "
                        "backend cannot map to mbsim's; use backend='mujoco'")
            self._body_joint[b] = j
            self._body_R_JB[b] = X.rotation
            self._body_p_JB[b] = X.translation
        model.armature = np.array(self.vehicle.mj_model.dof_armature)
        self.model = model
        self._static = np.zeros(4)
        for j in range(model.njoints):
            self._update_joint_inertia(j)
        self.data = model.createData()

        types = joints.type
        quat_joints = [k for k, t in enumerate(types) if t in ("free", "ball")]
        scalar = [k for k, t in enumerate(types) if t in ("hinge", "slide")]
        self._quat_idx = np.array(
            [joints.qpos_adr[k] + (3 if types[k] == "free" else 0) + np.arange(4)
             for k in quat_joints],
            dtype=int,
        ).reshape(-1, 4)
        self._scalar_q = np.ascontiguousarray(joints.qpos_adr[scalar], dtype=np.int64)
        self._scalar_q0 = np.ascontiguousarray(self.vehicle.qpos0[self._scalar_q], dtype=float)
        # Free joints: row in the quaternion table, first translation dof, its armature.
        free = [k for k, t in enumerate(types) if t == "free"]
        self._free_quat = np.array([quat_joints.index(k) for k in free], dtype=np.int64)
        self._free_lin = np.array([joints.dof_adr[k] for k in free], dtype=np.int64)
        self._free_arm = np.array([float(joints.armature[k]) for k in free])
        self._omega_x_v = np.zeros((len(free), 3))  # omega x v_B per free joint
        self._quat = np.zeros((len(quat_joints), 4))  # normalised, w x y z
        self._q_pin = pin.neutral(model)
        self._v_pin = np.zeros(self.nv)
        self._zero_v = np.zeros(self.nv)
        self._tau_pin = np.zeros(self.nv)
        self._qacc = np.zeros(self.nv)
        self._bias = np.zeros(self.nv)
        self._minv = np.zeros((self.nv, self.nv))
        self._fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            self._fext.append(pin.Force.Zero())
        n = model.njoints
        self._oMi = _vector_view([self.data.oMi[j].rotation for j in range(n)], 12, "data.oMi")
        self._vJ = _vector_view([self.data.v[j].vector for j in range(n)], 6, "data.v")
        self._fext_all = _vector_view([self._fext[j].vector for j in range(n)], 6, "fext")
        # centerOfMass's outputs for the whole tree, views into pin's data.
        self._com, self._vcom = self.data.com[0], self.data.vcom[0]
        self._r_C, self._v_C = np.zeros(3), np.zeros(3)

    def _update_joint_inertia(self, j: int) -> None:
        """Sum the inertias of the bodies carried by pin joint j, in its frame."""
        total = pin.Inertia.Zero()
        for b in np.flatnonzero(self._body_joint == j):
            if b == 0:
                continue
            X = pin.SE3(self._body_R_JB[b], self._body_p_JB[b])
            total += X.act(pin.Inertia(self.body_mass[b], self.body_com_B[b],
                                       self.body_inertia_C_B[b]))
        self.model.inertias[j] = total
        if j == 0:
            # aba and centerOfMass skip the universe; system_com adds it back:
            # [mass, mass times CoM (3)].
            self._static[0] = total.mass
            self._static[1:] = total.mass * total.lever

    def _mass_properties_changed(self, body_id: int) -> None:
        self._update_joint_inertia(int(self._body_joint[body_id]))

    def _frames_changed(self) -> None:
        b = self.frame_body
        self._frame_joint = np.ascontiguousarray(self._body_joint[b], dtype=np.int64)
        R_JB = self._body_R_JB[b]
        self._frame_p_JF = self._body_p_JB[b] + np.einsum("fij,fj->fi", R_JB, self.frame_pos_F_B)
        self._frame_R_JF = np.ascontiguousarray(R_JB @ self.frame_dcm_BF)

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        _k.set_state(q, v, self._q_pin, self._v_pin, self._scalar_q, self._scalar_q0,
                     self._quat_idx, self._quat, self._free_quat, self._free_lin, self._omega_x_v)

    def forward_kinematics(self) -> None:
        if not self.nframes:
            return  # aba computes its own kinematics
        pin.forwardKinematics(self.model, self.data, self._q_pin, self._v_pin)
        _k.frames(self._oMi, self._vJ, self._frame_joint, self._frame_p_JF, self._frame_R_JF,
                  self.frame_r_N, self.frame_dcm_NF, self.frame_v_N, self.frame_omega_F)

    def forward_dynamics(self, tau: np.ndarray, frame_wrench_N: np.ndarray) -> np.ndarray:
        # oMi holds the poses of forward_kinematics, at the same state aba uses.
        _k.loads(frame_wrench_N, self._frame_joint, self._frame_p_JF, self._oMi, self._fext_all,
                 tau, self._tau_pin, self._quat, self._free_quat, self._free_lin,
                 self._free_arm, self._omega_x_v)
        ddq = pin.aba(self.model, self.data, self._q_pin, self._v_pin, self._tau_pin, self._fext)
        _k.accelerations(ddq, self._qacc, self._quat, self._free_quat, self._free_lin,
                         self._omega_x_v)
        return self._qacc

    def compiled_scene(self, galilean: bool, shift: Shift, publish: Publish, loads: Loads,
                       com: tuple, constraints: tuple, mass_inputs: MassChecks | None = None
                       ) -> _CompiledScene | PythonOnly:
        if mass_inputs is not None and mass_inputs.bodies.size:
            return PythonOnly("the pinocchio backend's fused scene does not read "
                              "mass_properties_in_msg (the mujoco backend's does)")
        return no_jit() or _CompiledScene(self, galilean, shift, publish, loads, com,
                                          constraints)

    def mass_matrix(self, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty((self.nv, self.nv))
        out[:] = pin.crba(self.model, self.data, self._q_pin)  # upper triangle (pin 3)
        _k.mass_matrix_to_world(out, self._quat, self._free_quat, self._free_lin)
        return out

    def solve_mass_matrix(self, rhs: np.ndarray) -> np.ndarray:
        # pin's O(n) M^-1 (ABA-based, armature included), in mbsim's axes as the
        # mass matrix is: (T M T^T)^-1 = T M^-1 T^T for the orthogonal T.
        minv = self._minv
        minv[:] = pin.computeMinverse(self.model, self.data, self._q_pin)
        _k.mass_matrix_to_world(minv, self._quat, self._free_quat, self._free_lin)
        rhs = np.asarray(rhs, dtype=float).reshape(-1, self.nv)
        return rhs @ minv  # minv is symmetric: row i = M^-1 rhs[i]

    def frame_jacobians(self, frames: np.ndarray, jac: np.ndarray, bias: np.ndarray) -> None:
        # Each pin joint's [v; omega] Jacobian at its origin in world axes, moved
        # to the frame origin, its free joints' linear columns taken to mbsim's
        # world-frame velocity (v_B = R^T v_N). The bias: pin's classical
        # acceleration at the pin acceleration of qacc = 0, a_B = -(omega x v_B).
        model, data, q, v = self.model, self.data, self._q_pin, self._v_pin
        a = np.zeros(self.nv)
        for i, d in enumerate(self._free_lin):
            a[d : d + 3] = -self._omega_x_v[i]
        pin.forwardKinematics(model, data, q, v, a)
        pin.computeJointJacobians(model, data, q)
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for r, f in enumerate(frames):
            j = int(self._frame_joint[f])
            lever = self.frame_r_N[f] - data.oMi[j].translation
            J = pin.getJointJacobian(model, data, j, world)
            jac[r, :3] = J[:3] - skew(lever) @ J[3:]
            jac[r, 3:] = J[3:]
            _k.free_rows_to_world(jac[r].T, self._quat, self._free_quat, self._free_lin)
            acc = pin.getClassicalAcceleration(model, data, j, world)
            omega = pin.getVelocity(model, data, j, world).angular
            bias[r, :3] = (acc.linear + np.cross(acc.angular, lever)
                           + np.cross(omega, np.cross(omega, lever)))
            bias[r, 3:] = acc.angular

    def _to_mbsim_rows(self, x: np.ndarray) -> None:
        """Rotate the free joints' linear rows of x (nv,) into world axes, in place."""
        _k.free_rows_to_world(x.reshape(self.nv, 1), self._quat, self._free_quat, self._free_lin)

    def bias_forces(self) -> np.ndarray:
        # qacc = 0 is the pin acceleration a_B = -(omega x v_B); MuJoCo's armature
        # sees no acceleration there, pin's does (see forward_dynamics).
        a = np.zeros(self.nv)
        for i, d in enumerate(self._free_lin):
            a[d : d + 3] = -self._omega_x_v[i]
        self._bias[:] = pin.rnea(self.model, self.data, self._q_pin, self._v_pin, a)
        for i, d in enumerate(self._free_lin):
            self._bias[d : d + 3] += self._free_arm[i] * self._omega_x_v[i]
        self._to_mbsim_rows(self._bias)
        return self._bias

    def frame_wrench_forces(self, frame_wrench_N: np.ndarray, out: np.ndarray) -> np.ndarray:
        # The wrenches as forward_dynamics hands them to aba (fext, joint axes);
        # rnea at rest, gravity zero, is then -J^T fext alone.
        _k.loads(frame_wrench_N, self._frame_joint, self._frame_p_JF, self._oMi, self._fext_all,
                 self._zero_v, self._tau_pin, self._quat, self._free_quat, self._free_lin,
                 self._free_arm, self._omega_x_v)
        out[:] = pin.rnea(self.model, self.data, self._q_pin, self._zero_v, self._zero_v,
                          self._fext)
        np.negative(out, out=out)
        self._to_mbsim_rows(out)
        return out

    def system_com(self) -> tuple[np.ndarray, np.ndarray]:
        pin.centerOfMass(self.model, self.data, self._q_pin, self._v_pin)
        _k.system_com(self.data.mass[0], self._com, self._vcom, self._static, self._r_C,
                      self._v_C)
        return self._r_C, self._v_C


class _CompiledScene:
    """:class:`~mbsim.backends.fused.FusedScene` on Pinocchio: compiled calls
    around ``pin.forwardKinematics`` and ``pin.aba`` (pin cannot be called from
    compiled code), with every array in one
    :class:`~mbsim.backends._pinocchio_kernels.SceneBundle`. The kernels are
    called through their entry points for the bundle's types
    (:func:`mbsim.compiled.jit.entry_point`): numba's dispatcher would type the
    bundle anew at each call, ~0.7 us, more than most kernels take."""

    # Runge-Kutta steps and the tick loop run in Python around the pin calls.
    propagates_rk = True
    publishes = True
    runs_ticks = True
    tick_loop = "in Python around pin's calls, its arithmetic and the tasks compiled"
    summary = ("two compiled calls per evaluation around pin.forwardKinematics and "
               "one after pin.aba, which only Python can call")

    def __init__(self, be: PinocchioBackend, galilean: bool, shift: Shift, publish: Publish,
                 loads: Loads, com: tuple, constraints: tuple) -> None:
        self._be = be
        active, rows, buffers, minv_rows, tail = constraints
        self._cons = (active, rows, buffers, np.zeros((be.nv, be.nv)), minv_rows, tail)
        self._pre = (galilean, shift, be._q_pin, be._v_pin, be._scalar_q, be._scalar_q0,
                     np.ascontiguousarray(be._quat_idx, dtype=np.int64), be._quat,
                     be._free_quat, be._free_lin, be._omega_x_v)
        frames = (be._oMi, be._vJ, be._frame_joint, be._frame_p_JF, be._frame_R_JF,
                  be.frame_r_N, be.frame_dcm_NF, be.frame_v_N, be.frame_omega_F)
        load_args = (be._frame_joint, be._frame_p_JF, be._oMi, be._fext_all, be._tau_pin,
                     be._quat, be._free_quat, be._free_lin, be._free_arm, be._omega_x_v)
        self._mid = (bool(be.nframes), frames, publish, loads, load_args)
        self._post_head = (be._qacc, be._quat, be._free_quat, be._free_lin, be._omega_x_v)
        # pin's outputs of aba and computeMinverse, read in place (the views are
        # checked to stay views, see _pin_views).
        self._pin_out = _pin_views(be.data)
        self._com = (be._com, be._vcom, be._static, np.zeros(3), np.zeros(3), *com)
        self._kinematics = bool(be.nframes)  # aba computes its own otherwise
        self._call = (be.model, be.data, be._q_pin, be._v_pin, be._tau_pin, be._fext)
        # The last bundle, and the arrays it was built from.
        self._cached: tuple[tuple, _k.SceneBundle] | None = None

    def bundle(self, program: tuple, v: np.ndarray, ydot: np.ndarray, manifold: tuple,
               state: np.ndarray, tableau: tuple, work: tuple) -> _k.SceneBundle:
        key = (program, v, ydot, state, tableau, work)
        cached = self._cached
        if cached is None or any(a is not b for a, b in zip(key, cached[0])):
            K, dy, _, out = work
            rk = rk_arrays(tableau, K, dy, out, manifold)
            b = _k.scene_bundle(self._pre, self._mid,
                                self._post_head + (v, ydot) + self._pin_out, program,
                                self._cons, rk, state, self._com)
            cached = self._cached = (key, b)
            # Each stage's row of K, and ydot: the outputs of an evaluation.
            self._stage_rows = list(K)
            self._ydot = ydot
            t, i = 0.0, 0
            self._before = entry_point(_k.before_kinematics, b)
            self._stage = entry_point(_k.stage_state, b, state, t, t, i)
            self._step_end = entry_point(_k.step_end, b, state, t)
            self._between = entry_point(_k.between, b, t, i)
            self._after = entry_point(_k.after_dynamics, b, t, ydot)
            self._finish = entry_point(_k.finish, b, i, t, ydot)
            self._publish = entry_point(_k.publish, b, t, t)
        return cached[1]

    def publish(self, bundle: _k.SceneBundle, t: float) -> None:
        """A tick's kinematics and CoM: pin.centerOfMass, which computes the
        poses and velocities forwardKinematics does (bit for bit), between
        two compiled calls."""
        model, data, q, v, _, _ = self._call
        self._before(bundle)
        pin.centerOfMass(model, data, q, v)
        self._publish(bundle, data.mass[0], t)

    def propagate_rk(self, bundle: _k.SceneBundle, y: np.ndarray, t0: float, h: float,
                     n: int, current: bool = False) -> int:
        """``n`` Runge-Kutta steps from ``(t0, y)`` in place, each stage's state
        one compiled call (``_k.stage_state``: ``rk_stage_state``, the stage
        arithmetic of every path) and its evaluation :meth:`_evaluate`. With
        ``current``, pin's data and the published kinematics are those of
        ``(t0, y)`` already (a tick's outputs), and the first evaluation reuses
        them. Returns -1, or the evaluations done when one was non-finite (its
        state left in the scene's state)."""
        if not y.flags.c_contiguous:  # the entry points take y as the integrator's arrays
            y_c = np.ascontiguousarray(y)
            done = self.propagate_rk(bundle, y_c, t0, h, n, current)
            y[:] = y_c
            return done
        stage, evaluate, rows = self._stage, self._evaluate, self._stage_rows
        n_eval = 0
        for step in range(n):
            t = t0 + step * h
            for i, k_out in enumerate(rows):
                if current and not n_eval:  # stage 0's state is (t0, y): the scene's
                    ti, what = t, _k.PROGRAM | _k.LOADS
                else:
                    ti, what = stage(bundle, y, t, h, i), _k.ALL
                n_eval += 1
                if not math.isfinite(evaluate(bundle, ti, k_out, what)):
                    return n_eval
            self._step_end(bundle, y, h)
        return -1

    def run_ticks(self, bundle: _k.SceneBundle, y: np.ndarray, max_step: float,
                  M: np.ndarray, M_slot: np.ndarray, scene_ns: int, until_ns: int,
                  periods: np.ndarray, ticks: np.ndarray, firsts: np.ndarray,
                  stops: np.ndarray, tasks: tuple) -> tuple[int, int, int, int]:
        """``mbsim.simulation.Simulation.run`` for one scene and fully compiled
        tasks, as ``_mujoco_kernels.run_ticks`` (its arguments and result; no
        mass inputs here), in Python around the pin calls: per tick one call for
        the interval, :meth:`propagate_rk`, one to accept its end, pin.crba and
        pin.centerOfMass, one for the tick's outputs and the dynamics task, one
        for the tasks due."""
        model, data, q, v, _, _ = self._call
        t = 0.0
        next_interval = entry_point(_k.next_interval, bundle, y, ticks, periods, scene_ns,
                                    max_step)
        accept = entry_point(_k.accept, bundle, y)
        tick_outputs = entry_point(_k.tick_outputs, bundle, M, M_slot, t, t)
        run_tasks = entry_point(_k.run_tasks, tasks, firsts, stops, ticks, periods, scene_ns,
                                t)
        s = len(self._stage_rows)
        n_eval, n_steps = 0, 0
        # As in the MuJoCo loop: the kinematics published at a tick are those
        # of the next interval's first evaluation, not so before the first one.
        current = scene_ns < 0
        while True:
            t_ns, n, h = next_interval(bundle, y, ticks, periods, scene_ns, max_step)
            if t_ns > until_ns:
                return 0, scene_ns, n_eval, n_steps
            t = t_ns / NS_PER_S
            if n:
                done = self.propagate_rk(bundle, y, scene_ns / NS_PER_S, h, n, current)
                if done >= 0:
                    return done, scene_ns, n_eval + done, n_steps
                n_eval += n * s
                n_steps += n
                scene_ns = t_ns
                accept(bundle, y)
                # crba first: centerOfMass leaves the poses the next evaluation reuses.
                pin.crba(model, data, q)
                pin.centerOfMass(model, data, q, v)
                tick_outputs(bundle, M, M_slot, data.mass[0], t)
                current = True
            run_tasks(tasks, firsts, stops, ticks, periods, t_ns, t)

    def derivative(self, bundle: _k.SceneBundle, t: float) -> float:
        self._before(bundle)
        return self._evaluate(bundle, t, self._ydot, _k.ALL)

    def before_models(self, bundle: _k.SceneBundle, t: float) -> None:
        model, data, q, v, _, _ = self._call
        self._before(bundle)
        if self._kinematics:
            pin.forwardKinematics(model, data, q, v)
        self._between(bundle, t, _k.KINEMATICS)

    def after_models(self, bundle: _k.SceneBundle, t: float) -> float:
        return self._evaluate(bundle, t, self._ydot, _k.LOADS)

    def _evaluate(self, bundle: _k.SceneBundle, t: float, out: np.ndarray, what: int
                  ) -> float:
        """The evaluation at the state pin's q, v hold (``_k.before_kinematics``):
        ``what`` says which parts of ``_k.between`` run (ALL: from the
        kinematics on; PROGRAM | LOADS: pin's data and the published
        kinematics are current; LOADS: after the Python models), then pin.aba
        and the rest; ydot also into ``out``. Returns the non-finite checksum."""
        model, data, q, v, tau, fext = self._call
        if what & _k.KINEMATICS and self._kinematics:
            pin.forwardKinematics(model, data, q, v)
        self._between(bundle, t, what)
        pin.aba(model, data, q, v, tau, fext)  # into data.ddq, which the bundle views
        n, checksum = self._after(bundle, t, out)
        if not n:
            return checksum
        # M^-1 at the state aba used (pin's O(n) algorithm), for the active rows.
        pin.computeMinverse(model, data, q)
        return self._finish(bundle, n, t, out)


def _pin_views(data: pin.Data) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Views of pin's ``data.ddq`` (nv,), ``data.Minv`` and ``data.M`` (nv, nv),
    which aba, computeMinverse and crba fill; checked to be views (a Pinocchio
    that copied them would leave the kernels reading stale values; empty ones,
    of a tree without joints, are never read)."""
    views = (data.ddq, data.Minv, data.M)
    again = (data.ddq, data.Minv, data.M)
    if any(a.size and a.ctypes.data != b.ctypes.data for a, b in zip(views, again)):
        raise UnsupportedFeatureError(
            f"Pinocchio {pin.__version__}: data.ddq, data.Minv or data.M is a copy, not a "
            "view, so the fused path cannot read it; use backend='mujoco', or the Pinocchio "
            "it is tested with (4.1)")
    return views
