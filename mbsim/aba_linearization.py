"""The analytic part of :func:`mbsim.linearization.linearize`: Pinocchio's ABA
derivatives mapped to mbsim's state convention, and the loads' Jacobian.

The scene's acceleration is ``qacc = Phi(q, v, tau)``, its forward dynamics
under the generalized force ``tau = tau_joint + J^T w`` of every load it
assembles (actuators, joint damping and springs, the frame wrenches of the
dynamics task's effects), in mbsim's convention. Hence::

    d qacc / dx = dPhi/dx (tau fixed) + M^-1 d tau / dx,    d qacc / du = M^-1 d tau / du

``dPhi/dx`` comes from ``pinocchio.computeABADerivatives`` on the scene's
Pinocchio model (a MuJoCo scene gets one built from the same vehicle). Pin's
free-flyer coordinates differ from mbsim's (:mod:`mbsim.backends.pinocchio_backend`):
with R = R_NB, pin's velocity is ``v_B = R^T v_N``, its force ``f_B = R^T f_N``,
its position perturbation ``R^T dr_N`` (to first order), the rotations agree, and
``a_N = R (a_B + omega x v_B)``. The chain rule through these maps gives, per
free joint, the blocks added below (``[a x]`` the cross-product matrix)::

    d v_B / d theta = [v_B x],   d f_B / d theta = [f_B x],
    d a_N / d theta = R (d a_B / d theta + [omega x][v_B x] - [(a_B + omega x v_B) x])
    d a_N / d v_N = R (d a_B / d v_B R^T + [omega x] R^T),   d a_N / d omega += -R [v_B x]

(The Galilean shift of the scene's backend, :meth:`mbsim.scene.Scene._set_backend_state`,
leaves every acceleration and its derivatives unchanged: the model is evaluated
at the shifted state, as the scene's backend is.)

``d tau / dx`` is exact (damping, springs) when the dynamics task is empty and
no frame load acts at the operating point; otherwise it is the central
difference of the assembled ``tau`` (no analytic form of an effect's load
exists in mbsim). ``d tau / du`` of a joint actuator is its gear on its dof;
of a frame load, the central difference of ``J^T w``.

The exact case with joint actuators as the only inputs runs as two compiled
calls around pin's (:class:`FastAnalytic`); everything else composes the same
kernels from Python (:func:`analytic_jacobians`). Both use a Pinocchio model of
their own (:func:`_pin_model`), so the scene's backend keeps its state.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from mbsim.actuators import SingleActuator
from mbsim.backends import _pinocchio_kernels as _pk
from mbsim.backends._pinocchio_kernels import _rotate
from mbsim.backends.pinocchio_backend import PinocchioBackend
from mbsim.compiled import scene_kernels as _k
from mbsim.compiled.jit import jit
from mbsim.errors import UnsupportedFeatureError

if TYPE_CHECKING:
    from mbsim.scene import Scene

__all__ = ["analytic_jacobians", "FastAnalytic"]


@jit
def _cross_matrix(a: np.ndarray, out: np.ndarray) -> None:
    """out (3, 3) = [a x]."""
    out[0, 0], out[0, 1], out[0, 2] = 0.0, -a[2], a[1]
    out[1, 0], out[1, 1], out[1, 2] = a[2], 0.0, -a[0]
    out[2, 0], out[2, 1], out[2, 2] = -a[1], a[0], 0.0


@jit
def forces_to_pin(tau: np.ndarray, quat: np.ndarray, free_quat: np.ndarray,
                  free_lin: np.ndarray, tau_pin: np.ndarray) -> None:
    """mbsim's generalized force (nv,) -> pin's: a free joint's force into body axes."""
    tau_pin[:] = tau
    for i in range(free_lin.size):
        d = free_lin[i]
        _rotate(quat[free_quat[i]], tau[d], tau[d + 1], tau[d + 2], -1.0, tau_pin[d : d + 3])


