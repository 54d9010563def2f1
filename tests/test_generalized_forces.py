"""The scene's generalized forces by kind (``scene.generalized_forces_out_msg``):
the equation of motion they add up to, the free joint's rows, the bias of a
spinning body, the backends' J^T of frame wrenches, a weld's force, and that
publishing them changes nothing but who runs the tick loop."""

import math

import numpy as np
import pytest

from mbsim import (
    RK4,
    ForceAtSiteMsg,
    FrameStateMsg,
    InertialForceAtSiteMsg,
    InMsg,
    Model,
    ScalarJointStateMsg,
    Scene,
    Simulation,
    SingleActuatorMsg,
    TorqueAtSiteMsg,
)
from mbsim.backends import get_backend_class
from mbsim.backends.base import MultibodyBackend, quat_to_dcm
from mbsim.validate import random_state
from mbsim.vehicle import load_vehicle

from trees import random_tree_xml

BACKENDS = ["mujoco", "pinocchio"]
KINDS = ("tau_actuator", "tau_passive", "tau_external", "tau_constraint", "tau_bias")

# A free bus (damped, CoM off its origin, full inertia) carrying a damped,
# sprung three-joint arm and a wheel: every kind of generalized force acts.
VEHICLE = """<mujoco><worldbody>
<body name="bus"><joint name="float" type="free" damping="0.7"/>
 <inertial pos="0.1 -0.05 0.2" mass="50" fullinertia="10 12 9 0.5 -0.3 0.2"/>
 <site name="nozzle" pos="0.5 0.2 -0.3" euler="10 20 30"/>
 <body name="arm" pos="0.6 0 0">
  <joint name="shoulder" type="hinge" axis="0 1 0.3" damping="2" stiffness="5" springref="10"/>
  <inertial pos="0.4 0 0" mass="5" diaginertia="0.1 0.5 0.5"/>
  <body name="fore" pos="0.8 0 0"><joint name="elbow" type="hinge" axis="0 0 1" damping="1"/>
   <inertial pos="0.3 0.05 0" mass="3" diaginertia="0.05 0.2 0.2"/>
   <body name="tip" pos="0.6 0 0"><joint name="extend" type="slide" axis="1 0 0" damping="4"/>
    <inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
    <site name="tool" pos="0.2 0 0"/></body>
  </body></body>
 <body name="wheel" pos="0 0 0.3"><joint name="spin" type="hinge" axis="0 0 1" damping="0.01"/>
  <inertial pos="0 0 0" mass="2" diaginertia="0.02 0.02 0.04"/></body>
</body></worldbody></mujoco>"""


def constant(msg_type, **fields):
    msg = msg_type()
    msg.write(time=0.0, **fields)
    return msg


class Tether(Model):
    """A dynamics-task model: a spring-damper force on a frame, in N components,
    from the frame's current state (so it differs at every integrator stage)."""

    def __init__(self, frame, anchor_N, k, c):
        super().__init__("tether")
        self.state_in_msg = InMsg(FrameStateMsg, self, "state_in_msg")
        self.state_in_msg.subscribe_to(frame.state_out_msg)
        self.force_out_msg = InertialForceAtSiteMsg("tether.force_out_msg")
        self.anchor_N, self.k, self.c = np.asarray(anchor_N), k, c

    def update(self, t):
        s = self.state_in_msg.read()
        force = -self.k * (s.r_BN_N - self.anchor_N) - self.c * s.v_BN_N
        self.force_out_msg.write(time=t, force_N=force)


