r"""Attitude parameterisations and kinematics (pure numpy, vectorised).

Conventions (defined once for the whole package)
------------------------------------------------
All conventions follow Schaub & Junkins, *Analytical Mechanics of Space
Systems* (AMSS), and therefore the Basilisk ``RigidBodyKinematics`` library.

Frames and DCMs
    ``[BN]`` is the direction cosine matrix that maps **N-frame components to
    B-frame components**::

        v_B = [BN] v_N,        [NB] = [BN]^T,        [FN] = [FB][BN].

    The rows of ``[BN]`` are the B-frame basis vectors written in N-frame
    components.  Functions and variables name the DCM they hold, e.g.
    ``dcm_BN``.  A rotation by ``phi`` about the unit axis ``e`` (principal
    rotation vector) is the *passive* matrix::

        [BN] = cos(phi) I - sin(phi) [e x] + (1 - cos(phi)) e e^T
             = expm(-phi [e x]),

    so a +90 deg rotation about z gives ``[BN] = [[0, 1, 0], [-1, 0, 0],
    [0, 0, 1]]``.

Quaternions (Euler parameters)
    ``beta_BN = (b0, b1, b2, b3) = (w, x, y, z)``, **scalar first**,
    ``b0 = cos(phi/2)``, ``(b1, b2, b3) = e sin(phi/2)``.  It represents the
    same attitude as ``[BN]``.  ``beta`` and ``-beta`` are the same attitude;
    ``w >= 0`` is *not* enforced except where a docstring says so.
    Composition is ``beta_FN = quat_multiply(beta_FB, beta_BN)`` (same order
    as the DCM product ``[FN] = [FB][BN]``).  In Hamilton-product terms
    (``p (x) q``, as in MuJoCo's ``mju_mulQuat``)::

        quat_multiply(beta_FB, beta_BN) == beta_BN (x) beta_FB,
        quat_to_dcm(beta)               == R_hamilton(beta)^T.

MuJoCo interoperability (checked numerically against mujoco 3.x)
    MuJoCo's body quaternion ``data.xquat[i]`` (wxyz) rotates body vectors into
    the world: ``mju_quat2Mat(xquat) = data.xmat[i].reshape(3, 3) = [NB]``
    (columns are the body axes in world components).  With N = MuJoCo world
    and B = body, **xquat is exactly beta_BN of this module**, i.e.::

        beta_BN = data.xquat[i]
        quat_to_dcm(beta_BN) == data.xmat[i].reshape(3, 3).T == [BN]
        mju_quat2Mat(beta_BN) == [NB] == quat_to_dcm(beta_BN).T

    Example: a body yawed +90 deg about world z has
    ``xquat = (cos45, 0, 0, sin45)``; its body x-axis points along world +y,
    ``xmat = [[0,-1,0],[1,0,0],[0,0,1]] = [NB]`` and
    ``quat_to_dcm(xquat) = [[0,1,0],[-1,0,0],[0,0,1]] = [BN]``.
    MuJoCo's free-joint angular velocity (``qvel[3:6]``, integrated by
    ``mju_quatIntegrate``) is the body-frame rate ``omega_BN`` in B components,
    consistent with :func:`quat_dot`.

Modified Rodrigues parameters (MRP)
    ``sigma_BN = e tan(phi/4) = (b1, b2, b3) / (1 + b0)``.  The shadow set is
    ``sigma^S = -sigma / |sigma|^2`` (same attitude).  Functions returning MRPs
    apply the shadow switch so that ``|sigma| <= 1`` (``phi in [0, pi]``).

Angular velocity
    ``omega`` is always ``omega_BN`` (B relative to N) in **B-frame
    components**.  Then ``d[BN]/dt = -[omega x][BN]``.

Euler angles 3-2-1
    ``(yaw, pitch, roll) = (psi, theta, phi)`` with
    ``[BN] = M1(roll) M2(pitch) M3(yaw)`` where ``Mi`` are the passive
    single-axis rotations.  Returned angles: yaw, roll in ``(-pi, pi]``,
    pitch in ``[-pi/2, pi/2]``.

Shapes
    Every function is vectorised over arbitrary leading axes ``...``:
    vectors/MRPs ``(..., 3)``, quaternions ``(..., 4)``, DCMs ``(..., 3, 3)``,
    scalar angles ``(...)``.  Leading axes broadcast where two inputs are
    given.  Outputs are float64 arrays.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mbsim.compiled.scene_kernels import MRP_DEN_TOL, add_mrp3

__all__ = [
    "skew",
    "quat_to_dcm",
    "dcm_to_quat",
    "quat_multiply",
    "quat_conjugate",
    "quat_dot",
    "mrp_to_dcm",
    "dcm_to_mrp",
    "quat_to_mrp",
    "mrp_to_quat",
    "mrp_shadow",
    "add_mrp",
    "sub_mrp",
    "mrp_kinematics_matrix",
    "mrp_dot",
    "euler321_to_dcm",
    "dcm_to_euler321",
    "euler321_to_mrp",
    "mrp_to_euler321",
    "prv_to_dcm",
    "dcm_to_prv",
]

FloatArray = NDArray[np.float64]


def _f(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise dot product over the last axis, (..., n) x (..., n) -> (...)."""
    return np.einsum("...i,...i->...", a, b)