@jit
def to_mbsim(d_q: np.ndarray, d_v: np.ndarray, minv: np.ndarray, ddq: np.ndarray,
             v_pin: np.ndarray, tau_pin: np.ndarray, quat: np.ndarray, free_quat: np.ndarray,
             free_lin: np.ndarray, dq: np.ndarray, dv: np.ndarray, mi: np.ndarray,
             qacc: np.ndarray) -> None:
    """Pin's ``d_q, d_v, minv`` (nv, nv) and ``ddq`` (nv,) at ``v_pin`` under
    pin's force ``tau_pin`` (nv,) -> mbsim's ``dq, dv, mi`` (d qacc / d
    [x_q, v, tau]) and ``qacc``: the chain rule of the module docstring, per
    free joint (quaternion ``quat[free_quat[i]]``, first dof ``free_lin[i]``)."""
    dq[:, :] = d_q
    dv[:, :] = d_v
    mi[:, :] = minv
    qacc[:] = ddq
    R, X, Y, Z = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    t3 = np.empty(3)
    for i in range(free_lin.size):
        d = free_lin[i]
        for k in range(3):
            t3[:] = 0.0
            t3[k] = 1.0
            _rotate(quat[free_quat[i]], t3[0], t3[1], t3[2], 1.0, R[:, k])
        lin, rot = slice(d, d + 3), slice(d + 3, d + 6)
        v_B = np.ascontiguousarray(v_pin[lin])
        f_B = np.ascontiguousarray(tau_pin[lin])
        # Columns: x_q, v and tau of mbsim into pin's.
        _cross_matrix(v_B, X)
        _cross_matrix(f_B, Y)
        dq[:, rot] += np.ascontiguousarray(d_v[:, lin]) @ X + np.ascontiguousarray(
            minv[:, lin]) @ Y
        dq[:, lin] = np.ascontiguousarray(d_q[:, lin]) @ R.T
        dv[:, lin] = np.ascontiguousarray(d_v[:, lin]) @ R.T
        mi[:, lin] = np.ascontiguousarray(minv[:, lin]) @ R.T
        # Rows: a_N = R (a_B + omega x v_B).
        omega = np.ascontiguousarray(v_pin[rot])
        _cross_matrix(omega, Y)
        w = ddq[lin] + Y @ v_B
        qacc[lin] = R @ w
        dq[lin, :] = R @ np.ascontiguousarray(dq[lin, :])
        dv[lin, :] = R @ np.ascontiguousarray(dv[lin, :])
        mi[lin, :] = R @ np.ascontiguousarray(mi[lin, :])
        _cross_matrix(w, Z)
        dq[lin, rot] += R @ (Y @ X - Z)
        dv[lin, lin] += R @ Y @ R.T
        dv[lin, rot] -= R @ X


def _unsupported(scene: Scene) -> str:
    """Why the analytic method does not cover this scene ('' when it does)."""
    return _static_unsupported(scene) or _dynamic_unsupported(scene)


def _static_unsupported(scene: Scene) -> str:
    """What of the scene's wiring and vehicle the analytic method does not cover."""
    if scene._states:
        owned = ", ".join(s.label for s in scene._states[:4])
        return f"model-owned continuous states ({owned})"
    if len(scene._constraints._lock_v):
        return "a joint lock"
    jt = scene.vehicle.joints
    if jt.armature.any():
        armed = [jt.names[k] for k, kind in enumerate(jt.type)
                 if kind == "free" and jt.armature[k]]
        if armed:
            return f"armature on the free joint {armed[0]!r}"
    return ""


def _dynamic_unsupported(scene: Scene) -> str:
    """What of the scene's present state the analytic method does not cover."""
    if scene._constraints._contact.any():
        return "a joint stop in contact"
    if scene._mass_inputs.active:
        return "time-varying mass properties"
    eqs = scene.vehicle.equalities
    for i, kind in enumerate(eqs.type):
        handle = scene._equalities.get(i)
        if kind in ("weld", "connect") and (handle.is_active() if handle else eqs.active[i]):
            return f"the active {kind} equality {eqs.names[i] or i!r} (pin's ABA has none)"
    return ""


def _pin_model(scene: Scene) -> PinocchioBackend:
    """The scene's own Pinocchio model for the derivatives: a backend of its
    own (the scene's backend keeps its state), with the scene's current mass
    properties."""
    be, cached = scene.backend, getattr(scene, "_linearization_pin", None)
    if cached is None:
        cached = PinocchioBackend(scene.vehicle)
        scene._linearization_pin = cached  # type: ignore[attr-defined]
    changed = ((cached.body_mass != be.body_mass)
               | (cached.body_com_B != be.body_com_B).any(axis=1)
               | (cached.body_inertia_C_B != be.body_inertia_C_B).any(axis=(1, 2)))
    if changed.any():
        for b in np.flatnonzero(changed):
            cached.set_body_mass_properties(int(b), *be.body_mass_properties(int(b)))
    return cached


