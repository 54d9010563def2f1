"""The scene's handles: frames, bodies, joints and equalities of the vehicle, by name.

A handle holds its messages and forwards initial states to its scene; the
scene (:class:`mbsim.scene.Scene`) creates each handle once, on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from mbsim.attitude import mrp_to_quat
from mbsim.errors import ConfigurationError, unknown_name
from mbsim.messages import (
    ActivationMsg,
    FrameStateMsg,
    InMsg,
    JointConstraintForceMsg,
    MassPropertiesMsg,
    MassPropertiesRateMsg,
    PrescribedJointMotionMsg,
    ScalarJointStateMsg,
)

if TYPE_CHECKING:
    from mbsim.scene import Scene

__all__ = ["Frame", "Body", "ScalarJoint", "FreeJoint", "Equality", "vector"]

_IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def vector(value: Any, size: int, what: str) -> np.ndarray:
    """``value`` as a finite float vector of ``size`` values; ConfigurationError names ``what``."""
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != size:
        raise ConfigurationError(f"{what}: expected {size} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{what}: non-finite value {arr.tolist()}")
    return arr


class Frame:
    """A frame fixed to a body: its origin, its centre of mass, or a site.

    ``state_out_msg`` (FrameStateMsg) holds the frame's pose and twist relative
    to the inertial frame N, updated at every evaluation.
    """

    def __init__(self, scene: Scene, name: str, body_id: int, index: int, pos_F_B: Any,
                 quat_FB: Any, published: bool) -> None:
        self.scene = scene
        self.name = name
        self.body_id = body_id
        self.index = index  # row in the backend's frame set
        self.pos_F_B = np.array(pos_F_B, dtype=float)  #: origin in the body frame (m)
        self.quat_FB = np.array(quat_FB, dtype=float)  #: axes, frame to body (w, x, y, z)
        #: Whether ``state_out_msg`` is written (see ``Scene._frame``).
        self.published = published
        self.state_out_msg = FrameStateMsg(f"{name}.state_out_msg")

    def get_name(self) -> str:
        return self.name

    def __repr__(self) -> str:
        return f"<Frame {self.name!r}>"


class ScalarJoint:
    """A hinge (rad) or slide (m) joint.

    ``state_out_msg`` and ``state_dot_out_msg`` (ScalarJointStateMsg) hold the
    joint coordinate and its rate. Linking ``constrained_state_in_msg`` locks
    the joint at the message's state; linking ``prescribed_motion_in_msg``
    (PrescribedJointMotionMsg) makes it follow the message's motion. Either
    way ``constraint_force_out_msg`` publishes the generalized force (N m or N)
    that holds it (:mod:`mbsim.joint_constraints`).
    """

    def __init__(self, scene: Scene, joint_id: int) -> None:
        v = scene.vehicle
        self.scene = scene
        self.id = joint_id
        self.name = v.joints.names[joint_id]
        self.type = v.joints.type[joint_id]
        self.qpos_adr = int(v.joints.qpos_adr[joint_id])
        self.dof_adr = int(v.joints.dof_adr[joint_id])
        self.state_out_msg = ScalarJointStateMsg(f"{self.name}.state_out_msg")
        self.state_dot_out_msg = ScalarJointStateMsg(f"{self.name}.state_dot_out_msg")
        # Linked: the joint is locked at the message's state (the paper's Listing 2).
        self.constrained_state_in_msg = InMsg(ScalarJointStateMsg, self,
                                              "constrained_state_in_msg", optional=True)
        # Linked: the joint follows the message's motion exactly (mbsim.joint_constraints).
        self.prescribed_motion_in_msg = InMsg(PrescribedJointMotionMsg, self,
                                              "prescribed_motion_in_msg", optional=True)
        self.constraint_force_out_msg = JointConstraintForceMsg(
            f"{self.name}.constraint_force_out_msg")
        self.constraint_force_out_msg.write(time=0.0, force=0.0)

    def get_name(self) -> str:
        return self.name

    def set_position(self, value: float) -> None:
        """Joint coordinate (rad or m); before or after ``initialize()``."""
        self.scene._set_q(self.qpos_adr, [value], f"joint {self.name!r} position")

    def set_velocity(self, value: float) -> None:
        """Joint rate (rad/s or m/s)."""
        self.scene._set_v(self.dof_adr, [value], f"joint {self.name!r} velocity")

    def __repr__(self) -> str:
        return f"<ScalarJoint {self.name!r} ({self.type})>"


class FreeJoint:
    """The free joint of a root body: pose and twist of the body origin B in N."""

    def __init__(self, scene: Scene, joint_id: int) -> None:
        v = scene.vehicle
        self.scene = scene
        self.id = joint_id
        body = v.bodies.names[v.joints.body[joint_id]]
        self.name = v.joints.names[joint_id] or f"free joint of {body}"
        self.qpos_adr = int(v.joints.qpos_adr[joint_id])
        self.dof_adr = int(v.joints.dof_adr[joint_id])

    def set_position(self, r_BN_N: Any) -> None:
        """Body origin position in N (m), shape (3,)."""
        self.scene._set_q(self.qpos_adr, r_BN_N, f"{self.name} position r_BN_N", size=3)

    def set_velocity(self, v_BN_N: Any) -> None:
        """Body origin velocity in N (m/s), shape (3,)."""
        self.scene._set_v(self.dof_adr, v_BN_N, f"{self.name} velocity v_BN_N", size=3)

    def set_attitude(self, sigma_BN: Any) -> None:
        """Attitude as MRP sigma_BN, shape (3,)."""
        sigma = vector(sigma_BN, 3, f"{self.name} attitude sigma_BN")
        self.scene._set_q(self.qpos_adr + 3, mrp_to_quat(sigma), f"{self.name} attitude", size=4)

    def set_attitude_rate(self, omega_BN_B: Any) -> None:
        """Angular velocity in body axes (rad/s), shape (3,)."""
        self.scene._set_v(self.dof_adr + 3, omega_BN_B, f"{self.name} rate omega_BN_B", size=3)


class Body:
    """A body of the vehicle, by name (``scene.get_body``).

    ``mass_properties_out_msg`` (MassPropertiesMsg) holds its mass, CoM and
    inertia. Bodies with a free joint also take initial states directly
    (``set_position``, ``set_velocity``, ``set_attitude``, ``set_attitude_rate``).

    ``set_mass_properties(mass=, c_B=, I_B=)`` changes them (any subset).
    Time-varying mass properties (the paper's Eq. 3), at most one of:

    * ``mass_properties_in_msg`` (MassPropertiesMsg: kg, m, kg m^2): absolute
      values, read at every evaluation (e.g. a FuelTank's output);
    * ``derivative_mass_properties_in_msg`` (MassPropertiesRateMsg: kg/s, m/s,
      kg m^2/s): rates, which make the mass, CoM and inertia integrated states
      of the scene (link before ``initialize()``).
    """

    def __init__(self, scene: Scene, body_id: int) -> None:
        self.scene = scene
        self.id = body_id
        self.name = scene.vehicle.bodies.names[body_id]
        self.mass_properties_out_msg = MassPropertiesMsg(f"{self.name}.mass_properties_out_msg")
        mass, com, inertia = scene.backend.body_mass_properties(body_id)
        self.mass_properties_out_msg.write(time=0.0, mass=mass, c_B=com, I_B=inertia)
        self.mass_properties_in_msg = InMsg(MassPropertiesMsg, self, "mass_properties_in_msg",
                                            optional=True)
        self.derivative_mass_properties_in_msg = InMsg(
            MassPropertiesRateMsg, self, "derivative_mass_properties_in_msg", optional=True)

    def get_name(self) -> str:
        return self.name

    def get_origin(self) -> Frame:
        """The body frame B at the body origin."""
        return self.scene._frame(f"{self.name}.origin", self.id, np.zeros(3), _IDENTITY_QUAT)

    def get_center_of_mass(self) -> Frame:
        """A frame at the body's CoM with the body's axes."""
        com = self.scene.backend.body_mass_properties(self.id)[1]
        return self.scene._frame(f"{self.name}.com", self.id, com, _IDENTITY_QUAT)

    def get_site(self, name: str) -> Frame:
        """A site of this body (MJCF ``<site>``)."""
        sites = self.scene.vehicle.sites
        own = [n for n, b in zip(sites.names, sites.body) if b == self.id and n]
        if name not in own:
            raise unknown_name(f"site of body {self.name!r}", name, own)
        i = sites.names.index(name)
        return self.scene._frame(name, self.id, sites.pos[i], sites.quat[i])

    def get_scalar_joint(self, name: str) -> ScalarJoint:
        """A hinge or slide joint of this body."""
        joints = self.scene.vehicle.joints
        own = [joints.names[j] for j in self.scene.vehicle.bodies.joints[self.id]
               if joints.type[j] in ("hinge", "slide")]
        if name not in own:
            raise unknown_name(f"scalar joint of body {self.name!r}", name, own)
        return self.scene._scalar_joint(joints.names.index(name))

    def get_free_joint(self) -> FreeJoint:
        joints = self.scene.vehicle.joints
        free = [j for j in self.scene.vehicle.bodies.joints[self.id] if joints.type[j] == "free"]
        if not free:
            raise ConfigurationError(f"body {self.name!r} has no free joint")
        return FreeJoint(self.scene, free[0])

    def set_position(self, r_BN_N: Any) -> None:
        self.get_free_joint().set_position(r_BN_N)

    def set_velocity(self, v_BN_N: Any) -> None:
        self.get_free_joint().set_velocity(v_BN_N)

    def set_attitude(self, sigma_BN: Any) -> None:
        self.get_free_joint().set_attitude(sigma_BN)

    def set_attitude_rate(self, omega_BN_B: Any) -> None:
        self.get_free_joint().set_attitude_rate(omega_BN_B)

    def set_mass_properties(self, mass: float | None = None, c_B: Any = None,
                            I_B: Any = None) -> None:
        """New mass properties, any subset (the others keep their values); before
        or after ``initialize()``.

        Args:
            mass: Body mass (kg), > 0.
            c_B: Centre of mass relative to the body origin, body axes (m), (3,).
            I_B: Inertia about the centre of mass, body axes (kg m^2), (3, 3):
                symmetric positive definite, principal moments obeying the
                triangle inequality.

        Not with a linked ``mass_properties_in_msg`` (which sets them at every
        evaluation); with ``derivative_mass_properties_in_msg`` they are the
        integrated states' values from now on.
        """
        m0, c0, i0 = self.scene.backend.body_mass_properties(self.id)
        self.scene._set_mass_properties(self, m0 if mass is None else mass,
                                        c0 if c_B is None else c_B, i0 if I_B is None else I_B)

    def __repr__(self) -> str:
        return f"<Body {self.name!r}>"


class Equality:
    """A weld or connect constraint of the vehicle file (docking), by name.

    Switch it with ``set_active(bool)`` or by linking ``active_in_msg``
    (ActivationMsg, read at every task tick). mbsim solves it exactly, on
    every backend (:mod:`mbsim.equality_constraints`); engaging it while the
    two bodies move relative to each other is an inelastic impact at the end
    of that integration step.
    """

    def __init__(self, scene: Scene, eq_id: int) -> None:
        self.scene = scene
        self.id = eq_id
        self.name = scene.vehicle.equalities.names[eq_id] or f"equality{eq_id}"
        self.type = scene.vehicle.equalities.type[eq_id]
        self.active_in_msg = InMsg(ActivationMsg, self, "active_in_msg", optional=True)

    def get_name(self) -> str:
        return self.name

    def is_active(self) -> bool:
        return self.scene._eq_active[self.scene._eq_ids.index(self.id)]

    def set_active(self, active: bool) -> None:
        self.scene._set_equality_active(self.id, bool(active))

    def __repr__(self) -> str:
        return f"<Equality {self.name!r} ({self.type}, {'on' if self.is_active() else 'off'})>"
