"""The compiled tick loop and the compiled scene evaluation give the Python
loop's results bit for bit, and fail the way it fails."""

from __future__ import annotations

import numpy as np
import pytest

import mbsim.compiled as compiled
from mbsim import MassPropertiesMsg
from mbsim.compiled.planner import CompiledUpdate, set_copy_update
from mbsim.errors import ConfigurationError, NonFiniteError
from mbsim.fsw.profiles import CubicProfile, ProfileInterpolator
from mbsim.messages import InMsg, ScalarJointStateMsg
from mbsim.model import Model
from mbsim.scenarios import rw_attitude_control as rw


def _run(monkeypatch: pytest.MonkeyPatch, enabled: bool, legs: tuple[float, ...],
         backend: str = "mujoco") -> tuple[dict, int]:
    monkeypatch.setattr(compiled, "enabled", enabled)
    setup = rw.build(backend)
    scene, calls = setup["scene"], [0]
    run_ticks = scene.run_ticks

    def counted(*args):  # noqa: ANN002
        calls[0] += 1
        return run_ticks(*args)

    monkeypatch.setattr(scene, "run_ticks", counted)
    for until in legs:
        setup["sim"].run(until)
    rec = setup["recorders"]
    series = {"t": rec["guidance"].times, "sigma_BR": rec["guidance"].sigma_BR,
              "u": np.column_stack([r.input for r in rec["torques"]]),
              "Omega": np.column_stack([r.state for r in rec["speeds"]]),
              "y": scene.y.copy(), "evaluations": scene.integrator.n_evaluations}
    return series, calls[0]


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_compiled_loop_is_the_python_loop_bit_for_bit(monkeypatch, backend):
    # (Pinocchio's loop runs in Python around pin's calls, its arithmetic compiled.)
    compiled_run, calls = _run(monkeypatch, True, (20.0,), backend)
    python_run, _ = _run(monkeypatch, False, (20.0,), backend)
    assert calls >= 1  # the compiled loop ran
    for key, value in python_run.items():
        np.testing.assert_array_equal(compiled_run[key], value, err_msg=key)
    assert len(compiled_run["t"]) == 201 and compiled_run["t"][-1] == 20.0
    assert compiled_run["evaluations"] == 4 * 200


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_compiled_legs_equal_one_run(monkeypatch, backend):
    legs, _ = _run(monkeypatch, True, (7.3, 12.0, 20.0), backend)
    one, _ = _run(monkeypatch, True, (20.0,), backend)
    for key, value in one.items():
        np.testing.assert_array_equal(legs[key], value, err_msg=key)


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_non_finite_in_the_compiled_loop_is_named_as_in_python(monkeypatch, backend):
    messages = {}
    for enabled in (True, False):
        monkeypatch.setattr(compiled, "enabled", enabled)
        setup = rw.build(backend)
        sim = setup["sim"]
        sim.run(10.0)
        # Corrupt a script-written message behind its checks: the controller's
        # torque becomes NaN, and with it the wheel actuators.
        control = next(m for m in sim.models if m.name == "mrp_feedback")
        control.veh_config_in_msg.source.payload.I_sc_B[0, 0] = np.nan
        with pytest.raises(NonFiniteError) as info:
            sim.run(20.0)
        messages[enabled] = str(info.value)
        assert sim.time == pytest.approx(10.1)
    assert messages[True] == messages[False]
    assert "rw_motor_torque" in messages[True] and "t = 10.1" in messages[True]


def test_recorder_max_samples_in_the_compiled_loop(monkeypatch):
    monkeypatch.setattr(compiled, "enabled", True)
    setup = rw.build("mujoco")
    sim, scene = setup["sim"], setup["scene"]
    err = next(m for m in sim.models if m.name == "att_tracking_error")
    capped = err.att_guid_out_msg.recorder(max_samples=50)
    sim.add_model_to_task("fsw", capped, priority=-200)
    sim.run(20.0)
    assert len(capped) == 50
    np.testing.assert_array_equal(capped.times, np.arange(50) / 10)
    np.testing.assert_array_equal(capped.sigma_BR, setup["recorders"]["guidance"].sigma_BR[:50])
    assert scene.integrator.n_evaluations == 800


