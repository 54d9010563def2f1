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
from numba import typeof, types
from numba.experimental import structref

from mbsim.actuators import SingleActuator
from mbsim.backends import _pinocchio_kernels as _pk
from mbsim.backends._pinocchio_kernels import _rotate
from mbsim.backends.fused import no_jit
from mbsim.backends.pinocchio_backend import PinocchioBackend
from mbsim.compiled import scene_kernels as _k
from mbsim.compiled.borrow import borrowed, borrowed_type
from mbsim.compiled.jit import jit, jit_inline
from mbsim.errors import UnsupportedFeatureError
from mbsim.linearization import rotation_chart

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


@jit_inline
def _cols_times(src: np.ndarray, c0: int, K: np.ndarray, out: np.ndarray, o0: int,
                add: bool) -> None:
    """``out[:, o0 : o0 + 3]`` = (or += with ``add``) ``src[:, c0 : c0 + 3] @ K`` (K (3, 3))."""
    for r in range(src.shape[0]):
        a0, a1, a2 = src[r, c0], src[r, c0 + 1], src[r, c0 + 2]
        for k in range(3):
            value = a0 * K[0, k] + a1 * K[1, k] + a2 * K[2, k]
            if add:
                out[r, o0 + k] += value
            else:
                out[r, o0 + k] = value


@jit_inline
def _rows_rotated(R: np.ndarray, M: np.ndarray, d: int) -> None:
    """``M[d : d + 3, :] = R @ M[d : d + 3, :]`` in place (R (3, 3))."""
    for c in range(M.shape[1]):
        a0, a1, a2 = M[d, c], M[d + 1, c], M[d + 2, c]
        for k in range(3):
            M[d + k, c] = R[k, 0] * a0 + R[k, 1] * a1 + R[k, 2] * a2


