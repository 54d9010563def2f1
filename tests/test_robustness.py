"""Bad input is rejected with a message that names the thing at fault.

Covers vehicle files (missing, empty, malformed, non-finite numbers), names
(bodies, sites, joints, actuators, equalities; duplicates; actuators on missing
targets), message writes (shape, non-finite, non-numeric), unlinked inputs,
objects the user script drops, non-finite derivatives and adaptive steps that
fall below their floor. The peer's (Basilisk's) behaviour in these cases is in
shared/NOTES.md: double frees, segfaults, silent zeros and silent NaN runs.
"""

from __future__ import annotations

import gc
import time
import tracemalloc
import warnings
import weakref
from pathlib import Path

import numpy as np
import pytest

from mbsim import (
    RK4,
    RKF45,
    ConfigurationError,
    FrameStateMsg,
    InMsg,
    IntegrationError,
    MbsimError,
    MessageError,
    Model,
    NonFiniteError,
    ScalarJointStateMsg,
    Scene,
    Simulation,
    SingleActuatorMsg,
    UnknownNameError,
    UnlinkedInputError,
    VehicleFileError,
)
from mbsim.effects.gravity import NBodyGravity
from mbsim.effects.gravity_models import MU_EARTH, PointMassGravityModel
from mbsim.errors import VehicleFileNotFoundError
from mbsim.fsw import MrpFeedback
from mbsim.messages import _ARENA
from mbsim.orbits import OrbitalElements, elements_to_rv
from mbsim.vehicle import load_vehicle

MODELS = Path(__file__).resolve().parents[1] / "mbsim" / "vehicles"
RW = MODELS / "reaction_wheels.xml"
BACKENDS = ["mujoco", "pinocchio"]

HINGE = """<mujoco>
<worldbody>
  <body name="base">
    <joint name="spin" type="hinge" axis="0 0 1"/>
    <geom type="box" size="0.1 0.2 0.3" density="1000"/>
    <site name="tip" pos="0 0 0.3"/>
  </body>
</worldbody>
{actuator}
</mujoco>
"""


# -- vehicle files ---------------------------------------------------------------

def test_missing_file_is_a_vehicle_error_and_a_file_not_found_error(tmp_path):
    path = tmp_path / "nowhere.xml"
    with pytest.raises(VehicleFileNotFoundError, match="nowhere.xml") as info:
        Scene.from_file(path)
    assert isinstance(info.value, FileNotFoundError) and isinstance(info.value, MbsimError)
    with pytest.raises(VehicleFileNotFoundError, match="directory"):
        Scene.from_file(tmp_path)
    with pytest.raises(VehicleFileError, match="path"):
        Scene.from_file(42)


def test_empty_file_and_empty_string(tmp_path):
    path = tmp_path / "empty.xml"
    path.write_text("")
    with pytest.raises(VehicleFileError, match=r"empty\.xml.*empty"):
        Scene.from_file(path)
    for text in ("", "  \n\t"):
        with pytest.raises(VehicleFileError, match=r"<string>: the XML text is empty"):
            Scene.from_xml_string(text)
    with pytest.raises(VehicleFileError, match="str"):
        Scene.from_xml_string(None)


def test_malformed_xml_passes_mujocos_message_with_file_and_line(tmp_path):
    broken = HINGE.format(actuator="").replace("</body>", "", 1)  # <body> never closed
    path = tmp_path / "broken.xml"
    path.write_text(broken)
    with pytest.raises(VehicleFileError,
                       match=r"(?s)broken\.xml: .*MISMATCHED_ELEMENT.*Line number=\d+"):
        Scene.from_file(path)
    with pytest.raises(VehicleFileError, match=r"(?s)<string>: .*Line number=\d+"):
        Scene.from_xml_string(broken)
    bad_attr = HINGE.format(actuator="").replace('axis="0 0 1"', 'axis="0 zero 1"')
    with pytest.raises(VehicleFileError,
                       match=r"(?s)bad format in attribute 'axis'.*'joint', line 4"):
        Scene.from_xml_string(bad_attr)
    with pytest.raises(VehicleFileError, match=r"(?s)unrecognized element.*'bodyy', line 3"):
        Scene.from_xml_string(HINGE.format(actuator="").replace('<body name="base">',
                                                              '<bodyy/><body name="base">'))


