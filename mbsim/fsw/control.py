"""Feedback control: MRP attitude feedback and a joint PID controller.

Both controllers have an integral term, and both integrate it for real,
wherever they run (Basilisk's joint PID never integrates). Two modes:

* **continuous** — the integral is a model-owned continuous state
  (:meth:`mbsim.model.Model.register_state`) integrated by the dynamic
  object's integrator together with the multibody state. This is the mode for
  a model in a dynamics task, where ``update`` runs at every derivative
  evaluation (stage times of a Runge-Kutta step, rejected adaptive steps), so
  "time since the last call" means nothing there.
* **discrete** — the integral is advanced in ``update`` with the time since
  the previous update: the task's own period in a fixed-rate task.

``continuous_integral`` chooses: ``None`` (default) detects the mode at
``reset``: continuous if a dynamic object bound the state into its state
vector (the model is in its dynamics task), else discrete. ``True`` demands a
dynamics task (``reset`` raises otherwise); ``False`` always integrates
discretely and registers no state.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim.arena import ArenaSlot
from mbsim.compiled.interpreter import OP_JOINT_PID, OP_MRP_FEEDBACK
from mbsim.compiled.planner import CompiledUpdate, OwnUpdate
from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.fsw.messages import (
    AttGuidMsg,
    CmdTorqueBodyMsg,
    RWArrayConfigMsg,
    RWAvailabilityMsg,
    RWSpeedMsg,
    VehicleConfigMsg,
)
from mbsim.messages import InMsg, ScalarJointStateMsg, SingleActuatorMsg
from mbsim.model import ContinuousState, Model

__all__ = ["JointPID", "MrpFeedback"]


def _check_flag(owner: str, value: bool | None) -> bool | None:
    if value is not None and not isinstance(value, bool):
        raise ConfigurationError(
            f"{owner}: continuous_integral must be True, False or None, got {value!r}")
    return value


def _bound_state(model: Model, state: ContinuousState | None,
                 requested: bool | None) -> ContinuousState | None:
    """``state`` if a dynamic object integrates it (continuous mode), else None.

    See the module docstring; ``requested`` is the model's ``continuous_integral``.
    """
    if state is None:
        return None
    bound = state.is_bound
    if requested and not bound:
        raise ConfigurationError(
            f"{model.name}: continuous_integral=True needs the model in a dynamic object's "
            f"dynamics task (obj.add_model_to_dynamics_task); in a fixed-rate task use "
            f"continuous_integral=None or False")
    return state if bound else None


class MrpFeedback(Model):
    r"""MRP attitude feedback control, Basilisk's ``mrpFeedback`` (AMSS Example 8.14).

    The law, term by term as Basilisk evaluates it (all vectors in B; omega =
    omega_BN_B = omega_BR_B + omega_RN_B from the guidance message)::

        z    = int_sigma + [I] omega_BR_B                      if Ki > 0, else 0
        int_sigma = K * integral(sigma_BR dt),  clamped per axis to +-integral_limit
        h_s,i = Js_i (g_s,i . omega + Omega_i)                 (available wheels only)
        L_r  = -( K sigma_BR + P omega_BR_B + P Ki z
                  - [w x] ([I] omega + [Gs] h_s)
                  + [I] (omega x omega_RN_B - domega_RN_B)
                  + L )
        w    = omega_RN_B + Ki z   (control_law_type 0)   or   omega   (type 1)

    ``L_r`` is the control torque onto the body (N m); ``L`` is a known external
    torque (``known_torque_B``, N m, B). Basilisk's delta_omega_0 is zero, as there.
    Gains (public attributes): ``K`` (N m), ``P`` (N m s), ``Ki`` (1/(kg m^2),
    so that ``Ki z`` is a rate; ``Ki <= 0`` disables the integral term, as in
    Basilisk, whose default is ``Ki = -1``), ``integral_limit`` (N m s, per axis
    of ``int_sigma``; default: no limit, where Basilisk's default 0 would
    silently null the integral).

    The integral (see the module docstring): in a fixed-rate task,
    ``int_sigma += K dt sigma_BR(t)`` with dt the time since the previous update
    (Basilisk's rectangle rule; the first update adds nothing). Basilisk also
    adds nothing at the *second* update when the first one is at t = 0 (its
    "no prior time" flag is the time 0); here every interval counts. In a
    dynamics task, ``int_sigma`` is a continuous state with derivative
    ``K sigma_BR``, frozen per axis while it is at the limit and pushing
    outward.

    Inertia ``[I]`` (kg m^2, about the centre of mass, B components): from the
    constructor's ``I_sc_B`` or from ``veh_config_in_msg`` (exactly one of
    them). The messages are read at every update, not only at reset as in
    Basilisk, so a model of a deploying vehicle can update them.

    Inputs:
        guid_in_msg (AttGuidMsg): tracking error and reference motion.
        veh_config_in_msg (VehicleConfigMsg, optional): I_sc_B.
        rw_params_in_msg (RWArrayConfigMsg family, optional): Gs_B, Js.
        rw_speeds_in_msg (RWSpeedMsg family, optional): Omega (rad/s); linked
            together with rw_params_in_msg, same wheel count.
        rw_avail_in_msg (RWAvailabilityMsg family, optional): 0 = wheel used.
    Outputs:
        cmd_torque_out_msg (CmdTorqueBodyMsg): torque_request_B = L_r.
        int_feedback_torque_out_msg (CmdTorqueBodyMsg): -P Ki z, the integral
            feedback part.
    """

    def __init__(self, K: float, P: float, Ki: float = -1.0, integral_limit: float = math.inf,
                 I_sc_B: ArrayLike | None = None, known_torque_B: ArrayLike = (0.0, 0.0, 0.0),
                 control_law_type: int = 0, continuous_integral: bool | None = None,
                 name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        self.K = _checks.scalar(owner, "K", K, nonnegative=True)
        self.P = _checks.scalar(owner, "P", P, nonnegative=True)
        self.Ki = _checks.scalar(owner, "Ki", Ki)
        self.integral_limit = _checks.scalar(owner, "integral_limit", integral_limit,
                                             nonnegative=True, allow_inf=True)
        self.I_sc_B = None if I_sc_B is None else _inertia(owner, "I_sc_B", I_sc_B)
        self.known_torque_B = _checks.array(owner, "known_torque_B", known_torque_B, (3,))
        if control_law_type not in (0, 1) or isinstance(control_law_type, bool):
            raise ConfigurationError(
                f"{owner}: control_law_type must be 0 or 1, got {control_law_type!r}")
        self.control_law_type = int(control_law_type)
        self.continuous_integral = _check_flag(owner, continuous_integral)

        self.guid_in_msg = InMsg(AttGuidMsg, owner=self, name="guid_in_msg")
        self.veh_config_in_msg = InMsg(VehicleConfigMsg, owner=self, name="veh_config_in_msg",
                                       optional=True)
        self.rw_params_in_msg = InMsg(RWArrayConfigMsg, owner=self, name="rw_params_in_msg",
                                      optional=True)
        self.rw_speeds_in_msg = InMsg(RWSpeedMsg, owner=self, name="rw_speeds_in_msg",
                                      optional=True)
        self.rw_avail_in_msg = InMsg(RWAvailabilityMsg, owner=self, name="rw_avail_in_msg",
                                     optional=True)
        self.cmd_torque_out_msg = CmdTorqueBodyMsg(f"{self.name}.cmd_torque_out_msg")
        self.int_feedback_torque_out_msg = CmdTorqueBodyMsg(
            f"{self.name}.int_feedback_torque_out_msg")

        self._state: ContinuousState | None = None
        if continuous_integral is not False:
            self._state = self.register_state("int_sigma", 3)
        self._continuous = False
        # int_sigma (unclamped) in discrete mode, addressed by the kernel like
        # the state's views (int_sigma and its rate) that replace both at reset
        # in continuous mode.
        self._discrete = np.zeros(3)
        self._x: np.ndarray = self._discrete
        self._dx: np.ndarray = self._discrete  # no rate in discrete mode: never written
        self._t_prior = ArenaSlot(1)  # time of the last update (s); NaN before the first
        self._n_rw = 0
        self._own = OwnUpdate(self)  # update runs the kernel, OP_MRP_FEEDBACK

    @property
    def int_sigma(self) -> np.ndarray:
        """K * integral(sigma_BR dt) (N m s), clamped to +-integral_limit, shape (3,)."""
        return np.clip(self._x, -self.integral_limit, self.integral_limit)

    def reset(self, t: float) -> None:
        if self.veh_config_in_msg.is_linked() == (self.I_sc_B is not None):
            raise ConfigurationError(
                f"{self.name}: give the inertia either as I_sc_B or through veh_config_in_msg, "
                f"exactly one of them (I_sc_B given: {self.I_sc_B is not None}, "
                f"veh_config_in_msg linked: {self.veh_config_in_msg.is_linked()})")
        params, speeds = self.rw_params_in_msg, self.rw_speeds_in_msg
        if params.is_linked() != speeds.is_linked():
            raise ConfigurationError(
                f"{self.name}: rw_params_in_msg and rw_speeds_in_msg must be linked together "
                f"(rw_params_in_msg linked: {params.is_linked()}, "
                f"rw_speeds_in_msg linked: {speeds.is_linked()})")
        n = _wheel_count(params)
        for inp in (speeds, self.rw_avail_in_msg):
            if inp.is_linked() and _wheel_count(inp) != n:
                raise ConfigurationError(
                    f"{self.name}: {inp.name} carries {_wheel_count(inp)} wheels, "
                    f"rw_params_in_msg {n}")
        self._n_rw = n
        bound = _bound_state(self, self._state, self.continuous_integral)
        self._continuous = bound is not None
        if bound is not None:
            self._x, self._dx = bound.value, bound.derivative
        else:
            self._x = self._dx = self._discrete
            self._x[:] = 0.0
        self._t_prior.values[0] = math.nan
        self._own.invalidate()

    def update(self, t: float) -> None:
        self._own(t)

    def compiled_update(self) -> CompiledUpdate:
        """The update, in every mode (see :mod:`mbsim.compiled`)."""
        guid, veh = self.guid_in_msg, self.veh_config_in_msg
        cu = CompiledUpdate(OP_MRP_FEEDBACK, self)
        for name in ("sigma_BR", "omega_BR_B", "omega_RN_B", "domega_RN_B"):
            cu.field(guid, name)
        if self.I_sc_B is not None:
            cu.int(-1)
        else:
            cu.field(veh, "I_sc_B")
        cu.int(self._n_rw)
        if self._n_rw:
            rw = self.rw_params_in_msg
            cu.field(rw, "Gs_B").field(rw, "Js").field(self.rw_speeds_in_msg, "wheel_speeds")
            avail = self.rw_avail_in_msg
            if avail.is_linked():
                cu.field(avail, "wheel_availability")
            else:
                cu.int(-1)
        else:
            cu.int(-1, -1, -1, -1)
        cmd, fb = self.cmd_torque_out_msg, self.int_feedback_torque_out_msg
        cu.field(cmd, "torque_request_B").stamp(cmd)
        cu.field(fb, "torque_request_B").stamp(fb).slot(self._t_prior)
        # int_sigma and its rate by address: the model's own array, or the dynamic
        # object's state vectors (rebound only at reset, which rebuilds programs).
        cu.int(self._x.ctypes.data, self._dx.ctypes.data, int(self._continuous))
        cu.keep.extend((self._x, self._dx))
        cu.floats(self.K, self.P, self.Ki, self.control_law_type, self.known_torque_B,
                  self.integral_limit)
        if self.I_sc_B is not None:
            cu.floats(self.I_sc_B)
        return cu

    def state_dict(self) -> dict[str, Any]:
        # In continuous mode int_sigma is part of the dynamic object's state instead.
        return {"int_sigma": None if self._continuous else self._x.copy(),
                "t_prior": None if math.isnan(self._t_prior.values[0])
                else float(self._t_prior.values[0])}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["int_sigma"] is not None:
            self._x[:] = state["int_sigma"]
        t_prior = state["t_prior"]
        self._t_prior.values[0] = math.nan if t_prior is None else t_prior


def _wheel_count(inp: InMsg) -> int:
    """The wheel count of a sized-family input (its source's ``n``; 0 when unlinked)."""
    return int(getattr(type(inp.source), "n", 0))


def _inertia(owner: str, name: str, value: ArrayLike) -> np.ndarray:
    inertia = _checks.array(owner, name, value, (3, 3))
    if not np.allclose(inertia, inertia.T, rtol=1e-12, atol=0.0):
        raise ConfigurationError(f"{owner}: {name} must be symmetric, got {inertia.tolist()}")
    if not np.all(np.linalg.eigvalsh(inertia) > 0):
        raise ConfigurationError(
            f"{owner}: {name} must be positive definite, got {inertia.tolist()}")
    return inertia


class JointPID(Model):
    r"""PID control of a scalar joint (the paper's ``PIDController``, Listing 3).

    ::

        e = desired - measured,   e_dot = desired_dot - measured_dot
        u = K_p e + K_d e_dot + K_i integral(e dt),   clamped to +-max_output if given

    Units: rad or m for the joint coordinate, u in N m (hinge) or N (slide);
    K_p in N m/rad, K_d in N m s/rad, K_i in N m/(rad s) (or the slide analogues).

    The integral (see the module docstring): in a dynamics task it is the
    continuous state ``integral`` with derivative ``e``, so it is integrated
    at the integrator's order at every substep; in a fixed-rate task it is
    advanced at each update by the trapezoidal rule over the time since the
    previous update, ``I += (e + e_prev) dt / 2``. Both start from 0.

    Inputs (ScalarJointStateMsg, ``state``):
        desired_in_msg, desired_dot_in_msg, measured_in_msg, measured_dot_in_msg.
    Output:
        output_out_msg (SingleActuatorMsg): ``input`` = u.
    """

    def __init__(self, K_p: float = 0.0, K_d: float = 0.0, K_i: float = 0.0,
                 max_output: float | None = None, continuous_integral: bool | None = None,
                 name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        self.K_p = _checks.scalar(owner, "K_p", K_p, nonnegative=True)
        self.K_d = _checks.scalar(owner, "K_d", K_d, nonnegative=True)
        self.K_i = _checks.scalar(owner, "K_i", K_i, nonnegative=True)
        self.max_output = (None if max_output is None
                           else _checks.scalar(owner, "max_output", max_output, positive=True))
        self.continuous_integral = _check_flag(owner, continuous_integral)

        self.desired_in_msg = InMsg(ScalarJointStateMsg, owner=self, name="desired_in_msg")
        self.desired_dot_in_msg = InMsg(ScalarJointStateMsg, owner=self, name="desired_dot_in_msg")
        self.measured_in_msg = InMsg(ScalarJointStateMsg, owner=self, name="measured_in_msg")
        self.measured_dot_in_msg = InMsg(ScalarJointStateMsg, owner=self,
                                         name="measured_dot_in_msg")
        self.output_out_msg = SingleActuatorMsg(f"{self.name}.output_out_msg")

        self._state: ContinuousState | None = None
        if continuous_integral is not False:
            self._state = self.register_state("integral", ())
        self._continuous = False
        # Discrete mode: the integral (rad s or m s), then the previous update's
        # time (s; NaN: none yet) and error, addressed by the kernel like the
        # state's views (the integral and its rate) that replace the integral
        # at reset in continuous mode.
        self._discrete = np.array([0.0, math.nan, 0.0])
        self._prev = self._discrete[1:]
        self._x: np.ndarray = self._discrete[0:1].reshape(())
        self._dx: np.ndarray = self._x  # no rate in discrete mode: never written
        self._own = OwnUpdate(self)  # update runs the kernel, OP_JOINT_PID

    @property
    def integral(self) -> float:
        """The current integral of the error, integral(e dt) (rad s or m s)."""
        return float(self._x)

    def reset(self, t: float) -> None:
        bound = _bound_state(self, self._state, self.continuous_integral)
        self._continuous = bound is not None
        if bound is not None:
            self._x, self._dx = bound.value, bound.derivative
        else:
            self._x = self._dx = self._discrete[0:1].reshape(())
            self._x[()] = 0.0
        self._prev[:] = (math.nan, 0.0)
        self._own.invalidate()

    def update(self, t: float) -> None:
        self._own(t)

    def compiled_update(self) -> CompiledUpdate:
        """The update, in either mode (see :mod:`mbsim.compiled`)."""
        cu = CompiledUpdate(OP_JOINT_PID, self)
        for inp in (self.desired_in_msg, self.desired_dot_in_msg, self.measured_in_msg,
                    self.measured_dot_in_msg):
            cu.field(inp, "state")
        out = self.output_out_msg
        cu.field(out, "input").stamp(out)
        # The integral and its rate by address: the model's own array, or the dynamic
        # object's state vectors (rebound only at reset, which rebuilds programs).
        cu.int(self._x.ctypes.data, self._dx.ctypes.data,
               0 if self._continuous else self._prev.ctypes.data)
        cu.keep.extend((self._x, self._dx, self._prev))
        return cu.floats(self.K_p, self.K_d, self.K_i,
                         math.inf if self.max_output is None else self.max_output)

    def state_dict(self) -> dict[str, Any]:
        # In continuous mode the integral is part of the dynamic object's state instead.
        t_prev, e_prev = self._prev.tolist()
        return {"integral": None if self._continuous else float(self._x),
                "t_prev": None if math.isnan(t_prev) else t_prev, "e_prev": e_prev}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["integral"] is not None:
            self._x[()] = state["integral"]
        t_prev = state["t_prev"]
        self._prev[:] = (math.nan if t_prev is None else t_prev, state["e_prev"])