@pytest.mark.parametrize("scenario", ["arm_thrusters", "branching_panels"])
def test_compiled_evaluations_are_the_python_ones(monkeypatch, scenario):
    """Adaptive integration with no dynamics-task models (arms: one compiled call
    per evaluation) and with Python models, locks and stops (panels: compiled
    calls around the Python models, the constraint solve compiled): bit for bit."""
    import importlib

    module = importlib.import_module(f"mbsim.scenarios.{scenario}")
    kwargs = {"duration": 60.0} if scenario == "arm_thrusters" else {"leg_duration": 600.0}
    results = {}
    for enabled in (True, False):
        monkeypatch.setattr(compiled, "enabled", enabled)
        results[enabled] = module.run("mujoco", **kwargs)
    a, b = results[True], results[False]
    assert a["derivative_evaluations"] == b["derivative_evaluations"]
    for key, value in b["series"].items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(a["series"][key], value, err_msg=key)


class _Wobble:
    """A user's Python model in the dynamics task: u = -k q - c qdot + a sin(t)."""

    def __init__(self, name: str) -> None:
        from mbsim.messages import InMsg, ScalarJointStateMsg, SingleActuatorMsg
        from mbsim.model import Model

        class Wobble(Model):
            def __init__(self) -> None:
                super().__init__(name)
                self.q_in_msg = InMsg(ScalarJointStateMsg, self, "q_in_msg")
                self.qd_in_msg = InMsg(ScalarJointStateMsg, self, "qd_in_msg")
                self.u_out_msg = SingleActuatorMsg(f"{name}.u_out_msg")

            def update(self, t: float) -> None:
                q, qd = float(self.q_in_msg.read().state), float(self.qd_in_msg.read().state)
                self.u_out_msg.payload.input[()] = -2.0 * q - 0.5 * qd + np.sin(t)
                self.u_out_msg.stamp(t)

        self.model = Wobble()


