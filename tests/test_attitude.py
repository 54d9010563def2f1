"""Tests for mbsim.attitude (conventions: Schaub & Junkins, see module docstring)."""

from __future__ import annotations

import numpy as np
import pytest

from mbsim import attitude as att

N = 1000
TOL = 1e-14


@pytest.fixture(scope="module")
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


@pytest.fixture(scope="module")
def quats(rng: np.random.Generator) -> np.ndarray:
    """N uniformly random unit quaternions, both signs of w present."""
    q = rng.normal(size=(N, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


@pytest.fixture(scope="module")
def dcms(quats: np.ndarray) -> np.ndarray:
    return att.quat_to_dcm(quats)


def quat_err(a: np.ndarray, b: np.ndarray) -> float:
    """Max abs difference up to the q / -q ambiguity."""
    return float(np.max(np.minimum(np.abs(a - b).max(-1), np.abs(a + b).max(-1))))


def mrp_err(a: np.ndarray, b: np.ndarray) -> float:
    """Max abs difference up to the shadow-set ambiguity (|sigma| ~ 1)."""
    d1 = np.abs(a - b).max(-1)
    d2 = np.abs(a - att.mrp_shadow(b, always=True)).max(-1)
    return float(np.max(np.minimum(d1, d2)))


def rot_z_BN(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


# --------------------------------------------------------------------------
# hand values
# --------------------------------------------------------------------------
def test_hand_values_90deg_about_z() -> None:
    phi = np.pi / 2
    C = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    sigma = np.array([0.0, 0.0, np.tan(np.deg2rad(22.5))])
    beta = np.array([np.cos(phi / 2), 0.0, 0.0, np.sin(phi / 2)])
    np.testing.assert_allclose(att.prv_to_dcm([0, 0, 1], phi), C, atol=TOL)
    np.testing.assert_allclose(att.quat_to_dcm(beta), C, atol=TOL)
    np.testing.assert_allclose(att.mrp_to_dcm(sigma), C, atol=TOL)
    np.testing.assert_allclose(att.dcm_to_mrp(C), sigma, atol=TOL)
    np.testing.assert_allclose(att.dcm_to_quat(C), beta, atol=TOL)
    np.testing.assert_allclose(att.quat_to_mrp(beta), sigma, atol=TOL)
    np.testing.assert_allclose(att.euler321_to_dcm([phi, 0, 0]), C, atol=TOL)
    np.testing.assert_allclose(att.dcm_to_euler321(C), [phi, 0, 0], atol=TOL)
    axis, angle = att.dcm_to_prv(C)
    np.testing.assert_allclose(axis, [0, 0, 1], atol=TOL)
    np.testing.assert_allclose(angle, phi, atol=TOL)
    # v_B = [BN] v_N: the inertial x-axis seen in B after a +90 deg yaw is -b2
    np.testing.assert_allclose(C @ [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], atol=TOL)


def test_skew() -> None:
    a, b = np.array([1.0, -2.0, 3.0]), np.array([0.5, 4.0, -1.0])
    np.testing.assert_allclose(att.skew(a) @ b, np.cross(a, b), atol=TOL)
    S = att.skew(np.stack([a, b]))
    assert S.shape == (2, 3, 3)
    np.testing.assert_allclose(S, -np.swapaxes(S, -1, -2))


def test_euler321_pure_yaw() -> None:
    for psi in np.deg2rad([-170.0, -30.0, 0.0, 30.0, 135.0, 179.0]):
        C = att.euler321_to_dcm([psi, 0.0, 0.0])
        np.testing.assert_allclose(C, rot_z_BN(psi), atol=TOL)
        np.testing.assert_allclose(att.dcm_to_euler321(rot_z_BN(psi)), [psi, 0, 0], atol=TOL)
        np.testing.assert_allclose(
            att.euler321_to_mrp([psi, 0, 0]), [0, 0, np.tan(psi / 4)], atol=TOL)
        np.testing.assert_allclose(
            att.mrp_to_euler321([0, 0, np.tan(psi / 4)]), [psi, 0, 0], atol=TOL)


def test_euler321_single_axes() -> None:
    th, ph = 0.3, -0.7
    c, s = np.cos(th), np.sin(th)
    M2 = np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])
    c, s = np.cos(ph), np.sin(ph)
    M1 = np.array([[1, 0, 0], [0, c, s], [0, -s, c]])
    np.testing.assert_allclose(
        att.euler321_to_dcm([0.2, th, ph]), M1 @ M2 @ rot_z_BN(0.2), atol=TOL)


# --------------------------------------------------------------------------
# DCM properties and round trips (1000 random attitudes)
# --------------------------------------------------------------------------
def test_dcms_orthonormal(quats: np.ndarray, rng: np.random.Generator) -> None:
    I = np.eye(3)
    sig = att.quat_to_mrp(quats)
    axis, angle = rng.normal(size=(N, 3)), rng.uniform(-7, 7, size=N)
    ang = rng.uniform(-np.pi, np.pi, size=(N, 3))
    for C in (
        att.quat_to_dcm(quats),
        att.mrp_to_dcm(sig),
        att.mrp_to_dcm(att.mrp_shadow(sig, always=True)),
        att.euler321_to_dcm(ang),
        att.prv_to_dcm(axis, angle),
    ):
        assert C.shape == (N, 3, 3)
        np.testing.assert_allclose(
            C @ np.swapaxes(C, -1, -2), np.broadcast_to(I, C.shape), atol=TOL)
        np.testing.assert_allclose(np.linalg.det(C), 1.0, atol=TOL)


def test_quat_dcm_round_trip(quats: np.ndarray, dcms: np.ndarray) -> None:
    q = att.dcm_to_quat(dcms)
    assert np.all(q[:, 0] >= 0)
    assert quat_err(q, quats) < TOL
    np.testing.assert_allclose(att.quat_to_dcm(q), dcms, atol=TOL, rtol=0)
    # sign invariance
    np.testing.assert_allclose(att.quat_to_dcm(-quats), dcms, atol=TOL, rtol=0)


def test_dcm_to_quat_near_180deg() -> None:
    """Shepperd's method must be accurate where b0 -> 0 (trace -> -1)."""
    axes = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [1, -2, 0.5]], float)
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    for phi in (np.pi, np.pi - 1e-9, np.pi - 1e-5):
        q_true = np.concatenate([np.full((5, 1), np.cos(phi / 2)), axes * np.sin(phi / 2)], -1)
        q = att.dcm_to_quat(att.prv_to_dcm(axes, phi))
        assert quat_err(q, q_true) < 1e-14


