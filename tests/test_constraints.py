"""Message-controlled joint locks and joint stops, on both backends."""

from pathlib import Path

import numpy as np
import pytest

from mbsim import RK4, RKF45, ScalarJointStateMsg, Scene, Simulation, SingleActuatorMsg

from mechanics import momentum_and_energy

MODELS = Path(__file__).resolve().parents[1] / "mbsim" / "vehicles"
BACKENDS = ["mujoco", "pinocchio"]

ARM = """<mujoco><worldbody>
<body name="link" pos="0 0 0"><joint name="hinge" type="hinge" axis="0 0 1" range="-30 45"/>
<geom type="box" pos="0.5 0 0" size="0.5 0.05 0.05" mass="2"/></body>
</worldbody></mujoco>"""


def constant(msg_type, time=0.0, **fields):
    msg = msg_type()
    msg.write(time=time, **fields)
    return msg


def run(scene, until, period=1.0, recorders=()):
    """Recorders sample at the task ticks (accepted states, not integrator stages)."""
    sim = Simulation(progress=False)
    sim.add_task("dynamics", period)
    sim.add_model_to_task("dynamics", scene)
    for rec in recorders:
        sim.add_model_to_task("dynamics", rec, priority=-10)
    sim.run(until)
    return sim


@pytest.mark.parametrize("backend", BACKENDS)
def test_lock_holds_while_neighbours_are_driven(backend):
    scene = Scene.from_file(MODELS / "branching_panels.xml", backend=backend,
                            integrator=RKF45(rtol=1e-8, atol=1e-10))
    joints = {pid: scene.get_body(f"panel_{pid}").get_scalar_joint(f"panel_{pid}_deploy")
              for pid in ("10", "1p", "1n", "20", "2p", "2n")}
    for pid in ("10", "1p", "1n", "2p", "2n"):
        joints[pid].set_position(0.5)
        joints[pid].constrained_state_in_msg.subscribe_to(constant(ScalarJointStateMsg, state=0.5))
    joints["20"].set_position(1.0)
    drive = scene.add_joint_single_actuator("drive_20", joints["20"])
    drive.actuator_in_msg.subscribe_to(constant(SingleActuatorMsg, input=2.0))
    recs = {pid: j.state_out_msg.recorder() for pid, j in joints.items()}
    run(scene, 60.0, 1.0, recs.values())
    assert abs(recs["20"].state[-1] - 1.0) > 0.05  # the driven panel moved
    for pid in ("10", "1p", "1n", "2p", "2n"):
        assert np.max(np.abs(recs[pid].state - 0.5)) < 1e-6


@pytest.mark.parametrize("backend", BACKENDS)
def test_unlocked_joint_follows_the_free_motion(backend):
    scene = Scene.from_xml_string(ARM.replace('range="-30 45"', ""), backend=backend,
                                  integrator=RK4())
    hinge = scene.get_body("link").get_scalar_joint("hinge")
    hinge.set_position(0.2)
    lock = constant(ScalarJointStateMsg, state=0.2)
    hinge.constrained_state_in_msg.subscribe_to(lock)
    act = scene.add_joint_single_actuator("motor", hinge)
    tau = 0.3
    act.actuator_in_msg.subscribe_to(constant(SingleActuatorMsg, input=tau))
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.05)
    sim.add_model_to_task("dynamics", scene)
    sim.run(2.0)
    assert abs(scene.q[0] - 0.2) < 1e-12
    hinge.constrained_state_in_msg.unsubscribe()
    sim.run(5.0)
    # Box 1 x 0.1 x 0.1 m, 2 kg, centred 0.5 m out: I = m (1^2 + 0.1^2) / 12 + m 0.5^2.
    inertia = 2.0 * (1.0 + 0.01) / 12 + 2.0 * 0.25
    expected = 0.2 + 0.5 * tau / inertia * 3.0**2
    assert abs(scene.q[0] - expected) < 1e-10


@pytest.mark.parametrize("backend", BACKENDS)
def test_joint_driven_into_its_stop_stays_at_the_limit(backend):
    scene = Scene.from_xml_string(ARM, backend=backend, integrator=RKF45(rtol=1e-8, atol=1e-9))
    hinge = scene.get_body("link").get_scalar_joint("hinge")
    act = scene.add_joint_single_actuator("motor", hinge)
    act.actuator_in_msg.subscribe_to(constant(SingleActuatorMsg, input=5.0))
    rec = hinge.state_out_msg.recorder()
    force = hinge.constraint_force_out_msg.recorder()
    run(scene, 10.0, 0.1, [rec, force])
    upper = np.radians(45.0)
    # The arrival is an inelastic impact located to the step tolerance; in steady
    # contact the joint sits on the limit to round-off (MuJoCo's soft stop
    # settles 5e-4 rad past the range, NOTES.md).
    settled = rec.times > 3.0
    assert np.max(rec.state) <= upper
    assert np.max(np.abs(rec.state[settled] - upper)) < 1e-8
    assert abs(force.force[-1] + 5.0) < 1e-6  # the stop carries the whole torque