class _PinState:
    """Mbsim's own Pinocchio model of a scene, at a state in mbsim's convention."""

    def __init__(self, scene: Scene) -> None:
        be = _pin_model(scene)
        self.be = be
        jl = scene._layout
        self._shift = (jl.free_pos, jl.free_vel) if jl.galilean else None
        self._buffers = (np.zeros(scene.nq), np.zeros(scene.nv), np.zeros(3), np.zeros(3))

    def set(self, q: np.ndarray, v: np.ndarray) -> None:
        """The state ``(q, v)`` seen from the co-moving origin (as the scene's backend
        sees it): Galilean shifts leave every derivative unchanged."""
        if self._shift is not None:
            qs, vs, o, ov = self._buffers
            _k.shift_to_origin(q, v, *self._shift, qs, vs, o, ov)
            q, v = qs, vs
        self.be.set_state(q, v)


def _loads(scene: Scene) -> Any:
    return (scene._plan.args or scene._plan.kernel_args()).loads


def _applied_forces(probe: Any, y: np.ndarray, out: np.ndarray, kinematics: bool = True
                    ) -> np.ndarray:
    """``out`` (nv,) = tau + J^T w: every load the scene assembles at state ``y``
    and the probe's time, the dynamics task run first (with ``kinematics``;
    else at the kinematics last computed)."""
    scene = probe.scene
    if kinematics:
        probe.touched = True
        scene.y[:] = y
        scene._before_models(probe.t)
        scene._dynamics_sequence.run(probe.t)
    if scene._load_slots.needs_pull:
        scene._load_slots.pull()
    loads = _loads(scene)
    _k.assemble_loads(*loads)
    scene.backend.frame_wrench_forces(loads.frame_wrench, out)
    out += loads.tau
    return out


