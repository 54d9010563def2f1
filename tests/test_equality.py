"""Weld equalities (docking), switchable by message or set_active; MuJoCo backend."""

import numpy as np
import pytest

from mbsim import DOP853, Scene, Simulation
from mbsim.attitude import mrp_to_dcm
from mbsim.messages import ActivationMsg

DOCK = """<mujoco><worldbody>
<body name="chaser" pos="0 0 0"><freejoint/><geom type="box" size="0.5 0.5 0.5" mass="100"/></body>
<body name="target" pos="1.2 0.1 0"><freejoint/>
  <geom type="box" size="0.7 0.5 0.5" mass="300"/></body>
</worldbody><equality><weld name="dock" body1="chaser" body2="target" active="false"/></equality>
</mujoco>"""


def relative_pose(scene):
    a, b = scene.get_body("chaser").get_origin(), scene.get_body("target").get_origin()
    pa, pb = a.state_out_msg.payload, b.state_out_msg.payload
    return mrp_to_dcm(pa.sigma_BN) @ (pb.r_BN_N - pa.r_BN_N), pb.sigma_BN.copy()


def test_welded_bodies_move_as_one_rigid_body():
    scene = Scene.from_xml_string(DOCK, integrator=DOP853(rtol=1e-10, atol=1e-10))
    omega = np.array([0.0, 0.0, 0.02])
    chaser, target = scene.get_body("chaser"), scene.get_body("target")
    # Start in rigid motion about the chaser origin: v_target = v + omega x r.
    chaser.set_velocity([0.1, 0.0, 0.0])
    chaser.set_attitude_rate(omega)
    target.set_velocity(np.array([0.1, 0.0, 0.0]) + np.cross(omega, [1.2, 0.1, 0.0]))
    target.set_attitude_rate(omega)
    switch = ActivationMsg()
    switch.write(time=0.0, active=1.0)
    scene.get_equality("dock").active_in_msg.subscribe_to(switch)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 1.0)
    sim.add_model_to_task("dynamics", scene)
    sim.initialize()
    r0, _ = relative_pose(scene)
    sim.run(60.0)
    r1, _ = relative_pose(scene)
    assert scene.get_equality("dock").is_active()
    assert np.linalg.norm(r1 - r0) < 1e-6
    # Without the weld the same start drifts apart (the target is not on a rigid path
    # once the centripetal force is missing).
    scene.get_equality("dock").active_in_msg.unsubscribe()
    scene.get_equality("dock").set_active(False)
    sim.run(120.0)
    r2, _ = relative_pose(scene)
    assert np.linalg.norm(r2 - r0) > 1e-3


def test_weld_on_pinocchio_names_the_fix():
    scene = Scene.from_xml_string(DOCK, backend="pinocchio")
    with pytest.raises(NotImplementedError, match="dock.*backend='mujoco'"):
        scene.get_equality("dock").set_active(True)


def test_unknown_equality_lists_names():
    scene = Scene.from_xml_string(DOCK)
    with pytest.raises(KeyError, match="dock"):
        scene.get_equality("dok")
