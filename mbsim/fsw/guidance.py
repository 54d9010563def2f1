"""Guidance: reference attitudes and the attitude tracking error."""

from __future__ import annotations

from numpy.typing import ArrayLike

from mbsim.attitude import mrp_shadow
from mbsim.compiled.interpreter import OP_ATTITUDE_ERROR
from mbsim.compiled.planner import CompiledUpdate, OwnUpdate, set_copy_update
from mbsim.fsw import _checks
from mbsim.fsw.messages import AttGuidMsg, AttRefMsg, NavAttMsg
from mbsim.messages import InMsg
from mbsim.model import Model

__all__ = ["InertialPointing", "AttitudeTrackingError"]


class InertialPointing(Model):
    """A constant inertial reference attitude (Basilisk's ``inertial3D``).

    Writes ``sigma_RN`` (the constructor value, mapped to |sigma| <= 1) with
    ``omega_RN_N = domega_RN_N = 0``, at reset and at every update.

    Output:
        att_ref_out_msg (AttRefMsg).
    """

    def __init__(self, sigma_RN: ArrayLike = (0.0, 0.0, 0.0), name: str | None = None) -> None:
        super().__init__(name)
        self.sigma_RN = mrp_shadow(_checks.array(self.name, "sigma_RN", sigma_RN, (3,)))
        self.att_ref_out_msg = AttRefMsg(f"{self.name}.att_ref_out_msg")

    def reset(self, t: float) -> None:
        self.update(t)

    def update(self, t: float) -> None:
        ref = self.att_ref_out_msg.payload
        ref.sigma_RN[:] = self.sigma_RN
        ref.omega_RN_N[:] = 0.0
        ref.domega_RN_N[:] = 0.0
        self.att_ref_out_msg.stamp(t)

    def compiled_update(self) -> CompiledUpdate:
        out = self.att_ref_out_msg
        return set_copy_update(self, sets=[(out, "sigma_RN", self.sigma_RN),
                                           (out, "omega_RN_N", 0.0), (out, "domega_RN_N", 0.0)],
                               stamps=[out])


class AttitudeTrackingError(Model):
    """Attitude tracking error of B relative to R (Basilisk's ``attTrackingError``).

    With R0 the reference of the input message and ``sigma_R0R`` a constant
    offset of the corrected reference R relative to R0 ([RN] = [RR0][R0N])::

        sigma_RN    = add_mrp(sigma_R0N, -sigma_R0R)
        sigma_BR    = sub_mrp(sigma_BN, sigma_RN)           [BR] = [BN][RN]^T
        omega_RN_B  = [BN] omega_RN_N                       (rad/s)
        omega_BR_B  = omega_BN_B - omega_RN_B               (rad/s)
        domega_RN_B = [BN] domega_RN_N                      (rad/s^2)

    The reference rates are rotated with [BN], as Basilisk does: they are the
    rates of R (the offset is constant, so R and R0 share them).

    Inputs:
        att_nav_in_msg (NavAttMsg): sigma_BN, omega_BN_B.
        att_ref_in_msg (AttRefMsg): sigma_R0N, omega_RN_N, domega_RN_N.
    Output:
        att_guid_out_msg (AttGuidMsg).
    """

    def __init__(self, sigma_R0R: ArrayLike = (0.0, 0.0, 0.0), name: str | None = None) -> None:
        super().__init__(name)
        self.sigma_R0R = _checks.array(self.name, "sigma_R0R", sigma_R0R, (3,))
        self.att_nav_in_msg = InMsg(NavAttMsg, owner=self, name="att_nav_in_msg")
        self.att_ref_in_msg = InMsg(AttRefMsg, owner=self, name="att_ref_in_msg")
        self.att_guid_out_msg = AttGuidMsg(f"{self.name}.att_guid_out_msg")
        self._own = OwnUpdate(self)  # update runs the kernel, OP_ATTITUDE_ERROR

    def reset(self, t: float) -> None:
        self._own.invalidate()

    def update(self, t: float) -> None:
        self._own(t)

    def compiled_update(self) -> CompiledUpdate:
        nav, ref, out = self.att_nav_in_msg, self.att_ref_in_msg, self.att_guid_out_msg
        cu = CompiledUpdate(OP_ATTITUDE_ERROR, self)
        cu.field(nav, "sigma_BN").field(nav, "omega_BN_B")
        cu.field(ref, "sigma_RN").field(ref, "omega_RN_N").field(ref, "domega_RN_N")
        for name in ("sigma_BR", "omega_BR_B", "omega_RN_B", "domega_RN_B"):
            cu.field(out, name)
        return cu.stamp(out).floats(self.sigma_R0R)
