"""Torque rods and momentum management; the momentum-dumping scenario on both backends."""

import numpy as np
import pytest

from mbsim import Scene, Simulation
from mbsim.attitude import mrp_to_dcm
from mbsim.effects.magnetic_field import MagneticFieldMsg
from mbsim.effects.magnetorquer import MagnetorquerRods
from mbsim.errors import ConfigurationError
from mbsim.fsw.messages import MtbCmdMsg, RWSpeedMsg
from mbsim.fsw.momentum_management import MtbMomentumManagement
from mbsim.scenarios import momentum_dumping
from mbsim.sensors.magnetometer import TamSensorMsg

B_N = np.array([1.2e-5, -2.5e-5, 3.1e-5])  # T
SIGMA_BN = np.array([0.2, 0.1, -0.3])
AXES_B = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]])  # columns, not unit


def test_rod_torque_is_the_saturated_dipole_across_the_field():
    scene = Scene.from_xml_string("""<mujoco><worldbody><body name="bus"><freejoint/>
<inertial pos="0 0 0" mass="100" diaginertia="10 10 10"/></body></worldbody></mujoco>""")
    bus = scene.get_body("bus")
    bus.set_attitude(SIGMA_BN)
    rods = MagnetorquerRods(bus, AXES_B, m_max=[50.0, 50.0, 20.0])
    cmd = MtbCmdMsg.of(3)("cmd")
    cmd.write(time=0.0, dipoles=[30.0, -80.0, 25.0])  # the last two saturate
    field = MagneticFieldMsg("field")
    field.write(time=0.0, B_N=B_N)
    rods.dipole_cmd_in_msg.subscribe_to(cmd)
    rods.field_in_msg.subscribe_to(field)
    scene.add_model_to_dynamics_task(rods)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 1.0)
    sim.add_model_to_task("dynamics", scene)
    sim.initialize()
    rods.update(0.0)
    axes = AXES_B / np.linalg.norm(AXES_B, axis=0)
    m_B = axes @ np.array([30.0, -50.0, 20.0])
    np.testing.assert_allclose(rods.torque_out_msg.payload.torque_S,
                               np.cross(m_B, mrp_to_dcm(SIGMA_BN) @ B_N), rtol=1e-13)


def test_unloading_dipole_gives_the_desired_torque_across_the_field():
    K, Js = 2e-3, 0.08
    Gs = np.eye(3)
    law = MtbMomentumManagement(K, Gs, Js, AXES_B, m_max=1e4)
    speeds = RWSpeedMsg.of(3)("speeds")
    speeds.write(time=0.0, wheel_speeds=[100.0, -50.0, 70.0])
    tam = TamSensorMsg("tam")
    B_B = mrp_to_dcm(SIGMA_BN) @ B_N
    tam.write(time=0.0, B_B=B_B)
    law.rw_speeds_in_msg.subscribe_to(speeds)
    law.tam_in_msg.subscribe_to(tam)
    law.update(0.0)
    m_B = (AXES_B / np.linalg.norm(AXES_B, axis=0)) @ law.dipole_cmd_out_msg.payload.dipoles
    tau_d = -K * Js * np.array([100.0, -50.0, 70.0])
    b = B_B / np.linalg.norm(B_B)
    np.testing.assert_allclose(np.cross(m_B, B_B), tau_d - b * (b @ tau_d), rtol=1e-12)
    # A rod limit scales the three commands together (the dipole's direction kept).
    small = MtbMomentumManagement(K, Gs, Js, AXES_B, m_max=1.0)
    small.rw_speeds_in_msg.subscribe_to(speeds)
    small.tam_in_msg.subscribe_to(tam)
    small.update(0.0)
    u, u_small = law.dipole_cmd_out_msg.payload.dipoles, small.dipole_cmd_out_msg.payload.dipoles
    assert np.abs(u_small).max() == pytest.approx(1.0)
    np.testing.assert_allclose(u_small, u / np.abs(u).max(), rtol=1e-12)


def test_bad_parameters_are_named():
    with pytest.raises(ConfigurationError, match="axes_B"):
        MtbMomentumManagement(1e-3, np.eye(3), 0.1, np.eye(3)[:, :2], 10.0)
    with pytest.raises(ConfigurationError, match="K"):
        MtbMomentumManagement(0.0, np.eye(3), 0.1, np.eye(3), 10.0)
    scene = Scene.from_xml_string("""<mujoco><worldbody><body name="bus"><freejoint/>
<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>""")
    with pytest.raises(ConfigurationError, match="m_max"):
        MagnetorquerRods(scene.get_body("bus"), np.eye(3), m_max=0.0)


def test_rods_unload_the_wheels_while_the_attitude_is_held():
    # 20 min of the scenario. Without rods (a 1e-9 A m^2 limit) the wheel momentum
    # stays (the point-mass gravity of the scenario exerts no torque on the bus
    # to speak of); with them it falls by a third while |sigma_BR| stays below 2e-3
    # (the rods' torque, a few mN m, against the attitude loop).
    results = {}
    for backend in ("mujoco", "pinocchio"):
        results[backend] = momentum_dumping.run(backend, 1200.0)
    off = momentum_dumping.run("mujoco", 1200.0, m_max=1e-9)
    m = results["mujoco"]
    h0 = m["initial_wheel_momentum_N_m_s"]
    assert off["final_wheel_momentum_N_m_s"] == pytest.approx(h0, rel=1e-3)
    assert m["final_wheel_momentum_N_m_s"] < 0.7 * h0
    assert m["max_sigma_BR_norm"] < 2e-3
    # The backends agree on the whole history.
    np.testing.assert_allclose(results["pinocchio"]["series"]["h_B"], m["series"]["h_B"],
                               rtol=1e-6, atol=1e-9)
