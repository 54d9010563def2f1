"""Adapters between scene messages and flight-software array messages."""

from __future__ import annotations

from mbsim.compiled.planner import CompiledUpdate, OwnUpdate, set_copy_update
from mbsim.errors import ConfigurationError
from mbsim.fsw.messages import CmdForceInertialMsg, RWSpeedMsg
from mbsim.messages import InertialForceAtSiteMsg, InMsg, MessageGroup, ScalarJointStateMsg
from mbsim.model import Model

__all__ = ["ScalarJointStatesToRWSpeed", "CmdForceInertialToForceAtSite"]


class ScalarJointStatesToRWSpeed(Model):
    """Collects n wheel spin rates from joint messages into one RWSpeedMsg.

    Inputs: ``joint_state_in_msgs[i]`` (ScalarJointStateMsg): wheel i's spin
    rate Omega_i (rad/s), i.e. the hinge's ``state_dot_out_msg``.
    Output: ``rw_speed_out_msg`` (RWSpeedMsg.of(n)): wheel_speeds = Omega (rad/s).
    """

    def __init__(self, n: int, name: str | None = None) -> None:
        super().__init__(name)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigurationError(
                f"{self.name}: n must be a whole number of wheels >= 1, got {n!r}")
        self.joint_state_in_msgs = [InMsg(ScalarJointStateMsg, self, f"joint_state_in_msgs[{i}]")
                                    for i in range(n)]
        self.rw_speed_out_msg = RWSpeedMsg.of(n)(f"{self.name}.rw_speed_out_msg")

    def reset(self, t: float) -> None:
        self._speeds = MessageGroup("state", self.joint_state_in_msgs)
        self.update(t)

    def update(self, t: float) -> None:
        self.rw_speed_out_msg.payload.wheel_speeds[:] = self._speeds.gather()
        self.rw_speed_out_msg.stamp(t)

    def compiled_update(self) -> CompiledUpdate:
        out = self.rw_speed_out_msg
        return set_copy_update(self, copies=[(inp, "state", out, "wheel_speeds", i)
                                             for i, inp in enumerate(self.joint_state_in_msgs)],
                               stamps=[out])


class CmdForceInertialToForceAtSite(Model):
    """A commanded inertial force as the input of a scene inertial force actuator.

    Input: ``cmd_force_in_msg`` (CmdForceInertialMsg): force_request_N (N).
    Output: ``force_out_msg`` (InertialForceAtSiteMsg): force_N (N), for
    ``scene.add_inertial_force_actuator(name, frame).force_in_msg``.
    """

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self.cmd_force_in_msg = InMsg(CmdForceInertialMsg, self, "cmd_force_in_msg")
        self.force_out_msg = InertialForceAtSiteMsg(f"{self.name}.force_out_msg")
        self._own = OwnUpdate(self)  # update runs the kernel, OP_SET_COPY

    def reset(self, t: float) -> None:
        self._own.invalidate()

    def update(self, t: float) -> None:
        self._own(t)

    def compiled_update(self) -> CompiledUpdate:
        return set_copy_update(self, copies=[(self.cmd_force_in_msg, "force_request_N",
                                              self.force_out_msg, "force_N")],
                               stamps=[self.force_out_msg])