def test_non_utf8_and_bytes(tmp_path):
    path = tmp_path / "binary.xml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(VehicleFileError, match="binary.xml"):
        Scene.from_file(path)
    scene = Scene.from_xml_string(HINGE.format(actuator="").encode())
    assert scene.nv == 1


@pytest.mark.parametrize("edit, match", [
    (('pos="0 0 0.3"', 'pos="0 nan 0.3"'), r"site 'tip' has a non-finite pos"),
    (('size="0.1 0.2 0.3"', 'size="0.1 0.2 1e999"'), r"(?s)number is too large.*'geom', line 5"),
    (('axis="0 0 1"', 'axis="0 0 1" damping="inf"'), r"non-finite joint damping"),
])
def test_non_finite_numbers_in_the_file_are_rejected_at_load(edit, match):
    xml = HINGE.format(actuator="").replace(*edit)
    assert xml != HINGE.format(actuator="")
    with pytest.raises(VehicleFileError, match=match):
        load_vehicle(xml, is_string=True)


# -- names -------------------------------------------------------------------------

def test_unknown_names_list_the_close_names():
    scene = Scene.from_file(RW)
    with pytest.raises(UnknownNameError, match=r"unknown body 'buss'; did you mean 'bus'"):
        scene.get_body("buss")
    rw1 = scene.get_body("rw1")
    with pytest.raises(UnknownNameError, match=r"'rw1Spin'"):
        rw1.get_scalar_joint("rw1spin")
    with pytest.raises(UnknownNameError, match=r"'rw2Spin'"):  # a joint of another body
        rw1.get_scalar_joint("rw2Spin")
    with pytest.raises(UnknownNameError, match=r"unknown site of body 'base' 'tp'.*'tip'"):
        Scene.from_xml_string(HINGE.format(actuator="")).get_body("base").get_site("tp")
    scene.add_joint_single_actuator("rw1Act", rw1.get_scalar_joint("rw1Spin"))
    with pytest.raises(UnknownNameError, match=r"unknown actuator 'rw1Ac'; did you mean 'rw1Act'"):
        scene.get_actuator("rw1Ac")
    with pytest.raises(UnknownNameError, match="single actuator"):
        scene.get_single_actuator("rw1Ac")


def test_unknown_equality_name_lists_close_names():
    xml = HINGE.format(actuator='<equality><joint name="lock" joint1="spin"/></equality>')
    vehicle = load_vehicle(xml, is_string=True)
    assert vehicle.index("equality", "lock") == 0
    with pytest.raises(UnknownNameError, match=r"unknown equality 'lok'; did you mean 'lock'"):
        vehicle.index("equality", "lok")
    with pytest.raises(UnknownNameError, match=r"unknown equality .lock.; no equality exists"):
        load_vehicle(HINGE.format(actuator=""), is_string=True).index("equality", "lock")
    weld = HINGE.format(actuator='<equality><weld name="dock" body1="base"/></equality>')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = Scene.from_xml_string(weld)
    with pytest.raises(UnknownNameError, match=r"unknown equality 'dok'; did you mean 'dock'"):
        scene.get_equality("dok")


def test_duplicate_actuator_names():
    xml = HINGE.format(actuator='<actuator><motor name="m" joint="spin"/>'
                                '<motor name="m" site="tip"/></actuator>')
    with pytest.raises(VehicleFileError, match=r"(?s)repeated name 'm' in actuator.*line \d+"):
        Scene.from_xml_string(xml)
    motor = '<actuator><motor name="m" joint="spin"/></actuator>'
    scene = Scene.from_xml_string(HINGE.format(actuator=motor))
    joint = scene.get_body("base").get_scalar_joint("spin")
    with pytest.raises(ConfigurationError, match=r"an actuator named 'm' exists already"):
        scene.add_joint_single_actuator("m", joint)
    scene.add_torque_actuator("t", scene.get_body("base").get_site("tip"))
    with pytest.raises(ConfigurationError, match=r"'t' exists already"):
        scene.add_force_actuator("t", scene.get_body("base").get_origin())


