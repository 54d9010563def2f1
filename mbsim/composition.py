"""Several vehicle files in one scene: a chaser and its target, a formation.

:func:`compose_vehicles` attaches each file's bodies to one world under a name
prefix (``"chaser/"``: its body ``bus`` becomes ``chaser/bus``), so that the
vehicles share one integration, one clock and one set of messages, and adds
the equalities between them that no single file can hold (the docking weld
of two ports). Each file keeps its own compiler settings; free bodies start
where their file puts them (their initial pose is the state, set it with
``body.set_position`` / ``set_attitude``).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import mujoco

from mbsim.errors import VehicleFileError, VehicleFileNotFoundError
from mbsim.vehicle import VehicleDescription, compile_spec

__all__ = ["SiteEquality", "compose_vehicles"]


@dataclass(frozen=True)
class SiteEquality:
    """A weld or connect between two sites of the composed vehicles.

    ``site1`` and ``site2`` are full (prefixed) site names; a weld makes the
    sites' frames coincide, a connect their origins. It starts released
    unless ``active``; engage it with ``scene.get_equality(name)``
    (``set_active`` or ``active_in_msg``).
    """

    name: str
    kind: Literal["weld", "connect"]
    site1: str
    site2: str
    active: bool = False


def compose_vehicles(parts: Sequence[str | os.PathLike | tuple[str | os.PathLike, str]],
                     equalities: Sequence[SiteEquality] = ()) -> VehicleDescription:
    """One vehicle description of several MJCF files.

    Args:
        parts: Each a file path (its bodies, joints, sites, actuators and
            equalities are prefixed with the file's stem and ``/``) or a
            ``(path, prefix)`` pair; the prefixes must differ.
        equalities: Welds and connects between the files' sites.
    """
    if not parts:
        raise VehicleFileError("compose_vehicles: give at least one vehicle file")
    named = [(p, f"{Path(p).stem}/") if not isinstance(p, tuple) else p for p in parts]
    prefixes = [prefix for _, prefix in named]
    if len(set(prefixes)) != len(prefixes):
        raise VehicleFileError(f"compose_vehicles: prefixes {prefixes} repeat; give each "
                               "file its own, as (path, prefix) pairs")
    spec = mujoco.MjSpec()
    for path, prefix in named:
        origin = os.fspath(path)
        if not Path(origin).is_file():
            raise VehicleFileNotFoundError(f"vehicle file not found: {origin!r}")
        try:
            spec.attach(mujoco.MjSpec.from_file(origin), prefix=prefix,
                        frame=spec.worldbody.add_frame())
        except ValueError as exc:
            raise VehicleFileError(f"{origin}: {str(exc).strip()}") from None
    kinds = {"weld": mujoco.mjtEq.mjEQ_WELD, "connect": mujoco.mjtEq.mjEQ_CONNECT}
    for eq in equalities:
        if eq.kind not in kinds:
            raise VehicleFileError(f"equality {eq.name!r}: kind {eq.kind!r} is not 'weld' or "
                                   "'connect'")
        e = spec.add_equality()
        e.name, e.type, e.objtype = eq.name, kinds[eq.kind], mujoco.mjtObj.mjOBJ_SITE
        e.name1, e.name2, e.active = eq.site1, eq.site2, bool(eq.active)
    source = " + ".join(os.fspath(path) for path, _ in named)
    try:
        model = compile_spec(spec)
    except ValueError as exc:
        raise VehicleFileError(f"{source}: {str(exc).strip()}") from None
    return dataclasses.replace(VehicleDescription.from_model(model, source),
                               composed_mjcf=spec.to_xml())
