"""Multibody backends: cross-validation, MuJoCo references, mass properties, errors."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mbsim.backends import get_backend_class
from mbsim.errors import ConfigurationError, UnknownNameError, VehicleFileError
from mbsim.validate import describe_model, format_report, random_state, validate_model
from mbsim.vehicle import load_mjcf, load_vehicle

from trees import random_tree_xml

MODELS = Path(__file__).resolve().parents[1] / "mbsim" / "vehicles"
PAPER = ["arm_thrusters.xml", "branching_panels.xml", "reaction_wheels.xml"]
BACKENDS = ["mujoco", "pinocchio"]
TREES = [  # (seed, keyword arguments of random_tree_xml)
    (0, {}),
    (1, {"free_root": False}),
    (2, {"n_roots": 2}),
    (3, {"free_root": False, "n_roots": 3}),
]


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


@pytest.fixture(scope="module")
def tree_files(tmp_path_factory) -> dict[int, Path]:
    folder = tmp_path_factory.mktemp("trees")
    files = {}
    for seed, kwargs in TREES:
        files[seed] = folder / f"tree{seed}.xml"
        files[seed].write_text(random_tree_xml(60, seed, **kwargs))
    return files


def vehicle_files(tree_files) -> list[Path]:
    return [MODELS / f for f in PAPER] + [tree_files[0], tree_files[2]]


def mujoco_reference(m: mujoco.MjModel) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The vehicle's tree and armature only, set up independently of the backend."""
    m = copy.deepcopy(m)
    m.opt.gravity[:] = 0
    D = mujoco.mjtDisableBit
    m.opt.disableflags |= int(
        D.mjDSBL_CONSTRAINT | D.mjDSBL_SPRING | D.mjDSBL_DAMPER | D.mjDSBL_ACTUATION)
    return m, mujoco.MjData(m)


def site_frames(vehicle):
    return vehicle.sites.body, vehicle.sites.pos, vehicle.sites.quat


# -- cross-validation -----------------------------------------------------------


@pytest.mark.parametrize("name", PAPER)
def test_validate_paper_models(name):
    result = validate_model(MODELS / name, samples=20)
    assert result["passed"], format_report(result)
    assert result["samples"] == 20 and result["model"].endswith(name)


@pytest.mark.parametrize("seed", [s for s, _ in TREES])
def test_validate_random_trees(tree_files, seed):
    result = validate_model(tree_files[seed], samples=10, seed=seed)
    assert result["nbody"] > 50
    assert result["passed"], format_report(result)


def test_format_report_and_describe():
    result = validate_model(MODELS / "arm_thrusters.xml", samples=2)
    report = format_report(result)
    assert "rel err qacc" in report and "PASSED" in report
    text = describe_model(MODELS / "arm_thrusters.xml")
    for word in ("arm_1_tip", "arm_1_base_joint_x", "hinge", "thruster_1", "F_thruster_1", "330"):
        assert word in text


def test_info_says_what_gravity_mbsim_applies(tmp_path):
    text = describe_model(MODELS / "arm_thrusters.xml")  # the file writes no gravity
    assert "-9.81" not in text
    assert ("gravity: none applied by mbsim (add mbsim.effects.NBodyGravity to the "
            "scene's dynamics task)") in text
    path = tmp_path / "g.xml"
    path.write_text('<mujoco><option gravity="0 0 -3.7"/><worldbody/></mujoco>')
    assert ('gravity: none applied by mbsim (add mbsim.effects.NBodyGravity to the '
            'scene\'s dynamics task); the file\'s <option gravity="0 0 -3.7"> is ignored'
            ) in describe_model(path)


# -- against MuJoCo's own computations --------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_qacc_matches_mj_forward(tree_files, backend):
    rng = np.random.default_rng(1)
    for path in vehicle_files(tree_files):
        vehicle = load_vehicle(path)
        m, d = mujoco_reference(vehicle.mj_model)
        be = get_backend_class(backend)(vehicle)
        for _ in range(5):
            q, v = random_state(vehicle, rng)
            tau = rng.normal(size=vehicle.nv)
            d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, v, tau
            mujoco.mj_forward(m, d)
            be.set_state(q, v)
            be.forward_kinematics()
            qacc = be.forward_dynamics(tau, np.zeros((0, 6)))
            assert rel(qacc, d.qacc) < 1e-10, path.name


