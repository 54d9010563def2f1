"""Gravity-gradient torque of NBodyGravity: the closed form, and pitch libration."""

import numpy as np
import pytest

from mbsim import DOP853, Scene, Simulation
from mbsim.attitude import dcm_to_mrp, mrp_to_dcm
from mbsim.compiled.planner import ModelSequence
from mbsim.effects.gravity import NBodyGravity
from mbsim.effects.gravity_models import (
    MU_EARTH,
    MU_MOON,
    R_EARTH,
    PointMassGravityModel,
    ZonalHarmonicsGravityModel,
)
from mbsim.errors import ConfigurationError

BACKENDS = ["mujoco", "pinocchio"]

# A body with a full (non-diagonal) inertia, so every term of r x I r counts.
SAT = """<mujoco><worldbody><body name="sat"><freejoint/>
<inertial pos="0 0 0" mass="500" fullinertia="120 100 40 3 -5 2"/>
</body></worldbody></mujoco>"""
SIGMA_BN = np.array([0.2, -0.35, 0.1])
R_N = np.array([6000e3, 2500e3, -1800e3])
MOON_N = np.array([-3.0e8, 2.0e8, 0.5e8])


def closed_form(mu, r_N, sigma_BN, I_B):
    """tau_B = 3 mu / r^3 (r_hat_B x I_B r_hat_B), written out with numpy."""
    r_B = mrp_to_dcm(sigma_BN) @ r_N
    u = r_B / np.linalg.norm(r_B)
    return 3 * mu / np.linalg.norm(r_N) ** 3 * np.cross(u, I_B @ u)


def built(backend, sources, **kwargs):
    scene = Scene.from_xml_string(SAT, backend=backend)
    sat = scene.get_body("sat")
    sat.set_position(R_N)
    sat.set_attitude(SIGMA_BN)
    gravity = NBodyGravity(**kwargs)
    for name, model, position in sources:
        gravity.add_gravity_source(name, model, is_central_body=position is None,
                                   position=position)
    gravity.add_gravity_target("sat", sat)
    scene.add_model_to_dynamics_task(gravity)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 1.0)
    sim.add_model_to_task("dynamics", scene)
    sim.initialize()
    return scene, sat, gravity


EARTH = ("earth", PointMassGravityModel(mu=MU_EARTH), None)
ZONAL = ("earth", ZonalHarmonicsGravityModel(mu=MU_EARTH, radius=R_EARTH), None)
MOON = ("moon", PointMassGravityModel(mu=MU_MOON), lambda t: MOON_N)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("sources", [[EARTH], [ZONAL], [EARTH, MOON]],
                         ids=["point-mass", "zonal", "earth+moon"])
def test_torque_is_the_closed_form(backend, sources):
    # rtol 1e-12: the kernel and numpy evaluate the same formula in a different
    # order; their difference is a few ulps of the 1e-4 N m torque.
    scene, sat, gravity = built(backend, sources)
    I_B = sat.mass_properties_out_msg.payload.I_B.copy()
    expected = sum(closed_form(model.mu, R_N - (pos(0.0) if pos else 0.0), SIGMA_BN, I_B)
                   for _, model, pos in sources)
    assert np.linalg.norm(expected) > 1e-5  # the torque tested is not a zero
    # The model's update, and the same model run as a compiled program (fused).
    for run in (gravity.update, ModelSequence([gravity]).run):
        gravity.torque_out_msgs[0].payload.torque_S[...] = np.nan
        run(0.0)
        np.testing.assert_allclose(gravity.torque_out_msgs[0].payload.torque_S, expected,
                                   rtol=1e-12, atol=1e-12 * np.linalg.norm(expected))


def test_torque_follows_the_current_inertia():
    scene, sat, gravity = built("mujoco", [EARTH])
    new_I = np.array([[300.0, 10.0, 0.0], [10.0, 90.0, -4.0], [0.0, -4.0, 250.0]])
    sat.set_mass_properties(I_B=new_I)
    gravity.update(0.0)
    np.testing.assert_allclose(gravity.torque_out_msgs[0].payload.torque_S,
                               closed_form(MU_EARTH, R_N, SIGMA_BN, new_I), rtol=1e-12)


