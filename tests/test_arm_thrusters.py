"""The arm-mounted thruster scenario (paper: Listings 8, 9, Figs. 10, 11) and its control models."""

import math

import mujoco
import numpy as np
import pytest

from mbsim import RKF45, Scene, Simulation
from mbsim.attitude import mrp_to_dcm
from mbsim.cli import load_scenario
from mbsim.errors import ConfigurationError
from mbsim.fsw.arm_thruster_control import (
    ArmJointControl,
    ArmThrusterAllocation,
    allocate_wrench,
    arm_kinematics,
    pointing_angles,
)
from mbsim.fsw.messages import CmdForceBodyMsg, CmdTorqueBodyMsg
from mbsim.messages import ScalarJointStateMsg, SingleActuatorMsg, TorqueAtSiteMsg
from mbsim.timeseries import read_parquet

ex = load_scenario("arm_thrusters")
BACKENDS = ["mujoco", "pinocchio"]
QUICK = 60.0  # s, the example's --quick duration


def joints_of(scene):
    return [scene.get_body(n.rsplit("_joint", 1)[0]).get_scalar_joint(n) for n in ex.JOINT_NAMES]


def thrusters_off(scene):
    off = SingleActuatorMsg("thrusters off")
    off.write(input=0.0)
    for k in (1, 2):
        scene.get_single_actuator(f"F_thruster_{k}").actuator_in_msg.subscribe_to(off)
    return off


@pytest.fixture(scope="module")
def geometry():
    return ex.vehicle_geometry(Scene.from_file(ex.MODEL).vehicle)


@pytest.fixture(scope="module")
def quick_runs():
    return {backend: ex.run(backend, QUICK) for backend in BACKENDS}


# -- geometry and kinematics the flight software is given ---------------------------------