def _random_vehicle_run(xml: str, backend: str, integrator: str, lock: bool, user_model: bool,
                        substeps: bool = True) -> np.ndarray:
    from mbsim import RK4, RKF45, Scene, Simulation
    from mbsim.effects.gravity import NBodyGravity
    from mbsim.effects.gravity_models import PointMassGravityModel
    from mbsim.fsw import JointPID
    from mbsim.fsw.profiles import generate_profiles
    from mbsim.messages import ForceAtSiteMsg, ScalarJointStateMsg, SingleActuatorMsg

    sim = Simulation()
    sim.add_task("fsw", 0.25)
    integ = (RK4(max_step=0.05 if substeps else None) if integrator == "RK4"
             else RKF45(rtol=1e-8, atol=1e-9))
    scene = Scene.from_file(xml, backend=backend, integrator=integ)
    sim.add_model_to_task("fsw", scene, priority=10)
    v = scene.vehicle
    gravity = NBodyGravity("g")
    gravity.add_gravity_source("earth", PointMassGravityModel(mu=3.986e14), is_central_body=True)
    for name in v.bodies.names[1:]:
        gravity.add_gravity_target(name, scene.get_body(name))
    scene.add_model_to_dynamics_task(gravity)
    scalar = [k for k, t in enumerate(v.joints.type) if t in ("hinge", "slide")]
    for i, k in enumerate(scalar):
        body = scene.get_body(v.bodies.names[v.joints.body[k]])
        joint = body.get_scalar_joint(v.joints.names[k])
        act = scene.add_joint_single_actuator(f"act{k}", joint)
        if lock and i == 0:
            held, idle = ScalarJointStateMsg(f"held{k}"), SingleActuatorMsg(f"idle{k}")
            held.write(time=0.0, state=0.05)
            idle.write(time=0.0, input=0.0)
            joint.constrained_state_in_msg.subscribe_to(held)
            act.actuator_in_msg.subscribe_to(idle)
        elif user_model and i % 2:
            wobble = _Wobble(f"wobble{k}").model
            wobble.q_in_msg.subscribe_to(joint.state_out_msg)
            wobble.qd_in_msg.subscribe_to(joint.state_dot_out_msg)
            scene.add_model_to_dynamics_task(wobble, priority=5)
            act.actuator_in_msg.subscribe_to(wobble.u_out_msg)
        else:
            pos, vel = generate_profiles(0.0, 0.2, 0.1, 0.05, name=f"p{k}")
            pid = JointPID(K_p=5.0, K_d=1.0, K_i=0.5, max_output=3.0, name=f"pid{k}")
            pid.desired_in_msg.subscribe_to(pos.interpolated_out_msg)
            pid.desired_dot_in_msg.subscribe_to(vel.interpolated_out_msg)
            pid.measured_in_msg.subscribe_to(joint.state_out_msg)
            pid.measured_dot_in_msg.subscribe_to(joint.state_dot_out_msg)
            for priority, model in ((50, pos), (49, vel), (25, pid)):
                scene.add_model_to_dynamics_task(model, priority=priority)
            act.actuator_in_msg.subscribe_to(pid.output_out_msg)
    for s, name in enumerate(v.sites.names):
        thrust = ForceAtSiteMsg(f"thrust{s}")
        thrust.write(time=0.0, force_S=[0.0, 0.0, 0.3 * (s + 1)])
        frame = scene.get_body(v.bodies.names[v.sites.body[s]]).get_site(name)
        scene.add_force_actuator(f"f{s}", frame).force_in_msg.subscribe_to(thrust)
    for name in v.bodies.names[1:]:
        body = scene.get_body(name)
        if v.bodies.parent[body.id] == 0 and any(v.joints.type[k] == "free"
                                                 for k in v.bodies.joints[body.id]):
            body.set_position([7.0e6, 0.0, 0.0])
            body.set_velocity([0.0, 7.5e3, 0.0])
            body.set_attitude_rate([0.01, -0.02, 0.03])
    sim.run(1.5)
    return np.concatenate([scene.y, [scene.integrator.n_evaluations]])


@pytest.mark.filterwarnings("ignore:.*is not applied")
@pytest.mark.parametrize("seed", range(6))
def test_random_vehicles_compiled_equals_python(monkeypatch, tmp_path, seed):
    """Random trees (hinge, slide, ball, free joints; several roots; sites with
    thrust, stops from the file's ranges, a lock, profiles and PIDs, a user's
    Python model, gravity on every body), fixed-step and adaptive: the compiled
    paths give the Python paths' states bit for bit, on both backends."""
    from trees import random_tree_xml

    xml = tmp_path / "tree.xml"
    xml.write_text(random_tree_xml(5 + seed, seed=100 + seed, n_roots=1 + seed % 2))
    integrator = ("RK4", "RKF45")[seed % 2]
    lock, user_model = seed % 3 == 0, seed % 3 != 1
    substeps = seed % 4 == 0  # else one RK4 step per tick (compiled, then projected)
    for backend in ("mujoco", "pinocchio"):
        states = {}
        for enabled in (True, False):
            monkeypatch.setattr(compiled, "enabled", enabled)
            states[enabled] = _random_vehicle_run(str(xml), backend, integrator, lock,
                                                  user_model, substeps)
        np.testing.assert_array_equal(states[True], states[False], err_msg=backend)