def test_mrp_dcm_round_trip(quats: np.ndarray, dcms: np.ndarray) -> None:
    s = att.dcm_to_mrp(dcms)
    assert np.all(np.linalg.norm(s, axis=-1) <= 1 + 1e-15)
    np.testing.assert_allclose(att.mrp_to_dcm(s), dcms, atol=TOL, rtol=0)
    assert mrp_err(att.dcm_to_mrp(att.mrp_to_dcm(s)), s) < TOL
    # quaternion <-> MRP
    s_q = att.quat_to_mrp(quats)
    assert np.all(np.linalg.norm(s_q, axis=-1) <= 1 + 1e-15)
    assert mrp_err(s_q, s) < TOL
    q = att.mrp_to_quat(s)
    assert np.all(q[:, 0] >= 0)
    assert quat_err(q, quats) < TOL
    assert mrp_err(att.quat_to_mrp(att.mrp_to_quat(s)), s) < TOL


def test_euler321_round_trip(dcms: np.ndarray, rng: np.random.Generator) -> None:
    # DCM -> Euler -> DCM for arbitrary attitudes
    e = att.dcm_to_euler321(dcms)
    assert np.all(np.abs(e[:, 1]) <= np.pi / 2)
    np.testing.assert_allclose(att.euler321_to_dcm(e), dcms, atol=TOL, rtol=0)
    # Euler -> DCM -> Euler, away from gimbal lock (conditioning ~ 1/cos(pitch))
    ang = np.stack(
        [rng.uniform(-np.pi, np.pi, N), rng.uniform(-1.4, 1.4, N), rng.uniform(-np.pi, np.pi, N)],
        axis=-1,
    )
    np.testing.assert_allclose(att.dcm_to_euler321(att.euler321_to_dcm(ang)), ang, atol=TOL, rtol=0)
    # via MRPs
    np.testing.assert_allclose(att.mrp_to_euler321(att.euler321_to_mrp(ang)), ang, atol=TOL, rtol=0)
    s = att.dcm_to_mrp(dcms)
    assert mrp_err(att.euler321_to_mrp(att.mrp_to_euler321(s)), s) < TOL


