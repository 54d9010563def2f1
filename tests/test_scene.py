"""The Scene on both backends: conservation laws, closed forms, MuJoCo's own RK4."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from mbsim import (
    DOP853,
    RK4,
    ConfigurationError,
    Scene,
    Simulation,
    SingleActuatorMsg,
    UnknownNameError,
    UnlinkedInputError,
)
from mbsim.attitude import mrp_to_dcm, quat_to_dcm

MODELS = Path(__file__).resolve().parents[1] / "mbsim" / "vehicles"
BACKENDS = ["mujoco", "pinocchio"]

CUBE = """
<mujoco><worldbody><body name="cube"><freejoint name="cube_free"/>
<geom type="box" size="0.5 0.5 0.5" mass="12"/></body></worldbody></mujoco>"""

PANELS = """
<mujoco><option timestep="0.01" integrator="RK4" gravity="0 0 0"/>
<worldbody><body name="hub" pos="0.1 -0.2 0.3"><freejoint/>
  <geom type="box" size="1 0.8 0.6" density="500"/>
  <body name="left" pos="1 0 0"><joint name="left_hinge" type="hinge" axis="0 1 0"/>
    <geom type="box" pos="0.8 0 0" size="0.8 0.4 0.02" density="300"/></body>
  <body name="right" pos="-1 0 0" euler="0 0 180">
    <joint name="right_hinge" type="hinge" axis="0 1 0"/>
    <geom type="box" pos="0.8 0 0" size="0.8 0.4 0.02" density="300"/></body>
