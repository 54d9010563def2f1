"""Sensors: IMU noise by Allan variance, accelerometer, star tracker, Sun sensors, magnetometer."""

import math

import numpy as np
import pytest

from mbsim import Scene, Simulation
from mbsim.attitude import mrp_to_dcm, sub_mrp
from mbsim.effects import MU_EARTH, R_EARTH, NBodyGravity, PointMassGravityModel
from mbsim.effects.magnetic_field import TiltedDipoleField
from mbsim.errors import ConfigurationError
from mbsim.messages import ForceAtSiteMsg, FrameStateMsg
from mbsim.sensors import (
    CoarseSunSensors,
    Imu,
    Magnetometer,
    StarTracker,
    allan_deviation,
    gauss_markov_allan_variance,
)
from mbsim.sensors.allan import FLICKER_FLOOR, GM_PEAK

SIGMA_BN = np.array([0.1, -0.2, 0.3])


def truth(r=(7000e3, 0.0, 0.0), sigma=SIGMA_BN, omega=(0.0, 0.0, 0.0)):
    msg = FrameStateMsg("truth")
    msg.write(time=0.0, r_BN_N=r, v_BN_N=[0.0, 7.5e3, 0.0], sigma_BN=sigma, omega_BN_B=omega)
    return msg


def sampled(sensor, period, duration, state_msg=None, field=None):
    """Run ``sensor`` on a fixed truth message; returns its output recorder."""
    sensor.state_in_msg.subscribe_to(state_msg or truth())
    if field is not None:
        sensor.field_in_msg.subscribe_to(field)
    rec = sensor.sensor_out_msg.recorder()
    sim = Simulation(progress=False)
    sim.add_task("sensors", period)
    sim.add_model_to_task("sensors", sensor, priority=1)
    sim.add_model_to_task("sensors", rec)
    sim.run(duration)
    return rec


