"""Flight-software (GN&C) models: navigation, guidance, control, actuation, profiles.

Every model talks only through the typed messages of :mod:`mbsim.fsw.messages`
(and the base types of :mod:`mbsim.messages`). A typical attitude-control chain
(the paper's reaction-wheel scenario)::

    nav = SimpleNav()
    nav.sc_state_in_msg.subscribe_to(hub.get_center_of_mass().state_out_msg)
    ref = InertialPointing(sigma_RN=[0, 0, 0])
    err = AttitudeTrackingError()
    err.att_nav_in_msg.subscribe_to(nav.att_out_msg)
    err.att_ref_in_msg.subscribe_to(ref.att_ref_out_msg)
    ctl = MrpFeedback(K=3.5, P=30.0, I_sc_B=np.diag([900.0, 800.0, 600.0]))
    ctl.guid_in_msg.subscribe_to(err.att_guid_out_msg)
    rw = RwMotorTorque(Gs_B, u_max=0.2)
    rw.veh_control_in_msg.subscribe_to(ctl.cmd_torque_out_msg)
    for act, msg in zip(wheel_actuators, rw.actuator_out_msgs):
        act.actuator_in_msg.subscribe_to(msg)
    for model in (nav, ref, err, ctl, rw):   # in this order, at 10 Hz
        sim.add_model_to_task("fsw", model)
"""

from mbsim.fsw.actuation import RwMotorTorque
from mbsim.fsw.adapters import CmdForceInertialToForceAtSite, ScalarJointStatesToRWSpeed
from mbsim.fsw.arm_thruster_control import (
    ArmJointControl,
    ArmLayout,
    ArmThrusterAllocation,
    HubPoseFeedback,
)
from mbsim.fsw.control import JointPID, MrpFeedback
from mbsim.fsw.guidance import AttitudeTrackingError, InertialPointing
from mbsim.fsw.messages import (
    ArrayMotorTorqueMsg,
    ArrayMsg,
    AttGuidMsg,
    AttRefMsg,
    CmdForceBodyMsg,
    CmdForceInertialMsg,
    CmdTorqueBodyMsg,
    NavAttMsg,
    NavTransMsg,
    RWArrayConfigMsg,
    RWAvailabilityMsg,
    RWSpeedMsg,
    SizedMessage,
    VehicleConfigMsg,
)
from mbsim.fsw.momentum_management import MtbMomentumManagement
from mbsim.fsw.navigation import SimpleNav
from mbsim.fsw.orbital_element_control import OrbitalElementControl, OsculatingElements
from mbsim.fsw.profiles import (
    CubicProfile,
    JointMotionProfile,
    Profile,
    ProfileInterpolator,
    TableInterpolator,
    TrapezoidalProfile,
    generate_profiles,
)

__all__ = [
    "SimpleNav",
    "InertialPointing",
    "AttitudeTrackingError",
    "MrpFeedback",
    "JointPID",
    "RwMotorTorque",
    "ScalarJointStatesToRWSpeed",
    "CmdForceInertialToForceAtSite",
    "MtbMomentumManagement",
    "OrbitalElementControl",
    "OsculatingElements",
    "HubPoseFeedback",
    "ArmThrusterAllocation",
    "ArmJointControl",
    "ArmLayout",
    "Profile",
    "TrapezoidalProfile",
    "CubicProfile",
    "JointMotionProfile",
    "ProfileInterpolator",
    "generate_profiles",
    "TableInterpolator",
    "NavAttMsg",
    "NavTransMsg",
    "AttRefMsg",
    "AttGuidMsg",
    "CmdTorqueBodyMsg",
    "CmdForceBodyMsg",
    "CmdForceInertialMsg",
    "VehicleConfigMsg",
    "SizedMessage",
    "RWSpeedMsg",
    "RWArrayConfigMsg",
    "RWAvailabilityMsg",
    "ArrayMotorTorqueMsg",
    "ArrayMsg",
]
