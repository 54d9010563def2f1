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

``d tau / dx`` is exact (damping, springs) when the dynamics task is empty and
no frame load acts at the operating point; otherwise it is the central
difference of the assembled ``tau`` (no analytic form of an effect's load
exists in mbsim). ``d tau / du`` of a joint actuator is its gear on its dof;
of a frame load, the central difference of ``J^T w``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from mbsim.actuators import SingleActuator
from mbsim.backends.base import quat_to_dcm
from mbsim.backends.pinocchio_backend import PinocchioBackend
from mbsim.compiled import scene_kernels as _k
from mbsim.errors import UnsupportedFeatureError

if TYPE_CHECKING:
    from mbsim.scene import Scene

__all__ = ["analytic_jacobians"]


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _unsupported(scene: Scene) -> str:
    """Why the analytic method does not cover this scene ('' when it does)."""
    owned = [s.label for s in scene._states]
    if owned:
        return f"model-owned continuous states ({', '.join(owned[:4])})"
    cons = scene._constraints
    if len(cons._lock_v) or np.any(cons._contact):
        return "a joint lock or a joint stop in contact"
    if scene._mass_inputs.active:
        return "time-varying mass properties"
    jt = scene.vehicle.joints
    armed = [jt.names[k] for k, kind in enumerate(jt.type) if kind == "free" and jt.armature[k]]
    if armed:
        return f"armature on the free joint {armed[0]!r}"
    return ""


class _PinState:
    """Mbsim's own Pinocchio model of a scene, at a state in mbsim's convention."""

    def __init__(self, scene: Scene) -> None:
        be = scene.backend
        if not isinstance(be, PinocchioBackend):
            cached = getattr(scene, "_linearization_pin", None)
            if cached is None:
                cached = PinocchioBackend(scene.vehicle)
                scene._linearization_pin = cached  # type: ignore[attr-defined]
            for b in np.flatnonzero((cached.body_mass != be.body_mass)
                                    | np.any(cached.body_com_B != be.body_com_B, axis=1)
                                    | np.any(cached.body_inertia_C_B != be.body_inertia_C_B,
                                             axis=(1, 2))):
                cached.set_body_mass_properties(int(b), *be.body_mass_properties(int(b)))
            be = cached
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


def _applied_forces(scene: Scene, t: float, y: np.ndarray, out: np.ndarray,
                    kinematics: bool = True) -> np.ndarray:
    """``out`` (nv,) = tau + J^T w: every load the scene assembles at ``(t, y)``,
    the dynamics task run first (with ``kinematics``; else at the state last set)."""
    if kinematics:
        scene.y[:] = y
        scene._before_models(t)
        scene._dynamics_sequence.run(t)
    if scene._load_slots.needs_pull:
        scene._load_slots.pull()
    loads = (scene._plan.args or scene._plan.kernel_args()).loads
    _k.assemble_loads(*loads)
    scene.backend.frame_wrench_forces(loads.frame_wrench, out)
    out += loads.tau
    return out


