"""Orbital-element feedback: Gauss's variational equations, and the closed loop."""

import math

import numpy as np
import pytest

from mbsim import RK4, Scene, Simulation
from mbsim.effects import MU_EARTH, NBodyGravity, PointMassGravityModel
from mbsim.errors import ConfigurationError
from mbsim.fsw.adapters import CmdForceInertialToForceAtSite
from mbsim.fsw.messages import ClassicElementsMsg
from mbsim.fsw.orbital_element_control import (
    OrbitalElementControl,
    OsculatingElements,
    gauss_control_matrix,
    lvlh_dcm,
    mean_anomaly,
    true_anomaly,
)
from mbsim.orbits import OrbitalElements, elements_to_rv, rv_to_elements

CHIEF = OrbitalElements(a=20000e3, e=0.1, i=math.radians(30), raan=math.radians(40),
                        argp=math.radians(60), f=1.0)


def element_vector(r, v):
    oe = rv_to_elements(MU_EARTH, r, v)
    return np.array([oe.a, oe.e, oe.i, oe.raan, oe.argp, mean_anomaly(oe.f, oe.e)])


def elements_msg(name, oe):
    msg = ClassicElementsMsg(name)
    msg.write(time=0.0, a=oe.a, e=oe.e, i=oe.i, raan=oe.raan, argp=oe.argp, f=oe.f)
    return msg


def test_force_gives_the_element_rates_of_gauss_equations():
    # The peer's check (chief a = 20000 km, e = 0.1): the element rates the
    # commanded acceleration produces, by central differences of the exact
    # two-body elements of (r, v +- a eps), equal -B B^T y / m.
    mass = 50.0
    K = np.diag([1e5, 2e5, 3e5, 4e5, 5.0, 6.0])
    deputy = OrbitalElements(CHIEF.a + 2e3, CHIEF.e + 1e-3, CHIEF.i - 2e-4, CHIEF.raan + 3e-4,
                             CHIEF.argp - 1e-3, CHIEF.f + 2e-3)
    control = OrbitalElementControl(MU_EARTH, K)
    control.target_oe_in_msg.subscribe_to(elements_msg("target", CHIEF))
    control.current_oe_in_msg.subscribe_to(elements_msg("current", deputy))
    control.update(0.0)
    a_N = control.force_out_msg.payload.force_request_N / mass
    r, v = elements_to_rv(MU_EARTH, deputy)
    eps = 1e-3 / np.linalg.norm(a_N)  # a velocity change of 1 mm/s
    rates = (element_vector(r, v + a_N * eps) - element_vector(r, v - a_N * eps)) / (2 * eps)
    rates[0] /= deputy.a  # the first row is d(a)/dt / a
    B = gauss_control_matrix(MU_EARTH, deputy)
    np.testing.assert_allclose(B @ (lvlh_dcm(r, v) @ a_N), rates, rtol=1e-6)
    y = K @ control.element_errors()
    np.testing.assert_allclose(rates, -B @ B.T @ y / mass, rtol=1e-6)
    # The errors: [da / a, de, di, draan, dargp, dM]
    np.testing.assert_allclose(control.element_errors()[:5],
                               [2e3 / CHIEF.a, 1e-3, -2e-4, 3e-4, -1e-3], rtol=1e-9)


def test_anomalies_round_trip():
    for e in (0.0, 0.1, 0.7):
        for f in np.linspace(-3.0, 3.0, 13):
            assert true_anomaly(mean_anomaly(f, e), e) == pytest.approx(f, abs=1e-12)


