r"""A reaction wheel's motor and its imperfections: friction, a speed limit, jitter.

The wheel itself is a body on a hinge of the vehicle file (its spin inertia,
its gyroscopic coupling with the bus, its angle): the backend integrates it.
:class:`ReactionWheel` supplies what the vehicle file cannot, as loads on that
hinge and on the wheel body, in the peer's model (Basilisk's
``reactionWheelStateEffector`` with ``JitterSimple``). Run it in the scene's
dynamics task.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from mbsim.compiled.interpreter import OP_REACTION_WHEEL
from mbsim.compiled.planner import CompiledUpdate, OwnUpdate
from mbsim.effects.gravity_models import _nonnegative, _positive, _unit_vector3
from mbsim.errors import ConfigurationError
from mbsim.handles import ScalarJoint
from mbsim.messages import (
    ForceAtSiteMsg,
    InMsg,
    ScalarJointStateMsg,
    SingleActuatorMsg,
    TorqueAtSiteMsg,
)
from mbsim.model import Model

if TYPE_CHECKING:
    from mbsim.actuators import ForceTorqueActuator, SingleActuator

__all__ = ["ReactionWheel"]


class ReactionWheel(Model):
    r"""Motor torque, friction, speed limit and imbalance jitter of one wheel on a hinge.

    With :math:`\Omega` the wheel's speed relative to the bus (rad/s, the
    hinge rate) and :math:`u` the commanded motor torque (N m), the hinge gets

    .. math:: \tau = u_m - f(\Omega), \qquad u_m = \begin{cases} 0 & |\Omega| \ge
              \Omega_{max} \text{ and } u\,\Omega > 0 \\ \mathrm{sat}_{u_{max}}(u) &
              \text{otherwise} \end{cases}

    (the motor cannot drive the wheel past its speed limit, as the peer's
    ``Omega_max``), and friction, Coulomb plus viscous, linear through zero
    below :math:`\omega_0` so that it does not chatter at rest:

    .. math:: f(\Omega) = c_c\,\mathrm{sign}(\Omega) + c_v\,\Omega \quad (|\Omega| \ge
              \omega_0), \qquad f(\Omega) = (c_c/\omega_0 + c_v)\,\Omega \quad
              (|\Omega| < \omega_0)

    The linear region has the time constant :math:`J\,\omega_0 / c_c` (2 ms for
    J = 0.04 kg m^2, c_c = 2 mN m and the default omega_0): a step h longer
    than that cannot resolve the stop, and the speed settles or chatters
    anywhere within about :math:`c_c h / J` of zero (RK4 at 0.1 s left such a
    wheel at 8.7e-4 rad/s); raise omega_0 so that the step resolves it.

    A hinge torque acts on the wheel and, reacted, on the bus. A coasting wheel
    of effective inertia :math:`J` (its spin inertia in series with the rest of
    the vehicle about the axis) therefore spins down as
    :math:`\Omega(t) = (\Omega_0 + c_c/c_v)\,e^{-c_v t/J} - c_c/c_v`.

    Jitter (the peer's ``JitterSimple``): a static imbalance :math:`U_s`
    (kg m) and a dynamic imbalance :math:`U_d` (kg m^2) give a force and a
    torque fixed in the wheel body W, at its centre of mass,

    .. math:: \mathbf F_W = U_s \Omega^2 \hat{\mathbf d}_W, \qquad
              \boldsymbol\tau_W = U_d \Omega^2 \hat{\mathbf d}_W

    with :math:`\hat{\mathbf d}_W` perpendicular to the spin axis, so that both
    turn with the wheel angle. They are applied loads, not mass properties: an
    imbalance that moves the vehicle's centre of mass (a fully coupled wheel)
    is written in the vehicle file instead, as the wheel body's centre-of-mass
    offset and products of inertia, which the backend then integrates exactly.

    Inputs:
        ``motor_torque_cmd_in_msg`` (SingleActuatorMsg): commanded motor torque
            u (N m), e.g. ``RwMotorTorque.actuator_out_msgs[i]``.
        ``speed_in_msg`` (ScalarJointStateMsg): wheel speed Omega (rad/s),
            subscribed here to the hinge's ``state_dot_out_msg``.
    Outputs:
        ``torque_out_msg`` (SingleActuatorMsg): hinge torque tau (N m), read by the
            scene joint actuator ``motor_actuator`` made here.
        ``jitter_force_out_msg`` (ForceAtSiteMsg, N, W axes) and
            ``jitter_torque_out_msg`` (TorqueAtSiteMsg, N m, W axes), read by
            the force-torque actuator ``jitter_actuator`` at the wheel's centre
            of mass; only with an imbalance (both None otherwise).

    Args:
        joint: The wheel's hinge (``body.get_scalar_joint(name)``); its child body
            is the wheel.
        u_max: Motor torque limit (N m), > 0 (``math.inf``: none).
        omega_max: Speed limit Omega_max (rad/s), > 0 (``math.inf``: none).
        coulomb_friction: c_c (N m), >= 0.
        viscous_friction: c_v (N m s/rad), >= 0.
        friction_linear_below: omega_0 (rad/s), > 0.
        static_imbalance: U_s (kg m), >= 0.
        dynamic_imbalance: U_d (kg m^2), >= 0.
        imbalance_direction_W: d_W (-, W axes, normalised here), perpendicular to
            the hinge axis; default: the unit vector of the wheel's axes least
            aligned with the hinge axis, made perpendicular to it.
        name: Model name.
    """

    def __init__(self, joint: ScalarJoint, *, u_max: float = math.inf,
                 omega_max: float = math.inf, coulomb_friction: float = 0.0,
                 viscous_friction: float = 0.0, friction_linear_below: float = 1e-4,
                 static_imbalance: float = 0.0, dynamic_imbalance: float = 0.0,
                 imbalance_direction_W: ArrayLike | None = None, name: str | None = None) -> None:
        super().__init__(name or f"{getattr(joint, 'name', 'wheel')}_wheel")
        if not isinstance(joint, ScalarJoint) or joint.type != "hinge":
            raise ConfigurationError(f"{self.name}: joint must be a hinge of the scene "
                                     f"(body.get_scalar_joint(name)), got {joint!r}")
        self.u_max = _positive("u_max", u_max, allow_inf=True)
        self.omega_max = _positive("omega_max", omega_max, allow_inf=True)
        self.coulomb_friction = _nonnegative("coulomb_friction", coulomb_friction)
        self.viscous_friction = _nonnegative("viscous_friction", viscous_friction)
        self.friction_linear_below = _positive("friction_linear_below", friction_linear_below)
        self.static_imbalance = _nonnegative("static_imbalance", static_imbalance)
        self.dynamic_imbalance = _nonnegative("dynamic_imbalance", dynamic_imbalance)
        scene = joint.scene
        axis_W = np.asarray(scene.vehicle.joints.axis[joint.id], dtype=float)
        if imbalance_direction_W is None:
            e = np.eye(3)[int(np.argmin(np.abs(axis_W)))]
            d = e - (e @ axis_W) * axis_W
        else:
            d = _unit_vector3("imbalance_direction_W", imbalance_direction_W)
            if abs(d @ axis_W) > 1e-9:
                raise ConfigurationError(
                    f"{self.name}: imbalance_direction_W must be perpendicular to the hinge "
                    f"axis {axis_W.tolist()} (W axes), got {d.tolist()}")
        self.imbalance_direction_W = d / np.linalg.norm(d)
        self.joint = joint

        self.motor_torque_cmd_in_msg = InMsg(SingleActuatorMsg, self, "motor_torque_cmd_in_msg")
        self.speed_in_msg = InMsg(ScalarJointStateMsg, self, "speed_in_msg")
        self.speed_in_msg.subscribe_to(joint.state_dot_out_msg)
        self.torque_out_msg = SingleActuatorMsg(f"{self.name}.torque_out_msg")
        self.motor_actuator: SingleActuator = scene.add_joint_single_actuator(
            f"{self.name}_motor", joint)
        self.motor_actuator.actuator_in_msg.subscribe_to(self.torque_out_msg)
        self.jitter_force_out_msg: ForceAtSiteMsg | None = None
        self.jitter_torque_out_msg: TorqueAtSiteMsg | None = None
        self.jitter_actuator: ForceTorqueActuator | None = None
        if self.static_imbalance > 0.0 or self.dynamic_imbalance > 0.0:
            wheel = scene.get_body(scene.vehicle.bodies.names[scene.vehicle.joints.body[joint.id]])
            self.jitter_force_out_msg = ForceAtSiteMsg(f"{self.name}.jitter_force_out_msg")
            self.jitter_torque_out_msg = TorqueAtSiteMsg(f"{self.name}.jitter_torque_out_msg")
            self.jitter_actuator = scene.add_force_torque_actuator(
                f"{self.name}_jitter", wheel.get_center_of_mass())
            self.jitter_actuator.force_in_msg.subscribe_to(self.jitter_force_out_msg)
            self.jitter_actuator.torque_in_msg.subscribe_to(self.jitter_torque_out_msg)
        self._own = OwnUpdate(self)  # update runs the kernel, OP_REACTION_WHEEL

    def reset(self, t: float) -> None:
        self._own.invalidate()

    def update(self, t: float) -> None:
        self._own(t)

    def compiled_update(self) -> CompiledUpdate:
        cu = CompiledUpdate(OP_REACTION_WHEEL, self)
        cu.field(self.motor_torque_cmd_in_msg, "input").field(self.speed_in_msg, "state")
        cu.field(self.torque_out_msg, "input").stamp(self.torque_out_msg)
        force, torque = self.jitter_force_out_msg, self.jitter_torque_out_msg
        if force is None or torque is None:
            cu.int(0)
        else:
            cu.int(1).field(force, "force_S").stamp(force).field(torque, "torque_S").stamp(torque)
        return cu.floats(self.u_max, self.omega_max, self.coulomb_friction,
                         self.viscous_friction, self.friction_linear_below,
                         self.static_imbalance, self.dynamic_imbalance,
                         self.imbalance_direction_W)

    def __repr__(self) -> str:
        return f"<ReactionWheel {self.name!r} on {self.joint.name!r}>"
