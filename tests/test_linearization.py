"""scene.linearize against closed forms, analytic against finite differences per
joint type, and the backends against each other.

Tolerances: central differences with mbsim's steps err by ~1e-10 relative (the
module docstring of mbsim.linearization), the analytic method only by rounding;
MuJoCo's accelerations round ~100x coarser than pin's ABA on ill-conditioned
trees, which puts its differences at ~1e-8. Closed forms are asserted to 1e-6
of their own scale unless said otherwise.
"""

import numpy as np
import pytest

from mbsim import ConfigurationError, Scene, Simulation
from mbsim.attitude import mrp_to_dcm
from mbsim.effects.gravity import NBodyGravity
from mbsim.effects.gravity_models import MU_EARTH, PointMassGravityModel
from mbsim.errors import UnsupportedFeatureError
from mbsim.messages import (
    ForceAtSiteMsg,
    InertialForceAtSiteMsg,
    SingleActuatorMsg,
    TorqueAtSiteMsg,
)

BACKENDS = ["mujoco", "pinocchio"]
METHODS = ["fd", "analytic"]
INERTIA = (2.0, 3.0, 5.0)  # kg m^2, principal


def skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def initialized(scene, period=1.0):
    sim = Simulation(progress=False)
    sim.add_task("dynamics", period)
    sim.add_model_to_task("dynamics", scene)
    sim.initialize()
    return sim


def rigid_body(backend, n=1):
    bodies = "".join(
        f'<body name="b{i}"><freejoint/><inertial pos="0 0 0" mass="7" '
        f'diaginertia="{" ".join(map(str, INERTIA))}"/></body>' for i in range(n))
    return Scene.from_xml_string(f"<mujoco><worldbody>{bodies}</worldbody></mujoco>",
                                 backend=backend)


def orbit_scene(backend, n=1):
    scene = rigid_body(backend, n)
    gravity = NBodyGravity()
    gravity.add_gravity_source("earth", PointMassGravityModel(mu=MU_EARTH), is_central_body=True)
    for i in range(n):
        gravity.add_gravity_target(f"b{i}", scene.get_body(f"b{i}"))
    scene.add_model_to_dynamics_task(gravity)
    # A circular orbit, r = 7000 km, in a tilted plane.
    R_NO = mrp_to_dcm(np.array([0.1, -0.2, 0.3])).T
    r = 7000e3
    n_orbit = np.sqrt(MU_EARTH / r**3)
    for i in range(n):
        body = scene.get_body(f"b{i}")
        body.set_position(R_NO @ [r, 0, 0])
        body.set_velocity(R_NO @ [0, r * n_orbit, 0])
        body.set_attitude([0.05 * i, 0.1, -0.2])
    initialized(scene)
    return scene, R_NO, r, n_orbit


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", METHODS)
def test_torque_free_body_spinning_about_a_principal_axis(backend, method):
    scene = rigid_body(backend)
    body = scene.get_body("b0")
    Omega = 0.7  # rad/s about body axis 3
    body.set_attitude([0.2, -0.1, 0.3])
    body.set_attitude_rate([0.0, 0.0, Omega])
    initialized(scene)
    plant = scene.linearize(method=method)
    I1, I2, I3 = INERTIA
    w = np.array([0.0, 0.0, Omega])
    A = np.zeros((12, 12))
    A[0:3, 6:9] = np.eye(3)  # dr/dt = v
    A[3:6, 3:6] = -0.5 * skew(w)  # the chart: d theta/dt = omega + theta x omega / 2
    A[3:6, 9:12] = np.eye(3)
    # Euler's equations I dw/dt = -w x I w, linearized at w = Omega e3.
    A[9, 10] = (I2 - I3) / I1 * Omega
    A[10, 9] = (I3 - I1) / I2 * Omega
    np.testing.assert_allclose(plant.A, A, rtol=0, atol=1e-8)
    assert plant.state_names[:6] == ("b0.r_x", "b0.r_y", "b0.r_z",
                                     "b0.theta_x", "b0.theta_y", "b0.theta_z")
    # Off equilibrium, and says so: the attitude turns at Omega.
    assert not plant.at_equilibrium
    np.testing.assert_allclose(plant.f0[3:6], w, atol=1e-15)
    assert "off equilibrium" in plant.describe()


