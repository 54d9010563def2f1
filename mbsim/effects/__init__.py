"""Effect models for the scene's dynamics task: gravity, drag, SRP, thrusters, motors, wheels,
contact.

Every effect reads frame-state messages and writes force, torque or actuator
messages; none touches a backend, so each runs unchanged on every backend.
"""

from mbsim.effects.atmosphere import AtmosphereModel, ExponentialAtmosphere
from mbsim.effects.contact import CompliantContact, ContactParameters, ContactPoints
from mbsim.effects.drag import CannonballDrag
from mbsim.effects.ephemeris import JD_J2000, moon_position, sun_position, third_body_acceleration
from mbsim.effects.fuel_tank import FuelTank
from mbsim.effects.gravity import NBodyGravity
from mbsim.effects.gravity_models import (
    AU,
    G0,
    J2_EARTH,
    J3_EARTH,
    J4_EARTH,
    MU_EARTH,
    MU_MOON,
    MU_SUN,
    OMEGA_EARTH,
    R_EARTH,
    GravityModel,
    PointMassGravityModel,
    ZonalHarmonicsGravityModel,
)
from mbsim.effects.joint_motor import JointMotor
from mbsim.effects.reaction_wheel import ReactionWheel
from mbsim.effects.srp import SOLAR_PRESSURE_1AU, SolarRadiationPressure
from mbsim.effects.stochastic import OrnsteinUhlenbeckProcess, ScalarSignalMsg
from mbsim.effects.thruster import MassFlowMsg, Thruster, ThrusterOnTimeCmdMsg

__all__ = [
    "NBodyGravity", "GravityModel", "PointMassGravityModel", "ZonalHarmonicsGravityModel",
    "AtmosphereModel", "ExponentialAtmosphere", "CannonballDrag", "SolarRadiationPressure",
    "Thruster", "ThrusterOnTimeCmdMsg", "MassFlowMsg", "JointMotor", "ReactionWheel", "FuelTank",
    "OrnsteinUhlenbeckProcess", "ScalarSignalMsg",
    "CompliantContact", "ContactParameters", "ContactPoints",
    "sun_position", "moon_position", "third_body_acceleration", "JD_J2000",
    "MU_EARTH", "R_EARTH", "J2_EARTH", "J3_EARTH", "J4_EARTH", "OMEGA_EARTH", "MU_SUN",
    "MU_MOON", "AU", "G0", "SOLAR_PRESSURE_1AU",
]
