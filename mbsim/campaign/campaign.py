"""A campaign's definition: what runs, with which dispersions, what is kept and measured.

A campaign is a build function (keyword parameters -> a simulation), the
dispersions of some of its parameters, what to retain of each run (message fields
at a rate), metrics (functions of the finished run), a campaign seed and a number
of runs N. Run i draws its parameters from the generator of
``numpy.random.SeedSequence(seed).spawn(N)[i]`` (the child of spawn key ``(i,)``),
so it depends on the seed and i only: not on the executor, the number of workers,
the order runs finish in, or whether it runs again alone (:meth:`Campaign.rerun`).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import PurePath
from typing import TYPE_CHECKING, Any

import numpy as np

from mbsim.campaign.dispersions import Distribution
from mbsim.errors import CampaignError, unknown_name

if TYPE_CHECKING:
    from mbsim.campaign.one_run import RunResult
    from mbsim.messages import Message

__all__ = ["Campaign", "Retain"]

# A run's status in the summary.
OK, FAILED, NON_FINITE = "ok", "failed", "non-finite"
# The summary's columns besides the drawn parameters and the metrics.
RESERVED_COLUMNS = ("run", "seed", "spawn_key", "status", "error", "wall_s")


@dataclass(frozen=True)
class Retain:
    """Fields of a message to keep from every run, sampled every ``period`` seconds.

    Args:
        message: Where the message is in what the build function returned: a dotted
            path through mapping keys, list indices and attributes
            (``"recorders.guidance.msg"``, ``"scene.bus.mass_properties_out_msg"``), or a
            function of that result returning the message (module-level, so that it
            reaches the workers).
        fields: The fields kept (all of the message's when empty).
        period: Sampling period (s), a whole multiple of the task's period; None: every
            tick of the task.
        task: The task whose ticks sample it; None: the fastest task.
        prefix: Put before the fields' names in the saved series (to keep two messages
            with fields of the same name apart).
    """

    message: str | Callable[[Any], Message]
    fields: tuple[str, ...] = ()
    period: float | None = None
    task: str | None = None
    prefix: str = ""

    def describe(self) -> dict[str, Any]:
        where = self.message if isinstance(self.message, str) else _qualified(self.message)
        return {"message": where, "fields": list(self.fields), "period": self.period,
                "task": self.task, "prefix": self.prefix}


@dataclass(frozen=True)
class Campaign:
    """N dispersed runs of a build function.

    Args:
        build: ``build(**parameters, **drawn)`` returns the run's
            :class:`~mbsim.simulation.Simulation`, or a mapping holding it under
            ``"sim"`` (as the packaged scenarios' ``build`` do). Module-level, so that a
            process pool can send it to its workers (Dask also sends closures).
        duration: Simulated time of each run (s).
        dispersions: Build parameter -> the distribution it is drawn from
            (:mod:`mbsim.campaign.dispersions`), drawn in this order.
        runs: N, the number of runs.
        seed: The campaign seed (an integer >= 0): the same seed gives the same runs.
        retain: What to keep of each run's time histories.
        metrics: Name -> function of what the build returned, called after the run,
            returning a float (e.g. the final attitude error norm).
        parameters: Fixed keyword arguments of ``build`` (the backend, say).
        seed_parameter: A build parameter that receives a per-run integer seed (drawn
            from the run's generator after the dispersions), for models with noise.
        procedure: ``procedure(setup, duration)`` runs what ``build`` returned, for a
            run in stages (locks released between legs, say); None: ``sim.run(duration)``.
            Module-level, as ``build``.
        name: The campaign's name (default: the build function's).
    """

    build: Callable[..., Any]
    duration: float
    dispersions: Mapping[str, Distribution]
    runs: int
    seed: int
    retain: Sequence[Retain] = ()
    metrics: Mapping[str, Callable[[Any], float]] = field(default_factory=dict)
    parameters: Mapping[str, Any] = field(default_factory=dict)
    seed_parameter: str | None = None
    procedure: Callable[[Any, float], None] | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            object.__setattr__(self, "name", getattr(self.build, "__name__", "campaign"))
        if type(self.runs) is not int or self.runs < 1:
            raise CampaignError(f"campaign {self.name}: runs must be an integer >= 1, "
                                f"got {self.runs!r}")
        if type(self.seed) is not int or not 0 <= self.seed < 2**63:
            raise CampaignError(f"campaign {self.name}: seed must be an integer in "
                                f"[0, 2**63), got {self.seed!r}")
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
                and self.duration > 0):
            raise CampaignError(f"campaign {self.name}: duration must be > 0 s, got "
                                f"{self.duration!r}")
        for name, dist in self.dispersions.items():
            if not isinstance(dist, Distribution):
                raise CampaignError(f"campaign {self.name}: the dispersion of {name!r} is a "
                                    f"{type(dist).__name__}, not a Distribution (Uniform, "
                                    "Normal, ... of mbsim.campaign)")
        clash = [m for m in self.metrics if m in RESERVED_COLUMNS]
        if clash:
            raise CampaignError(f"campaign {self.name}: metric {clash[0]!r} has the name of a "
                                "summary column; rename it")
        self._check_parameters()

    def _check_parameters(self) -> None:
        """Every dispersed, fixed and seed parameter must be one ``build`` takes, and
        none given twice (a misspelt name would otherwise never be applied)."""
        given = [*self.dispersions, *self.parameters]
        if self.seed_parameter is not None:
            given.append(self.seed_parameter)
        twice = sorted({p for p in given if given.count(p) > 1})
        if twice:
            raise CampaignError(f"campaign {self.name}: parameter {twice[0]!r} is given more "
                                "than once (dispersed, fixed or seed parameter)")
        try:
            signature = inspect.signature(self.build)
        except (TypeError, ValueError):
            return  # a builtin or extension function: build() will name a wrong parameter
        params = signature.parameters
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
            return
        takes = [n for n, p in params.items() if p.kind in (
            inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)]
        for name in given:
            if name not in takes:
                raise CampaignError(f"campaign {self.name}: {self.build.__name__}() takes no "
                                    f"parameter {name!r}; "
                                    f"{unknown_name('parameter', name, takes)}")

    # -- drawing -----------------------------------------------------------------------
    def seed_sequence(self, i: int) -> np.random.SeedSequence:
        """Run i's seed sequence: ``SeedSequence(seed).spawn(runs)[i]``, made directly."""
        if type(i) is not int or not 0 <= i < self.runs:
            raise CampaignError(f"campaign {self.name}: no run {i!r} (runs 0..{self.runs - 1})")
        return np.random.SeedSequence(self.seed, spawn_key=(i,))

    def draw(self, i: int) -> dict[str, Any]:
        """Run i's drawn parameters (and its seed parameter, if any)."""
        rng = np.random.default_rng(self.seed_sequence(i))
        drawn = {name: dist.draw(rng) for name, dist in self.dispersions.items()}
        if self.seed_parameter is not None:
            drawn[self.seed_parameter] = int(rng.integers(2**63))
        return drawn

    def setup(self, i: int) -> tuple[dict[str, Any], Any]:
        """Run i's drawn parameters and what ``build`` returned with them (not run yet)."""
        drawn = self.draw(i)
        return drawn, self.build(**self.parameters, **drawn)

    # -- running -----------------------------------------------------------------------
    def rerun(self, i: int) -> RunResult:
        """Run i again, here: the same row (but its wall time) and series, bit for bit."""
        from mbsim.campaign.one_run import run_one

        return run_one(self, i)

    def definition(self) -> dict[str, Any]:
        """What must be equal for a campaign folder to be resumed with this campaign."""
        return {
            "name": self.name, "build": _qualified(self.build), "duration": self.duration,
            "runs": self.runs, "seed": self.seed,
            "dispersions": {k: d.describe() for k, d in self.dispersions.items()},
            "parameters": {k: _described(v) for k, v in self.parameters.items()},
            "seed_parameter": self.seed_parameter,
            "retain": [r.describe() for r in self.retain],
            "metrics": {k: _qualified(f) for k, f in self.metrics.items()},
            "procedure": None if self.procedure is None else _qualified(self.procedure),
        }


def _described(value: Any) -> Any:
    """A fixed parameter as plain data for the manifest: a dataclass (orbital elements)
    as its class and fields, a path as its text; numbers, strings, arrays as they are."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"class": type(value).__qualname__, **{k: _described(v) for k, v in
                                                       dataclasses.asdict(value).items()}}
    if isinstance(value, PurePath):
        return str(value)
    return value


def _qualified(function: Callable[..., Any]) -> str:
    return f"{getattr(function, '__module__', '?')}:{getattr(function, '__qualname__', function)}"
