"""Weld and connect equalities: mbsim's exact rows, the same on both backends."""

import numpy as np
import pytest

from mbsim import RK4, Scene, Simulation
from mbsim.attitude import mrp_to_dcm
from mbsim.messages import ActivationMsg

from mechanics import linear_momentum, momentum_and_energy

BACKENDS = ["mujoco", "pinocchio"]

DOCK = """<mujoco><worldbody>
<body name="chaser" pos="0 0 0"><freejoint/><geom type="box" size="0.5 0.5 0.5" mass="100"/></body>
<body name="target" pos="1.2 0.1 0" euler="0 0 20"><freejoint/>
  <geom type="box" size="0.7 0.5 0.5" pos="0.1 0 0.05" mass="300"/></body>
</worldbody><equality><weld name="dock" body1="chaser" body2="target" active="false"/></equality>
</mujoco>"""


def relative_pose(scene):
    """The target's origin in the chaser's axes (m) and its axes relative to the chaser's."""
    a, b = scene.get_body("chaser").get_origin(), scene.get_body("target").get_origin()
    pa, pb = a.state_out_msg.payload, b.state_out_msg.payload
    C_AN, C_BN = mrp_to_dcm(pa.sigma_BN), mrp_to_dcm(pb.sigma_BN)
    return C_AN @ (pb.r_BN_N - pa.r_BN_N), C_BN @ C_AN.T


def simulation(scene, period=1.0):
    sim = Simulation(progress=False)
    sim.add_task("dynamics", period)
    sim.add_model_to_task("dynamics", scene)
    return sim


def rigid_start(scene, v_A, omega):
    """Both bodies in the rigid motion of the chaser's origin: v + omega x r."""
    chaser, target = scene.get_body("chaser"), scene.get_body("target")
    chaser.set_velocity(v_A)
    chaser.set_attitude_rate(omega)  # omega along z: body and world axes agree at the start
    target.set_velocity(np.asarray(v_A) + np.cross(omega, [1.2, 0.1, 0.0]))
    target.set_attitude_rate(omega)


@pytest.mark.parametrize("backend", BACKENDS)
def test_welded_bodies_move_as_one_rigid_body(backend):
    """A welded pair tumbling at 0.02 rad/s keeps its relative pose to round-off
    over 60 s (MuJoCo's soft weld drifted 1e-6 m here); released, it drifts apart."""
    scene = Scene.from_xml_string(DOCK, backend=backend, integrator=RK4(max_step=0.1))
    rigid_start(scene, [0.1, 0.0, 0.0], np.array([0.0, 0.0, 0.02]))
    switch = ActivationMsg()
    switch.write(time=0.0, active=1.0)
    scene.get_equality("dock").active_in_msg.subscribe_to(switch)
    sim = simulation(scene)
    sim.initialize()
    r0, C0 = relative_pose(scene)
    sim.run(60.0)
    r1, C1 = relative_pose(scene)
    assert scene.get_equality("dock").is_active()
    assert np.linalg.norm(r1 - r0) < 1e-10
    assert np.linalg.norm(C1 @ C0.T - np.eye(3)) < 1e-10
    # Without the weld the same motion is not free rigid motion: the pair drifts apart.
    scene.get_equality("dock").active_in_msg.unsubscribe()
    scene.get_equality("dock").set_active(False)
    sim.run(120.0)
    assert np.linalg.norm(relative_pose(scene)[0] - r0) > 1e-3


@pytest.mark.parametrize("backend", BACKENDS)
def test_capture_is_an_inelastic_impact_that_conserves_momentum(backend):
    """The chaser closes at 1 cm/s with a slight tumble and the weld engages:
    one step later the pair is rigid, and the impact, internal, conserves the
    linear and angular momentum; it then stays rigid."""
    scene = Scene.from_xml_string(DOCK, backend=backend, integrator=RK4(max_step=0.05))
    chaser, target = scene.get_body("chaser"), scene.get_body("target")
    chaser.set_velocity([0.01, 0.002, 0.0])
    chaser.set_attitude_rate([0.0, 0.001, 0.003])
    target.set_attitude_rate([0.002, 0.0, 0.0])
    bodies = [chaser, target]
    sim = simulation(scene, 0.5)
    sim.initialize()
    H0, P0 = momentum_and_energy(scene, bodies)[0], linear_momentum(bodies)
    scene.get_equality("dock").set_active(True)
    sim.run(1.0)
    H1, P1 = momentum_and_energy(scene, bodies)[0], linear_momentum(bodies)
    assert np.linalg.norm(P1 - P0) < 1e-10 * np.linalg.norm(P0)
    assert np.linalg.norm(H1 - H0) < 1e-10 * np.linalg.norm(H0)
    # The offset the first step left (~1e-4 m and rad) decays as exp(-w t), w = 1/s,
    # by relative rates -w e: after 20 s the pair is rigid.
    sim.run(20.0)
    a, b = (body.get_origin().state_out_msg.payload for body in bodies)
    omega_rel = mrp_to_dcm(a.sigma_BN).T @ a.omega_BN_B - mrp_to_dcm(b.sigma_BN).T @ b.omega_BN_B
    assert np.linalg.norm(omega_rel) < 1e-11
    r1, C1 = relative_pose(scene)
    sim.run(30.0)
    r2, C2 = relative_pose(scene)
    assert np.linalg.norm(r2 - r1) < 1e-10 and np.linalg.norm(C2 @ C1.T - np.eye(3)) < 1e-10
    H2, P2 = momentum_and_energy(scene, bodies)[0], linear_momentum(bodies)
    assert np.linalg.norm(H2 - H0) < 1e-10 * np.linalg.norm(H0)
    assert np.linalg.norm(P2 - P0) < 1e-10 * np.linalg.norm(P0)


