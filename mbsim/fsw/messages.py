"""Message types of the flight software (navigation, guidance, control, actuation).

Fixed-size types are plain :class:`~mbsim.messages.Message` subclasses. Types
that carry one entry per reaction wheel (or per table column) form *sized
families* (:class:`SizedMessage`): the family's root class has ``n = 0``, and
``Family.of(n)`` returns the (cached) subclass whose array fields have length
``n``, e.g. ``RWSpeedMsg.of(3)`` with ``wheel_speeds`` of shape (3,). Every
sized class is a subclass of its root, so an input declared as
``InMsg(RWSpeedMsg)`` accepts a speed message of any wheel count; models check
that the counts of related inputs agree at ``reset``. An unlinked optional
input of a family reads the root, i.e. zero wheels.

This beats Basilisk's fixed maximum length (``MAX_EFF_CNT`` = 36 entries plus a
count field): recorders and payloads hold exactly the wheels that exist.

Frames: N inertial, B body, R reference. Units SI, angles in radians.
"""

from __future__ import annotations

from typing import ClassVar, TypeVar, cast

from mbsim.errors import ConfigurationError
from mbsim.messages import Field, Message

__all__ = [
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
    "MtbCmdMsg",
    "ClassicElementsMsg",
]

_S = TypeVar("_S", bound="SizedMessage")


class NavAttMsg(Message):
    """Estimated attitude and body rate of the spacecraft body frame B."""

    fields = (
        Field("sigma_BN", (3,), "-", "B/N", "MRP attitude of B relative to N, |sigma| <= 1"),
        Field("omega_BN_B", (3,), "rad/s", "B", "angular velocity of B relative to N"),
    )


class NavTransMsg(Message):
    """Estimated inertial position and velocity of the body frame origin."""

    fields = (
        Field("r_BN_N", (3,), "m", "N", "position of B's origin relative to N's"),
        Field("v_BN_N", (3,), "m/s", "N", "inertial velocity of B's origin"),
    )


class AttRefMsg(Message):
    """Reference (target) attitude trajectory of a frame R."""

    fields = (
        Field("sigma_RN", (3,), "-", "R/N", "MRP attitude of R relative to N"),
        Field("omega_RN_N", (3,), "rad/s", "N", "angular velocity of R relative to N"),
        Field("domega_RN_N", (3,), "rad/s^2", "N",
              "inertial time derivative of omega_RN, in N components"),
    )


class AttGuidMsg(Message):
    """Attitude tracking error of B relative to the reference R, and R's motion."""

    fields = (
        Field("sigma_BR", (3,), "-", "B/R", "MRP attitude of B relative to R, |sigma| <= 1"),
        Field("omega_BR_B", (3,), "rad/s", "B", "angular velocity of B relative to R"),
        Field("omega_RN_B", (3,), "rad/s", "B", "angular velocity of R relative to N"),
        Field("domega_RN_B", (3,), "rad/s^2", "B",
              "inertial time derivative of omega_RN, in B components"),
    )


class CmdTorqueBodyMsg(Message):
    """A commanded torque on the body, in body components (positive onto the body)."""

    fields = (Field("torque_request_B", (3,), "N m", "B", "commanded torque"),)


class CmdForceBodyMsg(Message):
    """A commanded force on the body, in body components."""

    fields = (Field("force_request_B", (3,), "N", "B", "commanded force"),)


class CmdForceInertialMsg(Message):
    """A commanded force on the body, in inertial components."""

    fields = (Field("force_request_N", (3,), "N", "N", "commanded force"),)


class VehicleConfigMsg(Message):
    """Mass properties of the spacecraft as flight software knows them."""

    fields = (
        Field("I_sc_B", (3, 3), "kg m^2", "B", "inertia about the centre of mass C"),
        Field("r_CB_B", (3,), "m", "B", "centre of mass relative to B's origin"),
        Field("mass_sc", (), "kg", "", "spacecraft mass"),
    )


