"""Compiled model updates (mbsim.compiled): a library model's update runs its own
kernel, so the fused program gives its results bit for bit; a sequence runs
models in the Python order. What the kernels compute is pinned by the closed
forms of tests/test_fsw_*.py."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import mbsim.compiled as compiled
from mbsim.compiled.planner import ModelSequence
from mbsim.effects.gravity import NBodyGravity
from mbsim.effects.gravity_models import MU_EARTH, PointMassGravityModel
from mbsim.errors import NotWrittenError, UnlinkedInputError
from mbsim.fsw import AttitudeTrackingError, InertialPointing, MrpFeedback, RwMotorTorque, SimpleNav
from mbsim.fsw.adapters import ScalarJointStatesToRWSpeed
from mbsim.fsw.messages import (
    AttGuidMsg,
    AttRefMsg,
    CmdTorqueBodyMsg,
    NavAttMsg,
    RWArrayConfigMsg,
    RWAvailabilityMsg,
    RWSpeedMsg,
    VehicleConfigMsg,
)
from mbsim.messages import FrameStateMsg, InMsg, Message, ScalarJointStateMsg
from mbsim.model import Model

RNG = np.random.default_rng(7)


def _outputs(model: Model) -> list[np.ndarray]:
    return [m.buffer.copy() for m in model.output_messages()]


def _own_and_fused(model: Model, write_inputs: Callable[[], None]) -> tuple[list, list]:
    """Outputs of the model's own update and of a fused program, from the same inputs."""
    write_inputs()
    model.update(2.5)
    own = _outputs(model)
    for m in model.output_messages():
        m.buffer[1:] = np.nan  # the kernel must write every output value
    assert model.compiled_update() is not None
    seq = ModelSequence([model])
    seq.run(2.5)
    assert seq.programs and seq.calls == seq.programs, "the model did not run fused"
    return own, _outputs(model)


def _assert_same(own: list, fused: list) -> None:
    for a, b in zip(own, fused, strict=True):
        np.testing.assert_array_equal(b, a)


def _msg(cls: type[Message], **values: Any) -> Message:
    msg = cls()
    msg.write(time=2.5, **values)
    return msg


def test_simple_nav_copies_truth():
    nav = SimpleNav(name="nav")
    truth = FrameStateMsg("truth")
    nav.sc_state_in_msg.subscribe_to(truth)
    nav.reset(0.0)
    values = {k: RNG.normal(size=3) for k in ("r_BN_N", "v_BN_N", "omega_BN_B")}
    own, fused = _own_and_fused(
        nav, lambda: truth.write(time=2.5, sigma_BN=[0.1, -0.2, 0.3], **values))
    _assert_same(own, fused)


def test_noisy_simple_nav_stays_in_python_and_says_why():
    nav = SimpleNav(position_noise=1.0, seed=1, name="nav")
    nav.sc_state_in_msg.subscribe_to(FrameStateMsg("truth"))
    [(model, where, reason)] = ModelSequence([nav]).placements()
    assert model is nav and where == "python" and "noise" in reason


def test_inertial_pointing():
    ref = InertialPointing(sigma_RN=[0.2, 0.1, -0.4])
    own, fused = _own_and_fused(ref, lambda: None)
    _assert_same(own, fused)


@pytest.mark.parametrize("rates", [False, True])
@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.05, -0.3, 0.2)])
@pytest.mark.parametrize("sigma_BN", [(0.1, 0.2, -0.3), (0.9, 0.3, 0.2)])
def test_attitude_tracking_error(rates, offset, sigma_BN):
    # sigma_BN near the opposite of sigma_RN exercises add_mrp's quaternion branch.
    err = AttitudeTrackingError(sigma_R0R=offset)
    nav, ref = NavAttMsg("nav"), AttRefMsg("ref")
    err.att_nav_in_msg.subscribe_to(nav)
    err.att_ref_in_msg.subscribe_to(ref)

    def write() -> None:
        nav.write(time=2.5, sigma_BN=sigma_BN, omega_BN_B=RNG.normal(size=3))
        w = RNG.normal(size=3) if rates else np.zeros(3)
        ref.write(time=2.5, sigma_RN=[-0.85, -0.35, -0.2], omega_RN_N=w, domega_RN_N=0.1 * w)

    own, fused = _own_and_fused(err, write)
    _assert_same(own, fused)


def test_wheel_speed_adapter():
    adapter = ScalarJointStatesToRWSpeed(3)
    joints = [ScalarJointStateMsg(f"j{i}") for i in range(3)]
    for inp, msg in zip(adapter.joint_state_in_msgs, joints):
        inp.subscribe_to(msg)
        msg.write(time=0.0, state=0.0)
    adapter.reset(0.0)
    own, fused = _own_and_fused(
        adapter, lambda: [m.write(time=2.5, state=float(RNG.normal())) for m in joints])
    _assert_same(own, fused)


