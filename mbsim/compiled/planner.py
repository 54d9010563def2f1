"""Compiled model updates: a task's library models run in one compiled call.

A Python model update costs 3-20 us on 3-vectors, mostly interpreter and numpy
call overhead; at 10 Hz flight software and four evaluations per step that is
more than the dynamics. A model may therefore also describe its update as a
:class:`CompiledUpdate`: an opcode of :mod:`mbsim.compiled.interpreter` with the arena
offsets of the message fields it reads and writes and its parameters.
:class:`ModelSequence` runs a list of models in order (a task, or a scene's
dynamics task) and executes each run of consecutive compiled models as one
program, in one call; other models (user models, models that must run
alone) run their ``update`` in between, so the order, and with it the
result, is that of the models run one by one.

Rules (for implementers of ``Model.compiled_update``):

1. ``compiled_update()`` returns a :class:`CompiledUpdate` computing exactly
   what ``update`` computes (a library model's ``update`` runs it, through
   :class:`OwnUpdate`), or None where it cannot (the model then runs its
   Python ``update``). It is called when the sequence is built: at the start
   of every ``Simulation.run`` and whenever the wiring changes, so parameter
   changes between runs take effect; a parameter changed *during* a run by
   another model is not seen until the next run.
2. All state the kernel changes lives in messages or model-owned
   :class:`~mbsim.arena.ArenaSlot` s (the arena), or in float64 arrays it
   addresses by pointer, kept alive in ``CompiledUpdate.keep``: a dynamic
   object's state vectors (only reallocated at reset, which rebuilds every
   program), a model's own discrete state or a recorder's storage (reallocated
   only with :func:`~mbsim.arena.bump_wiring`). Arena slots are for floats
   the kernel addresses by offset, like message fields (and staged with them
   when a model's slots span arena blocks); pointer-addressed state is not.
3. Before a program first runs a model, every input it reads must have been
   written: otherwise the usual :class:`~mbsim.errors.NotWrittenError` naming
   the input is raised (a kernel would read NaN).

A library model's Python ``update`` is its own compiled update run alone
(:class:`OwnUpdate`), so its arithmetic exists once, in its kernel; the
planner only decides what runs fused. A model whose output message has a
per-write recorder, or whose messages lie in another arena block, runs alone
(:class:`OwnUpdate` notifies the recorders, and stages the blocks).
"""

from __future__ import annotations

import builtins
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import mbsim.compiled
from mbsim.arena import _ARENA, ArenaSlot, wiring_version
from mbsim.compiled import interpreter as _mk
from mbsim.errors import ConfigurationError, UnlinkedInputError

__all__ = [
    "NO_PROGRAM",
    "CompiledUpdate",
    "ModelSequence",
    "OwnUpdate",
    "combine",
    "set_copy_update",
]

# The planner sits below mbsim.messages (which re-exports the recorder, which
# runs on this module), so it knows messages and inputs by their roles, not
# their classes: a message or slot has ``_block_id``, ``_offset`` and
# ``buffer``; an input (InMsg) has ``source``, ``check()`` and
# ``require_written()``.

@dataclass(frozen=True)
class PythonOnly:
    """What ``compiled_update()`` returns for a configuration its kernels do not
    cover: the model then runs its Python ``update``, and ``reason`` says why
    (:meth:`ModelSequence.placements`, ``Simulation.describe()``)."""

    reason: str