def _stack33(*rows: FloatArray) -> FloatArray:
    """Nine (...) arrays, row-major, -> (..., 3, 3)."""
    r = np.broadcast_arrays(*rows)
    return np.stack(r, axis=-1).reshape(r[0].shape + (3, 3))


def _matvec(m: FloatArray, v: FloatArray) -> FloatArray:
    return np.einsum("...ij,...j->...i", m, v)


# --------------------------------------------------------------------------
# basic helpers
# --------------------------------------------------------------------------
def skew(v: ArrayLike) -> FloatArray:
    r"""Cross-product (tilde) matrix, ``[v x] w = v x w``.

    ``[v x] = [[0, -v3, v2], [v3, 0, -v1], [-v2, v1, 0]]``.

    Args:
        v: (..., 3).
    Returns:
        (..., 3, 3).
    """
    v = _f(v)
    z = np.zeros_like(v[..., 0])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return _stack33(z, -w, y, w, z, -x, -y, x, z)


# --------------------------------------------------------------------------
# quaternions (Euler parameters), scalar first
# --------------------------------------------------------------------------
def quat_to_dcm(beta: ArrayLike) -> FloatArray:
    r"""Euler parameters ``beta_BN`` -> DCM ``[BN]`` (AMSS eq. 3.94).

    ::

        [BN] = [[b0²+b1²-b2²-b3², 2(b1b2+b0b3),    2(b1b3-b0b2)],
                [2(b1b2-b0b3),    b0²-b1²+b2²-b3², 2(b2b3+b0b1)],
                [2(b1b3+b0b2),    2(b2b3-b0b1),    b0²-b1²-b2²+b3²]]

    The input is normalised first, so a slightly drifted quaternion still
    yields an orthonormal matrix.  ``beta`` and ``-beta`` give the same DCM.
    Equals ``mju_quat2Mat(beta).T``.

    Args:
        beta: (..., 4), scalar first.
    Returns:
        dcm_BN: (..., 3, 3).
    """
    q = _f(beta)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    b0, b1, b2, b3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    b00, b11, b22, b33 = b0 * b0, b1 * b1, b2 * b2, b3 * b3
    return _stack33(
        b00 + b11 - b22 - b33, 2 * (b1 * b2 + b0 * b3), 2 * (b1 * b3 - b0 * b2),
        2 * (b1 * b2 - b0 * b3), b00 - b11 + b22 - b33, 2 * (b2 * b3 + b0 * b1),
        2 * (b1 * b3 + b0 * b2), 2 * (b2 * b3 - b0 * b1), b00 - b11 - b22 + b33,
    )


