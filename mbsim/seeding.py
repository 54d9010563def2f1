"""Seeds of the library's random streams (noise of sensors, stochastic integrators)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mbsim.errors import ConfigurationError

__all__ = ["seed_sequence"]


def seed_sequence(owner: str, seed: Any) -> np.random.SeedSequence:
    """``seed`` as a ``numpy.random.SeedSequence``: None (fresh entropy, kept in
    ``.entropy`` to repeat a run), an int >= 0, a sequence of them, or a
    SeedSequence (e.g. ``SeedSequence(1).spawn(4)[i]`` for independent streams)."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    try:
        return np.random.SeedSequence(seed)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{owner}: seed must be None, an int >= 0, a sequence of "
                                 f"them or a SeedSequence, got {seed!r}") from exc
