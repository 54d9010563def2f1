"""Plain-data files (checkpoints, campaign files): every value a state_dict holds comes
back exactly, with its type; no input makes the decoder build anything but plain data,
or fail with anything but FileFormatError."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mbsim import ConfigurationError, plain_data
from mbsim.errors import FileFormatError


def test_plain_data_round_trips_every_state_type_exactly():
    value = {"f": [0.1, -0.0, 5e-324, float("nan"), float("inf")], "t": (1, "a", None),
             "big": 2**100, "keys": {3: "int key", ("a", 1): "tuple key", "$x": True},
             "arrays": [np.arange(6.0).reshape(2, 3), np.array([np.nan, -0.0]),
                        np.array([1, 2], dtype=np.int32), np.zeros((0, 4)), np.array(True)],
             "scalars": [np.float64(0.3), np.int64(-7), np.bool_(False)],
             "rng": np.random.default_rng(5).bit_generator.state}
    back = plain_data.decode(json.loads(json.dumps(plain_data.encode(value))))
    assert repr(back["t"]) == repr(value["t"]) and back["big"] == 2**100
    assert back["keys"] == value["keys"] and back["rng"] == value["rng"]
    assert np.array(back["f"]).tobytes() == np.array(value["f"]).tobytes()
    for a, b in zip(back["arrays"] + back["scalars"], value["arrays"] + value["scalars"]):
        assert type(a) is type(b) and a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()
    with pytest.raises(ConfigurationError, match=r"value\['bad'\]: a object has no plain"):
        plain_data.encode({"bad": object()})
    with pytest.raises(ConfigurationError, match="dtype <U1 has no plain-data form"):
        plain_data.encode(np.array(["a"]))


scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**70, 2**70), st.text(max_size=5),
                    st.floats(allow_nan=True, allow_infinity=True))
keys = st.one_of(st.text(max_size=4), st.integers(-5, 5), st.tuples(st.integers(0, 3)))
arrays = st.builds(lambda dtype, n, seed: np.random.default_rng(seed).normal(size=n).astype(dtype),
                   st.sampled_from(["<f8", "<f4", "<i8", "|b1", "<c16"]), st.integers(0, 5),
                   st.integers(0, 100))
values = st.recursive(st.one_of(scalars, arrays),
                      lambda inner: st.one_of(st.lists(inner, max_size=4),
                                              st.tuples(inner, inner),
                                              st.dictionaries(keys, inner, max_size=4)),
                      max_leaves=20)


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return (type(b) is np.ndarray and a.dtype == b.dtype and a.shape == b.shape
                and a.tobytes() == b.tobytes())
    if isinstance(a, float):
        return type(b) is float and np.array(a).tobytes() == np.array(b).tobytes()
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, dict):
        return type(b) is dict and list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


@settings(max_examples=200, deadline=None)
@given(values)
def test_any_state_round_trips_through_json_bit_for_bit(value):
    text = json.dumps(plain_data.encode(value), allow_nan=False)
    assert _same(value, plain_data.decode(json.loads(text)))


json_like = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False),
              st.text(max_size=6),
              st.sampled_from(["$array", "$tuple", "$dict", "<f8", "<i1", "|b1", "|O", "nan",
                               "0x7ff8000000000001", "0x3ff0000000000000"])),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.sampled_from(["$array", "$scalar", "$float", "$tuple", "$dict",
                                         "dtype", "shape", "base64", "value", "x"]),
                        inner, max_size=3)),
    max_leaves=15)


@settings(max_examples=300, deadline=None)
@given(json_like)
def test_no_input_decodes_to_anything_but_plain_data(data):
    try:
        value = plain_data.decode(data)
    except FileFormatError:
        return
    allowed = (type(None), bool, int, float, str, list, tuple, dict, np.ndarray, np.generic)

    def check(v):
        assert isinstance(v, allowed), type(v)
        if isinstance(v, (list, tuple)):
            for x in v:
                check(x)
        elif isinstance(v, dict):
            for k, x in v.items():
                check(k)
                check(x)
        elif isinstance(v, np.ndarray):
            assert v.dtype.kind in "biufc"

    check(value)