def test_switched_off_there_is_no_torque_actuator():
    scene, sat, gravity = built("mujoco", [EARTH], gravity_gradient=False)
    assert not gravity.gravity_gradient
    assert gravity.torque_out_msgs == [] and gravity.torque_actuators == []


def test_bad_parameters_are_named():
    with pytest.raises(ConfigurationError, match="gravity_gradient"):
        NBodyGravity(gravity_gradient="yes")

    class NoMu:
        def acceleration(self, r):
            return np.zeros_like(r)

    with pytest.raises(ConfigurationError, match="model.mu"):
        NBodyGravity().add_gravity_source("field", NoMu(), is_central_body=True)
    # Without the gradient, a field needs no mu.
    NBodyGravity(gravity_gradient=False).add_gravity_source("field", NoMu(),
                                                            is_central_body=True)


@pytest.mark.parametrize("backend", BACKENDS)
def test_small_pitch_libration_period(backend):
    # A rigid body in a circular orbit, axes 1 along-track, 2 against the orbit
    # normal, 3 to nadir, turning with the orbit; a small pitch offset oscillates
    # at n sqrt(3 (I_1 - I_3) / I_2) (e.g. Hughes, Spacecraft Attitude Dynamics, 8.2).
    I_1, I_2, I_3 = 120.0, 100.0, 40.0
    xml = f"""<mujoco><worldbody><body name="sat"><freejoint/>
<inertial pos="0 0 0" mass="100" diaginertia="{I_1} {I_2} {I_3}"/>
</body></worldbody></mujoco>"""
    scene = Scene.from_xml_string(xml, backend=backend, integrator=DOP853(rtol=1e-10, atol=1e-9))
    sat = scene.get_body("sat")
    radius = 7000e3
    n = np.sqrt(MU_EARTH / radius**3)
    theta0 = 1e-3  # rad: the amplitude's own period correction, theta0^2 / 16, is 6e-8
    sat.set_position([radius, 0.0, 0.0])
    sat.set_velocity([0.0, n * radius, 0.0])
    # [NB] columns b1 = y, b2 = -z, b3 = -x, turned by theta0 about b2.
    c, s = np.cos(theta0), np.sin(theta0)
    NB0 = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    pitch = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])  # [B0 B]
    sat.set_attitude(dcm_to_mrp((NB0 @ pitch).T))
    sat.set_attitude_rate([0.0, -n, 0.0])
    gravity = NBodyGravity()
    gravity.add_gravity_source("earth", PointMassGravityModel(mu=MU_EARTH), is_central_body=True)
    gravity.add_gravity_target("sat", sat)
    scene.add_model_to_dynamics_task(gravity)
    com = sat.get_center_of_mass().state_out_msg
    rec = com.recorder()
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 5.0)
    sim.add_model_to_task("dynamics", scene)
    sim.add_model_to_task("dynamics", rec, priority=-1)
    omega_p = n * np.sqrt(3 * (I_1 - I_3) / I_2)
    expected = 2 * np.pi / omega_p
    sim.run(round(2.6 * expected / 5.0) * 5.0)
    # Pitch: the angle of b3 from nadir about the orbit normal, from b3's
    # along-track component (orbit plane x-y).
    r = rec.r_BN_N
    nadir = -r / np.linalg.norm(r, axis=1)[:, None]
    along = np.cross(np.array([0.0, 0.0, 1.0]), -nadir)
    b3 = np.array([mrp_to_dcm(sg)[2] for sg in rec.sigma_BN])
    theta = np.arctan2(np.einsum("ij,ij->i", b3, along), np.einsum("ij,ij->i", b3, nadir))
    assert np.abs(theta).max() == pytest.approx(theta0, rel=0.02)  # a small oscillation
    k = np.nonzero(np.sign(theta[:-1]) != np.sign(theta[1:]))[0]
    t = rec.times
    crossings = t[k] - theta[k] * (t[k + 1] - t[k]) / (theta[k + 1] - theta[k])
    assert len(crossings) >= 5
    period = 2 * np.mean(np.diff(crossings))
    assert period == pytest.approx(expected, rel=1e-3)