def quat_mul(a, b):
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return np.r_[w1 * w2 - v1 @ v2, w1 * v2 + w2 * v1 + np.cross(v1, v2)]


def quat_log(q):
    """The rotation vector (rad) of a unit quaternion w, x, y, z."""
    v = q[1:]
    s = np.linalg.norm(v)
    return 2 * np.arctan2(s, q[0]) * v / s if s > 0 else np.zeros(3)


def test_the_chart_term_is_what_the_attitude_offset_of_a_spinning_body_does():
    """A spinning body started at attitude q0 exp(d0) is at q0 exp(d0) exp(w t): its
    chart coordinate log(q0^-1 q) = d0 + w t + d0 x w t / 2 + O(t^2) (BCH), which is
    the linear model's d0 + (f0 + A d0) t only with A[theta, theta] = -[w x] / 2 (it
    differs by 3.5e-6 here without it)."""
    scene = rigid_body("pinocchio")
    w = np.array([0.0, 0.0, 0.7])
    scene.get_body("b0").set_attitude_rate(w)
    initialized(scene)
    plant = scene.linearize()
    d0, t = np.array([1e-4, -0.5e-4, 0.3e-4]), 0.1
    x0 = np.r_[np.zeros(3), d0, np.zeros(6)]
    x_lin = x0 + t * (plant.f0 + plant.A @ x0)
    q0 = scene.y[3:7]
    q = quat_mul(quat_mul(q0, np.r_[np.cos(np.linalg.norm(d0) / 2),
                                    np.sin(np.linalg.norm(d0) / 2) * d0 / np.linalg.norm(d0)]),
                 np.r_[np.cos(0.7 * t / 2), 0.0, 0.0, np.sin(0.7 * t / 2)])
    x_true = quat_log(quat_mul(q0 * [1, -1, -1, -1], q))
    np.testing.assert_allclose(x_lin[3:6], x_true, rtol=0, atol=1e-7)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", METHODS)
def test_point_mass_in_circular_orbit_has_the_gravity_gradient(backend, method):
    scene, R_NO, r, n = orbit_scene(backend)
    plant = scene.linearize(method=method)
    G_N = plant.A[6:9, 0:3]  # d a_N / d r_N
    G_radial = R_NO.T @ G_N @ R_NO
    scale = MU_EARTH / r**3
    np.testing.assert_allclose(G_radial, scale * np.diag([2.0, -1.0, -1.0]), rtol=0,
                               atol=1e-6 * scale)
    np.testing.assert_allclose(plant.A[0:3, 6:9], np.eye(3), atol=1e-12)
    # Gravity does not depend on the velocity.
    np.testing.assert_allclose(plant.A[6:9, 6:9], 0.0, atol=1e-6 * scale)