def dcm_to_quat(dcm_BN: ArrayLike) -> FloatArray:
    r"""DCM ``[BN]`` -> Euler parameters ``beta_BN`` (Shepperd's method).

    With ``t = trace(C)``, the four squared parameters are::

        b0² = (1 + t)/4,          b1² = (1 + 2 C11 - t)/4,
        b2² = (1 + 2 C22 - t)/4,  b3² = (1 + 2 C33 - t)/4.

    The largest one is taken by square root and the others follow from::

        4 b0 b1 = C23 - C32,   4 b0 b2 = C31 - C13,   4 b0 b3 = C12 - C21,
        4 b1 b2 = C12 + C21,   4 b2 b3 = C23 + C32,   4 b3 b1 = C31 + C13,

    which never divides by a small number.  The result is normalised and
    returned with ``w >= 0``.

    Args:
        dcm_BN: (..., 3, 3).
    Returns:
        beta_BN: (..., 4), scalar first, ``w >= 0``.
    """
    C = _f(dcm_BN)
    c11, c12, c13 = C[..., 0, 0], C[..., 0, 1], C[..., 0, 2]
    c21, c22, c23 = C[..., 1, 0], C[..., 1, 1], C[..., 1, 2]
    c31, c32, c33 = C[..., 2, 0], C[..., 2, 1], C[..., 2, 2]
    tr = c11 + c22 + c33
    sq = np.stack(
        [1 + tr, 1 + 2 * c11 - tr, 1 + 2 * c22 - tr, 1 + 2 * c33 - tr], axis=-1
    ) / 4.0
    # "4 * b_i * b_j" for all pairs (off-diagonal), with 4 b_i² on the diagonal
    p01, p02, p03 = c23 - c32, c31 - c13, c12 - c21
    p12, p23, p13 = c12 + c21, c23 + c32, c31 + c13
    P = np.stack(
        [
            np.stack([4 * sq[..., 0], p01, p02, p03], axis=-1),
            np.stack([p01, 4 * sq[..., 1], p12, p13], axis=-1),
            np.stack([p02, p12, 4 * sq[..., 2], p23], axis=-1),
            np.stack([p03, p13, p23, 4 * sq[..., 3]], axis=-1),
        ],
        axis=-2,
    )  # (..., 4, 4); row i = 4 b_i * beta
    i = np.argmax(sq, axis=-1)
    row = np.take_along_axis(P, i[..., None, None], axis=-2)[..., 0, :]
    bi = np.sqrt(np.take_along_axis(sq, i[..., None], axis=-1))
    q = row / (4.0 * bi)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quat_multiply(beta_FB: ArrayLike, beta_BN: ArrayLike) -> FloatArray:
    r"""Compose attitudes: ``beta_FN`` with ``[FN] = [FB][BN]`` (AMSS eq. 3.103).

    ::

        beta_FN = [[b0'', -b1'', -b2'', -b3''],
                   [b1'',  b0'',  b3'', -b2''],
                   [b2'', -b3'',  b0'',  b1''],
                   [b3'',  b2'', -b1'',  b0'']] beta_BN,   b'' = beta_FB

    i.e. the Hamilton product ``beta_BN (x) beta_FB`` (MuJoCo
    ``mju_mulQuat(beta_BN, beta_FB)``).  No sign normalisation is applied.

    Args:
        beta_FB: (..., 4).
        beta_BN: (..., 4).
    Returns:
        beta_FN: (..., 4), broadcast leading shape.
    """
    a, b = _f(beta_FB), _f(beta_BN)
    a0, av = a[..., :1], a[..., 1:]
    b0, bv = b[..., :1], b[..., 1:]
    w = a0 * b0 - _dot(av, bv)[..., None]
    v = a0 * bv + b0 * av + np.cross(bv, av)
    return np.concatenate([w, v], axis=-1)


