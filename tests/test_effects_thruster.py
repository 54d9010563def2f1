"""Thruster pulses, direct thrust, mass flow (mbsim.effects.thruster)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mbsim.dynamic_object import DynamicObject
from mbsim.effects.thruster import G0, MassFlowMsg, Thruster, ThrusterOnTimeCmdMsg
from mbsim.errors import ConfigurationError, UnlinkedInputError
from mbsim.integrators import DOP853, RK4, RKF45
from mbsim.messages import InMsg, SingleActuatorMsg
from mbsim.model import SWITCH_TIME_TOLERANCE, Model
from mbsim.scene import Scene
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
    """Flight software writing on-time commands from a schedule {tick time: on-time}.

    ``delay`` (s) time-tags the commands: each is stamped that long after its
    tick, so that its pulse starts there (between ticks when delay > 0).
    """

    def __init__(self, schedule: dict[float, float], default: float | None = None,
                 delay: float = 0.0) -> None:
        super().__init__("fsw")
        self.schedule = schedule
        self.default = default
        self.delay = delay
        self.cmd_out_msg = ThrusterOnTimeCmdMsg("cmd")

    def update(self, t: float) -> None:
        on_time = self.schedule.get(round(t, 9), self.default)
        if on_time is not None:
            self.cmd_out_msg.write(None, t + self.delay, on_time=on_time)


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
def test_pulse_ending_inside_a_step_is_exact(h: float) -> None:
    """A 0.35 s pulse ending inside an RK4 step: the step is split at the
    switch-off, so the impulse is exact to round-off (it was off by up to F_max h)."""
    _, meter = _simulate({0.0: 0.35}, RK4(max_step=h), fsw_period=1.0, until=2.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 0.35, rel=1e-13)


def test_pulse_starts_at_the_write_time() -> None:
    """A command written at t = 1 s fires from 1 s exactly: the step before it sees nothing.

    The FSW writes a command (0 s) at every other tick, as fixed-rate FSW does.
    One RK4 step per tick.
    """
    _, meter = _simulate({1.0: 0.5}, RK4(), fsw_period=0.5, until=3.0, default=0.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 0.5, rel=1e-12)


def test_pulse_ending_on_a_tick_without_new_command() -> None:
    """If nobody writes at the tick where a pulse ends, the next step sees it off
    (half-open on-interval): exact (the closed interval's first stage added F_max h / 6)."""
    _, meter = _simulate({1.0: 0.5}, RK4(), fsw_period=0.5, until=3.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 0.5, rel=1e-13)


def test_continuous_firing_renewed_every_tick_is_exact() -> None:
    """on_time = FSW period, renewed at every tick, one RK4 step per tick: exact impulse.

    (The pulse end 0.1 k + 0.1 is the next tick up to float rounding, so no
    segment is split off there; the command of the next tick governs the next step.)
    """
    schedule = {round(0.1 * k, 9): 0.1 for k in range(30)}
    _, meter = _simulate(schedule, RK4(), fsw_period=0.1, until=5.0, default=0.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 3.0, rel=1e-12)


def test_new_command_replaces_a_pulse_in_progress() -> None:
    # 0.8 s commanded at 0, replaced by 0.2 s at 0.5: fires 0.5 + 0.2 s, exactly.
    _, meter = _simulate({0.0: 0.8, 0.5: 0.2}, RK4(max_step=0.3), fsw_period=0.5, until=2.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 0.7, rel=1e-13)


def test_adaptive_integrator_pulse() -> None:
    """Loose tolerances: the split makes the pulse exact anyway (the error control
    no longer has to locate the switch-off, which cost up to F_max max_step)."""
    thr, meter = _simulate({0.0: 0.35}, RKF45(rtol=1e-3, atol=1e-3, max_step=0.5),
                           fsw_period=1.0, until=1.0)
    assert float(meter.impulse.value) == pytest.approx(F_MAX * 0.35, rel=1e-13)


def test_switch_times_and_rounding_rule() -> None:
    """next_switch_time gives the pulse edges after t; an edge within
    SWITCH_TIME_TOLERANCE after t has passed, in the thrust at t too."""
    thr = Thruster(F_MAX, ISP)
    cmd = ThrusterOnTimeCmdMsg()
    thr.on_time_cmd_in_msg.subscribe_to(cmd)
    thr.reset(0.0)
    assert math.isinf(thr.next_switch_time(0.0))  # never written: off, no switch
    cmd.write(None, 0.25, on_time=0.35)  # time-tagged: on in [0.25, 0.6)
    assert [thr.next_switch_time(t) for t in (0.0, 0.25, 0.4)] == [0.25, 0.6, 0.6]
    assert math.isinf(thr.next_switch_time(0.6 - 0.4 * SWITCH_TIME_TOLERANCE))
    assert [thr.thrust_at(t) for t in (0.2, 0.25, 0.59, 0.6)] == [0, F_MAX, F_MAX, 0]
    cmd.write(None, 0.1, on_time=0.2)  # ends at 0.30000000000000004: the 0.3 s tick
    assert thr.thrust_at(0.3) == 0.0 and math.isinf(thr.next_switch_time(0.3))
    cmd.write(None, 0.1, on_time=0.0)
    assert thr.thrust_at(0.1) == 0.0 and math.isinf(thr.next_switch_time(0.0))


# A free body, its CoM off its origin; the thruster fires through the CoM along
# body x, so the body does not rotate and m dv_x is the impulse.
MASS = 50.0  # kg
FREE_BODY = f"""<mujoco><worldbody><body name="sat"><freejoint/>
<inertial pos="0.1 -0.2 0.3" mass="{MASS}" diaginertia="3 4 5"/></body></worldbody></mujoco>"""


def _free_body_pulse(backend: str, integrator, on_time: float, delay: float = 0.0,
                     until: float = 2.0) -> tuple[float, Thruster, Scene, Simulation]:
    """m dv_x (N s) of a pulse commanded at the 0.4 s tick (its start ``delay`` s
    later), the flight software and the scene at 0.2 s."""
    scene = Scene.from_xml_string(FREE_BODY, backend=backend, integrator=integrator)
    com = scene.get_body("sat").get_center_of_mass()
    thr = Thruster(F_MAX, ISP, "thr")
    fsw = _PulseFsw({0.4: on_time}, delay=delay)
    thr.on_time_cmd_in_msg.subscribe_to(fsw.cmd_out_msg)
    scene.add_model_to_dynamics_task(thr)
    scene.add_force_actuator("jet", com).force_in_msg.subscribe_to(thr.force_out_msg)
    sim = Simulation(progress=False)
    sim.add_task("fsw", 0.2)
    sim.add_model_to_task("fsw", scene, priority=100)
    sim.add_model_to_task("fsw", fsw)
    sim.run(until)
    v = com.state_out_msg.payload.v_BN_N
    assert abs(v[1]) + abs(v[2]) < 1e-15  # along x only: the force is through the CoM
    return MASS * float(v[0]), thr, scene, sim


_INTEGRATORS = {"RK4": lambda: RK4(max_step=0.1), "RKF45": lambda: RKF45(max_step=0.1),
                "DOP853": DOP853}


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
@pytest.mark.parametrize("method", sorted(_INTEGRATORS))
@pytest.mark.parametrize("delay", [0.0, 0.0317])
@pytest.mark.parametrize("on_time", [0.2, 0.25, 0.3, 0.123456789, 0.037, 0.97])
def test_free_body_pulse_impulse_is_exact(backend: str, method: str, delay: float,
                                          on_time: float) -> None:
    """m dv = F_max on_time to 1e-9 relative for any on-time and start, fixed step
    and adaptive, on both backends.

    The pulses start at the 0.4 s tick or 0.0317 s after it (between ticks and
    between RK4 substeps); they end on a tick (0.2 s), on a substep (0.3 s),
    inside one (0.25 s, 0.123456789 s), within one substep of their start
    (0.037 s) or after several ticks (0.97 s). Before the split at the switch
    times RK4 at 0.1 s delivered +8.3 %, +13 %, +5.6 % for 0.2, 0.25, 0.3 s. On
    each segment the force is constant, which every Runge-Kutta method of order
    >= 1 integrates exactly: what is left is round-off (~1e-15 here); 1e-9 is
    the issue's requirement.
    """
    impulse, _, _, _ = _free_body_pulse(backend, _INTEGRATORS[method](), on_time, delay)
    assert impulse == pytest.approx(F_MAX * on_time, rel=1e-9)


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_thrust_at_the_switch_off_tick_reads_off(backend: str) -> None:
    """A 0.4 s pulse from the 0.4 s tick ends at the 0.8 s tick: the thrust written
    there (the dynamics task re-run at the accepted state) is 0, the on-interval
    being half-open; at the 0.6 s tick it is on. The splitting is reported."""
    _, thr, scene, sim = _free_body_pulse(backend, RK4(max_step=0.1), 0.4, until=0.4)
    lines = "\n".join(scene.describe())
    assert "intervals: split at the switch times of thr" in lines
    assert "tick loop: Python (switch times announced by thr" in lines
    thrust = thr.thrust_out_msg
    sim.run(0.6)
    assert (thrust.time, float(thrust.payload.input)) == (0.6, F_MAX)
    sim.run(0.8)
    assert (thrust.time, float(thrust.payload.input)) == (0.8, 0.0)
    assert float(thr.force_out_msg.payload.force_S[0]) == 0.0


def test_segment_protocol_errors_name_the_model() -> None:
    class NoHooks(Model):
        def next_switch_time(self, t: float) -> float:
            return math.inf

    class Stuck(NoHooks):
        def begin_segment(self, t_a: float, t_b: float) -> None: ...

        def end_segment(self) -> None: ...

        def next_switch_time(self, t: float) -> float:
            return t  # not after t

    plant = DynamicObject("plant", RK4())
    with pytest.raises(ConfigurationError, match="nohooks defines next_switch_time but not "
                                                 "begin_segment and end_segment"):
        plant.add_model_to_dynamics_task(NoHooks("nohooks"))
    plant.add_model_to_dynamics_task(Stuck("stuck"))
    plant.reset(0.0)
    with pytest.raises(ConfigurationError, match=r"stuck.next_switch_time\(0.0\) returned 0.0"):
        plant.propagate_to(1_000_000_000)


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
