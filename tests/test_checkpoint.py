"""Checkpoints and determinism.

A run split by ``save_state``/``load_state`` equals the uninterrupted run bit
for bit (the paper's reaction-wheel scenario on both backends; an adaptive
integrator with a model-owned continuous state); a checkpoint loaded into a
simulation built differently fails with the first difference; unreadable files
fail clearly. The same script run twice, in one process or in two with
different hash seeds, gives bit-identical recordings.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mbsim import RK4, RKF45, ConfigurationError, Model, Scene, Simulation, plain_data
from mbsim.cli import load_scenario
from mbsim.effects.gravity import NBodyGravity
from mbsim.effects.gravity_models import MU_EARTH, PointMassGravityModel
from mbsim.effects.joint_motor import JointMotor
from mbsim.errors import CheckpointError
from mbsim.fsw import SimpleNav
from mbsim.messages import MassPropertiesRateMsg, SingleActuatorMsg

RW = Path(__file__).resolve().parents[1] / "mbsim" / "vehicles" / "reaction_wheels.xml"
BACKENDS = ["mujoco", "pinocchio"]
SCENARIO = load_scenario("rw_attitude_control")


def recorders_of(setup: dict) -> list:
    rec = setup["recorders"]
    return [rec["guidance"], *rec["torques"], *rec["speeds"]]


def assert_same_run(a: dict, b: dict) -> None:
    """Scene state, integrator statistics and every recorder equal bit for bit."""
    sa, sb = a["scene"], b["scene"]
    assert sa.time_ns == sb.time_ns and a["sim"].time_ns == b["sim"].time_ns
    np.testing.assert_array_equal(sa.y, sb.y)
    assert sa.y.tobytes() == sb.y.tobytes()
    assert sa.integrator.n_evaluations == sb.integrator.n_evaluations
    for ra, rb in zip(recorders_of(a), recorders_of(b), strict=True):
        assert len(ra) == len(rb)
        assert ra._data[: len(ra)].tobytes() == rb._data[: len(rb)].tobytes(), ra.name


@pytest.mark.parametrize("backend", BACKENDS)
def test_reaction_wheel_run_split_by_a_checkpoint_is_bit_identical(backend, tmp_path):
    whole = SCENARIO.build(backend)
    whole["sim"].run(60.0)

    first = SCENARIO.build(backend)
    first["sim"].run(30.0)
    first["sim"].save_state(tmp_path / "rw.ckpt")
    resumed = SCENARIO.build(backend)  # a fresh simulation from the same script
    resumed["sim"].load_state(tmp_path / "rw.ckpt")
    assert resumed["sim"].time == 30.0 and len(recorders_of(resumed)[0]) == 301
    resumed["sim"].run(60.0)

    assert_same_run(whole, resumed)
    tail = recorders_of(resumed)[0]
    assert tail.times[-1] == 60.0 and len(tail) == 601
    # The control loop really acted on the wheels during the run.
    assert np.abs(recorders_of(whole)[1].input).max() > 0.0


def adaptive_setup(backend: str) -> dict:
    """The wheel vehicle in orbit, RKF45, wheel 1 driven through a first-order motor
    (a model-owned continuous state) by a stepping command: the adaptive step
    changes all the time, so the saved step size matters."""
    scene = Scene.from_file(RW, backend=backend, integrator=RKF45(rtol=1e-8, atol=1e-9))
    bus = scene.get_body("bus")
    gravity = NBodyGravity("gravity")
    gravity.add_gravity_source("earth", PointMassGravityModel(mu=MU_EARTH), is_central_body=True)
    gravity.add_gravity_target("bus", bus)
    scene.add_model_to_dynamics_task(gravity)
    joint = scene.get_body("rw1").get_scalar_joint("rw1Spin")
    joint.set_velocity(10.0)
    act = scene.add_joint_single_actuator("rw1Act", joint)

    class Command(Model):
        def __init__(self):
            super().__init__("command")
            self.cmd_out_msg = SingleActuatorMsg("command.cmd_out_msg")

        def reset(self, t):
            self.update(t)

        def update(self, t):
            self.cmd_out_msg.write(time=t, input=0.1 if int(t) % 4 < 2 else -0.1)

    command = Command()
    motor = JointMotor(max_torque=0.2, time_constant=0.3, name="motor")
    motor.torque_cmd_in_msg.subscribe_to(command.cmd_out_msg)
    act.actuator_in_msg.subscribe_to(motor.torque_out_msg)
    scene.add_model_to_dynamics_task(motor)
    bus.set_position([7000e3, 0.0, 0.0])
    bus.set_velocity([0.0, 7.5e3, 0.0])
    bus.set_attitude_rate([0.01, -0.02, 0.03])
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.5, priority=10)
    sim.add_task("fsw", 1.0)
    sim.add_model_to_task("dynamics", scene)
    sim.add_model_to_task("fsw", command)
    torque = motor.torque_out_msg.recorder()  # records every write, trial stages too
    rate = joint.state_dot_out_msg.recorder(max_samples=100)
    sim.add_model_to_task("fsw", rate)  # samples at the task's ticks
    return {"sim": sim, "scene": scene, "motor": motor,
            "recorders": {"guidance": torque, "torques": [rate], "speeds": []}}


@pytest.mark.parametrize("backend", BACKENDS)
def test_adaptive_run_with_model_states_split_by_a_checkpoint_is_bit_identical(backend, tmp_path):
    whole = adaptive_setup(backend)
    whole["sim"].run(12.0)
    first = adaptive_setup(backend)
    first["sim"].run(5.0)
    h_next = first["scene"].integrator.h_next
    first["sim"].save_state(tmp_path / "adaptive.ckpt")
    resumed = adaptive_setup(backend)
    resumed["sim"].load_state(tmp_path / "adaptive.ckpt")
    assert resumed["scene"].integrator.h_next == h_next
    assert resumed["motor"].torque_state.value == first["motor"].torque_state.value
    resumed["sim"].run(12.0)
    assert_same_run(whole, resumed)
    assert whole["scene"].integrator.n_rejected > 0 or whole["scene"].integrator.n_steps > 24


def test_per_write_recorder_on_a_scene_message_is_saved(tmp_path):
    def build():
        setup = adaptive_setup("mujoco")
        joint = setup["scene"].get_body("rw1").get_scalar_joint("rw1Spin")
        return setup, joint.state_dot_out_msg.recorder()

    (whole, rec_whole), (first, _) = build(), build()
    whole["sim"].run(4.0)
    first["sim"].run(2.0)
    first["sim"].save_state(tmp_path / "c.ckpt")
    resumed, rec_resumed = build()
    resumed["sim"].load_state(tmp_path / "c.ckpt")
    resumed["sim"].run(4.0)
    whole = rec_whole._data[: len(rec_whole)].tobytes()
    assert whole == rec_resumed._data[: len(rec_resumed)].tobytes()


@pytest.mark.parametrize("backend", BACKENDS)
def test_integrated_mass_properties_split_by_a_checkpoint_is_bit_identical(backend, tmp_path):
    def build():
        scene = Scene.from_file(RW, backend=backend, integrator=RK4())
        bus = scene.get_body("bus")
        bus.set_position([7e6, 0.0, 0.0])
        bus.set_velocity([0.0, 7.5e3, 0.0])
        bus.set_attitude_rate([0.01, -0.02, 0.03])
        rate = MassPropertiesRateMsg("tank.rate")  # the bus loses 1 kg/s
        rate.write(time=0.0, mass_dot=-1.0, c_B_dot=[0.001, 0.0, 0.0], I_B_dot=-np.eye(3))
        bus.derivative_mass_properties_in_msg.subscribe_to(rate)
        gravity = NBodyGravity("gravity")  # reads the bus's mass_properties_out_msg
        gravity.add_gravity_source("earth", PointMassGravityModel(mu=MU_EARTH),
                                   is_central_body=True)
        gravity.add_gravity_target("bus", bus)
        scene.add_model_to_dynamics_task(gravity)
        sim = Simulation(progress=False)
        sim.add_task("dynamics", 0.5)
        sim.add_model_to_task("dynamics", scene)
        return sim, scene

    (whole, scene_whole), (first, _) = build(), build()
    whole.run(4.0)
    first.run(2.0)
    first.save_state(tmp_path / "m.ckpt")
    resumed, scene_resumed = build()
    resumed.load_state(tmp_path / "m.ckpt")
    resumed.run(4.0)
    assert scene_resumed.y.tobytes() == scene_whole.y.tobytes()


def test_checkpoint_into_a_differently_built_simulation_fails_clearly(tmp_path):
    path = tmp_path / "rw.ckpt"
    setup = SCENARIO.build("mujoco")
    setup["sim"].run(1.0)
    setup["sim"].save_state(path)

    other_backend = SCENARIO.build("pinocchio")
    with pytest.raises(CheckpointError, match=r"different simulation: .*'scene' with backend "
                                              r"'pinocchio'.*'mujoco' in the checkpoint"):
        other_backend["sim"].load_state(path)

    extra_model = SCENARIO.build("mujoco")
    second_nav = SimpleNav(name="second_nav", seed=1)
    second_nav.sc_state_in_msg.subscribe_to(extra_model["scene"].get_body("bus").get_origin()
                                            .state_out_msg)
    extra_model["sim"].add_model_to_task("fsw", second_nav)
    with pytest.raises(CheckpointError, match=r"model #\d+ is SimpleNav 'second_nav' here"):
        extra_model["sim"].load_state(path)

    other_vehicle = Simulation(progress=False)
    other_vehicle.add_task("fsw", 0.1)
    scene = Scene.from_file(RW.parent / "branching_panels.xml", integrator=RK4())
    other_vehicle.add_model_to_task("fsw", scene)
    with pytest.raises(CheckpointError, match="load it into a simulation built by the same script"):
        other_vehicle.load_state(path)

    other_integrator = SCENARIO.build("mujoco")
    other_integrator["scene"].set_integrator(RKF45())
    with pytest.raises(CheckpointError, match=r"integrator 'RKF45'.*'RK4'"):
        other_integrator["sim"].load_state(path)

    other_period = Simulation(progress=False)
    other_period.add_task("fsw", 0.2)
    with pytest.raises(CheckpointError, match=r"task #0 is \('fsw', 200000000, 0\) here"):
        other_period.load_state(path)


def test_unreadable_checkpoints_fail_clearly(tmp_path):
    sim = adaptive_setup("mujoco")["sim"]
    with pytest.raises(FileNotFoundError):
        sim.load_state(tmp_path / "missing.ckpt")
    (tmp_path / "junk.ckpt").write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match=r"cannot read checkpoint .*junk\.ckpt"):
        sim.load_state(tmp_path / "junk.ckpt")
    good = tmp_path / "good.ckpt"
    sim.run(1.0)
    sim.save_state(good)
    (tmp_path / "cut.ckpt").write_bytes(good.read_bytes()[:100])
    with pytest.raises(CheckpointError, match="cannot read checkpoint"):
        sim.load_state(tmp_path / "cut.ckpt")
    (tmp_path / "other.ckpt").write_text('{"weights": [1, 2, 3]}')
    with pytest.raises(CheckpointError, match="is not an mbsim checkpoint"):
        sim.load_state(tmp_path / "other.ckpt")
    state = plain_data.read_json(good)
    state["version"] = 99
    with pytest.raises(CheckpointError, match="format version 99"):
        sim.load_state_dict(state)


class _Explodes:
    """Unpickling this runs code: what a hostile pickle does."""

    def __reduce__(self):
        return (Path.touch, (Path(os.environ["MBSIM_TEST_MARK"]),))


def test_hostile_checkpoints_run_no_code_and_fail_clearly(tmp_path, monkeypatch):
    """A pickle that would run code (the old format), and plain-data files edited to
    smuggle in objects, wrong types, shapes and sizes: each is refused, naming the
    fault, and the simulation is left as it was."""
    mark = tmp_path / "code_ran"
    monkeypatch.setenv("MBSIM_TEST_MARK", str(mark))
    setup = adaptive_setup("mujoco")
    sim = setup["sim"]
    sim.run(1.0)
    good = tmp_path / "good.ckpt"
    sim.save_state(good)
    y = setup["scene"].y.copy()
    (tmp_path / "pickle.ckpt").write_bytes(pickle.dumps(_Explodes()))
    with pytest.raises(CheckpointError, match="cannot read checkpoint"):
        sim.load_state(tmp_path / "pickle.ckpt")
    assert not mark.exists()

    text = good.read_text()
    edits = {
        "unknown tag": ('{"$tuple"', '{"$object"', "unknown tag"),
        "object dtype": ('"dtype":"<f8"', '"dtype":"|O"', "dtype"),
        "lying shape": ('"shape":[', '"shape":[1000000,', "bytes do not make an array"),
        "wrong version": ('"version":3', '"version":"3"', "version '3'"),
    }
    for name, (old, new, message) in edits.items():
        assert old in text, name
        path = tmp_path / f"{name}.ckpt"
        path.write_text(text.replace(old, new, 1))
        with pytest.raises(CheckpointError, match=message):
            sim.load_state(path)
    state = plain_data.read_json(good)
    state["messages"][0] = state["messages"][0][:2]
    with pytest.raises(CheckpointError, match=r"malformed: message .* array of shape"):
        sim.load_state_dict(state)
    state = plain_data.read_json(good)
    state["ticks"] = {"elsewhere": 3}
    with pytest.raises(CheckpointError, match=r"ticks must map each task \(dynamics, fsw\)"):
        sim.load_state_dict(state)
    state = plain_data.read_json(good)
    state["time_ns"] = -5
    with pytest.raises(CheckpointError, match="time_ns must be an integer"):
        sim.load_state_dict(state)
    deep = tmp_path / "deep.ckpt"
    deep.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(CheckpointError, match="cannot read checkpoint"):
        sim.load_state(deep)
    np.testing.assert_array_equal(setup["scene"].y, y)  # nothing was restored


def test_save_needs_an_initialized_simulation_and_writes_atomically(tmp_path):
    setup = adaptive_setup("mujoco")
    with pytest.raises(ConfigurationError, match="initialize"):
        setup["sim"].save_state(tmp_path / "x.ckpt")
    setup["sim"].run(1.0)
    path = tmp_path / "x.ckpt"
    setup["sim"].save_state(path)
    setup["sim"].run(2.0)
    setup["sim"].save_state(path)  # overwrites in place
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.ckpt"]  # no temporary left


def test_state_dict_is_a_snapshot_not_a_view():
    setup = adaptive_setup("mujoco")
    sim = setup["sim"]
    sim.run(1.0)
    state = sim.state_dict()
    y = setup["scene"].y.copy()
    sim.run(2.0)
    sim.load_state_dict(state)
    np.testing.assert_array_equal(setup["scene"].y, y)
    sim.run(3.0)
    sim.load_state_dict(state)  # loading twice from one dict: the dict was not modified
    np.testing.assert_array_equal(setup["scene"].y, y)


# -- determinism -------------------------------------------------------------------

def noisy_scenario(seed: int) -> dict:
    """The tumbling wheel vehicle read by a seeded noisy navigation model."""
    scene = Scene.from_file(RW, integrator=RK4())
    bus = scene.get_body("bus")
    bus.set_attitude_rate([0.01, -0.02, 0.03])
    nav = SimpleNav(attitude_noise=1e-4, rate_noise=1e-5, position_noise=1.0, seed=seed)
    nav.sc_state_in_msg.subscribe_to(bus.get_center_of_mass().state_out_msg)
    sim = Simulation(progress=False)
    sim.add_task("fsw", 0.1)
    sim.add_model_to_task("fsw", scene, priority=10)
    sim.add_model_to_task("fsw", nav)
    rec = nav.att_out_msg.recorder()
    sim.add_model_to_task("fsw", rec, priority=-10)
    return {"sim": sim, "scene": scene, "recorders": {"guidance": rec, "torques": [], "speeds": []}}


def digest(setup: dict) -> str:
    h = hashlib.sha256(setup["scene"].y.tobytes())
    for rec in recorders_of(setup):
        h.update(rec._data[: len(rec)].tobytes())
    return h.hexdigest()


def test_same_script_twice_is_bit_identical():
    runs = []
    for _ in range(2):
        setup = SCENARIO.build("pinocchio")
        setup["sim"].run(10.0)
        runs.append(setup)
    assert_same_run(*runs)


def test_seeded_noise_is_reproducible_and_the_seed_matters():
    a, b, c = noisy_scenario(7), noisy_scenario(7), noisy_scenario(8)
    for setup in (a, b, c):
        setup["sim"].run(5.0)
    assert digest(a) == digest(b)
    assert digest(a) != digest(c)


def test_same_script_in_two_processes_is_bit_identical():
    code = (
        "import hashlib, sys; sys.path.insert(0, sys.argv[1]);"
        "from test_checkpoint import SCENARIO, digest;"
        "s = SCENARIO.build('mujoco'); s['sim'].run(5.0); print(digest(s))"
    )
    out = []
    for hash_seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        res = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent)],
                             capture_output=True, text=True, env=env, timeout=120, check=True)
        out.append(res.stdout.strip().splitlines()[-1])
    setup = SCENARIO.build("mujoco")
    setup["sim"].run(5.0)
    assert out[0] == out[1] == digest(setup)