@pytest.mark.parametrize("target, match", [
    ('joint="spinn"', r"(?s)unknown transmission target 'spinn'.*line \d+"),
    ('site="top"', r"(?s)transmission target 'top' not found.*line \d+"),
])
def test_xml_actuator_on_missing_target_passes_mujocos_error(target, match):
    xml = HINGE.format(actuator=f'<actuator><motor name="m" {target}/></actuator>')
    for backend in BACKENDS:
        with pytest.raises(VehicleFileError, match=match):
            Scene.from_xml_string(xml, backend=backend)


def test_api_actuator_on_missing_or_foreign_target_is_a_clear_error():
    scene = Scene.from_file(RW)
    other = Scene.from_file(RW)
    with pytest.raises(UnknownNameError, match="rw1Spin"):
        scene.add_joint_single_actuator("a", scene.get_body("rw1").get_scalar_joint("rw1Spn"))
    with pytest.raises(ConfigurationError, match=r"pass a ScalarJoint of this scene"):
        scene.add_joint_single_actuator("a", "rw1Spin")
    with pytest.raises(ConfigurationError, match=r"pass a ScalarJoint of this scene"):
        scene.add_joint_single_actuator("a", other.get_body("rw1").get_scalar_joint("rw1Spin"))
    with pytest.raises(ConfigurationError, match=r"pass a Frame of this scene"):
        scene.add_force_actuator("f", other.get_body("bus").get_origin())
    with pytest.raises(ConfigurationError, match=r"pass a Frame of this scene"):
        scene.add_torque_actuator("t", None)
    assert scene.actuators == []  # nothing half-added


# -- message writes ------------------------------------------------------------------

@pytest.mark.parametrize("values, match", [
    ({"r_BN_N": [1.0, 2.0]}, r"nav\.state\.r_BN_N: expected shape \(3,\)"),
    ({"omega_BN_B": np.zeros((3, 1))}, r"nav\.state\.omega_BN_B: expected shape"),
    ({"v_BN_N": [0.0, np.nan, 0.0]}, r"nav\.state\.v_BN_N: non-finite"),
    ({"sigma_BN": [np.inf, 0.0, 0.0]}, r"nav\.state\.sigma_BN: non-finite"),
    ({"r_BN_N": "abc"}, r"nav\.state\.r_BN_N: expected numbers"),
    ({"r_BN_N": [1j, 0, 0]}, r"nav\.state\.r_BN_N: expected numbers"),
    ({"r_BN_N": [10**400, 0, 0]}, r"nav\.state\.r_BN_N: expected numbers"),
    ({"position": [0.0, 0.0, 0.0]}, r"nav\.state has no field 'position'.*r_BN_N"),
])
def test_bad_writes_name_message_and_field_and_change_nothing(values, match):
    msg = FrameStateMsg("nav.state")
    msg.write(time=1.0, r_BN_N=[1.0, 2.0, 3.0])
    before = msg.buffer.copy()
    with pytest.raises(MessageError, match=match):
        msg.write(time=2.0, **{"r_BN_N": [9.0, 9.0, 9.0], **values})
    np.testing.assert_array_equal(msg.buffer, before)


@pytest.mark.parametrize("time", [float("nan"), float("inf"), "now", None])
def test_write_time_must_be_finite(time):
    msg = ScalarJointStateMsg("joint.state")
    with pytest.raises(MessageError, match=r"joint\.state: write time"):
        msg.write(time=time, state=1.0)
    assert not msg.is_written()