@pytest.mark.parametrize("Ki", [-1.0, 2e-4])
@pytest.mark.parametrize("law", [0, 1])
@pytest.mark.parametrize("inertia_from_msg", [False, True])
@pytest.mark.parametrize("wheels", [0, 3])
def test_mrp_feedback(law, inertia_from_msg, wheels, Ki):
    inertia = np.array([[900.0, 5.0, -3.0], [5.0, 800.0, 2.0], [-3.0, 2.0, 600.0]])
    ctrl = MrpFeedback(K=3.5, P=30.0, Ki=Ki, integral_limit=0.3, control_law_type=law,
                       known_torque_B=[0.01, 0.0, -0.02],
                       I_sc_B=None if inertia_from_msg else inertia)
    guid = AttGuidMsg("guid")
    ctrl.guid_in_msg.subscribe_to(guid)
    if inertia_from_msg:
        ctrl.veh_config_in_msg.subscribe_to(_msg(VehicleConfigMsg, I_sc_B=inertia))
    speeds = None
    if wheels:
        Gs = np.linalg.qr(RNG.normal(size=(3, 3)))[0]
        ctrl.rw_params_in_msg.subscribe_to(_msg(RWArrayConfigMsg.of(3), Gs_B=Gs,
                                                Js=[0.1, 0.12, 0.09], u_max=[0.2] * 3))
        speeds = RWSpeedMsg.of(3)("speeds")
        ctrl.rw_speeds_in_msg.subscribe_to(speeds)
        ctrl.rw_avail_in_msg.subscribe_to(_msg(RWAvailabilityMsg.of(3),
                                               wheel_availability=[0, 1, 0]))
    ctrl.reset(0.0)

    def write() -> None:
        guid.write(time=2.5, sigma_BR=0.1 * RNG.normal(size=3), omega_BR_B=RNG.normal(size=3),
                   omega_RN_B=RNG.normal(size=3), domega_RN_B=RNG.normal(size=3))
        if speeds is not None:
            speeds.write(time=2.5, wheel_speeds=100 * RNG.normal(size=3))

    write()
    ctrl.update(1.0)  # the update at 2.5 s integrates over 1.5 s (the fused one over 0 s)
    own, fused = _own_and_fused(ctrl, write)
    _assert_same(own, fused)
    assert ctrl.state_dict()["t_prior"] == 2.5  # the kernel keeps the update time too
    if Ki > 0:  # the integral wound up to its limit on some axis
        assert np.all(ctrl.int_sigma != 0.0) and np.abs(ctrl.int_sigma).max() == 0.3


def _dynamics_run(monkeypatch: pytest.MonkeyPatch, enabled: bool, model: Model) -> list:
    """The outputs and state of ``model`` in a dynamic object's dynamics task after 2 s."""
    from mbsim import RK4, DynamicObject, Simulation

    monkeypatch.setattr(compiled, "enabled", enabled)
    obj = DynamicObject("obj", integrator=RK4())
    obj.add_model_to_dynamics_task(model)
    sim = Simulation(progress=False)
    sim.add_task("dyn", 0.1)
    sim.add_model_to_task("dyn", obj)
    sim.run(2.0)
    assert bool(obj._dynamics_sequence.programs) == enabled  # fused, or run alone
    return _outputs(model) + [obj.y.copy()]


def test_continuous_integrals_fused_and_alone_are_one_kernel(monkeypatch):
    """MrpFeedback (Ki > 0, conditional integration at the limit) and JointPID
    with their integrals in a dynamics task: fused and alone, bit for bit."""
    from mbsim.fsw import JointPID

    guid = _msg(AttGuidMsg, sigma_BR=[0.3, -0.1, 0.05], omega_BR_B=[0.01, 0.0, -0.02],
                omega_RN_B=[0.0, 0.001, 0.0], domega_RN_B=[0.0, 0.0, 0.0])
    one, zero = _msg(ScalarJointStateMsg, state=1.0), _msg(ScalarJointStateMsg, state=0.0)
    runs = []
    for enabled in (True, False):
        ctrl = MrpFeedback(K=3.5, P=30.0, Ki=0.01, integral_limit=1.5, I_sc_B=np.eye(3),
                           continuous_integral=True)
        ctrl.guid_in_msg.subscribe_to(guid)
        pid = JointPID(K_p=0.5, K_i=1.0, continuous_integral=True)
        for inp, msg in ((pid.desired_in_msg, one), (pid.desired_dot_in_msg, zero),
                         (pid.measured_in_msg, zero), (pid.measured_dot_in_msg, zero)):
            inp.subscribe_to(msg)
        runs.append(_dynamics_run(monkeypatch, enabled, ctrl) + _dynamics_run(
            monkeypatch, enabled, pid))
        assert ctrl.int_sigma[0] == 1.5 and pid.integral == pytest.approx(2.0, rel=1e-14)
    _assert_same(runs[1], runs[0])