class CompiledUpdate:
    """A model's update as one kernel of :mod:`mbsim.compiled.interpreter`.

    Build it with the offset helpers, in the layout the opcode documents::

        cu = CompiledUpdate(OP_..., model)
        cu.field(self.x_in_msg, "sigma_BN"); cu.stamp(self.y_out_msg); cu.floats(K, P)

    Args:
        op: The opcode.
        model: The model (for error messages).
    """

    #: While :class:`OwnUpdate` builds a staged program (the messages of one
    #: update lie in several arena blocks): id(message or slot) -> its offset in
    #: the staging array, which the offsets then refer to instead of the arena.
    _staging: dict[int, int] | None = None

    def __init__(self, op: int, model: Any) -> None:
        self.op = op
        self.model = model
        self.ints: list[int] = []
        self.params: list[float] = []
        self.messages: list[Any] = []  # messages and slots addressed in the arena
        self.inputs: list[Any] = []  # the inputs (InMsg) read, for rule 3
        self.outputs: list[Any] = []
        self.keep: list[Any] = []  # arrays the kernel addresses by pointer: kept alive

    def _base(self, obj: Any) -> int:
        """Offset of a message's or slot's first float in the array the kernel addresses."""
        self.messages.append(obj)
        staging = CompiledUpdate._staging
        return obj._offset if staging is None else staging[id(obj)]

    def _msg(self, msg: Any) -> tuple[Any, int]:
        """The message (an input's source) and the offset of its slot."""
        if hasattr(msg, "require_written"):  # an input: read through its source
            msg.check()  # an unlinked required input: UnlinkedInputError naming it
            self.inputs.append(msg)
            msg = msg.source
        return msg, self._base(msg)

    def field_offset(self, msg: Any, name: str) -> int:
        """Offset of field ``name``'s first element of ``msg`` (or an input's source)."""
        src, base = self._msg(msg)
        return base + type(src)._offsets[name]

    def slot_offset(self, msg: Any) -> int:
        """Offset of the slot (write time, then the fields) of a message read."""
        return self._msg(msg)[1]

    def time_offset(self, msg: Any) -> int:
        """Offset of the write time of ``msg``, an output of the model."""
        src, base = self._msg(msg)
        self.outputs.append(src)
        return base

    def field(self, msg: Any, name: str) -> CompiledUpdate:
        self.ints.append(self.field_offset(msg, name))
        return self

    def stamp(self, msg: Any) -> CompiledUpdate:
        self.ints.append(self.time_offset(msg))
        return self

    def slot(self, slot: ArenaSlot) -> CompiledUpdate:
        """The offset of a model-owned :class:`~mbsim.arena.ArenaSlot`."""
        self.ints.append(self._base(slot))
        return self

    def int(self, *values: int) -> CompiledUpdate:
        self.ints.extend(int(v) for v in values)
        return self

    def floats(self, *values: Any) -> CompiledUpdate:
        for v in values:
            self.params.extend(np.asarray(v, dtype=float).reshape(-1).tolist())
        return self

    def block(self) -> builtins.int | None:  # builtins: the method int() shadows the type
        """The arena block of every message addressed (``ANY_BLOCK`` if none);
        None if they span several."""
        blocks = {m._block_id for m in self.messages}
        if not blocks:
            return ANY_BLOCK
        return blocks.pop() if len(blocks) == 1 else None

    def require_written(self) -> None:
        """Rule 3: NotWrittenError naming the first input read that was never written."""
        for inp in self.inputs:
            inp.require_written()


ANY_BLOCK = -1  # an update that addresses no arena slot fits a program of any block


def _join(a: int | None, b: int | None) -> int | None:
    """The block of a program holding updates of blocks a and b; None: they cannot share one."""
    if a is None or b is None:
        return None
    if a == ANY_BLOCK or b == ANY_BLOCK or a == b:
        return b if a == ANY_BLOCK else a
    return None


class _Program:
    """Consecutive compiled updates as the arrays of :func:`mbsim.compiled.interpreter.run_program`.

    ``arena`` is the array their offsets address: an arena block, or a staging array.
    """

    def __init__(self, models: list[Any], updates: list[CompiledUpdate], block: int,
                 changes: list[int] | None = None, arena: np.ndarray | None = None) -> None:
        self._changes = changes if changes is not None else [0]  # the owner's counter
        self.models = models
        self.updates = updates
        self.block = block
        self.ops = np.array([u.op for u in updates], dtype=np.int64)
        self.i_start = np.cumsum([0] + [len(u.ints) for u in updates]).astype(np.int64)
        self.f_start = np.cumsum([0] + [len(u.params) for u in updates]).astype(np.int64)
        self.ints = np.array([i for u in updates for i in u.ints] or [0], dtype=np.int64)
        self.floats = np.array([f for u in updates for f in u.params] or [0.0])
        if arena is None:
            arena = _ARENA.blocks[block] if block != ANY_BLOCK else np.zeros(1)
        self.arena = arena
        self.keep = [a for u in updates for a in u.keep]
        self.version = wiring_version()
        self.args = (self.ops, self.i_start, self.ints, self.f_start, self.floats, self.arena)
        self.n = len(updates)
        self.run_args = self.args + (self.n,)
        self._checked = _written_in_order(updates)

    def __call__(self, t: float) -> None:
        if self.version != wiring_version():
            # Rewired (or a recorder's storage moved) by a model earlier in this
            # same call: the offsets may be stale, so each model runs alone this
            # once, on a program of the new wiring.
            for model in self.models:
                model.update(t)
            return
        if self._checked:
            _mk.run_program(*self.args, 0, self.n, t)
            return
        # Rule 3, model by model: an earlier model may write a later one's input.
        for k, update in enumerate(self.updates):
            update.require_written()
            _mk.run_program(*self.args, k, k + 1, t)
        self._checked = True
        self._changes[0] += 1