def test_stop_backends_agree():
    finals = []
    for backend in BACKENDS:
        scene = Scene.from_xml_string(ARM, backend=backend, integrator=RK4())
        hinge = scene.get_body("link").get_scalar_joint("hinge")
        act = scene.add_joint_single_actuator("motor", hinge)
        act.actuator_in_msg.subscribe_to(constant(SingleActuatorMsg, input=-1.0))
        rec = hinge.state_out_msg.recorder()
        run(scene, 6.0, 0.01, [rec])
        finals.append(rec.state)
    # Same integrator and steps; the backends' accelerations agree to ~1e-12.
    np.testing.assert_allclose(finals[0], finals[1], atol=1e-9)
    assert abs(finals[0][-1] - np.radians(-30.0)) < 1e-6


def test_stop_releases_when_the_torque_reverses():
    scene = Scene.from_xml_string(ARM, integrator=RK4())
    hinge = scene.get_body("link").get_scalar_joint("hinge")
    act = scene.add_joint_single_actuator("motor", hinge)
    cmd = constant(SingleActuatorMsg, input=2.0)
    act.actuator_in_msg.subscribe_to(cmd)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.01)
    sim.add_model_to_task("dynamics", scene)
    sim.run(5.0)
    assert abs(scene.q[0] - np.radians(45.0)) < 1e-6
    cmd.write(time=5.0, input=-2.0)
    sim.run(5.5)
    assert scene.q[0] < np.radians(45.0) - 0.01


HUB_PANEL = """<mujoco><worldbody><body name="hub"><freejoint/>
  <geom type="box" size="1 0.8 0.6" density="500"/>
  <body name="panel" pos="1 0 0"><joint name="hinge" type="hinge" axis="0 1 0" range="-20 20"/>
    <geom type="box" pos="0.8 0 0" size="0.8 0.4 0.02" density="300"/></body>
</body></worldbody></mujoco>"""


@pytest.mark.parametrize("backend", BACKENDS)
def test_arrival_at_a_stop_is_an_inelastic_impact(backend):
    """A panel swung into its stop on a free hub at rest: no penetration, and
    since the impulse is internal the angular momentum stays zero, so after a
    perfectly inelastic impact everything is at rest in the CoM frame (the
    kinetic energy there is lost) with the panel on its stop."""
    scene = Scene.from_xml_string(HUB_PANEL, backend=backend,
                                  integrator=RKF45(rtol=1e-10, atol=1e-12))
    hub, panel = scene.get_body("hub"), scene.get_body("panel")
    hinge = panel.get_scalar_joint("hinge")
    rec = hinge.state_out_msg.recorder()
    rate = hinge.state_dot_out_msg.recorder()
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.01)
    sim.add_model_to_task("dynamics", scene)
    for r in (rec, rate):
        sim.add_model_to_task("dynamics", r, priority=-10)
    # Hinge at 0.5 rad/s, the hub counter-moving so that the momentum M v is zero.
    M = scene.backend.mass_matrix()  # at the file's configuration
    v_hub = -np.linalg.solve(M[:6, :6], M[:6, 6] * 0.5)
    hub.set_velocity(v_hub[:3])
    hub.set_attitude_rate(v_hub[3:])
    hinge.set_velocity(0.5)  # reaches +20 deg within ~1 s
    sim.initialize()
    H0, T0 = momentum_and_energy(scene, [hub, panel])
    sim.run(2.0)
    H1, T1 = momentum_and_energy(scene, [hub, panel])
    upper = np.radians(20.0)
    assert np.max(rec.state) <= upper + 1e-12  # put back on the limit at every step
    assert abs(rec.state[-1] - upper) < 1e-9
    assert abs(rate.state[-1]) < 1e-9  # rigid with the hub after the impact
    # Scale: the panel's ~13 kg m^2 about the hinge at 0.5 rad/s, ~6.5 N m s. The
    # impact is located to the end of the step that crossed the limit, and the
    # put-back changes M(q) under the rates: |H1| ~ 2e-8 here, 3e-9 of the scale.
    assert np.linalg.norm(H0) < 1e-12 and np.linalg.norm(H1) < 1e-8 * 6.5
    assert T0 > 0.5 and T1 < 1e-12 * T0


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_new_lock_value_is_approached_as_exp_of_minus_w_t(backend):
    """The lock holds the rate exactly and takes its position error out between
    steps by exp(-w h): after T seconds the gap is e0 exp(-w T), whatever the steps."""
    scene = Scene.from_xml_string(ARM.replace('range="-30 45"', ""), backend=backend,
                                  integrator=RKF45(rtol=1e-8, atol=1e-10))
    scene.constraint_frequency = 0.5
    hinge = scene.get_body("link").get_scalar_joint("hinge")
    hinge.set_position(0.2)
    lock = constant(ScalarJointStateMsg, state=0.2)
    hinge.constrained_state_in_msg.subscribe_to(lock)
    sim = run(scene, 1.0, 0.5)
    lock.write(time=1.0, state=0.3)
    sim.run(5.0)
    expected = 0.3 - 0.1 * np.exp(-0.5 * 4.0)
    assert abs(scene.q[0] - expected) < 1e-12
    assert abs(scene.v[0]) < 1e-12