def quat_conjugate(beta: ArrayLike) -> FloatArray:
    r"""Conjugate ``(w, -x, -y, -z)``: the inverse attitude, ``beta_NB`` from ``beta_BN``.

    Args:
        beta: (..., 4).
    Returns:
        (..., 4).
    """
    q = _f(beta).copy()
    q[..., 1:] *= -1.0
    return q


def quat_dot(beta: ArrayLike, omega: ArrayLike) -> FloatArray:
    r"""Euler-parameter kinematics, ``beta_dot = 1/2 [B(beta)] omega`` (AMSS eq. 3.104).

    ::

        [B(beta)] = [[-b1, -b2, -b3],
                     [ b0, -b3,  b2],
                     [ b3,  b0, -b1],
                     [-b2,  b1,  b0]]

    equivalently ``1/2 beta (x) (0, omega)`` (Hamilton), with ``omega``
    = ``omega_BN`` in B-frame components.

    Args:
        beta: beta_BN, (..., 4).
        omega: omega_BN in B components, (..., 3).
    Returns:
        beta_dot: (..., 4).
    """
    q, w = _f(beta), _f(omega)
    q0, qv = q[..., :1], q[..., 1:]
    d0 = -_dot(qv, w)[..., None]
    dv = q0 * w + np.cross(qv, w)
    return 0.5 * np.concatenate([d0, dv], axis=-1)


# --------------------------------------------------------------------------
# MRPs
# --------------------------------------------------------------------------
def mrp_shadow(sigma: ArrayLike, always: bool = False) -> FloatArray:
    r"""Shadow-set switch, ``sigma^S = -sigma / |sigma|²``.

    By default only rows with ``|sigma| > 1`` are switched, so the result has
    ``|sigma| <= 1``.  With ``always=True`` every (non-zero) row is switched;
    zero rows are returned unchanged (their shadow is at infinity).

    Args:
        sigma: (..., 3).
        always: switch unconditionally.
    Returns:
        (..., 3), same attitude.
    """
    s = _f(sigma)
    s2 = _dot(s, s)[..., None]
    switch = (s2 > 0) if always else (s2 > 1.0)
    return np.where(switch, -s / np.where(switch, s2, 1.0), s)


def mrp_to_dcm(sigma: ArrayLike) -> FloatArray:
    r"""MRP ``sigma_BN`` -> DCM ``[BN]`` (AMSS eq. 3.154).

    ::

        [BN] = I + (8 [s x]² - 4 (1 - s²) [s x]) / (1 + s²)²,   s² = sigma·sigma

    Valid for any finite ``sigma`` (both sets).

    Args:
        sigma: (..., 3).
    Returns:
        dcm_BN: (..., 3, 3).
    """
    if np.shape(sigma) == (3,):
        return _mrp_to_dcm3(*np.asarray(sigma, dtype=float).tolist())
    s = _f(sigma)
    s2 = _dot(s, s)[..., None, None]
    S = skew(s)
    return np.eye(3) + (8.0 * (S @ S) - 4.0 * (1.0 - s2) * S) / (1.0 + s2) ** 2


def _mrp_to_dcm3(x: float, y: float, z: float) -> FloatArray:
    """mrp_to_dcm of one MRP with floats (the same formula, expanded)."""
    s2 = x * x + y * y + z * z
    k = 1.0 / (1.0 + s2) ** 2
    a, b = 8.0 * k, 4.0 * (1.0 - s2) * k
    # [s x]^2 = s s^T - s2 I
    return np.array([
        [1.0 + a * (x * x - s2), a * x * y + b * z, a * x * z - b * y],
        [a * x * y - b * z, 1.0 + a * (y * y - s2), a * y * z + b * x],
        [a * x * z + b * y, a * y * z - b * x, 1.0 + a * (z * z - s2)],
    ])


