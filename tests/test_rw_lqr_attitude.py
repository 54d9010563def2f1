"""The LQR example: a gain designed from scene.linearize on either backend, and a
simulated closed loop that follows the linear prediction."""

import numpy as np

from mbsim.fsw.lqr import mrp_to_rotation_vector
from mbsim.scenarios import rw_attitude_control as rw
from mbsim.scenarios import rw_lqr_attitude as lqr


def attitude_rows(plant):
    return [plant.state_names.index(f"bus.{q}_{c}") for q in ("theta", "omega") for c in "xyz"]


def test_the_gain_is_the_same_from_either_backend_and_stabilizes_the_plant():
    (K_mj, plant), (K_pin, _) = lqr.design("mujoco"), lqr.design("pinocchio")
    assert np.abs(K_mj - K_pin).max() <= 1e-6 * np.abs(K_pin).max()
    rows = attitude_rows(plant)
    closed = plant.A[np.ix_(rows, rows)] - plant.B[rows] @ K_mj
    assert np.linalg.eigvals(closed).real.max() < -1e-3


def test_a_small_error_decays_as_the_zero_order_hold_linear_closed_loop_predicts():
    """From 0.012 rad, unsaturated, for 60 s at 10 Hz: the simulation (nonlinear,
    gravity, wheels as bodies) follows x[k+1] = (Ad - Bd K) x[k] of the plant's
    discretize(0.1) to second order in the error, ~|theta0| / 30 of it."""
    K, plant = lqr.design("mujoco")
    sigma0 = np.array([0.001, 0.002, -0.003])
    series = rw.run("mujoco", 60.0, K_lqr=K, sigma_BN=sigma0, omega_BN_B=(0, 0, 0))["series"]
    rows = attitude_rows(plant)
    d = plant.discretize(0.1)
    Phi = d.Ad[np.ix_(rows, rows)] - d.Bd[rows] @ K
    x = np.r_[mrp_to_rotation_vector(sigma0), 0.0, 0.0, 0.0]
    worst = 0.0
    for sigma in series["sigma_BR"]:
        worst = max(worst, np.abs(mrp_to_rotation_vector(sigma) - x[:3]).max())
        x = Phi @ x
    theta0 = np.abs(mrp_to_rotation_vector(sigma0)).max()
    assert worst < 1e-3 * theta0
    # and it did move: the error fell by an order of magnitude
    assert np.abs(mrp_to_rotation_vector(series["sigma_BR"][-1])).max() < 0.1 * theta0


def test_settling_time_is_when_the_angle_stays_within_two_percent():
    t = np.arange(5.0)
    sigma = np.array([[1.0, 0, 0], [0.5, 0, 0], [0.001, 0, 0], [0.1, 0, 0], [0.001, 0, 0]])
    assert lqr.settling_time(t, sigma) == 4.0
    assert lqr.settling_time(t[:4], sigma[:4]) == float("inf")