@jit_inline
def _mat3(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """out (3, 3) = A @ B (out not A or B)."""
    for r in range(3):
        for c in range(3):
            out[r, c] = A[r, 0] * B[0, c] + A[r, 1] * B[1, c] + A[r, 2] * B[2, c]


@jit
def to_mbsim(d_q: np.ndarray, d_v: np.ndarray, minv: np.ndarray, ddq: np.ndarray,
             v_pin: np.ndarray, tau_pin: np.ndarray, quat: np.ndarray, free_quat: np.ndarray,
             free_lin: np.ndarray, dq: np.ndarray, dv: np.ndarray, mi: np.ndarray,
             qacc: np.ndarray) -> None:
    """Pin's ``d_q, d_v, minv`` (nv, nv) and ``ddq`` (nv,) at ``v_pin`` under
    pin's force ``tau_pin`` (nv,) -> mbsim's ``dq, dv, mi`` (d qacc / d
    [x_q, v, tau]) and ``qacc``: the chain rule of the module docstring, per
    free joint (quaternion ``quat[free_quat[i]]``, first dof ``free_lin[i]``).
    Written out in 3-vectors: a matrix product's temporaries and BLAS call
    cost more than its arithmetic at these sizes."""
    dq[:, :] = d_q
    dv[:, :] = d_v
    mi[:, :] = minv
    qacc[:] = ddq
    work = np.empty((7, 3, 3))  # (one allocation: each costs more than its use here)
    R, RT, X, Y, Z, P, Q = work[0], work[1], work[2], work[3], work[4], work[5], work[6]
    vectors = np.empty((3, 3))
    t3, v_B, w = vectors[0], vectors[1], vectors[2]
    for i in range(free_lin.size):
        d = free_lin[i]
        for k in range(3):
            t3[:] = 0.0
            t3[k] = 1.0
            _rotate(quat[free_quat[i]], t3[0], t3[1], t3[2], 1.0, R[:, k])
        for r in range(3):
            for c in range(3):
                RT[r, c] = R[c, r]
        lin, rot = d, d + 3
        v_B[:] = v_pin[lin : lin + 3]
        t3[:] = tau_pin[lin : lin + 3]  # f_B
        # Columns: x_q, v and tau of mbsim into pin's.
        _cross_matrix(v_B, X)
        _cross_matrix(t3, Y)
        _cols_times(d_v, lin, X, dq, rot, True)
        _cols_times(minv, lin, Y, dq, rot, True)
        _cols_times(d_q, lin, RT, dq, lin, False)
        _cols_times(d_v, lin, RT, dv, lin, False)
        _cols_times(minv, lin, RT, mi, lin, False)
        # Rows: a_N = R (a_B + omega x v_B).
        _cross_matrix(v_pin[rot : rot + 3], Y)
        for k in range(3):
            w[k] = ddq[lin + k] + Y[k, 0] * v_B[0] + Y[k, 1] * v_B[1] + Y[k, 2] * v_B[2]
        for k in range(3):
            qacc[lin + k] = R[k, 0] * w[0] + R[k, 1] * w[1] + R[k, 2] * w[2]
        _rows_rotated(R, dq, lin)
        _rows_rotated(R, dv, lin)
        _rows_rotated(R, mi, lin)
        _cross_matrix(w, Z)
        _mat3(Y, X, P)
        P -= Z
        _mat3(R, P, Q)  # R ([omega x][v_B x] - [w x])
        dq[lin : lin + 3, rot : rot + 3] += Q
        _mat3(R, Y, P)
        _mat3(P, RT, Q)  # R [omega x] R^T
        dv[lin : lin + 3, lin : lin + 3] += Q
        _mat3(R, X, Q)
        dv[lin : lin + 3, rot : rot + 3] -= Q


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

#: :func:`_fast_pre`'s outcomes besides READY (pin's call comes next).
READY, MASS_CHANGED, FRAME_LOAD, IN_CONTACT = 0, 1, 2, 3


@structref.register
class AnalyticBundleType(types.StructRef):
    """Numba type of :class:`AnalyticBundle`."""

    def preprocess_fields(self, fields: tuple) -> tuple:
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class AnalyticBundle(structref.StructRefProxy):
    """The ~50 arrays of :class:`FastAnalytic`'s two compiled calls, passed as one
    object (numba unboxes an array argument at ~0.08 us, a structref once).
    Fields: y (the operating state's own copy, which ``loads``' q and v view),
    pre (as :func:`_pin_state`), loads (``assemble_loads``' arguments), post
    (as :func:`_fast_post`), mass (the scene backend's and the private model's
    mass tables), inputs (a placeholder, then a (1,) view of each input's
    message field). Borrowed
    arrays (:mod:`mbsim.compiled.borrow`), kept alive by ``keep_alive``."""


structref.define_boxing(AnalyticBundleType, AnalyticBundle)

_ANALYTIC_FIELDS = ("y", "pre", "loads", "post", "mass", "inputs")


@jit
def _new_analytic_bundle(typ: Any, y: np.ndarray, pre: tuple, loads: tuple,
                         post: tuple, mass: tuple, inputs: tuple) -> AnalyticBundle:
    # (Any: the fields are declared when the bundle is built, which mypy cannot follow.)
    b: Any = structref.new(typ)  # type: ignore[call-arg]
    b.y, b.pre, b.loads, b.post = borrowed(y), borrowed(pre), borrowed(loads), borrowed(post)
    b.mass, b.inputs = borrowed(mass), borrowed(inputs)
    return b


def analytic_bundle(*values: Any) -> AnalyticBundle:
    """An :class:`AnalyticBundle` of the values of its fields, in their order."""
    typ = AnalyticBundleType(fields=[(n, borrowed_type(typeof(v)))
                                     for n, v in zip(_ANALYTIC_FIELDS, values, strict=True)])
    bundle: Any = _new_analytic_bundle(typ, *values)
    bundle.keep_alive = values  # its arrays are borrowed
    return bundle


@jit_inline
def _pin_state(pre: tuple, q: np.ndarray, v: np.ndarray) -> None:
    """Pin's state of (q, v) seen from the co-moving origin (``pre`` = (galilean,
    free_pos, free_vel, the shift's buffers qs, vs, origin, origin_v, then
    ``set_state``'s arguments after q, v))."""
    (galilean, free_pos, free_vel, qs, vs, origin, origin_v, q_pin, v_pin, scalar_q,
     scalar_q0, quat_idx, quat, free_quat, free_lin, omega_x_v) = pre
    if galilean:
        _k.shift_to_origin(q, v, free_pos, free_vel, qs, vs, origin, origin_v)
        _pk.set_state(qs, vs, q_pin, v_pin, scalar_q, scalar_q0, quat_idx, quat, free_quat,
                      free_lin, omega_x_v)
    else:
        _pk.set_state(q, v, q_pin, v_pin, scalar_q, scalar_q0, quat_idx, quat, free_quat,
                      free_lin, omega_x_v)


@jit
def _fast_pre(b: Any, y0: np.ndarray) -> int:
    """The operating state ``y0`` (n_y,) into the bundle and pin's state
    (:func:`_pin_state`), the loads assembled there into pin's ``tau_pin``
    (``post[0]``). Not READY: a joint stop is in contact (IN_CONTACT,
    ``post[-1]`` the scene's contact flags), the scene's mass properties
    are not the private model's (MASS_CHANGED: sync them and call again), or a
    frame wrench acts (FRAME_LOAD: the loads are then not exact)."""
    y, loads = b.y, b.loads
    contact = b.post[-1]
    for i in range(contact.size):
        if contact[i]:
            return IN_CONTACT
    for i in range(y0.size):
        y[i] = y0[i]
    mass, com, inertia, pin_mass, pin_com, pin_inertia = b.mass
    for i in range(mass.size):
        if mass[i] != pin_mass[i]:
            return MASS_CHANGED
        for r in range(3):
            if com[i, r] != pin_com[i, r]:
                return MASS_CHANGED
            for c in range(3):
                if inertia[i, r, c] != pin_inertia[i, r, c]:
                    return MASS_CHANGED
    _pin_state(b.pre, loads.q, loads.v)
    _k.assemble_loads(*loads)
    wrench = loads.frame_wrench
    for i in range(wrench.shape[0]):
        for k in range(6):
            if wrench[i, k] != 0.0:
                return FRAME_LOAD
    pre = b.pre
    forces_to_pin(loads.tau, pre[12], pre[13], pre[14], b.post[0])
    return READY


@jit
def _fast_post(b: Any, A: np.ndarray, B: np.ndarray, f0: np.ndarray, u0: np.ndarray) -> None:
    """``A`` (n_t, n_t) and ``B`` (n_t, m), zeros on entry, ``f0`` (n_t,) and the
    inputs ``u0`` (m,) after pin's ``computeABADerivatives`` (whose outputs
    ``post`` views): :func:`to_mbsim`, the loads' exact Jacobian (damping,
    springs; input ``j`` a joint actuator on ``dof[j]`` with ``gear[j]`` while
    ``lo[j] < u0[j] < hi[j]``) and the chart's term (``rotation_chart``)."""
    (tau_pin, d_q, d_v, minv, ddq, v_pin, dof, gear, lo, hi, rot_v, mi, _) = b.post
    pre, loads = b.pre, b.loads
    v, damping, stiff_v, stiff_k = loads.v, loads.damping, loads.stiff_v, loads.stiff_k
    nv = v.size
    inputs = b.inputs
    m = len(inputs) - 1
    for j in range(m):
        u0[j] = inputs[j + 1][0]
    to_mbsim(d_q, d_v, minv, ddq, v_pin, tau_pin, pre[12], pre[13], pre[14], A[nv:, :nv],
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
    for j in range(m):
        if lo[j] < u0[j] < hi[j]:
            for r in range(nv):
                B[nv + r, j] = mi[r, dof[j]] * gear[j]
    rotation_chart(A, f0, rot_v)


class FastAnalytic:
    """The analytic plant of a scene whose loads are exact, in two compiled calls
    around ``pin.computeABADerivatives``: no dynamics-task models, every input a
    joint actuator, no frame wrench at the operating point (else ``__call__``
    returns None and the general path runs). Valid for one wiring of the scene
    (the :class:`mbsim.linearization.Linearizer` builds it again when that
    changes); its bundle is built again when the scene's kernel arguments are."""

    def __init__(self, scene: Scene, inputs: Any) -> None:
        self.scene = scene
        acts = [act for act, _ in inputs.blocks]
        be = _pin_model(scene)
        jl, nq, nv = scene._layout, scene.nq, scene.nv
        self._pre = (bool(jl.galilean), np.ascontiguousarray(jl.free_pos, dtype=np.int64),
                     np.ascontiguousarray(jl.free_vel, dtype=np.int64), np.zeros(nq),
                     np.zeros(nv), np.zeros(3), np.zeros(3), be._q_pin, be._v_pin, be._scalar_q,
                     be._scalar_q0, np.ascontiguousarray(be._quat_idx, dtype=np.int64),
                     be._quat, be._free_quat, be._free_lin, be._omega_x_v)
        tau_pin = np.zeros(nv)
        # pin returns views of its data's derivatives (the same arrays at every call).
        d_q, d_v, minv = pin.computeABADerivatives(be.model, be.data, be._q_pin, be._v_pin,
                                                   tau_pin)
        self._post = (tau_pin, d_q, d_v, minv, be.data.ddq, be._v_pin,
                      np.array([a.dof for a in acts], dtype=np.int64),
                      np.array([float(a.gear) for a in acts]),
                      np.array([a.ctrl_range[0] if a.ctrl_range else -np.inf for a in acts]),
                      np.array([a.ctrl_range[1] if a.ctrl_range else np.inf for a in acts]),
                      np.ascontiguousarray(scene.manifold.rot_v, dtype=np.int64),
                      np.empty((nv, nv)))  # M^-1 in mbsim's convention (work)
        sb = scene.backend
        self._mass = (sb.body_mass, sb.body_com_B, sb.body_inertia_C_B, be.body_mass,
                      be.body_com_B, be.body_inertia_C_B)
        # (After a placeholder: numba cannot index an empty tuple.)
        self._inputs = (np.zeros(1), *(view.reshape(-1) for view in inputs.views))
        self._call = (be.model, be.data, be._q_pin, be._v_pin, tau_pin)
        n, m = scene.n_t, len(acts)
        self._shapes = ((n, n), (n, m), n, m)  # of A, B, f0, u0
        eqs = scene.vehicle.equalities
        self._has_equalities = any(kind in ("weld", "connect") for kind in eqs.type)
        self._args: Any = None

    @staticmethod
    def applies(scene: Scene, inputs: Any) -> bool:
        """Whether this scene's wiring and ``inputs`` (a port) can take the fast path
        (not under ``NUMBA_DISABLE_JIT=1``: its bundle exists in compiled code only)."""
        return (no_jit() is None and not scene._dynamics_models
                and not _static_unsupported(scene)
                and all(isinstance(a, SingleActuator) and a.frame is None and s == 1
                        for a, s in inputs.blocks))

    def _bundle(self) -> AnalyticBundle:
        """The bundle on the scene's kernel arguments as they are now."""
        plan = self.scene._plan
        args = plan.args or plan.kernel_args()
        if args is not self._args:
            y = np.zeros(self.scene.n_y)
            nq, nv = self.scene.nq, self.scene.nv
            loads = args.loads._replace(q=y[:nq], v=y[nq : nq + nv])
            self._b = analytic_bundle(y, self._pre, loads, (*self._post, args.rows.contact),
                                      self._mass, self._inputs)
            self._args = args
        return self._b

    def __call__(self, y0: np.ndarray) -> tuple[np.ndarray, ...] | None:
        """``(A, B, f0, u0)`` at ``y0`` (n_y,) and the inputs ``u0`` (m,) the scene
        reads, A with the chart's term; None when the loads are not exact or the
        scene's present state is not covered (the general path then runs, or
        raises saying why)."""
        scene = self.scene
        if scene._mass_inputs.active or (self._has_equalities and _dynamic_unsupported(scene)):
            return None
        if scene._load_slots.needs_pull:
            scene._load_slots.pull()
        b = self._bundle()
        status = _fast_pre(b, y0)
        if status == MASS_CHANGED:
            _pin_model(scene)
            status = _fast_pre(b, y0)
        if status != READY:
            return None
        pin.computeABADerivatives(*self._call)
        # (Allocated here: cheaper than numba's allocation and return of them.)
        shape_A, shape_B, n, m = self._shapes
        A, B, f0, u0 = np.zeros(shape_A), np.zeros(shape_B), np.empty(n), np.empty(m)
        _fast_post(b, A, B, f0, u0)
        return A, B, f0, u0
