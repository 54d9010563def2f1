"""mbsim: message-passing simulation of generally articulated spacecraft.

Forward kinematics and forward dynamics are services of a pluggable backend
(MuJoCo or Pinocchio); gravity, actuators, controllers and every other effect
are small models that talk only through typed messages. Conventions:
:mod:`mbsim.notation`.
"""

from mbsim.dynamic_object import DynamicObject
from mbsim.errors import (
    ConfigurationError,
    IntegrationError,
    MbsimError,
    MessageError,
    NonFiniteError,
    NotWrittenError,
    UnknownNameError,
    UnlinkedInputError,
    VehicleFileError,
)
from mbsim.integrators import DOP853, RK4, RKF45, EulerMaruyama, ExplicitEuler, Integrator
from mbsim.messages import (
    Field,
    ForceAtSiteMsg,
    FrameStateMsg,
    InertialForceAtSiteMsg,
    InMsg,
    MassPropertiesMsg,
    MassPropertiesRateMsg,
    Message,
    MessageGroup,
    PrescribedJointMotionMsg,
    Recorder,
    ScalarJointStateMsg,
    SingleActuatorMsg,
    TorqueAtSiteMsg,
)
from mbsim.model import ContinuousState, Model
from mbsim.scene import Scene
from mbsim.simulation import Simulation

# Payload classes by the names of the paper's listings (messaging.XMsgPayload).
FrameStateMsgPayload = FrameStateMsg.Payload
ScalarJointStateMsgPayload = ScalarJointStateMsg.Payload
SingleActuatorMsgPayload = SingleActuatorMsg.Payload
ForceAtSiteMsgPayload = ForceAtSiteMsg.Payload
InertialForceAtSiteMsgPayload = InertialForceAtSiteMsg.Payload
TorqueAtSiteMsgPayload = TorqueAtSiteMsg.Payload
MassPropertiesMsgPayload = MassPropertiesMsg.Payload
MassPropertiesRateMsgPayload = MassPropertiesRateMsg.Payload
PrescribedJointMotionMsgPayload = PrescribedJointMotionMsg.Payload

__version__ = "0.1.0"

__all__ = [
    "Scene", "Simulation", "Model", "DynamicObject", "ContinuousState",
    "Integrator", "ExplicitEuler", "RK4", "RKF45", "DOP853", "EulerMaruyama",
    "Field", "Message", "InMsg", "MessageGroup", "Recorder",
    "FrameStateMsg", "ScalarJointStateMsg", "SingleActuatorMsg", "ForceAtSiteMsg",
    "InertialForceAtSiteMsg", "InertialForceAtSiteMsgPayload",
    "TorqueAtSiteMsg", "MassPropertiesMsg", "MassPropertiesRateMsg",
    "FrameStateMsgPayload", "ScalarJointStateMsgPayload", "SingleActuatorMsgPayload",
    "ForceAtSiteMsgPayload", "TorqueAtSiteMsgPayload", "MassPropertiesMsgPayload",
    "MassPropertiesRateMsgPayload", "PrescribedJointMotionMsg", "PrescribedJointMotionMsgPayload",
    "MbsimError", "MessageError", "UnlinkedInputError", "NotWrittenError", "VehicleFileError",
    "UnknownNameError", "IntegrationError", "NonFiniteError", "ConfigurationError",
]
