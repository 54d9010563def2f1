"""``mbsim run``: the packaged scenarios by name, a user's scenario file by path, --help."""

from pathlib import Path

import numpy as np
import pytest

from mbsim.cli import load_scenario, main
from mbsim.scenarios import SCENARIOS
from mbsim.timeseries import read_parquet

SLEW = Path(__file__).resolve().parents[1] / "examples" / "rw_slew.py"


@pytest.mark.parametrize("name", SCENARIOS)
def test_help_of_a_packaged_scenario_shows_its_options_and_docstring(name, capsys):
    with pytest.raises(SystemExit) as done:
        main(["run", name, "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: mbsim run {name} [-h] [--backend {{mujoco,pinocchio}}]")
    assert "--out OUT" in out and "--quick" in out
    doc = load_scenario(name).__doc__
    assert doc.splitlines()[0] in out and "Dispersions, from Python:" in out


def test_help_of_a_scenario_file(capsys):
    with pytest.raises(SystemExit) as done:
        main(["run", str(SLEW), "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: mbsim run rw_slew")
    assert "slews 30 deg about its axis 3" in out


def test_a_scenario_file_runs_by_path_from_any_folder(tmp_path, monkeypatch, capsys):
    """The file's run, through the command line, saves its time series bit for bit."""
    monkeypatch.chdir(tmp_path)  # an empty folder: nothing of the checkout beside it
    assert main(["run", str(SLEW), "--quick", "--out", "o"]) == 0
    assert "data: o/rw_slew.parquet" in capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["rw_slew.json",
                                                                   "rw_slew.parquet"]
    saved = read_parquet(tmp_path / "o" / "rw_slew.parquet")
    slew = load_scenario(str(SLEW))
    direct = slew.run("mujoco", 60.0)["series"]
    assert list(saved) == list(direct)
    for key, values in direct.items():
        np.testing.assert_array_equal(saved[key], values, err_msg=key)
    # The file's parameters reached the paper's build(): B starts at N, R is N turned
    # 30 deg about axis 3, so sigma_BR(0) = -sigma_RN; the loop (P raised: overdamped)
    # closes the error without overshoot, at first with the wheels saturated.
    sigma_BR = saved["sigma_BR"]
    np.testing.assert_allclose(sigma_BR[0], -np.array(slew.SIGMA_RN), rtol=0, atol=1e-15)
    assert np.all(np.diff(np.linalg.norm(sigma_BR, axis=1)) < 0)
    assert np.abs(saved["u_s"][0]).max() == 0.2


def test_unknown_names_and_files_without_main_are_refused(tmp_path, capsys):
    assert main(["run", "rw_attitude"]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'rw_attitude'" in err and all(n in err for n in SCENARIOS)
    assert main(["run", str(tmp_path / "missing.py")]) == 2
    assert "missing.py not found" in capsys.readouterr().err
    script = tmp_path / "no_main.py"
    script.write_text("x = 1\n")
    assert main(["run", str(script)]) == 2
    assert "no_main.py has no main(argv)" in capsys.readouterr().err