TWO = """<mujoco><worldbody>
<body name="chief"><freejoint/><inertial pos="0 0 0" mass="10" diaginertia="1 1 1"/></body>
<body name="deputy"><freejoint/><inertial pos="0 0 0" mass="10" diaginertia="1 1 1"/></body>
</worldbody></mujoco>"""


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_deputy_element_errors_decay(backend):
    # A 10 kg deputy 1 km above a chief in a 7000 km orbit, with offsets in e, i
    # and raan. Gains for a time constant of about 1000 s (K = m / (B^2 tau),
    # B ~ 2 / (n a) for a and e); argp and M are not controlled.
    chief = OrbitalElements(7000e3, 0.05, math.radians(45), math.radians(20),
                            math.radians(30), 0.0)
    deputy = OrbitalElements(chief.a + 1e3, chief.e + 2e-4, chief.i + 2e-4,
                             chief.raan + 2e-4, chief.argp, chief.f)
    scene = Scene.from_xml_string(TWO, backend=backend, integrator=RK4())
    gravity = NBodyGravity(gravity_gradient=False)
    gravity.add_gravity_source("earth", PointMassGravityModel(mu=MU_EARTH), is_central_body=True)
    for name, oe in (("chief", chief), ("deputy", deputy)):
        body = scene.get_body(name)
        r, v = elements_to_rv(MU_EARTH, oe)
        body.set_position(r)
        body.set_velocity(v)
        gravity.add_gravity_target(name, body)
    scene.add_model_to_dynamics_task(gravity)
    target = OsculatingElements(MU_EARTH, name="target")
    target.state_in_msg.subscribe_to(scene.get_body("chief").get_center_of_mass().state_out_msg)
    current = OsculatingElements(MU_EARTH, name="current")
    com = scene.get_body("deputy").get_center_of_mass()
    current.state_in_msg.subscribe_to(com.state_out_msg)
    control = OrbitalElementControl(MU_EARTH, np.diag([1.4e5, 1.4e5, 1e6, 5e5, 0.0, 0.0]))
    control.target_oe_in_msg.subscribe_to(target.elements_out_msg)
    control.current_oe_in_msg.subscribe_to(current.elements_out_msg)
    adapter = CmdForceInertialToForceAtSite()
    adapter.cmd_force_in_msg.subscribe_to(control.force_out_msg)
    act = scene.add_inertial_force_actuator("thrust", com)
    act.force_in_msg.subscribe_to(adapter.force_out_msg)
    adapter.force_out_msg.write(None, 0.0)
    sim = Simulation(progress=False)
    sim.add_task("fsw", 30.0)  # RK4 at 30 s: n h = 0.03 rad per step
    sim.add_model_to_task("fsw", scene, priority=10)
    for priority, model in enumerate((adapter, control, current, target)):
        sim.add_model_to_task("fsw", model, priority=priority)
    errors = []
    sim.run(0.0)
    errors.append(control.element_errors())
    sim.run(3 * 2 * math.pi * math.sqrt(chief.a**3 / MU_EARTH))
    errors.append(control.element_errors())
    start, end = np.abs(errors[0][:4]), np.abs(errors[1][:4])
    np.testing.assert_allclose(start, [1e3 / chief.a, 2e-4, 2e-4, 2e-4], rtol=1e-6)
    assert np.all(end < 1e-2 * start), (start, end)  # 3e-4 or less measured


def test_integral_term_integrates_the_errors():
    # Constant element errors (fixed messages): with K = 0 the integral state is
    # t delta_oe and the force -[NH] B^T Ki t delta_oe.
    deputy = OrbitalElements(CHIEF.a + 2e3, CHIEF.e + 1e-3, CHIEF.i, CHIEF.raan,
                             CHIEF.argp, CHIEF.f)
    Ki = np.diag([1.0, 2.0, 0.0, 0.0, 0.0, 0.0])
    control = OrbitalElementControl(MU_EARTH, np.zeros((6, 6)), Ki=Ki)
    control.target_oe_in_msg.subscribe_to(elements_msg("target", CHIEF))
    control.current_oe_in_msg.subscribe_to(elements_msg("current", deputy))
    scene = Scene.from_xml_string(TWO)
    scene.add_model_to_dynamics_task(control)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 1.0)
    sim.add_model_to_task("dynamics", scene)
    sim.run(10.0)
    err = control.element_errors()
    np.testing.assert_allclose(control.integral.value, 10.0 * err, rtol=1e-12)
    r, v = elements_to_rv(MU_EARTH, deputy)
    expected = -lvlh_dcm(r, v).T @ gauss_control_matrix(MU_EARTH, deputy).T @ (Ki @ (10.0 * err))
    np.testing.assert_allclose(control.force_out_msg.payload.force_request_N, expected,
                               rtol=1e-12)


def test_bad_parameters_are_named():
    with pytest.raises(ConfigurationError, match="K"):
        OrbitalElementControl(MU_EARTH, np.eye(5))
    with pytest.raises(ConfigurationError, match="mu"):
        OrbitalElementControl(-1.0, np.eye(6))
    with pytest.raises(ConfigurationError, match="singular"):
        gauss_control_matrix(MU_EARTH, OrbitalElements(7e6, 0.0, 0.5, 0.0, 0.0, 0.0))
    with pytest.raises(ConfigurationError, match="offset"):
        OsculatingElements(MU_EARTH, offset=[1.0, 2.0])
    # An integral gain needs the dynamics task (its integral is a continuous state).
    control = OrbitalElementControl(MU_EARTH, np.eye(6), Ki=np.eye(6))
    control.target_oe_in_msg.subscribe_to(elements_msg("t", CHIEF))
    control.current_oe_in_msg.subscribe_to(elements_msg("c", CHIEF))
    sim = Simulation(progress=False)
    sim.add_task("fsw", 1.0)
    sim.add_model_to_task("fsw", control)
    with pytest.raises(ConfigurationError, match="dynamics task"):
        sim.run(1.0)