@pytest.mark.fused
@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_compiled_loop_with_tasks_of_different_periods(monkeypatch, backend):
    """Two tasks whose ticks interleave irregularly (0.1 s and 0.25 s; the scene
    propagates to every tick of either): the compiled loop keeps the Python
    loop's order and intervals."""
    runs = {}
    for enabled in (True, False):
        monkeypatch.setattr(compiled, "enabled", enabled)
        setup = rw.build(backend)
        sim, scene = setup["sim"], setup["scene"]
        sim.add_task("slow", 0.25, priority=5)
        err = next(m for m in sim.models if m.name == "att_tracking_error")
        slow = err.att_guid_out_msg.recorder()
        sim.add_model_to_task("slow", slow)
        ran = []
        run_ticks = scene.run_ticks

        def counted_run_ticks(*a, ran=ran, run_ticks=run_ticks):
            ran.append(run_ticks(*a))
            return ran[-1]

        monkeypatch.setattr(scene, "run_ticks", counted_run_ticks)
        sim.run(10.0)
        assert any(ran) == enabled  # the compiled loop ran, or (disabled) was refused
        runs[enabled] = (slow.times, slow.sigma_BR, scene.y.copy(), scene.integrator.n_steps)
    for a, b in zip(runs[True], runs[False]):
        np.testing.assert_array_equal(a, b)
    assert runs[True][3] == 120  # 100 ticks at 0.1 s, 40 at 0.25 s, 20 of them shared
    np.testing.assert_allclose(runs[True][0], np.arange(41) * 0.25, rtol=0, atol=1e-12)


@pytest.mark.fused
@pytest.mark.parametrize("backend, ticks, publish", [("mujoco", True, True),
                                                     ("pinocchio", True, True)])
def test_compiled_scene_capabilities_are_declared_and_used(monkeypatch, backend, ticks,
                                                           publish):
    # The scene picks its compiled paths by the flags, never by probing for methods.
    setup = rw.build(backend)
    setup["sim"].run(1.0)
    compiled_scene, _ = setup["scene"]._plan.compiled_program()
    flags = type(compiled_scene)
    assert (flags.propagates_rk, flags.runs_ticks, flags.publishes) == (True, ticks, publish)
    for flag, method in (("propagates_rk", "propagate_rk"), ("runs_ticks", "run_ticks"),
                         ("publishes", "publish")):
        assert getattr(flags, flag) == callable(getattr(compiled_scene, method, None))
    calls = []
    monkeypatch.setattr(flags, "run_ticks", lambda *a: calls.append(a), raising=False)
    monkeypatch.setattr(flags, "runs_ticks", False)
    setup["sim"].run(2.0)  # the Python loop, the same results
    assert not calls


class _MassSchedule(Model):
    """A body's mass properties whose mass is a profile's value (a compiled copy)."""

    def __init__(self, mass: float, c_B: np.ndarray, I_B: np.ndarray) -> None:
        super().__init__("mass_schedule")
        self.mass_in_msg = InMsg(ScalarJointStateMsg, self, "mass_in_msg")
        self.mass_properties_out_msg = MassPropertiesMsg("mass_schedule.mass_properties_out_msg")
        self.mass_properties_out_msg.write(time=0.0, mass=mass, c_B=c_B, I_B=I_B)

    def update(self, t: float) -> None:
        out = self.mass_properties_out_msg
        out.payload.mass[...] = self.mass_in_msg.read().state
        out.stamp(t)

    def compiled_update(self) -> CompiledUpdate:
        out = self.mass_properties_out_msg
        return set_copy_update(self, copies=[(self.mass_in_msg, "state", out, "mass")],
                               stamps=[out])