def quat_to_mrp(beta: ArrayLike) -> FloatArray:
    r"""Euler parameters -> MRP with ``|sigma| <= 1``.

    ``sigma = (b1, b2, b3) / (1 + b0)`` after flipping ``beta -> -beta``
    where ``b0 < 0`` (that flip *is* the shadow-set switch), so the
    denominator is always ``>= 1``.  The input is normalised.

    Args:
        beta: (..., 4).
    Returns:
        sigma: (..., 3), ``|sigma| <= 1``.
    """
    q = _f(beta)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    return q[..., 1:] / (1.0 + q[..., :1])


def mrp_to_quat(sigma: ArrayLike) -> FloatArray:
    r"""MRP -> Euler parameters with ``w >= 0`` (AMSS eq. 3.153).

    ``b0 = (1 - s²)/(1 + s²)``, ``(b1, b2, b3) = 2 sigma / (1 + s²)``, then
    the sign is flipped where ``b0 < 0`` (input from the shadow set).

    Args:
        sigma: (..., 3).
    Returns:
        beta: (..., 4), ``w >= 0``.
    """
    s = _f(sigma)
    s2 = _dot(s, s)[..., None]
    q = np.concatenate([1.0 - s2, 2.0 * s], axis=-1) / (1.0 + s2)
    return np.where(q[..., :1] < 0, -q, q)


def dcm_to_mrp(dcm_BN: ArrayLike) -> FloatArray:
    r"""DCM ``[BN]`` -> MRP ``sigma_BN`` with ``|sigma| <= 1``.

    Via Shepperd's method: ``sigma = quat_to_mrp(dcm_to_quat([BN]))``.

    Args:
        dcm_BN: (..., 3, 3).
    Returns:
        sigma_BN: (..., 3).
    """
    return quat_to_mrp(dcm_to_quat(dcm_BN))


def add_mrp(sigma1: ArrayLike, sigma2: ArrayLike) -> FloatArray:
    r"""MRP of the composite rotation (Schaub's ``addMRP``, AMSS eq. 3.158).

    ``sigma1 = sigma_BN``, ``sigma2 = sigma_FB`` -> ``sigma_FN`` with
    ``[FN] = [FB][BN]``::

        sigma_FN = ((1 - |s1|²) s2 + (1 - |s2|²) s1 - 2 s2 x s1)
                   / (1 + |s1|²|s2|² - 2 s1·s2)

    The denominator equals ``2 (1 + b0_FN) / ((1 + b0_1)(1 + b0_2))`` and
    vanishes for a 360 deg composite rotation.  Where
    ``|den| < 0.1`` the result is instead computed from the Euler-parameter
    product (equivalent to the DCM product ``[FB][BN]``), which has no
    singularity.  The output is mapped to ``|sigma| <= 1``.

    Args:
        sigma1: sigma_BN, (..., 3).
        sigma2: sigma_FB, (..., 3).
    Returns:
        sigma_FN: (..., 3), broadcast leading shape, ``|sigma| <= 1``.
    """
    if np.shape(sigma1) == (3,) == np.shape(sigma2):
        # One attitude (flight software at every tick): the compiled kernel the
        # flight-software kernels use, ~50x faster than numpy on 3-vectors.
        return np.array(add_mrp3(*np.asarray(sigma1, dtype=float).tolist(),
                                 *np.asarray(sigma2, dtype=float).tolist()))
    s1, s2 = np.broadcast_arrays(_f(sigma1), _f(sigma2))
    n1, n2 = _dot(s1, s1)[..., None], _dot(s2, s2)[..., None]
    den = 1.0 + n1 * n2 - 2.0 * _dot(s1, s2)[..., None]
    num = (1.0 - n1) * s2 + (1.0 - n2) * s1 - 2.0 * np.cross(s2, s1)
    bad = np.abs(den) < MRP_DEN_TOL
    direct = num / np.where(bad, 1.0, den)
    if np.any(bad):
        fallback = quat_to_mrp(quat_multiply(mrp_to_quat(s2), mrp_to_quat(s1)))
        direct = np.where(bad, fallback, direct)
    return mrp_shadow(direct)