class SizedMessage(Message):
    """Root of message families whose array fields have a length ``n``.

    A family root defines the static method ``make_fields(n)`` returning the
    fields; the root itself is the ``n = 0`` member. ``Root.of(n)`` creates
    the member of size ``n`` once and caches it.
    """

    n: ClassVar[int] = 0
    family: ClassVar[type[SizedMessage]]
    _members: ClassVar[dict[int, type[SizedMessage]]]

    @staticmethod
    def make_fields(n: int) -> tuple[Field, ...]:
        """The fields of the family member with ``n`` entries (a family root overrides it)."""
        return ()

    def __init_subclass__(cls, **kwargs: object) -> None:
        is_root = "make_fields" in cls.__dict__
        if is_root:
            cls.n = 0
        # Message.__init_subclass__ lays the slot out from cls.fields: set them first.
        cls.fields = cls.make_fields(cls.n)
        super().__init_subclass__(**kwargs)
        if is_root:
            cls.family = cls
            cls._members = {0: cls}

    @classmethod
    def of(cls: type[_S], n: int) -> type[_S]:
        """The member of this family with ``n`` entries (cached)."""
        if isinstance(n, bool) or not hasattr(n, "__index__") or int(n) < 0:
            raise ConfigurationError(f"{cls.__name__}.of: n must be an integer >= 0, got {n!r}")
        n = int(n)
        family = cls.family
        member = family._members.get(n)
        if member is None:
            member = cast(type[SizedMessage], type(f"{family.__name__}[{n}]", (family,), {
                "n": n, "__module__": family.__module__, "__doc__": family.__doc__}))
            family._members[n] = member
        return cast(type[_S], member)


class RWSpeedMsg(SizedMessage):
    """Reaction-wheel spin rates; ``RWSpeedMsg.of(n)`` for n wheels."""

    @staticmethod
    def make_fields(n: int) -> tuple[Field, ...]:
        return (Field("wheel_speeds", (n,), "rad/s", "",
                      "spin rate Omega_i of each wheel relative to the body"),)


class RWArrayConfigMsg(SizedMessage):
    """Reaction-wheel array configuration; ``RWArrayConfigMsg.of(n)`` for n wheels."""

    @staticmethod
    def make_fields(n: int) -> tuple[Field, ...]:
        return (
            Field("Gs_B", (3, n), "-", "B", "unit spin axis g_s,i of each wheel (columns)"),
            Field("Js", (n,), "kg m^2", "", "spin-axis inertia of each wheel"),
            Field("u_max", (n,), "N m", "", "largest motor torque of each wheel"),
        )


class RWAvailabilityMsg(SizedMessage):
    """Which reaction wheels may be used; ``RWAvailabilityMsg.of(n)`` for n wheels."""

    @staticmethod
    def make_fields(n: int) -> tuple[Field, ...]:
        return (Field("wheel_availability", (n,), "-", "",
                      "0 = available (Basilisk's AVAILABLE), 1 = unavailable"),)


class ArrayMotorTorqueMsg(SizedMessage):
    """Reaction-wheel motor torques; ``ArrayMotorTorqueMsg.of(n)`` for n wheels."""

    @staticmethod
    def make_fields(n: int) -> tuple[Field, ...]:
        return (Field("motor_torque", (n,), "N m", "", "motor torque u_s,i of each wheel"),)


class ArrayMsg(SizedMessage):
    """A generic vector of n values; ``ArrayMsg.of(n)``."""

    @staticmethod
    def make_fields(n: int) -> tuple[Field, ...]:
        return (Field("values", (n,), "-", "", "the values (unit set by the writer)"),)


class MtbCmdMsg(SizedMessage):
    """Magnetorquer-rod dipole commands; ``MtbCmdMsg.of(n)`` for n rods."""

    @staticmethod
    def make_fields(n: int) -> tuple[Field, ...]:
        return (Field("dipoles", (n,), "A m^2", "", "commanded dipole of each rod"),)


class ClassicElementsMsg(Message):
    """Classical orbital elements of an orbit about the central body (:mod:`mbsim.orbits`)."""

    fields = (
        Field("a", (), "m", "", "semi-major axis"),
        Field("e", (), "-", "", "eccentricity"),
        Field("i", (), "rad", "N", "inclination"),
        Field("raan", (), "rad", "N", "right ascension of the ascending node"),
        Field("argp", (), "rad", "N", "argument of periapsis"),
        Field("f", (), "rad", "", "true anomaly"),
    )
