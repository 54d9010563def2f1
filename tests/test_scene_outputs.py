"""When the scene's outputs are current, as a dynamics-task model reads them
(the Scene docstring's table): kinematics at every stage, the system outputs at ticks."""

import numpy as np
import pytest

from mbsim import RK4, FrameStateMsg, InMsg, Model, Scene, Simulation, TorqueAtSiteMsg

BACKENDS = ["mujoco", "pinocchio"]

# A body whose CoM is off its origin: under a torque the mass matrix (in mbsim's
# velocity [v_BN_N, omega_BN_B]) changes with the attitude, and the CoM moves.
OFFSET = """<mujoco><worldbody><body name="bus"><freejoint/>
<inertial pos="0.4 -0.2 0.1" mass="20" diaginertia="2 3 4"/></body></worldbody></mujoco>"""


class Probe(Model):
    """Records what a dynamics-task model sees at every evaluation."""

    def __init__(self, scene, origin):
        super().__init__("probe")
        self.scene = scene
        self.origin_in_msg = InMsg(FrameStateMsg, self, "origin_in_msg")
        self.origin_in_msg.subscribe_to(origin.state_out_msg)
        self.seen = []

    def update(self, t):
        sc = self.scene
        com, M = sc.com_state_out_msg, sc.mass_matrix_out_msg
        origin = self.origin_in_msg.read()
        self.seen.append((t, com.time, com.payload.r_CN_N.copy(), M.time, M.payload.M.copy(),
                          origin.r_BN_N.copy(), sc.y[:3].copy()))


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_dynamics_task_model_reads_tick_sampled_system_outputs_and_current_kinematics(backend):
    scene = Scene.from_xml_string(OFFSET, backend=backend, integrator=RK4())
    bus = scene.get_body("bus")
    bus.set_velocity([1.0, -0.5, 0.2])
    bus.set_attitude_rate([0.3, 0.2, -0.4])
    torque = scene.add_torque_actuator("wheel", bus.get_origin())
    command = TorqueAtSiteMsg("command")
    command.write(time=0.0, torque_S=[0.5, -1.0, 2.0])
    torque.torque_in_msg.subscribe_to(command)
    probe = Probe(scene, bus.get_origin())
    scene.add_model_to_dynamics_task(probe)
    period = 0.5
    sim = Simulation(progress=False)
    sim.add_task("dynamics", period)
    sim.add_model_to_task("dynamics", scene)
    ticks = {}  # what the system outputs held at each tick
    for k in range(5):
        sim.run(k * period)
        ticks[k * period] = (scene.com_state_out_msg.payload.r_CN_N.copy(),
                             scene.mass_matrix_out_msg.payload.M.copy())
    stages = 0
    for t, com_time, r_C, M_time, M, r_origin, y_origin in probe.seen:
        # Tick-sampled: the tick that starts the integration interval, at every
        # stage of it (its last stage, at the next tick's time, included).
        assert com_time == M_time and com_time in ticks
        assert 0.0 <= t - com_time <= period
        assert r_C.tolist() == ticks[com_time][0].tolist()
        assert M.tolist() == ticks[M_time][1].tolist()
        # Current at the stage: the frame messages and the scene's state.
        assert r_origin.tolist() == y_origin.tolist()
        stages += t > com_time
    assert stages >= 3 * 4  # the midpoint and end stages of every RK4 step
    # The sampled outputs do change between ticks (the test would see a frozen one).
    assert not np.array_equal(ticks[0.0][1], ticks[2.0][1])
    assert not np.array_equal(ticks[0.0][0], ticks[2.0][0])
