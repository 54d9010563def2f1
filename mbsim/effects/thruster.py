r"""A thruster: on-time pulse or direct thrust commands, thrust and mass flow outputs.

Messages defined here (candidates for :mod:`mbsim.messages`):

* :class:`ThrusterOnTimeCmdMsg` -- ``on_time`` (s): fire at full thrust for
  this long, starting at the message's write time.
* :class:`MassFlowMsg` -- ``mdot`` (kg/s): propellant drawn from a tank.

Timing (why pulses start exactly on time). The simulation propagates the
dynamics to a tick t_c *before* the tick's flight-software models run, so a
command written by a fixed-rate FSW task at t_c is first seen by the
dynamics-task evaluations of the next interval, whose first evaluation is at
t = t_c exactly. The thruster takes the pulse start from the command's write
time stamp, not from when it first sees it, so the pulse is
``[t_c, t_c + on_time]`` whatever the integrator's substeps are. The thruster
keeps no state: on/off is a function of (t, the latest command), so rejected
adaptive steps, trial stages and checkpoints need nothing special.

Switch-off inside an integrator step. The thruster sees the substep (stage)
time t, and its thrust is discontinuous at t_c + on_time. A Runge-Kutta step
that contains the switch-off integrates the discontinuity with an impulse
error of at most ``F_max * h`` (h that step's size; F_max h / 3 for RK4 with
the switch-off mid-step). The on-interval is closed, so the last stage of a
step ending exactly at the switch-off still fires; this makes continuous
firing exact (``on_time`` equal to the FSW period, renewed at every tick: the
command written at the tick governs the next step). A pulse ending exactly
on a step boundary with no new command written there costs the weight of
the next step's first stage (F_max h / 6 for RK4).

Exact pulses. An integrator driver can split its steps at
:meth:`Thruster.next_switch_time` and bracket each segment with
:meth:`Thruster.begin_segment` / :meth:`Thruster.end_segment`: the thrust is
then constant on each segment (its value at the segment's midpoint) and the
impulse is exact to round-off. mbsim's DynamicObject does not do this yet.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mbsim.effects.gravity_models import G0, _positive, _unit_vector3
from mbsim.errors import ConfigurationError, UnlinkedInputError
from mbsim.messages import (
    Field,
    ForceAtSiteMsg,
    InMsg,
    Message,
    SingleActuatorMsg,
)
from mbsim.model import Model

__all__ = ["Thruster", "ThrusterOnTimeCmdMsg", "MassFlowMsg", "G0"]

# Simulation times are integer nanoseconds; integrator stage times are floats
# computed from them. Half a nanosecond absorbs their rounding at a switch-off.
_TIME_EPS = 0.5e-9


class ThrusterOnTimeCmdMsg(Message):
    """On-time command of one thruster.

    The thruster fires at full thrust from the message's write time (``time``
    argument of ``write``; a model writes it with its ``update(t)`` time) for
    ``on_time`` seconds; ``on_time <= 0`` means off. Each write replaces the
    previous command, including a pulse still in progress.
    """

    fields = (Field("on_time", (), "s", "", "firing duration from the write time"),)


class MassFlowMsg(Message):
    """Propellant mass flow rate drawn from a tank by a consumer (a thruster)."""

    fields = (Field("mdot", (), "kg/s", "", "mass flow out of the tank, >= 0"),)


class Thruster(Model):
    r"""A thruster of maximum thrust F_max and specific impulse Isp.

    Commands (link exactly one):

    * ``on_time_cmd_in_msg`` (:class:`ThrusterOnTimeCmdMsg`), pulse mode:
      :math:`F(t) = F_{max}` for :math:`t_c \le t \le t_c + T_{on}`, else 0,
      with :math:`t_c` the command's write time and :math:`T_{on} > 0` its
      on-time (zero-order hold of the command; see the module notes on timing).
    * ``thrust_cmd_in_msg`` (SingleActuatorMsg, N), direct mode:
      :math:`F = \mathrm{clip}(u, 0, F_{max})`.

    Outputs (all written at every evaluation):

    * ``thrust_out_msg`` (SingleActuatorMsg): thrust magnitude F (N), to feed a
      scene site actuator whose gear sets the direction (the paper's
      Appendix C ``<motor site=... gear="-1 0 0 0 0 0">``);
    * ``force_out_msg`` (ForceAtSiteMsg): the force :math:`F\,\hat{\mathbf d}_S`
      in the site frame, for a scene force actuator on the thruster's site;
    * ``mass_flow_out_msg`` (:class:`MassFlowMsg`):
      :math:`\dot m = F / (I_{sp} g_0)` (kg/s), for a fuel-tank model.

    Run it in the scene's dynamics task, so that the pulse edges are seen at
    substep resolution.

    Args:
        max_thrust: F_max (N), > 0.
        isp: Specific impulse (s), > 0.
        name: Model name.
        direction_S: Direction of the force on the vehicle, in the site frame's
            axes (-, normalised here); used by ``force_out_msg`` only.
    """

    def __init__(self, max_thrust: float, isp: float, name: str | None = None, *,
                 direction_S: Any = (1.0, 0.0, 0.0)) -> None:
        super().__init__(name)
        self.max_thrust = _positive("max_thrust", max_thrust)
        self.isp = _positive("isp", isp)
        self.direction_S = _unit_vector3("direction_S", direction_S)
        self._mdot_per_newton = 1.0 / (self.isp * G0)
        # Both inputs are optional to the simulation's link check; reset()
        # requires exactly one of them to be linked.
        self.on_time_cmd_in_msg = InMsg(ThrusterOnTimeCmdMsg, self, "on_time_cmd_in_msg",
                                        optional=True)
        self.thrust_cmd_in_msg = InMsg(SingleActuatorMsg, self, "thrust_cmd_in_msg",
                                       optional=True)
        self.thrust_out_msg = SingleActuatorMsg(f"{self.name}.thrust_out_msg")
        self.force_out_msg = ForceAtSiteMsg(f"{self.name}.force_out_msg")
        self.mass_flow_out_msg = MassFlowMsg(f"{self.name}.mass_flow_out_msg")
        # Views into the output slots: writing is one assignment each.
        self._thrust = self.thrust_out_msg.payload.input
        self._force = self.force_out_msg.payload.force_S
        self._mdot = self.mass_flow_out_msg.payload.mdot
        self._segment_mid: float | None = None
        self._write(0.0, 0.0)

    # -- commands ------------------------------------------------------------------
    def thrust_at(self, t: float) -> float:
        """Commanded thrust (N) at time t (s), from the currently linked command."""
        src = self.on_time_cmd_in_msg._source
        if src is not None:
            t_c = src.buffer[0]  # write time; NaN if never written -> off
            on_time = float(src.payload.on_time)
            if on_time > 0.0 and t_c <= t <= t_c + on_time + _TIME_EPS:
                return self.max_thrust
            return 0.0
        u = float(self.thrust_cmd_in_msg.read().input)
        return min(max(u, 0.0), self.max_thrust) if u == u else u  # NaN propagates

    def next_switch_time(self, t: float) -> float:
        """The next time after t (s) at which the thrust switches, or inf.

        Pulse mode: the end of the current pulse (commands arrive only at task
        ticks, which already bound the integration intervals). Direct mode: inf.
        """
        src = self.on_time_cmd_in_msg._source
        if src is None:
            return math.inf
        t_off = src.buffer[0] + float(src.payload.on_time)
        return t_off if t_off > t else math.inf

    def begin_segment(self, t_a: float, t_b: float) -> None:
        """Hold the thrust constant at its value at (t_a + t_b)/2 until end_segment().

        For an integrator driver that splits steps at :meth:`next_switch_time`:
        on each segment the thrust is then constant and the impulse exact.
        """
        self._segment_mid = 0.5 * (t_a + t_b)

    def end_segment(self) -> None:
        """Return to evaluating the thrust at each evaluation's time."""
        self._segment_mid = None

    # -- lifecycle -------------------------------------------------------------------
    def reset(self, t: float) -> None:
        on_time = self.on_time_cmd_in_msg.is_linked()
        direct = self.thrust_cmd_in_msg.is_linked()
        if on_time and direct:
            raise ConfigurationError(
                f"{self.name}: both on_time_cmd_in_msg and thrust_cmd_in_msg are linked; "
                "link one (pulse mode or direct thrust mode)")
        if not on_time and not direct:
            raise UnlinkedInputError(
                f"{self.name}: no command linked: subscribe on_time_cmd_in_msg (a "
                "ThrusterOnTimeCmdMsg, pulse mode) or thrust_cmd_in_msg (a SingleActuatorMsg "
                "in N, direct mode) before initialize()")
        self._segment_mid = None
        self._write(0.0, t)

    def update(self, t: float) -> None:
        f = self.thrust_at(t if self._segment_mid is None else self._segment_mid)
        self._write(f, t)

    def _write(self, f: float, t: float) -> None:
        self._thrust[...] = f
        np.multiply(self.direction_S, f, out=self._force)
        self._mdot[...] = f * self._mdot_per_newton
        self.thrust_out_msg.stamp(t)
        self.force_out_msg.stamp(t)
        self.mass_flow_out_msg.stamp(t)

    def state_dict(self) -> dict[str, Any]:
        return {"segment_mid": self._segment_mid}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._segment_mid = state["segment_mid"]

    def __repr__(self) -> str:
        return f"<Thruster {self.name!r} F_max={self.max_thrust} N Isp={self.isp} s>"
