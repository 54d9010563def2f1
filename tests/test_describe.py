"""Nothing runs off the compiled path silently: ``sim.describe()`` says where each
model and each evaluation runs, and a library model or a scene evaluation that
falls back to Python arithmetic is warned of once, with the reason."""

from __future__ import annotations

import warnings

import pytest

from mbsim.errors import SlowPathWarning
from mbsim.fsw import SimpleNav
from mbsim.model import Model
from mbsim.scenarios import rw_attitude_control as rw


def _run(setup: dict, until: float) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        setup["sim"].run(until)
    return [str(w.message) for w in caught if issubclass(w.category, SlowPathWarning)]


@pytest.mark.fused
def test_everything_compiled_is_described_so_and_warns_of_nothing():
    setup = rw.build("mujoco")
    assert _run(setup, 1.0) == []
    report = setup["sim"].describe()
    assert "[fused] mrp_feedback" in report and "[fused] gravity" in report
    assert "[python]" not in report and "[alone]" not in report
    assert "evaluation: compiled: one compiled call per evaluation" in report
    assert "tick loop: compiled" in report


@pytest.mark.fused
def test_pinocchio_says_what_it_cannot_compile():
    setup = rw.build("pinocchio")
    assert _run(setup, 1.0) == []  # by design, not a fallback
    report = setup["sim"].describe()
    assert "two compiled calls per evaluation" in report
    assert "tick loop: in Python around pin's calls" in report


def test_a_library_model_in_python_is_warned_of_once_with_its_reason():
    setup = rw.build("mujoco")
    sim, scene = setup["sim"], setup["scene"]
    noisy = SimpleNav(attitude_noise=1e-4, seed=3, name="noisy_nav")
    noisy.sc_state_in_msg.subscribe_to(scene.get_body("bus").get_center_of_mass().state_out_msg)
    sim.add_model_to_task("fsw", noisy, priority=-200)
    first = _run(setup, 1.0)
    assert len(first) == 1 and first[0].startswith("noisy_nav (task 'fsw') runs in Python")
    assert "noise" in first[0] and "sim.describe()" in first[0]
    assert _run(setup, 2.0) == []  # once per simulation
    report = sim.describe()
    assert "[python] noisy_nav: noise or biases are configured" in report
    assert "tick loop: Python (a task has models outside its compiled program)" in report


def test_a_users_python_model_is_listed_not_warned_of():
    class Counter(Model):
        def update(self, t: float) -> None:
            pass

    setup = rw.build("mujoco")
    setup["sim"].add_model_to_task("fsw", Counter("counter"), priority=-200)
    assert _run(setup, 1.0) == []
    assert "[python] counter: a Python model (it has no compiled_update)" in setup["sim"].describe()


@pytest.mark.fused
@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_a_scene_evaluation_in_python_is_warned_of(backend: str):
    setup = rw.build(backend)
    scene = setup["scene"]
    # A recorder of every write of a joint output: the kinematics publish must then
    # notify it from Python at every evaluation.
    scene.get_body("rw1").get_scalar_joint("rw1Spin").state_out_msg.recorder()
    found = _run(setup, 1.0)
    assert len(found) == 1 and found[0].startswith("scene's evaluation runs in Python")
    assert "per-write recorder records a kinematics output" in found[0]
    assert "evaluation: Python: the scene's messages lie" in setup["sim"].describe()