def test_joint_pid_discrete_integral_is_compiled():
    from mbsim.fsw import JointPID

    pid = JointPID(K_p=2.0, K_d=0.5, K_i=0.3, max_output=1.0)
    msgs = [ScalarJointStateMsg(f"m{i}") for i in range(4)]
    for inp, msg in zip((pid.desired_in_msg, pid.desired_dot_in_msg, pid.measured_in_msg,
                         pid.measured_dot_in_msg), msgs):
        inp.subscribe_to(msg)
    pid.reset(0.0)

    def write() -> None:
        for msg in msgs:
            msg.write(time=2.5, state=float(RNG.normal(scale=0.1)))

    write()
    pid.update(1.0)
    own, fused = _own_and_fused(pid, write)
    _assert_same(own, fused)
    assert pid.integral != 0.0 and pid.state_dict()["t_prev"] == 2.5


def test_rw_motor_torque_saturates_like_python():
    Gs = np.array([[1.0, 0.0, 0.0, 0.577], [0.0, 1.0, 0.0, 0.577], [0.0, 0.0, 1.0, 0.577]])
    torque = RwMotorTorque(Gs, u_max=[0.2, 0.2, 0.05, 0.2])
    cmd = CmdTorqueBodyMsg("cmd")
    torque.veh_control_in_msg.subscribe_to(cmd)
    own, fused = _own_and_fused(
        torque, lambda: cmd.write(time=2.5, torque_request_B=[0.3, -0.05, 0.1]))
    _assert_same(own, fused)
    assert np.abs(fused[-1][1:]).max() == 0.2  # a wheel is saturated


def test_point_mass_gravity_in_the_dynamics_task():
    """The compiled gravity of Listing 5 gives -mu m r / |r|^3 on every target."""
    from pathlib import Path

    from mbsim import RK4, Scene, Simulation

    model = Path(compiled.__file__).parents[1] / "vehicles" / "reaction_wheels.xml"
    sim = Simulation()
    sim.add_task("t", 1.0)
    scene = Scene.from_file(model, integrator=RK4())
    sim.add_model_to_task("t", scene)
    grav = NBodyGravity("g")
    grav.add_gravity_source("earth", PointMassGravityModel(mu=MU_EARTH), is_central_body=True)
    bodies = [scene.get_body(n) for n in ("bus", "rw1", "rw2")]
    for body in bodies:
        grav.add_gravity_target(body.name, body)
    scene.add_model_to_dynamics_task(grav)
    bodies[0].set_position([7e6, -1e6, 2e6])
    bodies[0].set_velocity([0.0, 7.5e3, 0.0])
    sim.run(2.0)
    assert scene._dynamics_sequence.program_args() is not None  # it ran compiled
    for _, inp, mass, force in zip(bodies, grav.target_state_in_msgs,
                                   grav.target_mass_in_msgs, grav.force_out_msgs):
        r = inp.read().r_BN_N
        expected = -MU_EARTH * mass.read().mass * r / np.linalg.norm(r) ** 3
        np.testing.assert_allclose(force.read().force_N, expected, rtol=1e-15)
        assert force.time == 2.0


class _Doubler(Model):
    """A Python model between compiled ones: y = 2 x."""

    def __init__(self) -> None:
        super().__init__("doubler")
        self.x_in_msg = InMsg(CmdTorqueBodyMsg, self, "x_in_msg")
        self.y_out_msg = CmdTorqueBodyMsg("doubler.y_out_msg")

    def update(self, t: float) -> None:
        self.y_out_msg.write(time=t, torque_request_B=2 * self.x_in_msg.read().torque_request_B)