def loaded_scene(backend):
    """The vehicle at a random state with joint actuators, damping and springs,
    a joint lock, site loads and a state-dependent load from the dynamics task."""
    scene = Scene.from_xml_string(VEHICLE, backend=backend, integrator=RK4())
    rng = np.random.default_rng(5)
    bus = scene.get_body("bus")
    bus.set_position([7e6, 1e5, -3e5])  # in orbit: the co-moving origin is in use
    bus.set_velocity(rng.normal(size=3))
    bus.set_attitude([0.1, -0.2, 0.3])
    bus.set_attitude_rate(0.5 * rng.normal(size=3))
    joints = {}
    for body, name in (("arm", "shoulder"), ("fore", "elbow"), ("tip", "extend"),
                       ("wheel", "spin")):
        joints[name] = scene.get_body(body).get_scalar_joint(name)
        joints[name].set_position(rng.uniform(-0.5, 0.5))
        joints[name].set_velocity(rng.normal())
    joints["elbow"].constrained_state_in_msg.subscribe_to(
        constant(ScalarJointStateMsg, state=0.2))
    for name, u in (("spin", 0.3), ("extend", -2.0)):
        act = scene.add_joint_single_actuator(f"{name}_motor", joints[name])
        act.actuator_in_msg.subscribe_to(constant(SingleActuatorMsg, input=u))
    jet = scene.add_force_torque_actuator("jet", bus.get_site("nozzle"))
    jet.force_in_msg.subscribe_to(constant(ForceAtSiteMsg, force_S=[3.0, -1.0, 2.0]))
    jet.torque_in_msg.subscribe_to(constant(TorqueAtSiteMsg, torque_S=[0.4, 0.2, -0.5]))
    tool = scene.get_body("tip").get_site("tool")
    tether = Tether(tool, [7e6 + 1.0, 1e5, -3e5], k=40.0, c=3.0)
    scene.add_model_to_dynamics_task(tether)
    pull = scene.add_inertial_force_actuator("tether", tool)
    pull.force_in_msg.subscribe_to(tether.force_out_msg)
    return scene


def forces_at_a_tick(backend):
    scene = loaded_scene(backend)
    msg = scene.generalized_forces_out_msg
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.1)
    sim.add_model_to_task("dynamics", scene)
    sim.run(0.2)
    assert msg.time == 0.2 == scene.mass_matrix_out_msg.time
    forces = {f.name: getattr(msg.payload, f.name).copy() for f in msg.fields}
    # The scene's own evaluation at the tick's state, for its acceleration.
    qacc = scene.derivative(scene.time, scene.y.copy())[scene.nv : 2 * scene.nv].copy()
    return forces, scene.mass_matrix_out_msg.payload.M.copy(), qacc


@pytest.fixture(scope="module")
def ticks():
    return {backend: forces_at_a_tick(backend) for backend in BACKENDS}


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_kinds_add_up_to_the_scenes_equation_of_motion(ticks, backend):
    forces, M, qacc = ticks[backend]
    largest = max(np.abs(forces[k]).max() for k in KINDS)
    for kind in KINDS:  # every kind acts (the test would not see one left out)
        assert np.abs(forces[kind]).max() > 1e-3 * largest, kind
    # The message's acceleration is the scene's own at the tick (same kernels:
    # round-off only), so no force the scene applies is missing from the kinds;
    # the tether's force is that of the tick's state, not of the last stage's
    # (which differs by O(h^2) ~ 1e-2 of it).
    np.testing.assert_allclose(forces["qacc"], qacc, rtol=0, atol=1e-12 * np.abs(qacc).max())
    total = (forces["tau_actuator"] + forces["tau_passive"] + forces["tau_external"]
             + forces["tau_constraint"] - forces["tau_bias"])
    # M qacc rounds at ~1e-16 of |M| |qacc|, which is ~10 times the largest term here.
    assert np.abs(M @ forces["qacc"] - total).max() < 1e-10 * largest


def test_the_backends_publish_the_same_forces(ticks):
    mujoco, pinocchio = ticks["mujoco"][0], ticks["pinocchio"][0]
    largest = max(np.abs(mujoco[k]).max() for k in KINDS)
    for kind in KINDS:
        assert np.abs(mujoco[kind] - pinocchio[kind]).max() < 1e-9 * largest, kind
    qacc = mujoco["qacc"]
    assert np.abs(qacc - pinocchio["qacc"]).max() < 1e-9 * np.abs(qacc).max()


# One free body, its CoM off its origin, full inertia about the CoM, and a site.
FREE = """<mujoco><worldbody><body name="bus"><freejoint/>
<inertial pos="0.3 -0.2 0.5" mass="20" fullinertia="2 3 4 0.2 -0.1 0.3"/>
<site name="s" pos="0.7 -0.4 0.2" quat="0.9 0.1 -0.3 0.2"/></body></worldbody></mujoco>"""