def test_payload_attribute_assignment_is_checked():
    msg = FrameStateMsg("truth.state")
    with pytest.raises(MessageError, match=r"truth\.state\.r_BN_N: expected shape"):
        msg.payload.r_BN_N = [1.0, 2.0]
    with pytest.raises(MessageError, match=r"truth\.state\.r_BN_N: non-finite"):
        msg.payload.r_BN_N = [1.0, 2.0, np.nan]
    with pytest.raises(MessageError, match=r"FrameStateMsg\.Payload\.v_BN_N: non-finite"):
        FrameStateMsg.Payload(v_BN_N=[np.inf, 0.0, 0.0])
    with pytest.raises(MessageError,
                       match=r"ScalarJointStateMsg\.Payload\.state: expected numbers"):
        ScalarJointStateMsg.Payload(state="x")
    with pytest.raises(AttributeError, match=r"no field 'r'"):
        msg.payload.r = 1.0
    payload = ScalarJointStateMsg.Payload(state=[0.5])  # size-1 arrays fit a scalar field
    assert payload.state == 0.5


# -- wiring ------------------------------------------------------------------------

def _rw_sim(backend="mujoco", integrator=None):
    scene = Scene.from_file(RW, backend=backend, integrator=integrator)
    sim = Simulation(progress=False)
    sim.add_task("dyn", 0.1)
    sim.add_model_to_task("dyn", scene, priority=10)
    return sim, scene


def test_unlinked_required_inputs_fail_at_initialize_naming_model_and_message():
    sim, scene = _rw_sim()
    control = MrpFeedback(K=1.0, P=2.0, I_sc_B=np.eye(3), name="mrp_feedback")
    sim.add_model_to_task("dyn", control)
    with pytest.raises(UnlinkedInputError, match=r"mrp_feedback\.guid_in_msg \(AttGuidMsg\)"):
        sim.initialize()

    class Effect(Model):  # a dynamics-task model with an unlinked input
        def __init__(self):
            super().__init__("effect")
            self.torque_in_msg = InMsg(SingleActuatorMsg, self, "torque_in_msg")

    sim, scene = _rw_sim()
    scene.add_model_to_dynamics_task(Effect())
    with pytest.raises(UnlinkedInputError, match=r"effect\.torque_in_msg \(SingleActuatorMsg\)"):
        sim.initialize()

    sim, scene = _rw_sim()
    scene.add_joint_single_actuator("rw2Act", scene.get_body("rw2").get_scalar_joint("rw2Spin"))
    with pytest.raises(UnlinkedInputError, match=r"rw2Act\.actuator_in_msg"):
        sim.run(1.0)
    assert sim.time == 0.0


# -- objects the script drops --------------------------------------------------------

class ConstantTorque(Model):
    def __init__(self, value, name="constant_torque"):
        super().__init__(name)
        self.value = value
        self.torque_out_msg = SingleActuatorMsg(f"{self.name}.torque_out_msg")

    def reset(self, t):
        self.update(t)

    def update(self, t):
        self.torque_out_msg.write(time=t, input=self.value)


class Counter(Model):
    def __init__(self, log):
        super().__init__("counter")
        self.log = log
        self.rate_in_msg = InMsg(ScalarJointStateMsg, self, "rate_in_msg")

    def update(self, t):
        self.log.append(float(self.rate_in_msg.read().state))


def _build_and_drop(backend):
    """Every model and message is created here and only the simulation is returned."""
    sim, scene = _rw_sim(backend)
    joint = scene.get_body("rw1").get_scalar_joint("rw1Spin")
    act = scene.add_joint_single_actuator("rw1Act", joint)
    torque = ConstantTorque(0.1)
    act.actuator_in_msg.subscribe_to(torque.torque_out_msg)
    scene.add_model_to_dynamics_task(torque)
    log = []
    counter = Counter(log)
    counter.rate_in_msg.subscribe_to(joint.state_dot_out_msg)
    sim.add_model_to_task("dyn", counter)
    return sim, log, [weakref.ref(o) for o in (scene, torque, counter, torque.torque_out_msg)]


@pytest.mark.parametrize("backend", BACKENDS)
def test_models_the_script_drops_stay_alive_while_the_simulation_lives(backend):
    sim, log, refs = _build_and_drop(backend)
    gc.collect()
    assert all(r() is not None for r in refs)
    sim.run(1.0)
    assert len(log) == 11 and log[-1] > log[0]
    del sim
    gc.collect()
    assert all(r() is None for r in refs), "the simulation should not leak its models"


