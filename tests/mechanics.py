"""Conserved quantities of a simulated vehicle, from its messages."""

import numpy as np

from mbsim.attitude import mrp_to_dcm


def momentum_and_energy(scene, bodies):
    """Angular momentum about the system CoM (N) and kinetic energy, from messages."""
    m = np.array([float(b.mass_properties_out_msg.payload.mass) for b in bodies])
    states = [b.get_center_of_mass().state_out_msg.payload for b in bodies]
    r = np.array([s.r_BN_N for s in states])
    v = np.array([s.v_BN_N for s in states])
    r_c, v_c = m @ r / m.sum(), m @ v / m.sum()
    H, T = np.zeros(3), 0.0
    for k, (b, s) in enumerate(zip(bodies, states)):
        I_B, w = b.mass_properties_out_msg.payload.I_B, s.omega_BN_B
        H += m[k] * np.cross(r[k] - r_c, v[k] - v_c) + mrp_to_dcm(s.sigma_BN).T @ (I_B @ w)
        T += 0.5 * m[k] * (v[k] - v_c) @ (v[k] - v_c) + 0.5 * w @ I_B @ w
    return H, T


def linear_momentum(bodies):
    """The system's linear momentum (N components, kg m/s), from messages."""
    return sum(float(b.mass_properties_out_msg.payload.mass)
               * b.get_center_of_mass().state_out_msg.payload.v_BN_N for b in bodies)
