r"""Cascaded six-DOF control of a hub with thrusters on two robotic arms.

The vehicle of the paper's third scenario (Appendix C, ``arm_thrusters.xml``):
a hub B with two arms k = 1, 2. Each arm has a base body A_k on two hinges
(about A's x, then A's y axis, both through the base-joint anchor J_k) and a
tip body on two hinges (about the tip's z, then its y axis, both through the
tip-joint centre O_k). The thruster sits on the tip's x axis and thrusts along
the tip's -x axis, so **its line of action passes through O_k whatever the tip
angles are**: the tip joints form a two-axis gimbal that points the thrust,
and the thrust's moment about any point depends only on O_k, which the base
joints alone place. This is what decouples allocation from pointing below.

Three models, talking only through messages (run them in this order in one
fixed-rate task, e.g. 10 Hz):

1. :class:`HubPoseFeedback` (outer loop): a force in N and a torque in B that
   regulate the hub origin's position and the hub attitude.
2. :class:`ArmThrusterAllocation`: two thrust magnitudes, a residual hub
   torque, and joint angle and rate commands that point the thrusters.
3. :class:`ArmJointControl` (inner loop): PD joint torques, a static
   feedforward that holds each arm against its thrust, and the hub torque:
   the residual torque plus the cancellation of the joint motors' reaction.

The equations are in each class's docstring; the scenario
``mbsim/scenarios/arm_thrusters.py`` documents the whole design and its gains.
Geometry (arm layout, CoM) is given to the constructors; nothing here calls
a scene or a backend.

Joint order everywhere (the paper's Listing 8): arm 1 base x, base y, tip z,
tip y, then arm 2 in the same order. Frames: N inertial, B hub, A_k arm base
body; all vectors in B unless named otherwise. Units SI, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim.attitude import mrp_to_dcm, sub_mrp
from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.fsw.messages import CmdForceBodyMsg, CmdForceInertialMsg, CmdTorqueBodyMsg
from mbsim.messages import (
    FrameStateMsg,
    InMsg,
    ScalarJointStateMsg,
    SingleActuatorMsg,
    TorqueAtSiteMsg,
    wiring_version,
)
from mbsim.model import Model

__all__ = [
    "ArmLayout",
    "arm_kinematics",
    "pointing_angles",
    "allocate_wrench",
    "HubPoseFeedback",
    "ArmThrusterAllocation",
    "ArmJointControl",
    "N_ARMS",
    "N_JOINTS",
]

N_ARMS = 2
JOINTS_PER_ARM = 4
N_JOINTS = N_ARMS * JOINTS_PER_ARM
_EX = np.array([1.0, 0.0, 0.0])


# -- geometry ------------------------------------------------------------------

@dataclass(frozen=True)
class ArmLayout:
    """Geometry of one arm, as the flight software knows it.

    Attributes:
        r_JB_B: (3,) base-joint anchor J relative to the hub origin, in B (m).
        dcm_BA0: (3, 3) arm-base frame at zero base angles, columns in B
            (maps A0 components to B components).
        r_OJ_A: (3,) tip-joint centre O relative to J, in the arm-base frame A (m).
    """

    r_JB_B: np.ndarray
    dcm_BA0: np.ndarray
    r_OJ_A: np.ndarray

    if TYPE_CHECKING:
        # Set by __post_init__. Declared for the type checker only: at run time they
        # are plain instance attributes, not dataclass fields (__init__, repr, eq, hash).
        _J: Vec = field(init=False)  # r_JB_B
        _cols: tuple[Vec, Vec, Vec] = field(init=False)  # columns of dcm_BA0
        _boom: Vec = field(init=False)  # r_OJ_A

    @classmethod
    def of(cls, r_JB_B: ArrayLike, dcm_BA0: ArrayLike, r_OJ_A: ArrayLike,
           owner: str = "ArmLayout") -> ArmLayout:
        """Checked constructor (copies; ``dcm_BA0`` must be a rotation)."""
        r = _checks.array(owner, "r_JB_B", r_JB_B, (3,))
        dcm = _checks.array(owner, "dcm_BA0", dcm_BA0, (3, 3))
        if not np.allclose(dcm @ dcm.T, np.eye(3), atol=1e-9) or np.linalg.det(dcm) < 0:
            raise ConfigurationError(
                f"{owner}: dcm_BA0 must be a rotation matrix, got {dcm.tolist()}")
        boom = _checks.array(owner, "r_OJ_A", r_OJ_A, (3,))
        return cls(r, dcm, boom)

    def __post_init__(self) -> None:
        # Float-tuple copies for the flight software's per-tick arithmetic.
        object.__setattr__(self, "_J", tuple(np.asarray(self.r_JB_B, dtype=float).tolist()))
        object.__setattr__(self, "_cols", tuple(tuple(c) for c in
                                                np.asarray(self.dcm_BA0, dtype=float).T.tolist()))
        object.__setattr__(self, "_boom", tuple(np.asarray(self.r_OJ_A, dtype=float).tolist()))


# Three-vectors as float tuples: numpy's per-call overhead on 3-vectors costs more
# than the arithmetic (the flight software runs these a few times per tick).
Vec = tuple[float, float, float]


def _t(v: ArrayLike) -> Vec:
    x, y, z = np.asarray(v, dtype=float).reshape(3).tolist()
    return (x, y, z)


def _add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _mul(k: float, a: Vec) -> Vec:
    return (k * a[0], k * a[1], k * a[2])


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross3(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _comb(a: float, u: Vec, b: float, v: Vec) -> Vec:
    return (a * u[0] + b * v[0], a * u[1] + b * v[1], a * u[2] + b * v[2])


def _arm_kin(arm: ArmLayout, t1: float, t2: float, t3: float, t4: float
             ) -> tuple[tuple[Vec, Vec, Vec], Vec, Vec, Vec, Vec]:
    """(columns of [B A], O, a_x, a_y, d) of one arm, as float tuples; see arm_kinematics."""
    cols = arm._cols  # columns of [B A0]
    c1, s1, c2, s2 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
    # [B A0] R_x(t1): columns a0, c1 a1 + s1 a2, -s1 a1 + c1 a2; then R_y(t2).
    x0 = cols[0]
    x1 = _comb(c1, cols[1], s1, cols[2])
    x2 = _comb(-s1, cols[1], c1, cols[2])
    a0 = _comb(c2, x0, -s2, x2)
    a2 = _comb(s2, x0, c2, x2)
    b = arm._boom
    r_O = (arm._J[0] + b[0] * a0[0] + b[1] * x1[0] + b[2] * a2[0],
           arm._J[1] + b[0] * a0[1] + b[1] * x1[1] + b[2] * a2[1],
           arm._J[2] + b[0] * a0[2] + b[1] * x1[2] + b[2] * a2[2])
    c3, s3, c4, s4 = math.cos(t3), math.sin(t3), math.cos(t4), math.sin(t4)
    e0, e1, e2 = c3 * c4, s3 * c4, -s4  # R_z(t3) R_y(t4) e_x: the tip's x axis in A
    d = (-(e0 * a0[0] + e1 * x1[0] + e2 * a2[0]), -(e0 * a0[1] + e1 * x1[1] + e2 * a2[1]),
         -(e0 * a0[2] + e1 * x1[2] + e2 * a2[2]))
    return (a0, x1, a2), r_O, x0, x1, d


def arm_kinematics(arm: ArmLayout, theta: Sequence[float]) -> dict[str, np.ndarray]:
    """Forward kinematics of one arm for its joint angles (base x, base y, tip z, tip y).

    Joints of one body compose in order (MuJoCo's convention): the arm base
    frame is ``[B A] = [B A0] R_x(t1) R_y(t2)``; the tip frame relative to it
    is ``R_z(t3) R_y(t4)``. Returns, in B components:

    * ``dcm_BA`` (3, 3): arm-base frame;
    * ``r_OB_B`` (3,): tip-joint centre O (on the thrust line);
    * ``axis_x_B``, ``axis_y_B`` (3,): base joint axes (orthogonal);
    * ``d_B`` (3,): unit direction of the thrust (the tip's -x axis).
    """
    t1, t2, t3, t4 = (float(v) for v in theta)
    cols, r_O, ax, ay, d = _arm_kin(arm, t1, t2, t3, t4)
    return {"dcm_BA": np.array(cols).T, "r_OB_B": np.array(r_O), "axis_x_B": np.array(ax),
            "axis_y_B": np.array(ay), "d_B": np.array(d)}


def pointing_angles(d_A: ArrayLike) -> tuple[float, float]:
    """Tip angles (t3, t4) that point the thrust (tip -x axis) along unit ``d_A``.

    With ``e = -d_A`` the tip's x axis in A, ``R_z(t3) R_y(t4) e_x =
    (c3 c4, s3 c4, -s4) = e`` gives ``t4 = -asin(e_z)``, ``t3 = atan2(e_y, e_x)``
    (t3 in (-pi, pi], t4 in [-pi/2, pi/2]; t3 is arbitrary at |e_z| = 1).
    """
    x, y, z = _mul(-1.0, _t(d_A))
    n = math.sqrt(x * x + y * y + z * z)
    return math.atan2(y, x), -math.asin(min(1.0, max(-1.0, z / n)))


def _allocate(F: Vec, L: Vec, r1: Vec, r2: Vec, max_thrust: float, min_thrust: float,
              tan_cone: float) -> tuple[Vec, Vec, float, float, Vec, float, float]:
    """allocate_wrench on float tuples (r_k relative to C): (F_1, F_2, T_1, T_2, L_res, s, beta)."""
    mid, ell = _mul(0.5, _add(r1, r2)), _mul(0.5, _sub(r1, r2))
    ell2 = _dot(ell, ell)
    if not ell2 > 1e-12:
        raise ConfigurationError("allocate_wrench: the two thrust lines' centres coincide")
    u = _mul(1.0 / math.sqrt(ell2), ell)
    tau = _sub(L, _cross3(mid, F))
    L_res = _mul(_dot(tau, u), u)
    D = _mul(1.0 / ell2, _cross3(tau, ell))
    F0 = (_mul(0.5, _add(F, D)), _mul(0.5, _sub(F, D)))
    h = (_mul(-1.0, u), u)
    beta = -math.inf
    for k in range(N_ARMS):
        a = _dot(F0[k], h[k])
        perp = _comb(1.0, F0[k], -a, h[k])
        beta = max(beta, max(math.sqrt(_dot(perp, perp)) / tan_cone, min_thrust) - a)
    F1, F2 = _comb(1.0, F0[0], beta, h[0]), _comb(1.0, F0[1], beta, h[1])
    T1, T2 = math.sqrt(_dot(F1, F1)), math.sqrt(_dot(F2, F2))
    scale = 1.0
    if max(T1, T2) > max_thrust:
        scale = max_thrust / max(T1, T2)
        F1, F2, T1, T2 = _mul(scale, F1), _mul(scale, F2), scale * T1, scale * T2
    return F1, F2, T1, T2, L_res, scale, beta


def allocate_wrench(force_B: ArrayLike, torque_B: ArrayLike, r_O1_B: ArrayLike,
                    r_O2_B: ArrayLike, r_CB_B: ArrayLike, *, max_thrust: float,
                    min_thrust: float, max_cone_angle: float) -> dict[str, Any]:
    r"""Split a force and a torque about C between two point thrusters and a hub torque.

    Thruster k delivers a force vector F_k through O_k (any direction). With
    r_k = O_k - C, m = (r_1 + r_2)/2, l = (r_1 - r_2)/2, u = l/|l|::

        tau'  = L - m x F                     torque left after F acts at the mid-point
        L_res = (tau' . u) u                  no pair of forces through O_1, O_2 has a
                                              moment about their line: the hub makes it
        D     = tau' x l / |l|^2              so that l x D = tau' - L_res, D perp. l
        F_k0  = (F +- D)/2                    minimum-norm exact split
        F_1   = F_10 - beta u,  F_2 = F_20 + beta u      (h_1 = -u, h_2 = u: each
                                              thruster's axis towards the other one)

    The pair ``-+ beta u`` lies on the line O_1 O_2: it adds no force and no
    torque (the null space of the allocation). ``beta`` is the smallest value
    that puts each F_k inside a cone of half-angle ``max_cone_angle`` about
    h_k with an axial component >= ``min_thrust``::

        a_k = F_k0 . h_k,  p_k = |F_k0 - a_k h_k|
        beta = max_k ( max(p_k / tan(max_cone_angle), min_thrust) - a_k )

    so thrust directions stay defined and continuous (never a zero thrust
    vector) and the gimbals stay within the cone; as both T_k grow with beta
    there, it is also the least thrust with these properties. Thrust
    magnitudes ``T_k = |F_k| >= min_thrust > 0`` are non-negative by
    construction. If max T_k exceeds ``max_thrust``, both F_k are scaled by
    ``s = max_thrust / max T_k``: the thrusters then deliver ``s (F, L - L_res)``
    (direction kept); ``L_res`` is not scaled.

    Returns a dict: ``F_B`` (2, 3) thrust vectors, ``T`` (2,), ``d_B`` (2, 3)
    unit directions, ``L_res_B`` (3,), ``scale`` s, ``beta``.
    """
    c = _t(r_CB_B)
    F1, F2, T1, T2, L_res, scale, beta = _allocate(
        _t(force_B), _t(torque_B), _sub(_t(r_O1_B), c), _sub(_t(r_O2_B), c), float(max_thrust),
        float(min_thrust), math.tan(max_cone_angle))
    return {"F_B": np.array([F1, F2]), "T": np.array([T1, T2]),
            "d_B": np.array([_mul(1.0 / T1, F1), _mul(1.0 / T2, F2)]),
            "L_res_B": np.array(L_res), "scale": scale, "beta": beta}


# -- models ----------------------------------------------------------------------

class _Bound:
    """Payload views of a model's inputs, resolved once per wiring change."""

    # Set by ArmJointControl._bind: views of the inputs' 0-d (or (3,)) payload arrays.
    cmd: list[np.ndarray]
    cmd_dot: list[np.ndarray]
    q: list[np.ndarray]
    qd: list[np.ndarray]
    thrust: list[np.ndarray]
    L_res: np.ndarray

    def __init__(self) -> None:
        self.version = -1


class HubPoseFeedback(Model):
    r"""Outer loop: PD on the hub origin's position, MRP PD on the hub attitude.

    ::

        F_N = -m (omega_t^2 (r_BN_N - r_ref_N) + 2 zeta_t omega_t v_BN_N)
        sigma_BR = sigma_BN (-) sigma_RN           (sub_mrp; R is a fixed target)
        L_B = -K sigma_BR - [P] omega_BN_B + omega_BN_B x [I] omega_BN_B
        K   = 4 omega_a^2 I_bar,  I_bar = tr[I]/3  (scalar)
        [P] = 2 zeta_a sqrt(K [I] / 4)             (symmetric matrix square root)
        F_B = [BN] F_N

    For small angles sigma ~ theta/4, so each principal axis i is a second-
    order system with natural frequency sqrt(K / (4 I_i)) and damping ratio
    zeta_a; the scalar K keeps the law in the globally stabilising MRP family
    (Lyapunov V = 1/2 w'[I]w + 2K ln(1 + sigma'sigma), dV/dt = -w'[P]w).

    Args:
        mass: total mass m (kg).
        I_sc_B: (3, 3) inertia about the system CoM, B axes (kg m^2).
        omega_t, zeta_t: translational bandwidth (rad/s) and damping ratio.
        omega_a, zeta_a: attitude bandwidth (rad/s, about I_bar) and damping ratio.
        r_ref_N: (3,) target position of the hub origin (m).
        sigma_RN: (3,) target attitude (MRP, -).
    Input:
        sc_states_in_msg (FrameStateMsg): the hub origin frame's state.
    Outputs:
        cmd_force_out_msg (CmdForceBodyMsg): F_B.
        cmd_force_inertial_out_msg (CmdForceInertialMsg): F_N.
        cmd_torque_out_msg (CmdTorqueBodyMsg): L_B, about the system CoM.
    """

    def __init__(self, mass: float, I_sc_B: ArrayLike, omega_t: float, zeta_t: float,
                 omega_a: float, zeta_a: float, r_ref_N: ArrayLike = (0.0, 0.0, 0.0),
                 sigma_RN: ArrayLike = (0.0, 0.0, 0.0), name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        self.mass = _checks.scalar(owner, "mass", mass, positive=True)
        inertia = _checks.array(owner, "I_sc_B", I_sc_B, (3, 3))
        w, V = np.linalg.eigh(0.5 * (inertia + inertia.T))
        if not np.all(w > 0):
            raise ConfigurationError(f"{owner}: I_sc_B must be positive definite")
        self.I_sc_B = inertia
        self.omega_t = _checks.scalar(owner, "omega_t", omega_t, positive=True)
        self.zeta_t = _checks.scalar(owner, "zeta_t", zeta_t, positive=True)
        self.omega_a = _checks.scalar(owner, "omega_a", omega_a, positive=True)
        self.zeta_a = _checks.scalar(owner, "zeta_a", zeta_a, positive=True)
        self.r_ref_N = _checks.array(owner, "r_ref_N", r_ref_N, (3,))
        self.sigma_RN = _checks.array(owner, "sigma_RN", sigma_RN, (3,))
        self.K = 4.0 * self.omega_a ** 2 * float(np.trace(inertia)) / 3.0
        self.P = 2.0 * self.zeta_a * (V * np.sqrt(self.K * w / 4.0)) @ V.T

        self.sc_states_in_msg = InMsg(FrameStateMsg, owner=self, name="sc_states_in_msg")
        self.cmd_force_out_msg = CmdForceBodyMsg(f"{self.name}.cmd_force_out_msg")
        self.cmd_force_inertial_out_msg = CmdForceInertialMsg(
            f"{self.name}.cmd_force_inertial_out_msg")
        self.cmd_torque_out_msg = CmdTorqueBodyMsg(f"{self.name}.cmd_torque_out_msg")
        self._out_msgs = [self.cmd_force_inertial_out_msg, self.cmd_force_out_msg,
                          self.cmd_torque_out_msg]
        self._F_N = self.cmd_force_inertial_out_msg.payload.force_request_N
        self._F_B = self.cmd_force_out_msg.payload.force_request_B
        self._L = self.cmd_torque_out_msg.payload.torque_request_B
        self._r_ref = _t(self.r_ref_N)
        self._P = tuple(tuple(row) for row in self.P.tolist())
        self._I = tuple(tuple(row) for row in self.I_sc_B.tolist())
        self._version = -1

    def reset(self, t: float) -> None:
        self._version = -1

    def _bind(self) -> None:
        s = self.sc_states_in_msg.read()
        self._state = (s.r_BN_N, s.v_BN_N, s.sigma_BN, s.omega_BN_B)
        self._version = wiring_version()

    def update(self, t: float) -> None:
        if self._version != wiring_version():
            self._bind()
        r_N, v_N, sigma_BN, omega = self._state
        r, v, w = _sub(_t(r_N), self._r_ref), _t(v_N), _t(omega)
        kp, kd = self.omega_t ** 2, 2.0 * self.zeta_t * self.omega_t
        F_N = _comb(-self.mass * kp, r, -self.mass * kd, v)
        sigma_BR = _t(sub_mrp(sigma_BN, self.sigma_RN))
        P, I = self._P, self._I
        Iw = (_dot(I[0], w), _dot(I[1], w), _dot(I[2], w))
        gyro = _cross3(w, Iw)
        K = self.K
        L = tuple(-K * sigma_BR[i] - _dot(P[i], w) + gyro[i] for i in range(3))
        BN = mrp_to_dcm(sigma_BN).tolist()
        self._F_N[:] = F_N
        self._F_B[:] = (_dot(BN[0], F_N), _dot(BN[1], F_N), _dot(BN[2], F_N))
        self._L[:] = L
        for msg in self._out_msgs:
            msg.stamp(t)


def _arms(owner: str, arms: Sequence[ArmLayout]) -> tuple[ArmLayout, ...]:
    arms = tuple(arms)
    if len(arms) != N_ARMS or not all(isinstance(a, ArmLayout) for a in arms):
        raise ConfigurationError(f"{owner}: arms must be {N_ARMS} ArmLayout objects, got {arms!r}")
    return arms


class ArmThrusterAllocation(Model):
    r"""Allocation: thrusts, residual hub torque and joint commands from F_B, L_B.

    From the measured joint angles it computes each tip centre O_k and arm-base
    frame A_k (:func:`arm_kinematics`), splits the request with
    :func:`allocate_wrench` (thrust vectors F_k, magnitudes T_k >= 0, hub
    residual L_res) and points each thruster along d_k = F_k / T_k:

    * tip angles: ``(t3, t4) = pointing_angles([A_k B] d_k)`` (:func:`pointing_angles`),
      t3 unwrapped to the branch nearest its measured value;
    * base angles: held at ``base_angles`` (default 0: booms along +-x_B, the
      largest moment arm, plumes clear of the hub);
    * rate commands: the backward difference of successive angle commands over
      the time between updates, clamped to +-``max_joint_rate`` (0 at the first
      update and for the base joints).

    Since the thrust line passes through O_k, the thrusters then deliver
    ``sum F_k = F_B`` and ``sum (O_k - C) x F_k + L_res = L_B`` (times the
    saturation scale) as soon as the joints reach their commands.

    Args:
        arms: two :class:`ArmLayout`.
        r_CB_B: (3,) system CoM relative to the hub origin, B (m).
        max_thrust, min_thrust (N), max_cone_angle (rad): see :func:`allocate_wrench`.
        base_angles: (4,) base angle commands (arm 1 x, y, arm 2 x, y), rad.
        max_joint_rate: clamp of the rate commands (rad/s).
    Inputs:
        cmd_force_in_msg (CmdForceBodyMsg), cmd_torque_in_msg (CmdTorqueBodyMsg),
        joint_in_msgs (8 ScalarJointStateMsg): measured joint angles.
    Outputs:
        thr_force_out_msgs (2 SingleActuatorMsg): thrust magnitudes T_k (N).
        thr_force_vector_out_msgs (2 CmdForceBodyMsg): the allocated F_k, B (N).
        hub_torque_out_msg (CmdTorqueBodyMsg): L_res (N m).
        joint_cmd_out_msgs, joint_cmd_dot_out_msgs (8 ScalarJointStateMsg each).
    """

    def __init__(self, arms: Sequence[ArmLayout], r_CB_B: ArrayLike = (0.0, 0.0, 0.0), *,
                 max_thrust: float = 5.0, min_thrust: float = 0.25,
                 max_cone_angle: float = math.radians(45.0),
                 base_angles: ArrayLike = (0.0, 0.0, 0.0, 0.0), max_joint_rate: float = 0.5,
                 name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        self.arms = _arms(owner, arms)
        self.r_CB_B = _checks.array(owner, "r_CB_B", r_CB_B, (3,))
        self.max_thrust = _checks.scalar(owner, "max_thrust", max_thrust, positive=True)
        self.min_thrust = _checks.scalar(owner, "min_thrust", min_thrust, positive=True)
        if self.min_thrust > self.max_thrust:
            raise ConfigurationError(
                f"{owner}: min_thrust {min_thrust} exceeds max_thrust {max_thrust}")
        self.max_cone_angle = _checks.scalar(owner, "max_cone_angle", max_cone_angle, positive=True)
        if not self.max_cone_angle < math.pi / 2:
            raise ConfigurationError(
                f"{owner}: max_cone_angle must be < pi/2, got {max_cone_angle}")
        self.base_angles = _checks.array(owner, "base_angles", base_angles, (2 * N_ARMS,))
        self.max_joint_rate = _checks.scalar(owner, "max_joint_rate", max_joint_rate, positive=True)

        self.cmd_force_in_msg = InMsg(CmdForceBodyMsg, owner=self, name="cmd_force_in_msg")
        self.cmd_torque_in_msg = InMsg(CmdTorqueBodyMsg, owner=self, name="cmd_torque_in_msg")
        self.joint_in_msgs = [InMsg(ScalarJointStateMsg, owner=self, name=f"joint_in_msgs[{i}]")
                              for i in range(N_JOINTS)]
        self.thr_force_out_msgs = [SingleActuatorMsg(f"{self.name}.thr_force_out_msgs[{k}]")
                                   for k in range(N_ARMS)]
        self.thr_force_vector_out_msgs = [
            CmdForceBodyMsg(f"{self.name}.thr_force_vector_out_msgs[{k}]") for k in range(N_ARMS)]
        self.hub_torque_out_msg = CmdTorqueBodyMsg(f"{self.name}.hub_torque_out_msg")
        self.joint_cmd_out_msgs = [ScalarJointStateMsg(f"{self.name}.joint_cmd_out_msgs[{i}]")
                                   for i in range(N_JOINTS)]
        self.joint_cmd_dot_out_msgs = [
            ScalarJointStateMsg(f"{self.name}.joint_cmd_dot_out_msgs[{i}]")
            for i in range(N_JOINTS)]
        # Output payload views and float copies of the parameters, for the per-tick path.
        self._thr = [m.payload.input for m in self.thr_force_out_msgs]
        self._thr_vec = [m.payload.force_request_B for m in self.thr_force_vector_out_msgs]
        self._hub = self.hub_torque_out_msg.payload.torque_request_B
        self._cmd_out = [m.payload.state for m in self.joint_cmd_out_msgs]
        self._rate_out = [m.payload.state for m in self.joint_cmd_dot_out_msgs]
        self._out_msgs = [*self.thr_force_out_msgs, *self.thr_force_vector_out_msgs,
                          self.hub_torque_out_msg, *self.joint_cmd_out_msgs,
                          *self.joint_cmd_dot_out_msgs]
        self._c = _t(self.r_CB_B)
        self._base = [float(x) for x in self.base_angles]
        self._tan_cone = math.tan(self.max_cone_angle)
        self._cmd_prev: list[float] | None = None
        self._t_prev: float | None = None
        self._version = -1
        #: The last allocation (see :func:`allocate_wrench`), for inspection.
        self.last: dict[str, Any] = {}

    def reset(self, t: float) -> None:
        self._cmd_prev, self._t_prev = None, None
        self.last = {}
        self._version = -1

    def _bind(self) -> None:
        # Payloads are views of the writers' arrays: resolve them once per wiring.
        self._theta = [m.read().state for m in self.joint_in_msgs]
        self._F = self.cmd_force_in_msg.read().force_request_B
        self._L = self.cmd_torque_in_msg.read().torque_request_B
        self._version = wiring_version()

    def update(self, t: float) -> None:
        if self._version != wiring_version():
            self._bind()
        theta = [float(x) for x in self._theta]
        kin = [_arm_kin(arm, *theta[4 * k : 4 * k + 4]) for k, arm in enumerate(self.arms)]
        c = self._c
        F1, F2, T1, T2, L_res, scale, beta = _allocate(
            _t(self._F), _t(self._L), _sub(kin[0][1], c), _sub(kin[1][1], c), self.max_thrust,
            self.min_thrust, self._tan_cone)
        cmd = []
        for k, (Fk, Tk) in enumerate(((F1, T1), (F2, T2))):
            cols = kin[k][0]
            d_A = (_dot(cols[0], Fk) / Tk, _dot(cols[1], Fk) / Tk, _dot(cols[2], Fk) / Tk)
            t3, t4 = pointing_angles(d_A)
            t3 += 2.0 * math.pi * round((theta[4 * k + 2] - t3) / (2.0 * math.pi))
            cmd += [self._base[2 * k], self._base[2 * k + 1], t3, t4]
        prev, t_prev = self._cmd_prev, self._t_prev
        if prev is None or t_prev is None or not t - t_prev > 0:
            rate = [0.0] * N_JOINTS
        else:
            dt = t - t_prev
            lim = self.max_joint_rate
            rate = [min(lim, max(-lim, (a - b) / dt)) for a, b in zip(cmd, prev)]
        self._cmd_prev, self._t_prev = cmd, t

        self._thr[0][()] = T1
        self._thr[1][()] = T2
        self._thr_vec[0][:] = F1
        self._thr_vec[1][:] = F2
        self._hub[:] = L_res
        for i in range(N_JOINTS):
            self._cmd_out[i][()] = cmd[i]
            self._rate_out[i][()] = rate[i]
        for msg in self._out_msgs:
            msg.stamp(t)
        self.last = {"F_B": np.array([F1, F2]), "T": np.array([T1, T2]),
                     "d_B": np.array([_mul(1.0 / T1, F1), _mul(1.0 / T2, F2)]),
                     "L_res_B": np.array(L_res), "scale": scale, "beta": beta}

    def state_dict(self) -> dict[str, Any]:
        return {"cmd_prev": None if self._cmd_prev is None else list(self._cmd_prev),
                "t_prev": self._t_prev}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        prev = state["cmd_prev"]
        self._cmd_prev = None if prev is None else [float(x) for x in prev]
        self._t_prev = state["t_prev"]


class ArmJointControl(Model):
    r"""Inner loop: joint PD torques with a static feedforward, and the hub torque.

    For joint i (order of the module docstring)::

        u_i = K_p,i (theta*_i - theta_i) + K_d,i (theta_dot*_i - theta_dot_i) + u_ff,i,
        clamped to +-max_torque_i

    Feedforward (base joints only): the thrust T_k d_k through O_k has the
    moment M_k = (O_k - J_k) x T_k d_k about the base anchor J_k; the two
    orthogonal base axes a_x, a_y hold it (the third component is carried by
    the joint structure), so ``u_ff = -a . M_k`` for a = a_x, a_y. d_k comes
    from the *measured* angles (the thrust as it acts). The tip joints need no
    feedforward: the thrust line passes through their axes' intersection.

    Hub torque (onto the hub, B axes)::

        T_h = L_res + sum_{base joints} (u_i - u_ff,i) a_i

    A hinge torque u_i on the arm reacts as -u_i a_i on the hub (exactly, as
    the two base axes are orthogonal); the hub torque actuator cancels that
    reaction for the joint-motion part of u_i, so arm motions do not torque
    the hub. The holding part u_ff is deliberately *not* cancelled: its
    reaction is how the thrust moment (O_k - J_k) x F_k reaches the hub, so
    that the hub feels each thrust as if the arm were rigid, which is what the
    allocation assumes. (Cancelling it too would remove the base-axis
    components of that moment: the thrusters would lose most of their pitch
    authority.) The tip motors react on the arm bases, where the base motors
    hold them. ``cancel_reaction=False`` sends L_res only (for comparison).

    Args:
        arms: two :class:`ArmLayout`.
        K_p, K_d: (8,) gains (N m/rad, N m s/rad), or scalars.
        max_torque: (8,) or scalar clamp (N m).
        cancel_reaction: see above.
    Inputs:
        joint_cmd_in_msgs, joint_cmd_dot_in_msgs, joint_in_msgs, joint_dot_in_msgs
            (8 ScalarJointStateMsg each): commands and measurements.
        thr_force_in_msgs (2 SingleActuatorMsg, optional, default 0): thrusts T_k.
        hub_torque_in_msg (CmdTorqueBodyMsg, optional, default 0): L_res.
    Outputs:
        joint_torque_out_msgs (8 SingleActuatorMsg): u_i (N m).
        hub_torque_out_msg (TorqueAtSiteMsg): T_h in the hub origin frame (N m).
    """

    def __init__(self, arms: Sequence[ArmLayout], K_p: ArrayLike, K_d: ArrayLike,
                 max_torque: ArrayLike = np.inf, cancel_reaction: bool = True,
                 name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        self.arms = _arms(owner, arms)
        self.K_p = _checks.array(owner, "K_p", K_p, (N_JOINTS,), broadcast=True, nonnegative=True)
        self.K_d = _checks.array(owner, "K_d", K_d, (N_JOINTS,), broadcast=True, nonnegative=True)
        self.max_torque = _checks.array(owner, "max_torque", max_torque, (N_JOINTS,),
                                        broadcast=True, positive=True, allow_inf=True)
        if not isinstance(cancel_reaction, bool):
            raise ConfigurationError(f"{owner}: cancel_reaction must be True or False")
        self.cancel_reaction = cancel_reaction

        def inputs(label: str) -> list[InMsg]:
            return [InMsg(ScalarJointStateMsg, owner=self, name=f"{label}[{i}]")
                    for i in range(N_JOINTS)]

        self.joint_cmd_in_msgs = inputs("joint_cmd_in_msgs")
        self.joint_cmd_dot_in_msgs = inputs("joint_cmd_dot_in_msgs")
        self.joint_in_msgs = inputs("joint_in_msgs")
        self.joint_dot_in_msgs = inputs("joint_dot_in_msgs")
        self.thr_force_in_msgs = [
            InMsg(SingleActuatorMsg, owner=self, name=f"thr_force_in_msgs[{k}]", optional=True)
            for k in range(N_ARMS)]
        self.hub_torque_in_msg = InMsg(CmdTorqueBodyMsg, owner=self, name="hub_torque_in_msg",
                                       optional=True)
        self.joint_torque_out_msgs = [SingleActuatorMsg(f"{self.name}.joint_torque_out_msgs[{i}]")
                                      for i in range(N_JOINTS)]
        self.hub_torque_out_msg = TorqueAtSiteMsg(f"{self.name}.hub_torque_out_msg")
        self._bound = _Bound()
        self._u_out = [m.payload.input for m in self.joint_torque_out_msgs]
        self._hub_out = self.hub_torque_out_msg.payload.torque_S
        self._out_msgs = [*self.joint_torque_out_msgs, self.hub_torque_out_msg]
        self._Kp, self._Kd = self.K_p.tolist(), self.K_d.tolist()
        self._u_max = self.max_torque.tolist()

    def _bind(self) -> None:
        b = self._bound
        b.cmd = [m.read().state for m in self.joint_cmd_in_msgs]
        b.cmd_dot = [m.read().state for m in self.joint_cmd_dot_in_msgs]
        b.q = [m.read().state for m in self.joint_in_msgs]
        b.qd = [m.read().state for m in self.joint_dot_in_msgs]
        b.thrust = [m.read().input for m in self.thr_force_in_msgs]
        b.L_res = self.hub_torque_in_msg.read().torque_request_B
        b.version = wiring_version()

    def reset(self, t: float) -> None:
        self._bound.version = -1

    def update(self, t: float) -> None:
        b = self._bound
        if b.version != wiring_version():
            self._bind()
        q = [float(x) for x in b.q]
        err = [float(c) - x for c, x in zip(b.cmd, q)]
        err_dot = [float(c) - float(x) for c, x in zip(b.cmd_dot, b.qd)]
        Kp, Kd, u_max = self._Kp, self._Kd, self._u_max
        u = [Kp[i] * err[i] + Kd[i] * err_dot[i] for i in range(N_JOINTS)]
        T_h = _t(b.L_res)
        for k, arm in enumerate(self.arms):
            _, r_O, ax, ay, d = _arm_kin(arm, *q[4 * k : 4 * k + 4])
            M = _cross3(_sub(r_O, arm._J), _mul(float(b.thrust[k]), d))
            ff = (-_dot(ax, M), -_dot(ay, M), 0.0, 0.0)
            for j in range(4):
                i = 4 * k + j
                u[i] = min(u_max[i], max(-u_max[i], u[i] + ff[j]))
            if self.cancel_reaction:
                T_h = _add(T_h, _comb(u[4 * k] - ff[0], ax, u[4 * k + 1] - ff[1], ay))
        for i in range(N_JOINTS):
            self._u_out[i][()] = u[i]
        self._hub_out[:] = T_h
        for msg in self._out_msgs:
            msg.stamp(t)
