"""The seeded random stream every sensor owns (see :mod:`mbsim.sensors`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mbsim.model import Model
from mbsim.seeding import seed_sequence


class SeededSensor(Model):
    """A model with its own reproducible random stream ``self.rng``.

    Args:
        seed: See :func:`mbsim.seeding.seed_sequence` (e.g.
            ``SeedSequence(1).spawn(4)[i]`` for independent sensors).
        name: Model name.
    """

    def __init__(self, seed: Any = None, name: str | None = None) -> None:
        super().__init__(name)
        self.seed_sequence = seed_sequence(self.name, seed)
        self.rng = self._new_rng()

    def _new_rng(self) -> np.random.Generator:
        return np.random.Generator(np.random.PCG64(self.seed_sequence))

    def reset(self, t: float) -> None:
        self.rng = self._new_rng()

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]
