"""Adapters between scene messages and flight-software array messages."""

from __future__ import annotations

from mbsim.compiled.planner import CompiledUpdate, set_copy_update
from mbsim.errors import ConfigurationError
from mbsim.fsw.messages import RWSpeedMsg
from mbsim.messages import InMsg, MessageGroup, ScalarJointStateMsg
from mbsim.model import Model

__all__ = ["ScalarJointStatesToRWSpeed"]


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
