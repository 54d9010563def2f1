"""Two simulations in one process do not disturb each other.

The arena that holds every message, the wiring counter and ``mbsim.compiled.enabled``
are process-wide. Sharing them is harmless only if a simulation's results do not
depend on what another one does in between: another simulation's wiring changes
make this one rebuild its plans (a cost, not a change of arithmetic), and its
messages live in slots no one else writes. Checked here on the paper's scenarios,
built and run interleaved in legs, against each run alone, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from mbsim.scenarios import branching_panels, rw_attitude_control


def _series(setup: dict) -> dict[str, np.ndarray]:
    """Every recorded time series of a scenario, and the scene's final state."""
    out: dict[str, np.ndarray] = {"y": setup["scene"].y.copy()}
    recorders = setup["recorders"]
    for key, rec in recorders.items():
        for i, r in enumerate(rec if isinstance(rec, list) else [rec]):
            out[f"{key}[{i}]"] = r._data[: len(r)].copy()
    return out


def _rw(backend: str) -> Callable[[], dict]:
    return lambda: rw_attitude_control.build(backend)


def _panels(backend: str) -> Callable[[], dict]:
    return lambda: branching_panels.build(backend, leg_duration=60.0)


CASES = {
    "reaction wheels, MuJoCo + Pinocchio": ((_rw("mujoco"), (4.0, 9.0, 15.0)),
                                            (_rw("pinocchio"), (3.0, 10.0, 15.0))),
    "reaction wheels + panels, MuJoCo": ((_rw("mujoco"), (5.0, 12.0, 20.0)),
                                         (_panels("mujoco"), (40.0, 90.0, 180.0))),
}


@pytest.mark.parametrize("case", list(CASES))
def test_interleaved_simulations_equal_each_alone(case: str) -> None:
    (build_a, legs_a), (build_b, legs_b) = CASES[case]
    alone = []
    for build, legs in ((build_a, legs_a), (build_b, legs_b)):
        setup = build()
        for until in legs:
            setup["sim"].run(until)
        alone.append(_series(setup))

    # Built together (their messages interleaved in the arena), run leg by leg in
    # turn (each leg of one rewires nothing of the other, but bumps shared state).
    setups: list[Any] = [build_a(), build_b()]
    for until_a, until_b in zip(legs_a, legs_b, strict=True):
        setups[0]["sim"].run(until_a)
        setups[1]["sim"].run(until_b)
    for setup, reference in zip(setups, alone, strict=True):
        together = _series(setup)
        assert together.keys() == reference.keys()
        for key, value in reference.items():
            assert len(value) > 1 or key == "y", key  # something was recorded
            np.testing.assert_array_equal(together[key], value, err_msg=f"{case}: {key}")
