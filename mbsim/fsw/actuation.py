"""Actuation: mapping a body torque command to reaction-wheel motor torques."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mbsim.compiled.interpreter import OP_RW_MOTOR_TORQUE
from mbsim.compiled.planner import CompiledUpdate, OwnUpdate
from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.fsw.messages import ArrayMotorTorqueMsg, CmdTorqueBodyMsg
from mbsim.messages import InMsg, SingleActuatorMsg
from mbsim.model import Model

__all__ = ["RwMotorTorque"]


class RwMotorTorque(Model):
    r"""Reaction-wheel motor torques for a commanded body torque (Basilisk's ``rwMotorTorque``).

    A wheel's motor torque ``u_s,i`` acts on the body as ``-u_s,i g_s,i``, so the
    wheels produce the commanded torque ``L_r`` when ``-[Gs] u_s = L_r``. On
    the control axes ``[C]`` (rows, B components; default the three body axes)
    the minimum-norm solution is::

        u_s = -([C][Gs])^+ [C] L_r,        then  u_s,i <- clip(u_s,i, -u_max,i, u_max,i)

    with ``^+`` the Moore-Penrose pseudo-inverse, computed once here. When
    ``[C][Gs]`` has full row rank this is Basilisk's
    ``[CGs]^T ([CGs][CGs]^T)^-1 [C] (-L_r)``; otherwise it is the least-squares
    torque (Basilisk outputs zero then). Saturation clips each wheel on its own,
    so a saturated command no longer satisfies ``-[Gs] u_s = L_r``.

    Args:
        Gs_B: (3, n) spin axes of the n wheels (columns, B components, unit vectors).
        u_max: largest motor torque (N m), scalar or (n,); ``None``: no saturation.
        control_axes_B: (n_c, 3), 1 <= n_c <= 3 independent rows; default identity.

    Input:
        veh_control_in_msg (CmdTorqueBodyMsg): torque_request_B = L_r (N m).
    Outputs:
        actuator_out_msgs (list of n SingleActuatorMsg): ``input`` = u_s,i (N m),
            one per wheel, to feed the wheels' joint actuators.
        rw_motor_torque_out_msg (ArrayMotorTorqueMsg.of(n)): all u_s (N m).
    """

    def __init__(self, Gs_B: ArrayLike, u_max: ArrayLike | None = None,
                 control_axes_B: ArrayLike | None = None, name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        given = _shape(Gs_B)
        if len(given) != 2 or given[0] != 3 or given[1] == 0:
            raise ConfigurationError(
                f"{owner}: Gs_B must have shape (3, n), one column per wheel, n >= 1; "
                f"got shape {given}")
        n = given[1]
        self.Gs_B = _checks.array(owner, "Gs_B", Gs_B, (3, n))
        if np.any(np.linalg.norm(self.Gs_B, axis=0) == 0):
            raise ConfigurationError(f"{owner}: Gs_B has a zero column (a wheel with no axis)")
        self.n_wheels = n
        self.u_max = (np.full(n, np.inf) if u_max is None
                      else _checks.array(owner, "u_max", u_max, (n,), broadcast=True,
                                         positive=True, allow_inf=True))
        if control_axes_B is None:
            axes = np.eye(3)
        else:
            given = _shape(control_axes_B)
            rows = 1 if len(given) == 1 else (given[0] if len(given) == 2 else 0)
            if not 1 <= rows <= 3:
                raise ConfigurationError(
                    f"{owner}: control_axes_B must have shape (n_c, 3) with 1 <= n_c <= 3, "
                    f"got shape {given}")
            axes = _checks.array(owner, "control_axes_B",
                                 np.reshape(control_axes_B, (rows, -1)) if len(given) == 1
                                 else control_axes_B, (rows, 3))
            if np.linalg.matrix_rank(axes) < axes.shape[0]:
                raise ConfigurationError(
                    f"{owner}: control_axes_B rows must be linearly independent, "
                    f"got {axes.tolist()}")
        self.control_axes_B = axes
        # (n, 3): L_r -> u_s before saturation.
        self.torque_map = -np.linalg.pinv(axes @ self.Gs_B) @ axes

        self.veh_control_in_msg = InMsg(CmdTorqueBodyMsg, owner=self, name="veh_control_in_msg")
        self.actuator_out_msgs = [SingleActuatorMsg(f"{self.name}.actuator_out_msgs[{i}]")
                                  for i in range(n)]
        self.rw_motor_torque_out_msg = ArrayMotorTorqueMsg.of(n)(
            f"{self.name}.rw_motor_torque_out_msg")
        self._own = OwnUpdate(self)  # update runs the kernel, OP_RW_MOTOR_TORQUE

    def reset(self, t: float) -> None:
        self._own.invalidate()

    def update(self, t: float) -> None:
        self._own(t)

    def compiled_update(self) -> CompiledUpdate:
        out = self.rw_motor_torque_out_msg
        cu = CompiledUpdate(OP_RW_MOTOR_TORQUE, self).int(self.n_wheels)
        cu.field(self.veh_control_in_msg, "torque_request_B").field(out, "motor_torque").stamp(out)
        for msg in self.actuator_out_msgs:
            cu.field(msg, "input").stamp(msg)
        return cu.floats(self.torque_map, self.u_max)


def _shape(value: ArrayLike) -> tuple[int, ...]:
    """The array shape of ``value``; () for ragged nested sequences (the check then fails)."""
    try:
        return np.shape(value)
    except ValueError:
        return ()