def sub_mrp(sigma_BN: ArrayLike, sigma_RN: ArrayLike) -> FloatArray:
    r"""Relative MRP ``sigma_BR`` (Schaub's ``subMRP``; attitude tracking error).

    ``[BR] = [BN][RN]^T``, i.e. ``sigma_BR = add_mrp(-sigma_RN, sigma_BN)``
    (``-sigma_RN = sigma_NR``)::

        sigma_BR = ((1 - |r|²) s - (1 - |s|²) r + 2 s x r)
                   / (1 + |r|²|s|² + 2 r·s),        s = sigma_BN, r = sigma_RN

    with the same near-singular fallback and shadow mapping as
    :func:`add_mrp`.

    Args:
        sigma_BN: (..., 3).
        sigma_RN: (..., 3).
    Returns:
        sigma_BR: (..., 3), ``|sigma| <= 1``.
    """
    return add_mrp(-_f(sigma_RN), sigma_BN)


def mrp_kinematics_matrix(sigma: ArrayLike) -> FloatArray:
    r"""MRP kinematic matrix ``[B(sigma)]`` (AMSS eq. 3.163).

    ::

        [B(sigma)] = (1 - s²) I + 2 [sigma x] + 2 sigma sigma^T,
        sigma_dot  = 1/4 [B(sigma)] omega_B.

    Args:
        sigma: (..., 3).
    Returns:
        B: (..., 3, 3).
    """
    s = _f(sigma)
    s2 = _dot(s, s)[..., None, None]
    return (1.0 - s2) * np.eye(3) + 2.0 * skew(s) + 2.0 * s[..., :, None] * s[..., None, :]


def mrp_dot(sigma: ArrayLike, omega: ArrayLike) -> FloatArray:
    r"""MRP kinematics ``sigma_dot = 1/4 [B(sigma)] omega``.

    Expanded: ``1/4 ((1 - s²) omega + 2 sigma x omega + 2 (sigma·omega) sigma)``.
    No shadow switch is applied (integrators should call :func:`mrp_shadow`
    after each step).

    Args:
        sigma: sigma_BN, (..., 3).
        omega: omega_BN in B components, (..., 3).
    Returns:
        sigma_dot: (..., 3).
    """
    s, w = _f(sigma), _f(omega)
    s2 = _dot(s, s)[..., None]
    sw = _dot(s, w)[..., None]
    return 0.25 * ((1.0 - s2) * w + 2.0 * np.cross(s, w) + 2.0 * sw * s)


# --------------------------------------------------------------------------
# Euler angles 3-2-1
# --------------------------------------------------------------------------
def euler321_to_dcm(angles: ArrayLike) -> FloatArray:
    r"""(yaw, pitch, roll) = (psi, theta, phi) -> ``[BN] = M1(phi) M2(theta) M3(psi)``.

    ::

        [BN] = [[ ct cps,              ct sps,             -st   ],
                [ sph st cps - cph sps, sph st sps + cph cps, sph ct],
                [ cph st cps + sph sps, cph st sps - sph cps, cph ct]]

    Args:
        angles: (..., 3) = (yaw, pitch, roll) [rad].
    Returns:
        dcm_BN: (..., 3, 3).
    """
    a = _f(angles)
    c, s = np.cos(a), np.sin(a)
    cps, ct, cph = c[..., 0], c[..., 1], c[..., 2]
    sps, st, sph = s[..., 0], s[..., 1], s[..., 2]
    return _stack33(
        ct * cps, ct * sps, -st,
        sph * st * cps - cph * sps, sph * st * sps + cph * cps, sph * ct,
        cph * st * cps + sph * sps, cph * st * sps - sph * cps, cph * ct,
    )


