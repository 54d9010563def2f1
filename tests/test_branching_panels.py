"""The staged deployment scenario (quick mode) on both backends."""

import numpy as np
import pytest

from mbsim.cli import load_scenario
from mbsim.errors import ConfigurationError

LEG = 1500.0


@pytest.fixture(scope="module")
def results():
    scenario = load_scenario("branching_panels")
    return scenario, {b: scenario.run(b, LEG) for b in ("mujoco", "pinocchio")}


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_staging_locks_and_stops(results, backend):
    scenario, res = results[0], results[1][backend]
    s, t = res["series"], res["series"]["t"]
    for leg, panels in enumerate(scenario.LEGS):
        before = t < leg * LEG - 1e-9
        for pid in panels:
            # Locked at the stowed angle until its leg starts (exact constraint).
            if before.any():
                assert np.max(np.abs(s[f"theta_{pid}"][before] - scenario.STOWED[pid])) < 1e-6
            # Deployed: within a few degrees of 0 when the leg ends (the PID's
            # gains are soft for panels of this inertia and it is still settling).
            end = np.argmin(np.abs(t - (leg + 1) * LEG))
            assert abs(s[f"theta_{pid}"][end]) < np.radians(6.0)
    # The stops hold every panel inside its range (0..90 or 0..180 deg): an
    # arrival is an impact that leaves the joint on its limit (to round-off: a
    # panel latched at its stop holds the latched value, ~1e-20 rad from it).
    for pid in scenario.PANELS:
        assert np.min(s[f"theta_{pid}"]) >= -1e-12
        assert np.max(s[f"theta_{pid}"]) <= scenario.STOWED[pid] + 1e-12


def test_backends_agree(results):
    a, b = results[1]["mujoco"]["series"], results[1]["pinocchio"]["series"]
    # Same integrator and tolerances (rtol 1e-5, atol 1e-6), but the backends'
    # round-off steers the adaptive step control apart, and 4500 s of lightly
    # damped panel oscillation (the PID's damping ratio is ~1e-3) accumulates the
    # per-step tolerance: measured 4e-3 rad. The accelerations themselves agree to
    # ~1e-12 (mbsim validate, tests/test_backends.py).
    for pid in load_scenario("branching_panels").PANELS:
        assert np.max(np.abs(a[f"theta_{pid}"] - b[f"theta_{pid}"])) < 2e-2


def test_dispersed_stowed_angles_hold_the_panels_until_their_leg():
    scenario = load_scenario("branching_panels")
    stowed = {pid: 1.2 + 0.05 * k for k, pid in enumerate(scenario.PANELS)}  # rad, in range
    res = scenario.run("mujoco", 300.0, stowed=stowed)
    s, t = res["series"], res["series"]["t"]
    for leg, panels in enumerate(scenario.LEGS):
        for pid in panels:
            waiting = t <= leg * 300.0
            assert np.max(np.abs(s[f"theta_{pid}"][waiting] - stowed[pid])) < 1e-6
            assert s[f"theta_{pid}_ref"][0] == stowed[pid]  # the profile starts there too
    with pytest.raises(ConfigurationError, match=r"no angle for the panels \['2n'\]"):
        scenario.build("mujoco", stowed={pid: 1.0 for pid in scenario.PANELS[:-1]})