@pytest.mark.parametrize("backend", BACKENDS)
def test_site_wrench_equals_mj_applyFT(tree_files, backend):
    rng = np.random.default_rng(2)
    for path in [MODELS / "arm_thrusters.xml", tree_files[0]]:
        vehicle = load_vehicle(path)
        m, d = mujoco_reference(vehicle.mj_model)
        be = get_backend_class(backend)(vehicle)
        be.set_frames(*site_frames(vehicle))
        assert np.abs(vehicle.sites.pos - vehicle.bodies.com[vehicle.sites.body]).max() > 0.01
        for _ in range(3):
            q, v = random_state(vehicle, rng)
            tau = rng.normal(size=vehicle.nv)
            wrench = np.zeros((vehicle.sites.body.size, 6))
            i = rng.integers(len(wrench))
            wrench[i] = rng.normal(size=6) * 10
            d.qpos[:], d.qvel[:] = q, v
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            qfrc = np.zeros(vehicle.nv)
            mujoco.mj_applyFT(m, d, wrench[i, :3], wrench[i, 3:], d.site_xpos[i],
                              vehicle.sites.body[i], qfrc)
            d.qfrc_applied[:] = tau + qfrc
            mujoco.mj_forward(m, d)
            be.set_state(q, v)
            be.forward_kinematics()
            assert rel(be.forward_dynamics(tau, wrench), d.qacc) < 1e-10, path.name