def free_body_at_a_tick(backend, loads=True):
    scene = Scene.from_xml_string(FREE, backend=backend, integrator=RK4())
    bus = scene.get_body("bus")
    bus.set_position([1.0, -2.0, 0.5])
    bus.set_velocity([0.3, -0.1, 0.4])
    bus.set_attitude([0.2, -0.4, 0.1])
    bus.set_attitude_rate([1.5, -2.0, 0.7])
    if loads:
        site = bus.get_site("s")
        push = scene.add_force_actuator("push", site)
        twist = scene.add_torque_actuator("twist", site)
        push.force_in_msg.subscribe_to(constant(ForceAtSiteMsg, force_S=[2.0, -3.0, 1.0]))
        twist.torque_in_msg.subscribe_to(constant(TorqueAtSiteMsg, torque_S=[-0.5, 0.8, 0.3]))
    msg = scene.generalized_forces_out_msg
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.05)
    sim.add_model_to_task("dynamics", scene)
    sim.run(0.05)
    R_NB = quat_to_dcm(scene.q[3:7] / np.linalg.norm(scene.q[3:7]))
    # Copies: the message's memory is released with the scene.
    return {f.name: getattr(msg.payload, f.name).copy() for f in msg.fields}, R_NB, scene.v


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_free_joint_takes_world_forces_and_body_torques_about_its_origin(backend):
    forces, R_NB, _ = free_body_at_a_tick(backend)
    q_BS = np.array([0.9, 0.1, -0.3, 0.2])
    R_BS = quat_to_dcm(q_BS / np.linalg.norm(q_BS))
    r_SB_B = np.array([0.7, -0.4, 0.2])
    F_B = R_BS @ [2.0, -3.0, 1.0]
    expected = np.r_[R_NB @ F_B, np.cross(r_SB_B, F_B) + R_BS @ [-0.5, 0.8, 0.3]]
    # A few products of O(1) numbers: round-off only.
    np.testing.assert_allclose(forces["tau_external"], expected, rtol=0, atol=1e-13)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_spinning_bodys_bias_is_omega_cross_I_omega(backend):
    forces, R_NB, v = free_body_at_a_tick(backend, loads=False)
    m, c = 20.0, np.array([0.3, -0.2, 0.5])
    I_C = np.array([[2.0, 0.2, -0.1], [0.2, 3.0, 0.3], [-0.1, 0.3, 4.0]])
    I_O = I_C + m * (c @ c * np.eye(3) - np.outer(c, c))  # about the origin
    omega = v[3:]
    # Newton-Euler about the moving origin, at qacc = 0: the body-frame torque
    # omega x I_O omega (the origin's velocity drops out), and the world force
    # that keeps the CoM on its circle about the origin, m R (omega x (omega x c)).
    expected = np.r_[m * R_NB @ np.cross(omega, np.cross(omega, c)),
                     np.cross(omega, I_O @ omega)]
    np.testing.assert_allclose(forces["tau_bias"], expected, rtol=0,
                               atol=1e-12 * np.abs(expected).max())
    for kind in ("tau_actuator", "tau_passive", "tau_external", "tau_constraint"):
        assert not np.any(forces[kind]), kind


def test_the_backends_map_frame_wrenches_by_the_same_J_transpose():
    vehicle = load_vehicle(random_tree_xml(20, 0, n_roots=2), is_string=True)
    rng = np.random.default_rng(2)
    q, v = random_state(vehicle, rng)
    s = vehicle.sites
    wrench = rng.normal(size=(len(s.body), 6))
    out = {}
    for backend in BACKENDS:
        be = get_backend_class(backend)(vehicle)
        be.set_frames(s.body, s.pos, s.quat)
        be.set_state(q, v)
        be.forward_kinematics()
        out[backend] = be.frame_wrench_forces(wrench, np.zeros(vehicle.nv)).copy()
        if backend == "mujoco":
            # Power: tau . v = sum of f . v_F + t . omega_F over the frames (world axes).
            omega_N = np.einsum("fij,fj->fi", be.frame_dcm_NF, be.frame_omega_F)
            power = np.sum(wrench[:, :3] * be.frame_v_N) + np.sum(wrench[:, 3:] * omega_N)
            assert math.isclose(out[backend] @ v, power, rel_tol=1e-12)
            # The base class's default, from two forward dynamics.
            out["default"] = MultibodyBackend.frame_wrench_forces(
                be, wrench, np.zeros(vehicle.nv)).copy()
    scale = np.abs(out["mujoco"]).max()
    assert np.abs(out["pinocchio"] - out["mujoco"]).max() < 1e-12 * scale
    # The default's round-off, ~1e-16 times M's condition number (~3e3 for this tree).
    assert np.abs(out["default"] - out["mujoco"]).max() < 1e-11 * scale


