"""The simulation: fixed-rate tasks, and the clock that drives them.

Scheduling rules (documented once here):

* Time is kept in integer nanoseconds; the API takes and returns seconds.
* A task with period P fires at t = k P, k = 0, 1, 2, ... (from t = 0).
* At each tick time t, first every dynamic object (scene) is propagated from
  its current time to t and publishes its outputs; then the tasks due at t run
  in order of decreasing task priority (ties: creation order); within a task,
  models run in order of decreasing model priority (ties: insertion order).
  Library models with a compiled update run in that same order, consecutive
  ones in one compiled call (:mod:`mbsim.compiled`); their parameters are read
  when ``run`` starts and when the wiring changes.
* ``run(until=T)`` runs every tick with t <= T. It can be called repeatedly
  (staged scenarios run in legs); legs give bit-identical results to one run.
  A terminal event (``add_event``, :mod:`mbsim.events`) ends it earlier.
"""

from __future__ import annotations

import copy
import math
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mbsim import plain_data
from mbsim.compiled.jit import as_python
from mbsim.compiled.planner import FUSED, ModelSequence, combine
from mbsim.compiled.scene_kernels import tick_ns
from mbsim.dynamic_object import NS_PER_S, DynamicObject
from mbsim.errors import (
    CheckpointError,
    ConfigurationError,
    FileFormatError,
    NonFiniteError,
    SlowPathWarning,
    unknown_name,
)
from mbsim.events import Event, EventMonitor
from mbsim.messages import Message, Recorder, wiring_version
from mbsim.model import Model
from mbsim.wiring_checks import check_scene_inputs_written, check_sources_propagated

__all__ = ["Simulation", "Task", "seconds_to_ns"]

_tick_ns = as_python(tick_ns)  # the compiled tick loop runs the same function

#: Called with every Simulation as its initialize() begins, before the wiring checks,
#: so that a tool can attach recorders to a scenario it runs without changing it
#: (``mbsim.video.capture``: ``mbsim run NAME --video``). Add and remove in pairs.
INITIALIZE_HOOKS: list[Callable[[Simulation], None]] = []


def seconds_to_ns(seconds: float, what: str = "time") -> int:
    """Convert seconds to integer nanoseconds, rejecting non-finite or negative values."""
    if not isinstance(seconds, (int, float)) or not math.isfinite(seconds) or seconds < 0:
        raise ConfigurationError(f"{what} must be a finite number of seconds >= 0, got {seconds!r}")
    return round(seconds * NS_PER_S)


@dataclass
class Task:
    """A group of models run together at a fixed period."""

    name: str
    period_ns: int  # the period rounded to ns (tick times round k period, see next_ns)
    priority: int = 0
    order: int = 0
    entries: list[tuple[int, int, Any]] = field(default_factory=list)
    ticks: int = 0  # ticks already run
    sequence: ModelSequence = field(default_factory=ModelSequence)  # built by Simulation.run

    period: float = 0.0  # s, as given

    @property
    def next_ns(self) -> int:
        """Time (ns) of the next tick: ``tick_ns(ticks, period)``."""
        return _tick_ns(self.ticks, self.period)

    @property
    def models(self) -> list[Any]:
        return [m for _, _, m in self.entries]


