"""Two spacecraft in one scene: composed vehicle files, and the docking scenario."""

import math

import numpy as np
import pytest

from mbsim import Scene, Simulation
from mbsim.composition import SiteEquality
from mbsim.errors import VehicleFileError
from mbsim.messages import InertialForceAtSiteMsg
from mbsim.scenarios import docking

from mechanics import linear_momentum

BACKENDS = ["mujoco", "pinocchio"]
PARTS = [(docking.CHASER, "chaser/"), (docking.TARGET, "target/")]

BOTH_IN_ONE_FILE = """<mujoco><worldbody>
<body name="chaser/bus" pos="-10.6 0.3 0.1" euler="0 0 3"><freejoint/>
  <geom type="box" size="0.6 0.5 0.5" mass="500"/>
  <geom type="cylinder" pos="0.65 0 0" euler="0 90 0" size="0.12 0.05" mass="5"/>
  <site name="chaser/port" pos="0.7 0 0"/></body>
<body name="target/bus" pos="1.0 0 0"><freejoint/>
  <geom type="box" size="1.0 0.9 0.9" mass="2000"/>
  <geom type="cylinder" pos="-1.05 0 0" euler="0 90 0" size="0.2 0.05" mass="5"/>
  <site name="target/port" pos="-1.1 0 0"/></body>
</worldbody></mujoco>"""


def coasting(scene, until=20.0):
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 1.0)
    sim.add_model_to_task("dynamics", scene)
    sim.run(until)
    return np.concatenate([scene.q, scene.v])


@pytest.mark.parametrize("backend", BACKENDS)
def test_two_composed_files_are_the_two_vehicles_in_one_file(backend):
    """Tumbling and drifting, the composed scene's state equals that of one file
    holding both vehicles under the same names."""
    states = []
    for scene in (Scene.from_files(PARTS, backend=backend),
                  Scene.from_xml_string(BOTH_IN_ONE_FILE, backend=backend)):
        scene.get_body("chaser/bus").set_attitude_rate([0.01, -0.02, 0.03])
        scene.get_body("target/bus").set_velocity([0.0, 0.01, 0.0])
        states.append(coasting(scene))
    np.testing.assert_allclose(states[0], states[1], rtol=0, atol=1e-12)


def test_default_prefixes_are_the_file_stems():
    scene = Scene.from_files([docking.CHASER, docking.TARGET])
    assert scene.get_body("docking_chaser/bus") and scene.get_body("docking_target/bus")


def test_composition_errors_name_the_problem(tmp_path):
    with pytest.raises(VehicleFileError, match="repeat"):
        Scene.from_files([(docking.CHASER, "a/"), (docking.TARGET, "a/")])
    with pytest.raises(VehicleFileError, match="not found"):
        Scene.from_files([docking.CHASER, tmp_path / "missing.xml"])
    with pytest.raises(VehicleFileError, match="no_such_site"):
        Scene.from_files(PARTS, equalities=[
            SiteEquality("d", "weld", "chaser/port", "no_such_site")])


def test_each_vehicle_has_its_own_frame_outputs():
    scene = Scene.from_files(PARTS)
    a = scene.get_body("chaser/bus").get_origin().state_out_msg
    b = scene.get_body("target/bus").get_origin().state_out_msg
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 1.0)
    sim.add_model_to_task("dynamics", scene)
    sim.initialize()
    np.testing.assert_allclose(a.payload.r_BN_N, [-10.6, 0.3, 0.1], atol=1e-15)
    np.testing.assert_allclose(b.payload.r_BN_N, [1.0, 0.0, 0.0], atol=1e-15)


@pytest.fixture(scope="module")
def short_dockings():
    """The scenario from 0.3 m in front of the port, 70 s, on both backends."""
    return {backend: docking.run(backend, 70.0, r_chaser_N=(-1.1, 0.01, -0.005),
                                 yaw_chaser=math.radians(2.0)) for backend in BACKENDS}


def test_the_chaser_docks_and_the_pair_is_rigid(short_dockings):
    for result in short_dockings.values():
        assert result["captured"] and result["capture_time_s"] < 45.0
        s = result["series"]
        after = s["t"] > result["capture_time_s"] + 15.0  # the capture offset decays at 1/s
        assert np.max(np.linalg.norm(s["r_PT_T"][after], axis=1)) < 1e-6
        assert np.max(np.linalg.norm(s["v_PT_T"][after], axis=1)) < 1e-6
        assert np.all(s["F_N"][s["latched"] > 0] == 0.0)  # no thrust once latched
        assert result["final_distance_m"] < 1e-10 and result["final_angle_rad"] < 1e-10


def test_docking_backends_agree(short_dockings):
    a, b = (short_dockings[k]["series"] for k in BACKENDS)
    captures = [short_dockings[k]["capture_time_s"] for k in BACKENDS]
    assert captures[0] == captures[1]
    np.testing.assert_allclose(a["r_PT_T"], b["r_PT_T"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_capture_conserves_the_momentum(backend):
    """Coasting into the port at 1 cm/s (no thrust): the weld's capture is internal."""
    setup = docking.build(backend, r_chaser_N=(-0.1 - 0.7 - 0.005, 0.0, 0.0),
                          yaw_chaser=0.0, v_chaser_N=(0.01, 0.0, 0.0))
    sim, scene = setup["sim"], setup["scene"]
    idle = InertialForceAtSiteMsg()
    idle.write(time=0.0, force_N=np.zeros(3))
    scene.get_actuator("thrust").force_in_msg.subscribe_to(idle)  # coasting
    sim.initialize()
    bodies = [scene.get_body("chaser/bus"), scene.get_body("target/bus")]
    P0 = linear_momentum(bodies)
    sim.run(3.0)
    assert setup["latch"].capture_time < 1.0
    np.testing.assert_allclose(linear_momentum(bodies), P0, rtol=1e-10, atol=0)
