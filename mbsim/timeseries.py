"""Time series as Parquet tables: one float64 column per component, read back bit for bit.

A table has a ``t`` column (s) and one column per component of every other
series, named as the field writes the component:

- a scalar series ``state`` is the column ``state``;
- a vector ``sigma_BR`` of shape (3,) is ``sigma_BR_1``, ``sigma_BR_2``, ``sigma_BR_3``
  (1-based);
- a matrix ``I_B`` of shape (3, 3) is ``I_B_11``, ``I_B_12``, ..., ``I_B_33`` (row-major);
  when a dimension exceeds 9 the indices are joined by underscores (``M_10_11``),
  so that no two components share a name.

Every series' shape and unit are kept in the file's schema metadata under the key
``mbsim`` (JSON: ``{"series": {name: {"shape": [...], "unit": "..."}}}``, and the
writer's ``"attributes"`` if it gave any: :func:`read_metadata`), from which
:func:`read_parquet` rebuilds the arrays. Values are stored as Parquet doubles, so
they read back exactly (NaN, -0.0 and subnormals included).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np

from mbsim.errors import ConfigurationError

__all__ = ["component_names", "read_metadata", "read_parquet", "to_pandas", "write_parquet"]

_META_KEY = b"mbsim"


def component_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """The column names of a series ``name`` whose samples have ``shape`` (row-major)."""
    if not shape:
        return [name]
    sep = "_" if len(shape) > 1 and max(shape) > 9 else ""
    return [f"{name}_" + sep.join(str(i + 1) for i in index)
            for index in product(*(range(n) for n in shape))]


def columns(series: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """``series`` (``t`` of shape (n,), every other entry (n, ...)) as named 1-D float64 columns.

    Raises ConfigurationError naming the series when ``t`` is missing, when a series
    has not one row per time, or when two series would give the same column name.
    """
    if "t" not in series:
        raise ConfigurationError(f"time series {sorted(series)}: no 't' entry (the sample "
                                 "times, s); add it")
    t = np.asarray(series["t"], dtype=np.float64)
    if t.ndim != 1:
        raise ConfigurationError(f"time series 't': expected shape (n,), got {t.shape}")
    out: dict[str, np.ndarray] = {"t": t}
    owner = {"t": "t"}
    for name, values in series.items():
        if name == "t":
            continue
        array = np.asarray(values, dtype=np.float64)
        if array.ndim == 0 or len(array) != len(t):
            raise ConfigurationError(
                f"time series {name!r}: expected {len(t)} rows (one per time in 't'), got "
                f"shape {array.shape}; record it on the same task as 't' or save it separately")
        flat = array.reshape(len(t), math.prod(array.shape[1:]))  # -1 fails on 0 rows
        for k, column in enumerate(component_names(name, array.shape[1:])):
            if column in owner:
                raise ConfigurationError(
                    f"time series {name!r}: column {column!r} is also a column of "
                    f"{owner[column]!r}; rename one of them")
            owner[column] = name
            out[column] = flat[:, k]
    return out


def write_parquet(path: str | Path, series: Mapping[str, Any],
                  units: Mapping[str, str] | None = None,
                  attributes: Mapping[str, Any] | None = None) -> Path:
    """Write ``series`` (see :func:`columns`) to the Parquet file ``path``; returns it.

    ``units`` maps every series but ``t`` (always s) to its unit, kept in the
    metadata; None records no units. ``attributes`` (JSON types) are kept in the
    metadata too, under ``"attributes"`` (:func:`read_metadata`).
    """
    import pyarrow as pa  # imported here: importing mbsim need not load pyarrow
    import pyarrow.parquet as pq

    data = columns(series)
    if units is not None:
        missing = [name for name in series if name != "t" and name not in units]
        if missing:
            raise ConfigurationError(f"time series {missing}: no unit given; add them to units")
    spec = {name: {"shape": list(np.shape(values)[1:]),
                   "unit": "s" if name == "t" else (units or {}).get(name)}
            for name, values in series.items()}
    meta: dict[str, Any] = {"series": spec}
    if attributes is not None:
        meta["attributes"] = dict(attributes)
    table = pa.table(data, metadata={_META_KEY: json.dumps(meta).encode()})
    path = Path(path)
    pq.write_table(table, path)
    return path


def read_parquet(path: str | Path) -> dict[str, np.ndarray]:
    """The series of a file written by :func:`write_parquet` (or ``Recorder.to_parquet``).

    Returns ``{"t": (n,), name: (n, *shape), ...}`` in the order written, bit for bit
    the values written. A Parquet file without mbsim's metadata gives its columns as
    they are, one 1-D array each.
    """
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    raw = (table.schema.metadata or {}).get(_META_KEY)
    flat = {name: table.column(name).to_numpy() for name in table.column_names}
    if raw is None:
        return flat
    out = {}
    for name, info in json.loads(raw)["series"].items():
        shape = tuple(info["shape"])
        names = component_names(name, shape)
        missing = [c for c in names if c not in flat]
        if missing:
            raise ConfigurationError(f"{path}: series {name!r} lacks the columns {missing}; "
                                     "the file was changed after mbsim wrote it")
        out[name] = (flat[name].copy() if not shape else
                     np.column_stack([flat[c] for c in names]).reshape(-1, *shape))
    return out


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The metadata of a file written by :func:`write_parquet`: ``{"series": {name:
    {"shape": [...], "unit": ...}}}``, and ``"attributes"`` if it was given any."""
    import pyarrow.parquet as pq

    raw = (pq.read_schema(path).metadata or {}).get(_META_KEY)
    if raw is None:
        raise ConfigurationError(f"{path}: not written by mbsim (no '{_META_KEY.decode()}' "
                                 "metadata)")
    return dict(json.loads(raw))


def to_pandas(series: Mapping[str, Any]) -> Any:
    """``series`` as a pandas DataFrame, one column per component (see :func:`columns`)."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("to_pandas needs pandas, which mbsim does not install: "
                          "pip install pandas") from None
    return pd.DataFrame(columns(series))
