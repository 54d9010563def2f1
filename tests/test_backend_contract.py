"""The backend contract: a backend that implements only the numbered service
items of :class:`mbsim.backends.base.MultibodyBackend` (no fused scene) runs
the paper's reaction-wheel scenario as the MuJoCo backend's fused path does;
the fused scenes of the MuJoCo and Pinocchio backends declare what they offer."""

from __future__ import annotations

import mujoco
import numba
import numpy as np
import pytest

import mbsim.compiled as compiled
from mbsim import MassPropertiesMsg, MassPropertiesRateMsg, backends
from mbsim.backends.base import MultibodyBackend
from mbsim.backends.fused import FusedScene, PropagatesRk, Publishes, RunsTicks
from mbsim.backends.mujoco_backend import (
    MujocoBackend,
    set_body_inertia,
    smooth_dynamics_model,
)
from mbsim.scenarios import rw_attitude_control as rw
from mbsim.validate import random_state
from mbsim.vehicle import load_vehicle

MODELS = rw.MODEL.parent

_STAGE_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)


class ServiceOnlyBackend(MultibodyBackend):
    """Contract items 1-9 on MuJoCo's Python API; item 10 (compiled kernels) is
    skipped: this backend shows what the contract computes, not its speed, and
    ``compiled_scene`` is the base class's (no fused path).

    Frame wrenches go through ``xfrc_applied`` at the body CoM, as in the MuJoCo
    backend's kernels. ``mj_applyFT`` at the frame origin is as correct but
    rounds differently, and the reaction-wheel scenario amplifies round-off: a
    1-ulp change of the initial body rate moves the wheel torques by up to
    2.4e-12 of their peak after 60 s (MuJoCo backend alone), the same as that
    route's 3.2e-12, so a 1e-12 comparison needs the same rounding.
    """

    name = "service_only"

    def _build(self) -> None:
        self.model = smooth_dynamics_model(self.vehicle.mj_model)
        self.data = mujoco.MjData(self.model)
        self._qacc = np.zeros(self.nv)

    def _frames_changed(self) -> None:
        self._frame_root = self.vehicle.bodies.root[self.frame_body]

    def _mass_properties_changed(self, body_id: int) -> None:
        b = body_id
        set_body_inertia(self.model, self.data, b, self.body_mass[b], self.body_com_B[b],
                         self.body_inertia_C_B[b])
        self.forward_kinematics()

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        self.data.qpos[:] = q
        self.data.qvel[:] = v

    def forward_kinematics(self) -> None:
        m, d, b = self.model, self.data, self.frame_body
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        R = d.xmat.reshape(-1, 3, 3)[b]
        self.frame_r_N[:] = d.xpos[b] + np.einsum("fij,fj->fi", R, self.frame_pos_F_B)
        self.frame_dcm_NF[:] = R @ self.frame_dcm_BF
        # cvel = [omega, v] in world axes, v that of the point subtree_com[root].
        omega_N = d.cvel[b, :3]
        arm = self.frame_r_N - d.subtree_com[self._frame_root]
        self.frame_v_N[:] = d.cvel[b, 3:] + np.cross(omega_N, arm)
        self.frame_omega_F[:] = np.einsum("fki,fk->fi", self.frame_dcm_NF, omega_N)

    def forward_dynamics(self, tau: np.ndarray, frame_wrench_N: np.ndarray) -> np.ndarray:
        m, d = self.model, self.data
        # [f, t] at the frame origin r is [f, t + (r - xipos) x f] at the CoM.
        arm = self.frame_r_N - d.xipos[self.frame_body]
        force = frame_wrench_N[:, :3]
        torque = frame_wrench_N[:, 3:] + np.cross(arm, force)
        d.xfrc_applied[:] = 0.0
        np.add.at(d.xfrc_applied, self.frame_body, np.hstack([force, torque]))
        d.qfrc_applied[:] = tau
        mujoco.mj_forwardSkip(m, d, _STAGE_VEL, 1)  # positions and velocities are current
        self._qacc[:] = d.qacc
        return self._qacc

    def mass_matrix(self, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty((self.nv, self.nv))
        mujoco.mj_fullM(self.model, self.data, out)
        return out

    def solve_mass_matrix(self, rhs: np.ndarray) -> np.ndarray:
        rhs = np.ascontiguousarray(rhs, dtype=float).reshape(-1, self.nv)
        out = np.empty_like(rhs)
        mujoco.mj_solveM(self.model, self.data, out, rhs)
        return out

    def bias_forces(self) -> np.ndarray:
        return self.data.qfrc_bias.copy()

    def system_com(self) -> tuple[np.ndarray, np.ndarray]:
        mujoco.mj_subtreeVel(self.model, self.data)
        return self.data.subtree_com[0].copy(), self.data.subtree_linvel[0].copy()


@pytest.fixture
def service_only(monkeypatch: pytest.MonkeyPatch) -> str:
    """The registry name of :class:`ServiceOnlyBackend`, registered for one test."""
    monkeypatch.setitem(backends._REGISTRY, ServiceOnlyBackend.name,
                        (__name__, ServiceOnlyBackend.__name__))
    return ServiceOnlyBackend.name


def _rw_run(backend: str, duration: float) -> dict[str, np.ndarray]:
    setup = rw.build(backend)
    assert setup["scene"].backend.name == backend
    setup["sim"].run(duration)
    guid, rec = setup["recorders"]["guidance"], setup["recorders"]
    return {"t": guid.times, "sigma_BR": guid.sigma_BR, "omega_BR_B": guid.omega_BR_B,
            "u": np.column_stack([r.input for r in rec["torques"]]),
            "Omega": np.column_stack([r.state for r in rec["speeds"]]),
            "y": setup["scene"].y.copy()}


def _peak_relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_service_only_backend_has_no_fused_path(service_only):
    cls = backends.get_backend_class(service_only)
    assert cls is ServiceOnlyBackend
    assert cls.compiled_scene is MultibodyBackend.compiled_scene


def _services(be: MultibodyBackend, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
              wrench: np.ndarray) -> dict[str, np.ndarray]:
    """Every service of contract items 4-8 at one state, copied."""
    be.set_state(q, v)
    be.forward_kinematics()
    out = {"r_N": be.frame_r_N, "dcm_NF": be.frame_dcm_NF, "v_N": be.frame_v_N,
           "omega_F": be.frame_omega_F, "qacc": be.forward_dynamics(tau, wrench),
           "M": be.mass_matrix(), "bias": be.bias_forces(),
           "M^-1": be.solve_mass_matrix(np.eye(be.nv)[:3]), "com": np.r_[be.system_com()]}
    return {key: np.array(value) for key, value in out.items()}


@pytest.mark.parametrize("name", ["reaction_wheels.xml", "branching_panels.xml"])
def test_service_only_backend_evaluates_as_mujoco(name):
    vehicle = load_vehicle(MODELS / name)
    service, mujoco_be = ServiceOnlyBackend(vehicle), MujocoBackend(vehicle)
    nb, ns = vehicle.nbody, len(vehicle.sites.body)
    frames = (np.r_[vehicle.sites.body, np.arange(nb)],  # all sites and all body CoMs
              np.r_[vehicle.sites.pos.reshape(ns, 3), vehicle.bodies.com],
              np.r_[vehicle.sites.quat.reshape(ns, 4), np.tile([1.0, 0, 0, 0], (nb, 1))])
    rng = np.random.default_rng(5)
    for be in (service, mujoco_be):
        be.set_frames(*frames)
        # item 8: a changed body keeps the state and every result consistent
        be.set_body_mass_properties(1, 7.0, [0.01, -0.02, 0.03], np.diag([1.0, 1.5, 2.0]))
    for _ in range(5):
        q, v = random_state(vehicle, rng)
        tau = rng.normal(size=vehicle.nv)
        wrench = rng.normal(size=(len(frames[0]), 6))
        a, b = _services(service, q, v, tau, wrench), _services(mujoco_be, q, v, tau, wrench)
        for key in b:
            assert _peak_relative(a[key], b[key]) < 1e-12, key


def test_service_only_backend_runs_the_rw_scenario_as_mujoco(service_only):
    reference = _rw_run("mujoco", 60.0)
    service = _rw_run(service_only, 60.0)
    np.testing.assert_array_equal(service["t"], reference["t"])
    for key in ("sigma_BR", "omega_BR_B", "u", "Omega"):
        assert _peak_relative(service[key], reference[key]) < 1e-12, key
    # the end state, orbit position (~1e7 m) included: each component against its size
    y_s, y_r = service["y"], reference["y"]
    assert np.all(np.abs(y_s - y_r) <= 1e-12 * np.maximum(np.abs(y_r), 1.0))


# flag -> (its protocol, the method it announces)
CAPABILITIES = {"propagates_rk": (PropagatesRk, "propagate_rk"),
                "publishes": (Publishes, "publish"), "runs_ticks": (RunsTicks, "run_ticks")}


@pytest.mark.fused
@pytest.mark.parametrize("name", ["mujoco", "pinocchio"])
def test_fused_scenes_declare_their_capabilities(name):
    offered = {"propagates_rk", "publishes", "runs_ticks"}  # (Pinocchio's in Python)
    be = backends.get_backend_class(name)(load_vehicle(rw.MODEL))
    fused = be.compiled_scene(False, (), (), (), (), (None,) * 5)  # built, never evaluated
    assert isinstance(fused, FusedScene)
    for flag, (protocol, method) in CAPABILITIES.items():
        declared = vars(type(fused))[flag]  # on the class itself, not inherited
        assert type(declared) is bool and declared == (flag in offered), flag
        assert isinstance(fused, protocol) is declared is hasattr(fused, method), flag


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_the_plan_says_why_the_scene_runs_in_python(monkeypatch, backend):
    setup = rw.build(backend)
    setup["sim"].run(0.2)
    plan = setup["scene"]._plan
    if numba.config.DISABLE_JIT:
        assert plan.python_reason() == "NUMBA_DISABLE_JIT=1: no fused path"
    else:
        assert plan.python_reason() is None
        monkeypatch.setattr(compiled, "enabled", False)
        assert plan.python_reason() == "mbsim.compiled.enabled = False"


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
@pytest.mark.parametrize("rates", [False, True])
def test_the_plan_says_why_mass_inputs_run_in_python(backend, rates):
    setup = rw.build(backend)
    scene = setup["scene"]
    bus = scene.get_body("bus")
    if rates:
        rate = MassPropertiesRateMsg()
        rate.write(time=0.0, mass_dot=0.0)
        bus.derivative_mass_properties_in_msg.subscribe_to(rate)
    else:
        msg = MassPropertiesMsg()
        m, c, inertia = scene.backend.body_mass_properties(bus.id)
        msg.write(time=0.0, mass=m, c_B=c, I_B=inertia)
        bus.mass_properties_in_msg.subscribe_to(msg)
    setup["sim"].run(0.2)
    reason = scene._plan.python_reason()
    if rates:
        assert "derivative_mass_properties_in_msg" in reason
    elif backend == "pinocchio":
        assert reason.startswith("the pinocchio backend's fused scene does not read")
    elif numba.config.DISABLE_JIT:
        assert reason == "NUMBA_DISABLE_JIT=1: no fused path"
    else:
        assert reason is None
