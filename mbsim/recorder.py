"""Recorders: a message's time history (``msg.recorder()``, ``from mbsim import Recorder``).

A sample is taken by the ``OP_RECORD`` kernel of :mod:`mbsim.compiled.interpreter`,
whether the recorder samples at a task's ticks (fused with the task's other
compiled models) or records every write of its message (run alone at each write).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mbsim import timeseries
from mbsim.arena import ArenaSlot, bump_wiring
from mbsim.compiled.interpreter import OP_RECORD
from mbsim.compiled.planner import CompiledUpdate, OwnUpdate
from mbsim.errors import ConfigurationError, unknown_field

if TYPE_CHECKING:
    from mbsim.messages import Field

__all__ = ["Recorder"]


#: How deep the Python code runs inside dynamic objects' trial-stage evaluations.
_TRIAL_STAGES = [0]


@contextlib.contextmanager
def in_trial_stage() -> Iterator[None]:
    """Mark the writes made inside as an integrator's trial stage's (see Recorder)."""
    _TRIAL_STAGES[0] += 1
    try:
        yield
    finally:
        _TRIAL_STAGES[0] -= 1


class Recorder:
    """Records a message's time history.

    After a run: ``rec.times`` (s, shape (n,)) and every field as an attribute with
    a leading time axis, e.g. ``rec.r_BN_N`` of shape (n, 3). Storage grows by
    doubling, so memory is proportional to what is recorded.

    Sampling: a recorder that is not in a task records every write of the
    message that belongs to an accepted state: the writes of a dynamic object's
    publish at each tick and of the models that run at ticks, not the
    integrator's trial stages (intermediate Runge-Kutta states, rejected steps),
    unless ``trial_stages=True``. Added to a task, it takes one sample per task
    tick.

    Saving: :meth:`to_parquet` writes one table, a ``t`` column (s) and one float64
    column per field component, named as the field writes it: ``sigma_BR_1`` ..
    ``sigma_BR_3`` for a vector, ``I_B_11`` .. ``I_B_33`` (row-major) for a matrix,
    ``state`` for a scalar; each field's unit is kept in the file's metadata
    (:mod:`mbsim.timeseries`). ``mbsim.timeseries.read_parquet(path)`` reads it back
    as ``{"t": times, field: history}``, bit for bit. :meth:`to_pandas` gives the
    same columns as a DataFrame (pandas is not one of mbsim's dependencies).

    Args:
        msg: The :class:`~mbsim.messages.Message` recorded.
        max_samples: Samples kept at most (later ones are dropped); None: no limit.
        trial_stages: Also record the writes of the integrator's trial stages
            (a recorder in no task only; their times repeat and go back).
    """

    def __init__(self, msg: Any, max_samples: int | None = None,
                 trial_stages: bool = False) -> None:
        self.msg = msg
        self.trial_stages = trial_stages
        self.name = f"recorder of {msg.name}"
        self.max_samples = max_samples
        self._data = np.empty((16, msg._size))
        # The sample count, in the arena so that a compiled update can advance it.
        self._count = ArenaSlot(1, fill=0.0)
        self._sampled = False
        self._own = OwnUpdate(self)
        msg._recorders.append(self)
        bump_wiring()  # precomputed write plans must learn about the recorder

    # Called by Simulation.add_model_to_task: switch from per-write to per-tick.
    def _attach_to_task(self) -> None:
        if not self._sampled:
            self._sampled = True
            self.msg._recorders.remove(self)
            bump_wiring()

    @property
    def _n(self) -> int:
        return int(self._count.values[0])

    @_n.setter
    def _n(self, n: int) -> None:
        self._count.values[0] = n

    def reset(self, t: float) -> None:
        pass

    def update(self, t: float) -> None:
        """Take a sample of the message, with time ``t`` (s)."""
        self._record(t)

    def reserve(self, n: int) -> None:
        """Make room for ``n`` more samples (``Simulation.run`` reserves a run's ticks,
        so that the compiled update never finds its storage full)."""
        need = self._n + n if self.max_samples is None else min(self._n + n, self.max_samples)
        if need > len(self._data):
            self._resize(max(need, 2 * len(self._data)))

    def _resize(self, rows: int) -> None:
        data = np.empty((rows, self.msg._size))
        data[: self._n] = self._data[: self._n]
        self._data = data
        bump_wiring()  # compiled updates hold the storage's address: rebuild them

    def compiled_update(self) -> CompiledUpdate:
        """One sample (see :mod:`mbsim.compiled`): the storage must have room
        (:meth:`reserve`, or the growth in :meth:`_record`)."""
        cu = CompiledUpdate(OP_RECORD, self)
        cu.ints.append(cu.slot_offset(self.msg))
        cu.int(self.msg._size, self._data.ctypes.data, len(self._data))
        cu.slot(self._count)
        cu.int(-1 if self.max_samples is None else self.max_samples)
        cu.keep.append(self._data)
        return cu

    def _on_write(self, msg: Any) -> None:
        if self.trial_stages or not _TRIAL_STAGES[0]:
            self._record(msg.buffer[0])

    def _record(self, t: float) -> None:
        """A sample at ``t`` (s) by the kernel, after doubling full storage."""
        full = self._n == len(self._data)
        if full and (self.max_samples is None or self._n < self.max_samples):
            self._resize(2 * len(self._data))
        self._own(t)

    def clear(self) -> None:
        self._n = 0

    def __len__(self) -> int:
        return self._n

    @property
    def times(self) -> np.ndarray:
        """Sample times (s), shape (n,)."""
        return self._data[: self._n, 0].copy()

    def __getattr__(self, name: str) -> np.ndarray:
        if name.startswith("_"):
            raise AttributeError(name)
        msg = self.__dict__["msg"]
        if name not in type(msg)._offsets:
            raise AttributeError(unknown_field(type(msg).__name__, name, msg.fields))
        return self._history(msg._field(name))

    def _history(self, f: Field) -> np.ndarray:
        """Field ``f``'s samples, shape (n, *f.shape) (a copy)."""
        start = type(self.msg)._offsets[f.name]
        return self._data[: self._n, start : start + f.size].reshape(self._n, *f.shape).copy()

    def series(self) -> dict[str, np.ndarray]:
        """``{"t": times, field: history, ...}``, every field of the message in order."""
        fields = type(self.msg).fields
        if any(f.name == "t" for f in fields):
            raise ConfigurationError(f"{self.name}: the message has a field named 't', which "
                                     "is the time column of a saved table; rename the field")
        return {"t": self.times, **{f.name: self._history(f) for f in fields}}

    def to_parquet(self, path: str | Path) -> Path:
        """Write the history to the Parquet file ``path`` (columns: see the class); returns it."""
        units = {f.name: f.unit for f in type(self.msg).fields}
        return timeseries.write_parquet(path, self.series(), units)

    def to_pandas(self) -> Any:
        """The history as a pandas DataFrame with the columns of :meth:`to_parquet`."""
        return timeseries.to_pandas(self.series())

    def state_dict(self) -> dict[str, Any]:
        return {"data": self._data[: self._n].copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        data = state["data"]
        self._n = 0
        self._resize(max(16, 2 * len(data)))
        self._data[: len(data)] = data
        self._n = len(data)
