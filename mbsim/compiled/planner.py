"""Compiled model updates: a task's library models run in one compiled call.

A Python model update costs 3-20 us on 3-vectors, mostly interpreter and numpy
call overhead; at 10 Hz flight software and four evaluations per step that is
more than the dynamics. A model may therefore also describe its update as a
:class:`CompiledUpdate`: an opcode of :mod:`mbsim.compiled.interpreter` with the arena
offsets of the message fields it reads and writes and its parameters.
:class:`ModelSequence` runs a list of models in order (a task, or a scene's
dynamics task) and executes each run of consecutive compiled models as one
program, in one call; other models (user models, models in a configuration
their kernel does not cover) run their Python ``update`` in between, so the
order, and with it the result, is that of the Python models.

Rules (for implementers of ``Model.compiled_update``):

1. ``compiled_update()`` returns a :class:`CompiledUpdate` computing exactly
   what ``update`` computes, or None where it cannot (the model then runs in
   Python). It is called when the sequence is built: at the start of every
   ``Simulation.run`` and whenever the wiring changes, so parameter changes
   between runs take effect; a parameter changed *during* a run by another
   model is not seen until the next run.
2. All state the kernel changes lives in messages or model-owned
   :class:`~mbsim.messages.ArenaSlot` s (the arena), or is a continuous state
   of a dynamic object (addressed by pointer into its state vectors, which are
   only reallocated at reset); a model with other internal state returns None.
3. Until every input a program reads has been written, a model whose input
   was not runs its Python ``update`` instead, so that reading it raises the
   usual error naming the input (a kernel would read NaN).

A model whose output message has a per-write recorder, or whose messages lie
in another arena block, runs in Python (a kernel notifies no recorder).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

import numpy as np

import mbsim.compiled
from mbsim.compiled import interpreter as _mk
from mbsim.messages import _ARENA, ArenaSlot, InMsg, Message, wiring_version

__all__ = ["CompiledUpdate", "ModelSequence", "set_copy_update", "combine", "NO_PROGRAM"]

class CompiledUpdate:
    """A model's update as one kernel of :mod:`mbsim.compiled.interpreter`.

    Build it with the offset helpers, in the layout the opcode documents::

        cu = CompiledUpdate(OP_..., model)
        cu.field(self.x_in_msg, "sigma_BN"); cu.stamp(self.y_out_msg); cu.floats(K, P)

    Args:
        op: The opcode.
        model: The model (for error messages).
    """

    def __init__(self, op: int, model: Any) -> None:
        self.op = op
        self.model = model
        self.ints: list[int] = []
        self.params: list[float] = []
        self.messages: list[Message | ArenaSlot] = []  # everything addressed in the arena
        self.outputs: list[Message] = []
        self.keep: list[Any] = []  # arrays the kernel addresses by pointer: kept alive

    def _msg(self, msg: Message | InMsg) -> Message:
        src = msg.source if isinstance(msg, InMsg) else msg
        if src is None:  # unlinked required input: the Python update raises about it
            raise _Unlinked
        self.messages.append(src)
        return src

    def field_offset(self, msg: Message | InMsg, name: str) -> int:
        """Arena offset of field ``name``'s first element of ``msg`` (or an input's source)."""
        src = self._msg(msg)
        return src._offset + type(src)._offsets[name]

    def slot_offset(self, msg: Message) -> int:
        """Arena offset of the slot (write time, then the fields) of a message read."""
        return self._msg(msg)._offset

    def time_offset(self, msg: Message) -> int:
        """Arena offset of the write time of ``msg``, an output of the model."""
        src = self._msg(msg)
        self.outputs.append(src)
        return src._offset

    def field(self, msg: Message | InMsg, name: str) -> CompiledUpdate:
        self.ints.append(self.field_offset(msg, name))
        return self

    def stamp(self, msg: Message) -> CompiledUpdate:
        self.ints.append(self.time_offset(msg))
        return self

    def slot(self, slot: ArenaSlot) -> CompiledUpdate:
        """The arena offset of a model-owned :class:`~mbsim.messages.ArenaSlot`."""
        self.messages.append(slot)
        self.ints.append(slot._offset)
        return self

    def int(self, *values: int) -> CompiledUpdate:
        self.ints.extend(int(v) for v in values)
        return self

    def floats(self, *values: Any) -> CompiledUpdate:
        for v in values:
            self.params.extend(np.asarray(v, dtype=float).reshape(-1).tolist())
        return self

    def block(self) -> int | None:
        """The arena block of every message addressed (``ANY_BLOCK`` if none);
        None if they span several."""
        blocks = {m._block_id for m in self.messages}
        if not blocks:
            return ANY_BLOCK
        return blocks.pop() if len(blocks) == 1 else None


ANY_BLOCK = -1  # an update that addresses no arena slot fits a program of any block


def _join(a: int | None, b: int | None) -> int | None:
    """The block of a program holding updates of blocks a and b; None: they cannot share one."""
    if a is None or b is None:
        return None
    if a == ANY_BLOCK or b == ANY_BLOCK or a == b:
        return b if a == ANY_BLOCK else a
    return None


class _Unlinked(Exception):
    pass


class _Program:
    """Consecutive compiled updates as the arrays of :func:`mbsim.compiled.interpreter.run_program`."""

    def __init__(self, models: list[Any], updates: list[CompiledUpdate], block: int,
                 changes: list[int] | None = None) -> None:
        self._changes = changes if changes is not None else [0]  # the owner's counter
        self.models = models
        self.updates = updates
        self.block = block
        self.ops = np.array([u.op for u in updates], dtype=np.int64)
        self.i_start = np.cumsum([0] + [len(u.ints) for u in updates]).astype(np.int64)
        self.f_start = np.cumsum([0] + [len(u.params) for u in updates]).astype(np.int64)
        self.ints = np.array([i for u in updates for i in u.ints] or [0], dtype=np.int64)
        self.floats = np.array([f for u in updates for f in u.params] or [0.0])
        self.arena = _ARENA.blocks[block] if block != ANY_BLOCK else np.zeros(1)
        self.keep = [a for u in updates for a in u.keep]
        self.version = wiring_version()
        self.args = (self.ops, self.i_start, self.ints, self.f_start, self.floats, self.arena)
        self.n = len(updates)
        self.run_args = self.args + (self.n,)
        self._inputs = [[m for m in u.messages
                         if isinstance(m, Message) and not any(m is o for o in u.outputs)]
                        for u in updates]
        self._checked = False

    def __call__(self, t: float) -> None:
        if self.version != wiring_version():
            # Rewired (or a recorder's storage moved) by a model earlier in this
            # same call: the offsets may be stale, so run Python this once.
            for model in self.models:
                model.update(t)
            return
        if self._checked:
            _mk.run_program(*self.args, 0, self.n, t)
            return
        # Rule 3, model by model (an earlier model may write a later one's input):
        # a model with an input never written runs in Python, whose read raises
        # NotWrittenError naming the input (or, if its update does not read it,
        # does the work).
        checked = True
        for k, (model, inputs) in enumerate(zip(self.models, self._inputs)):
            if all(m.is_written() for m in inputs):
                _mk.run_program(*self.args, k, k + 1, t)
            else:
                model.update(t)
                checked = False
        self._checked = checked
        if checked:
            self._changes[0] += 1


class ModelSequence:
    """Models run in order; each run of consecutive compiled models is one call.

    Args:
        models: The models, in execution order.
    """

    def __init__(self, models: Iterable[Any] = ()) -> None:
        self.models = list(models)
        self._wiring = -1
        self._changes = [0]
        self.calls: list[Callable[[float], None]] = []
        self.programs: list[_Program] = []

    @property
    def changes(self) -> int:
        """A counter that changes when the sequence is rebuilt or a program of it
        passes its input check (what :meth:`program_args` returns may change)."""
        return self._changes[0]

    def invalidate(self) -> None:
        """Rebuild before the next run (parameters are read again)."""
        self._wiring = -1
        self._changes[0] += 1

    def build(self) -> None:
        """Split the models into compiled programs and Python updates."""
        self._wiring = wiring_version()
        self._changes[0] += 1
        self.calls, self.programs = [], []
        run: list[tuple[Any, CompiledUpdate]] = []
        block: int | None = ANY_BLOCK
        for model in self.models:
            update = _compiled_update(model)
            ublock = update.block() if update is not None else None
            if ublock is not None and _join(block, ublock) is not None:
                run.append((model, update))
                block = _join(block, ublock)
                continue
            self._close(run, block)
            run, block = [], ANY_BLOCK
            if ublock is not None:
                run, block = [(model, update)], ublock
            else:
                self.calls.append(model.update)
        self._close(run, block)

    def _close(self, run: list[tuple[Any, CompiledUpdate]], block: int | None) -> None:
        if not run:
            return
        program = _Program([m for m, _ in run], [u for _, u in run], block, self._changes)
        self.programs.append(program)
        self.calls.append(program)

    def run(self, t: float) -> None:
        """Update every model at time ``t`` (s)."""
        if self._wiring != wiring_version():
            self.build()
        for call in self.calls:
            call(t)

    def program_args(self) -> tuple | None:
        """Arguments ``(ops, i_start, ints, f_start, floats, arena, n)`` of
        :func:`mbsim.compiled.interpreter.run_program` (from 0 to n) that do what
        :meth:`run` does, when that is one compiled call: every model compiled
        into one program whose inputs were all checked (rule 3), or no models.
        None otherwise."""
        if self._wiring != wiring_version():
            self.build()
        if not self.calls:
            return NO_PROGRAM
        if len(self.calls) == 1 and self.programs and self.programs[0]._checked:
            return self.programs[0].run_args
        return None


#: run_program's arguments for no models (a scene's dynamics task that runs elsewhere).
NO_PROGRAM = (np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int64),
               np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros(1),
               np.zeros(1), 0)


def _compiled_update(model: Any) -> CompiledUpdate | None:
    make = getattr(model, "compiled_update", None)
    if make is None or not mbsim.compiled.enabled:
        return None
    try:
        update = make()
    except _Unlinked:
        return None
    if update is None:
        return None
    if any(m._recorders for m in update.outputs):
        return None  # per-write recorders are notified by Python writes only
    return update


def set_copy_update(model: Any, sets: Sequence[tuple[Message, str, Any]] = (),
                    copies: Sequence[tuple[Any, ...]] = (),
                    stamps: Sequence[Message] = ()) -> CompiledUpdate:
    """An ``OP_SET_COPY`` update: fields set to constants ``(msg, field, values)``,
    fields copied ``(source, field, destination, field[, first element])`` (the
    source field's size), then the ``stamps`` messages stamped."""
    cu = CompiledUpdate(_mk.OP_SET_COPY, model)
    cu.int(len(sets))
    for msg, name, values in sets:
        size = msg._field(name).size
        cu.int(cu.field_offset(msg, name), size, len(cu.params))
        cu.floats(np.broadcast_to(np.asarray(values, dtype=float), (size,)))
    cu.int(len(copies))
    for src, src_name, dst, dst_name, *first in copies:
        start = cu.field_offset(src, src_name)
        size = cu.messages[-1]._field(src_name).size
        cu.int(start, cu.field_offset(dst, dst_name) + (first[0] if first else 0), size)
    cu.int(len(stamps))
    for msg in stamps:
        cu.stamp(msg)
    return cu


def combine(sequences: Sequence[ModelSequence]) -> tuple | None:
    """Several sequences as one program: ``(args, firsts, stops)`` with ``args``
    the first six arguments of :func:`mbsim.compiled.interpreter.run_program` and
    sequence k its models ``firsts[k]:stops[k]``; None unless every sequence is
    one checked program (or empty) and all lie in one arena block."""
    models: list[Any] = []
    updates: list[CompiledUpdate] = []
    firsts, stops, block = [], [], ANY_BLOCK
    for seq in sequences:
        if seq.program_args() is None:
            return None
        firsts.append(len(updates))
        for program in seq.programs:
            models.extend(program.models)
            updates.extend(program.updates)
            block = _join(block, program.block)
            if block is None:
                return None
        stops.append(len(updates))
    program = _Program(models, updates, block)
    return (program.args, np.array(firsts, dtype=np.int64), np.array(stops, dtype=np.int64),
            program)
