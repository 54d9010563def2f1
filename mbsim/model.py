"""The model base class and model-owned continuous states."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, Protocol

import numpy as np

from mbsim.errors import ConfigurationError
from mbsim.messages import InMsg, Message

__all__ = ["Model", "ContinuousState", "SwitchingModel", "SWITCH_TIME_TOLERANCE"]

#: Switch times closer than this (s) to a segment's start or to a tick are taken
#: to be there (contract item 7). Simulation times are integer nanoseconds, so a
#: switch within half of one of a tick is that tick up to float rounding.
SWITCH_TIME_TOLERANCE = 0.5e-9


class ContinuousState:
    """A continuous state owned by a model (the paper's auxiliary states x, Eq. 2).

    ``value`` holds the state at the current derivative evaluation and
    ``derivative`` is where the owning model writes dx/dt in its ``update``.
    Both are arrays of the declared shape; once the simulation is initialized
    they are views into the integrated state vector, so write them in place
    (``state.derivative[...] = ...``). Set an initial value with
    ``state.value[...] = x0`` any time before or after ``initialize()``.

    A state declared with ``noise = k > 0`` is an Ito stochastic differential
    equation ``dx = f dt + G dW`` driven by ``k`` Wiener processes of its own
    (independent of every other state's): the model writes ``G`` into
    ``diffusion`` (shape ``shape + (k,)``, state units per sqrt(s)) at the same
    evaluations as ``derivative``. Its dynamic object must be integrated by a
    stochastic integrator (:class:`mbsim.integrators.EulerMaruyama`).
    """

    def __init__(self, owner: Model, name: str, shape: tuple[int, ...], initial: Any = 0.0,
                 noise: int = 0):
        self.owner = owner
        self.name = name
        self.shape = tuple(shape)
        self.value = np.zeros(self.shape)
        self.value[...] = initial
        self.derivative = np.zeros(self.shape)
        self.noise = noise
        self.diffusion = np.zeros(self.shape + (noise,)) if noise else np.zeros(0)
        self.is_bound = False  # True once a dynamic object integrates it

    @property
    def label(self) -> str:
        return f"{self.owner.name}.{self.name}"

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=int))

    def _bind(self, value: np.ndarray, derivative: np.ndarray,
              diffusion: np.ndarray | None = None) -> None:
        """Move the state into the integrated vector (views of the given shape),
        and its diffusion into the dynamic object's (``shape + (noise,)``)."""
        value[...] = self.value
        self.value, self.derivative = value, derivative
        if diffusion is not None:
            self.diffusion = diffusion
        self.is_bound = True

    def __repr__(self) -> str:
        return f"<ContinuousState {self.label} {self.value.tolist()}>"


class SwitchingModel(Protocol):
    """A dynamics-task model that announces its switch times (:class:`Model`, item 7)."""

    name: str

    def next_switch_time(self, t: float) -> float: ...
    def begin_segment(self, t_a: float, t_b: float) -> None: ...
    def end_segment(self) -> None: ...


class Model:
    """Base class of every model: effects, flight software, recorders.

    Contract for subclasses:

    1. Declare inputs as ``InMsg`` attributes named ``*_in_msg`` (or lists of
       them named ``*_in_msgs``) and outputs as ``Message`` attributes named
       ``*_out_msg`` / ``*_out_msgs``, created in ``__init__``. The simulation
       finds them by attribute, checks that required inputs are linked at
       ``initialize()``, and can report the wiring.
    2. ``reset(t)`` is called once at ``initialize()`` with the start time (s).
       Models that write outputs before anybody reads them may write here.
    3. ``update(t)`` is called at every tick of the model's task, or at every
       derivative evaluation if the model is in a dynamics task. Read inputs
       with ``in_msg.read()``, write outputs with ``out_msg.write(...)``.
    4. Models in a dynamics task may own continuous states: call
       ``register_state`` in ``__init__`` and in ``update`` write
       ``state.derivative`` from ``state.value`` (and ``state.diffusion`` for
       a stochastic state, ``register_state(..., noise=k)``).
    5. ``state_dict()``/``load_state_dict()`` return and restore any internal
       discrete state (for checkpoints); the default covers none. The
       simulation saves continuous states and the messages a model owns
       (attributes) or reads by itself; return everything else that influences
       later outputs (integrals, previous samples, random-generator states), as
       picklable values. ``load_state_dict`` runs after ``reset`` on a model
       built by the same script.
    6. Optionally ``compiled_update()``: the update as a compiled kernel call,
       for library models whose update is fixed arithmetic on messages (see
       :mod:`mbsim.compiled.planner` for its rules); their ``update`` then runs
       that kernel (``OwnUpdate``). User models need not have one.
    7. Optionally, a dynamics-task model whose outputs jump at times it knows
       in advance (a thruster's pulse edges) announces them, so that no
       integration step straddles a jump and the integral of its output is
       exact: ``next_switch_time(t)`` returns the earliest switch time (s)
       later than ``t + SWITCH_TIME_TOLERANCE``, or ``math.inf``; and
       ``begin_segment(t_a, t_b)`` / ``end_segment()`` bracket the integration
       of each segment [t_a, t_b] (s) between switches, during which the model
       holds its outputs at their value inside the segment, so that the
       evaluations at its ends do not see the other side of a switch. The
       dynamic object (``DynamicObject.propagate_to``) splits every interval
       between ticks at these times, querying them at the start of each
       segment: they must be known then (from messages written at a tick, or
       time-tagged). A switch within ``SWITCH_TIME_TOLERANCE`` of a segment's
       start or of the interval's end (a tick) is taken to be there. Define
       all three methods or none (:class:`SwitchingModel`).
    """

    def __init__(self, name: str | None = None) -> None:
        self.name = name or type(self).__name__
        self._continuous_states: list[ContinuousState] = []

    def reset(self, t: float) -> None:
        """Called at ``initialize()``; ``t`` is the start time in seconds."""

    def update(self, t: float) -> None:
        """Called at each task tick or dynamics evaluation; ``t`` in seconds."""

    def register_state(self, name: str, shape: int | tuple[int, ...] = (), initial: Any = 0.0,
                       noise: int = 0) -> ContinuousState:
        """Declare a continuous state integrated with the multibody state.

        Only meaningful for a model in a dynamics task. Returns the state
        handle; see :class:`ContinuousState`. ``noise``: the number of Wiener
        processes driving it (0: an ordinary differential equation).
        """
        if isinstance(noise, bool) or not isinstance(noise, (int, np.integer)) or noise < 0:
            raise ConfigurationError(f"{self.name}.register_state({name!r}): noise must be an "
                                     f"integer >= 0 (Wiener processes), got {noise!r}")
        if not hasattr(self, "_continuous_states"):
            raise ConfigurationError(
                f"{type(self).__name__}.__init__ must call super().__init__() "
                "before register_state()")
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        if any(s.name == name for s in self._continuous_states):
            raise ConfigurationError(f"{self.name} already has a state named {name!r}")
        state = ContinuousState(self, name, shape, initial, int(noise))
        self._continuous_states.append(state)
        return state

    @property
    def continuous_states(self) -> list[ContinuousState]:
        return list(getattr(self, "_continuous_states", ()))

    def input_messages(self) -> Iterator[InMsg]:
        """Every ``InMsg`` held by this model (attributes and lists of them)."""
        for value in vars(self).values():
            if isinstance(value, InMsg):
                yield value
            elif isinstance(value, (list, tuple)):
                yield from (v for v in value if isinstance(v, InMsg))

    def output_messages(self) -> Iterator[Message]:
        for value in vars(self).values():
            if isinstance(value, Message):
                yield value
            elif isinstance(value, (list, tuple)):
                yield from (v for v in value if isinstance(v, Message))

    def state_dict(self) -> dict[str, Any]:
        """Internal discrete state for checkpoints (continuous states excluded)."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what ``state_dict`` returned."""

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}>"
