"""Basilisk's back-substitution (BSM) parameters of an mbsim vehicle file.

BSM describes a vehicle as a rigid hub plus state effectors, each with its own
parametrization; mbsim reads a tree of bodies from MJCF. This module maps one
onto the other so that both describe the same mechanics (docs/bsm_validation.md):

- :func:`balanced_wheel_hub`: a hub whose child bodies are wheels on hinges, for
  ``ReactionWheelStateEffector``'s ``BalancedWheels`` model. That model adds no
  mass and no inertia of its own (its ``updateEffectorMassProps`` contributes
  only in the jitter models); it only removes ``Js gs gs^T`` from the hub's
  rotational matrix and adds the wheel's spin torque and gyroscopic term. So the
  hub must carry each wheel's whole mass and whole inertia, spin axis included,
  about the composite centre of mass.
- :func:`hinged_panels`: a hub whose children are on hinges, for
  ``HingedRigidBodyStateEffector`` (mass, inertia diagonal in the panel frame S,
  centre of mass at ``-d s1`` from the hinge point H, spring ``k`` and damper
  ``c`` at the hinge, ``r_HB_B`` and ``dcm_HB``).
- :class:`FieldAtMassCentre`: gravity as BSM's ``Spacecraft`` applies it, the
  field at the composite centre of mass on every body (no gravity-gradient
  torque), as an mbsim gravity source.

Frames: B is the hub body's frame (its MJCF body frame), positions in m, inertias
in kg m^2 about the stated point, B components. Nothing here imports Basilisk, so
the tests check it without the ``bench`` extra.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mbsim.effects.gravity_models import GravityModel
from mbsim.errors import ConfigurationError
from mbsim.vehicle import VehicleDescription

# Relative tolerance of the symmetry checks (a balanced wheel's axisymmetry, a
# panel's diagonal inertia): the file's numbers are typed to about 1e-16.
_SYMMETRY_RTOL = 1e-9


@dataclass(frozen=True)
class RigidHub:
    """A rigid hub: mass (kg), centre of mass r_BcB_B (m, (3,)) and inertia about it
    IHubPntBc_B (kg m^2, (3, 3)), B components (BSM's ``hub.mHub``, ``r_BcB_B``,
    ``IHubPntBc_B``)."""

    mass: float
    r_BcB_B: np.ndarray
    I_Bc_B: np.ndarray


@dataclass(frozen=True)
class BalancedWheel:
    """One wheel of BSM's ``BalancedWheels`` model: spin axis gsHat_B ((3,), unit),
    centre of mass rWB_B (m, (3,)), spin inertia Js and transverse inertia Jt
    (kg m^2, about the wheel's centre of mass), mass (kg), hinge name."""

    joint: str
    gsHat_B: np.ndarray
    rWB_B: np.ndarray
    Js: float
    Jt: float
    mass: float


@dataclass(frozen=True)
class HingedPanel:
    """BSM's ``HingedRigidBodyStateEffector`` parameters of one hinged body.

    mass (kg); IPntS_S (kg m^2, (3,), the diagonal of the inertia about the panel's
    centre of mass S in the panel frame); d (m, from the hinge point H to S along
    -s1); r_HB_B (m, (3,)); dcm_HB ((3, 3), rows: the H axes in B); k (N m/rad),
    c (N m s/rad); theta_ref (rad, the spring's rest angle in BSM's theta);
    theta_offset (rad): mbsim's joint coordinate is BSM's theta plus this (the
    joint's reference position, at which S coincides with H).
    """

    joint: str
    mass: float
    IPntS_S: np.ndarray
    d: float
    r_HB_B: np.ndarray
    dcm_HB: np.ndarray
    k: float
    c: float
    theta_ref: float
    theta_offset: float


def _child_on_hinge(vehicle: VehicleDescription, hub: int, name: str) -> tuple[int, int]:
    """Body id and hinge id of ``name``, a child of ``hub`` with exactly one hinge."""
    b = vehicle.index("body", name)
    bodies, joints = vehicle.bodies, vehicle.joints
    if bodies.parent[b] != hub:
        raise ConfigurationError(
            f"body {name!r} is a child of {bodies.names[bodies.parent[b]]!r}, not of the hub "
            f"{bodies.names[hub]!r}: BSM's effectors attach to the hub")
    if len(bodies.joints[b]) != 1 or joints.type[bodies.joints[b][0]] != "hinge":
        raise ConfigurationError(
            f"body {name!r} must have exactly one hinge to be a BSM wheel or hinged body, "
            f"it has {[joints.type[j] for j in bodies.joints[b]]}")
    j = bodies.joints[b][0]
    if vehicle.joints.armature[j] != 0.0:
        raise ConfigurationError(f"joint {joints.names[j]!r} has armature "
                                 f"{vehicle.joints.armature[j]:g}; BSM has no such term: remove it")
    return b, j


def _pose_in_parent(vehicle: VehicleDescription, b: int) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (3, 3) from body ``b``'s frame to its parent's and its origin there (m)."""
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, vehicle.bodies.quat[b])
    return R.reshape(3, 3), np.array(vehicle.bodies.pos[b], dtype=float)


def _hub_alone(vehicle: VehicleDescription, hub_name: str) -> tuple[int, RigidHub]:
    h = vehicle.index("body", hub_name)
    joints = vehicle.bodies.joints[h]
    if len(joints) != 1 or vehicle.joints.type[joints[0]] != "free":
        raise ConfigurationError(f"hub {hub_name!r} must be a free body (one freejoint)")
    hub = RigidHub(float(vehicle.bodies.mass[h]), np.array(vehicle.bodies.com[h], dtype=float),
                   np.array(vehicle.bodies.inertia[h], dtype=float))
    return h, hub


def _check_children(vehicle: VehicleDescription, hub: int, names: tuple[str, ...]) -> None:
    """Every child of the hub must be one of ``names`` (a body left out would be dropped)."""
    children = [vehicle.bodies.names[b] for b in range(vehicle.nbody)
                if b != hub and vehicle.bodies.parent[b] == hub]
    missing = sorted(set(children) - set(names))
    if missing:
        raise ConfigurationError(f"hub {vehicle.bodies.names[hub]!r} carries {missing}, which "
                                 f"the BSM setup would leave out: name them")


def _parallel_axis(mass: float, r: np.ndarray) -> np.ndarray:
    """Inertia (kg m^2) of a point mass at r (m) about the origin."""
    return mass * (float(r @ r) * np.eye(3) - np.outer(r, r))


def balanced_wheel_hub(vehicle: VehicleDescription, hub: str,
                       wheels: tuple[str, ...]) -> tuple[RigidHub, RigidHub, list[BalancedWheel]]:
    """The hub BSM's ``BalancedWheels`` model needs, the hub body alone, and the wheels.

    Returns ``(lumped, alone, wheels)``: ``lumped`` carries the hub body and every
    wheel's mass and whole inertia (spin axis included) about the composite
    centre of mass, the setup in which BSM and the hinged-body model describe the
    same mechanics; ``alone`` is the hub body only, the naive setup.

    Each wheel must be a child of the hub on one hinge, with its centre of mass
    on the hinge axis and an inertia axisymmetric about it (a balanced wheel):
    otherwise ConfigurationError says which, since BSM's balanced model cannot
    represent it.
    """
    h, alone = _hub_alone(vehicle, hub)
    _check_children(vehicle, h, wheels)
    out: list[BalancedWheel] = []
    parts = [(alone.mass, alone.r_BcB_B, alone.I_Bc_B)]
    for name in wheels:
        b, j = _child_on_hinge(vehicle, h, name)
        R, p = _pose_in_parent(vehicle, b)
        a = R @ vehicle.joints.axis[j]
        com = p + R @ vehicle.bodies.com[b]
        anchor = p + R @ vehicle.joints.anchor[j]
        I_B = R @ vehicle.bodies.inertia[b] @ R.T
        scale = float(np.trace(I_B))
        off_axis = np.cross(com - anchor, a)
        if np.linalg.norm(off_axis) > _SYMMETRY_RTOL * max(1.0, float(np.linalg.norm(com))):
            raise ConfigurationError(
                f"wheel {name!r}: its centre of mass is {np.linalg.norm(off_axis):.3g} m off "
                "its spin axis; BSM's BalancedWheels model needs it on the axis "
                "(JitterFullyCoupled models an offset)")
        Js = float(a @ I_B @ a)
        Jt = (scale - Js) / 2.0
        balanced = Js * np.outer(a, a) + Jt * (np.eye(3) - np.outer(a, a))
        if np.abs(I_B - balanced).max() > _SYMMETRY_RTOL * scale:
            raise ConfigurationError(f"wheel {name!r}: its inertia is not axisymmetric about "
                                     f"its spin axis {a}; BSM's BalancedWheels model needs it")
        mass = float(vehicle.bodies.mass[b])
        out.append(BalancedWheel(vehicle.joints.names[j], a, com, Js, Jt, mass))
        parts.append((mass, com, I_B))
    M = sum(m for m, _, _ in parts)
    c = sum(m * r for m, r, _ in parts) / M
    I_c = sum(I + _parallel_axis(m, r - c) for m, r, I in parts)
    return RigidHub(M, c, I_c), alone, out


def hinged_panels(vehicle: VehicleDescription, hub: str,
                  panels: tuple[str, ...]) -> tuple[RigidHub, list[HingedPanel]]:
    """The hub body and BSM's hinged-rigid-body parameters of each of ``panels``.

    The panels must be all the hub's children, each on one hinge, its centre of
    mass off the hinge axis, its inertia diagonal in the frame BSM builds (s1 from
    S toward the axis, perpendicular to it; s2 the hinge axis; s3 = s1 x s2);
    ConfigurationError otherwise. BSM's hinge point H is the foot of the
    perpendicular from S to the hinge axis.
    """
    h, alone = _hub_alone(vehicle, hub)
    _check_children(vehicle, h, panels)
    return alone, [_hinged_panel(vehicle, h, name) for name in panels]


def _hinged_panel(vehicle: VehicleDescription, hub: int, panel: str) -> HingedPanel:
    b, j = _child_on_hinge(vehicle, hub, panel)
    R, p = _pose_in_parent(vehicle, b)
    s2 = R @ vehicle.joints.axis[j]
    anchor = p + R @ vehicle.joints.anchor[j]
    rho = p + R @ vehicle.bodies.com[b] - anchor
    along = float(rho @ s2)
    radial = rho - along * s2
    d = float(np.linalg.norm(radial))
    if d <= _SYMMETRY_RTOL * max(1.0, float(np.linalg.norm(rho))):
        raise ConfigurationError(f"panel {panel!r}: its centre of mass is on the hinge axis; "
                                 "BSM's hinged rigid body needs d > 0")
    s1 = -radial / d
    dcm_HB = np.vstack([s1, s2, np.cross(s1, s2)])
    I_S = dcm_HB @ R @ vehicle.bodies.inertia[b] @ R.T @ dcm_HB.T
    if np.abs(I_S - np.diag(np.diag(I_S))).max() > _SYMMETRY_RTOL * float(np.trace(I_S)):
        raise ConfigurationError(f"panel {panel!r}: its inertia is not diagonal in the hinge "
                                 f"frame (s1 toward the hinge, s2 the axis): {I_S.tolist()}; "
                                 "BSM's hinged rigid body assumes it is")
    q0 = float(vehicle.qpos0[vehicle.joints.qpos_adr[j]])
    return HingedPanel(
        joint=vehicle.joints.names[j], mass=float(vehicle.bodies.mass[b]),
        IPntS_S=np.diag(I_S).copy(), d=d, r_HB_B=anchor + along * s2, dcm_HB=dcm_HB,
        k=float(vehicle.joints.stiffness[j]), c=float(vehicle.joints.damping[j]),
        theta_ref=float(vehicle.joints.springref[j]) - q0, theta_offset=q0)


class FieldAtMassCentre:
    """``model``'s field at the mass centre of the target bodies, on every one of them.

    BSM's ``Spacecraft`` applies gravity to the total mass at the composite centre
    of mass: no gravity-gradient torque. mbsim's ``NBodyGravity`` applies each
    body's gravity at that body's centre of mass, which yields the gradient torque
    (NOTES.md). Given as the gravity source, this reproduces BSM's gravity in mbsim.
    It has no potential: the field depends on all the points at once.

    Args:
        model: The field (e.g. ``PointMassGravityModel``).
        masses: The target bodies' masses (kg), in the order of
            ``add_gravity_target``; every target must be listed.
    """

    def __init__(self, model: GravityModel, masses: np.ndarray) -> None:
        self.model = model
        self.weights = np.asarray(masses, dtype=float) / float(np.sum(masses))

    def acceleration(self, r_PS_N: np.ndarray) -> np.ndarray:
        """The acceleration (m/s^2), shape (n, 3), at the mass centre of the n points."""
        r = np.asarray(r_PS_N, dtype=float)
        if r.shape != (len(self.weights), 3):
            raise ConfigurationError(f"FieldAtMassCentre: {len(self.weights)} target masses "
                                     f"given, positions of shape {r.shape} received")
        a = self.model.acceleration((self.weights @ r)[None, :])
        return np.repeat(a, len(self.weights), axis=0)

    def __repr__(self) -> str:
        return f"FieldAtMassCentre({self.model!r}, weights={self.weights.tolist()})"