@pytest.mark.parametrize("backend", BACKENDS)
def test_two_bodies_in_one_circular_orbit_move_relatively_as_clohessy_wiltshire(backend):
    scene, R_NO, r, n = orbit_scene(backend, n=2)
    plant = scene.linearize()
    A = plant.A  # tangent: [r0 th0 r1 th1 | v0 om0 v1 om1]
    pos = [np.arange(0, 3), np.arange(6, 9)]
    vel = [np.arange(12, 15), np.arange(18, 21)]
    chief = np.r_[pos[0], vel[0]]
    deputy = np.r_[pos[1], vel[1]]
    A_cc, A_dd, A_dc = A[np.ix_(chief, chief)], A[np.ix_(deputy, deputy)], A[np.ix_(deputy, chief)]
    scale = n * n
    # The bodies' translations do not couple; both see the same gradient at one point,
    # so the relative state d = x_deputy - x_chief obeys d' = A_dd d.
    np.testing.assert_allclose(A_dc, 0.0, atol=1e-9 * scale)
    np.testing.assert_allclose(A_dd, A_cc, atol=1e-9 * scale)
    # Into the Hill frame H (radial, along-track, normal), turning at n about z_H:
    # x_H = C d_r, x_H' = C d_v - w x x_H, with C = R_HN, C' = -[w x] C.
    C, W = R_NO.T, skew([0.0, 0.0, n])
    T = np.block([[C, np.zeros((3, 3))], [-W @ C, C]])
    T_dot = np.block([[-W @ C, np.zeros((3, 3))], [W @ W @ C, -W @ C]])
    A_H = (T @ A_dd + T_dot) @ np.linalg.inv(T)
    A_cw = np.zeros((6, 6))
    A_cw[0:3, 3:6] = np.eye(3)
    A_cw[3:6, 0:3] = np.diag([3 * n * n, 0.0, -n * n])
    A_cw[3, 4], A_cw[4, 3] = 2 * n, -2 * n
    np.testing.assert_allclose(A_H[3:6], A_cw[3:6], rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(A_H[0:3], A_cw[0:3], rtol=0, atol=1e-9)


PENDULUM = """
<mujoco><worldbody><body name="bob" pos="0 0 0">
  <joint name="swing" type="hinge" axis="0 1 0" pos="0 0 0"/>
  <inertial pos="0 0 -0.8" mass="3" diaginertia="0.05 0.04 0.03"/>
  <site name="tip" pos="0 0 -0.8"/>
</body></worldbody></mujoco>"""


def pendulum(backend, g=9.81, theta=0.0):
    scene = Scene.from_xml_string(PENDULUM, backend=backend)
    bob = scene.get_body("bob")
    field = scene.add_inertial_force_actuator("field", bob.get_center_of_mass())
    weight = InertialForceAtSiteMsg("weight")
    weight.write(None, 0.0, force_N=[0.0, 0.0, -3.0 * g])  # a uniform field on the bob
    field.force_in_msg.subscribe_to(weight)
    joint = bob.get_scalar_joint("swing")
    motor = scene.add_joint_single_actuator("motor", joint)
    command = SingleActuatorMsg("command")
    command.write(None, 0.0, input=0.0)
    motor.actuator_in_msg.subscribe_to(command)
    joint.set_position(theta)
    initialized(scene)
    return scene, joint, motor


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", METHODS)
def test_hinge_pendulum_small_angle_frequency(backend, method):
    g, m, L, Iy = 9.81, 3.0, 0.8, 0.04
    scene, joint, motor = pendulum(backend, g)
    plant = scene.linearize([motor], [(joint.state_out_msg, "state")], method=method)
    I_hinge = Iy + m * L * L
    omega = np.sqrt(m * g * L / I_hinge)
    np.testing.assert_allclose(plant.A, [[0.0, 1.0], [-omega**2, 0.0]], rtol=0,
                               atol=1e-8 * omega**2)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(plant.A).imag), [-omega, omega],
                               rtol=1e-8)
    np.testing.assert_allclose(plant.B, [[0.0], [1.0 / I_hinge]], rtol=1e-9)
    np.testing.assert_allclose(plant.C, [[1.0, 0.0]], atol=1e-9)
    np.testing.assert_allclose(plant.D, [[0.0]], atol=1e-12)
    assert plant.at_equilibrium
    assert plant.input_names == ("motor.input",)
    assert plant.output_names == ("swing.state_out_msg.state",)
    # Zero-order hold: the harmonic oscillator's exact flow, and the input's integral.
    dt = 0.3
    d = plant.discretize(dt)
    c, s = np.cos(omega * dt), np.sin(omega * dt)
    np.testing.assert_allclose(d.Ad, [[c, s / omega], [-omega * s, c]], atol=1e-8)
    np.testing.assert_allclose(d.Bd[:, 0], [(1 - c) / omega**2 / I_hinge, s / omega / I_hinge],
                               rtol=1e-8)
    np.testing.assert_allclose(d.cd, 0.0, atol=1e-15)


def test_off_equilibrium_discretization_carries_f0():
    """Held at 0.3 rad the pendulum is not at rest: f0 = [0, c] with c its angular
    acceleration there, and the discrete affine term is the oscillator's response
    to a constant c, [c (1 - cos w dt) / w^2, c sin(w dt) / w]."""
    scene, joint, motor = pendulum("mujoco", theta=0.3)
    plant = scene.linearize([motor])
    assert not plant.at_equilibrium
    assert plant.f0[0] == 0.0 and plant.f0[1] < 0
    omega, c, dt = np.sqrt(-plant.A[1, 0]), plant.f0[1], 0.1
    d = plant.discretize(dt)
    np.testing.assert_allclose(
        d.cd, [c * (1 - np.cos(omega * dt)) / omega**2, c * np.sin(omega * dt) / omega],
        rtol=1e-10)


# -- per joint type: analytic against finite differences, both backends -----------

