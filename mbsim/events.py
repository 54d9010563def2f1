"""User events: zero crossings of a function of time and state, located between ticks.

An event is a function ``g(t) -> float`` of the time (s) that reads the state
through messages (a frame's ``state_out_msg``, a joint's ``state_out_msg``);
when it is called, every dynamic object has been propagated to t and has
published its outputs. It *occurs* where g crosses zero in its ``direction``:
+1 rising (g < 0 before, g >= 0 after), -1 falling (g > 0 before, g <= 0 after),
0 either.

How events are located (documented once here). At every tick, after the
dynamic objects reach it, each g is evaluated; a crossing since the previous
tick is located by propagating again from the previous tick's saved state to
trial times (integer nanoseconds; secant steps, bisection when they stall) until
it is bracketed within 1 ns. The event time is the first nanosecond at which
the crossing has happened, along the solution the integrator computes from that
tick: with a fixed-step method the last step ends there (equal substeps of at
most ``max_step`` from the tick), an adaptive one stops there. The dynamic
objects are then propagated to the event time, the event is logged
(``Event.times``) and, if it is terminal, ``Simulation.run`` returns there:
``sim.time`` is the event time, every dynamic object and its outputs are at
that state, recorders in tasks hold the ticks before it, and recorders in no
task its accepted writes (the trial propagations are trial stages, which they
skip; a propagation to a tick with no event in between is published again
once accepted). Otherwise the interval goes on from the event time to the tick, and
later crossings in it are located the same way. A later ``run`` continues from
the event time. Trial propagations restore the dynamic objects, their
integrators and their dynamics-task models with ``state_dict`` /
``load_state_dict`` (the checkpoint interface).

While events are registered, the ticks run in Python (the compiled tick loop
cannot call g); each dynamic object's propagation is compiled as before.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from mbsim.dynamic_object import NS_PER_S, DynamicObject
from mbsim.errors import ConfigurationError, NonFiniteError
from mbsim.recorder import in_trial_stage

__all__ = ["Event", "EventMonitor"]


@dataclass
class Event:
    """A registered event (``Simulation.add_event``); ``times`` (s) lists its occurrences."""

    name: str
    function: Callable[[float], float]
    direction: int = 0
    terminal: bool = False
    times: list[float] = field(default_factory=list)

    def crossed(self, before: float, after: float) -> bool:
        """Whether g going from ``before`` to ``after`` is an occurrence."""
        rising = before < 0.0 <= after
        falling = before > 0.0 >= after
        return rising if self.direction > 0 else falling if self.direction < 0 else (
            rising or falling)

    def value(self, t: float) -> float:
        """g(t), checked finite."""
        g = float(self.function(t))
        if not math.isfinite(g):
            raise NonFiniteError(f"event {self.name!r}: its function returned {g!r} at "
                                 f"t = {t:.9g} s", time=t)
        return g


_Saved = list[tuple[dict[str, Any], list[dict[str, Any]]]]


class EventMonitor:
    """A simulation's events, and the propagation that locates them."""

    def __init__(self) -> None:
        self.events: list[Event] = []
        self._values: list[float] | None = None  # g at the current time

    def add(self, name: str, function: Callable[[float], float], direction: int = 0,
            terminal: bool = False) -> Event:
        if not callable(function):
            raise ConfigurationError(f"add_event({name!r}): function must be a callable "
                                     f"g(t) -> float, got {type(function).__name__}")
        if direction not in (-1, 0, 1) or isinstance(direction, bool):
            raise ConfigurationError(f"add_event({name!r}): direction must be -1 (falling), "
                                     f"0 (either) or +1 (rising), got {direction!r}")
        if not isinstance(terminal, bool):
            raise ConfigurationError(f"add_event({name!r}): terminal must be True or False, "
                                     f"got {terminal!r}")
        if any(e.name == name for e in self.events):
            raise ConfigurationError(f"an event named {name!r} exists already")
        event = Event(name, function, int(direction), terminal)
        self.events.append(event)
        self._values = None
        return event

    def start(self, t: float) -> None:
        """At the start of a run: g of every event at the current state."""
        self._values = [e.value(t) for e in self.events]

    def propagate(self, dynamic: Sequence[DynamicObject], t_ns: int) -> int | None:
        """Propagate every dynamic object to ``t_ns``, locating the events on the
        way (module docstring); returns the time (ns) of a terminal event that
        stopped there, or None when they reached ``t_ns``."""
        if not self.events:
            for obj in dynamic:
                obj.propagate_to(t_ns)
            return None
        if self._values is None:
            raise ConfigurationError("EventMonitor.propagate before start()")
        while True:
            t0_ns = dynamic[0].time_ns if dynamic else t_ns
            if t0_ns == t_ns:  # nothing to propagate (the first tick)
                return None
            saved = _save(dynamic)
            before = self._values
            with in_trial_stage():  # the tick may lie past an event: a trial
                for obj in dynamic:
                    obj.propagate_to(t_ns)
            after = [e.value(t_ns / NS_PER_S) for e in self.events]
            hits = [k for k, e in enumerate(self.events) if e.crossed(before[k], after[k])]
            if not hits:
                for obj in dynamic:  # accepted after all: its writes, for the recorders
                    obj.publish_state()
                self._values = after
                return None
            with in_trial_stage():  # trial propagations: recorders in no task skip them
                found = {k: self._locate(self.events[k], dynamic, saved, t0_ns, t_ns,
                                         before[k], after[k]) for k in hits}
            t_e = min(found.values())
            _restore(dynamic, saved)
            for obj in dynamic:
                obj.propagate_to(t_e)
            t = t_e / NS_PER_S
            self._values = [e.value(t) for e in self.events]
            # Every event of that nanosecond occurs; the later ones are found again
            # on the rest of the interval.
            first = [self.events[k] for k, t_k in found.items() if t_k == t_e]
            for event in first:
                event.times.append(t)
            if any(event.terminal for event in first):
                return t_e
            if t_e == t_ns:
                return None

    def _locate(self, event: Event, dynamic: Sequence[DynamicObject], saved: _Saved,
                lo: int, hi: int, g_lo: float, g_hi: float) -> int:
        """The first ns in (lo, hi] at which ``event`` has occurred (it has at hi)."""
        secant = True
        while hi - lo > 1:
            width = hi - lo
            if secant and g_lo != g_hi:
                x = lo + round(width * (g_lo / (g_lo - g_hi)))
            else:
                x = lo + width // 2
            x = min(max(x, lo + 1), hi - 1)
            _restore(dynamic, saved)
            for obj in dynamic:
                obj.propagate_to(x)
            g_x = event.value(x / NS_PER_S)
            if event.crossed(g_lo, g_x):
                hi, g_hi = x, g_x
            else:
                lo, g_lo = x, g_x
            secant = hi - lo <= width // 2  # a stalled secant step: bisect next
        return hi


def _save(dynamic: Sequence[DynamicObject]) -> _Saved:
    return [(obj.state_dict(), [m.state_dict() for m in obj.dynamics_models])
            for obj in dynamic]


def _restore(dynamic: Sequence[DynamicObject], saved: _Saved) -> None:
    for obj, (state, models) in zip(dynamic, saved):
        obj.load_state_dict(state)
        for model, model_state in zip(obj.dynamics_models, models):
            model.load_state_dict(model_state)
