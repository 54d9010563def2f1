"""Stochastic model states: Euler-Maruyama and the Ornstein-Uhlenbeck process."""

import math

import numpy as np
import pytest

from mbsim import RK4, DynamicObject, EulerMaruyama, Scene, Simulation
from mbsim.effects import CannonballDrag, ExponentialAtmosphere, OrnsteinUhlenbeckProcess
from mbsim.effects.stochastic import ScalarSignalMsg
from mbsim.errors import ConfigurationError

TAU, SIGMA, MEAN = 10.0, 0.15, 1.0  # s, -, -


def ou_series(seed, duration, tick=1.0, max_step=0.5, **kwargs):
    process = OrnsteinUhlenbeckProcess(TAU, SIGMA, MEAN, **kwargs)
    obj = DynamicObject("dispersion", EulerMaruyama(max_step=max_step, seed=seed))
    obj.add_model_to_dynamics_task(process)
    rec = process.value_out_msg.recorder()
    sim = Simulation(progress=False)
    sim.add_task("tick", tick)
    sim.add_model_to_task("tick", obj)
    sim.add_model_to_task("tick", rec, priority=-1)
    sim.run(duration)
    return rec.times, rec.value


def test_stationary_statistics():
    # 1000 correlation times; the first 10 are the start-up transient from x = 0.
    h, tick = 0.5, 2.0
    t, value = ou_series(seed=20261217, duration=1000 * TAU, tick=tick, max_step=h)
    x = value[t >= 10 * TAU] - MEAN
    # Euler-Maruyama's stationary variance at step h is sigma^2 / (1 - h / 2 tau),
    # 2.5 % above the SDE's, well inside the peer's 20 %; its lag-one-tick
    # correlation (1 - h / tau)^(tick / h) is 0.3 % below exp(-tick / tau).
    var = SIGMA**2 / (1 - h / (2 * TAU))
    # The peer's tolerances, and the mean of x against its standard error
    # (about 500 independent samples: sigma / sqrt(500) = 0.0067).
    assert np.mean(MEAN + x) == pytest.approx(MEAN, rel=0.05)
    assert abs(np.mean(x)) < 4 * SIGMA / math.sqrt(len(x) * tick / (2 * TAU))
    assert np.var(x) == pytest.approx(var, rel=0.2)
    lag1 = np.mean(x[1:] * x[:-1]) / np.var(x)
    assert lag1 == pytest.approx(math.exp(-tick / TAU), rel=0.03)


def test_seeded_runs_repeat_and_seeds_differ():
    _, a = ou_series(seed=7, duration=200.0)
    _, b = ou_series(seed=np.random.SeedSequence(7), duration=200.0)
    _, c = ou_series(seed=8, duration=200.0)
    np.testing.assert_array_equal(a, b)
    assert np.std(a) > 0 and not np.allclose(a, c)


def test_generator_state_is_checkpointed():
    em = EulerMaruyama(seed=3)
    state = em.state_dict()
    first = em.rng.standard_normal(4)
    em.load_state_dict(state)
    np.testing.assert_array_equal(em.rng.standard_normal(4), first)


def test_no_noise_without_a_stochastic_integrator():
    obj = DynamicObject("dispersion", RK4())
    obj.add_model_to_dynamics_task(OrnsteinUhlenbeckProcess(TAU, SIGMA, name="ou"))
    sim = Simulation(progress=False)
    sim.add_task("tick", 1.0)
    sim.add_model_to_task("tick", obj)
    with pytest.raises(ConfigurationError, match=r"ou\.x.*EulerMaruyama"):
        sim.run(1.0)


def test_zero_sigma_is_the_deterministic_decay():
    # Without diffusion Euler-Maruyama is explicit Euler: x_k = x_0 (1 - h / tau)^k.
    h = 0.5
    process = OrnsteinUhlenbeckProcess(TAU, 0.0, MEAN, initial=0.2)
    obj = DynamicObject("decay", EulerMaruyama(max_step=h, seed=1))
    obj.add_model_to_dynamics_task(process)
    sim = Simulation(progress=False)
    sim.add_task("tick", 1.0)
    sim.add_model_to_task("tick", obj)
    sim.run(50.0)
    assert process.value_out_msg.payload.value - MEAN == pytest.approx(
        0.2 * (1 - h / TAU) ** 100, rel=1e-12)


def test_bad_parameters_are_named():
    for args, name in [((0.0, 0.1), "tau"), ((1.0, -0.1), "sigma"), ((1.0, 0.1, math.nan), "mean")]:
        with pytest.raises(ConfigurationError, match=name):
            OrnsteinUhlenbeckProcess(*args)
    with pytest.raises(ConfigurationError, match="seed"):
        EulerMaruyama(seed=-1)
    with pytest.raises(ConfigurationError, match="noise"):
        OrnsteinUhlenbeckProcess(1.0, 0.1).register_state("y", noise=-1)


SPHERE = """<mujoco><worldbody><body name="sat"><freejoint/>
<geom type="sphere" size="0.5" mass="100"/></body></worldbody></mujoco>"""


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_drag_follows_the_density_factor(backend):
    forces = []
    for factor in (None, 1.3):
        scene = Scene.from_xml_string(SPHERE, backend=backend)
        sat = scene.get_body("sat")
        sat.set_position([6778e3, 0.0, 0.0])
        sat.set_velocity([0.0, 7600.0, 0.0])
        drag = CannonballDrag(ExponentialAtmosphere(3.7e-12, 400e3, 58.5e3))
        drag.add_target(2.2, 1.0, sat.get_center_of_mass().state_out_msg)
        if factor is not None:
            scale = ScalarSignalMsg("scale")
            scale.write(time=0.0, value=factor)
            drag.density_scale_in_msg.subscribe_to(scale)
        scene.add_model_to_dynamics_task(drag)
        sim = Simulation(progress=False)
        sim.add_task("dynamics", 1.0)
        sim.add_model_to_task("dynamics", scene)
        sim.initialize()
        drag.update(0.0)
        forces.append(drag.force_out_msgs[0].payload.force_S.copy())
    assert np.linalg.norm(forces[0]) > 0
    np.testing.assert_allclose(forces[1], 1.3 * forces[0], rtol=1e-14)


def test_a_scene_integrates_its_stochastic_states():
    # The process in a scene's dynamics task, the scene on Euler-Maruyama: the
    # body's uniform motion is exact under Euler; the process keeps its law.
    scene = Scene.from_xml_string(SPHERE, integrator=EulerMaruyama(max_step=0.5, seed=9))
    body = scene.get_body("sat")
    body.set_velocity([1.0, -2.0, 0.5])
    process = OrnsteinUhlenbeckProcess(TAU, SIGMA, MEAN)
    scene.add_model_to_dynamics_task(process)
    rec = process.value_out_msg.recorder()
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 2.0)
    sim.add_model_to_task("dynamics", scene)
    sim.add_model_to_task("dynamics", rec, priority=-1)
    sim.run(1000 * TAU)
    r = body.get_origin().state_out_msg.payload.r_BN_N
    np.testing.assert_allclose(r, [1e4, -2e4, 5e3], rtol=1e-12)
    assert np.std(rec.value) == pytest.approx(SIGMA, rel=0.2)
    assert "EulerMaruyama is no Runge-Kutta tableau" in sim.describe()
