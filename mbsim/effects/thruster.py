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
``[t_c, t_c + on_time)`` whatever the integrator's substeps are. The thruster
keeps no state but the segment it is held on: on/off is a function of (t, the
latest command), so rejected adaptive steps, trial stages and checkpoints need
nothing special.

Exact pulses. The on-interval is half-open, ``t_c <= t < t_c + on_time``: at
its switch-off the thruster is off, so the outputs written at a tick where a
pulse ends (after the propagation to it) read 0. The thruster announces both
edges with :meth:`Thruster.next_switch_time` (the switch-on matters for a
time-tagged command, written with a later time stamp than the tick), and the
dynamic object integrates each interval in segments between them, bracketed by
:meth:`Thruster.begin_segment` / :meth:`Thruster.end_segment` (the protocol of
:class:`mbsim.model.Model`, item 7). On a segment the thrust is constant, its
value at the segment's start, so no Runge-Kutta step integrates a
discontinuity and the impulse is thrust x on-time to round-off, for any
on-time and any integrator. Rounding rule: an edge within
``SWITCH_TIME_TOLERANCE`` (0.5 ns) after t counts as already passed at t, in
the thrust at t and in the next switch time alike: a pulse whose end is a tick
up to float rounding (``0.1 + 0.2``) is off at that tick.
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
from mbsim.model import SWITCH_TIME_TOLERANCE, Model

__all__ = ["Thruster", "ThrusterOnTimeCmdMsg", "MassFlowMsg", "G0"]


class ThrusterOnTimeCmdMsg(Message):
    """On-time command of one thruster.

    The thruster fires at full thrust from the message's write time (``time``
    argument of ``write``; a model writes it with its ``update(t)`` time) for
    ``on_time`` seconds; ``on_time <= 0`` means off. A later time stamp than
    the writer's tick time-tags the pulse: it starts then. Each write replaces
    the previous command, including a pulse still in progress.
    """

    fields = (Field("on_time", (), "s", "", "firing duration from the write time"),)


class MassFlowMsg(Message):
    """Propellant mass flow rate drawn from a tank by a consumer (a thruster)."""

    fields = (Field("mdot", (), "kg/s", "", "mass flow out of the tank, >= 0"),)


class Thruster(Model):
    r"""A thruster of maximum thrust F_max and specific impulse Isp.

    Commands (link exactly one):

    * ``on_time_cmd_in_msg`` (:class:`ThrusterOnTimeCmdMsg`), pulse mode:
      :math:`F(t) = F_{max}` for :math:`t_c \le t < t_c + T_{on}`, else 0,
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

    Run it in the scene's dynamics task: the scene then splits its integration
    at the pulse edges (see the module notes on exact pulses).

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
        self._segment_start: float | None = None
        self._write(0.0, 0.0)

    # -- commands ------------------------------------------------------------------
    def thrust_at(self, t: float) -> float:
        """Commanded thrust (N) at time t (s), from the currently linked command."""
        edges = self._pulse_edges()
        if edges is not None:
            # An edge within SWITCH_TIME_TOLERANCE after t has passed (module notes).
            t_on, t_off = edges
            t_late = t + SWITCH_TIME_TOLERANCE
            return self.max_thrust if t_on <= t_late < t_off else 0.0
        u = float(self.thrust_cmd_in_msg.read().input)
        return min(max(u, 0.0), self.max_thrust) if u == u else u  # NaN propagates

    def next_switch_time(self, t: float) -> float:
        """The first pulse edge (s) later than t + SWITCH_TIME_TOLERANCE, or inf.

        Pulse mode: the pulse start (of a time-tagged command) or its end.
        Direct mode: inf (the thrust follows its command at every evaluation).
        """
        edges = self._pulse_edges()
        if edges is not None:
            t_late = t + SWITCH_TIME_TOLERANCE
            for edge in edges:
                if edge > t_late:
                    return edge
        return math.inf

    def _pulse_edges(self) -> tuple[float, float] | None:
        """(t_on, t_off) (s) of the latest on-time command, (inf, inf) when it is
        off (never written, or on_time <= 0); None in direct mode."""
        src = self.on_time_cmd_in_msg._source
        if src is None:
            return None
        t_c = float(src.buffer[0])  # write time; NaN if never written
        on_time = float(src.payload.on_time)
        if not (on_time > 0.0 and math.isfinite(t_c)):
            return math.inf, math.inf
        return t_c, t_c + on_time

    def begin_segment(self, t_a: float, t_b: float) -> None:
        """Hold the thrust at its value at t_a (s) until end_segment().

        The dynamic object calls it for each segment [t_a, t_b] (s) between the
        times of :meth:`next_switch_time` (:class:`mbsim.model.Model`, item 7),
        so no edge lies inside the segment: the thrust at t_a (edges within the
        tolerance after it passed) is the thrust on the whole segment, also at
        its end t_b, and its impulse is exact.
        """
        self._segment_start = t_a

    def end_segment(self) -> None:
        """Return to evaluating the thrust at each evaluation's time."""
        self._segment_start = None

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
        self._segment_start = None
        self._write(0.0, t)

    def update(self, t: float) -> None:
        f = self.thrust_at(t if self._segment_start is None else self._segment_start)
        self._write(f, t)

    def _write(self, f: float, t: float) -> None:
        self._thrust[...] = f
        np.multiply(self.direction_S, f, out=self._force)
        self._mdot[...] = f * self._mdot_per_newton
        self.thrust_out_msg.stamp(t)
        self.force_out_msg.stamp(t)
        self.mass_flow_out_msg.stamp(t)

    def state_dict(self) -> dict[str, Any]:
        return {"segment_start": self._segment_start}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._segment_start = state["segment_start"]

    def __repr__(self) -> str:
        return f"<Thruster {self.name!r} F_max={self.max_thrust} N Isp={self.isp} s>"