def _bus_mass_by_message(monkeypatch: pytest.MonkeyPatch, enabled: bool, change: str | None
                         ) -> tuple[dict, list, str | None]:
    """The RW scenario for 20 s with the bus's mass properties written by a message:
    constant, or 10% more mass (a profile from 5 s to 7 s) written by a model in
    the flight-software task or in the scene's dynamics task, then a moved CoM
    written by the script at 12 s."""
    monkeypatch.setattr(compiled, "enabled", enabled)
    setup = rw.build("mujoco")
    sim, scene = setup["sim"], setup["scene"]
    bus = scene.get_body("bus")
    m, c, inertia = scene.backend.body_mass_properties(bus.id)
    schedule = _MassSchedule(m, c, inertia)
    msg = schedule.mass_properties_out_msg
    bus.mass_properties_in_msg.subscribe_to(msg)
    com = bus.get_center_of_mass().state_out_msg.recorder()
    sim.add_model_to_task("fsw", com, priority=-100)
    if change:
        profile = ProfileInterpolator(CubicProfile(m, 1.1 * m, 2.0, t_start=5.0), name="mass")
        schedule.mass_in_msg.subscribe_to(profile.interpolated_out_msg)
        for model in (profile, schedule):
            if change == "fsw":
                sim.add_model_to_task("fsw", model, priority=200)
            else:
                scene.add_model_to_dynamics_task(model)
    ran = []
    run_ticks = scene.run_ticks
    monkeypatch.setattr(scene, "run_ticks", lambda *a: ran.append(run_ticks(*a)) or ran[-1])
    sim.run(12.0 if change else 20.0)
    if change:
        msg.write(time=12.0, mass=float(bus.mass_properties_out_msg.payload.mass),
                  c_B=c + [0.01, -0.02, 0.03], I_B=inertia)
        sim.run(20.0)
    rec = setup["recorders"]
    series = {"sigma_BR": rec["guidance"].sigma_BR, "r_com": com.r_BN_N, "v_com": com.v_BN_N,
              "com": scene.com_state_out_msg.buffer.copy(), "y": scene.y.copy(),
              "M": scene.mass_matrix_out_msg.payload.M.copy(),
              "mass_out": bus.mass_properties_out_msg.buffer.copy(),
              "evaluations": scene.integrator.n_evaluations, "m0": m, "c0": c}
    return series, ran, scene._plan.python_reason()


@pytest.mark.parametrize("change", [None, "fsw", "dynamics"])
def test_mass_properties_by_message_run_fused_bit_for_bit(monkeypatch, change):
    fused, ran, reason = _bus_mass_by_message(monkeypatch, True, change)
    python, _, _ = _bus_mass_by_message(monkeypatch, False, change)
    for key, value in python.items():
        np.testing.assert_array_equal(fused[key], value, err_msg=key)
    if change:  # the changes were applied
        assert fused["mass_out"][1] == 1.1 * fused["m0"]
        np.testing.assert_array_equal(fused["mass_out"][2:5], fused["c0"] + [0.01, -0.02, 0.03])


@pytest.mark.fused
@pytest.mark.parametrize("change", [None, "fsw", "dynamics"])
def test_mass_properties_by_message_engage_the_fused_path(monkeypatch, change):
    _, ran, reason = _bus_mass_by_message(monkeypatch, True, change)
    assert reason is None
    # The compiled loop ran to the end (after the changes: in Python at each).
    assert ran[-1] is True


def test_invalid_mass_properties_by_message_raise_as_in_python(monkeypatch):
    errors = {}
    for enabled in (True, False):
        monkeypatch.setattr(compiled, "enabled", enabled)
        setup = rw.build("mujoco")
        bus = setup["scene"].get_body("bus")
        m, c, inertia = setup["scene"].backend.body_mass_properties(bus.id)
        msg = MassPropertiesMsg("bus_mass")
        msg.write(time=0.0, mass=m, c_B=c, I_B=inertia)
        bus.mass_properties_in_msg.subscribe_to(msg)
        setup["sim"].run(5.0)
        msg.write(time=5.0, mass=-1.0, c_B=c, I_B=inertia)
        with pytest.raises(ConfigurationError, match="body 'bus': mass must be positive") as exc:
            setup["sim"].run(10.0)
        errors[enabled] = str(exc.value)
    assert errors[True] == errors[False]