@pytest.mark.parametrize("backend", BACKENDS)
def test_frame_kinematics_match_mujoco_sites(tree_files, backend):
    vehicle = load_vehicle(tree_files[2])
    m, d = mujoco_reference(vehicle.mj_model)
    be = get_backend_class(backend)(vehicle)
    be.set_frames(*site_frames(vehicle))
    buffers = [be.frame_r_N, be.frame_dcm_NF, be.frame_v_N, be.frame_omega_F]
    q, v = random_state(vehicle, np.random.default_rng(3))
    d.qpos[:], d.qvel[:] = q, v
    mujoco.mj_forward(m, d)
    be.set_state(q, v)
    be.forward_kinematics()
    live = [be.frame_r_N, be.frame_dcm_NF, be.frame_v_N, be.frame_omega_F]
    assert all(a is b for a, b in zip(buffers, live))
    np.testing.assert_allclose(be.frame_r_N, d.site_xpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(be.frame_dcm_NF, d.site_xmat.reshape(-1, 3, 3), rtol=0, atol=1e-12)
    twist = np.zeros(6)
    for i in range(len(d.site_xpos)):
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, i, twist, 0)
        np.testing.assert_allclose(be.frame_v_N[i], twist[3:], rtol=0, atol=1e-12)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, i, twist, 1)
        np.testing.assert_allclose(be.frame_omega_F[i], twist[:3], rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_mass_matrix_and_bias_satisfy_equation_of_motion(tree_files, backend):
    rng = np.random.default_rng(4)
    for path in vehicle_files(tree_files):
        vehicle = load_vehicle(path)
        be = get_backend_class(backend)(vehicle)
        q, v = random_state(vehicle, rng)
        tau = rng.normal(size=vehicle.nv)
        be.set_state(q, v)
        be.forward_kinematics()
        qacc = be.forward_dynamics(tau, np.zeros((0, 6))).copy()
        M = be.mass_matrix()
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
        residual = M @ qacc + be.bias_forces() - tau
        scale = max(1.0, np.abs(M).max() * np.abs(qacc).max())
        assert np.abs(residual).max() < 1e-9 * scale, path.name


def test_backend_does_not_modify_the_vehicle_model():
    vehicle = load_vehicle(MODELS / "arm_thrusters.xml")
    flags, gravity = vehicle.mj_model.opt.disableflags, vehicle.mj_model.opt.gravity.copy()
    be = get_backend_class("mujoco")(vehicle)
    be.set_body_mass_properties(1, 100.0, np.zeros(3), np.eye(3) * 50)
    assert vehicle.mj_model.opt.disableflags == flags
    np.testing.assert_array_equal(vehicle.mj_model.opt.gravity, gravity)
    assert vehicle.mj_model.body_mass[1] == 330.0 and be.model.body_mass[1] == 100.0


# -- mass properties ------------------------------------------------------------------

SINGLE_BODY = """<mujoco><worldbody><body name="box" pos="1 2 3">
<freejoint/><inertial pos="0.3 -0.2 0.5" mass="7" fullinertia="3 4 5 0.3 -0.2 0.4"/>
<site name="tip" pos="1 0.5 -0.3" quat="0.9 0.1 0.3 -0.2"/></body></worldbody></mujoco>"""


@pytest.mark.parametrize("backend", BACKENDS)
def test_doubling_mass_and_inertia_halves_accelerations(backend):
    vehicle = load_vehicle(SINGLE_BODY, is_string=True)
    be = get_backend_class(backend)(vehicle)
    be.set_frames(*site_frames(vehicle))
    rng = np.random.default_rng(5)
    q, _ = random_state(vehicle, rng)
    tau, wrench = rng.normal(size=6), rng.normal(size=(1, 6))
    be.set_state(q, np.zeros(6))
    be.forward_kinematics()
    before = be.forward_dynamics(tau, wrench).copy()
    mass, com, inertia = be.body_mass_properties(1)
    be.set_body_mass_properties(1, 2 * mass, com, 2 * inertia)
    be.forward_kinematics()
    after = be.forward_dynamics(tau, wrench)
    assert np.abs(after - before / 2).max() < 1e-12 * np.abs(before).max()
    assert be.total_mass() == pytest.approx(14.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_mass_change_keeps_state_and_matches_recompiled_model(tree_files, backend):
    vehicle = load_vehicle(tree_files[0])
    be = get_backend_class(backend)(vehicle)
    be.set_frames(*site_frames(vehicle))
    rng = np.random.default_rng(6)
    q, v = random_state(vehicle, rng)
    tau = rng.normal(size=vehicle.nv)
    be.set_state(q, v)
    be.forward_kinematics()
    r, twist = be.frame_r_N.copy(), be.frame_v_N.copy()

    body = 7
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    inertia = R @ np.diag([2.0, 3.0, 4.0]) @ R.T
    com = np.array([0.4, -0.1, 0.3])
    be.set_body_mass_properties(body, 12.0, com, inertia)
    np.testing.assert_array_equal(be.frame_r_N, r)
    # MuJoCo's velocities are referenced to the (moved) subtree CoM: rounding differs
    np.testing.assert_allclose(be.frame_v_N, twist, rtol=0, atol=1e-13)
    if backend == "mujoco":
        np.testing.assert_array_equal(be.data.qpos, q)
        np.testing.assert_array_equal(be.data.qvel, v)
    mass_out, com_out, inertia_out = be.body_mass_properties(body)
    assert mass_out == 12.0
    np.testing.assert_allclose(com_out, com, atol=1e-15)
    np.testing.assert_allclose(inertia_out, inertia, atol=1e-14)

    spec = mujoco.MjSpec.from_file(str(tree_files[0]))
    target = spec.body(vehicle.bodies.names[body])
    target.explicitinertial = True
    target.mass, target.ipos = 12.0, com
    target.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2],
                          inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    m, d = mujoco_reference(spec.compile())
    d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, v, tau
    mujoco.mj_forward(m, d)
    be.forward_kinematics()
    assert rel(be.forward_dynamics(tau, np.zeros((len(r), 6))), d.qacc) < 1e-10


@pytest.mark.parametrize(
    "mass, inertia, message",
    [
        (-1.0, np.eye(3), "mass"),
        (1.0, [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], "symmetric"),
        (1.0, np.diag([1.0, -1.0, 1.0]), "positive definite"),
        (1.0, np.diag([1.0, 1.0, 3.0]), "triangle"),
    ],
)
def test_invalid_mass_properties_name_the_body(mass, inertia, message):
    be = get_backend_class("mujoco")(load_vehicle(MODELS / "reaction_wheels.xml"))
    with pytest.raises(ValueError, match=f"'rw2'.*{message}"):
        be.set_body_mass_properties(3, mass, np.zeros(3), inertia)
    with pytest.raises(ValueError, match="movable body"):
        be.set_body_mass_properties(0, 1.0, np.zeros(3), np.eye(3))


# -- vehicle descriptions and errors ----------------------------------------------------


def test_vehicle_tables():
    vehicle = load_vehicle(MODELS / "branching_panels.xml")
    m = vehicle.mj_model
    assert vehicle.bodies.names[:3] == ("world", "hub", "panel_10")
    assert vehicle.bodies.mass[1] == pytest.approx(21600.0)
    np.testing.assert_allclose(vehicle.joints.range[1], [0, np.pi / 2])  # degrees in the file
    assert vehicle.joints.type[0] == "free" and vehicle.joints.limited[1]
    for b in range(m.nbody):
        np.testing.assert_allclose(
            np.linalg.eigvalsh(vehicle.bodies.inertia[b]), np.sort(m.body_inertia[b]))
    with pytest.raises(UnknownNameError, match="panel_10"):
        vehicle.index("body", "panel10")
    assert "panel_10" in vehicle.names_close_to("body", "panel10")
    assert not m.body_simple.any()  # so that mass properties can change at runtime


def test_unknown_backend_lists_available_names():
    with pytest.raises(ValueError, match="mujoco.*pinocchio"):
        get_backend_class("bullet")
    assert get_backend_class("pin") is get_backend_class("pinocchio")
    assert get_backend_class("pinocchio").name == "pinocchio"


def test_backend_errors_are_mbsim_errors_naming_the_culprit():
    with pytest.raises(ConfigurationError, match="'bullet'.*pass one of: mujoco, pinocchio"):
        get_backend_class("bullet")
    be = get_backend_class("mujoco")(load_vehicle(MODELS / "reaction_wheels.xml"))
    with pytest.raises(ConfigurationError, match=r"frame 1: body id 9 not in \[0, 5\)"):
        be.set_frames([1, 9], np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))
    with pytest.raises(ConfigurationError, match="frame 0: quaternion .* norm 1"):
        be.set_frames([1], np.zeros((1, 3)), np.zeros((1, 4)))
    be.model.body_simple[2] = 1  # as MuJoCo compiles some bodies when not loaded by mbsim
    with pytest.raises(ConfigurationError, match="'rw1' was compiled as 'simple'.*load_mjcf"):
        be.set_body_mass_properties(2, 1.0, np.zeros(3), np.eye(3))