def test_sequence_keeps_order_around_python_models_and_checks_inputs():
    """compiled -> Python -> compiled: each sees its predecessor's output of the
    same call; an input never written raises the usual NotWrittenError naming it."""
    Gs = np.eye(3)
    first, last = RwMotorTorque(Gs, name="first"), RwMotorTorque(Gs, name="last")
    doubler = _Doubler()
    cmd = CmdTorqueBodyMsg("cmd")
    first.veh_control_in_msg.subscribe_to(cmd)
    doubler.x_in_msg.subscribe_to(cmd)
    last.veh_control_in_msg.subscribe_to(doubler.y_out_msg)
    seq = ModelSequence([first, doubler, last])
    seq.build()
    assert len(seq.programs) == 2 and len(seq.calls) == 3
    with pytest.raises(NotWrittenError, match="first.veh_control_in_msg"):
        seq.run(0.0)
    for t in (1.0, 2.0):
        cmd.write(time=t, torque_request_B=[0.01 * t, 0.02, -0.03])
        seq.run(t)
        np.testing.assert_array_equal(last.rw_motor_torque_out_msg.payload.motor_torque,
                                      2 * first.rw_motor_torque_out_msg.payload.motor_torque)
        assert last.rw_motor_torque_out_msg.time == t


def test_disabled_fuses_nothing(monkeypatch):
    monkeypatch.setattr(compiled, "enabled", False)
    seq = ModelSequence([InertialPointing()])
    seq.build()
    assert not seq.programs


def test_per_write_recorders_run_alone():
    """A recorder on an output keeps its writer alone (its own update notifies
    the recorder); the per-write recorder samples with the OP_RECORD kernel."""
    Gs = np.eye(3)
    torque = RwMotorTorque(Gs, u_max=0.1)
    cmd = CmdTorqueBodyMsg("cmd")
    torque.veh_control_in_msg.subscribe_to(cmd)
    rec = torque.rw_motor_torque_out_msg.recorder(max_samples=20)
    seq = ModelSequence([torque])
    for k in range(40):  # past the recorder's first storage (16 rows), up to max_samples
        cmd.write(time=0.5 * k, torque_request_B=[0.01 * k, -0.02, 0.2])
        seq.run(0.5 * k)
    assert not seq.programs and len(rec) == 20
    np.testing.assert_array_equal(rec.times, 0.5 * np.arange(20))
    # u_s = -L_r (Gs = identity), clipped to +-0.1 N m.
    np.testing.assert_array_equal(rec.motor_torque, np.column_stack(
        [np.maximum(-0.01 * np.arange(20), -0.1), np.full(20, 0.02), np.full(20, -0.1)]))


def test_direct_update_names_an_input_never_written():
    err = AttitudeTrackingError(name="err")
    nav, ref = NavAttMsg("nav"), AttRefMsg("ref")
    err.att_ref_in_msg.subscribe_to(ref)
    with pytest.raises(UnlinkedInputError, match="err.att_nav_in_msg"):
        err.update(0.0)
    err.att_nav_in_msg.subscribe_to(nav)
    ref.write(time=0.0, sigma_RN=[0.1, 0.0, 0.0])
    with pytest.raises(NotWrittenError, match="err.att_nav_in_msg reads 'nav'"):
        err.update(0.0)
    assert np.isnan(err.att_guid_out_msg.time)  # the kernel did not run
    nav.write(time=0.0, sigma_BN=[0.1, 0.0, 0.0])
    err.update(1.0)
    np.testing.assert_array_equal(err.att_guid_out_msg.payload.sigma_BR, 0.0)


def test_update_over_several_arena_blocks_is_staged(monkeypatch):
    """Messages of one update in different arena blocks: the update runs its
    kernel on a staging array, with the results of one block."""
    from mbsim.messages import _ARENA

    def run() -> np.ndarray:
        torque = RwMotorTorque(np.eye(3), u_max=0.15)
        cmd = _msg(CmdTorqueBodyMsg, torque_request_B=[0.3, -0.05, 0.1])
        torque.veh_control_in_msg.subscribe_to(cmd)
        torque.update(1.0)
        blocks = {m._block_id for m in (cmd, *torque.output_messages())}
        return np.concatenate([m.buffer for m in torque.output_messages()]), len(blocks)

    one, n_blocks = run()
    assert n_blocks == 1
    monkeypatch.setattr(_ARENA, "BLOCK_SIZE", 6)  # a few messages per block
    monkeypatch.setattr(_ARENA, "_current", -1)
    monkeypatch.setattr(_ARENA, "_used", 0)
    monkeypatch.setattr(_ARENA, "_free", {})
    staged, n_blocks = run()
    assert n_blocks > 1
    np.testing.assert_array_equal(staged, one)


