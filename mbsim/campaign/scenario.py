"""A scenario's campaign defaults: what ``mbsim campaign NAME`` disperses, keeps and measures."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from mbsim.campaign.campaign import Campaign, Retain
from mbsim.campaign.dispersions import Distribution

__all__ = ["ScenarioCampaign"]


@dataclass(frozen=True)
class ScenarioCampaign:
    """The module-level ``CAMPAIGN`` of a scenario (``mbsim/scenarios/*.py``, or a user's
    scenario file), which ``mbsim campaign NAME`` runs.

    Args:
        dispersions: Parameters of the scenario's ``build`` -> distributions.
        full: Simulated time of a run (s).
        quick: Simulated time of a run with ``--quick`` (s).
        retain: What to keep of each run (:class:`~mbsim.campaign.Retain`).
        metrics: Name -> function of ``build``'s result after the run (module-level).
    """

    dispersions: Mapping[str, Distribution]
    full: float
    quick: float
    retain: Sequence[Retain] = ()
    metrics: Mapping[str, Callable[[Any], float]] = field(default_factory=dict)

    def campaign(self, build: Callable[..., Any], *, name: str, runs: int, seed: int,
                 backend: str, quick: bool = False) -> Campaign:
        """The campaign of ``runs`` runs of ``build(backend=backend, ...)``."""
        return Campaign(build, duration=self.quick if quick else self.full,
                        dispersions=self.dispersions, runs=runs, seed=seed,
                        retain=self.retain, metrics=self.metrics,
                        parameters={"backend": backend}, name=name)