def test_euler321_gimbal_lock() -> None:
    """At pitch = +-90 deg only yaw -+ roll is defined; the DCM must still round-trip."""
    for pitch in (np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9, -np.pi / 2 + 1e-7):
        ang = np.array([[0.3, pitch, -1.1], [-2.5, pitch, 2.0], [0.0, pitch, 0.0]])
        C = att.euler321_to_dcm(ang)
        e = att.dcm_to_euler321(C)
        np.testing.assert_allclose(att.euler321_to_dcm(e), C, atol=TOL, rtol=0)
        np.testing.assert_allclose(e[:, 1], pitch, atol=1e-7)


def test_prv_round_trip(dcms: np.ndarray, rng: np.random.Generator) -> None:
    axis, angle = att.dcm_to_prv(dcms)
    assert np.all((angle >= 0) & (angle <= np.pi))
    np.testing.assert_allclose(np.linalg.norm(axis, axis=-1), 1.0, atol=TOL)
    np.testing.assert_allclose(att.prv_to_dcm(axis, angle), dcms, atol=TOL, rtol=0)
    e = rng.normal(size=(N, 3))
    e /= np.linalg.norm(e, axis=-1, keepdims=True)
    phi = rng.uniform(0.0, np.pi, N)
    ax2, phi2 = att.dcm_to_prv(att.prv_to_dcm(e, phi))
    np.testing.assert_allclose(phi2, phi, atol=1e-13)
    ok = phi < np.pi - 1e-6
    np.testing.assert_allclose(ax2[ok], e[ok], atol=1e-12)
    # MRP definition sigma = e tan(phi/4)
    np.testing.assert_allclose(
        att.dcm_to_mrp(att.prv_to_dcm(e, phi)), e * np.tan(phi / 4)[:, None], atol=TOL)
    # identity
    ax0, phi0 = att.dcm_to_prv(np.eye(3))
    assert phi0 == 0.0 and np.allclose(ax0, [1, 0, 0])


def test_prv_is_matrix_exponential(rng: np.random.Generator) -> None:
    from scipy.linalg import expm

    for _ in range(5):
        w = rng.normal(size=3)
        phi = np.linalg.norm(w)
        np.testing.assert_allclose(att.prv_to_dcm(w, phi), expm(-att.skew(w)), atol=1e-14)


# --------------------------------------------------------------------------
# shadow set, composition
# --------------------------------------------------------------------------
def test_mrp_shadow(quats: np.ndarray, rng: np.random.Generator) -> None:
    s = att.quat_to_mrp(quats)
    sh = att.mrp_shadow(s, always=True)
    assert np.all(np.linalg.norm(sh, axis=-1) >= 1 - 1e-15)
    np.testing.assert_allclose(att.mrp_to_dcm(sh), att.mrp_to_dcm(s), atol=TOL, rtol=0)
    # default switch only when |sigma| > 1, and it is an involution
    np.testing.assert_array_equal(att.mrp_shadow(s), s)
    np.testing.assert_allclose(att.mrp_shadow(sh), s, atol=TOL)
    np.testing.assert_allclose(att.mrp_shadow(sh, always=True), s, atol=TOL)
    # quat_to_mrp of -q must give the same (inner) set; mrp_to_quat of a shadow has w >= 0
    np.testing.assert_allclose(att.quat_to_mrp(-quats), s, atol=TOL)
    assert np.all(att.mrp_to_quat(sh)[:, 0] >= 0)
    assert quat_err(att.mrp_to_quat(sh), att.mrp_to_quat(s)) < TOL
    # zero is left alone
    np.testing.assert_array_equal(att.mrp_shadow(np.zeros(3), always=True), np.zeros(3))
    # explicit value
    np.testing.assert_allclose(att.mrp_shadow([0.0, 0.0, 2.0]), [0.0, 0.0, -0.5])


def test_quat_multiply_matches_dcm_product(quats: np.ndarray, rng: np.random.Generator) -> None:
    q_BN = quats
    q_FB = rng.normal(size=(N, 4))
    q_FB /= np.linalg.norm(q_FB, axis=-1, keepdims=True)
    q_FN = att.quat_multiply(q_FB, q_BN)
    np.testing.assert_allclose(np.linalg.norm(q_FN, axis=-1), 1.0, atol=TOL)
    np.testing.assert_allclose(
        att.quat_to_dcm(q_FN), att.quat_to_dcm(q_FB) @ att.quat_to_dcm(q_BN), atol=TOL, rtol=0
    )
    # conjugate is the inverse attitude
    np.testing.assert_allclose(
        att.quat_to_dcm(att.quat_conjugate(q_BN)), np.swapaxes(att.quat_to_dcm(q_BN), -1, -2),
        atol=TOL,
    )
    ident = att.quat_multiply(att.quat_conjugate(q_BN), q_BN)
    assert quat_err(ident, np.broadcast_to([1.0, 0, 0, 0], ident.shape)) < TOL


