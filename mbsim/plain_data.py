"""Plain-data files: typed JSON whose reading cannot run code (checkpoints, campaign folders).

A value is written as JSON, with the types JSON lacks tagged by a one-key object:

- ``{"$array": {"dtype": "<f8", "shape": [n, m], "base64": "..."}}``: a numpy array of
  booleans, integers, floats or complex numbers, its bytes in base64 (so every bit
  comes back, NaN payloads and -0.0 included);
- ``{"$scalar": {"dtype": "<i8", "value": 3}}``: a numpy scalar;
- ``{"$float": "nan" | "inf" | "-inf" | "0x7ff8000000000001"}``: a non-finite Python
  float (a NaN of another sign or payload as its 16 hex digits, most significant
  first); a finite one is a JSON number, written by ``repr`` and so read back exactly;
- ``{"$tuple": [...]}``: a tuple;
- ``{"$dict": [[key, value], ...]}``: a dict whose keys are not all strings, or one
  that has a key starting with ``$``.

Everything else is JSON's own: None, bool, int, str, list, and dicts with string
keys. Reading never creates an object of any other type (no pickle, no class named
by the file), and a file that does not follow these rules raises
:class:`~mbsim.errors.FileFormatError` naming where it went wrong.
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import os
import re
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from mbsim.errors import ConfigurationError, FileFormatError

__all__ = ["decode", "encode", "read_json", "replaced_atomically", "write_atomic", "write_json"]

_ARRAY_KINDS = "biufc"  # bool, signed and unsigned integers, floats, complex
_NON_FINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}
_NAN_BITS = re.compile(r"0x[0-9a-f]{16}")


def encode(value: Any, where: str = "value") -> Any:
    """``value`` as JSON-ready data (see the module docstring); ``where`` names it in errors.

    Raises ConfigurationError naming the part of ``value`` that has no plain-data
    form (an object of another class, an array of strings or objects).
    """
    if isinstance(value, np.generic):  # before float: np.float64 is a float
        return {"$scalar": {"dtype": _dtype_of(value.dtype, where),
                            "value": encode(value.item(), where)}}
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        bits = struct.pack("<d", value)
        named = repr(value)
        return {"$float": named if struct.pack("<d", _NON_FINITE[named]) == bits
                else "0x" + bits[::-1].hex()}  # a NaN with a payload or a sign: its bits
    if isinstance(value, np.ndarray):
        return {"$array": {"dtype": _dtype_of(value.dtype, where), "shape": list(value.shape),
                           "base64": base64.b64encode(np.ascontiguousarray(value).tobytes())
                           .decode("ascii")}}
    if isinstance(value, tuple):
        return {"$tuple": [encode(v, f"{where}[{i}]") for i, v in enumerate(value)]}
    if isinstance(value, list):
        return [encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict):
        if all(isinstance(k, str) and not k.startswith("$") for k in value):
            return {k: encode(v, f"{where}[{k!r}]") for k, v in value.items()}
        return {"$dict": [[encode(k, f"{where} key {k!r}"), encode(v, f"{where}[{k!r}]")]
                          for k, v in value.items()]}
    raise ConfigurationError(
        f"{where}: a {type(value).__name__} has no plain-data form; give numbers, strings, "
        "None, numpy arrays of numbers, and lists, tuples and dicts of these")


def decode(data: Any, where: str = "the file") -> Any:
    """The value :func:`encode` gave ``data`` for; FileFormatError naming ``where`` if
    ``data`` does not follow the rules."""
    if data is None or isinstance(data, (bool, int, str, float)):
        return data
    if isinstance(data, list):
        return [decode(v, f"{where}[{i}]") for i, v in enumerate(data)]
    if not isinstance(data, dict):
        raise FileFormatError(f"{where}: unexpected {type(data).__name__}")
    tags = [k for k in data if k.startswith("$")]
    if not tags:
        return {k: decode(v, f"{where}[{k!r}]") for k, v in data.items()}
    if len(data) != 1:
        raise FileFormatError(f"{where}: a tagged value ({tags[0]}) must be the object's only key")
    tag, body = next(iter(data.items()))
    if tag == "$array":
        return _decode_array(body, where)
    if tag == "$scalar":
        fields = _fields(body, ("dtype", "value"), where)
        value = decode(fields["value"], where)
        if not isinstance(value, (bool, int, float)):
            raise FileFormatError(f"{where}: a numpy scalar needs a number, got {value!r}")
        dtype = _dtype(fields["dtype"], where)
        try:
            return dtype.type(value)
        except (OverflowError, ValueError, TypeError):
            raise FileFormatError(f"{where}: {value!r} is not a {dtype.str} number") from None
    if tag == "$float":
        if isinstance(body, str) and body in _NON_FINITE:
            return _NON_FINITE[body]
        if isinstance(body, str) and _NAN_BITS.fullmatch(body):
            value = struct.unpack("<d", bytes.fromhex(body[2:])[::-1])[0]
            if not math.isnan(value):
                raise FileFormatError(f"{where}: $float {body} is not a NaN (write numbers "
                                      "as JSON numbers)")
            return value
        raise FileFormatError(f"{where}: $float must be 'nan', 'inf', '-inf' or a NaN's 16 hex "
                              f"digits, got {body!r}")
    if tag == "$tuple":
        if not isinstance(body, list):
            raise FileFormatError(f"{where}: $tuple needs a list")
        return tuple(decode(v, f"{where}[{i}]") for i, v in enumerate(body))
    if tag == "$dict":
        if not isinstance(body, list) or not all(isinstance(p, list) and len(p) == 2
                                                 for p in body):
            raise FileFormatError(f"{where}: $dict needs a list of [key, value] pairs")
        out = {}
        for i, (k, v) in enumerate(body):
            key = decode(k, f"{where} key #{i}")
            try:
                out[key] = decode(v, f"{where}[{key!r}]")
            except TypeError:  # an unhashable key (a list, an array)
                raise FileFormatError(f"{where}: key #{i} is not hashable") from None
        return out
    raise FileFormatError(f"{where}: unknown tag {tag!r}")


@contextmanager
def replaced_atomically(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed to ``path`` when the block
    ends without an exception, removed otherwise. A reader (or a crash) never sees a
    half-written file at ``path``, and an earlier file there stays until replaced."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through :func:`replaced_atomically`; returns the path."""
    with replaced_atomically(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_json(path: str | Path, value: Any, where: str = "value") -> Path:
    """Write ``value`` (see :func:`encode`) to ``path`` atomically; returns the path."""
    text = json.dumps(encode(value, where), allow_nan=False, separators=(",", ":"))
    return write_atomic(path, text.encode("utf-8"))


def read_json(path: str | Path) -> Any:
    """The value a :func:`write_json` file holds. FileNotFoundError for a missing file;
    FileFormatError naming the file for anything else that is wrong with it."""
    path = Path(path)
    raw = path.read_bytes()
    try:
        data = json.loads(raw.decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise FileFormatError(f"{str(path)!r} is not a plain-data JSON file: "
                              f"{type(exc).__name__}: {exc}") from None
    try:
        return decode(data, str(path))
    except RecursionError:
        raise FileFormatError(f"{str(path)!r}: nested too deeply") from None


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON (non-finite floats are tagged $float)")


def _fields(body: Any, names: tuple[str, ...], where: str) -> dict[str, Any]:
    if not isinstance(body, dict) or sorted(body) != sorted(names):
        raise FileFormatError(f"{where}: expected an object with keys {list(names)}")
    return body


def _dtype_of(dtype: np.dtype, where: str) -> str:
    if dtype.kind not in _ARRAY_KINDS or dtype.fields is not None:
        raise ConfigurationError(f"{where}: numpy dtype {dtype} has no plain-data form; "
                                 "give booleans, integers, floats or complex numbers")
    return dtype.str


def _dtype(text: Any, where: str) -> np.dtype:
    if not isinstance(text, str) or len(text) > 4:
        raise FileFormatError(f"{where}: dtype must be a short string such as '<f8', "
                              f"got {text!r}")
    try:
        dtype = np.dtype(text)
    except (TypeError, ValueError):
        raise FileFormatError(f"{where}: unknown dtype {text!r}") from None
    if dtype.kind not in _ARRAY_KINDS or dtype.str != text:
        raise FileFormatError(f"{where}: dtype {text!r} is not one of booleans, integers, "
                              "floats or complex numbers")
    return dtype


def _decode_array(body: Any, where: str) -> np.ndarray:
    fields = _fields(body, ("dtype", "shape", "base64"), where)
    dtype = _dtype(fields["dtype"], where)
    shape = fields["shape"]
    if (not isinstance(shape, list) or len(shape) > 32
            or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0
                       for n in shape)):
        raise FileFormatError(f"{where}: shape must be a list of integers >= 0, got {shape!r}")
    if not isinstance(fields["base64"], str):
        raise FileFormatError(f"{where}: base64 must be a string")
    try:
        raw = base64.b64decode(fields["base64"], validate=True)
    except (binascii.Error, ValueError):
        raise FileFormatError(f"{where}: the array's base64 text is corrupt") from None
    if len(raw) != math.prod(shape) * dtype.itemsize:
        raise FileFormatError(f"{where}: {len(raw)} bytes do not make an array of shape "
                              f"{tuple(shape)} and dtype {dtype.str}")
    return np.frombuffer(raw, dtype=dtype).reshape(shape).copy()
