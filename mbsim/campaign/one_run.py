"""One run of a campaign: draw, build, retain, run, measure; a failure is recorded.

Run i draws its parameters (:meth:`~mbsim.campaign.Campaign.draw`), builds, adds a
recorder for each :class:`~mbsim.campaign.Retain` to its task (after every other
model, so the run is unchanged), runs, and evaluates the metrics. A run that raises
or goes non-finite becomes a row with its status and traceback, and keeps the series
it retained until then; the same i gives the same row (but its wall time) and series,
bit for bit, in any process.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mbsim.campaign.campaign import FAILED, NON_FINITE, OK, Campaign, Retain
from mbsim.campaign.dispersions import columns_of
from mbsim.errors import CampaignError, NonFiniteError
from mbsim.messages import Message, Recorder
from mbsim.simulation import Simulation

__all__ = ["RunResult", "resolve", "run_one", "simulation_of"]


@dataclass
class RunResult:
    """One run: its summary row and retained series (``{"t": (n,) s, name: (n, ...)}``)."""

    row: dict[str, Any]
    series: dict[str, np.ndarray]
    units: dict[str, str]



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