def test_locks_do_not_limit_the_step():
    """Locked panels on a coasting hub: the motion is exact for any step, so the
    adaptive integrator takes one 100 s step per interval. A lock correction in
    the ODE (a Baumgarte term, eigenvalues -w) would make such steps unstable:
    round-off would grow by ~|R(-100 w)| per step and force steps of ~3/w."""
    scene = Scene.from_file(MODELS / "branching_panels.xml",
                            integrator=RKF45(rtol=1e-8, atol=1e-10))
    scene.get_body("hub").set_velocity([1.0, -2.0, 0.5])
    for pid in ("10", "1p", "1n", "20", "2p", "2n"):
        joint = scene.get_body(f"panel_{pid}").get_scalar_joint(f"panel_{pid}_deploy")
        joint.set_position(1.0)
        joint.constrained_state_in_msg.subscribe_to(constant(ScalarJointStateMsg, state=1.0))
    run(scene, 2000.0, 100.0)
    assert scene.integrator.n_evaluations == 6 * 20
    assert np.max(np.abs(scene.q[7:] - 1.0)) < 1e-12


# -- prescribed joint motion -----------------------------------------------------------

HUB_ROTOR = """<mujoco><worldbody><body name="hub"><freejoint/>
  <geom type="box" size="1 0.8 0.6" mass="400"/>
  <body name="rotor"><joint name="spin" type="hinge" axis="0 0 1"/>
    <geom type="cylinder" size="0.3 0.05" mass="20"/></body>
</body></worldbody></mujoco>"""


def prescribed_run(xml, body, joint, profile, backend, until, period, integrator=None,
                   in_dynamics_task=True):
    """``joint`` of ``body`` prescribed by ``profile``; recorders of the joint state and
    rate, its constraint force and the hub's state, at every tick."""
    from mbsim.fsw import JointMotionProfile

    scene = Scene.from_xml_string(xml, backend=backend, integrator=integrator or RK4())
    hinge = scene.get_body(body).get_scalar_joint(joint)
    motion = JointMotionProfile(profile, name="motion")
    hinge.prescribed_motion_in_msg.subscribe_to(motion.motion_out_msg)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", period)
    sim.add_model_to_task("dynamics", scene)
    if in_dynamics_task:
        scene.add_model_to_dynamics_task(motion)
    else:
        sim.add_model_to_task("dynamics", motion, priority=10)
    hub = scene.get_body("hub").get_center_of_mass()
    recs = {"q": hinge.state_out_msg.recorder(), "v": hinge.state_dot_out_msg.recorder(),
            "force": hinge.constraint_force_out_msg.recorder(), "hub": hub.state_out_msg.recorder()}
    for rec in recs.values():
        sim.add_model_to_task("dynamics", rec, priority=-10)
    sim.run(until)
    return scene, sim, recs


@pytest.mark.parametrize("backend", BACKENDS)
def test_prescribed_rotor_follows_its_profile_and_the_hub_reacts(backend):
    """A rotor on the hub's principal axis, spun up along a cubic profile: the
    joint follows it to round-off (RK4 integrates a cubic position exactly), and
    with no external torque the angular momentum about the axis stays zero, so
    the hub turns at -I_w theta_dot / (I_h + I_w) and the joint torque that
    drives the rotor is I_w I_h / (I_h + I_w) theta_ddot."""
    from mbsim.fsw import CubicProfile

    profile = CubicProfile(0.0, 3.0, duration=8.0, t_start=1.0)
    scene, _, recs = prescribed_run(HUB_ROTOR, "rotor", "spin", profile, backend, 10.0, 0.05)
    t = recs["q"].times
    np.testing.assert_allclose(recs["q"].state, profile.position(t), rtol=0, atol=1e-10)
    np.testing.assert_allclose(recs["v"].state, profile.velocity(t), rtol=0, atol=1e-10)
    I_w = 20.0 * 0.3**2 / 2                        # solid cylinder about its axis
    I_h = 400.0 * (2.0**2 + 1.6**2) / 12                # the box about the same axis
    omega_hub = np.array([s[2] for s in recs["hub"].omega_BN_B])
    np.testing.assert_allclose(omega_hub, -I_w * profile.velocity(t) / (I_h + I_w),
                               rtol=0, atol=1e-12)
    tau = I_w * I_h / (I_h + I_w) * profile.acceleration(t)
    # At a switch time the torque jumps; a tick there holds the segment's end (left) value.
    inside = ~np.isin(t, profile.switch_times)
    np.testing.assert_allclose(recs["force"].force[inside], tau[inside], rtol=0, atol=1e-10)
    assert np.max(np.abs(tau)) > 0.05  # the check is not trivially met


