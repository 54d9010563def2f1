"""The message arena: the float64 blocks every message slot and model-owned slot lives in.

Messages (:mod:`mbsim.messages`) and model-owned :class:`ArenaSlot` s are views
into these blocks, so compiled kernels address them by offset in one array
(:mod:`mbsim.compiled`). The wiring counter (:func:`wiring_version`) tells the
plans that hold such offsets (compiled programs, gather plans) when to rebuild.

This module sits below both :mod:`mbsim.messages` and
:mod:`mbsim.compiled.planner` and imports neither.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

__all__ = ["ArenaSlot", "bump_wiring", "wiring_version"]


class _Arena:
    """Blocks of float64 from which message slots are carved.

    Slots of messages that are garbage collected are reused, so Monte-Carlo
    scripts that build thousands of simulations do not grow memory without
    bound. Reuse stays within one block at a time (the current one): the
    slots of a simulation built after others were dropped then lie in one
    block, as compiled programs need them (a model whose slots span blocks
    runs alone, on a staging array). When the current block has neither a
    free slot of the size asked nor room at its end, the block with the most
    free floats becomes current if at least half of it is free, else a new
    block is made.
    """

    BLOCK_SIZE = 1 << 16

    def __init__(self) -> None:
        self.blocks: list[np.ndarray] = []
        self._current = -1  # the block small slots are carved from
        self._used = 0  # floats carved from its start
        self._free: dict[int, dict[int, list[int]]] = {}  # block -> size -> offsets
        self._tails: dict[int, int] = {}  # floats carved from the start of the other blocks
        self._live: dict[int, int] = {}  # floats allocated and not released, per block

    def allocate(self, size: int) -> tuple[int, int]:
        if size > self.BLOCK_SIZE:  # a block of its own; small slots go on elsewhere
            for block, sizes in self._free.items():
                if sizes.get(size) and len(self.blocks[block]) == size:
                    sizes[size].pop()
                    return block, 0
            self.blocks.append(np.full(size, np.nan))
            return len(self.blocks) - 1, 0
        block = self._current
        free = self._free.get(block, {}).get(size) if block >= 0 else None
        if not free and (block < 0 or self._used + size > len(self.blocks[block])):
            block = self._switch(size)
            free = self._free.get(block, {}).get(size)
        self._live[block] = self._live.get(block, 0) + size
        if free:
            return block, free.pop()
        offset = self._used
        self._used += size
        return block, offset

    def _switch(self, size: int) -> int:
        """Make the emptiest block of the current size that can give ``size``
        floats, or a new block, current."""
        if self._current >= 0:
            self._tails[self._current] = self._used
        best, best_free = -1, self.BLOCK_SIZE // 2
        for block, tail in self._tails.items():
            capacity = len(self.blocks[block])
            free = capacity - self._live.get(block, 0)
            fits = tail + size <= capacity or self._free.get(block, {}).get(size)
            if (block != self._current and capacity == self.BLOCK_SIZE and free >= best_free
                    and fits):
                best, best_free = block, free
        if best < 0:
            self.blocks.append(np.full(self.BLOCK_SIZE, np.nan))
            best = len(self.blocks) - 1
            self._tails[best] = 0
        self._current, self._used = best, self._tails.pop(best)
        return best

    def release(self, block: int, offset: int, size: int) -> None:
        self.blocks[block][offset : offset + size] = np.nan
        if block in self._live:  # a block of small slots (not one of its own)
            self._live[block] -= size
        self._free.setdefault(block, {}).setdefault(size, []).append(offset)


_ARENA = _Arena()

# Bumped on every subscribe/unsubscribe. Consumers that precompute gather plans
# (the scene) compare it once per integration interval, not per evaluation.
_wiring = [0]


def wiring_version() -> int:
    """A counter that changes whenever any input is (re)linked or unlinked."""
    return _wiring[0]


def bump_wiring() -> None:
    """Change :func:`wiring_version`: plans that address messages or state
    vectors (compiled programs, gather plans) are rebuilt before their next use."""
    _wiring[0] += 1


class ArenaSlot:
    """Floats a model owns in the message arena: state that its compiled update
    (:mod:`mbsim.compiled`) keeps between calls, such as the last update time.

    ``values`` is a (size,) view, initially ``fill``; ``buffer`` is the same
    view (the name a message's slot has, so both are staged alike).
    """

    def __init__(self, size: int, fill: float = math.nan) -> None:
        self._block_id, self._offset = _ARENA.allocate(size)
        self.values = _ARENA.blocks[self._block_id][self._offset : self._offset + size]
        self.values[:] = fill
        self.buffer = self.values
        weakref.finalize(self, _ARENA.release, self._block_id, self._offset, size)