def _written_in_order(updates: list[CompiledUpdate]) -> bool:
    """Rule 3 for a whole program, at once: every input an update reads is written
    already, or is an output of an earlier update of the program (whose kernel
    stamps it before the later one reads it). Then the program's first run needs
    no check model by model, and the tick loop can be compiled from the first tick."""
    stamped: set[int] = set()
    for update in updates:
        for inp in update.inputs:
            if not (inp.source.is_written() or id(inp.source) in stamped):
                return False
        stamped.update(id(msg) for msg in update.outputs)
    return True


# Bumped by every ModelSequence.build (every Simulation.run): programs of
# OwnUpdate are rebuilt too, so parameters changed between runs apply to models
# that run alone as they do to fused ones.
_builds = [0]


class OwnUpdate:
    """A model's Python ``update``: its own compiled update run as a one-model program.

    The model's arithmetic then exists once, in its kernel, whether the model
    runs fused with others or alone (``mbsim.compiled.enabled = False``, a
    per-write recorder on an output, a direct ``update`` call). The program
    is built at the first call and again after a change of the wiring, a
    :class:`ModelSequence` build (every ``Simulation.run``) or
    :meth:`invalidate` (the model's ``reset``): parameters are read then, as
    rule 1 says. Its first run checks the inputs (rule 3). When the messages
    lie in several arena blocks it runs on a staging array: every slot is
    copied in before the kernel and back after it. Then it notifies the
    per-write recorders of the outputs.

    Args:
        model: A model whose ``compiled_update()`` never returns None.
    """

    def __init__(self, model: Any) -> None:
        self.model = model
        self._version = self._build = -1
        self._program: _Program | None = None
        self._staged: list[tuple[np.ndarray, slice]] = []
        self._recorded: list[Any] = []

    def invalidate(self) -> None:
        """Read the parameters again at the next call."""
        self._version = -1

    def __call__(self, t: float) -> None:
        if self._version != wiring_version() or self._build != _builds[0]:
            self._rebuild()
        program = self._program
        if program is None:  # _rebuild() builds it: the first call finds no version
            raise RuntimeError(f"{getattr(self.model, 'name', self.model)}: no program built")
        if self._staged:
            staging = program.arena
            for buffer, where in self._staged:
                staging[where] = buffer
            program(t)
            for buffer, where in self._staged:
                buffer[:] = staging[where]
        else:
            program(t)
        for msg in self._recorded:
            for rec in msg._recorders:
                rec._on_write(msg)

    def _rebuild(self) -> None:
        update = self._compiled()
        block = update.block()
        self._staged = []
        if block is None:
            # Offsets into a private array holding every slot addressed, each once.
            layout: dict[int, int] = {}
            size = 0
            for obj in update.messages:
                if id(obj) not in layout:
                    layout[id(obj)] = size
                    self._staged.append((obj.buffer, slice(size, size + len(obj.buffer))))
                    size += len(obj.buffer)
            CompiledUpdate._staging = layout
            try:
                update = self._compiled()
            finally:
                CompiledUpdate._staging = None
            self._program = _Program([self.model], [update], ANY_BLOCK,
                                     arena=np.zeros(max(1, size)))
        else:
            self._program = _Program([self.model], [update], block)
        self._recorded = [m for m in update.outputs if m._recorders]
        self._version, self._build = self._program.version, _builds[0]

    def _compiled(self) -> CompiledUpdate:
        update = self.model.compiled_update()
        if not isinstance(update, CompiledUpdate):
            raise ConfigurationError(
                f"{getattr(self.model, 'name', self.model)}: its update runs its compiled "
                f"update, but compiled_update() returned None; return a CompiledUpdate for "
                f"every configuration the model accepts")
        return update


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
        self._placements: list[tuple[Any, str, str]] = []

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
        """Split the models into compiled programs and models run alone."""
        self._wiring = wiring_version()
        self._changes[0] += 1
        _builds[0] += 1
        self.calls, self.programs, self._placements = [], [], []
        run: list[tuple[Any, CompiledUpdate]] = []
        block: int | None = ANY_BLOCK
        for model in self.models:
            update, where, reason = _compiled_update(model)
            ublock = update.block() if update is not None else None
            if update is not None and ublock is None:
                where, reason = ALONE, "its messages lie in several arena blocks (staged)"
            if update is not None and ublock is not None and _join(block, ublock) is not None:
                run.append((model, update))
                block = _join(block, ublock)
                continue
            self._close(run, block)
            run, block = [], ANY_BLOCK
            if update is not None and ublock is not None:
                run, block = [(model, update)], ublock
            else:
                self.calls.append(model.update)
                self._placements.append((model, where, reason))
        self._close(run, block)

    def _close(self, run: list[tuple[Any, CompiledUpdate]], block: int | None) -> None:
        if not run:
            return
        if block is None:  # build() joins a model to a run only when their blocks join
            raise RuntimeError("a fused run of models spans several arena blocks")
        program = _Program([m for m, _ in run], [u for _, u in run], block, self._changes)
        self.programs.append(program)
        self.calls.append(program)
        self._placements += [(m, FUSED, "") for m, _ in run]

    def placements(self) -> list[tuple[Any, str, str]]:
        """Each model in order, with where it runs and why: ``(model, FUSED, "")``
        in a fused compiled program; ``(model, ALONE, reason)`` its own kernel on
        its own; ``(model, PYTHON, reason)`` Python arithmetic (a user's model,
        or a configuration its kernels do not cover)."""
        if self._wiring != wiring_version():
            self.build()
        return list(self._placements)

    def fallbacks(self) -> list[tuple[Any, str]]:
        """The library models (those with a ``compiled_update``) that run Python
        arithmetic, with why: the slow paths ``Simulation.run`` warns of (a user's
        own Python model is no news)."""
        return [(model, reason) for model, where, reason in self.placements()
                if where == PYTHON and hasattr(model, "compiled_update")]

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


