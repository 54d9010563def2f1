"""The compiled tick loop and the compiled scene evaluation give the Python
loop's results bit for bit, and fail the way it fails."""

from __future__ import annotations

import numpy as np
import pytest

import mbsim.compiled as compiled
from examples import rw_attitude_control as rw
from mbsim.errors import NonFiniteError


def _run(monkeypatch: pytest.MonkeyPatch, enabled: bool, legs: tuple[float, ...],
         backend: str = "mujoco") -> tuple[dict, int]:
    monkeypatch.setattr(compiled, "enabled", enabled)
    setup = rw.build(backend)
    scene, calls = setup["scene"], [0]
    run_ticks = scene.run_ticks

    def counted(*args):  # noqa: ANN002
        calls[0] += 1
        return run_ticks(*args)

    monkeypatch.setattr(scene, "run_ticks", counted)
    for until in legs:
        setup["sim"].run(until)
    rec = setup["recorders"]
    series = {"t": rec["guidance"].times, "sigma_BR": rec["guidance"].sigma_BR,
              "u": np.column_stack([r.input for r in rec["torques"]]),
              "Omega": np.column_stack([r.state for r in rec["speeds"]]),
              "y": scene.y.copy(), "evaluations": scene.integrator.n_evaluations}
    return series, calls[0]


def test_compiled_loop_is_the_python_loop_bit_for_bit(monkeypatch):
    compiled_run, calls = _run(monkeypatch, True, (20.0,))
    python_run, _ = _run(monkeypatch, False, (20.0,))
    assert calls >= 1  # the compiled loop ran
    for key, value in python_run.items():
        np.testing.assert_array_equal(compiled_run[key], value, err_msg=key)
    assert len(compiled_run["t"]) == 201 and compiled_run["t"][-1] == 20.0
    assert compiled_run["evaluations"] == 4 * 200


def test_compiled_legs_equal_one_run(monkeypatch):
    legs, _ = _run(monkeypatch, True, (7.3, 12.0, 20.0))
    one, _ = _run(monkeypatch, True, (20.0,))
    for key, value in one.items():
        np.testing.assert_array_equal(legs[key], value, err_msg=key)


def test_non_finite_in_the_compiled_loop_is_named_as_in_python(monkeypatch):
    messages = {}
    for enabled in (True, False):
        monkeypatch.setattr(compiled, "enabled", enabled)
        setup = rw.build("mujoco")
        sim = setup["sim"]
        sim.run(10.0)
        # Corrupt a script-written message behind its checks: the controller's
        # torque becomes NaN, and with it the wheel actuators.
        control = next(m for m in sim.models if m.name == "mrp_feedback")
        control.veh_config_in_msg.source.payload.I_sc_B[0, 0] = np.nan
        with pytest.raises(NonFiniteError) as info:
            sim.run(20.0)
        messages[enabled] = str(info.value)
        assert sim.time == pytest.approx(10.1)
    assert messages[True] == messages[False]
    assert "rw_motor_torque" in messages[True] and "t = 10.1" in messages[True]


def test_recorder_max_samples_in_the_compiled_loop(monkeypatch):
    monkeypatch.setattr(compiled, "enabled", True)
    setup = rw.build("mujoco")
    sim, scene = setup["sim"], setup["scene"]
    err = next(m for m in sim.models if m.name == "att_tracking_error")
    capped = err.att_guid_out_msg.recorder(max_samples=50)
    sim.add_model_to_task("fsw", capped, priority=-200)
    sim.run(20.0)
    assert len(capped) == 50
    np.testing.assert_array_equal(capped.times, np.arange(50) / 10)
    np.testing.assert_array_equal(capped.sigma_BR, setup["recorders"]["guidance"].sigma_BR[:50])
    assert scene.integrator.n_evaluations == 800


@pytest.mark.parametrize("scenario", ["arm_thrusters", "branching_panels"])
def test_compiled_evaluations_are_the_python_ones(monkeypatch, scenario):
    """Adaptive integration with no dynamics-task models (arms: one compiled call
    per evaluation) and with Python models, locks and stops (panels: compiled
    calls around the Python models, the constraint solve compiled): bit for bit."""
    import importlib

    module = importlib.import_module(f"examples.{scenario}")
    kwargs = {"duration": 60.0} if scenario == "arm_thrusters" else {"leg_duration": 600.0}
    results = {}
    for enabled in (True, False):
        monkeypatch.setattr(compiled, "enabled", enabled)
        results[enabled] = module.run("mujoco", **kwargs)
    a, b = results[True], results[False]
    assert a["derivative_evaluations"] == b["derivative_evaluations"]
    for key, value in b["series"].items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(a["series"][key], value, err_msg=key)
