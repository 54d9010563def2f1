"""Scheduling: tick times, order, legs, references."""

import gc

import numpy as np
import pytest

from mbsim import ConfigurationError, Model, ScalarJointStateMsg, Simulation


class Logger(Model):
    def __init__(self, name, log):
        super().__init__(name)
        self.log = log

    def update(self, t):
        self.log.append((round(t, 9), self.name))


def test_two_rates_run_an_exact_number_of_times_in_order():
    log = []
    sim = Simulation()
    sim.add_task("fast", 0.1, priority=10)
    sim.add_task("slow", 1.0, priority=5)
    sim.add_model_to_task("fast", Logger("f_low", log), priority=1)
    sim.add_model_to_task("fast", Logger("f_high", log), priority=9)
    sim.add_model_to_task("fast", Logger("f_low_2", log), priority=1)  # tie: insertion order
    sim.add_model_to_task("slow", Logger("s", log))
    sim.run(10.0)
    counts = {n: sum(1 for _, m in log if m == n) for n in ("f_high", "f_low", "f_low_2", "s")}
    assert counts == {"f_high": 101, "f_low": 101, "f_low_2": 101, "s": 11}
    at_one = [m for t, m in log if t == 1.0]
    assert at_one == ["f_high", "f_low", "f_low_2", "s"]
    # 0.1 s ticks land on exact multiples (integer nanoseconds, no drift).
    assert sorted({t for t, m in log if m == "f_high"})[-1] == 10.0
    assert sim.time == 10.0


def test_task_priority_orders_tasks():
    log = []
    sim = Simulation()
    sim.add_task("low", 1.0, priority=0)
    sim.add_task("high", 1.0, priority=3)
    sim.add_model_to_task("low", Logger("low", log))
    sim.add_model_to_task("high", Logger("high", log))
    sim.run(0.0)
    assert [m for _, m in log] == ["high", "low"]


def test_legs_equal_one_run_bit_for_bit():
    def build():
        sim = Simulation()
        sim.add_task("a", 0.3)
        sim.add_task("b", 0.7)
        msg = ScalarJointStateMsg()
        rec = msg.recorder()

        class Writer(Model):
            def update(self, t):
                msg.write(state=np.sin(t) * t, time=t)

        sim.add_model_to_task("a", Writer())
        sim.add_model_to_task("b", Writer())
        return sim, rec

    sim1, rec1 = build()
    sim1.run(9.0)
    sim2, rec2 = build()
    for leg in (1.0, 2.2, 5.0, 9.0):
        sim2.run(leg)
    np.testing.assert_array_equal(rec1.times, rec2.times)
    np.testing.assert_array_equal(rec1.state, rec2.state)


def test_dropped_models_stay_alive():
    log = []
    sim = Simulation()
    sim.add_task("t", 1.0)
    sim.add_model_to_task("t", Logger("orphan", log))
    gc.collect()
    sim.run(3.0)
    assert len(log) == 4


@pytest.mark.parametrize("period", [0.0, -1.0, float("nan")])
def test_bad_task_period(period):
    with pytest.raises(ConfigurationError, match="period of task 'x'"):
        Simulation().add_task("x", period)


def test_unknown_task_lists_close_names():
    sim = Simulation()
    sim.add_task("dynamics", 1.0)
    with pytest.raises(KeyError, match="dynamics"):
        sim.add_model_to_task("dynamic", Logger("a", []))


def test_last_tick_of_an_inexact_period_runs_at_until():
    # T/50 rounds to a nanosecond count 0.28 ns above the exact period: fifty
    # of them sum to 14 ns past T. Tick times round k T/50 once, so tick 50 is T.
    T = 5828.516637686
    log = []
    sim = Simulation()
    sim.add_task("orbit", T / 50)
    sim.add_model_to_task("orbit", Logger("sample", log))
    sim.run(T)
    times = [t for t, _ in log]
    assert len(times) == 51
    assert sim.time_ns == round(T * 1e9)
    assert times[-1] == round(T, 9)


def test_a_scene_in_no_task_is_named_at_initialize():
    from mbsim import Scene
    from mbsim.recorder import Recorder

    scene = Scene.from_file("mbsim/vehicles/reaction_wheels.xml")
    sim = Simulation()
    sim.add_task("fsw", 0.1)
    rec = Recorder(scene.get_body("bus").get_center_of_mass().state_out_msg)
    sim.add_model_to_task("fsw", rec)
    with pytest.raises(ConfigurationError, match="no task propagates"):
        sim.initialize()


def test_a_recorder_in_no_task_records_accepted_states_only():
    from mbsim import RK4, Scene
    from mbsim.recorder import Recorder

    scene = Scene.from_file("mbsim/vehicles/reaction_wheels.xml", integrator=RK4())
    msg = scene.get_body("bus").get_center_of_mass().state_out_msg
    every = Recorder(msg)
    trials = Recorder(msg, trial_stages=True)
    sim = Simulation()
    sim.add_task("fsw", 0.5)
    sim.add_model_to_task("fsw", scene)
    sim.run(2.0)
    # One write a tick (the initial one included), times strictly increasing.
    np.testing.assert_array_equal(every.times, [0.0, 0.5, 1.0, 1.5, 2.0])
    # RK4: four stage evaluations a step, at t, t + h/2 (twice) and t + h.
    assert len(trials) == len(every) + 4 * 4


