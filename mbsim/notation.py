"""Frames, notation and conventions: the one place that defines them.

Frames
    N   the inertial frame (the world frame of the vehicle file). For orbital
        scenarios its origin is the central body's centre.
    B   a body-fixed frame: the body origin frame of an MJCF ``<body>``, the
        frame at a body's centre of mass (body axes), or a site frame S.
    R   a reference (target) frame of guidance.

Monogram names (the GN&C convention, as in Schaub & Junkins)
    ``r_BN_N``      position of B's origin relative to N's, in N components (m)
    ``v_BN_N``      inertial velocity of B's origin, in N components (m/s)
    ``sigma_BN``    modified Rodrigues parameters of B relative to N, |sigma| <= 1
    ``omega_BN_B``  angular velocity of B relative to N, in B components (rad/s)
    ``dcm_BN``      direction cosine matrix [BN]: v_B = [BN] v_N
    ``force_S``     a force in site-frame (S) components (N)

Attitude
    Quaternions are scalar first (w, x, y, z). A body's MuJoCo quaternion
    (``xquat``, and the free-joint part of q) is beta_BN in this convention.
    Conversions live in :mod:`mbsim.attitude`.

State convention (every backend)
    q, v follow MuJoCo's ``qpos``/``qvel`` layout; see
    :mod:`mbsim.backends.base` for the details and :mod:`mbsim.dynamic_object` for the
    integrated state vector.

Units
    SI throughout; angles in radians (the vehicle file's ``<compiler angle>`` is
    applied by MuJoCo's compiler); time in seconds at the API and integer
    nanoseconds inside the scheduler (:mod:`mbsim.simulation`).
"""
