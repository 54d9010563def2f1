"""A joint PID written as a user's Python model, for the "PID in Python" rows.

mbsim's own :class:`mbsim.fsw.JointPID` has its arithmetic in a kernel (its
``update`` runs it); these rows measure instead what a model written in Python
costs in a scene's dynamics task, against Basilisk's ``PythonJointPID``
(bsk_panels.py). The law is JointPID's, term by term and in its order of
operations, with its integral a continuous state of the scene, so a run gives
the compiled JointPID's result bit for bit::

    e = desired - measured,   u = K_p e + K_d (desired_dot - measured_dot) + K_i integral(e dt)
"""

from __future__ import annotations

from mbsim.messages import InMsg, ScalarJointStateMsg, SingleActuatorMsg, wiring_version
from mbsim.model import Model


class PythonJointPID(Model):
    """JointPID's constructor, inputs and output (no output limit), in Python."""

    def __init__(self, K_p: float = 0.0, K_d: float = 0.0, K_i: float = 0.0,
                 name: str | None = None) -> None:
        super().__init__(name)
        self.K_p, self.K_d, self.K_i = K_p, K_d, K_i
        self.desired_in_msg = InMsg(ScalarJointStateMsg, owner=self, name="desired_in_msg")
        self.desired_dot_in_msg = InMsg(ScalarJointStateMsg, owner=self, name="desired_dot_in_msg")
        self.measured_in_msg = InMsg(ScalarJointStateMsg, owner=self, name="measured_in_msg")
        self.measured_dot_in_msg = InMsg(ScalarJointStateMsg, owner=self,
                                         name="measured_dot_in_msg")
        self.output_out_msg = SingleActuatorMsg(f"{self.name}.output_out_msg")
        self._integral = self.register_state("integral", ())
        self._wiring = -1

    def update(self, t: float) -> None:
        if self._wiring != wiring_version():
            # The payloads are views of the writers' arrays: resolved once per wiring,
            # as a careful user would (the model JointPID's Python update was before).
            self._inputs = tuple(inp.read().state for inp in (
                self.desired_in_msg, self.desired_dot_in_msg, self.measured_in_msg,
                self.measured_dot_in_msg))
            self._wiring = wiring_version()
        desired, desired_dot, measured, measured_dot = self._inputs
        e = float(desired) - float(measured)
        e_dot = float(desired_dot) - float(measured_dot)
        self._integral.derivative[()] = e
        u = self.K_p * e + self.K_d * e_dot + self.K_i * float(self._integral.value)
        self.output_out_msg.payload.input[()] = u
        self.output_out_msg.stamp(t)