def chain_xml(jtype, rng):
    """A root (free, or fixed to the world) carrying two bodies on ``jtype`` joints
    (hinges under a free root), anchors off the body origins, full inertias off
    their CoMs, damping and springs on hinges and slides, a site on the last body."""
    def inertial():
        R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        I = (R * rng.uniform(0.5, 1.0, 3)) @ R.T
        full = " ".join(f"{x:.17g}" for x in (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2],
                                               I[1, 2]))
        pos = " ".join(f"{x:.17g}" for x in rng.normal(scale=0.3, size=3))
        return f'<inertial pos="{pos}" mass="{rng.uniform(1, 5):.17g}" fullinertia="{full}"/>'

    kind = "hinge" if jtype == "free" else jtype

    def joint(i):
        pos = " ".join(f"{x:.17g}" for x in rng.normal(scale=0.2, size=3))
        if kind == "ball":
            return f'<joint name="j{i}" type="ball" pos="{pos}"/>'
        axis = " ".join(f"{x:.17g}" for x in rng.normal(size=3))
        return (f'<joint name="j{i}" type="{kind}" axis="{axis}" pos="{pos}" '
                f'damping="{rng.uniform(0.1, 1):.17g}" stiffness="{rng.uniform(0.1, 2):.17g}"/>')

    root = ('<body name="root"><freejoint name="root_free"/>' if jtype == "free"
            else '<body name="root" pos="0 0 0.1">')
    return (f"<mujoco><worldbody>{root}{inertial()}"
            f'<body name="c1" pos="0.3 -0.2 0.4">{joint(1)}{inertial()}'
            f'<body name="c2" pos="0.5 0.1 0">{joint(2)}{inertial()}'
            '<site name="s" pos="0.1 0.2 0.3"/></body></body></body></worldbody></mujoco>')


def chain_scene(xml, backend, wrench):
    scene = Scene.from_xml_string(xml, backend=backend)
    site = scene.get_body("c2").get_site("s")
    ft = scene.add_force_torque_actuator("ft", site)
    force, torque = ForceAtSiteMsg("f"), TorqueAtSiteMsg("m")
    force.write(None, 0.0, force_S=wrench[:3])
    torque.write(None, 0.0, torque_S=wrench[3:])
    ft.force_in_msg.subscribe_to(force)
    ft.torque_in_msg.subscribe_to(torque)
    acts = [ft]
    for name in ("j1", "j2"):
        body = scene.get_body("c1" if name == "j1" else "c2")
        joint_id = scene.vehicle.index("joint", name)
        if scene.vehicle.joints.type[joint_id] in ("hinge", "slide"):
            act = scene.add_joint_single_actuator(f"{name}_motor", body.get_scalar_joint(name))
            cmd = SingleActuatorMsg(f"{name}_cmd")
            cmd.write(None, 0.0, input=0.4)
            act.actuator_in_msg.subscribe_to(cmd)
            acts.append(act)
    initialized(scene)
    return scene, acts


def rel(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max()) if b.size else 0.0


@pytest.mark.parametrize("jtype", ["hinge", "slide", "ball", "free"])
@pytest.mark.parametrize("loaded", [False, True], ids=["no-load", "frame-load"])
def test_analytic_matches_finite_differences_per_joint_type(jtype, loaded):
    rng = np.random.default_rng({"hinge": 1, "slide": 2, "ball": 3, "free": 4}[jtype])
    xml = chain_xml(jtype, rng)
    wrench = rng.normal(size=6) if loaded else np.zeros(6)
    scenes = {be: chain_scene(xml, be, wrench) for be in BACKENDS}
    for _ in range(3):
        y = None
        plants = {}
        for be, (scene, acts) in scenes.items():
            if y is None:
                y = scene.y.copy()
                man = scene.manifold
                dx = rng.normal(size=scene.n_t)
                man.step(scene.y, dx, 1.0, y)
            plants[be] = {m: scene.linearize(acts, [(scene.get_body("c2").get_site(
                "s").state_out_msg, "r_BN_N")], y=y, method=m) for m in METHODS}
        for be in BACKENDS:
            fd, an = plants[be]["fd"], plants[be]["analytic"]
            assert rel(an.A, fd.A) < 1e-7, (be, rel(an.A, fd.A))
            assert rel(an.B, fd.B) < 1e-7, (be, rel(an.B, fd.B))
            np.testing.assert_array_equal(an.C, fd.C)  # the same differences
            # the analytic f0 is the ABA's qacc, the fd one the scene's evaluation
            assert rel(an.f0, fd.f0) < 1e-12, (be, rel(an.f0, fd.f0))
        a, b = plants["pinocchio"]["fd"], plants["mujoco"]["fd"]
        assert rel(a.A, b.A) < 1e-7 and rel(a.B, b.B) < 1e-7 and rel(a.C, b.C) < 1e-7
        # The analytic multibody part is one Pinocchio model, whichever backend:
        # only the load differences (with a frame load) are the backend's.
        assert rel(plants["pinocchio"]["analytic"].A, plants["mujoco"]["analytic"].A) < (
            1e-7 if loaded else 1e-12)