def test_allan_fit_recovers_arw_and_bias_instability():
    # A static gyro, 4000 s at 10 Hz (2000 correlation times of its bias).
    # Least squares of the Allan variance on the noise terms' closed forms
    # (white rate N^2 / tau, the Gauss-Markov bias of known correlation time),
    # weighted by the variance itself (the estimate's error is relative), over
    # cluster times of 0.1 s to 80 s (at least 50 clusters each). Over seeds
    # the recovered B scatters by 3 % (1 sigma), N by 1.5 %.
    dt, T, N, B = 0.1, 2.0, 1e-4, 2e-4  # s, s, rad/sqrt(s), rad/s
    imu = Imu(dt, None, arw=N, bias_instability=B, bias_correlation_time=T, seed=2026)
    rec = sampled(imu, dt, 4000.0)
    rate = rec.omega_PN_P
    m = np.unique(np.logspace(0, math.log10(len(rate) // 50), 40).astype(int))
    found = []
    for axis in range(3):
        tau, adev = allan_deviation(rate[:, axis], dt, m)
        design = np.column_stack([1.0 / tau, gauss_markov_allan_variance(tau, 1.0, T)])
        coef = np.linalg.lstsq(design / adev[:, None] ** 2, np.ones_like(tau), rcond=None)[0]
        found.append((math.sqrt(coef[0]), GM_PEAK * math.sqrt(coef[1]) / FLICKER_FLOOR))
    for n_fit, b_fit in found:
        assert n_fit == pytest.approx(N, rel=0.1)
        assert b_fit == pytest.approx(B, rel=0.1)


def test_gyro_bias_and_random_walk():
    dt, K, b0 = 0.5, 2e-5, np.array([1e-3, -2e-3, 5e-4])
    rec = sampled(Imu(dt, None, gyro_bias=b0, rrw=K, seed=5), dt, 2000.0)
    drift = rec.omega_PN_P - b0  # the rate random walk alone (no white noise configured)
    steps = np.diff(drift, axis=0)
    assert np.std(steps) == pytest.approx(K * math.sqrt(dt), rel=0.05)  # 12000 steps
    assert np.mean(drift[0]) == 0.0  # starts at the constant bias


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_accelerometer_sees_the_thrust_not_gravity(backend):
    # In orbit with a constant body-frame force F: specific force F / m in body
    # axes. The trapezoidal gravity average errs by dt^2 |g''| / 12 ~ 1e-6 m/s^2.
    scene = Scene.from_xml_string("""<mujoco><worldbody><body name="sat"><freejoint/>
<inertial pos="0 0 0" mass="200" diaginertia="50 50 50"/></body></worldbody></mujoco>""",
                                  backend=backend)
    sat = scene.get_body("sat")
    r0 = 7000e3
    sat.set_position([r0, 0.0, 0.0])
    sat.set_velocity([0.0, math.sqrt(MU_EARTH / r0), 0.0])
    sat.set_attitude(SIGMA_BN)
    gravity = NBodyGravity(gravity_gradient=False)
    gravity.add_gravity_source("earth", PointMassGravityModel(mu=MU_EARTH), is_central_body=True)
    gravity.add_gravity_target("sat", sat)
    scene.add_model_to_dynamics_task(gravity)
    com = sat.get_center_of_mass()
    thrust = scene.add_force_actuator("thrust", com)
    force = ForceAtSiteMsg("force")
    F_B = np.array([0.2, -0.1, 0.4])
    force.write(time=0.0, force_S=F_B)
    thrust.force_in_msg.subscribe_to(force)
    imu = Imu(1.0, gravity, seed=1)
    imu.state_in_msg.subscribe_to(com.state_out_msg)
    rec = imu.sensor_out_msg.recorder()
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 1.0, priority=10)
    sim.add_model_to_task("dynamics", scene)
    sim.add_task("sensors", 1.0)
    sim.add_model_to_task("sensors", imu, priority=1)
    sim.add_model_to_task("sensors", rec)
    sim.run(60.0)
    assert rec.accel_valid[0] == 0 and np.all(rec.accel_valid[1:] == 1)
    np.testing.assert_allclose(rec.accel_P[1:], np.tile(F_B / 200.0, (60, 1)), atol=2e-6)


def test_star_tracker_noise_and_sun_exclusion():
    sig_x, sig_z = 2e-5, 1e-4  # rad
    boresight_B = np.array([0.0, 1.0, 1.0]) / math.sqrt(2)
    st = StarTracker(sigma_cross=sig_x, sigma_boresight=sig_z, boresight_B=boresight_B,
                     seed=11)
    rec = sampled(st, 1.0, 4000.0)
    # Error rotation vectors (4 sigma for small MRPs) in B, then about the boresight
    # and the two cross axes.
    err_B = 4.0 * np.array([sub_mrp(s, SIGMA_BN) for s in rec.sigma_BN])
    about = err_B @ boresight_B
    across = err_B - about[:, None] * boresight_B
    assert np.std(about) == pytest.approx(sig_z, rel=0.05)  # 4000 samples: 1.1 % std error
    assert np.sqrt(np.mean(np.sum(across**2, axis=1)) / 2) == pytest.approx(sig_x, rel=0.05)
    assert np.all(rec.valid == 1)
    # The Sun 20 deg off the boresight, the exclusion 30 deg: blind.
    boresight_N = mrp_to_dcm(SIGMA_BN).T @ boresight_B
    off = np.cross(boresight_N, [1.0, 0.0, 0.0])
    off /= np.linalg.norm(off)
    sun_dir = math.cos(math.radians(20)) * boresight_N + math.sin(math.radians(20)) * off
    r = np.array([7000e3, 0.0, 0.0])
    for exclusion, valid in ((math.radians(30), 0.0), (math.radians(10), 1.0)):
        st = StarTracker(boresight_B=boresight_B, sun_exclusion=exclusion,
                         sun_position=lambda t: r + 1.5e11 * sun_dir)
        assert st.sun_angle(0.0, r, SIGMA_BN) == pytest.approx(math.radians(20), abs=1e-9)
        rec = sampled(st, 1.0, 3.0)
        assert np.all(rec.valid == valid)


def test_coarse_sun_sensors_cosine_and_eclipse():
    normals = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [-1.0, 0, 0], [1.0, 1.0, 0]])
    sun_N = np.array([1.5e11, 0.0, 0.0])
    fov = math.radians(60)
    for r, lit in (([7000e3, 0, 0], True), ([-7000e3, 0, 0], False)):
        css = CoarseSunSensors(normals, lambda t: sun_N, fov=fov, scale=2.0)
        rec = sampled(css, 1.0, 1.0, truth(r=r, sigma=[0.0, 0.0, 0.05]))
        s_B = mrp_to_dcm([0.0, 0.0, 0.05]) @ (sun_N - r)
        cos = normals / np.linalg.norm(normals, axis=1)[:, None] @ (s_B / np.linalg.norm(s_B))
        expected = np.where(cos >= math.cos(fov), 2.0 * cos, 0.0) * lit
        assert expected.max() > 0.5 or not lit  # some sensors see the Sun
        np.testing.assert_allclose(rec.values[-1], expected, rtol=1e-13, atol=1e-15)


