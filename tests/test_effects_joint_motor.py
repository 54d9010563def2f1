"""Joint motor saturation and first-order lag (mbsim.effects.joint_motor)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mbsim.dynamic_object import DynamicObject
from mbsim.effects.joint_motor import JointMotor
from mbsim.errors import UnlinkedInputError
from mbsim.integrators import RK4
from mbsim.messages import SingleActuatorMsg
from mbsim.simulation import Simulation


def _command(value: float) -> SingleActuatorMsg:
    msg = SingleActuatorMsg("cmd")
    msg.write(None, 0.0, input=value)
    return msg


@pytest.mark.parametrize("u, expected", [(0.0, 0.0), (1.5, 1.5), (-1.5, -1.5), (7.0, 2.0),
                                         (-7.0, -2.0)])
def test_saturation_without_lag(u: float, expected: float) -> None:
    motor = JointMotor(max_torque=2.0)
    motor.torque_cmd_in_msg.subscribe_to(_command(u))
    motor.reset(0.0)
    motor.update(0.25)
    assert float(motor.torque_out_msg.payload.input) == expected
    assert motor.torque_out_msg.time == 0.25
    assert motor.continuous_states == []


def test_unlimited_by_default_and_nan_reaches_the_guard() -> None:
    motor = JointMotor()
    cmd = _command(1e6)
    motor.torque_cmd_in_msg.subscribe_to(cmd)
    motor.update(0.0)
    assert float(motor.torque_out_msg.payload.input) == 1e6
    cmd.payload.input[...] = math.nan  # a controller gone bad: not hidden by the clamp
    motor.update(0.0)
    assert math.isnan(float(motor.torque_out_msg.payload.input))


@pytest.mark.parametrize("u, limit", [(2.0, 5.0), (10.0, 3.0), (-10.0, 3.0)])
def test_lag_step_response(u: float, limit: float) -> None:
    """tau(t) = sat(u) (1 - exp(-t/T)); RK4 with h = T/50: global error ~ (h/T)^4 / 120
    per unit time ~ 1e-9 relative, tolerance 1e-8 of the step."""
    T = 0.5
    motor = JointMotor(max_torque=limit, time_constant=T)
    motor.torque_cmd_in_msg.subscribe_to(_command(u))
    plant = DynamicObject("plant", RK4(max_step=T / 50))
    plant.add_model_to_dynamics_task(motor)
    plant.reset(0.0)
    target = max(-limit, min(limit, u))
    for t in np.linspace(0.1, 3.0, 30):
        plant.propagate_to(round(t * 1e9))
        expected = target * (1.0 - math.exp(-t / T))
        assert float(motor.torque_state.value) == pytest.approx(expected, abs=1e-8 * abs(target))
    motor.update(3.0)  # the output is the (saturated) state
    assert float(motor.torque_out_msg.payload.input) == float(motor.torque_state.value)


def test_lag_in_a_simulation_with_initial_torque() -> None:
    """Initial torque 1, command 1: steady state from t = 0 (and wiring is checked)."""
    motor = JointMotor(max_torque=2.0, time_constant=0.2, initial_torque=1.0)
    plant = DynamicObject("plant", RK4(max_step=0.01))
    plant.add_model_to_dynamics_task(motor)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.1)
    sim.add_model_to_task("dynamics", plant)
    with pytest.raises(UnlinkedInputError, match="torque_cmd_in_msg"):
        sim.initialize()
    motor.torque_cmd_in_msg.subscribe_to(_command(1.0))
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.1)
    sim.add_model_to_task("dynamics", plant)
    sim.initialize()
    assert float(motor.torque_out_msg.payload.input) == 1.0
    sim.run(1.0)
    assert float(motor.torque_state.value) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("kwargs, name", [
    ({"time_constant": 0.0}, "time_constant"), ({"time_constant": -0.1}, "time_constant"),
    ({"time_constant": math.nan}, "time_constant"), ({"max_torque": 0.0}, "max_torque"),
    ({"max_torque": -1.0}, "max_torque"), ({"max_torque": math.nan}, "max_torque"),
    ({"initial_torque": 1.0}, "initial_torque"),
    ({"time_constant": 1.0, "initial_torque": math.inf}, "initial_torque"),
])
def test_bad_parameters(kwargs, name) -> None:
    with pytest.raises(ValueError, match=name):
        JointMotor(**kwargs)
