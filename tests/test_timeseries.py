"""Saved time series: column names, and the exact float64 round trip through Parquet."""

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from mbsim import MassPropertiesMsg
from mbsim.errors import ConfigurationError
from mbsim.timeseries import component_names, read_parquet, write_parquet


def bits(a: np.ndarray) -> np.ndarray:
    """The float64 bit patterns: tells -0.0 from 0.0 and one NaN payload from another."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def test_component_names_are_one_based_and_row_major():
    assert component_names("state", ()) == ["state"]
    assert component_names("sigma_BR", (3,)) == ["sigma_BR_1", "sigma_BR_2", "sigma_BR_3"]
    assert component_names("I_B", (3, 3)) == [f"I_B_{i}{j}" for i in "123" for j in "123"]
    assert component_names("Gs_B", (3, 2)) == ["Gs_B_11", "Gs_B_12", "Gs_B_21", "Gs_B_22",
                                               "Gs_B_31", "Gs_B_32"]
    # Past 9 a vector's index stays unambiguous; a matrix's indices get a separator.
    assert component_names("theta", (12,))[9:] == ["theta_10", "theta_11", "theta_12"]
    names = component_names("M", (10, 10))
    assert names[:2] == ["M_1_1", "M_1_2"] and names[-1] == "M_10_10"
    assert len(set(names)) == 100


@pytest.fixture
def recorded():
    """A per-write recorder of a message with a scalar, a vector and a matrix field, fed
    values that a lossy format would alter: -0.0, subnormals, extremes, full mantissas."""
    rng = np.random.default_rng(4)
    msg = MassPropertiesMsg("probe")
    rec = msg.recorder()
    specials = [-0.0, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, -1 / 3]
    for k in range(40):
        values = rng.normal(size=13) * 10.0 ** rng.integers(-300, 300, size=13)
        values[k % 13] = specials[k % len(specials)]
        msg.write(time=0.1 * k + 1e-17 * k, mass=values[0], c_B=values[1:4],
                  I_B=values[4:].reshape(3, 3))
    return rec


def test_recorder_parquet_round_trip_is_bit_exact(recorded, tmp_path):
    path = recorded.to_parquet(tmp_path / "probe.parquet")
    back = read_parquet(path)
    assert list(back) == ["t", "mass", "c_B", "I_B"]
    for name, expected in recorded.series().items():
        assert back[name].shape == expected.shape
        np.testing.assert_array_equal(bits(back[name]), bits(expected), err_msg=name)
    assert len(recorded) == 40 and back["I_B"].shape == (40, 3, 3)


def test_recorder_columns_are_named_as_the_fields_write_them(recorded, tmp_path):
    table = pq.read_table(recorded.to_parquet(tmp_path / "probe.parquet"))
    assert table.column_names == (["t", "mass", "c_B_1", "c_B_2", "c_B_3"]
                                  + [f"I_B_{i}{j}" for i in "123" for j in "123"])
    assert all(field.type == pa.float64() for field in table.schema)
    np.testing.assert_array_equal(table.column("I_B_23").to_numpy(), recorded.I_B[:, 1, 2])
    np.testing.assert_array_equal(table.column("c_B_3").to_numpy(), recorded.c_B[:, 2])
    frame = recorded.to_pandas()
    assert list(frame.columns) == table.column_names
    np.testing.assert_array_equal(bits(frame["I_B_31"].to_numpy()), bits(recorded.I_B[:, 2, 0]))


def test_units_and_shapes_are_kept_in_the_metadata(recorded, tmp_path):
    import json

    path = recorded.to_parquet(tmp_path / "probe.parquet")
    spec = json.loads(pq.read_schema(path).metadata[b"mbsim"])["series"]
    assert spec["t"] == {"shape": [], "unit": "s"}
    assert spec["c_B"] == {"shape": [3], "unit": "m"}
    assert spec["I_B"] == {"shape": [3, 3], "unit": "kg m^2"}


def test_an_empty_recorder_round_trips(tmp_path):
    rec = MassPropertiesMsg("never written").recorder()
    back = read_parquet(rec.to_parquet(tmp_path / "empty.parquet"))
    assert back["t"].shape == (0,) and back["I_B"].shape == (0, 3, 3)


def test_a_foreign_table_reads_as_its_columns(tmp_path):
    path = tmp_path / "foreign.parquet"
    pq.write_table(pa.table({"time": [0.0, 1.0], "x": [2.5, -0.0]}), path)
    back = read_parquet(path)
    assert list(back) == ["time", "x"]
    np.testing.assert_array_equal(bits(back["x"]), bits(np.array([2.5, -0.0])))


def test_inconsistent_series_are_rejected_by_name(tmp_path):
    t = np.arange(3.0)
    with pytest.raises(ConfigurationError, match="'u_s': expected 3 rows"):
        write_parquet(tmp_path / "a.parquet", {"t": t, "u_s": np.zeros((4, 3))})
    with pytest.raises(ConfigurationError, match="no 't' entry"):
        write_parquet(tmp_path / "b.parquet", {"u_s": np.zeros((3, 3))})
    with pytest.raises(ConfigurationError, match="column 'x_1' is also a column of 'x'"):
        write_parquet(tmp_path / "c.parquet", {"t": t, "x": np.zeros((3, 2)), "x_1": t})
    with pytest.raises(ConfigurationError, match=r"\['Omega'\]: no unit given"):
        write_parquet(tmp_path / "d.parquet", {"t": t, "u_s": t, "Omega": t}, {"u_s": "N m"})
    assert not any(tmp_path.iterdir())  # nothing half-written