def test_pinocchio_is_imported_only_when_selected():
    code = (
        "import sys\nfrom mbsim.backends import get_backend_class\n"
        "get_backend_class('mujoco')\nprint('pinocchio' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_malformed_xml_error_names_file_and_line(tmp_path):
    path = tmp_path / "bad.xml"
    path.write_text("<mujoco>\n<worldbody>\n<body><geom size='1' colour='red'/></body>\n"
                    "</worldbody>\n</mujoco>\n")
    with pytest.raises(VehicleFileError, match="line 3") as err:
        load_mjcf(path)
    assert str(path) in str(err.value)
    with pytest.raises(VehicleFileError, match="line 3"):
        load_mjcf(path.read_text(), is_string=True)
    with pytest.raises(VehicleFileError):
        load_mjcf("", is_string=True)


def test_missing_file_error_names_the_path(tmp_path):
    path = tmp_path / "nowhere" / "vehicle.xml"
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_vehicle(path)


@pytest.mark.parametrize("seed", [1, 4, 7])
def test_frame_jacobians_agree_with_frame_velocities_and_between_backends(seed):
    """On random trees (hinge, slide, ball, two-joint and welded bodies, free
    roots): J v is each frame's velocity and angular velocity, the bias is their
    rate at qacc = 0 (central differences along q' = v, O(eps^2) ~ 1e-9), and
    the backends agree to round-off."""
    from mbsim.integrators import Manifold
    from mbsim.validate import _test_frames
    from mbsim.vehicle import joint_layout

    vehicle = load_vehicle(random_tree_xml(6, seed), is_string=True)
    nq, nv = vehicle.nq, vehicle.nv
    jl = joint_layout(vehicle)
    manifold = Manifold.of(nq + nv, 2 * nv, jl.eu_y, jl.eu_t, jl.rot_q, jl.rot_v)
    q, v = random_state(vehicle, np.random.default_rng(seed))
    frames = _test_frames(vehicle)
    nf = len(frames[0])

    def velocities(be, q_):
        be.set_state(q_, v)
        be.forward_kinematics()
        omega_N = np.einsum("fij,fj->fi", be.frame_dcm_NF, be.frame_omega_F)
        return np.concatenate([be.frame_v_N, omega_N], axis=1)

    results = []
    for name in ("mujoco", "pinocchio"):
        be = get_backend_class(name)(vehicle)
        be.set_frames(*frames)
        moving = velocities(be, q)
        jac, bias = np.zeros((nf, 6, nv)), np.zeros((nf, 6))
        be.frame_jacobians(np.arange(nf), jac, bias)
        np.testing.assert_allclose(np.einsum("fkn,n->fk", jac, v), moving, rtol=0, atol=1e-12)
        eps, shifted = 1e-6, []
        for h in (eps, -eps):
            y = np.zeros(nq + nv)
            manifold.step(np.concatenate([q, v]), np.concatenate([v, np.zeros(nv)]), h, y)
            shifted.append(velocities(be, y[:nq]))
        scale = np.abs(bias).max()
        np.testing.assert_allclose(bias, (shifted[0] - shifted[1]) / (2 * eps),
                                   rtol=0, atol=1e-8 * max(scale, 1.0))
        results.append((jac, bias))
    np.testing.assert_allclose(results[0][0], results[1][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(results[0][1], results[1][1], rtol=0, atol=1e-11 * scale)