def four_bar(a=1.0, b=3.0, c=2.0, d=3.0):
    """A planar four-bar (crank a on the world at O, coupler b, rocker c on the
    world at (d, 0)), the crank at 90 deg in the file, closed by a connect."""
    A = np.array([0.0, a])
    # P: on the circle of radius b about A and of radius c about (d, 0), upper branch.
    e = np.array([d, 0.0]) - A
    L = np.linalg.norm(e)
    x = (L**2 + b**2 - c**2) / (2 * L)
    P = A + x * e / L + np.sqrt(b**2 - x**2) * np.array([-e[1], e[0]]) / L
    Q = P - A
    xml = f"""<mujoco><worldbody>
<body name="crank"><joint name="crank" type="hinge" axis="0 0 1"/>
  <geom type="capsule" fromto="0 0 0 0 {a} 0" size="0.05" mass="1"/>
  <body name="coupler" pos="0 {a} 0"><joint name="coupler" type="hinge" axis="0 0 1"/>
    <geom type="capsule" fromto="0 0 0 {Q[0]} {Q[1]} 0" size="0.05" mass="3"/></body></body>
<body name="rocker" pos="{d} 0 0"><joint name="rocker" type="hinge" axis="0 0 1"/>
  <geom type="capsule" fromto="0 0 0 {P[0] - d} {P[1]} 0" size="0.05" mass="2"/></body>
</worldbody><equality><connect body1="coupler" body2="rocker" anchor="{Q[0]} {Q[1]} 0"/>
</equality></mujoco>"""
    return xml, (a, b, c, d), np.arctan2(Q[1], Q[0])


def coupler_angle(theta, a, b, c, d):
    """The coupler's angle (rad, from the x axis) for the crank at ``theta``:
    position analysis, the branch of the file's configuration."""
    A = a * np.array([np.cos(theta), np.sin(theta)])
    e = np.array([d, 0.0]) - A
    L = np.linalg.norm(e)
    x = (L**2 + b**2 - c**2) / (2 * L)
    P = A + x * e / L + np.sqrt(b**2 - x**2) * np.array([-e[1], e[0]]) / L
    return np.arctan2(P[1] - A[1], P[0] - A[0])


def run_four_bar(backend):
    xml, dims, phi0 = four_bar()
    scene = Scene.from_xml_string(xml, backend=backend, integrator=RK4(max_step=0.005))
    crank = scene.get_body("crank").get_scalar_joint("crank")
    coupler = scene.get_body("coupler").get_scalar_joint("coupler")
    crank.set_velocity(2.0)  # the connect's impact at the start takes the rates onto the loop
    # The loop's integration error is taken out at 50/s (1/s by default): 22 % a step.
    scene.constraint_frequency = 50.0
    recs = [crank.state_out_msg.recorder(), coupler.state_out_msg.recorder()]
    sim = simulation(scene, 0.05)
    for rec in recs:
        sim.add_model_to_task("dynamics", rec, priority=-10)
    sim.run(4.0)
    return recs, dims, phi0


def test_four_bar_closed_by_a_connect_follows_its_position_analysis():
    """No gravity: the crank turns (with the rates the loop allows), and at every
    tick the coupler's angle is the closed form for the crank's angle."""
    results = {}
    for backend in BACKENDS:
        (crank, coupler), dims, phi0 = run_four_bar(backend)
        theta = np.pi / 2 + crank.state
        assert np.ptp(theta) > 2.0  # through most of a turn
        phi = phi0 + crank.state + coupler.state
        expected = np.array([coupler_angle(th, *dims) for th in theta])
        assert np.max(np.abs(np.angle(np.exp(1j * (phi - expected))))) < 1e-9
        results[backend] = np.concatenate([crank.state, coupler.state])
    np.testing.assert_allclose(results["mujoco"], results["pinocchio"], rtol=0, atol=1e-9)


def test_unknown_equality_lists_names():
    scene = Scene.from_xml_string(DOCK)
    with pytest.raises(KeyError, match="dock"):
        scene.get_equality("dok")
