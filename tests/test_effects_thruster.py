"""Thruster pulses, direct thrust, mass flow (mbsim.effects.thruster)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mbsim.dynamic_object import DynamicObject
from mbsim.effects.thruster import G0, MassFlowMsg, Thruster, ThrusterOnTimeCmdMsg
from mbsim.errors import ConfigurationError, UnlinkedInputError
from mbsim.integrators import RK4, RKF45
from mbsim.messages import InMsg, SingleActuatorMsg
from mbsim.model import Model
from mbsim.simulation import Simulation

F_MAX, ISP = 22.0, 220.0


class _Meter(Model):
    """Integrates the thrust (impulse, N s) and the mass flow (propellant used, kg)."""

    def __init__(self, thruster: Thruster) -> None:
        super().__init__("meter")
        self.thrust_in_msg = InMsg(SingleActuatorMsg, self, "thrust_in_msg")
        self.thrust_in_msg.subscribe_to(thruster.thrust_out_msg)
        self.mdot_in_msg = InMsg(MassFlowMsg, self, "mdot_in_msg")
        self.mdot_in_msg.subscribe_to(thruster.mass_flow_out_msg)
        self.impulse = self.register_state("impulse")
        self.used = self.register_state("used")

    def update(self, t: float) -> None:
        self.impulse.derivative[...] = self.thrust_in_msg.read().input
        self.used.derivative[...] = self.mdot_in_msg.read().mdot


class _PulseFsw(Model):
    """Flight software writing on-time commands from a schedule {tick time: on-time}."""

    def __init__(self, schedule: dict[float, float], default: float | None = None) -> None:
        super().__init__("fsw")
        self.schedule = schedule
        self.default = default
        self.cmd_out_msg = ThrusterOnTimeCmdMsg("cmd")

    def update(self, t: float) -> None:
        on_time = self.schedule.get(round(t, 9), self.default)
        if on_time is not None:
            self.cmd_out_msg.write(None, t, on_time=on_time)


def _simulate(schedule: dict[float, float], integrator, fsw_period: float, until: float,
              default: float | None = None) -> tuple[Thruster, _Meter]:
    thr = Thruster(F_MAX, ISP, "thr")
    meter = _Meter(thr)
    fsw = _PulseFsw(schedule, default)
    thr.on_time_cmd_in_msg.subscribe_to(fsw.cmd_out_msg)
    plant = DynamicObject("plant", integrator)
    plant.add_model_to_dynamics_task(thr, priority=10)  # before the meter reads it
    plant.add_model_to_dynamics_task(meter, priority=0)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", fsw_period, priority=10)
    sim.add_task("fsw", fsw_period)
    sim.add_model_to_task("dynamics", plant)
    sim.add_model_to_task("fsw", fsw)
    sim.run(until)
    return thr, meter


@pytest.mark.parametrize("h", [0.1, 0.01])
def test_pulse_impulse_within_one_step(h: float) -> None:
    """A 0.35 s pulse ending inside an RK4 step: impulse error at most F_max h.

    Only the step holding the switch-off integrates a discontinuity; the
    pulse start is on a tick (exact).
    """
    _, meter = _simulate({0.0: 0.35}, RK4(max_step=h), fsw_period=1.0, until=2.0)
    assert abs(float(meter.impulse.value) - F_MAX * 0.35) <= F_MAX * h


def test_pulse_starts_at_the_write_time() -> None:
    """A command written at t = 1 s fires from 1 s exactly: the step before it sees nothing.

    The FSW writes a command (0 s) at every other tick, as fixed-rate FSW does,
    so the pulse end at the 1.5 s tick is exact too. One RK4 step per tick.
    """
    _, meter = _simulate({1.0: 0.5}, RK4(), fsw_period=0.5, until=3.0, default=0.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 0.5, rel=1e-12)


def test_pulse_ending_on_a_tick_without_new_command() -> None:
    """If nobody writes at the tick where a pulse ends, the next step's first stage
    still sees the (closed) pulse: an error of F_max h / 6 with RK4, inside F_max h."""
    _, meter = _simulate({1.0: 0.5}, RK4(), fsw_period=0.5, until=3.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 0.5 + F_MAX * 0.5 / 6, rel=1e-12)


def test_continuous_firing_renewed_every_tick_is_exact() -> None:
    """on_time = FSW period, renewed at every tick, one RK4 step per tick: exact impulse.

    (The on-interval is closed, so each step's last stage still fires; the
    command of the next tick governs the next step.)
    """
    schedule = {round(0.1 * k, 9): 0.1 for k in range(30)}
    _, meter = _simulate(schedule, RK4(), fsw_period=0.1, until=5.0, default=0.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 3.0, rel=1e-12)


def test_new_command_replaces_a_pulse_in_progress() -> None:
    # 0.8 s commanded at 0, replaced by 0.2 s at 0.5: fires 0.5 + 0.2 s.
    _, meter = _simulate({0.0: 0.8, 0.5: 0.2}, RK4(max_step=0.01), fsw_period=0.5, until=2.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 0.7, abs=F_MAX * 0.01)


def test_adaptive_integrator_pulse() -> None:
    _, meter = _simulate({0.0: 0.35}, RKF45(rtol=1e-8, atol=1e-8, max_step=0.05),
                         fsw_period=1.0, until=1.0)
    assert abs(float(meter.impulse.value) - F_MAX * 0.35) <= F_MAX * 0.05


def test_segment_protocol_makes_pulses_exact() -> None:
    """A driver that splits at next_switch_time and brackets segments gets the exact impulse."""
    thr = Thruster(F_MAX, ISP)
    meter = _Meter(thr)
    cmd = ThrusterOnTimeCmdMsg()
    thr.on_time_cmd_in_msg.subscribe_to(cmd)
    plant = DynamicObject("plant", RK4(max_step=0.1))
    plant.add_model_to_dynamics_task(thr, priority=10)
    plant.add_model_to_dynamics_task(meter)
    plant.reset(0.0)
    cmd.write(None, 0.0, on_time=0.35)
    t_off = thr.next_switch_time(0.0)
    assert t_off == 0.35 and math.isinf(thr.next_switch_time(0.4))
    for t_a, t_b in [(0.0, t_off), (t_off, 1.0)]:
        thr.begin_segment(t_a, t_b)
        plant.propagate_to(round(t_b * 1e9))
        thr.end_segment()
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 0.35, rel=1e-13)


def test_mass_flow_and_force_outputs() -> None:
    """mdot = F / (Isp g0) at every evaluation; the propellant used is impulse / (Isp g0)."""
    thr, meter = _simulate({0.0: 0.35}, RK4(max_step=0.05), fsw_period=1.0, until=2.0)
    assert float(meter.used.value) == pytest.approx(float(meter.impulse.value) / (ISP * G0),
                                                    rel=1e-12)
    thr = Thruster(F_MAX, ISP, direction_S=(0, 0, -2.0))
    cmd = SingleActuatorMsg()
    thr.thrust_cmd_in_msg.subscribe_to(cmd)
    thr.reset(0.0)
    cmd.write(None, 0.0, input=10.0)
    thr.update(0.1)
    assert float(thr.mass_flow_out_msg.payload.mdot) == pytest.approx(10.0 / (ISP * 9.80665),
                                                                      rel=1e-15)
    np.testing.assert_allclose(thr.force_out_msg.payload.force_S, [0, 0, -10.0])
    assert thr.thrust_out_msg.time == 0.1


@pytest.mark.parametrize("u, expected", [(-5.0, 0.0), (0.0, 0.0), (3.0, 3.0), (1e9, F_MAX)])
def test_direct_thrust_mode_clamps(u: float, expected: float) -> None:
    thr = Thruster(F_MAX, ISP)
    cmd = SingleActuatorMsg()
    thr.thrust_cmd_in_msg.subscribe_to(cmd)
    thr.reset(0.0)
    cmd.write(None, 0.0, input=u)
    thr.update(0.0)
    assert float(thr.thrust_out_msg.payload.input) == expected


def test_exactly_one_command_input() -> None:
    thr = Thruster(F_MAX, ISP)
    with pytest.raises(UnlinkedInputError, match="on_time_cmd_in_msg"):
        thr.reset(0.0)
    thr.on_time_cmd_in_msg.subscribe_to(ThrusterOnTimeCmdMsg())
    thr.thrust_cmd_in_msg.subscribe_to(SingleActuatorMsg())
    with pytest.raises(ConfigurationError, match="both"):
        thr.reset(0.0)


def test_unwritten_on_time_command_is_off() -> None:
    thr = Thruster(F_MAX, ISP)
    thr.on_time_cmd_in_msg.subscribe_to(ThrusterOnTimeCmdMsg())
    thr.reset(0.0)
    thr.update(0.5)
    assert float(thr.thrust_out_msg.payload.input) == 0.0


@pytest.mark.parametrize("kwargs, name", [
    ({"max_thrust": 0.0}, "max_thrust"), ({"max_thrust": -1.0}, "max_thrust"),
    ({"isp": 0.0}, "isp"), ({"isp": math.nan}, "isp"),
    ({"direction_S": (0, 0, 0)}, "direction_S"),
])
def test_bad_parameters(kwargs, name) -> None:
    args = {"max_thrust": F_MAX, "isp": ISP, **kwargs}
    with pytest.raises(ValueError, match=name):
        Thruster(**args)
