"""Orbital elements round trip and two-body invariants."""

import numpy as np
import pytest

from mbsim.orbits import OrbitalElements, elements_to_rv, rv_to_elements

MU = 3.986004415e14


@pytest.mark.parametrize("oe", [
    OrbitalElements(10000e3, 0.01, np.radians(33.3), np.radians(48.2),
                    np.radians(347.8), np.radians(85.3)),
    OrbitalElements(26560e3, 0.7, np.radians(63.4), np.radians(120.0),
                    np.radians(270.0), np.radians(10.0)),
])
def test_round_trip(oe):
    r, v = elements_to_rv(MU, oe)
    back = rv_to_elements(MU, r, v)
    np.testing.assert_allclose([back.a, back.e, back.i, back.raan, back.argp, back.f],
                               [oe.a, oe.e, oe.i, oe.raan, oe.argp, oe.f], rtol=1e-10, atol=1e-10)
    # vis-viva
    assert abs(v @ v - MU * (2 / np.linalg.norm(r) - 1 / oe.a)) < 1e-9 * (v @ v)


def test_inconsistent_elements_are_rejected():
    with pytest.raises(ValueError, match="inconsistent"):
        elements_to_rv(MU, OrbitalElements(-1e7, 0.5, 0, 0, 0, 0))
