"""A recorded run, as a video replays it: the generalized state and the overlays' data.

A :class:`Recording` holds, on one time grid ``t`` (n,) s:

- ``q`` (n, nq): the vehicle's configuration in MuJoCo's ``qpos`` layout
  (:mod:`mbsim.backends.base`), whichever backend ran; ``q_names`` are the scene's
  state names (``hub.r_x``, ``hub.quat_w``, ``panel_10_deploy.q``, ...);
- ``loads``: forces and torques acting at frames (:class:`Load`), drawn as arrows;
- ``directions``: unit vectors (n, 3) in N from the first free body's origin to a
  named body (``"Earth"``, ``"Sun"``), drawn as arrows;
- ``texts``: scalar series (n,) with their units, printed on every frame.

Saved as a Parquet table of :mod:`mbsim.timeseries` (:meth:`Recording.to_parquet`):
one scalar column per state name, ``load.NAME_1..3``, ``direction.NAME_1..3`` and
``text.LABEL``, and under the attribute ``video`` what the columns are (the vehicle
file, the state names, each load's frame), so that :meth:`Recording.from_parquet`
renders a saved run without re-running it.

Sampling at frame times (:meth:`Recording.sample`): configurations, directions
and texts are interpolated linearly between samples (quaternions normalised,
their sign aligned first); loads are held from the sample at or before the time,
as flight software holds a command until its next tick.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mbsim import timeseries
from mbsim.errors import ConfigurationError

__all__ = ["Load", "Recording", "Sample"]

_ATTRIBUTE = "video"


@dataclass(frozen=True, eq=False)
class Load:
    """A force (N) or torque (N m) acting at a frame F fixed in a body, over time.

    Attributes:
        name: The actuator's name.
        kind: ``"force"`` or ``"torque"``.
        world_axes: True if ``values`` are N components, False if F components.
        body: Name of the body F is fixed in.
        pos_F_B: (3,) m, F's origin in the body frame.
        quat_FB: (4,) F's orientation relative to the body (w, x, y, z).
        values: (n, 3) N or N m, one row per time of the recording.
    """

    name: str
    kind: str
    world_axes: bool
    body: str
    pos_F_B: np.ndarray
    quat_FB: np.ndarray
    values: np.ndarray

    def describe(self) -> dict[str, Any]:
        """Everything but the values, as JSON types (the saved table's attribute)."""
        return {"name": self.name, "kind": self.kind, "world_axes": self.world_axes,
                "body": self.body, "pos_F_B": self.pos_F_B.tolist(),
                "quat_FB": self.quat_FB.tolist()}


@dataclass(frozen=True, eq=False)
class Sample:
    """A recording at one time (s): ``q`` (nq,), each load's value (3,) in its axes,
    each direction (3,) a unit vector in N, each text's value."""

    t: float
    q: np.ndarray
    loads: list[np.ndarray]
    directions: dict[str, np.ndarray]
    texts: dict[str, float]


@dataclass(eq=False)
class Recording:
    """A run's configurations and overlay data on one time grid (see the module).

    Attributes:
        t: (n,) s, strictly increasing.
        q_names: The nq state names of ``q``'s columns.
        q: (n, nq), MuJoCo's qpos layout.
        quat_starts: Column of the first (w) component of every quaternion in q.
        vehicle: The vehicle file's path ('' when the vehicle was a string).
        loads: Forces and torques at frames.
        directions: name -> (n, 3) unit vectors in N from the first free body.
        texts: label -> ((n,) values, unit).
    """

    t: np.ndarray
    q_names: tuple[str, ...]
    q: np.ndarray
    quat_starts: tuple[int, ...]
    vehicle: str
    loads: list[Load] = field(default_factory=list)
    directions: dict[str, np.ndarray] = field(default_factory=dict)
    texts: dict[str, tuple[np.ndarray, str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.t)
        if n < 1 or self.t.ndim != 1 or np.any(np.diff(self.t) <= 0):
            raise ConfigurationError(f"recording: t must be one or more strictly increasing "
                                     f"times (s), got shape {self.t.shape}")
        if self.q.shape != (n, len(self.q_names)):
            raise ConfigurationError(f"recording: q has shape {self.q.shape}, expected "
                                     f"({n}, {len(self.q_names)}) (times, state names)")
        for what, arrays in (("load", {ld.name: ld.values for ld in self.loads}),
                             ("direction", self.directions),
                             ("text", {k: v for k, (v, _) in self.texts.items()})):
            for name, values in arrays.items():
                if len(values) != n:
                    raise ConfigurationError(f"recording: {what} {name!r} has {len(values)} "
                                             f"rows, expected {n} (one per time)")

    @property
    def duration(self) -> float:
        """Recorded time span (s)."""
        return float(self.t[-1] - self.t[0])

    def add_text(self, label: str, values: np.ndarray, unit: str,
                 t: np.ndarray | None = None) -> None:
        """Print ``label: value unit`` on every frame; ``values`` (m,) on the times
        ``t`` (m,) s (interpolated onto the recording's), or on the recording's own."""
        values = np.asarray(values, dtype=float)
        if t is not None:
            t = np.asarray(t, dtype=float)
            if values.shape != t.shape:
                raise ConfigurationError(f"text {label!r}: {values.shape} values for "
                                         f"{t.shape} times; give one scalar per time")
            values = np.interp(self.t, t, values)
        self.texts[label] = (values, unit)
        self.__post_init__()

    # -- sampling ---------------------------------------------------------------------
    def sample(self, time: float) -> Sample:
        """The recording at ``time`` (s, clipped to the recorded span; see the module)."""
        t = self.t
        i = int(np.clip(np.searchsorted(t, time, side="right") - 1, 0, len(t) - 1))
        j = min(i + 1, len(t) - 1)
        w = 0.0 if j == i else float(np.clip((time - t[i]) / (t[j] - t[i]), 0.0, 1.0))
        q = (1.0 - w) * self.q[i] + w * self.q[j]
        for s in self.quat_starts:
            a, b = self.q[i, s : s + 4], self.q[j, s : s + 4]
            mixed = (1.0 - w) * a + w * (b if a @ b >= 0 else -b)
            q[s : s + 4] = mixed / np.linalg.norm(mixed)
        directions = {}
        for name, d in self.directions.items():
            mixed = (1.0 - w) * d[i] + w * d[j]
            directions[name] = mixed / np.linalg.norm(mixed)
        return Sample(t=float(np.clip(time, t[0], t[-1])), q=q,
                      loads=[ld.values[i] for ld in self.loads], directions=directions,
                      texts={k: float((1.0 - w) * v[i] + w * v[j])
                             for k, (v, _) in self.texts.items()})

    # -- saving -----------------------------------------------------------------------
    def series(self) -> tuple[dict[str, np.ndarray], dict[str, str]]:
        """The recording as time series and their units (the columns of :meth:`to_parquet`)."""
        series: dict[str, np.ndarray] = {"t": self.t}
        units: dict[str, str] = {}
        for k, name in enumerate(self.q_names):
            series[name] = self.q[:, k]
            units[name] = ("m" if ".r_" in name else "-" if ".quat_" in name
                           else "rad | m")  # hinge | slide
        for ld in self.loads:
            series[f"load.{ld.name}"] = ld.values
            units[f"load.{ld.name}"] = "N" if ld.kind == "force" else "N m"
        for name, d in self.directions.items():
            series[f"direction.{name}"] = d
            units[f"direction.{name}"] = "-"
        for label, (values, unit) in self.texts.items():
            series[f"text.{label}"] = values
            units[f"text.{label}"] = unit
        return series, units

    def to_parquet(self, path: str | Path) -> Path:
        """Write the recording to the Parquet file ``path`` (columns: see the module)."""
        series, units = self.series()
        attributes = {_ATTRIBUTE: {
            "vehicle": self.vehicle, "q_names": list(self.q_names),
            "quat_starts": list(self.quat_starts), "loads": [ld.describe() for ld in self.loads],
            "directions": list(self.directions), "texts": list(self.texts)}}
        return timeseries.write_parquet(path, series, units, attributes=attributes)

    @classmethod
    def from_parquet(cls, path: str | Path, vehicle: str | Path | None = None) -> Recording:
        """A recording saved by :meth:`to_parquet`; ``vehicle`` replaces the vehicle
        file it names (which must then still exist)."""
        metadata = timeseries.read_metadata(path)
        meta = metadata.get("attributes", {}).get(_ATTRIBUTE)
        if meta is None:
            raise ConfigurationError(
                f"{path}: not a video recording (no '{_ATTRIBUTE}' attribute); record one with "
                "mbsim run NAME --video PATH, or mbsim.video.VideoRecorder(...).to_parquet")
        data = timeseries.read_parquet(path)
        units = {name: info["unit"] for name, info in metadata["series"].items()}
        return cls(
            t=data["t"], q_names=tuple(meta["q_names"]),
            q=np.column_stack([data[name] for name in meta["q_names"]]),
            quat_starts=tuple(meta["quat_starts"]),
            vehicle=str(vehicle) if vehicle is not None else meta["vehicle"],
            loads=[Load(name=d["name"], kind=d["kind"], world_axes=d["world_axes"],
                        body=d["body"], pos_F_B=np.array(d["pos_F_B"]),
                        quat_FB=np.array(d["quat_FB"]), values=data[f"load.{d['name']}"])
                   for d in meta["loads"]],
            directions={name: data[f"direction.{name}"] for name in meta["directions"]},
            texts={label: (data[f"text.{label}"], units[f"text.{label}"])
                   for label in meta["texts"]})
