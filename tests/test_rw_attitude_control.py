"""The reaction-wheel attitude-control scenario on both backends, against the peer."""

import numpy as np
import pyarrow.parquet as pq
import pytest

from mbsim.cli import load_scenario
from mbsim.errors import ConfigurationError
from mbsim.timeseries import read_parquet


@pytest.fixture(scope="module")
def full_runs():
    scenario = load_scenario("rw_attitude_control")
    return {b: scenario.run(b, 600.0) for b in ("mujoco", "pinocchio")}


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_matches_the_peer_after_ten_minutes(full_runs, backend):
    res = full_runs[backend]
    # Basilisk 2.12.1 with MuJoCo (NOTES.md): 6.41e-4 and 5.47e-5 rad/s, given to
    # three digits; same model, gains, RK4 step and 10 Hz flight software.
    assert abs(res["final_sigma_BR_norm"] / 6.41e-4 - 1) < 1e-3
    assert abs(res["final_omega_BR_norm_rad_s"] / 5.47e-5 - 1) < 1e-3
    assert res["max_wheel_torque_N_m"] <= 0.2 + 1e-15  # saturation honoured
    assert res["derivative_evaluations"] == 24000  # RK4: 4 per 0.1 s step


def test_control_goal_and_backend_agreement(full_runs):
    a, b = full_runs["mujoco"]["series"], full_runs["pinocchio"]["series"]
    sigma = np.linalg.norm(a["sigma_BR"], axis=1)
    assert sigma[-1] < 1e-3 * sigma[0] / 0.37  # from |sigma_BR(0)| = 0.37 to < 1e-3
    # Identical integrator steps and flight software; the accelerations agree to
    # ~1e-12 relative (the scene's co-moving origin keeps the 7 km/s orbital
    # velocity out of the backends' spatial algebra). Measured after 6000 steps:
    # 1.5e-13 in sigma_BR, 3e-14 rad/s in omega_BR, 7e-10 rad/s in wheel speeds.
    np.testing.assert_allclose(a["sigma_BR"], b["sigma_BR"], atol=1e-11)
    np.testing.assert_allclose(a["omega_BR_B"], b["omega_BR_B"], atol=1e-12)
    np.testing.assert_allclose(a["Omega"], b["Omega"], rtol=0, atol=1e-7)


def test_quick_mode_writes_data_figures_and_metrics(full_runs, tmp_path):
    scenario = load_scenario("rw_attitude_control")
    assert scenario.main(["--quick", "--out", str(tmp_path)]) == 0
    for name in ("rw_attitude_control_errors.png", "rw_attitude_control_wheels.png",
                 "rw_attitude_control.json"):
        assert (tmp_path / name).stat().st_size > 0
    path = tmp_path / "rw_attitude_control.parquet"
    assert pq.read_schema(path).names == ["t", *(f"{name}_{i}" for name in (
        "sigma_BR", "omega_BR_B", "u_s", "Omega") for i in (1, 2, 3))]
    # Fixed steps: the 60 s run is the first minute of the 600 s one, bit for bit,
    # and the file holds exactly that.
    saved, full = read_parquet(path), full_runs["mujoco"]["series"]
    assert len(saved["t"]) == 601 and saved["t"][-1] == 60.0
    for key, values in full.items():
        np.testing.assert_array_equal(saved[key], values[:601], err_msg=key)


def test_build_parameters_set_the_initial_state():
    scenario = load_scenario("rw_attitude_control")
    sigma_BN, omega_BN_B, Omega = [0.2, -0.1, 0.05], [0.01, 0.02, -0.03], [10.0, -20.0, 30.0]
    setup = scenario.build("mujoco", sigma_BN=sigma_BN, omega_BN_B=omega_BN_B, Omega=Omega)
    setup["sim"].run(0.0)
    rec = setup["recorders"]
    # R = N (inertial pointing at sigma_RN = 0): the tracking error is the bus's state,
    # through the scene's quaternion and back (round-off only).
    np.testing.assert_allclose(rec["guidance"].sigma_BR[0], sigma_BN, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rec["guidance"].omega_BR_B[0], omega_BN_B, rtol=0, atol=1e-15)
    np.testing.assert_array_equal([r.state[0] for r in rec["speeds"]], Omega)
    with pytest.raises(ConfigurationError, match="Omega must give 3 wheel speeds"):
        scenario.build("mujoco", Omega=[1.0, 2.0])