DOCK = """<mujoco><worldbody>
<body name="chaser"><freejoint/><geom type="box" size="0.5 0.5 0.5" mass="100"/></body>
<body name="target" pos="1.2 0.1 0"><freejoint/><geom type="box" size="0.7 0.5 0.5" mass="300"/>
</body></worldbody><equality><weld name="dock" body1="chaser" body2="target"/></equality>
</mujoco>"""


def docked(ask, until):
    """The docked pair, the chaser spinning and pushed, at ``until`` (s); with
    ``ask`` its generalized forces are published."""
    # MuJoCo's soft weld (time constant 0.02 s) needs steps well below it.
    scene = Scene.from_xml_string(DOCK, backend="mujoco", integrator=RK4(max_step=0.002))
    chaser = scene.get_body("chaser")
    chaser.set_attitude_rate([0.0, 0.0, 0.02])
    push = scene.add_force_actuator("push", chaser.get_origin())
    push.force_in_msg.subscribe_to(constant(ForceAtSiteMsg, force_S=[5.0, -2.0, 1.0]))
    if ask:
        assert math.isnan(scene.generalized_forces_out_msg.time)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.1)
    sim.add_model_to_task("dynamics", scene)
    sim.run(until)
    return scene


def test_a_weld_is_a_constraint_force_internal_to_the_vehicle():
    scene = docked(True, 0.5)
    p, M = scene.generalized_forces_out_msg.payload, scene.mass_matrix_out_msg.payload.M
    largest = max(np.abs(getattr(p, k)).max() for k in KINDS)
    total = p.tau_external + p.tau_constraint - p.tau_bias
    assert np.abs(M @ p.qacc - total).max() < 1e-10 * largest
    # The weld pulls the target along: the force rows (world axes on both
    # bodies) are equal and opposite, Newton's third law.
    weld = p.tau_constraint
    assert np.abs(weld[:3]).max() > 1.0
    np.testing.assert_allclose(weld[:3], -weld[6:9], rtol=0, atol=1e-12 * np.abs(weld).max())


@pytest.mark.parametrize("backend", BACKENDS)
def test_asking_for_the_forces_leaves_the_motion_as_it_was(backend):
    # Locks, a Python dynamics-task model (both backends), and on MuJoCo also
    # a weld, whose run goes from the compiled tick loop to the Python one.
    runs = []
    for ask in (False, True):
        scene = loaded_scene(backend)
        if ask:
            assert math.isnan(scene.generalized_forces_out_msg.time)
        sim = Simulation(progress=False)
        sim.add_task("dynamics", 0.1)
        sim.add_model_to_task("dynamics", scene)
        sim.run(1.0)
        runs.append(scene.y.copy())
        if backend == "mujoco":
            runs.append(docked(ask, 1.0).y.copy())
    half = len(runs) // 2
    for before, after in zip(runs[:half], runs[half:]):
        assert before.tolist() == after.tolist()  # to the bit


@pytest.mark.fused
def test_publishing_is_paid_for_only_once_asked_for():
    scene = Scene.from_xml_string(FREE, backend="mujoco", integrator=RK4())
    scene.get_body("bus").set_attitude_rate([1.5, -2.0, 0.7])
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.05)
    sim.add_model_to_task("dynamics", scene)
    sim.initialize()
    assert scene._plan.tick_loop_reason() is None  # the compiled tick loop runs
    msg = scene.generalized_forces_out_msg
    reason = scene._plan.tick_loop_reason()
    assert reason is not None and "generalized_forces_out_msg" in reason
    assert reason in sim.describe()
    assert math.isnan(msg.time)  # not at initialize(): the dynamics task has not run
    sim.run(0.2)
    assert msg.time == 0.2
    assert msg in list(scene.output_messages())
