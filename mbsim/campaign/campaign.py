"""A campaign's definition, and one run of it.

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
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import PurePath
from typing import Any

import numpy as np

from mbsim.campaign.dispersions import Distribution, columns_of
from mbsim.errors import CampaignError, NonFiniteError, unknown_name
from mbsim.messages import Message, Recorder
from mbsim.simulation import Simulation

__all__ = ["Campaign", "Retain", "RunResult"]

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


@dataclass
class RunResult:
    """One run: its summary row and retained series (``{"t": (n,) s, name: (n, ...)}``)."""

    row: dict[str, Any]
    series: dict[str, np.ndarray]
    units: dict[str, str]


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


def simulation_of(setup: Any, campaign: str) -> Simulation:
    """The Simulation a build function returned (itself, or its ``"sim"`` entry)."""
    sim = setup.get("sim") if isinstance(setup, Mapping) else setup
    if not isinstance(sim, Simulation):
        raise CampaignError(f"campaign {campaign}: build() returned a {type(setup).__name__}; "
                            "return the Simulation, or a dict holding it under 'sim'")
    return sim


def resolve(setup: Any, path: str) -> Any:
    """Follow a dotted ``path`` from ``setup`` through mapping keys, list indices and
    attributes; CampaignError names the step that fails."""
    value = setup
    for k, part in enumerate(path.split(".")):
        if isinstance(value, Mapping) and part in value:
            value = value[part]
        elif isinstance(value, (list, tuple)) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        elif hasattr(value, part):
            value = getattr(value, part)
        else:
            done = ".".join(path.split(".")[:k]) or "the build's result"
            keys = f" (keys: {', '.join(map(str, value))})" if isinstance(value, Mapping) else ""
            raise CampaignError(f"retain {path!r}: {done} has no {part!r}{keys}")
    return value


@dataclass
class _Retained:
    spec: Retain
    recorder: Recorder
    every: int  # keep one tick in every


def _attach(retain: Sequence[Retain], setup: Any, sim: Simulation) -> list[_Retained]:
    out = []
    for spec in retain:
        msg = resolve(setup, spec.message) if isinstance(spec.message, str) \
            else spec.message(setup)
        if not isinstance(msg, Message):
            raise CampaignError(f"retain {spec.describe()['message']!r}: found a "
                                f"{type(msg).__name__}, not a Message")
        names = [f.name for f in type(msg).fields]
        for name in spec.fields:
            if name not in names:
                raise CampaignError(f"retain {spec.describe()['message']!r}: {type(msg).__name__}"
                                    f" has no field {name!r}; its fields are {', '.join(names)}")
        task = (sim.get_task(spec.task) if spec.task is not None
                else min(sim.tasks, key=lambda t: t.period_ns))
        every = 1
        if spec.period is not None:
            every = round(spec.period / task.period)
            if every < 1 or abs(every * task.period - spec.period) > 1e-9 * spec.period:
                raise CampaignError(f"retain {spec.describe()['message']!r}: period "
                                    f"{spec.period} s is not a whole multiple of task "
                                    f"{task.name!r}'s {task.period} s")
        recorder = msg.recorder()
        sim.add_model_to_task(task.name, recorder, priority=-(2**31))  # after everything
        out.append(_Retained(spec, recorder, every))
    return out


def _collect(retained: list[_Retained]) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    series: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for r in retained:
        history = r.recorder.series()
        fields = type(r.recorder.msg).fields
        if "t" not in series:
            series["t"] = history["t"][:: r.every]
        elif len(series["t"]) != len(history["t"][:: r.every]):
            raise CampaignError(f"retain {r.spec.describe()['message']!r}: sampled at other "
                                "times than the first retained message; give every Retain "
                                "the same task and period")
        for f in fields:
            if not r.spec.fields or f.name in r.spec.fields:
                name = r.spec.prefix + f.name
                if name in series:
                    raise CampaignError(f"retain: two series named {name!r}; set a prefix")
                series[name] = history[f.name][:: r.every]
                units[name] = f.unit
    return series, units


def run_one(campaign: Campaign, i: int) -> RunResult:
    """Run i of ``campaign``: build, run, metrics. A run that raises is recorded
    (status ``failed``, or ``non-finite`` for a NonFiniteError or a non-finite metric,
    with the traceback in ``error`` and the series retained until then); campaign
    definition errors (a retained message that does not exist) are raised."""
    start = time.perf_counter()
    drawn = campaign.draw(i)
    row: dict[str, Any] = {"run": i, "seed": campaign.seed, "spawn_key": i}
    for name, value in drawn.items():
        row.update(columns_of(name, value))
    metrics = dict.fromkeys(campaign.metrics, math.nan)
    retained: list[_Retained] = []
    status, error = OK, ""
    try:
        setup = campaign.build(**campaign.parameters, **drawn)
        sim = simulation_of(setup, campaign.name)
        retained = _attach(campaign.retain, setup, sim)
        if campaign.procedure is None:
            sim.run(campaign.duration)
        else:
            campaign.procedure(setup, campaign.duration)
        for name, metric in campaign.metrics.items():
            value = float(metric(setup))
            if not math.isfinite(value):
                raise NonFiniteError(f"metric {name!r} is {value} at the end of run {i}")
            metrics[name] = value
    except CampaignError:
        raise
    except Exception as exc:
        status = NON_FINITE if isinstance(exc, NonFiniteError) else FAILED
        error = traceback.format_exc()
    series, units = _collect(retained) if retained else ({}, {})
    row.update(metrics)
    row.update(status=status, error=error, wall_s=time.perf_counter() - start)
    return RunResult(row, series, units)
