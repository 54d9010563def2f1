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
        full: The length of a run: its simulated time (s), or what ``procedure`` takes.
        quick: The length of a run with ``--quick``.
        retain: What to keep of each run (:class:`~mbsim.campaign.Retain`).
        metrics: Name -> function of ``build``'s result after the run (module-level).
        procedure: Runs ``build``'s result for a length (see :class:`~mbsim.campaign.
            Campaign`); None: ``sim.run(length)``.
        length_parameter: A parameter of ``build`` that also receives the length (the
            branching panels' ``leg_duration``); None: none.
    """

    dispersions: Mapping[str, Distribution]
    full: float
    quick: float
    retain: Sequence[Retain] = ()
    metrics: Mapping[str, Callable[[Any], float]] = field(default_factory=dict)
    procedure: Callable[[Any, float], None] | None = None
    length_parameter: str | None = None

    def campaign(self, build: Callable[..., Any], *, name: str, runs: int, seed: int,
                 backend: str, quick: bool = False) -> Campaign:
        """The campaign of ``runs`` runs of ``build(backend=backend, ...)``."""
        length = self.quick if quick else self.full
        parameters: dict[str, Any] = {"backend": backend}
        if self.length_parameter is not None:
            parameters[self.length_parameter] = length
        return Campaign(build, duration=length, dispersions=self.dispersions, runs=runs,
                        seed=seed, retain=self.retain, metrics=self.metrics,
                        parameters=parameters, procedure=self.procedure, name=name)
