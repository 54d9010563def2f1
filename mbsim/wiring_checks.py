"""Wiring checks that ``Simulation`` runs before it starts: readers of objects
that nothing moves, and scene inputs that nothing writes (either would give a
silently constant or zero value)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from mbsim.dynamic_object import DynamicObject, created_dynamic_objects
from mbsim.errors import ConfigurationError, NotWrittenError
from mbsim.model import Model
from mbsim.recorder import Recorder

__all__ = ["check_sources_propagated", "check_scene_inputs_written"]


def _dynamics_models(model: Any) -> list[Model]:
    return [m for _, _, m in model._dynamics_models] if isinstance(model, DynamicObject) else []


def check_sources_propagated(models: Iterable[Any]) -> None:
    """Raise if one of ``models`` (a simulation's, recorders included) reads a
    dynamic object that is not among them: no task propagates it, so its
    outputs would hold their initial values."""
    models = list(models)
    ours = {id(m) for m in models if isinstance(m, DynamicObject)}
    writers = {id(msg): obj for obj in created_dynamic_objects() if id(obj) not in ours
               for msg in obj.output_messages()}
    if not writers:
        return
    readers: list[tuple[str, Any]] = []
    for model in models:
        if isinstance(model, Recorder):
            readers.append((model.name, model.msg))
        elif isinstance(model, Model):
            readers += [(inp.label, inp.source) for inp in model.input_messages()]
        readers += [(inp.label, inp.source) for m in _dynamics_models(model)
                    for inp in m.input_messages()]
    for reader, source in readers:
        obj = writers.get(id(source))
        if obj is not None:
            raise ConfigurationError(
                f"{reader} reads {source.name!r} of {obj.name!r}, which no task "
                f"propagates: add it to a task (sim.add_model_to_task(TASK, {obj.name})) "
                "or its state never moves")


def check_scene_inputs_written(models: Iterable[Any]) -> None:
    """Raise if a dynamic object's own input (an actuator's command, a lock, a
    mass input) reads a message that is not written and that none of
    ``models`` (or their dynamics tasks) writes: its compiled load tables
    would read zeros."""
    models = list(models)
    writers = {id(msg) for model in models if isinstance(model, Model)
               for m in (model, *_dynamics_models(model)) for msg in m.output_messages()}
    for obj in models:
        if not isinstance(obj, DynamicObject):
            continue
        for inp in obj.input_messages():
            src = inp.source
            if src is None or src.is_written() or id(src) in writers:
                continue
            raise NotWrittenError(
                f"input {inp.label} reads {src.name!r}, which was never written and which "
                "no model of this simulation writes: add its writer to a task, or write it "
                "before the run (msg.write(None, 0.0, ...))")