@pytest.mark.parametrize("jtype", ["hinge", "slide", "ball", "free"])
def test_the_compiled_analytic_path_matches_finite_differences(jtype):
    """Joint motors only, no dynamics task: the analytic plant takes its two
    compiled calls around pin's (mbsim.aba_linearization.FastAnalytic), with
    damping, springs and the motors' B exact; it must equal the general path's
    and fd's, and leave the scene's state and messages alone."""
    from mbsim.linearization import Linearizer

    rng = np.random.default_rng({"hinge": 5, "slide": 6, "ball": 7, "free": 8}[jtype])
    xml = chain_xml(jtype, rng)
    for backend in BACKENDS:
        scene, acts = chain_scene(xml, backend, np.zeros(6))
        motors = acts[1:]
        y = scene.y.copy()
        scene.manifold.step(scene.y, rng.normal(size=scene.n_t), 1.0, y)
        fast = Linearizer(scene, motors, method="analytic")
        before = scene.y.copy(), scene.backend.frame_r_N.copy()
        an = fast.linearize(y)
        assert fast._fast is not None
        np.testing.assert_array_equal(scene.y, before[0])
        np.testing.assert_array_equal(scene.backend.frame_r_N, before[1])
        fd = scene.linearize(motors, y=y, method="fd")
        general = scene.linearize(acts, y=y, method="analytic")  # a frame load: the Python path
        assert rel(an.A, fd.A) < 1e-7 and rel(an.B, fd.B) < 1e-7
        assert rel(an.A, general.A) < 1e-12 and rel(an.f0, fd.f0) < 1e-12
        assert an.B.shape == general.B[:, 6:].shape and rel(an.B, general.B[:, 6:]) < 1e-12


@pytest.mark.parametrize("backend", BACKENDS)
def test_analytic_matches_finite_differences_on_a_second_free_body(backend):
    """Seen from the co-moving origin (the first free body) only the second body
    moves: its velocity in the pin model exercises the free joint's v_B terms."""
    scene = rigid_body(backend, n=2)
    force = scene.add_force_torque_actuator("ft", scene.get_body("b1").get_center_of_mass())
    f, m = ForceAtSiteMsg("f"), TorqueAtSiteMsg("m")
    f.write(None, 0.0, force_S=[1.0, -2.0, 0.5])
    m.write(None, 0.0, torque_S=[0.3, 0.1, -0.2])
    force.force_in_msg.subscribe_to(f)
    force.torque_in_msg.subscribe_to(m)
    initialized(scene)
    rng = np.random.default_rng(7)
    y = scene.y.copy()
    scene.manifold.step(scene.y, rng.normal(size=scene.n_t), 1.0, y)
    fd, an = (scene.linearize([force], y=y, method=m) for m in METHODS)
    assert rel(an.A, fd.A) < 1e-8 and rel(an.B, fd.B) < 1e-8


# -- the scene is left as it was; errors name the fix ---------------------------------

def test_a_prepared_analytic_linearizer_follows_changed_mass_properties():
    """The compiled path's private Pinocchio model is synced when the scene's
    mass properties change between calls: the plant after the change is fd's
    at the new masses, not the old one."""
    from mbsim.linearization import Linearizer

    rng = np.random.default_rng(9)
    for backend in BACKENDS:
        scene, acts = chain_scene(chain_xml("free", rng), backend, np.zeros(6))
        fast = Linearizer(scene, acts[1:], method="analytic")
        before = fast.linearize()
        assert fast._fast is not None
        body = scene.get_body("c2")
        mass, com, inertia = scene.backend.body_mass_properties(body.id)
        body.set_mass_properties(2.0 * mass, com + 0.1, 1.5 * inertia)
        after = fast.linearize()
        fd = scene.linearize(acts[1:], method="fd")
        assert rel(after.A, fd.A) < 1e-7 and rel(after.B, fd.B) < 1e-7
        assert rel(before.B, fd.B) > 1e-3  # (the change is seen at all)