def test_message_dropped_while_an_input_reads_it():
    sim, scene = _rw_sim()
    act = scene.add_joint_single_actuator(
        "rw1Act", scene.get_body("rw1").get_scalar_joint("rw1Spin"))
    msg = SingleActuatorMsg("script.torque")
    msg.write(time=0.0, input=0.05)
    act.actuator_in_msg.subscribe_to(msg)
    ref = weakref.ref(msg)
    del msg
    gc.collect()
    # More messages after the drop: a freed slot would be reused by one of them.
    others = [SingleActuatorMsg(f"other{i}") for i in range(50)]
    for m in others:
        m.write(time=0.0, input=123.0)
    assert ref() is not None and float(act.actuator_in_msg.read().input) == 0.05
    sim.run(1.0)
    assert scene.v[-3] > 0.0


def test_input_whose_owner_the_script_dropped():
    class Reader(Model):
        def __init__(self):
            super().__init__("reader")
            self.state_in_msg = InMsg(FrameStateMsg, self, "state_in_msg")

    reader = Reader()
    inp = reader.state_in_msg
    owner = weakref.ref(reader)
    del reader
    gc.collect()
    assert owner() is not None  # the input keeps its owner, so its label never dangles
    with pytest.raises(UnlinkedInputError, match=r"reader\.state_in_msg"):
        inp.read()
    src = FrameStateMsg("truth")
    src.write(time=0.0, r_BN_N=[1.0, 2.0, 3.0])
    inp.subscribe_to(src)
    np.testing.assert_array_equal(inp.read().r_BN_N, [1.0, 2.0, 3.0])


def test_many_dropped_simulations_reuse_message_memory():
    for _ in range(3):
        _build_and_drop("mujoco")
    gc.collect()
    blocks = len(_ARENA.blocks)
    for _ in range(30):
        _build_and_drop("mujoco")
        gc.collect()
    assert len(_ARENA.blocks) == blocks


# -- non-finite values and integrator failure -----------------------------------------

class NaNTorque(Model):
    """Writes a good torque, then NaN from ``t_bad`` on, in place and via ``stamp``."""

    def __init__(self, t_bad, name="bad_motor"):
        super().__init__(name)
        self.t_bad = t_bad
        self.torque_out_msg = SingleActuatorMsg(f"{self.name}.torque_out_msg")

    def reset(self, t):
        self.update(t)

    def update(self, t):
        self.torque_out_msg.payload.input[...] = np.nan if t >= self.t_bad else 0.01
        self.torque_out_msg.stamp(t)


def _nan_sim(backend, in_dynamics_task):
    sim, scene = _rw_sim(backend)
    act = scene.add_joint_single_actuator(
        "rw1Act", scene.get_body("rw1").get_scalar_joint("rw1Spin"))
    bad = NaNTorque(0.35)
    act.actuator_in_msg.subscribe_to(bad.torque_out_msg)
    if in_dynamics_task:
        scene.add_model_to_dynamics_task(bad)
    else:
        sim.add_model_to_task("dyn", bad)
    return sim, scene


@pytest.mark.parametrize("backend", BACKENDS)
def test_nan_torque_from_an_effect_stops_the_run_naming_model_time_and_state(backend):
    sim, scene = _nan_sim(backend, in_dynamics_task=True)
    with pytest.raises(NonFiniteError) as info:
        sim.run(1.0)
    text = str(info.value)
    # RK4 stages of the step from 0.3 s: the first one at t >= 0.35 s is the midpoint.
    assert "scene: non-finite value at t = 0.35 s" in text
    assert "first produced by model 'bad_motor': bad_motor.torque_out_msg.input" in text
    assert "State: bus.r_x=" in text and "bus.quat_w=" in text
    assert info.value.time == pytest.approx(0.35) and info.value.model == "scene"
    assert sim.time == pytest.approx(0.3)  # the tick at 0.4 s was never reached
    assert np.all(np.isfinite(scene.y))  # the state is the last accepted one