def _random_mrps(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return att.quat_to_mrp(q)


def test_add_mrp_matches_dcm_product(rng: np.random.Generator) -> None:
    s_BN, s_FB = _random_mrps(rng, N), _random_mrps(rng, N)
    s_FN = att.add_mrp(s_BN, s_FB)
    assert np.all(np.linalg.norm(s_FN, axis=-1) <= 1 + 1e-15)
    C_FN = att.mrp_to_dcm(s_FB) @ att.mrp_to_dcm(s_BN)
    np.testing.assert_allclose(att.mrp_to_dcm(s_FN), C_FN, atol=TOL, rtol=0)
    assert mrp_err(s_FN, att.dcm_to_mrp(C_FN)) < TOL
    # inputs from the outer (shadow) set are fine too
    s_FN2 = att.add_mrp(att.mrp_shadow(s_BN, always=True), att.mrp_shadow(s_FB, always=True))
    np.testing.assert_allclose(att.mrp_to_dcm(s_FN2), C_FN, atol=1e-13, rtol=0)


def test_sub_mrp_matches_dcm_product(rng: np.random.Generator) -> None:
    s_BN, s_RN = _random_mrps(rng, N), _random_mrps(rng, N)
    s_BR = att.sub_mrp(s_BN, s_RN)
    assert np.all(np.linalg.norm(s_BR, axis=-1) <= 1 + 1e-15)
    C_BR = att.mrp_to_dcm(s_BN) @ np.swapaxes(att.mrp_to_dcm(s_RN), -1, -2)
    np.testing.assert_allclose(att.mrp_to_dcm(s_BR), C_BR, atol=TOL, rtol=0)
    # round trip: (BR) + (RN) = BN
    assert mrp_err(att.add_mrp(s_RN, s_BR), s_BN) < 1e-13
    # zero error when tracking exactly (also from the shadow set)
    np.testing.assert_allclose(att.sub_mrp(s_BN, s_BN), 0.0, atol=TOL)
    np.testing.assert_allclose(att.sub_mrp(s_BN, att.mrp_shadow(s_BN, always=True)), 0.0, atol=TOL)


def test_add_sub_mrp_near_singular_denominator() -> None:
    """Two 180 deg rotations about (nearly) the same axis: composite ~ 360 deg."""
    e = np.array([1.0, 2.0, -2.0]) / 3.0
    cases = []
    for d1, d2 in [(0.0, 0.0), (1e-9, -2e-9), (1e-4, 3e-4), (-0.05, 0.02)]:
        s1 = e * np.tan((np.pi + d1) / 4)
        s2 = e * np.tan((np.pi + d2) / 4)
        cases.append((s1, s2))
    s1 = np.array([c[0] for c in cases])
    s2 = np.array([c[1] for c in cases])
    s = att.add_mrp(s1, s2)
    assert np.all(np.isfinite(s))
    np.testing.assert_allclose(
        att.mrp_to_dcm(s), att.mrp_to_dcm(s2) @ att.mrp_to_dcm(s1), atol=TOL, rtol=0)
    np.testing.assert_allclose(s[0], 0.0, atol=TOL)
    # sub_mrp: sigma_RN = shadow of sigma_BN (same attitude) -> zero error
    r = att.mrp_shadow(s1, always=True)
    z = att.sub_mrp(s1, -s1)  # B = 180 deg, R = -180 deg: relative 360 deg
    np.testing.assert_allclose(att.mrp_to_dcm(z), att.mrp_to_dcm(s1) @ att.mrp_to_dcm(s1), atol=TOL)
    np.testing.assert_allclose(att.sub_mrp(s1, r), 0.0, atol=TOL)


# --------------------------------------------------------------------------
# kinematics
# --------------------------------------------------------------------------
def test_mrp_kinematics_matrix(rng: np.random.Generator) -> None:
    s = rng.normal(size=(50, 3))  # includes |sigma| > 1
    w = rng.normal(size=(50, 3))
    B = att.mrp_kinematics_matrix(s)
    np.testing.assert_allclose(att.mrp_dot(s, w), 0.25 * np.einsum("nij,nj->ni", B, w), atol=1e-14)
    # B^T B = (1 + s^2)^2 I  (AMSS eq. 3.164)
    s2 = np.sum(s * s, axis=-1)[:, None, None]
    np.testing.assert_allclose(
        np.swapaxes(B, -1, -2) @ B, (1 + s2) ** 2 * np.eye(3), rtol=1e-13, atol=1e-13)


def _rk4(f, x0: np.ndarray, w: np.ndarray, h: float, n: int, post=None) -> np.ndarray:
    x = x0
    for _ in range(n):
        k1 = f(x, w)
        k2 = f(x + 0.5 * h * k1, w)
        k3 = f(x + 0.5 * h * k2, w)
        k4 = f(x + h * k3, w)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if post is not None:
            x = post(x)
    return x


def test_mrp_kinematics_integration_vs_closed_form(rng: np.random.Generator) -> None:
    """sigma_dot = 1/4 B omega at constant body rate: [BN](t) = expm(-[omega x] t) [BN](0)."""
    from scipy.linalg import expm

    n_cases, T, h = 16, 4.0, 1e-3
    s0 = _random_mrps(rng, n_cases)
    s0[0] = 0.0  # start at identity
    w = rng.normal(size=(n_cases, 3))  # rad/s, |omega| up to ~3 -> several shadow switches
    s_T = _rk4(att.mrp_dot, s0, w, h, int(round(T / h)), post=att.mrp_shadow)
    assert np.all(np.linalg.norm(s_T, axis=-1) <= 1 + 1e-12)
    C0 = att.mrp_to_dcm(s0)
    C_exact = np.stack([expm(-att.skew(wi) * T) for wi in w]) @ C0
    np.testing.assert_allclose(att.mrp_to_dcm(s_T), C_exact, atol=1e-10, rtol=0)
    # same closed form via the principal rotation vector
    C_prv = att.prv_to_dcm(w, np.linalg.norm(w, axis=-1) * T) @ C0
    np.testing.assert_allclose(C_prv, C_exact, atol=1e-12, rtol=0)


def test_quat_kinematics_integration_vs_closed_form(rng: np.random.Generator) -> None:
    n_cases, T, h = 16, 4.0, 1e-3
    q0 = rng.normal(size=(n_cases, 4))
    q0 /= np.linalg.norm(q0, axis=-1, keepdims=True)
    w = rng.normal(size=(n_cases, 3))
    q_T = _rk4(att.quat_dot, q0, w, h, int(round(T / h)))
    C_exact = att.prv_to_dcm(w, np.linalg.norm(w, axis=-1) * T) @ att.quat_to_dcm(q0)
    np.testing.assert_allclose(att.quat_to_dcm(q_T), C_exact, atol=1e-10, rtol=0)
    # quat_dot and mrp_dot describe the same motion
    s = att.quat_to_mrp(q0)
    ds_num = (att.quat_to_mrp(q0 + 1e-7 * att.quat_dot(q0, w))
              - att.quat_to_mrp(q0 - 1e-7 * att.quat_dot(q0, w))) / 2e-7
    np.testing.assert_allclose(ds_num, att.mrp_dot(s, w), atol=1e-7)


# --------------------------------------------------------------------------
# shapes / broadcasting
# --------------------------------------------------------------------------
@pytest.mark.parametrize("lead", [(), (7,), (2, 5)])
def test_shapes(lead: tuple[int, ...], rng: np.random.Generator) -> None:
    q = rng.normal(size=lead + (4,))
    s = rng.normal(size=lead + (3,)) * 0.5
    w = rng.normal(size=lead + (3,))
    C = att.quat_to_dcm(q)
    assert C.shape == lead + (3, 3)
    assert att.dcm_to_quat(C).shape == lead + (4,)
    assert att.mrp_to_dcm(s).shape == lead + (3, 3)
    assert att.dcm_to_mrp(C).shape == lead + (3,)
    assert att.quat_to_mrp(q).shape == lead + (3,)
    assert att.mrp_to_quat(s).shape == lead + (4,)
    assert att.mrp_shadow(s).shape == lead + (3,)
    assert att.mrp_shadow(s, always=True).shape == lead + (3,)
    assert att.add_mrp(s, s).shape == lead + (3,)
    assert att.sub_mrp(s, s).shape == lead + (3,)
    assert att.mrp_kinematics_matrix(s).shape == lead + (3, 3)
    assert att.mrp_dot(s, w).shape == lead + (3,)
    assert att.quat_dot(q, w).shape == lead + (4,)
    assert att.quat_multiply(q, q).shape == lead + (4,)
    assert att.quat_conjugate(q).shape == lead + (4,)
    assert att.euler321_to_dcm(w).shape == lead + (3, 3)
    assert att.dcm_to_euler321(C).shape == lead + (3,)
    assert att.euler321_to_mrp(w).shape == lead + (3,)
    assert att.mrp_to_euler321(s).shape == lead + (3,)
    assert att.skew(w).shape == lead + (3, 3)
    angle = np.linalg.norm(w, axis=-1)
    assert att.prv_to_dcm(w, angle).shape == lead + (3, 3)
    ax, ang = att.dcm_to_prv(C)
    assert ax.shape == lead + (3,) and np.shape(ang) == lead
    # vectorised result equals the per-element result
    if lead:
        flat_q, flat_C = q.reshape(-1, 4), C.reshape(-1, 3, 3)
        for i in range(flat_q.shape[0]):
            np.testing.assert_array_equal(att.quat_to_dcm(flat_q[i]), flat_C[i])
            np.testing.assert_array_equal(
                att.dcm_to_quat(flat_C[i]), att.dcm_to_quat(C).reshape(-1, 4)[i])


def test_broadcasting_single_against_many(rng: np.random.Generator) -> None:
    s1 = _random_mrps(rng, 1)[0]  # (3,)
    s2 = _random_mrps(rng, 10)  # (10, 3)
    out = att.add_mrp(s1, s2)
    assert out.shape == (10, 3)
    np.testing.assert_allclose(
        att.mrp_to_dcm(out), att.mrp_to_dcm(s2) @ att.mrp_to_dcm(s1), atol=TOL)
    q1 = att.mrp_to_quat(s1)
    q2 = att.mrp_to_quat(s2)
    assert att.quat_multiply(q1, q2).shape == (10, 4)
    assert att.quat_dot(q1, rng.normal(size=(10, 3))).shape == (10, 4)
    assert att.mrp_dot(s2, np.array([0.0, 0.0, 1.0])).shape == (10, 3)
    assert att.prv_to_dcm([0.0, 0.0, 1.0], np.linspace(0, 1, 4)).shape == (4, 3, 3)


# --------------------------------------------------------------------------
# MuJoCo interoperability (documents the relation stated in the module docstring)
# --------------------------------------------------------------------------
def test_mujoco_quaternion_convention(quats: np.ndarray, rng: np.random.Generator) -> None:
    mujoco = pytest.importorskip("mujoco")
    # a body yawed +90 deg about world z
    xml = """<mujoco><worldbody><body name="b" quat="0.7071067811865476 0 0 0.7071067811865476">
             <freejoint/><geom size="0.1"/></body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    xquat, xmat = d.xquat[1].copy(), d.xmat[1].reshape(3, 3).copy()
    # xquat is beta_BN; xmat is [NB]
    np.testing.assert_allclose(att.quat_to_dcm(xquat), xmat.T, atol=1e-12)
    np.testing.assert_allclose(xmat @ [1.0, 0, 0], [0.0, 1.0, 0], atol=1e-12)  # body x -> world y
    for q in quats[:50]:
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q)
        np.testing.assert_allclose(att.quat_to_dcm(q), R.reshape(3, 3).T, atol=TOL)
    # composition: quat_multiply(q_FB, q_BN) == mju_mulQuat(q_BN, q_FB)
    for q_BN, q_FB in zip(quats[:20], quats[20:40]):
        res = np.zeros(4)
        mujoco.mju_mulQuat(res, q_BN, q_FB)
        np.testing.assert_allclose(att.quat_multiply(q_FB, q_BN), res, atol=TOL)
    # body-frame angular velocity: mju_quatIntegrate agrees with quat_dot
    for q in quats[:20]:
        w = rng.normal(size=3)
        dt = 1e-6
        qn = q.copy()
        mujoco.mju_quatIntegrate(qn, w, dt)
        np.testing.assert_allclose((qn - q) / dt, att.quat_dot(q, w), atol=1e-5)
