"""The cross-validation against Basilisk's back-substitution method (benchmarks/bsm_*.py).

Without Basilisk: the BSM parameters read from a vehicle file describe the same
mechanics as the file, i.e. the mass matrix of BSM's equations (the lumped hub
and its balanced wheels; the hub and its hinged panel) equals MuJoCo's of the
file, to round-off, at any wheel or hinge angle; and what BSM cannot represent
is refused by name. With Basilisk (the ``bench`` extra; skipped in CI): short
runs of both scenarios agree with mbsim on both backends (the numbers of the
full runs are in docs/bsm_validation.md).
"""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mbsim.errors import ConfigurationError
from mbsim.vehicle import load_vehicle

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.append(str(BENCH))  # appended: its module names must not shadow installed ones

from bsm_setup import balanced_wheel_hub, hinged_panels  # noqa: E402

RW_MODEL = Path(__file__).resolve().parents[1] / "mbsim" / "vehicles" / "reaction_wheels.xml"
PANEL_MODEL = BENCH / "hinged_panel.xml"


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def _mujoco_mass_matrix(m: mujoco.MjModel, hinge_q: np.ndarray) -> np.ndarray:
    """MuJoCo's mass matrix with the hub at identity attitude (its free-joint linear
    velocity is then in hub axes, as BSM's) and the hinges at ``hinge_q`` (rad)."""
    d = mujoco.MjData(m)
    d.qpos[7:] = hinge_q
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M


def _rigid(mass: float, I: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Mass matrix term of a body whose CoM velocity and angular velocity are J @ u."""
    return J.T @ np.block([[mass * np.eye(3), np.zeros((3, 3))],
                           [np.zeros((3, 3)), I]]) @ J


def _hub_jacobian(c: np.ndarray, nv: int) -> np.ndarray:
    """[v_C; omega] of the hub's CoM at c from u = [v_B, omega, joint rates...]."""
    J = np.zeros((6, nv))
    J[:3, :3] = np.eye(3)
    J[:3, 3:6] = -_skew(c)
    J[3:, 3:6] = np.eye(3)
    return J


@pytest.mark.parametrize("wheel_angles", [(0.0, 0.0, 0.0), (0.7, -2.1, 3.0)])
def test_balanced_wheel_hub_has_the_files_mass_matrix(wheel_angles: tuple) -> None:
    # BSM's BalancedWheels equations are those of the kinetic energy
    # 1/2 M |v_C|^2 + 1/2 omega' I_c omega + sum Js (gs . omega) Omega + 1/2 Js Omega^2,
    # with the wheels' whole inertia in I_c (matrixD -= Js gs gs';
    # Omega_dot = u/Js - gs' omega_dot).
    vehicle = load_vehicle(RW_MODEL)
    hub, alone, wheels = balanced_wheel_hub(vehicle, "bus", ("rw1", "rw2", "rw3"))
    nv = 6 + len(wheels)
    M_bsm = _rigid(hub.mass, hub.I_Bc_B, _hub_jacobian(hub.r_BcB_B, nv))
    for i, w in enumerate(wheels):
        spin = np.zeros(nv)
        spin[3:6], spin[6 + i] = w.gsHat_B, 1.0
        hub_part = np.zeros(nv)
        hub_part[3:6] = w.gsHat_B
        M_bsm += w.Js * (np.outer(spin, spin) - np.outer(hub_part, hub_part))
    M_file = _mujoco_mass_matrix(vehicle.mj_model, np.array(wheel_angles))
    assert np.abs(M_bsm - M_file).max() < 1e-12 * np.abs(M_file).max()
    # the naive hub (the bus alone) misses the wheels: 27 kg and about 4.6 kg m^2
    M_naive = _rigid(alone.mass, alone.I_Bc_B, _hub_jacobian(alone.r_BcB_B, nv))
    assert abs(M_file[0, 0] - M_naive[0, 0]) == pytest.approx(27.0, rel=1e-12)
    assert np.abs(M_file[3:6, 3:6] - M_naive[3:6, 3:6]).max() > 4.0


@pytest.mark.parametrize("theta", [-0.7, 0.0, 0.3, 2.0])
def test_hinged_panel_has_the_files_mass_matrix(theta: float) -> None:
    # BSM's panel: S at r_HB - d s1(theta), inertia diag(IPntS_S) in S, s2 the hinge axis,
    # [s1 s2 s3] = M2(theta) dcm_HB (hingedRigidBodyStateEffector.cpp).
    vehicle = load_vehicle(PANEL_MODEL)
    hub, (p,) = hinged_panels(vehicle, "hub", ("panel",))
    c, s = np.cos(theta), np.sin(theta)
    dcm_SB = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]) @ p.dcm_HB
    s1, s2 = dcm_SB[0], dcm_SB[1]
    r_S = p.r_HB_B - p.d * s1
    J = np.zeros((6, 7))
    J[:3, :3] = np.eye(3)
    J[:3, 3:6] = -_skew(r_S)
    J[:3, 6] = np.cross(s2, r_S - p.r_HB_B)
    J[3:, 3:6] = np.eye(3)
    J[3:, 6] = s2
    M_bsm = (_rigid(hub.mass, hub.I_Bc_B, _hub_jacobian(hub.r_BcB_B, 7))
             + _rigid(p.mass, dcm_SB.T @ np.diag(p.IPntS_S) @ dcm_SB, J))
    M_file = _mujoco_mass_matrix(vehicle.mj_model, np.array([theta + p.theta_offset]))
    assert np.abs(M_bsm - M_file).max() < 1e-12 * np.abs(M_file).max()
    assert (p.k, p.c, p.theta_ref) == (100.0, 5.0, 0.0)