def test_tilted_dipole_and_magnetometer():
    field = TiltedDipoleField(omega=0.0)
    g = field.g_E
    r = 2 * R_EARTH
    # On the dipole axis the field is 2 |g| (R / r)^3, on its equator |g| (R / r)^3.
    axis_point = -g / np.linalg.norm(g) * r
    eq = np.cross(g, [1.0, 0.0, 0.0])
    eq_point = eq / np.linalg.norm(eq) * r
    k = (field.radius / r) ** 3
    B = field.field_N(0.0, np.array([axis_point, eq_point]))
    np.testing.assert_allclose(B[0], 2 * k * g,
                               rtol=1e-13)
    np.testing.assert_allclose(B[1], -k * g, rtol=1e-13, atol=1e-22)
    # The Earth turns the field with it: after half a turn, the field at R_z(pi) r
    # is R_z(pi) of the field at r.
    turning = TiltedDipoleField()
    half = np.diag([-1.0, -1.0, 1.0])
    np.testing.assert_allclose(turning.field_N(math.pi / turning.omega, eq_point @ half),
                               turning.field_N(0.0, eq_point) @ half, rtol=1e-11, atol=1e-20)

    state = truth(r=eq_point)
    field.add_target(state)
    noise = 1e-7
    tam = Magnetometer(noise=noise, bias=[1e-8, 0, 0], seed=3)
    tam.field_in_msg.subscribe_to(field.field_out_msgs[0])
    tam.state_in_msg.subscribe_to(state)
    rec = tam.sensor_out_msg.recorder()
    sim = Simulation(progress=False)
    sim.add_task("fsw", 1.0)
    sim.add_model_to_task("fsw", field, priority=2)
    sim.add_model_to_task("fsw", tam, priority=1)
    sim.add_model_to_task("fsw", rec)
    sim.run(2000.0)
    err = rec.B_B - (mrp_to_dcm(SIGMA_BN) @ (-k * g) + [1e-8, 0, 0])
    assert np.std(err) == pytest.approx(noise, rel=0.05)
    assert np.all(np.abs(np.mean(err, axis=0)) < 5 * noise / math.sqrt(len(err)))


def test_seeded_and_reproducible():
    runs = [sampled(Imu(0.1, None, arw=1e-4, seed=seed), 0.1, 5.0).omega_PN_P
            for seed in (4, np.random.SeedSequence(4), 5)]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.allclose(runs[0], runs[2])
    imu = Imu(0.1, None, arw=1e-4, seed=4)
    state = imu.state_dict()
    first = imu.rng.standard_normal(3)
    imu.load_state_dict(state)
    np.testing.assert_array_equal(imu.rng.standard_normal(3), first)


def test_bad_parameters_are_named():
    cases = [(lambda: Imu(0.0, None), "period"), (lambda: Imu(1.0, None, arw=-1.0), "arw"),
             (lambda: Imu(1.0, object()), "gravity"),
             (lambda: Imu(1.0, None, bias_correlation_time=0.0), "bias_correlation_time"),
             (lambda: Imu(1.0, None, seed=-3), "seed"),
             (lambda: StarTracker(sun_exclusion=0.1), "sun_position"),
             (lambda: StarTracker(sigma_cross=-1.0), "sigma_cross"),
             (lambda: CoarseSunSensors([[1.0, 0.0]], lambda t: 0), "normals_B"),
             (lambda: CoarseSunSensors([[1.0, 0, 0]], lambda t: 0, fov=4.0), "fov"),
             (lambda: Magnetometer(noise=-1.0), "noise"),
             (lambda: allan_deviation(np.zeros(10), 0.1, [6]), "cluster")]
    for make, name in cases:
        with pytest.raises(ConfigurationError, match=name):
            make()
    # A sensor sampled off its period is refused (its noise would be scaled wrong).
    with pytest.raises(ConfigurationError, match="period"):
        sampled(Imu(0.5, None), 1.0, 3.0)