</body></worldbody></mujoco>"""


def simulation(scene, period):
    sim = Simulation(progress=False)
    sim.add_task("dynamics", period)
    sim.add_model_to_task("dynamics", scene)
    sim.initialize()
    return sim


def simulation_of(scene, period=0.1):
    sim = Simulation(progress=False)
    sim.add_task("dynamics", period)
    sim.add_model_to_task("dynamics", scene)
    return sim


def simulate(scene, until, period):
    sim = simulation(scene, period)
    sim.run(until)
    return sim


def spin_reaction_wheel_vehicle(backend, integrator):
    scene = Scene.from_file(MODELS / "reaction_wheels.xml", backend=backend, integrator=integrator)
    bus = scene.get_body("bus")
    bus.set_attitude([0.1, 0.2, -0.3])
    bus.set_attitude_rate([0.001, -0.01, 0.03])
    bus.set_velocity([0.2, -0.1, 0.05])
    for i, rpm in enumerate((100, 200, 300), start=1):
        scene.get_body(f"rw{i}").get_scalar_joint(f"rw{i}Spin").set_velocity(rpm * np.pi / 30)
    frames = [scene.get_body(n).get_center_of_mass() for n in ("bus", "rw1", "rw2", "rw3")]
    masses = [scene.get_body(n).mass_properties_out_msg for n in ("bus", "rw1", "rw2", "rw3")]
    return scene, frames, masses


def momentum_and_energy(scene, frames, masses):
    """Angular momentum about the system CoM (N) and kinetic energy, from messages."""
    m = np.array([float(p.payload.mass) for p in masses])
    r = np.array([f.state_out_msg.payload.r_BN_N for f in frames])
    v = np.array([f.state_out_msg.payload.v_BN_N for f in frames])
    H, T = np.zeros(3), 0.0
    r_c, v_c = m @ r / m.sum(), m @ v / m.sum()
    for k, f in enumerate(frames):
        p = f.state_out_msg.payload
        I_B = masses[k].payload.I_B
        w = p.omega_BN_B
        NB = mrp_to_dcm(p.sigma_BN).T
        H += m[k] * np.cross(r[k] - r_c, v[k] - v_c) + NB @ (I_B @ w)
        T += 0.5 * m[k] * v[k] @ v[k] + 0.5 * w @ I_B @ w
    return H, T


@pytest.fixture(scope="module")
def tumbling():
    out = {}
    for backend in BACKENDS:
        scene, frames, masses = spin_reaction_wheel_vehicle(backend, DOP853(rtol=1e-12, atol=1e-12))
        sim = simulation(scene, 10.0)
        H0, T0 = momentum_and_energy(scene, frames, masses)
        sim.run(100.0)
        H1, T1 = momentum_and_energy(scene, frames, masses)
        out[backend] = (scene.q, scene.v, H0, H1, T0, T1)
    return out


def test_tumbling_backends_agree(tumbling):
    (qa, va, *_), (qb, vb, *_) = tumbling["mujoco"], tumbling["pinocchio"]
    assert np.max(np.abs(qa - qb)) <= 1e-9 * max(1.0, np.max(np.abs(qa)))
    assert np.max(np.abs(va - vb)) <= 1e-9 * max(1.0, np.max(np.abs(va)))


@pytest.mark.parametrize("backend", BACKENDS)
def test_tumbling_conserves_momentum_and_energy(tumbling, backend):
    _, _, H0, H1, T0, T1 = tumbling[backend]
    assert np.linalg.norm(H1 - H0) <= 1e-9 * np.linalg.norm(H0)
    assert abs(T1 - T0) <= 1e-9 * T0


def test_rk4_reproduces_mujoco_own_rk4():
    # MuJoCo 4's mj_RungeKutta applies the same dexp^-1 (Munthe-Kaas) stage
    # correction as mbsim's default RK4; the agreement is to round-off.
    m = mujoco.MjModel.from_xml_string(PANELS)
    d = mujoco.MjData(m)
    d.qvel[:] = [0.1, -0.05, 0.02, 0.2, -0.3, 0.1, 0.5, -0.4]
    scene = Scene.from_xml_string(PANELS, integrator=RK4())
    hub = scene.get_body("hub")
    hub.set_velocity(d.qvel[:3])
    hub.set_attitude_rate(d.qvel[3:6])
    scene.get_body("left").get_scalar_joint("left_hinge").set_velocity(d.qvel[6])
    scene.get_body("right").get_scalar_joint("right_hinge").set_velocity(d.qvel[7])
    for _ in range(500):
        mujoco.mj_step(m, d)
    simulate(scene, 5.0, 0.01)
    np.testing.assert_allclose(scene.q, d.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(scene.v, d.qvel, rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_free_cube_keeps_velocity_and_rate(backend):
    scene = Scene.from_xml_string(CUBE, backend=backend, integrator=RK4())
    cube = scene.get_body("cube")
    cube.set_velocity([1.0, -2.0, 0.5])
    cube.set_attitude_rate([0.3, 0.2, -0.4])
    state = cube.get_origin().state_out_msg
    simulate(scene, 30.0, 0.1)
    np.testing.assert_allclose(state.payload.v_BN_N, [1.0, -2.0, 0.5], rtol=1e-8)
    np.testing.assert_allclose(state.payload.omega_BN_B, [0.3, 0.2, -0.4], rtol=1e-8)
    np.testing.assert_allclose(state.payload.r_BN_N, [30.0, -60.0, 15.0], rtol=1e-8)


@pytest.mark.parametrize("backend", BACKENDS)
def test_quaternion_at_constant_rate_stays_unit_and_exact(backend):
    scene = Scene.from_xml_string(CUBE, backend=backend, integrator=RK4())
    omega = np.array([0.3, -0.2, 0.5])
    scene.get_body("cube").set_attitude_rate(omega)
    simulate(scene, 1000.0, 0.1)  # 10^4 steps
    quat = scene.q[3:7]
    assert abs(np.linalg.norm(quat) - 1.0) < 1e-12
    angle = np.linalg.norm(omega) * 1000.0
    axis = omega / np.linalg.norm(omega)
    # Body-frame rate: beta_BN(t) = exp(omega t / 2) composed after beta_BN(0) = identity.
    exact = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    np.testing.assert_allclose(quat_to_dcm(quat), quat_to_dcm(exact), atol=1e-9)


def test_rkmk_correction_restores_fourth_order_on_a_tumbling_body():
    """Without the dexp^-1 correction RK4 is second order in attitude."""

    def attitude_error(dt, correct):
        scene = Scene.from_xml_string(PANELS, integrator=RK4(lie_correction=correct))
        scene.get_body("hub").set_attitude_rate([0.3, -0.5, 0.4])
        simulate(scene, 4.0, dt)
        return scene.q[3:7]

    ref = attitude_error(0.001, True)
    ratios = {}
    for correct in (True, False):
        e1 = np.linalg.norm(attitude_error(0.04, correct) - ref)
        e2 = np.linalg.norm(attitude_error(0.02, correct) - ref)
        ratios[correct] = e1 / e2
    assert 13.0 < ratios[True] < 19.0
    assert ratios[False] < 9.0


def test_unknown_names_list_close_names():
    scene = Scene.from_file(MODELS / "branching_panels.xml")
    with pytest.raises(UnknownNameError, match="panel_1p"):
        scene.get_body("panel_1q")
    panel = scene.get_body("panel_1p")
    with pytest.raises(UnknownNameError, match="panel_1p_deploy"):
        panel.get_scalar_joint("panel_1p_deplo")
    with pytest.raises(UnknownNameError, match="site"):
        panel.get_site("nothing")
    with pytest.raises(UnknownNameError, match="F_thruster_1"):
        Scene.from_file(MODELS / "arm_thrusters.xml").get_single_actuator("F_thruster1")


def test_unknown_backend_lists_backends():
    with pytest.raises(ValueError, match="mujoco.*pinocchio"):
        Scene.from_xml_string(CUBE, backend="bullet")


def test_explicit_xml_gravity_warns_once_and_is_not_applied():
    xml = CUBE.replace("<mujoco>", '<mujoco><option gravity="0 0 -9.81"/>')
    with pytest.warns(UserWarning, match="gravity.*not applied") as record:
        scene = Scene.from_xml_string(xml)
    assert len(record) == 1
    simulate(scene, 1.0, 0.1)
    np.testing.assert_allclose(scene.v, 0.0, atol=1e-15)


def test_unconnected_actuator_fails_at_initialize():
    scene = Scene.from_file(MODELS / "reaction_wheels.xml")
    joint = scene.get_body("rw1").get_scalar_joint("rw1Spin")
    scene.add_joint_single_actuator("rw1Act", joint)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.1)
    sim.add_model_to_task("dynamics", scene)
    with pytest.raises(Exception, match=r"rw1Act\.actuator_in_msg"):
        sim.initialize()


IDLE_MOTORS = """
<mujoco><worldbody><body name="hub"><freejoint/>
<inertial pos="0 0 0" mass="50" diaginertia="4 5 6"/>
<site name="nozzle" pos="0.5 0 0"/>
<body name="wheel" pos="0.2 0.1 0"><joint name="spin" type="hinge" axis="0 0 1"/>
<inertial pos="0 0 0" mass="2" diaginertia="0.1 0.1 0.2"/></body></body></worldbody>
<actuator><motor name="spin_motor" joint="spin" ctrllimited="true" ctrlrange="1 2"/>
<motor name="jet" site="nozzle" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="3 4"/>
</actuator></mujoco>"""


def test_an_xml_motor_nobody_drives_names_how_to_declare_it_unused():
    sim = simulation_of(Scene.from_xml_string(IDLE_MOTORS))
    with pytest.raises(UnlinkedInputError, match=(
            r"spin_motor\.actuator_in_msg .* is not linked: call actuator_in_msg\.subscribe_to"
            r".* or, if nothing drives this motor of the vehicle file, declare it unused: "
            r"scene\.get_single_actuator\('spin_motor'\)\.declare_unused\(\)")):
        sim.initialize()


@pytest.mark.parametrize("backend", BACKENDS)
def test_motors_declared_unused_apply_no_load_whatever_their_control_range(backend):
    scene = Scene.from_xml_string(IDLE_MOTORS, backend=backend)
    for name in ("spin_motor", "jet"):
        scene.get_single_actuator(name).declare_unused()
    simulation_of(scene).initialize()
    # At rest and without loads nothing accelerates (their ranges exclude 0: a zero
    # input would be clamped to a load).
    assert scene.derivative(0.0, scene.y.copy())[scene.nv :].tolist() == [0.0] * scene.nv
    # Linked later, a motor declared unused is driven again.
    command = SingleActuatorMsg("command")
    command.write(time=0.0, input=1.5)
    scene.get_single_actuator("spin_motor").actuator_in_msg.subscribe_to(command)
    scene._ensure_plan()  # as the next integration interval does
    qdd = scene.derivative(0.0, scene.y.copy())[scene.nv :]
    M = scene.backend.mass_matrix()
    np.testing.assert_allclose(M @ qdd, [0, 0, 0, 0, 0, 0, 1.5], rtol=0, atol=1e-12)


NAMED_STATES = """
<mujoco><worldbody><body name="bus"><joint name="busFree" type="free"/>
<inertial pos="0 0 0" mass="50" diaginertia="4 5 6"/>
<body name="arm" pos="1 0 0"><joint name="shoulder" type="ball"/>
<inertial pos="0.5 0 0" mass="2" diaginertia="0.1 0.2 0.2"/>
<body name="tip" pos="1 0 0"><joint name="extend" type="slide" axis="1 0 0"/>
<joint name="twist" type="hinge" axis="1 0 0"/>
<inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/></body></body></body>
</worldbody></mujoco>"""


def test_state_and_tangent_names_read_as_what_they_are():
    scene = Scene.from_xml_string(NAMED_STATES)
    simulation_of(scene).initialize()
    xyz = [f"{a}_{c}" for a in ("r", "quat") for c in ("xyz" if a == "r" else "wxyz")]
    rates = ["bus.v_x", "bus.v_y", "bus.v_z", "bus.omega_x", "bus.omega_y", "bus.omega_z",
             "shoulder.omega_x", "shoulder.omega_y", "shoulder.omega_z",
             "extend.q_dot", "twist.q_dot"]
    assert scene.state_names() == (
        [f"bus.{n}" for n in xyz] + [f"shoulder.quat_{c}" for c in "wxyz"]
        + ["extend.q", "twist.q"] + rates)
    assert scene.tangent_names() == (
        ["bus.r_x", "bus.r_y", "bus.r_z", "bus.theta_x", "bus.theta_y", "bus.theta_z",
         "shoulder.theta_x", "shoulder.theta_y", "shoulder.theta_z", "extend.q", "twist.q"]
        + rates)
    assert len(scene.state_names()) == len(scene.y)
    assert len(scene.tangent_names()) == len(scene.ydot)


def test_duplicate_actuator_name():
    scene = Scene.from_file(MODELS / "arm_thrusters.xml")
    joint = scene.get_body("arm_1_base").get_scalar_joint("arm_1_base_joint_x")
    with pytest.raises(ConfigurationError, match="F_thruster_1"):
        scene.add_joint_single_actuator("F_thruster_1", joint)


@pytest.mark.parametrize("n", [5, 40])
def test_frame_attitude_conversion_is_robust_near_180_degrees(n):
    from mbsim.attitude import dcm_to_mrp
    from mbsim.compiled.scene_kernels import mrp_from_dcm_NF

    rng = np.random.default_rng(n)
    quat = rng.normal(size=(n, 4))
    quat[: n // 2, 0] *= 1e-3  # rotations close to 180 deg
    dcm_BN = quat_to_dcm(quat / np.linalg.norm(quat, axis=1)[:, None])
    out = np.zeros((n, 3))
    for dcm_NF, row in zip(np.swapaxes(dcm_BN, 1, 2).copy(), out):
        mrp_from_dcm_NF(dcm_NF, row)
    np.testing.assert_allclose(out, dcm_to_mrp(dcm_BN), atol=1e-14)


@pytest.mark.parametrize("backend", BACKENDS)
def test_accelerations_do_not_depend_on_orbital_position_and_velocity(backend):
    """Galilean invariance, to round-off, 10^7 m out at 7 km/s."""

    def accelerations(r, v):
        scene, *_ = spin_reaction_wheel_vehicle(backend, RK4())
        scene.get_body("bus").set_position(r)
        scene.get_body("bus").set_velocity(v)
        simulation(scene, 1.0)
        return scene.derivative(0.0, scene.y.copy())[scene.nv :].copy()

    near = accelerations([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    far = accelerations([1e7, -2e6, 3e6], [-1e3, 7e3, 2e3])
    np.testing.assert_allclose(far, near, rtol=0, atol=1e-13 * np.abs(near).max())


@pytest.mark.parametrize("backend", BACKENDS)
def test_messages_spread_over_many_arena_blocks_give_the_same_run(backend, monkeypatch):
    """The compiled kernels address messages in one arena block; when a scene's
    messages span several blocks they go through a staging array instead
    (messages.KernelSlots). Both paths must give the same run, bit for bit."""
    from mbsim.cli import load_scenario
    from mbsim.messages import _ARENA

    scenario = load_scenario("rw_attitude_control")

    def final_state():
        setup = scenario.build(backend)
        setup["sim"].run(5.0)
        return setup["scene"].y.copy()

    reference = final_state()
    monkeypatch.setattr(_ARENA, "BLOCK_SIZE", 40)  # ~3 frame-state messages per block
    monkeypatch.setattr(_ARENA, "_current", -1)  # all restored afterwards
    monkeypatch.setattr(_ARENA, "_used", 0)
    monkeypatch.setattr(_ARENA, "_free", {})
    staged = final_state()
    np.testing.assert_array_equal(staged, reference)


def test_initial_quaternions_are_normalised_as_mujoco_does_to_the_bit():
    from mbsim.scene import _normalize_quaternions

    xml = """<mujoco><worldbody><body><freejoint/><geom size="1"/>
      <body pos="1 0 0"><joint type="ball"/><geom size="0.5"/></body></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    scene = Scene.from_xml_string(xml)
    rng = np.random.default_rng(7)
    for scale in (1.0, 1.0 + 2e-16, 1.0 + 3e-15, 0.3, 17.0, 1e-20, 0.0):
        for _ in range(500):
            q = rng.normal(size=model.nq)
            for i in scene._layout.rot_q:
                q[i : i + 4] *= scale / np.linalg.norm(q[i : i + 4])
            expected, ours = q.copy(), q.copy()
            mujoco.mj_normalizeQuat(model, expected)
            _normalize_quaternions(ours, scene._layout.rot_q)
            np.testing.assert_array_equal(ours, expected)


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_an_actuator_added_after_initialize_drives_its_joint(backend):
    """A wheel torqued by an actuator added after 1 s at rest moves as one added
    before the run does over its first second (no gravity: the system is autonomous
    and at rest, so the idle second changes nothing)."""
    from mbsim import SingleActuatorMsg

    def scene_and_sim():
        scene = Scene.from_file(MODELS / "reaction_wheels.xml", backend=backend)
        sim = Simulation()
        sim.add_task("fsw", 0.1)
        sim.add_model_to_task("fsw", scene)
        return scene, sim

    torque = SingleActuatorMsg(name="torque")
    torque.write(None, 0.0, input=0.01)
    late, sim = scene_and_sim()
    sim.initialize()
    y0 = late.y.copy()
    sim.run(1.0)
    np.testing.assert_array_equal(late.y, y0)
    wheel = late.get_body("rw1").get_scalar_joint("rw1Spin")
    late.add_joint_single_actuator("late", wheel).actuator_in_msg.subscribe_to(torque)
    sim.run(2.0)
    early, sim0 = scene_and_sim()
    wheel0 = early.get_body("rw1").get_scalar_joint("rw1Spin")
    early.add_joint_single_actuator("late", wheel0).actuator_in_msg.subscribe_to(torque)
    sim0.run(1.0)
    assert abs(late.y[late.nq:]).max() > 1e-3
    np.testing.assert_allclose(late.y, early.y, rtol=1e-12, atol=1e-15)