def _panel_file(inertial: str, joint: str = 'axis="0 1 0"') -> str:
    return f"""<mujoco><worldbody><body name="hub"><freejoint/>
      <inertial pos="0 0 0" mass="10" diaginertia="1 1 1"/>
      <body name="panel" pos="1 0 0"><joint name="h" type="hinge" {joint}/>
        <inertial {inertial}/></body></body></worldbody></mujoco>"""


@pytest.mark.parametrize("inertial, match", [
    ('pos="0.5 0 0" mass="1" diaginertia="1 1 1"', "off its spin axis"),
    ('pos="0 0 0" mass="1" diaginertia="3 1 2"', "not axisymmetric"),
])
def test_unbalanced_wheel_is_refused(inertial: str, match: str) -> None:
    vehicle = load_vehicle(_panel_file(inertial, 'axis="0 0 1"'), is_string=True)
    with pytest.raises(ConfigurationError, match=match):
        balanced_wheel_hub(vehicle, "hub", ("panel",))


@pytest.mark.parametrize("inertial, joint, match", [
    ('pos="0 0 0" mass="1" diaginertia="1 1 1"', 'axis="0 1 0"', "on the hinge axis"),
    ('pos="-1 0 0" mass="1" fullinertia="2 2 3 0.1 0 0"', 'axis="0 1 0"', "not diagonal"),
    ('pos="-1 0 0" mass="1" diaginertia="1 1 1"', 'axis="0 1 0" armature="0.1"', "armature"),
])
def test_what_bsm_cannot_represent_is_refused(inertial: str, joint: str, match: str) -> None:
    vehicle = load_vehicle(_panel_file(inertial, joint), is_string=True)
    with pytest.raises(ConfigurationError, match=match):
        hinged_panels(vehicle, "hub", ("panel",))


def test_a_child_left_out_is_refused() -> None:
    with pytest.raises(ConfigurationError, match="rw3"):
        balanced_wheel_hub(load_vehicle(RW_MODEL), "bus", ("rw1", "rw2"))


def _attitude_history(backend: str, **build: object) -> np.ndarray:
    from mbsim.scenarios import rw_attitude_control as rw

    setup = rw.build(backend, **build)
    setup["sim"].run(20.0)
    recs = setup["recorders"]
    return np.column_stack([recs["guidance"].sigma_BR, recs["guidance"].omega_BR_B,
                            *[r.state for r in recs["speeds"]]])


@pytest.mark.filterwarnings("ignore::mbsim.errors.SlowPathWarning")
def test_field_at_mass_centre_exerts_no_torque() -> None:
    # A field applied at the composite CoM to every body is uniform over the vehicle: the
    # attitude, rates and wheel speeds are those of the same vehicle far from any mass
    # (a = 1e13 m: gravity 4e-12 m/s^2, its gradient 1e-24 /s^2). Per-body gravity in
    # the scenario's orbit is not (the gravity-gradient torque BSM leaves out).
    from mbsim.effects.gravity_models import MU_EARTH, PointMassGravityModel
    from mbsim.orbits import OrbitalElements
    from mbsim.scenarios import rw_attitude_control as rw

    from bsm_setup import FieldAtMassCentre

    o = rw.ORBIT
    far = OrbitalElements(a=1e13, e=o.e, i=o.i, raan=o.raan, argp=o.argp, f=o.f)
    masses = np.array([750.0, 9.0, 9.0, 9.0])  # bus, rw1..rw3 (reaction_wheels.xml)
    field = FieldAtMassCentre(PointMassGravityModel(MU_EARTH), masses)
    free = _attitude_history("mujoco", orbit=far)
    uniform = _attitude_history("mujoco", gravity_field=field)
    per_body = _attitude_history("mujoco")
    peak = np.abs(free).max(axis=0)
    assert (np.abs(uniform - free).max(axis=0) < 1e-11 * peak).all()  # measured 1.5e-13
    assert (np.abs(per_body - free).max(axis=0) > 1e-8 * peak).any()


def test_field_at_mass_centre_wants_every_target() -> None:
    from mbsim.effects.gravity_models import PointMassGravityModel

    from bsm_setup import FieldAtMassCentre

    with pytest.raises(ConfigurationError, match="2 target masses"):
        FieldAtMassCentre(PointMassGravityModel(), np.ones(2)).acceleration(np.ones((3, 3)))


@pytest.fixture(scope="module")
def bsm() -> object:
    pytest.importorskip("Basilisk")
    import bsm_validation

    return bsm_validation


@pytest.mark.filterwarnings("ignore::mbsim.errors.SlowPathWarning")
@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_reaction_wheels_agree_with_bsm(bsm: object, backend: str) -> None:
    # Same mechanics, same gravity (BSM's: the field at the composite CoM), same RK4
    # 0.1 s and flight software: round-off apart (the full 600 s run: <= 5e-13).
    duration = 20.0
    ref = bsm.rw_history(duration)
    res = bsm.residuals(bsm.rw_mbsim(backend, duration, bsm_gravity=True), ref)
    assert max(ratio for _, ratio in res.values()) < 1e-10, res
    # the naive hub (the bus alone) is far off: the test can tell
    naive = bsm.residuals(bsm.rw_mbsim(backend, duration),
                          bsm.rw_history(duration, bsm.bus_alone()))
    assert naive["omega_BN_B"][1] > 1e-4


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_hinged_panel_agrees_with_bsm(bsm: object, backend: str) -> None:
    duration = 5.0
    res = bsm.residuals(bsm.panel_mbsim(backend, duration), bsm.panel_bsm(duration))
    assert max(ratio for _, ratio in res.values()) < 1e-10, res
