"""The packaged contact example: a four-legged lander on a 1 km asteroid."""

from __future__ import annotations

import math
import warnings

import mujoco
import numpy as np
import pytest

from mbsim.attitude import mrp_to_quat
from mbsim.errors import ContactStiffnessWarning, SlowPathWarning
from mbsim.scenarios import asteroid_landing as landing


def _quick(backend: str) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SlowPathWarning)
        warnings.simplefilter("ignore", ContactStiffnessWarning)
        return landing.run(backend, 12.0)  # the --quick run


@pytest.fixture(scope="module")
def runs() -> dict[str, dict]:
    return {backend: _quick(backend) for backend in ("mujoco", "pinocchio")}


def test_touchdown_when_the_lowest_foot_reaches_the_surface(runs) -> None:
    """Free fall in the point-mass field until the lowest foot touches: the first
    tick with a leg force is the one after that instant."""
    m = landing.build("mujoco")["scene"].vehicle.mj_model
    d = mujoco.MjData(m)
    d.qpos[:3] = [0.0, 0.0, landing.RADIUS + 1.5]  # build()'s defaults
    d.qpos[3:7] = mrp_to_quat([math.tan(math.radians(6.0) / 4), 0.0, 0.0])
    mujoco.mj_kinematics(m, d)
    feet = [m.geom(f"foot_{leg}").id for leg in landing.LEGS]
    clearance = min(np.linalg.norm(d.geom_xpos[g]) - landing.RADIUS - m.geom_size[g, 0]
                    for g in feet)
    g = landing.MU / (landing.RADIUS + 1.2) ** 2  # m/s^2 over the 0.3 m of the fall
    speed = 0.08
    t_touch = (-speed + math.sqrt(speed**2 + 2 * g * clearance)) / g
    for result in runs.values():
        assert 0.0 <= result["first_touchdown_s"] - t_touch <= 0.005 + 1e-9


def test_the_lander_does_not_bounce_away_and_the_backends_agree(runs) -> None:
    mj, pin = runs["mujoco"], runs["pinocchio"]
    s = mj["series"]
    assert mj["peak_leg_force_N"] > 10.0  # it landed on its legs ...
    assert s["v_r"].max() < 0.05 * 0.08  # ... and leaves at under 5 % of its speed
    assert s["v_r"][-1] > 0.0  # (on a slow hop at 12 s)
    assert np.all(s["h"] > 1.0)  # the hub never reaches the surface
    for key in ("h", "v_r", "v_h"):
        np.testing.assert_allclose(pin["series"][key], s[key], rtol=1e-6, atol=1e-8,
                                   err_msg=key)