def _load_jacobians(scene: Scene, probe: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(tau0 (nv,), dtau/dx (nv, 2 nv), dtau/du (nv, m))`` at the operating point.

    Without dynamics-task models and frame wrenches at the operating point (a
    wrench is R f in world axes: zero exactly when its input f is, whatever
    the frame's attitude) the loads are the joint actuators, damping and
    springs: assembled at y0 alone, with no kinematics, and differentiated
    exactly. Otherwise every load is differenced."""
    nv, y0, u0 = scene.nv, probe.y0, probe.u0
    m = len(u0)
    loads = _loads(scene)
    scene.y[:] = y0  # assemble_loads reads q and v there (the caller restores it)
    if scene._load_slots.needs_pull:
        scene._load_slots.pull()
    _k.assemble_loads(*loads)
    exact = not scene._dynamics_models and not loads.frame_wrench.any()
    dtau_dx = np.zeros((nv, 2 * nv))
    if exact:
        tau0 = loads.tau.copy()
        dofs = np.arange(nv)
        dtau_dx[dofs, nv + dofs] = -loads.damping
        dtau_dx[loads.stiff_v, loads.stiff_v] -= loads.stiff_k
    else:
        tp, tm, steps = np.zeros(nv), np.zeros(nv), probe.steps
        for j in range(2 * nv):
            _applied_forces(probe, probe.state(j, steps[j]), tp)
            _applied_forces(probe, probe.state(j, -steps[j]), tm)
            dtau_dx[:, j] = (tp - tm) / (2 * steps[j])
        tau0 = _applied_forces(probe, y0, np.zeros(nv))  # and the kinematics of y0 again
    dtau_du = np.zeros((nv, m))
    col = 0
    for act, size in probe.inputs.blocks:
        if isinstance(act, SingleActuator) and act.frame is None:
            lo, hi = act.ctrl_range or (-np.inf, np.inf)
            if lo < u0[col] < hi:
                dtau_du[act.dof, col] = float(act.gear)
            col += size
            continue
        if not probe.touched:  # the frame's kinematics at y0, for its J^T
            _applied_forces(probe, y0, np.zeros(nv))
        tp, tm, u_steps = np.zeros(nv), np.zeros(nv), probe.u_steps
        task = bool(scene.dynamics_models)
        for j in range(col, col + size):
            for sign, out in ((1.0, tp), (-1.0, tm)):
                probe.inputs.set(j, u0[j] + sign * u_steps[j])
                _applied_forces(probe, y0, out, kinematics=task)
            probe.inputs.set(j, u0[j])
            dtau_du[:, j] = (tp - tm) / (2 * u_steps[j])
        col += size
    return tau0, dtau_dx, dtau_du


def analytic_jacobians(scene: Scene, probe: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A (2 nv, 2 nv), B (2 nv, m), f0 (2 nv,))`` of ``scene`` at ``probe``'s
    operating point (a :class:`mbsim.linearization._Probe`), A without the
    chart's rotation term (see the module docstring; the loads' central
    differences take the probe's steps). ``f0 = [v, qacc]`` is the
    forward dynamics under the operating point's loads, from the same ABA."""
    reason = _unsupported(scene)
    if reason:
        raise UnsupportedFeatureError(
            f"{scene.name}.linearize(method='analytic') does not cover {reason}; use "
            "method='fd', which differentiates the whole evaluation")
    nq, nv = scene.nq, scene.nv
    tau0, dtau_dx, dtau_du = _load_jacobians(scene, probe)
    pstate = _PinState(scene)
    pstate.set(probe.y0[:nq], probe.y0[nq : nq + nv])
    be = pstate.be
    q_pin, v_pin = be._q_pin, be._v_pin
    tau_pin = np.empty(nv)
    forces_to_pin(tau0, be._quat, be._free_quat, be._free_lin, tau_pin)
    d_q, d_v, minv = pin.computeABADerivatives(be.model, be.data, q_pin, v_pin, tau_pin)
    n = scene.n_t
    A, B = np.zeros((n, n)), np.zeros((n, dtau_du.shape[1]))
    mi, f0 = np.empty((nv, nv)), np.empty(n)
    to_mbsim(d_q, d_v, minv, be.data.ddq, v_pin, tau_pin, be._quat, be._free_quat, be._free_lin,
             A[nv:, :nv], A[nv:, nv:], mi, f0[nv:])
    dofs = np.arange(nv)
    A[dofs, nv + dofs] = 1.0
    if dtau_dx.any():  # (none: no damping, springs or effects)
        A[nv:] += mi @ dtau_dx
    np.matmul(mi, dtau_du, out=B[nv:])
    f0[:nv] = probe.y0[nq : nq + nv]
    return A, B, f0


# -- the exact case in two compiled calls around pin's ---------------------------------

@jit
def _fast_pre(q: np.ndarray, v: np.ndarray, galilean: bool, free_pos: np.ndarray,
              free_vel: np.ndarray, qs: np.ndarray, vs: np.ndarray, origin: np.ndarray,
              origin_v: np.ndarray, q_pin: np.ndarray, v_pin: np.ndarray, scalar_q: np.ndarray,
              scalar_q0: np.ndarray, quat_idx: np.ndarray, quat: np.ndarray,
              free_quat: np.ndarray, free_lin: np.ndarray, omega_x_v: np.ndarray,
              tau_pin: np.ndarray, *loads: Any) -> bool:
    """Pin's state of (q, v) seen from the co-moving origin (``qs``, ``vs``,
    ``origin``, ``origin_v`` the shift's buffers, then ``set_state``'s arguments
    after q, v), the loads (``assemble_loads``' arguments, q and v those given)
    into ``tau_pin`` in pin's convention. False when a frame wrench acts (the
    loads are then not exact). The arrays one by one: numba types a tuple of
    them in Python, at ~100x an array's cost."""
    if galilean:
        _k.shift_to_origin(q, v, free_pos, free_vel, qs, vs, origin, origin_v)
        _pk.set_state(qs, vs, q_pin, v_pin, scalar_q, scalar_q0, quat_idx, quat, free_quat,
                      free_lin, omega_x_v)
    else:
        _pk.set_state(q, v, q_pin, v_pin, scalar_q, scalar_q0, quat_idx, quat, free_quat,
                      free_lin, omega_x_v)
    _k.assemble_loads(*loads)
    wrench = loads[-1]
    for i in range(wrench.shape[0]):
        for k in range(6):
            if wrench[i, k] != 0.0:
                return False
    forces_to_pin(loads[-2], quat, free_quat, free_lin, tau_pin)
    return True


@jit
def _fast_post(d_q: np.ndarray, d_v: np.ndarray, minv: np.ndarray, ddq: np.ndarray,
               v_pin: np.ndarray, tau_pin: np.ndarray, quat: np.ndarray, free_quat: np.ndarray,
               free_lin: np.ndarray, damping: np.ndarray, stiff_v: np.ndarray,
               stiff_k: np.ndarray, v: np.ndarray, u0: np.ndarray, dof: np.ndarray,
               gear: np.ndarray, lo: np.ndarray, hi: np.ndarray, A: np.ndarray, B: np.ndarray,
               f0: np.ndarray) -> None:
    """A, B, f0 (without the chart's term) from pin's derivatives, the loads'
    exact Jacobian (damping, springs; joint actuator ``j`` on ``dof[j]`` with
    ``gear[j]`` while ``lo[j] < u0[j] < hi[j]``)."""
    nv = v.size
    mi = np.empty((nv, nv))
    to_mbsim(d_q, d_v, minv, ddq, v_pin, tau_pin, quat, free_quat, free_lin, A[nv:, :nv],
             A[nv:, nv:], mi, f0[nv:])
    for i in range(nv):
        A[i, nv + i] = 1.0
        f0[i] = v[i]
    for c in range(nv):  # d tau / d v = -diag(damping)
        if damping[c] != 0.0:
            for r in range(nv):
                A[nv + r, nv + c] -= mi[r, c] * damping[c]
    for s in range(stiff_v.size):  # d tau / d q = -k on the spring's dof
        c = stiff_v[s]
        for r in range(nv):
            A[nv + r, c] -= mi[r, c] * stiff_k[s]
    for j in range(u0.size):
        if lo[j] < u0[j] < hi[j]:
            for r in range(nv):
                B[nv + r, j] = mi[r, dof[j]] * gear[j]


class FastAnalytic:
    """The analytic plant of a scene whose loads are exact, in two compiled calls
    around ``pin.computeABADerivatives``: no dynamics-task models, every input a
    joint actuator, no frame wrench at the operating point (else ``__call__``
    returns None and the general path runs). Valid for one wiring of the scene
    (the :class:`mbsim.linearization.Linearizer` builds it again when that changes)."""

    def __init__(self, scene: Scene, inputs: Any) -> None:
        self.scene = scene
        acts = [act for act, _ in inputs.blocks]
        self._dof = np.array([a.dof for a in acts], dtype=np.int64)
        self._gear = np.array([float(a.gear) for a in acts])
        self._lo = np.array([a.ctrl_range[0] if a.ctrl_range else -np.inf for a in acts])
        self._hi = np.array([a.ctrl_range[1] if a.ctrl_range else np.inf for a in acts])
        jl, nq, nv = scene._layout, scene.nq, scene.nv
        self._free = (bool(jl.galilean), np.ascontiguousarray(jl.free_pos, dtype=np.int64),
                      np.ascontiguousarray(jl.free_vel, dtype=np.int64))
        self._shifted = (np.zeros(nq), np.zeros(nv), np.zeros(3), np.zeros(3))
        self._tau_pin = np.zeros(nv)
        self._quat_idx = np.ascontiguousarray(_pin_model(scene)._quat_idx, dtype=np.int64)

    @staticmethod
    def applies(scene: Scene, inputs: Any) -> bool:
        """Whether this scene's wiring and ``inputs`` (a port) can take the fast path."""
        return (not scene._dynamics_models and not _static_unsupported(scene)
                and all(isinstance(a, SingleActuator) and a.frame is None and s == 1
                        for a, s in inputs.blocks))

    def __call__(self, y0: np.ndarray, u0: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(A, B, f0)`` at ``y0`` (n_y,) and the inputs ``u0`` (m,) the scene
        reads, A without the chart's term; None when the loads are not exact."""
        scene = self.scene
        if _dynamic_unsupported(scene):
            return None  # (the general path raises, saying why)
        be = _pin_model(scene)
        nq, nv = scene.nq, scene.nv
        q, v = y0[:nq], y0[nq : nq + nv]
        if scene._load_slots.needs_pull:
            scene._load_slots.pull()
        loads = _loads(scene)._replace(q=q, v=v)
        if not _fast_pre(q, v, *self._free, *self._shifted, be._q_pin, be._v_pin, be._scalar_q,
                         be._scalar_q0, self._quat_idx, be._quat, be._free_quat, be._free_lin,
                         be._omega_x_v, self._tau_pin, *loads):
            return None
        d_q, d_v, minv = pin.computeABADerivatives(be.model, be.data, be._q_pin, be._v_pin,
                                                   self._tau_pin)
        n = scene.n_t
        A, B, f0 = np.zeros((n, n)), np.zeros((n, len(u0))), np.empty(n)
        _fast_post(d_q, d_v, minv, be.data.ddq, be._v_pin, self._tau_pin, be._quat,
                   be._free_quat, be._free_lin, loads.damping, loads.stiff_v, loads.stiff_k, v,
                   u0, self._dof, self._gear, self._lo, self._hi, A, B, f0)
        return A, B, f0
