"""Campaigns: dispersions read back from the live simulation, results independent of
the executor (serial, process pool, Dask) bit for bit, faults recorded and reproduced,
resumption after kill -9 equal to an uninterrupted campaign, files that run no code,
and the command line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mbsim.campaign import (
    CampaignFolder,
    Elements,
    SerialExecutor,
    Uniform,
    local_pool,
    run_campaign,
)
from mbsim.campaign.campaign import Retain
from mbsim.cli import main as cli_main
from mbsim.effects.gravity_models import MU_EARTH
from mbsim.errors import CampaignError
from mbsim.orbits import elements_to_rv
from mbsim.scenarios import rw_attitude_control as rw

from campaign_builds import KICK_TIME, faulty_campaign, rw_campaign

TESTS = Path(__file__).resolve().parent


def table(folder: CampaignFolder) -> pd.DataFrame:
    """The summary without the wall times (the only column that may differ)."""
    return folder.summary().drop(columns="wall_s")


def assert_same_campaign(a: CampaignFolder, b: CampaignFolder, runs: int) -> None:
    pd.testing.assert_frame_equal(table(a), table(b), check_exact=True)
    for i in range(runs):
        sa, sb = a.series(i), b.series(i)
        assert list(sa) == list(sb)
        for name in sa:
            assert sa[name].tobytes() == sb[name].tobytes(), (i, name)


def test_dispersed_values_are_those_of_the_live_simulation():
    """Each drawn value read back from the objects the run integrates (basilisk#1164)."""
    campaign = rw_campaign(4, orbit=Elements(rw.ORBIT, {"a": Uniform(-1e4, 1e4),
                                                         "f": Uniform(-0.01, 0.01)}))
    for i in range(campaign.runs):
        drawn, setup = campaign.setup(i)
        sim, scene = setup["sim"], setup["scene"]
        sim.initialize()
        bus = scene.get_body("bus")
        state = bus.get_origin().state_out_msg.read()
        np.testing.assert_allclose(state.sigma_BN, drawn["sigma_BN"], rtol=0, atol=1e-15)
        np.testing.assert_allclose(state.omega_BN_B, drawn["omega_BN_B"], rtol=0, atol=1e-15)
        r_N, v_N = elements_to_rv(MU_EARTH, drawn["orbit"])
        assert drawn["orbit"] != rw.ORBIT
        np.testing.assert_allclose(state.r_BN_N, r_N, rtol=1e-15)
        np.testing.assert_allclose(state.v_BN_N, v_N, rtol=1e-15)
        _, _, I_B = scene.backend.body_mass_properties(bus.id)
        np.testing.assert_allclose(I_B, drawn["I_bus_B"], rtol=1e-14)
        models = {type(m).__name__: m for m in sim.models}
        np.testing.assert_array_equal(models["RwMotorTorque"].u_max, drawn["u_max"])
        rw_config = models["MrpFeedback"].rw_params_in_msg.source.payload
        np.testing.assert_array_equal(rw_config.u_max, [drawn["u_max"]] * 3)
        # ... and what the run does with them: the commanded torque is clamped at u_max.
        sim.run(2.0)
        peak = max(np.abs(r.input).max() for r in setup["recorders"]["torques"])
        assert peak == pytest.approx(drawn["u_max"], rel=1e-12)


def test_results_do_not_depend_on_the_executor(tmp_path):
    """Serial, a 2-process pool and Dask (LocalCluster, 2 processes) give the same
    summary and series bit for bit."""
    campaign = rw_campaign(6)
    serial = run_campaign(campaign, tmp_path / "serial", executor=SerialExecutor(),
                          figures=False)
    pool = run_campaign(campaign, tmp_path / "pool", executor=local_pool(2), figures=False)
    assert_same_campaign(serial, pool, 6)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dask = run_campaign(campaign, tmp_path / "dask", executor=client.get_executor(),
                            figures=False)
    assert_same_campaign(serial, dask, 6)
    summary = serial.summary()
    assert (summary["status"] == "ok").all() and summary["run"].tolist() == list(range(6))
    assert summary["final_sigma_BR_norm"].nunique() == 6  # six different cases


def test_failed_runs_are_recorded_and_reproduced(tmp_path):
    campaign = faulty_campaign(8)
    folder = run_campaign(campaign, tmp_path / "c", executor=SerialExecutor(), figures=True)
    summary = folder.summary()
    raised = summary[summary["fault"] > 0.75]
    kicked = summary[(summary["fault"] > 0.5) & (summary["fault"] <= 0.75)]
    ok = summary[summary["fault"] <= 0.5]
    assert len(raised) and len(kicked) and len(ok)  # seed 7 draws all three kinds
    assert (raised["status"] == "failed").all() and (ok["status"] == "ok").all()
    assert raised["error"].str.contains("ValueError: fault .* > 0.75: this build refuses").all()
    assert (kicked["status"] == "non-finite").all()
    assert kicked["error"].str.contains("NonFiniteError").all()
    assert raised["final_sigma_BR_norm"].isna().all()
    assert kicked["max_wheel_torque_N_m"].isna().all()
    for i in kicked["run"]:
        t = folder.series(int(i))["t"]  # retained until the state overflowed
        assert t[-1] == KICK_TIME - 1.0 or t[-1] == KICK_TIME
    assert not folder.series(int(raised["run"].iloc[0]))  # nothing was built, nothing kept
    assert (tmp_path / "c" / "envelope.png").is_file()
    for i in (int(raised["run"].iloc[0]), int(kicked["run"].iloc[0]), int(ok["run"].iloc[0])):
        again = campaign.rerun(i)
        stored = folder.row(i)
        assert list(again.row) == list(stored) and _nan_equal(again.row, stored)
        assert list(again.series) == list(folder.series(i))
        for name, values in again.series.items():
            assert values.tobytes() == folder.series(i)[name].tobytes()


def _nan_equal(a: dict, b: dict) -> bool:
    """Rows equal, NaN metrics included."""
    return all((a[k] == b[k]) or (a[k] != a[k] and b[k] != b[k]) for k in a if k != "wall_s")


_CAMPAIGN_PROCESS = """
import sys
sys.path.insert(0, {tests!r})
from campaign_builds import rw_campaign
from mbsim.campaign import SerialExecutor, run_campaign
run_campaign(rw_campaign({runs}, duration=600.0), {out!r}, executor=SerialExecutor(),
             figures=False)
"""


def test_resume_after_kill_runs_only_the_missing_runs(tmp_path):
    runs = 16
    out = tmp_path / "killed"
    script = _CAMPAIGN_PROCESS.format(tests=str(TESTS), runs=runs, out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=TESTS.parent,
                            env={**os.environ, "PYTHONPATH": str(TESTS.parent)})
    folder = CampaignFolder(out)
    deadline = time.monotonic() + 120
    while len(folder.done()) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = folder.done()
    assert 3 <= len(done) < runs, f"killed after {len(done)} of {runs} runs"
    assert not folder.summary_path.exists()
    before = {i: folder.row_path(i).stat().st_mtime_ns for i in done}

    resumed = run_campaign(rw_campaign(runs, duration=600.0), out, executor=SerialExecutor(),
                           resume=True, figures=False)
    assert {i: folder.row_path(i).stat().st_mtime_ns for i in done} == before  # not rerun
    whole = run_campaign(rw_campaign(runs, duration=600.0), tmp_path / "whole",
                         executor=local_pool(2), figures=False)
    assert_same_campaign(resumed, whole, runs)
    # No temporary file of the killed write counts, or stays in the dataset's way.
    assert len(pd.read_parquet(out / "series")["run"].unique()) == runs


def test_resume_refuses_another_campaign(tmp_path):
    run_campaign(rw_campaign(2), tmp_path, executor=SerialExecutor(), figures=False)
    with pytest.raises(CampaignError, match="holds a campaign already"):
        run_campaign(rw_campaign(2), tmp_path, executor=SerialExecutor())
    with pytest.raises(CampaignError, match="holds another campaign: its seed is 7"):
        run_campaign(rw_campaign(2, seed=8), tmp_path, executor=SerialExecutor(), resume=True)


def test_campaign_files_are_json_and_parquet_and_hostile_ones_fail_clearly(tmp_path):
    folder = run_campaign(rw_campaign(3), tmp_path / "c", executor=SerialExecutor())
    kinds = set()
    for path in (tmp_path / "c").rglob("*"):
        if path.is_file():
            head = path.read_bytes()[:8]
            kinds.add(path.suffix)
            assert not head.startswith(b"\x80"), f"{path} looks like a pickle"
            if path.suffix == ".json":
                json.loads(path.read_text())
            elif path.suffix == ".parquet":
                assert head[:4] == b"PAR1"
            else:
                assert path.suffix == ".png" and head[:4] == b"\x89PNG"
    assert kinds == {".json", ".parquet", ".png"}
    # Readable by pandas (and polars) as one table partitioned by run.
    series = pd.read_parquet(tmp_path / "c" / "series")
    assert sorted(series["run"].astype(int).unique()) == [0, 1, 2]
    assert list(series.columns[:4]) == ["t", "sigma_BR_1", "sigma_BR_2", "sigma_BR_3"]
    polars = pytest.importorskip("polars")
    frame = polars.read_parquet(str(tmp_path / "c" / "series" / "*" / "*.parquet"),
                                hive_partitioning=True)
    assert frame.height == len(series)

    folder.series_path(2).write_bytes(b"PAR1 not really")
    with pytest.raises(CampaignError, match=r"run=2/data\.parquet is not a readable series"):
        folder.series(2)
    row = folder.row_path(1)
    row.write_text(row.read_text().replace('"status":"ok"', '"status":{"$array":1}'))
    with pytest.raises(CampaignError, match=r"000001\.json.*delete the file"):
        folder.row(1)
    row.write_text('{"run": 1, "status": "ok", "error": "", "wall_s": "fast"}')
    with pytest.raises(CampaignError, match="column 'wall_s' holds 'fast'"):
        folder.row(1)
    folder.manifest_path.write_bytes(b"\x80\x04\x95 a pickle")
    with pytest.raises(CampaignError, match="cannot read the campaign manifest"):
        run_campaign(rw_campaign(3), tmp_path / "c", executor=SerialExecutor(), resume=True)
    folder.manifest_path.write_text('{"format": "mbsim checkpoint"}')
    with pytest.raises(CampaignError, match="not an mbsim campaign manifest"):
        folder.manifest()


def test_retain_errors_stop_the_campaign_naming_the_fix(tmp_path):
    bad_path = rw_campaign(1)
    object.__setattr__(bad_path, "retain", [Retain("recorders.guidanse.msg")])
    with pytest.raises(CampaignError, match=r"recorders has no 'guidanse' \(keys: guidance"):
        bad_path.rerun(0)
    bad_period = rw_campaign(1)
    object.__setattr__(bad_period, "retain", [Retain("recorders.guidance.msg", period=0.25)])
    with pytest.raises(CampaignError, match="0.25 s is not a whole multiple of task 'fsw'"):
        bad_period.rerun(0)


def test_command_line_runs_and_resumes_a_scenario_campaign(tmp_path, capsys):
    out = tmp_path / "rw"
    argv = ["campaign", "rw_attitude_control", "--runs", "3", "--workers", "2", "--seed", "5",
            "--out", str(out), "--quick"]
    assert cli_main(argv) == 0
    assert "3 runs (3 ok)" in capsys.readouterr().out
    folder = CampaignFolder(out)
    assert {p.name for p in out.iterdir()} >= {"manifest.json", "summary.parquet",
                                                "envelope.png", "metrics.png"}
    summary = folder.summary()
    # The scenario's declared dispersions were drawn and applied: the metric equals
    # the scenario's own run with the drawn parameters.
    campaign = rw.CAMPAIGN.campaign(rw.build, name="rw_attitude_control", runs=3, seed=5,
                                    backend="mujoco", quick=True)
    alone = rw.run("mujoco", 60.0, **campaign.draw(2))
    assert summary["final_sigma_BR_norm"][2] == alone["final_sigma_BR_norm"]
    folder.row_path(1).unlink()
    assert cli_main(["campaign", "--resume", str(out)]) == 0
    pd.testing.assert_frame_equal(table(folder), summary.drop(columns="wall_s"))
    assert cli_main(["campaign", "--resume", str(out), "--runs", "5"]) == 2
    assert "--resume DIR takes no --runs" in capsys.readouterr().err
