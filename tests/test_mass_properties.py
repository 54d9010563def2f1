"""Time-varying mass properties, analytic mass matrices and the system CoM, both backends."""

import warnings

import numpy as np
import pytest

from mbsim import (
    DOP853,
    RK4,
    ConfigurationError,
    ForceAtSiteMsg,
    MassPropertiesMsg,
    MassPropertiesRateMsg,
    MessageError,
    Model,
    Scene,
    Simulation,
    TorqueAtSiteMsg,
)
from mbsim.attitude import mrp_to_dcm, skew
from mbsim.effects import FuelTank, MassFlowMsg

BACKENDS = ["mujoco", "pinocchio"]

BLOCK = """<mujoco><worldbody><body name="block"><freejoint/>
<inertial pos="0 0 0" mass="100" diaginertia="10 20 30"/></body></worldbody></mujoco>"""


def constant(msg_type, **fields):
    msg = msg_type()
    msg.write(time=0.0, **fields)
    return msg


def simulation(scene, period):
    sim = Simulation(progress=False)
    sim.add_task("dynamics", period)
    sim.add_model_to_task("dynamics", scene)
    return sim


@pytest.mark.parametrize("backend", BACKENDS)
def test_rocket_equation(backend):
    m0, mdot, F = 100.0, 0.5, 200.0
    scene = Scene.from_xml_string(BLOCK, backend=backend,
                                  integrator=DOP853(rtol=1e-12, atol=1e-12))
    block = scene.get_body("block")
    thrust = scene.add_force_actuator("engine", block.get_center_of_mass())
    thrust.force_in_msg.subscribe_to(constant(ForceAtSiteMsg, force_S=[F, 0.0, 0.0]))
    block.derivative_mass_properties_in_msg.subscribe_to(
        constant(MassPropertiesRateMsg, mass_dot=-mdot))
    sim = simulation(scene, 10.0)
    sim.run(100.0)
    t = 100.0
    v = F / mdot * np.log(m0 / (m0 - mdot * t))
    x = F / mdot * (t + (m0 - mdot * t) / mdot * np.log((m0 - mdot * t) / m0))
    assert abs(scene.v[0] / v - 1) < 1e-6
    assert abs(scene.q[0] / x - 1) < 1e-5
    mp = block.mass_properties_out_msg.payload
    assert abs(float(mp.mass) - (m0 - mdot * t)) < 1e-9
    # A mass rate alone scales the inertia with the mass.
    np.testing.assert_allclose(np.diag(mp.I_B), np.array([10, 20, 30]) * (m0 - mdot * t) / m0,
                               rtol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_mass_property_rates_integrate_in_their_own_units(backend):
    scene = Scene.from_xml_string(BLOCK, backend=backend, integrator=RK4())
    block = scene.get_body("block")
    I_dot = np.array([[-0.05, 0.01, 0.0], [0.01, -0.1, 0.0], [0.0, 0.0, -0.15]])  # kg m^2/s
    block.derivative_mass_properties_in_msg.subscribe_to(constant(
        MassPropertiesRateMsg, mass_dot=-0.5, c_B_dot=[1e-3, -2e-3, 0.0], I_B_dot=I_dot))
    simulation(scene, 1.0).run(10.0)
    mp = block.mass_properties_out_msg.payload
    assert float(mp.mass) == pytest.approx(95.0, rel=1e-14)
    np.testing.assert_allclose(mp.c_B, [1e-2, -2e-2, 0.0], rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(mp.I_B, np.diag([10.0, 20, 30]) + 10 * I_dot, rtol=1e-12)


def test_a_mass_rate_input_refuses_absolute_mass_properties():
    block = Scene.from_xml_string(BLOCK).get_body("block")
    field_units = {f.name: f.unit for f in MassPropertiesRateMsg.fields}
    assert field_units == {"mass_dot": "kg/s", "c_B_dot": "m/s", "I_B_dot": "kg m^2/s"}
    with pytest.raises(MessageError, match=r"block\.derivative_mass_properties_in_msg takes a "
                                           r"MassPropertiesRateMsg, cannot subscribe it to"):
        block.derivative_mass_properties_in_msg.subscribe_to(
            constant(MassPropertiesMsg, mass=-1.0))


@pytest.mark.parametrize("backend", BACKENDS)
def test_doubling_mass_and_inertia_halves_angular_acceleration(backend):
    rates = []
    for factor in (1.0, 2.0):
        scene = Scene.from_xml_string(BLOCK, backend=backend, integrator=RK4())
        block = scene.get_body("block")
        torque = scene.add_torque_actuator("wheel", block.get_origin())
        torque.torque_in_msg.subscribe_to(constant(TorqueAtSiteMsg, torque_S=[1.0, -2.0, 3.0]))
        block.mass_properties_in_msg.subscribe_to(constant(
            MassPropertiesMsg, mass=100 * factor, c_B=[0, 0, 0],
            I_B=np.diag([10, 20, 30]) * factor))
        simulation(scene, 1.0).initialize()
        rates.append(scene.derivative(0.0, scene.y.copy())[scene.nv + 3 : scene.nv + 6].copy())
    np.testing.assert_allclose(rates[1], rates[0] / 2, rtol=1e-9)


def euler_angular_acceleration(I, tau, w):
    return np.linalg.solve(I, tau - np.cross(w, I @ w))


@pytest.mark.parametrize("backend", BACKENDS)
def test_set_mass_properties_before_and_after_initialize_obeys_euler(backend):
    scene = Scene.from_xml_string(BLOCK, backend=backend, integrator=RK4())
    block = scene.get_body("block")
    tau, w = np.array([1.0, -2.0, 3.0]), np.array([0.3, -0.2, 0.5])
    torque = scene.add_torque_actuator("wheel", block.get_origin())
    torque.torque_in_msg.subscribe_to(constant(TorqueAtSiteMsg, torque_S=tau))
    block.set_attitude([0.1, -0.2, 0.3])
    block.set_attitude_rate(w)
    I_1 = np.array([[12.0, 1.0, -0.5], [1.0, 18.0, 0.3], [-0.5, 0.3, 25.0]])
    block.set_mass_properties(mass=7.0, c_B=[0.1, -0.2, 0.3], I_B=I_1)
    sim = simulation(scene, 1.0)
    sim.initialize()
    mp = block.mass_properties_out_msg.payload
    assert float(mp.mass) == 7.0 and mp.c_B.tolist() == [0.1, -0.2, 0.3]
    assert mp.I_B.tolist() == I_1.tolist()
    com = scene.com_state_out_msg.payload
    np.testing.assert_allclose(com.r_CN_N, mrp_to_dcm(np.array([0.1, -0.2, 0.3])).T
                               @ [0.1, -0.2, 0.3], rtol=0, atol=1e-15)
    assert float(com.mass) == 7.0
    for I in (I_1, np.diag([5.0, 6.0, 9.0])):
        if I is not I_1:
            block.set_mass_properties(I_B=I)  # after initialize: mass and CoM stay
            assert float(mp.mass) == 7.0 and mp.I_B.tolist() == I.tolist()
        omega_dot = scene.derivative(0.0, scene.y.copy())[scene.nv + 3 : scene.nv + 6]
        expected = euler_angular_acceleration(I, tau, w)
        assert np.max(np.abs(omega_dot - expected)) <= 1e-12 * np.max(np.abs(expected))


def test_set_mass_properties_restarts_integrated_mass_properties_from_the_new_values():
    scene = Scene.from_xml_string(BLOCK, integrator=RK4())
    block = scene.get_body("block")
    block.derivative_mass_properties_in_msg.subscribe_to(
        constant(MassPropertiesRateMsg, mass_dot=-1.0, I_B_dot=-np.diag([0.1, 0.2, 0.3])))
    sim = simulation(scene, 1.0)
    sim.run(1.0)
    block.set_mass_properties(mass=50.0, I_B=np.diag([5.0, 6.0, 7.0]))
    sim.run(2.0)
    mp = block.mass_properties_out_msg.payload
    assert float(mp.mass) == pytest.approx(49.0, rel=1e-14)
    np.testing.assert_allclose(np.diag(mp.I_B), [4.9, 5.8, 6.7], rtol=1e-14)


def test_set_mass_properties_rejects_unphysical_values_and_linked_inputs():
    scene = Scene.from_xml_string(BLOCK)
    block = scene.get_body("block")
    with pytest.raises(ConfigurationError, match=r"body 'block': mass must be positive"):
        block.set_mass_properties(mass=0.0)
    with pytest.raises(ConfigurationError, match=r"body 'block'.*triangle inequality"):
        block.set_mass_properties(I_B=np.diag([1.0, 1.0, 3.0]))
    with pytest.raises(ConfigurationError, match=r"body 'block': inertia is not positive"):
        block.set_mass_properties(I_B=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ConfigurationError, match=r"body 'block': inertia tensor is not symm"):
        block.set_mass_properties(I_B=[[1.0, 0.1, 0], [0, 1.0, 0], [0, 0, 1.0]])
    assert block.mass_properties_out_msg.payload.mass == 100.0  # nothing changed
    block.mass_properties_in_msg.subscribe_to(constant(MassPropertiesMsg, mass=1.0))
    with pytest.raises(ConfigurationError, match=r"block\.mass_properties_in_msg is linked"):
        block.set_mass_properties(mass=50.0)


HINGED = """<mujoco><worldbody><body name="hub"><freejoint/>
<inertial pos="0 0 0" mass="50" diaginertia="4 5 6"/>
<body name="link" pos="0.3 0.2 0.1"><joint name="j" type="{kind}" axis="{axis}"/>
<inertial pos="0.7 0 0" mass="3" diaginertia="0.1 0.2 0.3"/></body></body></worldbody></mujoco>"""


def analytic_mass_matrix(kind, R, q_joint, axis):
    """M for u = [v_BN_N, omega_BN_B, qdot], from T = 1/2 sum(m |v_c|^2 + w.I w) by hand."""
    p, ell0, m_h, m_l = np.array([0.3, 0.2, 0.1]), np.array([0.7, 0, 0]), 50.0, 3.0
    I_h, I_l = np.diag([4.0, 5.0, 6.0]), np.diag([0.1, 0.2, 0.3])
    a = np.asarray(axis, dtype=float)
    if kind == "hinge":
        c, s = np.cos(q_joint), np.sin(q_joint)
        Rj = c * np.eye(3) + s * skew(a) + (1 - c) * np.outer(a, a)
        r = p + Rj @ ell0                       # link CoM in hub axes
        dr = np.cross(a, Rj @ ell0)             # d r / d q
        w_l = a                                 # link angular velocity per qdot (hub axes)
    else:
        Rj = np.eye(3)
        r = p + ell0 + q_joint * a
        dr, w_l = a, np.zeros(3)
    Jv = np.hstack([np.eye(3), -R @ skew(r), (R @ dr)[:, None]])   # link CoM velocity in N
    Jw = np.hstack([np.zeros((3, 3)), np.eye(3), w_l[:, None]])    # link rate in hub axes
    M = m_l * Jv.T @ Jv + Jw.T @ (Rj @ I_l @ Rj.T) @ Jw
    M[:3, :3] += m_h * np.eye(3)
    M[3:6, 3:6] += I_h
    return M


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind, axis", [("hinge", "0.6 0 0.8"), ("slide", "0 1 0")])
def test_analytic_mass_matrix(backend, kind, axis):
    scene = Scene.from_xml_string(HINGED.format(kind=kind, axis=axis), backend=backend)
    sigma, qj = np.array([0.1, -0.2, 0.3]), 0.4
    hub = scene.get_body("hub")
    hub.set_attitude(sigma)
    hub.set_position([1.0, 2.0, 3.0])
    scene.get_body("link").get_scalar_joint("j").set_position(qj)
    sim = simulation(scene, 1.0)
    sim.initialize()
    M = scene.mass_matrix_out_msg.payload.M
    expected = analytic_mass_matrix(kind, mrp_to_dcm(sigma).T, qj, [float(x) for x in axis.split()])
    assert np.max(np.abs(M - expected)) <= 1e-10 * np.max(np.abs(expected))


TWO_HUBS = """<mujoco><worldbody>
<body name="a" pos="1 0 0"><freejoint/>
  <inertial pos="0.1 0.2 -0.1" mass="10" diaginertia="1 2 3"/></body>
<body name="b" pos="-4 2 1"><freejoint/>
  <inertial pos="-0.3 0 0.2" mass="30" diaginertia="3 2 1"/></body>
</worldbody></mujoco>"""


@pytest.mark.parametrize("backend", BACKENDS)
def test_two_free_hubs_mass_matrix_and_system_com(backend):
    scene = Scene.from_xml_string(TWO_HUBS, backend=backend)
    a, b = scene.get_body("a"), scene.get_body("b")
    sigmas = {"a": [0.2, 0.1, -0.3], "b": [-0.1, 0.4, 0.2]}
    a.set_attitude(sigmas["a"])
    b.set_attitude(sigmas["b"])
    a.set_velocity([1.0, 0.0, 0.5])
    b.set_attitude_rate([0.1, 0.2, 0.3])
    coms = [a.get_center_of_mass(), b.get_center_of_mass()]
    sim = simulation(scene, 1.0)
    sim.initialize()
    blocks = []
    for body, c, m, I in ((a, [0.1, 0.2, -0.1], 10.0, np.diag([1.0, 2, 3])),
                          (b, [-0.3, 0, 0.2], 30.0, np.diag([3.0, 2, 1]))):
        R = mrp_to_dcm(np.array(sigmas[body.name])).T
        np.testing.assert_allclose(body.get_origin().state_out_msg.payload.sigma_BN,
                                   sigmas[body.name], atol=1e-15)
        J = np.hstack([np.eye(3), -R @ skew(np.array(c))])
        Mb = m * J.T @ J
        Mb[3:, 3:] += I
        blocks.append(Mb)
    expected = np.zeros((12, 12))
    expected[:6, :6], expected[6:, 6:] = blocks
    M = scene.mass_matrix_out_msg.payload.M
    assert np.max(np.abs(M - expected)) <= 1e-10 * np.max(np.abs(expected))
    r = [f.state_out_msg.payload.r_BN_N for f in coms]
    v = [f.state_out_msg.payload.v_BN_N for f in coms]
    com = scene.com_state_out_msg.payload
    np.testing.assert_allclose(com.r_CN_N, (10 * r[0] + 30 * r[1]) / 40, rtol=0, atol=1e-12)
    np.testing.assert_allclose(com.v_CN_N, (10 * v[0] + 30 * v[1]) / 40, rtol=0, atol=1e-12)
    assert float(com.mass) == 40.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_fuel_tank_drains_at_the_thruster_flow(backend):
    scene = Scene.from_xml_string(BLOCK, backend=backend, integrator=RK4())
    block = scene.get_body("block")
    tank = FuelTank(dry_mass=80.0, propellant_mass=20.0, dry_inertia_B=np.diag([8.0, 16, 24]),
                    propellant_inertia_B=np.diag([2.0, 4, 6]), tank_position_B=[0.0, 0, 0])
    tank.add_consumer(constant(MassFlowMsg, mdot=0.1))
    scene.add_model_to_dynamics_task(tank)
    block.mass_properties_in_msg.subscribe_to(tank.mass_properties_out_msg)
    sim = simulation(scene, 1.0)
    sim.run(50.0)
    assert abs(float(tank.propellant.value) - 15.0) < 1e-9
    mp = block.mass_properties_out_msg.payload
    assert abs(float(mp.mass) - 95.0) < 1e-9
    np.testing.assert_allclose(np.diag(mp.I_B), [8 + 2 * 0.75, 16 + 4 * 0.75, 24 + 6 * 0.75])


class Decay(Model):
    """dx/dt = -x, x(0) = 1: a user model's continuous state, the only state of its scene."""

    def __init__(self):
        super().__init__("decay")
        self.x = self.register_state("x", (), 1.0)

    def update(self, t):
        self.x.derivative[...] = -self.x.value


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_empty_scene_publishes_a_zero_mass_com_at_the_origin_without_warnings(backend):
    scene = Scene.from_xml_string("<mujoco/>", backend=backend, integrator=RK4())
    decay = Decay()
    scene.add_model_to_dynamics_task(decay)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulation(scene, 0.01).run(1.0)
    assert abs(float(decay.x.value) - np.exp(-1.0)) < 1e-9
    com = scene.com_state_out_msg.payload
    assert float(com.mass) == 0.0
    assert com.r_CN_N.tolist() == [0.0, 0.0, 0.0]
    assert com.v_CN_N.tolist() == [0.0, 0.0, 0.0]
    assert scene.com_state_out_msg.time == 1.0