def test_linearize_leaves_the_scene_and_its_messages_as_they_were():
    scene, joint, motor = pendulum("mujoco", theta=0.2)
    y, state = scene.y.copy(), joint.state_out_msg.payload.state.copy()
    ydot = scene.ydot.copy()
    other = y.copy()
    other[0] = -0.5
    # Elsewhere, and at the scene's own state (whose evaluation, the last, restores).
    for y_op in (other, None):
        for method in METHODS:
            scene.linearize([motor], y=y_op, method=method)
            np.testing.assert_array_equal(scene.y, y)
            np.testing.assert_array_equal(scene.ydot, ydot)
            np.testing.assert_array_equal(joint.state_out_msg.payload.state, state)
            assert float(motor.actuator_in_msg.read().input) == 0.0


def test_bad_requests_name_the_fix():
    scene, joint, motor = pendulum("mujoco")
    with pytest.raises(ConfigurationError, match="method"):
        scene.linearize(method="autodiff")
    with pytest.raises(ConfigurationError, match="tick-sampled"):
        scene.linearize(outputs=[(scene.com_state_out_msg, "r_CN_N")])
    with pytest.raises(ConfigurationError, match="not an actuator"):
        scene.linearize([joint])
    with pytest.raises(ConfigurationError, match="unit quaternion|layout"):
        scene.linearize(y=np.zeros(5))
    fresh = Scene.from_xml_string(PENDULUM)
    with pytest.raises(ConfigurationError, match="initialize"):
        fresh.linearize()


def test_analytic_refuses_a_locked_joint_and_names_fd():
    scene = Scene.from_xml_string(PENDULUM)
    joint = scene.get_body("bob").get_scalar_joint("swing")
    from mbsim.messages import ScalarJointStateMsg

    lock = ScalarJointStateMsg("lock")
    lock.write(None, 0.0, state=0.0)
    joint.constrained_state_in_msg.subscribe_to(lock)
    initialized(scene)
    with pytest.raises(UnsupportedFeatureError, match="method='fd'"):
        scene.linearize(method="analytic")
    plant = scene.linearize()  # the lock holds the rate: no acceleration at all
    np.testing.assert_allclose(plant.A[1], 0.0, atol=1e-9)


def test_a_saturated_input_is_noted_and_its_column_is_zero():
    xml = PENDULUM.replace("</worldbody>", "</worldbody><actuator><motor name=\"m\" "
                           "joint=\"swing\" ctrllimited=\"true\" ctrlrange=\"-1 1\"/></actuator>")
    scene = Scene.from_xml_string(xml)
    motor = scene.get_single_actuator("m")
    command = SingleActuatorMsg("command")
    command.write(None, 0.0, input=2.0)  # beyond the range: clamped to 1
    motor.actuator_in_msg.subscribe_to(command)
    initialized(scene)
    for method in METHODS:
        plant = scene.linearize([motor], method=method)
        assert any("saturated" in note for note in plant.notes)
        np.testing.assert_allclose(plant.B, 0.0, atol=1e-12)


def test_mbsim_validate_linearization_passes_on_the_reaction_wheel_vehicle(capsys):
    from pathlib import Path

    from mbsim.cli import main

    model = Path(__file__).resolve().parents[1] / "mbsim" / "vehicles" / "reaction_wheels.xml"
    assert main(["validate", str(model), "--linearization", "--samples", "3"]) == 0
    assert "PASSED" in capsys.readouterr().out


def test_analytic_refuses_an_active_connect_equality():
    xml = PENDULUM.replace("</worldbody>", '</worldbody><equality><connect name="pin" '
                           'body1="bob" anchor="0 0 -0.8"/></equality>')
    scene = Scene.from_xml_string(xml, backend="mujoco")
    initialized(scene)
    with pytest.raises(UnsupportedFeatureError, match="connect equality 'pin'"):
        scene.linearize(method="analytic")
    scene.get_equality("pin").set_active(False)
    assert scene.linearize(method="analytic").A.shape == (2, 2)