def test_an_actuator_reading_a_message_nobody_writes_is_an_error():
    from mbsim import NotWrittenError, Scene, SingleActuatorMsg

    scene = Scene.from_file("mbsim/vehicles/reaction_wheels.xml")
    wheel = scene.get_body("rw1").get_scalar_joint("rw1Spin")
    orphan = SingleActuatorMsg(name="orphan torque")
    scene.add_joint_single_actuator("rw1Act", wheel).actuator_in_msg.subscribe_to(orphan)
    sim = Simulation()
    sim.add_task("fsw", 0.1)
    sim.add_model_to_task("fsw", scene)
    with pytest.raises(NotWrittenError, match="rw1Act.actuator_in_msg reads 'orphan torque'"):
        sim.run(1.0)
    orphan.write(None, 0.0, input=0.0)  # an explicit initial value: accepted
    sim.run(1.0)


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_dynamics_task_outputs_exist_at_t0(backend):
    """A JointPID in the dynamics task: its command recorded at t = 0 is its law
    at the initial state, -K_p (q0 - q_ref), not a never-written zero."""
    from mbsim import ScalarJointStateMsg, Scene
    from mbsim.fsw import JointPID
    from mbsim.recorder import Recorder

    scene = Scene.from_file("mbsim/vehicles/reaction_wheels.xml", backend=backend)
    wheel = scene.get_body("rw1").get_scalar_joint("rw1Spin")
    ref = ScalarJointStateMsg(name="ref")
    ref.write(None, 0.0, state=0.2)
    zero = ScalarJointStateMsg(name="zero rate")
    zero.write(None, 0.0, state=0.0)
    pid = JointPID(K_p=0.5, K_d=0.1, name="pid")
    pid.desired_in_msg.subscribe_to(ref)
    pid.desired_dot_in_msg.subscribe_to(zero)
    pid.measured_in_msg.subscribe_to(wheel.state_out_msg)
    pid.measured_dot_in_msg.subscribe_to(wheel.state_dot_out_msg)
    scene.add_joint_single_actuator("act", wheel).actuator_in_msg.subscribe_to(pid.output_out_msg)
    scene.add_model_to_dynamics_task(pid)
    sim = Simulation()
    sim.add_task("fsw", 0.1)
    sim.add_model_to_task("fsw", scene, priority=10)
    rec = Recorder(pid.output_out_msg)
    sim.add_model_to_task("fsw", rec)
    sim.run(0.2)
    assert rec.times[0] == 0.0
    assert rec.input[0] == pytest.approx(0.5 * 0.2, rel=1e-15)


def test_a_dynamics_model_reading_flight_software_output_at_t0_is_named():
    from mbsim import NotWrittenError, ScalarJointStateMsg, Scene
    from mbsim.fsw import JointPID

    scene = Scene.from_file("mbsim/vehicles/reaction_wheels.xml")
    wheel = scene.get_body("rw1").get_scalar_joint("rw1Spin")
    later = ScalarJointStateMsg(name="written by flight software")
    pid = JointPID(K_p=0.5, K_d=0.1, name="pid")
    for inp in (pid.desired_in_msg, pid.desired_dot_in_msg):
        inp.subscribe_to(later)
    pid.measured_in_msg.subscribe_to(wheel.state_out_msg)
    pid.measured_dot_in_msg.subscribe_to(wheel.state_dot_out_msg)
    scene.add_model_to_dynamics_task(pid)
    sim = Simulation()
    sim.add_task("fsw", 0.1)
    sim.add_model_to_task("fsw", scene)
    with pytest.raises(NotWrittenError, match="before the t = 0 s tasks"):
        sim.initialize()


def test_a_recorder_in_no_task_skips_trial_stages_of_dynamics_task_models():
    """The same rule for a dynamics-task model's output, whichever path the
    scene's evaluation takes (the PID runs between compiled scene calls)."""
    from mbsim import RK4, ScalarJointStateMsg, Scene
    from mbsim.fsw import JointPID
    from mbsim.recorder import Recorder

    scene = Scene.from_file("mbsim/vehicles/reaction_wheels.xml", integrator=RK4())
    wheel = scene.get_body("rw1").get_scalar_joint("rw1Spin")
    ref = ScalarJointStateMsg(name="ref")
    ref.write(None, 0.0, state=0.2)
    pid = JointPID(K_p=0.5, K_d=0.1, name="pid")
    pid.desired_in_msg.subscribe_to(ref)
    pid.desired_dot_in_msg.subscribe_to(ref)
    pid.measured_in_msg.subscribe_to(wheel.state_out_msg)
    pid.measured_dot_in_msg.subscribe_to(wheel.state_dot_out_msg)
    scene.add_joint_single_actuator("act", wheel).actuator_in_msg.subscribe_to(pid.output_out_msg)
    scene.add_model_to_dynamics_task(pid)
    every = Recorder(pid.output_out_msg)
    sim = Simulation()
    sim.add_task("fsw", 0.5)
    sim.add_model_to_task("fsw", scene)
    sim.run(2.0)
    # The initial evaluation, then one write a tick at the accepted state.
    np.testing.assert_array_equal(every.times, [0.0, 0.5, 1.0, 1.5, 2.0])