@pytest.mark.parametrize("backend", BACKENDS)
def test_nan_torque_from_flight_software_names_message_and_writer(backend):
    sim, scene = _nan_sim(backend, in_dynamics_task=False)
    with pytest.raises(NonFiniteError) as info:
        sim.run(1.0)
    text = str(info.value)
    assert "at t = 0.4 s, first produced by message 'bad_motor.torque_out_msg'" in text
    assert "read by rw1Act.actuator_in_msg" in text
    assert "written by model 'bad_motor' (task 'dyn')" in text
    assert "forward dynamics" not in text
    assert info.value.message.name == "bad_motor.torque_out_msg"


class BangBang(Model):
    """A torque that flips sign with the wheel rate: a discontinuity no step resolves."""

    def __init__(self, joint):
        super().__init__("bang_bang")
        self.rate_in_msg = InMsg(ScalarJointStateMsg, self, "rate_in_msg")
        self.rate_in_msg.subscribe_to(joint.state_dot_out_msg)
        self.torque_out_msg = SingleActuatorMsg("bang_bang.torque_out_msg")

    def update(self, t):
        rate = float(self.rate_in_msg.read().state)
        self.torque_out_msg.write(time=t, input=-50.0 if rate >= 0.0 else 50.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_adaptive_step_below_its_floor_names_the_worst_component(backend):
    sim, scene = _rw_sim(backend, RKF45(rtol=1e-10, atol=1e-10, min_step=1e-6))
    joint = scene.get_body("rw2").get_scalar_joint("rw2Spin")
    joint.set_velocity(1.0)
    act = scene.add_joint_single_actuator("rw2Act", joint)
    control = BangBang(joint)
    act.actuator_in_msg.subscribe_to(control.torque_out_msg)
    scene.add_model_to_dynamics_task(control)
    with pytest.raises(IntegrationError) as info:
        sim.run(10.0)
    text = str(info.value)
    assert text.startswith("scene: RKF45 cannot meet rtol=1e-10, atol=1e-10")
    assert "state component 'rw2Spin.q_dot'" in text and "min_step = 1e-06 s" in text
    assert scene.integrator.n_evaluations < 10_000  # it gave up, it did not loop


def test_scene_warnings_are_warnings_not_errors():
    """Actuators mbsim cannot apply warn and are skipped; the scene still loads."""
    xml = HINGE.format(actuator='<actuator><position name="p" joint="spin" kp="1"/></actuator>')
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        scene = Scene.from_xml_string(xml)
    assert any("'p' is not a <motor>" in str(w.message) for w in record)
    assert scene.actuators == []


# -- under load: a day in orbit ----------------------------------------------------
# The reaction-wheel vehicle (mbsim/vehicles/reaction_wheels.xml) with NBodyGravity
# (PointMassGravityModel, mu = MU_EARTH) on all four bodies, the bus tumbling and the
# three free wheels spinning at 100, 200 and 300 rpm, no actuators, RK4 at 10 s.
# Checked every simulated hour: the bus quaternion stays unit to 1e-12, the total
# energy (kinetic + gravitational) is conserved, the traced Python memory stays flat
# (tracemalloc, no recorders). The 24-hour run is marked slow (pytest -m slow, about
# 25 s per backend); a 3-hour run of the same harness is in the default suite.

RPM = 2 * np.pi / 60
STEP = 10.0  # s, RK4 step = task period
HOUR = 3600.0


def orbit_setup(backend: str):
    scene = Scene.from_file(RW, backend=backend, integrator=RK4())
    bus = scene.get_body("bus")
    wheels = [scene.get_body(f"rw{i}") for i in (1, 2, 3)]
    gravity = NBodyGravity("gravity")
    gravity.add_gravity_source("earth", PointMassGravityModel(mu=MU_EARTH), is_central_body=True)
    for name, body in zip(("bus", "rw1", "rw2", "rw3"), [bus, *wheels]):
        gravity.add_gravity_target(name, body)
    scene.add_model_to_dynamics_task(gravity)
    oe = OrbitalElements(a=10000e3, e=0.01, i=np.radians(33.3), raan=np.radians(48.2),
                         argp=np.radians(347.8), f=np.radians(85.3))
    r_N, v_N = elements_to_rv(MU_EARTH, oe)
    bus.set_position(r_N)
    bus.set_velocity(v_N)
    bus.set_attitude([0.1, 0.2, -0.3])
    bus.set_attitude_rate([0.001, -0.01, 0.03])
    for i, (wheel, rpm) in enumerate(zip(wheels, (100.0, 200.0, 300.0)), 1):
        wheel.get_scalar_joint(f"rw{i}Spin").set_velocity(rpm * RPM)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", STEP)
    sim.add_model_to_task("dynamics", scene)
    return sim, scene, gravity


def total_energy(scene: Scene, gravity: NBodyGravity) -> float:
    """Kinetic energy 1/2 v^T M v plus sum of -mu m_i / |r_i| (J), at the current state."""
    be = scene.backend
    be.set_state(scene.q, scene.v)
    be.forward_kinematics()
    v = scene.v
    kinetic = 0.5 * v @ be.mass_matrix() @ v
    potential = 0.0
    for r_in, m_in in zip(gravity.target_state_in_msgs, gravity.target_mass_in_msgs):
        potential -= MU_EARTH * float(m_in.read().mass) / np.linalg.norm(r_in.read().r_BN_N)
    return kinetic + potential


def fly(backend: str, hours: int) -> dict:
    sim, scene, gravity = orbit_setup(backend)
    sim.run(0.0)
    e0 = total_energy(scene, gravity)
    quat = slice(3, 7)
    worst_norm, worst_energy, memory = 0.0, 0.0, {}
    tracemalloc.start()
    start = time.perf_counter()
    try:
        for hour in range(1, hours + 1):
            sim.run(hour * HOUR)
            worst_norm = max(worst_norm, abs(np.linalg.norm(scene.q[quat]) - 1.0))
            worst_energy = max(worst_energy, abs(total_energy(scene, gravity) / e0 - 1.0))
            if hour == 1:
                tracemalloc.reset_peak()
                memory["current_1h"] = tracemalloc.get_traced_memory()[0]
            if hour == hours // 2:
                memory["current_mid"] = tracemalloc.get_traced_memory()[0]
        memory["current_end"], memory["peak_after_1h"] = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return {"wall_s": time.perf_counter() - start, "quat_norm_err": worst_norm,
            "energy_rel_err": worst_energy, "evaluations": scene.integrator.n_evaluations,
            "t_end": scene.time, **memory}


def check_orbit(result: dict, hours: int) -> None:
    assert result["t_end"] == hours * HOUR
    assert result["evaluations"] == 4 * hours * HOUR / STEP
    assert result["quat_norm_err"] < 1e-12
    assert result["energy_rel_err"] < 1e-9
    # Flat memory. Numbers measured (mbsim 0.1, numpy 2.4, pin 4.1): MuJoCo +1.7 kB
    # from hour 1 to hour 24, 64 B an hour; Pinocchio +128 kB in hours 1 to 6, then
    # +120 B an hour: allocations below mbsim (numpy/eigenpy) that fill once and
    # then stay; no count of GC-tracked objects grows. A leak of one float per
    # tick would add 0.2 MB a day, so: the second half of the run adds less than
    # 16 kB, the whole run
    # less than 256 kB, and the peak exceeds what is held by per-evaluation
    # temporaries only.
    grown = result["current_end"] - result["current_1h"]
    assert grown < 256_000
    if hours >= 12:
        assert result["current_end"] - result["current_mid"] < 16_000
    assert result["peak_after_1h"] - result["current_end"] < 64_000


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_three_hours_in_orbit(backend):
    check_orbit(fly(backend, 3), 3)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_a_day_in_orbit(backend):
    result = fly(backend, 24)
    print(f"\n{backend}: 24 h in {result['wall_s']:.1f} s wall, {result['evaluations']} "
          f"evaluations, |q|-1 <= {result['quat_norm_err']:.1e}, energy drift "
          f"{result['energy_rel_err']:.1e}, "
          f"memory +{result['current_end'] - result['current_1h']} B "
          f"(peak +{result['peak_after_1h'] - result['current_1h']} B) after hour 1")
    check_orbit(result, 24)