@pytest.mark.parametrize("derivative", [0, 1, 2])
@pytest.mark.parametrize("kind", ["trapezoid", "triangle", "cubic"])
def test_profile_interpolators(kind, derivative):
    from mbsim.fsw.profiles import CubicProfile, ProfileInterpolator, TrapezoidalProfile

    profile = {"trapezoid": TrapezoidalProfile(0.2, -1.3, 0.1, 0.05, t_start=3.0),
               "triangle": TrapezoidalProfile(0.0, 0.01, 0.5, 0.05, t_start=1.0),
               "cubic": CubicProfile(1.0, 2.0, 20.0, t_start=2.0)}[kind]
    interp = ProfileInterpolator(profile, derivative)
    seq = ModelSequence([interp])
    for t in np.concatenate([[0.0, 1.0, 3.0], np.linspace(0.0, 40.0, 97), [profile.t_end]]):
        seq.run(float(t))
        assert interp.interpolated_out_msg.payload.state == profile._scalar(float(t), derivative)
    assert seq.programs and seq.programs[0]._checked


def test_user_profile_stays_in_python():
    from mbsim.fsw.profiles import ProfileInterpolator, TrapezoidalProfile

    class Shifted(TrapezoidalProfile):
        def _scalar(self, t: float, derivative: int) -> float:
            return super()._scalar(t - 1.0, derivative)

    profile = ProfileInterpolator(Shifted(0.0, 1.0, 0.1, 0.1))
    [(_, where, reason)] = ModelSequence([profile]).placements()
    assert where == "python" and "Shifted" in reason


def test_placements_name_fused_and_python_models():
    """A sequence says which models it fuses ("") and why the others run alone."""
    class UserModel(Model):
        def update(self, t: float) -> None:
            pass

    user = UserModel("user")
    ref = InertialPointing(sigma_RN=[0.2, 0.1, -0.4], name="pointing")
    recorded = InertialPointing(sigma_RN=[0.0, 0.1, 0.0], name="recorded")
    recorded.att_ref_out_msg.recorder()  # per write: its model runs alone to notify it
    placements = {m.name: (w, r) for m, w, r in ModelSequence([ref, user, recorded]).placements()}
    assert placements["pointing"] == ("fused", "")
    assert placements["user"][0] == "python" and "no compiled_update" in placements["user"][1]
    assert placements["recorded"][0] == "alone"
    assert "records every write" in placements["recorded"][1]


def test_joint_pid_in_a_dynamics_task_is_compiled_and_exact():
    """The PID of Listing 3 in a dynamics task: its integral is the scene's state
    (the kernel reads it and writes its rate in place), so a constant error e
    gives integral = e t exactly, and u = K_p e + K_i e t."""
    from pathlib import Path

    from mbsim import RK4, Scene, Simulation
    from mbsim.fsw import JointPID

    model = Path(compiled.__file__).parents[1] / "vehicles" / "reaction_wheels.xml"
    sim = Simulation()
    sim.add_task("t", 0.5)
    scene = Scene.from_file(model, integrator=RK4())
    sim.add_model_to_task("t", scene)
    joint = scene.get_body("rw1").get_scalar_joint("rw1Spin")
    target, zero = ScalarJointStateMsg("target"), ScalarJointStateMsg("zero")
    target.write(time=0.0, state=1e-3)
    zero.write(time=0.0, state=0.0)
    pid = JointPID(K_p=0.0, K_d=0.0, K_i=2.0, max_output=1.0)
    pid.desired_in_msg.subscribe_to(target)
    pid.desired_dot_in_msg.subscribe_to(zero)
    pid.measured_in_msg.subscribe_to(zero)  # a constant error of 1e-3 rad
    pid.measured_dot_in_msg.subscribe_to(zero)
    scene.add_model_to_dynamics_task(pid)
    act = scene.add_joint_single_actuator("act", joint)
    act.actuator_in_msg.subscribe_to(pid.output_out_msg)
    sim.run(10.0)
    assert scene._dynamics_sequence.program_args() is not None  # compiled
    assert pid.integral == pytest.approx(1e-3 * 10.0, rel=1e-13)
    assert pid.output_out_msg.payload.input == pytest.approx(2.0 * 1e-2, rel=1e-13)


def test_every_file_with_kernels_is_guarded_by_the_cache_hash():
    """A cached kernel has the kernels it calls compiled into it: a file of kernels
    missing from KERNEL_FILES would keep running another file's old code after an edit."""
    import re
    from pathlib import Path

    from mbsim.compiled import jit as jit_module

    package = Path(jit_module.__file__).resolve().parents[1]
    with_kernels = {p for p in package.rglob("*.py")
                    if re.search(r"^@jit(_inline)?\b", p.read_text(), re.MULTILINE)}
    assert with_kernels <= set(jit_module.KERNEL_FILES), sorted(
        str(p.relative_to(package)) for p in with_kernels - set(jit_module.KERNEL_FILES))