#: Where a model of a sequence runs (:meth:`ModelSequence.placements`).
FUSED, ALONE, PYTHON = "fused", "alone", "python"


def _compiled_update(model: Any) -> tuple[CompiledUpdate | None, str, str]:
    """The update to fuse, or None; where the model runs and why not fused."""
    make = getattr(model, "compiled_update", None)
    if make is None:
        return None, PYTHON, "a Python model (it has no compiled_update)"
    if not mbsim.compiled.enabled:
        return None, ALONE, "mbsim.compiled.enabled is False"
    try:
        update = make()
    except UnlinkedInputError as exc:
        return None, ALONE, str(exc)  # its update raises the same error when it runs
    if isinstance(update, PythonOnly):
        return None, PYTHON, update.reason
    if update is None:
        return None, PYTHON, "its compiled_update() returned None"
    recorded = [m.name for m in update.outputs if m._recorders]
    if recorded:
        # Per-write recorders: its OwnUpdate notifies them.
        return None, ALONE, f"a recorder records every write of {', '.join(recorded)}"
    return update, FUSED, ""


def set_copy_update(model: Any, sets: Sequence[tuple[Any, str, Any]] = (),
                    copies: Sequence[tuple[Any, ...]] = (),
                    stamps: Sequence[Any] = ()) -> CompiledUpdate:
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
            joined = _join(block, program.block)
            if joined is None:
                return None
            block = joined
        stops.append(len(updates))
    program = _Program(models, updates, block)
    return (program.args, np.array(firsts, dtype=np.int64), np.array(stops, dtype=np.int64),
            program)
