"""A campaign's folder: what it holds, written atomically, read without running code.

::

    DIR/manifest.json              the campaign's definition (plain-data JSON)
    DIR/runs/000017.json           run 17's summary row; its presence marks the run done
    DIR/series/run=17/data.parquet run 17's retained series (mbsim.timeseries columns)
    DIR/summary.parquet            one row per run, in run order (written at the end)
    DIR/envelope.png, metrics.png  the summary figures (mbsim.campaign.figures)

Every file is written to a temporary name and renamed (:func:`mbsim.plain_data.
replaced_atomically`), a run's series before its row: a campaign killed at any point
leaves only complete runs marked done, and resuming reruns the others. The series
folder is a Parquet dataset partitioned by run (``pandas.read_parquet(DIR / "series")``,
``polars.read_parquet(DIR / "series/*/*.parquet", hive_partitioning=True)``). Nothing
here is a pickle: JSON (:mod:`mbsim.plain_data`) and Parquet.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from mbsim import plain_data, timeseries
from mbsim.campaign.campaign import FAILED, NON_FINITE, OK, Campaign
from mbsim.campaign.one_run import RunResult
from mbsim.errors import CampaignError, FileFormatError

__all__ = ["CampaignFolder"]

_FORMAT, _VERSION = "mbsim campaign", 1
_ROW_FILE = re.compile(r"(\d{6,})\.json")
_INT_COLUMNS = ("run", "seed", "spawn_key")
_TEXT_COLUMNS = ("status", "error")


class CampaignFolder:
    """The folder ``path`` of a campaign (see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.manifest_path = self.path / "manifest.json"
        self.summary_path = self.path / "summary.parquet"
        self.runs_dir = self.path / "runs"
        self.series_dir = self.path / "series"

    # -- manifest ------------------------------------------------------------------
    def create(self, campaign: Campaign, extra: dict[str, Any] | None = None) -> None:
        """Start a new campaign folder; CampaignError if it holds one already."""
        if self.manifest_path.exists():
            raise CampaignError(f"{self.path} holds a campaign already: resume it, or give "
                                "another folder")
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        self.series_dir.mkdir(exist_ok=True)
        from mbsim import __version__

        manifest = {"format": _FORMAT, "version": _VERSION, "mbsim": __version__,
                    "definition": campaign.definition(), **(extra or {})}
        plain_data.write_json(self.manifest_path, manifest, "the campaign's manifest")

    def manifest(self) -> dict[str, Any]:
        """The manifest; CampaignError if missing, malformed or not a campaign's."""
        if not self.manifest_path.is_file():
            raise CampaignError(f"{self.path} is not a campaign folder: no manifest.json")
        try:
            data = plain_data.read_json(self.manifest_path)
        except FileFormatError as exc:
            raise CampaignError(f"cannot read the campaign manifest: {exc}") from None
        if not isinstance(data, dict) or data.get("format") != _FORMAT:
            raise CampaignError(f"{self.manifest_path} is not an mbsim campaign manifest")
        if data.get("version") != _VERSION:
            raise CampaignError(f"{self.manifest_path} has campaign format version "
                                f"{data.get('version')!r}; this mbsim reads {_VERSION}")
        if not isinstance(data.get("definition"), dict):
            raise CampaignError(f"{self.manifest_path} is malformed: no definition")
        return data

    def check(self, campaign: Campaign) -> None:
        """CampaignError naming the first difference unless ``campaign`` is the folder's."""
        saved = self.manifest()["definition"]
        ours = campaign.definition()
        for key in sorted(set(saved) | set(ours)):
            a = json.dumps(plain_data.encode(ours.get(key)), sort_keys=True)
            b = json.dumps(plain_data.encode(saved.get(key)), sort_keys=True)
            if a != b:
                raise CampaignError(f"{self.path} holds another campaign: its {key} is {b}, "
                                    f"this campaign's {a}; resume with the same definition")

    # -- runs ------------------------------------------------------------------------
    def series_path(self, i: int) -> Path:
        return self.series_dir / f"run={i}" / "data.parquet"

    def row_path(self, i: int) -> Path:
        return self.runs_dir / f"{i:06d}.json"

    def done(self) -> set[int]:
        """The runs whose row is written."""
        if not self.runs_dir.is_dir():
            return set()
        return {int(m.group(1)) for p in self.runs_dir.iterdir()
                if (m := _ROW_FILE.fullmatch(p.name))}

    def write_run(self, result: RunResult) -> None:
        """Write a run's series (if it retained any), then its row (marking it done)."""
        i = result.row["run"]
        if result.series:
            path = self.series_path(i)
            path.parent.mkdir(exist_ok=True)
            with plain_data.replaced_atomically(path) as tmp:
                timeseries.write_parquet(tmp, result.series, result.units)
        plain_data.write_json(self.row_path(i), result.row, f"row of run {i}")

    def row(self, i: int) -> dict[str, Any]:
        """Run i's row; CampaignError naming the file if it is malformed."""
        path = self.row_path(i)
        try:
            row = plain_data.read_json(path)
        except FileFormatError as exc:
            raise CampaignError(f"{exc}; delete the file to run the run again") from None
        problem = _row_problem(row, i)
        if problem:
            raise CampaignError(f"{path} is malformed: {problem}; delete it to run the run again")
        return row

    def series(self, i: int) -> dict[str, np.ndarray]:
        """Run i's retained series, ``{"t": (n,), name: (n, ...)}`` (empty if none)."""
        path = self.series_path(i)
        if not path.is_file():
            return {}
        try:
            return timeseries.read_parquet(path)
        except (OSError, ValueError, KeyError, TypeError) as exc:  # pyarrow's and the metadata's
            raise CampaignError(f"{path} is not a readable series file ({type(exc).__name__}: "
                                f"{exc}); delete it and its run's row to run the run again"
                                ) from None

    # -- summary ---------------------------------------------------------------------
    def write_summary(self, runs: int) -> Path:
        """Write ``summary.parquet`` from the rows of runs 0..runs-1 (all must be done)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        missing = sorted(set(range(runs)) - self.done())
        if missing:
            raise CampaignError(f"{self.path}: runs {missing[:10]} are not done; resume first")
        rows = [self.row(i) for i in range(runs)]
        names = list(rows[0])
        for row in rows:
            if list(row) != names:
                raise CampaignError(f"{self.row_path(row['run'])} has the columns {list(row)}, "
                                    f"run 0 {names}; the folder was edited")
        columns = {}
        for name in names:
            values = [row[name] for row in rows]
            kind = (pa.int64() if name in _INT_COLUMNS else
                    pa.string() if name in _TEXT_COLUMNS else pa.float64())
            columns[name] = pa.array(values, type=kind)
        with plain_data.replaced_atomically(self.summary_path) as tmp:
            pq.write_table(pa.table(columns), tmp)
        return self.summary_path

    def summary_columns(self) -> dict[str, np.ndarray]:
        """``summary.parquet`` as one array per column (pyarrow, no pandas needed)."""
        import pyarrow.parquet as pq

        table = pq.read_table(self.summary_path)
        return {name: table.column(name).to_numpy(zero_copy_only=False)
                for name in table.column_names}

    def summary(self) -> Any:
        """``summary.parquet`` as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.read_parquet(self.summary_path)


def _row_problem(row: Any, i: int) -> str:
    if not isinstance(row, dict):
        return "not an object"
    if row.get("run") != i:
        return f"its run is {row.get('run')!r}, its name says {i}"
    for name, value in row.items():
        if name in _INT_COLUMNS:
            ok = type(value) is int
        elif name == "status":
            ok = value in (OK, FAILED, NON_FINITE)
        elif name == "error":
            ok = isinstance(value, str)
        else:
            ok = type(value) in (int, float) and (not math.isinf(value) or name != "wall_s")
        if not ok:
            return f"column {name!r} holds {value!r}"
    return ""