@pytest.mark.parametrize("backend", BACKENDS)
def test_prescribed_panel_conserves_the_angular_momentum(backend):
    """A panel off the hub's centre swung along a trapezoidal profile (through
    its stops' range: a prescribed joint overrides its stops): the system's
    angular momentum about its CoM stays zero to round-off."""
    from mbsim.fsw import TrapezoidalProfile

    profile = TrapezoidalProfile(0.0, np.radians(60.0), v_max=0.2, a_max=0.1, t_start=0.5)
    # (RK4 conserves momentum to its truncation error: ~1e-12 relative at 0.01 s steps.)
    scene, sim, recs = prescribed_run(HUB_PANEL, "panel", "hinge", profile, backend, 4.0, 0.05,
                                      integrator=RK4(max_step=0.01))
    bodies = [scene.get_body("hub"), scene.get_body("panel")]
    H, T = momentum_and_energy(scene, bodies)  # while coasting, beyond the stop at 20 deg
    sim.run(9.0)  # through the deceleration, to rest at 60 deg
    t = recs["q"].times
    np.testing.assert_allclose(recs["q"].state, profile.position(t), rtol=0, atol=1e-10)
    assert T > 0.05  # the vehicle moves
    # Relative to the panel's momentum about its hinge, sqrt(2 T J), J = m L^2 / 3 = 13 kg m^2.
    assert np.linalg.norm(H) < 1e-10 * np.sqrt(2 * T * 13.0)
    assert np.linalg.norm(momentum_and_energy(scene, bodies)[0]) < 1e-10 * np.sqrt(2 * T * 13.0)


def test_prescribed_motion_backends_agree():
    from mbsim.fsw import CubicProfile

    profile = CubicProfile(0.2, -0.4, duration=3.0)
    finals = []
    for backend in BACKENDS:
        scene, _, recs = prescribed_run(HUB_PANEL, "panel", "hinge", profile, backend, 4.0, 0.1)
        finals.append(np.concatenate([scene.q, scene.v, recs["force"].force]))
    np.testing.assert_allclose(finals[0], finals[1], rtol=0, atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_prescribed_motion_message_continues_at_constant_acceleration(backend):
    """A message written once (at t = 0: 0.2 rad, 0.1 rad/s, 0.05 rad/s^2) is a
    motion continued at its acceleration: a rotor started on it follows
    0.2 + 0.1 t + 0.025 t^2 to round-off, driven by the constant torque of the
    closed form (see the rotor test above)."""
    from mbsim import PrescribedJointMotionMsg

    scene = Scene.from_xml_string(HUB_ROTOR, backend=backend, integrator=RK4())
    spin = scene.get_body("rotor").get_scalar_joint("spin")
    spin.set_position(0.2)
    spin.set_velocity(0.1)
    spin.prescribed_motion_in_msg.subscribe_to(
        constant(PrescribedJointMotionMsg, state=0.2, state_dot=0.1, state_ddot=0.05))
    recs = [spin.state_out_msg.recorder(), spin.constraint_force_out_msg.recorder()]
    run(scene, 5.0, 0.1, recs)
    t = recs[0].times
    np.testing.assert_allclose(recs[0].state, 0.2 + 0.1 * t + 0.025 * t**2, rtol=0, atol=1e-12)
    I_w, I_h = 0.9, 400.0 * (2.0**2 + 1.6**2) / 12
    np.testing.assert_allclose(recs[1].force[1:], I_w * I_h / (I_h + I_w) * 0.05, rtol=1e-12)


def test_a_joint_cannot_be_both_locked_and_prescribed():
    from mbsim.errors import ConfigurationError
    from mbsim.fsw import CubicProfile, JointMotionProfile

    scene = Scene.from_xml_string(HUB_ROTOR)
    spin = scene.get_body("rotor").get_scalar_joint("spin")
    spin.constrained_state_in_msg.subscribe_to(constant(ScalarJointStateMsg, state=0.0))
    spin.prescribed_motion_in_msg.subscribe_to(
        JointMotionProfile(CubicProfile(0, 1, 1)).motion_out_msg)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.1)
    sim.add_model_to_task("dynamics", scene)
    with pytest.raises(ConfigurationError, match="spin.*locked or prescribed"):
        sim.run(0.1)