class Simulation:
    """Holds tasks and models, and runs them.

    The simulation keeps strong references to everything added to it, so a
    model the user script drops stays alive as long as the simulation.

    Args:
        progress: Show a progress bar during ``run``. ``None`` (default) shows it
            only when standard error is a terminal.
    """

    def __init__(self, progress: bool | None = None) -> None:
        self.tasks: list[Task] = []
        self._initialized = False
        self.time_ns = 0
        self.progress = progress
        self._warned: set[str] = set()  # slow paths warned of (see _warn_slow_paths)
        self._events = EventMonitor()

    # -- building --------------------------------------------------------------
    def add_task(self, name: str, period: float, priority: int = 0) -> Task:
        """Create a task firing every ``period`` seconds from t = 0."""
        if any(t.name == name for t in self.tasks):
            raise ConfigurationError(f"a task named {name!r} exists already")
        period_ns = seconds_to_ns(period, f"period of task {name!r}")
        if period_ns == 0:
            raise ConfigurationError(f"period of task {name!r} must be > 0 s, got {period!r}")
        task = Task(name, period_ns, priority, len(self.tasks), period=float(period))
        if self._initialized:
            task.ticks = -(-self.time_ns // period_ns)
            while task.next_ns < self.time_ns:  # (k period_ns may round below k period)
                task.ticks += 1
        self.tasks.append(task)
        self.tasks.sort(key=lambda t: (-t.priority, t.order))
        return task

    def get_task(self, name: str) -> Task:
        for task in self.tasks:
            if task.name == name:
                return task
        raise unknown_name("task", name, [t.name for t in self.tasks])

    def add_model_to_task(self, task_name: str, model: Model | Recorder,
                          priority: int = -1) -> None:
        """Run ``model.update(t)`` at every tick of the task; higher priority first."""
        task = self.get_task(task_name)
        if not hasattr(model, "update") or not hasattr(model, "reset"):
            raise TypeError(
                f"add_model_to_task expects a Model or Recorder, got {type(model).__name__}")
        if any(m is model for t in self.tasks for _, _, m in t.entries):
            raise ConfigurationError(f"{getattr(model, 'name', model)} is already in a task")
        if isinstance(model, Recorder):
            model._attach_to_task()
        task.entries.append((-priority, len(task.entries), model))
        task.entries.sort(key=lambda e: (e[0], e[1]))
        task.sequence = ModelSequence(task.models)
        if self._initialized:
            self._check_inputs(model)
            model.reset(self.time)

    def add_event(self, name: str, function: Callable[[float], float], *, direction: int = 0,
                  terminal: bool = False) -> Event:
        """Locate the zero crossings of ``function(t)`` (a float of the time in s and
        of the state, read through messages) to 1 ns (:mod:`mbsim.events`).

        Args:
            name: The event's name.
            function: g(t) -> float.
            direction: +1 rising crossings only, -1 falling only, 0 both.
            terminal: Whether ``run`` stops at the first occurrence.

        Returns the :class:`~mbsim.events.Event`; its ``times`` (s) list the occurrences.
        """
        return self._events.add(name, function, direction, terminal)

    @property
    def models(self) -> list[Any]:
        return [m for t in self.tasks for m in t.models]

    @property
    def dynamic_objects(self) -> list[DynamicObject]:
        return [m for m in self.models if isinstance(m, DynamicObject)]

    @property
    def time(self) -> float:
        """Current simulation time (s): the last tick run, or a terminal event's time."""
        return self.time_ns / NS_PER_S

    # -- running -------------------------------------------------------------------
    @staticmethod
    def _check_inputs(model: Any) -> None:
        if isinstance(model, Model):
            for inp in model.input_messages():
                inp.check()

    def initialize(self) -> None:
        """Check wiring, reset every model at t = 0 and publish initial outputs."""
        if self._initialized:
            raise ConfigurationError("initialize() was called already; build a new Simulation "
                                     "to start over, or use save_state/load_state")
        if not self.tasks:
            raise ConfigurationError("the simulation has no tasks: add_task(name, period) first")
        for hook in list(INITIALIZE_HOOKS):
            hook(self)
        for model in self.models:
            self._check_inputs(model)
        check_sources_propagated(self.models)
        # Dynamic objects first: their outputs (kinematics) exist before anybody reads them.
        for obj in self.dynamic_objects:
            obj.reset(0.0)
        for model in self.models:
            if not isinstance(model, DynamicObject):
                model.reset(0.0)
        for obj in self.dynamic_objects:
            obj.start(0.0)
        self._initialized = True

    def run(self, until: float) -> None:
        """Run every tick up to and including ``until`` (s)."""
        if not self._initialized:
            self.initialize()
        until_ns = seconds_to_ns(until, "until")
        if until_ns < self.time_ns:
            raise ConfigurationError(f"until = {until} s is before the current time {self.time} s")
        dynamic = self.dynamic_objects
        tasks = self.tasks
        for task in tasks:
            ticks = max(0, (until_ns - task.next_ns) // task.period_ns + 1)
            for model in task.models:
                if isinstance(model, Recorder):
                    model.reserve(ticks)  # the storage this run fills, allocated once
            task.sequence = ModelSequence(task.models)  # parameters set since the last run apply
        for obj in dynamic:
            obj._dynamics_sequence.invalidate()
        check_scene_inputs_written(self.models)
        self._warn_slow_paths()
        bar = self._progress_bar(until_ns)
        # The rest of the run is one compiled call where the scene can run it and
        # every task is one program past its input check (mbsim.compiled.planner,
        # rule 3: most pass when built; a program reading another task's output
        # passes at its first tick). Until then ticks run in Python, and the
        # compiled loop is tried again only when a plan changed since the last
        # try, not at every tick. A progress bar wants Python's ticks.
        compilable = bar is None and len(dynamic) == 1 and not self._events.events
        self._events.start(self.time)
        tried: tuple[int, ...] | None = None
        while True:
            if compilable and tried != (plans := self._plan_changes(dynamic[0])):
                if self._run_compiled(dynamic[0], until_ns):
                    break
                tried = plans
            t_ns = min(task.next_ns for task in tasks)
            if t_ns > until_ns:
                break
            try:
                stopped = self._events.propagate(dynamic, t_ns)
            except NonFiniteError as exc:
                self._name_writer(exc)
                raise
            if stopped is not None:  # a terminal event, before the tick
                self.time_ns = stopped
                break
            t = t_ns / NS_PER_S
            for task in tasks:
                if task.next_ns == t_ns:
                    task.sequence.run(t)
                    task.ticks += 1
            if bar is not None:
                bar.update((t_ns - self.time_ns) / NS_PER_S)
            self.time_ns = t_ns
        if bar is not None:
            bar.close()

    def describe(self) -> str:
        """Where each task's models and each dynamic object's evaluation run:
        fused in a compiled program, their own kernel alone, or Python, and why
        (the report a :class:`~mbsim.errors.SlowPathWarning` points to)."""
        lines = [f"Simulation at t = {self.time:.9g} s"]
        for task in self.tasks:
            lines.append(f"task {task.name!r}, every {task.period:.9g} s, priority "
                         f"{task.priority}:")
            for model, where, reason in task.sequence.placements():
                lines.append(f"  [{where}] {getattr(model, 'name', model)}"
                             + (f": {reason}" if reason else ""))
        dynamic = self.dynamic_objects
        for obj in dynamic:
            lines += obj.describe()
        if self._events.events:
            lines.append("tick loop: Python (events are checked at every tick: "
                         + ", ".join(e.name for e in self._events.events) + ")")
        elif len(dynamic) != 1:
            lines.append(f"tick loop: Python ({len(dynamic)} dynamic objects; the compiled "
                         "loop runs one)")
        elif any(where != FUSED for task in self.tasks
                 for _, where, _ in task.sequence.placements()):
            lines.append("tick loop: Python (a task has models outside its compiled program)")
        return "\n".join(lines)

    def _warn_slow_paths(self) -> None:
        """Warn, once per simulation, of library code that runs Python arithmetic
        where mbsim has a compiled path (a user's own Python model is no news)."""
        found = [f"{getattr(model, 'name', model)} (task {task.name!r}) runs in Python: {reason}"
                 for task in self.tasks for model, reason in task.sequence.fallbacks()]
        for obj in self.dynamic_objects:
            found += obj.slow_paths()
        for text in found:
            if text not in self._warned:
                self._warned.add(text)
                warnings.warn(f"{text}. The results are the same, only slower; "
                              "sim.describe() lists what runs where.", SlowPathWarning,
                              stacklevel=3)

    def _plan_changes(self, obj: DynamicObject) -> tuple[int, ...]:
        """What the compiled loop's eligibility depends on: the wiring and every
        sequence's plan (a counter each, see ``ModelSequence.changes``)."""
        return (wiring_version(), obj._dynamics_sequence.changes,
                *(task.sequence.changes for task in self.tasks))

    def _run_compiled(self, obj: DynamicObject, until_ns: int) -> bool:
        """Run to ``until_ns`` in one compiled call if every task is one compiled
        program and ``obj`` can propagate itself in compiled code; False if not."""
        run_ticks = getattr(obj, "run_ticks", None)
        if run_ticks is None:
            return False
        tasks = self.tasks
        ticks = np.array([task.ticks for task in tasks], dtype=np.int64)
        kept = []  # the combined program, alive while its kernels run

        def schedule() -> tuple | None:
            combined = combine([task.sequence for task in tasks])
            if combined is None:
                return None
            args, firsts, stops, program = combined
            kept.append(program)
            periods = np.array([task.period for task in tasks])
            return periods, ticks, firsts, stops, args

        try:
            ran = run_ticks(until_ns, schedule)
        except NonFiniteError as exc:
            self._name_writer(exc)
            raise
        finally:
            for task, n in zip(tasks, ticks.tolist()):
                task.ticks = n
            ran_ticks = [(n - 1) * task.period_ns for task, n in zip(tasks, ticks.tolist()) if n]
            self.time_ns = max(ran_ticks + [self.time_ns])
        return ran

    def _name_writer(self, exc: NonFiniteError) -> None:
        """Add the model that writes the non-finite message (if known) to ``exc``."""
        if exc.message is None:
            return
        for task in self.tasks:
            for owner in task.models:
                where = [(owner, f"task {task.name!r}")]
                if isinstance(owner, DynamicObject):
                    where += [(m, f"dynamics task of {owner.name!r}")
                              for m in owner.dynamics_models]
                for model, place in where:
                    if isinstance(model, Model) and any(
                            m is exc.message for m in model.output_messages()):
                        writer = f"; that message is written by model {model.name!r} ({place})"
                        text = str(exc.args[0])
                        head, sep, tail = text.partition(". State: ")
                        exc.args = (head + writer + sep + tail if sep else text + writer,)
                        return

    def _progress_bar(self, until_ns: int) -> Any:
        show = self.progress if self.progress is not None else sys.stderr.isatty()
        if not show or until_ns == self.time_ns:
            return None
        from tqdm import tqdm

        return tqdm(total=(until_ns - self.time_ns) / NS_PER_S, unit="sim s",
                    initial=0, leave=False, mininterval=0.5)

    # -- checkpoints -----------------------------------------------------------
    # What a checkpoint holds: the clock and task counters; every model's
    # ``state_dict()`` (for dynamic objects: time, the integrated state vector
    # with every model-owned continuous state, and the integrator's state such as
    # the next adaptive step); the slot of every message a model owns or reads
    # (payload and write time); the samples of every recorder. It also holds the
    # layout of the simulation it came from (tasks, models, messages, state
    # names), so that loading it into a simulation built differently fails with
    # the first difference instead of restoring values into the wrong places.
    #
    # Discrete state a model keeps outside its messages must come back through
    # its state_dict/load_state_dict (the flight-software models implement them);
    # messages a model writes must be its attributes (``*_out_msg``) to be saved.
    def state_dict(self) -> dict[str, Any]:
        """The whole run state, as plain Python and numpy objects (independent copies)."""
        if not self._initialized:
            raise ConfigurationError("initialize() the simulation before saving its state")
        models, messages, recorders = self._checkpoint_parts()
        return {
            "format": _CHECKPOINT_FORMAT,
            "version": _CHECKPOINT_VERSION,
            "layout": self._layout(models, messages, recorders),
            "time_ns": self.time_ns,
            "ticks": {t.name: t.ticks for t in self.tasks},
            "models": [copy.deepcopy(m.state_dict()) if hasattr(m, "state_dict") else {}
                       for m in models],
            "messages": [msg.buffer.copy() for msg in messages],
            "recorders": [rec.state_dict() for rec in recorders],
        }

    def load_state_dict(self, state: dict[str, Any], origin: str = "the checkpoint") -> None:
        """Restore what :meth:`state_dict` returned, into a simulation built by the same
        script (and initialized). CheckpointError names the first difference otherwise."""
        if not self._initialized:
            raise ConfigurationError("initialize() the simulation before loading a state "
                                     "(load_state does it for you)")
        if not isinstance(state, dict) or state.get("format") != _CHECKPOINT_FORMAT:
            raise CheckpointError(f"{origin} is not an mbsim checkpoint")
        if state.get("version") != _CHECKPOINT_VERSION:
            raise CheckpointError(
                f"{origin} has checkpoint format version {state.get('version')!r}; this mbsim "
                f"reads version {_CHECKPOINT_VERSION}")
        models, messages, recorders = self._checkpoint_parts()
        layout = state.get("layout")
        if not isinstance(layout, dict) or not all(isinstance(v, list) for v in layout.values()):
            raise CheckpointError(f"{origin} is malformed: its layout is not a dict of lists")
        _compare_layouts(self._layout(models, messages, recorders), layout, origin)
        _check_parts(state, [t.name for t in self.tasks], models, messages, recorders, origin)
        state = copy.deepcopy(state)  # the simulation must not share arrays with the caller
        for name, ticks in state["ticks"].items():
            self.get_task(name).ticks = ticks
        for msg, buf in zip(messages, state["messages"], strict=True):
            msg.buffer[:] = buf
        for rec, s in zip(recorders, state["recorders"], strict=True):
            rec.load_state_dict(s)
        # Dynamic objects last: restoring their state republishes their outputs.
        ordered = sorted(zip(models, state["models"]),
                         key=lambda e: isinstance(e[0], DynamicObject))
        for model, s in ordered:
            if hasattr(model, "load_state_dict"):
                try:
                    model.load_state_dict(s)
                except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
                    raise CheckpointError(
                        f"{origin} is malformed: the state of {_describe(model)} does not load "
                        f"({type(exc).__name__}: {exc}); the simulation is now partly "
                        "restored: build it again") from None
        self.time_ns = state["time_ns"]

    def save_state(self, path: str | Path) -> None:
        """Write a checkpoint that ``load_state`` restores bit for bit.

        The file is :meth:`state_dict` as plain-data JSON (:mod:`mbsim.plain_data`:
        arrays as their bytes, every float exact), so reading it cannot run code:
        a checkpoint from anyone can be opened. A model's ``state_dict`` must hold
        numbers, strings, None, numpy arrays of numbers, and lists, tuples and
        dicts of these (ConfigurationError names the part that does not). The file
        is written to a temporary name and renamed, so an interrupted save leaves
        any earlier checkpoint at ``path`` intact.
        """
        plain_data.write_json(path, self.state_dict(), "the simulation's state_dict()")

    def load_state(self, path: str | Path) -> None:
        """Restore a checkpoint written by ``save_state``.

        Build the simulation with the same script first; ``initialize()`` is called
        if it was not. The run then continues exactly as the saved one would have.
        A file that is not an mbsim checkpoint, or is malformed, raises
        CheckpointError; nothing in it is executed.
        """
        path = Path(path)
        origin = f"checkpoint {str(path)!r}"
        try:
            state = plain_data.read_json(path)
        except FileFormatError as exc:
            raise CheckpointError(f"cannot read {origin}: {exc}") from None
        if not self._initialized:
            self.initialize()
        self.load_state_dict(state, origin=origin)

    def _all_models(self) -> list[Any]:
        out: list[Any] = []
        for model in self.models:
            out.append(model)
            if isinstance(model, DynamicObject):
                out.extend(model.dynamics_models)
        return out

    def _checkpoint_parts(self) -> tuple[list[Any], list[Message], list[Recorder]]:
        """Models (tasks, then dynamics tasks), messages and per-write recorders, in a
        deterministic order that depends only on how the simulation was built."""
        models = self._all_models()
        messages = self._all_messages(models)
        recorders: list[Recorder] = []
        for msg in messages:
            recorders.extend(msg._recorders)
        return models, messages, recorders

    @staticmethod
    def _all_messages(models: list[Any]) -> list[Message]:
        seen: dict[int, Message] = {}
        for model in models:
            if isinstance(model, Model):
                for msg in model.output_messages():
                    seen.setdefault(id(msg), msg)
                for inp in model.input_messages():
                    if inp.source is not None:
                        seen.setdefault(id(inp.source), inp.source)
            elif isinstance(model, Recorder):
                seen.setdefault(id(model.msg), model.msg)
        return list(seen.values())

    def _layout(self, models: list[Any], messages: list[Message],
                recorders: list[Recorder]) -> dict[str, list[Any]]:
        """What must be equal for a checkpoint to fit, as comparable plain values."""
        dynamic = []
        for obj in models:
            if isinstance(obj, DynamicObject):
                names = obj._config_names_y() + obj.tangent_names()[obj.n_tc :]
                dynamic.append((obj.name, type(obj.integrator).__name__,
                                getattr(obj, "backend_name", None), tuple(names)))
        return {
            "task": [(t.name, t.period_ns, t.priority) for t in self.tasks],
            "model": [_describe(m) for m in models],
            "message": [f"{type(m).__name__} {m.name!r} ({m._size - 1} values)" for m in messages],
            "recorder": [f"{r.name} ({r.msg._size - 1} values)" for r in recorders],
            "dynamic object": dynamic,
        }


_CHECKPOINT_FORMAT = "mbsim checkpoint"
# 2: state names bus.r_x ... (was busFree.v_x (position)); 3: plain-data JSON (was a pickle)
_CHECKPOINT_VERSION = 3


def _describe(model: Any) -> str:
    return f"{type(model).__name__} {getattr(model, 'name', '')!r}"


def _check_parts(state: dict[str, Any], tasks: list[str], models: list[Any],
                 messages: list[Message], recorders: list[Recorder], origin: str) -> None:
    """Raise CheckpointError unless the clock, task counters, message slots and recorder
    samples of ``state`` have the types and shapes of this simulation's (a file that
    passed the layout check can still have been edited)."""
    def bad(what: str) -> CheckpointError:
        return CheckpointError(f"{origin} is malformed: {what}")

    time_ns = state.get("time_ns")
    if type(time_ns) is not int or time_ns < 0:
        raise bad(f"time_ns must be an integer >= 0, got {time_ns!r}")
    ticks = state.get("ticks")
    if (not isinstance(ticks, dict) or sorted(ticks) != sorted(tasks)
            or not all(type(n) is int and n >= 0 for n in ticks.values())):
        raise bad(f"ticks must map each task ({', '.join(tasks)}) to an integer >= 0")
    parts = {"models": len(models), "messages": len(messages), "recorders": len(recorders)}
    for key, n in parts.items():
        if not isinstance(state.get(key), list) or len(state[key]) != n:
            raise bad(f"{key} must be a list of {n}")
    for msg, buf in zip(messages, state["messages"]):
        if (not isinstance(buf, np.ndarray) or buf.dtype != msg.buffer.dtype
                or buf.shape != msg.buffer.shape):
            raise bad(f"message {msg.name!r} needs a {msg.buffer.dtype} array of shape "
                      f"{msg.buffer.shape}")
    for rec, s in zip(recorders, state["recorders"]):
        data = s.get("data") if isinstance(s, dict) else None
        if (not isinstance(data, np.ndarray) or data.dtype != np.float64 or data.ndim != 2
                or data.shape[1] != rec.msg._size):
            raise bad(f"recorder {rec.name!r} needs float64 samples of {rec.msg._size} columns")
    if not all(isinstance(s, dict) for s in state["models"]):
        raise bad("every model's state must be a dict")


def _compare_layouts(here: dict[str, list[Any]], saved: dict[str, list[Any]], origin: str) -> None:
    """Raise CheckpointError naming the first difference between two layouts."""
    hint = "load it into a simulation built by the same script"
    for kind, ours in here.items():
        theirs = saved.get(kind, [])
        for i, (a, b) in enumerate(zip(ours, theirs)):
            if a != b:
                if kind == "dynamic object":
                    a, b = _dynamic_difference(a, b)
                raise CheckpointError(
                    f"{origin} was saved from a different simulation: {kind} #{i} is {a} here "
                    f"but {b} in the checkpoint; {hint}")
        if len(ours) != len(theirs):
            raise CheckpointError(
                f"{origin} was saved from a different simulation: it holds {len(theirs)} "
                f"{kind}s, this simulation {len(ours)}; {hint}")


def _dynamic_difference(a: tuple, b: tuple) -> tuple[str, str]:
    labels = ("name", "integrator", "backend")
    for label, x, y in zip(labels, a, b):
        if x != y:
            return f"{a[0]!r} with {label} {x!r}", f"{y!r}"
    names_a, names_b = a[3], b[3]
    if len(names_a) != len(names_b):
        return (f"{a[0]!r} with {len(names_a)} states", f"{len(names_b)}")
    i = next(k for k, (x, y) in enumerate(zip(names_a, names_b)) if x != y)
    return f"{a[0]!r} with state {i} {names_a[i]!r}", f"{names_b[i]!r}"