def dcm_to_euler321(dcm_BN: ArrayLike) -> FloatArray:
    r"""DCM ``[BN]`` -> (yaw, pitch, roll) 3-2-1 Euler angles.

    ::

        yaw   = atan2(C12, C11)
        pitch = atan2(-C13, sqrt(C11² + C12²))
        roll  = atan2(m23, m22),  [m] = [BN] (M2(pitch) M3(yaw))^T = M1(roll)

    i.e. ``m22 = -C21 sin(yaw) + C22 cos(yaw)`` and
    ``m23 = sin(pitch)(C21 cos(yaw) + C22 sin(yaw)) + C23 cos(pitch)``.
    Extracting roll from the residual rotation (rather than
    ``atan2(C23, C33)``) keeps ``euler321_to_dcm(dcm_to_euler321(C)) == C``
    accurate even at/near gimbal lock (pitch = ±90 deg), where only
    yaw ∓ roll is defined; there the yaw is whatever ``atan2`` gives for the
    (tiny) first-row entries and roll absorbs the rest.

    Args:
        dcm_BN: (..., 3, 3).
    Returns:
        (..., 3) = (yaw, pitch, roll): yaw, roll in (-pi, pi], pitch in [-pi/2, pi/2].
    """
    C = _f(dcm_BN)
    c11, c12, c13 = C[..., 0, 0], C[..., 0, 1], C[..., 0, 2]
    c21, c22, c23 = C[..., 1, 0], C[..., 1, 1], C[..., 1, 2]
    yaw = np.arctan2(c12, c11)
    pitch = np.arctan2(-c13, np.hypot(c11, c12))
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    m22 = -c21 * sy + c22 * cy
    m23 = sp * (c21 * cy + c22 * sy) + c23 * cp
    roll = np.arctan2(m23, m22)
    return np.stack([yaw, pitch, roll], axis=-1)


def euler321_to_mrp(angles: ArrayLike) -> FloatArray:
    r"""(yaw, pitch, roll) -> MRP ``sigma_BN`` (``|sigma| <= 1``), via the DCM.

    Args:
        angles: (..., 3).
    Returns:
        sigma: (..., 3).
    """
    return dcm_to_mrp(euler321_to_dcm(angles))


def mrp_to_euler321(sigma: ArrayLike) -> FloatArray:
    r"""MRP ``sigma_BN`` -> (yaw, pitch, roll), via the DCM.

    Args:
        sigma: (..., 3).
    Returns:
        (..., 3) = (yaw, pitch, roll).
    """
    return dcm_to_euler321(mrp_to_dcm(sigma))


# --------------------------------------------------------------------------
# principal rotation vector
# --------------------------------------------------------------------------
def prv_to_dcm(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    r"""Principal rotation (axis ``e``, angle ``phi``) -> ``[BN]`` (AMSS eq. 3.72).

    ::

        [BN] = cos(phi) I - sin(phi) [e x] + (1 - cos(phi)) e e^T = expm(-phi [e x])

    ``axis`` is normalised internally.

    Args:
        axis: (..., 3), non-zero.
        angle: (...) [rad]; broadcast against ``axis[..., 0]``.
    Returns:
        dcm_BN: (..., 3, 3).
    """
    e = _f(axis)
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    phi = _f(angle)[..., None, None]
    c, s = np.cos(phi), np.sin(phi)
    return c * np.eye(3) - s * skew(e) + (1.0 - c) * e[..., :, None] * e[..., None, :]


def dcm_to_prv(dcm_BN: ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""DCM ``[BN]`` -> principal rotation (axis, angle), angle in [0, pi].

    Via Shepperd's quaternion (``w >= 0``)::

        phi = 2 atan2(|(b1, b2, b3)|, b0),   e = (b1, b2, b3) / |(b1, b2, b3)|

    which is well conditioned for all angles.  For ``phi == 0`` the axis is
    undefined and ``(1, 0, 0)`` is returned.

    Args:
        dcm_BN: (..., 3, 3).
    Returns:
        (axis (..., 3) unit, angle (...)).
    """
    q = dcm_to_quat(dcm_BN)
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(n, q[..., 0])
    zero = n[..., None] == 0
    axis = np.where(zero, np.array([1.0, 0.0, 0.0]), v / np.where(zero, 1.0, n[..., None]))
    return axis, angle