def test_vehicle_geometry_matches_the_backend_mass_matrix(geometry):
    scene = Scene.from_file(ex.MODEL)
    M = scene.backend.mass_matrix()  # reference configuration, hub at the origin
    assert geometry["mass"] == pytest.approx(350.0)
    np.testing.assert_allclose(M[:3, :3], 350.0 * np.eye(3), atol=1e-9)
    np.testing.assert_allclose(geometry["r_CB_B"], scene.backend.system_com()[0], atol=1e-12)
    # C coincides with the hub origin, so the rotational block is the inertia about C.
    np.testing.assert_allclose(M[3:6, 3:6], geometry["I_sc_B"], rtol=1e-12, atol=1e-9)
    # A joint's diagonal entry is its subtree's inertia about the axis, the rest held.
    dofs = [j.dof_adr for j in joints_of(scene)]
    np.testing.assert_allclose(np.diag(M)[dofs], geometry["joint_inertia"], rtol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_arm_kinematics_and_pointing_match_the_scene(backend, geometry):
    scene = Scene.from_file(ex.MODEL, backend=backend)
    thrusters_off(scene)
    joints = joints_of(scene)
    tips = [scene.get_body(f"arm_{k}_tip").get_origin() for k in (1, 2)]
    sites = [scene.get_body(f"arm_{k}_tip").get_site(f"thruster_{k}") for k in (1, 2)]
    scene.reset(0.0)
    rng = np.random.default_rng(7)
    for _ in range(20):
        theta = rng.uniform(-1.2, 1.2, 8)
        for joint, value in zip(joints, theta):
            joint.set_position(value)  # hub at the origin, unrotated: N = B
        for k in range(2):
            kin = arm_kinematics(geometry["arms"][k], theta[4 * k : 4 * k + 4])
            np.testing.assert_allclose(kin["r_OB_B"], tips[k].state_out_msg.read().r_BN_N,
                                       atol=1e-14)
            site_x_N = mrp_to_dcm(sites[k].state_out_msg.read().sigma_BN)[0]
            np.testing.assert_allclose(kin["d_B"], -site_x_N, atol=1e-14)  # gear -1: along -x
            assert abs(kin["axis_x_B"] @ kin["axis_y_B"]) < 1e-15
            t3, t4 = pointing_angles(kin["dcm_BA"].T @ kin["d_B"])
            assert (t3, t4) == pytest.approx(tuple(theta[4 * k + 2 : 4 * k + 4]), abs=1e-13)


# -- allocation -----------------------------------------------------------------------

class AllocationBench:
    """The allocation model fed by script-written messages, and an independent FK (MuJoCo)."""

    def __init__(self, geometry):
        self.model = ArmThrusterAllocation(
            geometry["arms"], geometry["r_CB_B"], max_thrust=ex.MAX_THRUST,
            min_thrust=ex.MIN_THRUST, max_cone_angle=ex.CONE)
        self.force, self.torque = CmdForceBodyMsg("F"), CmdTorqueBodyMsg("L")
        self.model.cmd_force_in_msg.subscribe_to(self.force)
        self.model.cmd_torque_in_msg.subscribe_to(self.torque)
        self.theta = [ScalarJointStateMsg(f"theta{i}") for i in range(8)]
        for inp, msg in zip(self.model.joint_in_msgs, self.theta):
            inp.subscribe_to(msg)
        self.model.reset(0.0)
        self.c = geometry["r_CB_B"]
        self.mj = mujoco.MjModel.from_xml_path(str(ex.MODEL))
        self.data = mujoco.MjData(self.mj)

    def allocate(self, F, L, theta, t=0.0):
        self.force.write(force_request_B=F, time=t)
        self.torque.write(torque_request_B=L, time=t)
        for msg, value in zip(self.theta, theta):
            msg.write(state=value, time=t)
        self.model.update(t)
        m = self.model
        T = np.array([float(msg.read().input) for msg in m.thr_force_out_msgs])
        cmd = np.array([float(msg.read().state) for msg in m.joint_cmd_out_msgs])
        return T, cmd, m.hub_torque_out_msg.read().torque_request_B.copy()

    def delivered(self, T, theta_base_measured, cmd):
        """Net force and torque about C of thrusts T along the sites' -x axes (MuJoCo FK).

        The pointing is commanded for the measured base angles, so the arms are
        posed at those base angles with the commanded tip angles.
        """
        q = self.data.qpos
        q[:] = self.mj.qpos0
        pose = cmd.copy()
        pose[[0, 1, 4, 5]] = theta_base_measured
        for name, value in zip(ex.JOINT_NAMES, pose):
            q[self.mj.joint(name).qposadr[0]] = value
        mujoco.mj_kinematics(self.mj, self.data)
        F, L = np.zeros(3), np.zeros(3)
        for k in (1, 2):
            site, tip = self.data.site(f"thruster_{k}"), self.data.body(f"arm_{k}_tip")
            force = T[k - 1] * -site.xmat.reshape(3, 3)[:, 0]
            F += force
            L += np.cross(tip.xpos - self.c, force)  # the thrust line passes through O_k
            # ...which is also the site's moment: the site lies on that line.
            assert np.linalg.norm(np.cross(site.xpos - tip.xpos, force)) < 1e-12
        return F, L


def test_allocation_reproduces_random_requests_with_non_negative_thrusts(geometry):
    """sum T_k d_k = F and sum (O_k - C) x T_k d_k + L_hub = L, to 1e-10.

    d_k are the thrust directions of the commanded joint angles, computed by
    MuJoCo's forward kinematics (independent of the controller's own). The
    error budget is round-off in atan2/asin and two forward kinematics, ~1e-15
    relative on O(1) N and N m: 1e-10 leaves a wide margin while any modelling
    error (a wrong axis, sign or lever) would show at the 1e-2 level.
    """
    bench = AllocationBench(geometry)
    rng = np.random.default_rng(3)
    half_angle = []
    for i in range(200):
        F = rng.normal(size=3) * rng.uniform(0.0, 1.5)
        L = rng.normal(size=3) * rng.uniform(0.0, 0.5)
        theta = rng.uniform(-0.3, 0.3, 8)  # arms off their nominal pose
        T, cmd, L_hub = bench.allocate(F, L, theta, t=0.1 * i)
        assert bench.model.last["scale"] == 1.0  # these requests are within the thrust bound
        assert np.all(T >= ex.MIN_THRUST - 1e-12) and np.all(T <= ex.MAX_THRUST)
        np.testing.assert_array_equal(cmd[[0, 1, 4, 5]], 0.0)  # base joints held at 0
        F_del, L_del = bench.delivered(T, theta[[0, 1, 4, 5]], cmd)
        np.testing.assert_allclose(F_del, F, atol=1e-10)
        np.testing.assert_allclose(L_del + L_hub, L, atol=1e-10)
        # The hub only makes the component along the thrusters' common line.
        kin = [arm_kinematics(geometry["arms"][k], theta[4 * k : 4 * k + 4]) for k in range(2)]
        u = kin[0]["r_OB_B"] - kin[1]["r_OB_B"]
        assert np.linalg.norm(np.cross(L_hub, u)) < 1e-12 * max(1.0, np.linalg.norm(L_hub))
        d = bench.model.last["d_B"]
        u /= np.linalg.norm(u)
        half_angle += [math.degrees(math.acos(d[0] @ -u)), math.degrees(math.acos(d[1] @ u))]
    assert max(half_angle) <= math.degrees(ex.CONE) + 1e-9


def test_allocation_saturates_by_scaling_the_thruster_wrench(geometry):
    bench = AllocationBench(geometry)
    rng = np.random.default_rng(11)
    for i in range(50):
        F = rng.normal(size=3) * 20.0  # far beyond 2 x 5 N
        L = rng.normal(size=3) * 10.0
        theta = rng.uniform(-0.3, 0.3, 8)
        T, cmd, L_hub = bench.allocate(F, L, theta, t=0.1 * i)
        s = bench.model.last["scale"]
        assert 0.0 < s < 1.0
        assert np.all(T > 0.0) and T.max() == pytest.approx(ex.MAX_THRUST, rel=1e-12)
        F_del, L_del = bench.delivered(T, theta[[0, 1, 4, 5]], cmd)
        np.testing.assert_allclose(F_del, s * F, atol=1e-9)
        np.testing.assert_allclose(L_del, s * (L - L_hub), atol=1e-9)


def test_allocate_wrench_rejects_coincident_thrust_centres():
    with pytest.raises(ValueError, match="coincide"):
        allocate_wrench([1, 0, 0], [0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 0, 0],
                        max_thrust=5.0, min_thrust=0.1, max_cone_angle=0.5)


# -- the hub torque actuator and the joint motors' reaction --------------------------------

def joint_control_scene(geometry, backend, cancel, *, base_motors=True):
    """A scene whose joints are driven by ArmJointControl from script-written commands."""
    scene = Scene.from_file(ex.MODEL, backend=backend,
                            integrator=RKF45(rtol=1e-9, atol=1e-11))
    thrusters_off(scene)
    joints = joints_of(scene)
    J = geometry["joint_inertia"]
    ctl = ArmJointControl(geometry["arms"], K_p=J * 4.0, K_d=4.0 * J, cancel_reaction=cancel)
    cmd = [ScalarJointStateMsg(f"cmd{i}") for i in range(8)]
    cmd_dot = [ScalarJointStateMsg(f"cmd_dot{i}") for i in range(8)]
    for i, joint in enumerate(joints):
        cmd[i].write(state=0.0)
        cmd_dot[i].write(state=0.0)
        ctl.joint_cmd_in_msgs[i].subscribe_to(cmd[i])
        ctl.joint_cmd_dot_in_msgs[i].subscribe_to(cmd_dot[i])
        ctl.joint_in_msgs[i].subscribe_to(joint.state_out_msg)
        ctl.joint_dot_in_msgs[i].subscribe_to(joint.state_dot_out_msg)
        if base_motors or "tip" in joint.get_name():
            act = scene.add_joint_single_actuator(f"{joint.get_name()}_act", joint)
            act.actuator_in_msg.subscribe_to(ctl.joint_torque_out_msgs[i])
    hub_origin = scene.get_body("hub").get_origin()
    scene.add_torque_actuator("hub_torque_act", hub_origin).torque_in_msg.subscribe_to(
        ctl.hub_torque_out_msg)
    return scene, ctl, joints, cmd, cmd_dot, hub_origin


@pytest.mark.parametrize("backend", BACKENDS)
def test_hub_torque_cancels_the_base_motors_reaction_exactly(backend, geometry):
    """Motors + hub torque act as if the base motors pushed on the arms from outside.

    Scene A: the eight joint motors and the hub torque actuator, driven by
    ArmJointControl (thrust off, so T_h is the pure cancellation). Scene B: no
    base motors, no hub torque; instead each arm base body receives the pure
    torque u_x a_x + u_y a_y, with the joint axes a from MuJoCo's own
    kinematics (``xaxis``). If the hub torque cancels the base motors'
    reaction on the hub exactly, both scenes have the same accelerations at
    any state (to round-off: 1e-12 relative to the largest).
    """
    rng = np.random.default_rng(5)
    scene_a, ctl, joints_a, cmd, cmd_dot, _ = joint_control_scene(geometry, backend, True)
    scene_b, _, joints_b, _, _, _ = joint_control_scene(geometry, backend, True, base_motors=False)
    for i, name in enumerate(ex.JOINT_NAMES):  # scene B's tip motors: the same torques as A's
        if "tip" in name:
            scene_b.get_actuator(f"{name}_act").actuator_in_msg.subscribe_to(
                ctl.joint_torque_out_msgs[i])
    arm_torque = [TorqueAtSiteMsg(f"arm {k} torque") for k in (1, 2)]
    arm_frames = [scene_b.get_body(f"arm_{k}_base").get_origin() for k in (1, 2)]
    for frame, msg in zip(arm_frames, arm_torque):
        act = scene_b.add_torque_actuator(f"{frame.get_name()}_torque", frame)
        act.torque_in_msg.subscribe_to(msg)
    # Scene B's hub torque actuator must stay idle: relink it to zero.
    zero = TorqueAtSiteMsg("zero")
    zero.write(torque_S=[0.0, 0.0, 0.0])
    scene_b.get_actuator("hub_torque_act").torque_in_msg.subscribe_to(zero)
    mj = mujoco.MjModel.from_xml_path(str(ex.MODEL))
    data = mujoco.MjData(mj)
    for scene in (scene_a, scene_b):
        scene.reset(0.0)
    ctl.reset(0.0)
    for _ in range(5):
        hub_sigma = rng.uniform(-0.3, 0.3, 3)
        theta, rate = rng.uniform(-0.8, 0.8, 8), rng.uniform(-0.3, 0.3, 8)
        for scene, joints in ((scene_a, joints_a), (scene_b, joints_b)):
            hub = scene.get_body("hub")
            hub.set_attitude(hub_sigma)
            hub.set_attitude_rate([0.01, -0.02, 0.015])
            hub.set_velocity([0.1, 0.0, -0.05])
            for joint, q, qd in zip(joints, theta, rate):
                joint.set_position(q)
                joint.set_velocity(qd)
        for i in range(8):
            cmd[i].write(state=rng.uniform(-1, 1))
            cmd_dot[i].write(state=rng.uniform(-0.5, 0.5))
        ctl.update(0.0)  # reads scene A's joint messages
        u = np.array([float(m.read().input) for m in ctl.joint_torque_out_msgs])
        data.qpos[:] = scene_b.q
        mujoco.mj_kinematics(mj, data)
        for k in range(2):
            axes = [data.joint(ex.JOINT_NAMES[4 * k + i]).id for i in (0, 1)]
            tau_N = u[4 * k] * data.xaxis[axes[0]] + u[4 * k + 1] * data.xaxis[axes[1]]
            dcm_AN = mrp_to_dcm(arm_frames[k].state_out_msg.read().sigma_BN)
            arm_torque[k].write(torque_S=dcm_AN @ tau_N)
        ydot_a = scene_a.derivative(0.0, scene_a.y.copy()).copy()
        ydot_b = scene_b.derivative(0.0, scene_b.y.copy()).copy()
        assert np.abs(ydot_a).max() > 1e-3  # the motors do work
        np.testing.assert_allclose(ydot_a, ydot_b, rtol=0, atol=1e-12 * np.abs(ydot_a).max())


ROLL_ANGLE = math.radians(30.0)


def roll_slew(geometry, cancel, backend="mujoco", angle=ROLL_ANGLE, duration=20.0):
    scene, ctl, joints, cmd, _, hub_origin = joint_control_scene(geometry, backend, cancel)
    cmd[0].write(state=angle)  # arm 1 rolls about its boom (= x_B)
    sim = Simulation(progress=False)
    sim.add_task("fsw", 0.1)
    sim.add_model_to_task("fsw", scene, priority=100)
    sim.add_model_to_task("fsw", ctl)
    hub_rec = hub_origin.state_out_msg.recorder()
    roll_rec = joints[0].state_out_msg.recorder()
    for rec in (hub_rec, roll_rec):
        sim.add_model_to_task("fsw", rec, priority=-100)
    sim.run(duration)
    hub_angle = 4.0 * np.arctan(np.linalg.norm(hub_rec.sigma_BN, axis=1))
    return hub_angle, hub_rec, roll_rec


def test_arm_roll_leaves_the_hub_still_only_with_cancellation(geometry):
    """An arm rolled 30 deg about its own axis, thrusters off.

    The arm's CoM lies on the roll axis and the arm is axisymmetric about it,
    so the joint transmits no force and no torque about that axis other than
    the motor's: its reaction is the only thing that can turn the hub. With the
    cancellation the hub must stay still (to integration error); without it,
    angular momentum about x_B is conserved and the hub turns back by
    J_roll / I_xx * 30 deg (J_roll = 0.041 kg m^2 the arm's roll inertia,
    I_xx = 82.2 kg m^2 the vehicle's): 0.0151 deg.
    """
    angle = math.radians(30.0)
    with_c, rec_c, roll_c = roll_slew(geometry, True, angle=angle)
    without, rec_n, roll_n = roll_slew(geometry, False, angle=angle)
    for roll in (roll_c, roll_n):
        assert roll.state[-1] == pytest.approx(angle, abs=1e-6)  # the joint did move
    assert with_c.max() < 1e-10  # rad
    predicted = geometry["joint_inertia"][0] / geometry["I_sc_B"][0, 0] * angle
    assert without[-1] == pytest.approx(predicted, rel=0.01)
    # The hub's counter-rotation is about x_B, opposite to the roll.
    assert rec_n.sigma_BN[-1][0] < 0 and abs(rec_n.sigma_BN[-1][0]) > 0.99 * np.linalg.norm(
        rec_n.sigma_BN[-1])


# -- the scenario -------------------------------------------------------------------------

def ideal_errors(t, geometry):
    """Errors of the designed continuous loops at time t: critically damped, from rest.

    Position: |r| = (1 + w_t t) exp(-w_t t). Attitude (linearised, sigma = theta/4,
    the inertia is diagonal): theta_i = theta_i0 (1 + w_i t) exp(-w_i t) with
    w_i = sqrt(K / (4 I_i)), K = 4 w_a^2 tr[I]/3.
    """
    I = np.diag(geometry["I_sc_B"])
    w = np.sqrt(4.0 * ex.OMEGA_A ** 2 * I.sum() / 3.0 / (4.0 * I))
    theta = ex.ROT_ANGLE * ex.ROT_AXIS * (1 + w * t) * np.exp(-w * t)
    wt = ex.OMEGA_T * t
    return (1 + wt) * math.exp(-wt), math.degrees(np.linalg.norm(theta))


@pytest.mark.parametrize("backend", BACKENDS)
def test_quick_run_converges_as_designed(backend, quick_runs, geometry):
    """60 s: the errors fall 20-fold (1 m -> 5 cm) and 33-fold (10 deg -> 0.3 deg),
    monotonically, close to the designed loops.

    The ideal continuous loops give 4.77 cm and 0.251 deg at 60 s. The real
    loop adds the 10 Hz zero-order hold, the gimbals' lag (joint loops at
    2 rad/s) and arm-hub coupling: a small loss of bandwidth, which at
    w t ~ 5 raises the error by (w t)^2 / (1 + w t) ~ 4.5 times its relative
    size. Bounds: position within +-10 %, attitude within -10 % / +30 %
    (measured +4 % and +19 %).
    """
    r = quick_runs[backend]
    s = r["series"]
    assert r["initial_position_error_m"] == pytest.approx(1.0)
    assert r["initial_attitude_error_deg"] == pytest.approx(10.0)
    pos, att = ideal_errors(QUICK, geometry)
    assert 0.9 * pos < r["final_position_error_m"] < 1.1 * pos
    assert 0.9 * att < r["final_attitude_error_deg"] < 1.3 * att
    # Critically damped loops do not overshoot: the errors never grow.
    position_error, attitude_error = ex.pose_errors(s)
    assert np.all(np.diff(position_error) <= 1e-12)
    assert np.all(np.diff(attitude_error) <= 1e-12)
    # Thrusts stay within [min_thrust, max_thrust]; the joints within the cone.
    assert r["min_thrust_N"] >= ex.MIN_THRUST - 1e-12 and r["max_thrust_N"] <= ex.MAX_THRUST
    assert np.abs(s["theta"]).max() < ex.CONE + math.radians(5.0)
    assert r["derivative_evaluations"] >= 6 * 600  # one RKF45 step per 0.1 s at least


def test_backends_agree(quick_runs):
    """Same integrator and tolerances, backends equal in acceleration to ~1e-12.

    With the same adaptive step sequence (here it is the same, one step per
    interval) the trajectories differ by round-off only (measured 2e-16 m);
    a step sequence that differed slightly would differ by the integration
    error, ~5e-10 m and rad at these tolerances (measured against an
    rtol 1e-10 reference). Bound: 1e-8 m, 1e-8 (MRP), 1e-7 rad on joints
    (their integration error is ~4e-8 rad).
    """
    m, p = quick_runs["mujoco"]["series"], quick_runs["pinocchio"]["series"]
    np.testing.assert_array_equal(m["t"], p["t"])
    np.testing.assert_allclose(m["r_BN_N"], p["r_BN_N"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(m["sigma_BN"], p["sigma_BN"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(m["theta"], p["theta"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(m["T"], p["T"], rtol=0, atol=1e-8)
    n_m = quick_runs["mujoco"]["derivative_evaluations"]
    n_p = quick_runs["pinocchio"]["derivative_evaluations"]
    assert abs(n_m - n_p) <= 0.05 * n_m


def test_full_run_reaches_and_holds_the_goal():
    r = ex.run("mujoco", 600.0)
    assert r["final_position_error_m"] < ex.POS_TOL / 1000
    assert r["final_attitude_error_deg"] < ex.ATT_TOL / 1000
    # Reached, and held to the end, well within the 10 minutes (designed: ~85 s).
    assert r["time_to_position_threshold_s"] < 120.0
    assert r["time_to_attitude_threshold_s"] < 120.0
    assert r["time_to_both_thresholds_s"] == max(r["time_to_position_threshold_s"],
                                                 r["time_to_attitude_threshold_s"])
    assert r["min_thrust_N"] > 0.0


def test_main_writes_data_figures_and_metrics(quick_runs, tmp_path):
    import json

    assert ex.main(["--backend", "pinocchio", "--quick", "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "arm_thrusters.json").read_text())
    for key in ("final_position_error_m", "final_attitude_error_deg",
                "time_to_position_threshold_s", "time_to_attitude_threshold_s",
                "derivative_evaluations", "wall_s", "us_per_evaluation"):
        assert key in metrics
    assert metrics["backend"] == "pinocchio" and metrics["simulated_s"] == QUICK
    for name in ("arm_thrusters_errors.png", "arm_thrusters_actuators.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    # The saved table is the fixture's run of the same scenario, bit for bit.
    saved, expected = read_parquet(tmp_path / "arm_thrusters.parquet"), quick_runs["pinocchio"]
    assert list(saved) == ["t", *ex.SERIES_UNITS]
    for key, values in expected["series"].items():
        np.testing.assert_array_equal(saved[key], values, err_msg=key)
    assert saved["T"].shape == (601, 2) and saved["theta"].shape == (601, 8)


def test_build_parameters_set_the_initial_state():
    v_BN_N, omega_BN_B = [0.01, -0.02, 0.03], [0.001, 0.002, -0.003]
    s = ex.run("mujoco", 0.1, v_BN_N=v_BN_N, omega_BN_B=omega_BN_B)["series"]
    np.testing.assert_array_equal(s["r_BN_N"][0], ex.R0_N)
    np.testing.assert_allclose(s["sigma_BN"][0], ex.SIGMA0, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(s["v_BN_N"][0], v_BN_N)
    np.testing.assert_allclose(s["omega_BN_B"][0], omega_BN_B, rtol=0, atol=1e-15)
    with pytest.raises(ConfigurationError, match="I_sc_B must be a 3 x 3 inertia"):
        ex.build("mujoco", I_sc_B=[1.0, 2.0, 3.0])