def _load_jacobians(scene: Scene, probe: Any, steps: np.ndarray, u_steps: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(tau0 (nv,), dtau/dx (nv, 2 nv), dtau/du (nv, m))`` at the operating point."""
    nv, t, y0, u0 = scene.nv, probe.t, probe.y0, probe.u0
    m = len(u0)
    tau0 = _applied_forces(scene, t, y0, np.zeros(nv))
    loads = (scene._plan.args or scene._plan.kernel_args()).loads
    dtau_dx = np.zeros((nv, 2 * nv))
    task = bool(scene.dynamics_models)
    if task or np.any(loads.frame_wrench):
        tp, tm = np.zeros(nv), np.zeros(nv)
        for j in range(2 * nv):
            _applied_forces(scene, t, probe.state(j, steps[j]), tp)
            _applied_forces(scene, t, probe.state(j, -steps[j]), tm)
            dtau_dx[:, j] = (tp - tm) / (2 * steps[j])
        _applied_forces(scene, t, y0, np.zeros(nv))  # the kinematics of y0 again
    else:  # joint damping and springs, exactly
        dtau_dx[:, nv:] = -np.diag(loads.damping)
        dtau_dx[loads.stiff_v, loads.stiff_v] -= loads.stiff_k
    dtau_du = np.zeros((nv, m))
    col = 0
    for act, size in probe.inputs.blocks:
        if isinstance(act, SingleActuator) and act.frame is None:
            lo, hi = act.ctrl_range or (-np.inf, np.inf)
            if lo < u0[col] < hi:
                dtau_du[act.dof, col] = float(act.gear)
            col += size
            continue
        tp, tm = np.zeros(nv), np.zeros(nv)
        for j in range(col, col + size):
            du = np.zeros(m)
            du[j] = u_steps[j]
            for sign, out in ((1.0, tp), (-1.0, tm)):
                probe.inputs.write(u0 + sign * du)
                _applied_forces(scene, t, y0, out, kinematics=task)
            probe.inputs.write(u0)
            dtau_du[:, j] = (tp - tm) / (2 * u_steps[j])
        col += size
    return tau0, dtau_dx, dtau_du


def analytic_jacobians(scene: Scene, probe: Any, steps: np.ndarray, u_steps: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``(A (2 nv, 2 nv), B (2 nv, m))`` of ``scene`` at ``probe``'s operating
    point (a :class:`mbsim.linearization._Probe`), without the chart's rotation
    term (see the module docstring; ``steps`` and ``u_steps`` are the central
    differences' for the loads)."""
    reason = _unsupported(scene)
    if reason:
        raise UnsupportedFeatureError(
            f"{scene.name}.linearize(method='analytic') does not cover {reason}; use "
            "method='fd', which differentiates the whole evaluation")
    nq, nv = scene.nq, scene.nv
    tau0, dtau_dx, dtau_du = _load_jacobians(scene, probe, steps, u_steps)
    pstate = _PinState(scene)
    pstate.set(probe.y0[:nq], probe.y0[nq : nq + nv])
    be = pstate.be
    q_pin, v_pin = be._q_pin, be._v_pin
    free = [(int(d), quat_to_dcm(be._quat[int(i)])) for i, d in zip(be._free_quat, be._free_lin)]
    tau_pin = tau0.copy()
    for d, R in free:
        tau_pin[d : d + 3] = R.T @ tau0[d : d + 3]
    d_q, d_v, minv = pin.computeABADerivatives(be.model, be.data, q_pin, v_pin, tau_pin)
    ddq = be.data.ddq
    # Columns: mbsim's coordinates into pin's (the maps of the module docstring).
    dq, dv, mi = d_q.copy(), d_v.copy(), minv.copy()
    for d, R in free:
        lin, rot = slice(d, d + 3), slice(d + 3, d + 6)
        dq[:, lin] = d_q[:, lin] @ R.T
        dq[:, rot] += d_v[:, lin] @ _skew(v_pin[lin]) + minv[:, lin] @ _skew(tau_pin[lin])
        dv[:, lin] = d_v[:, lin] @ R.T
        mi[:, lin] = minv[:, lin] @ R.T
    # Rows: pin's accelerations into mbsim's a_N = R (a_B + omega x v_B).
    for d, R in free:
        lin, rot = slice(d, d + 3), slice(d + 3, d + 6)
        v_B, omega = v_pin[lin], v_pin[rot]
        w = ddq[lin] + np.cross(omega, v_B)
        dq[lin] = R @ dq[lin]
        dq[lin, rot] += R @ (_skew(omega) @ _skew(v_B) - _skew(w))
        dv[lin] = R @ dv[lin]
        dv[lin, lin] += R @ _skew(omega) @ R.T
        dv[lin, rot] -= R @ _skew(v_B)
        mi[lin] = R @ mi[lin]
    n = scene.n_t
    A = np.zeros((n, n))
    A[:nv, nv : 2 * nv] = np.eye(nv)
    A[nv : 2 * nv, :nv] = dq + mi @ dtau_dx[:, :nv]
    A[nv : 2 * nv, nv : 2 * nv] = dv + mi @ dtau_dx[:, nv:]
    B = np.zeros((n, dtau_du.shape[1]))
    B[nv : 2 * nv] = mi @ dtau_du
    return A, B
