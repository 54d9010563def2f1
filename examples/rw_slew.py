"""A user's scenario: the paper's reaction-wheel vehicle slews 30 deg about its axis 3.

It is the paper's scenario (:mod:`mbsim.scenarios.rw_attitude_control`) with other
parameters: the bus starts at rest in N, the reference R is N turned 30 deg about
axis 3, and the rate gain P is raised for a well-damped slew. A scenario file like
this one needs no checkout: any folder will do.

Run:  mbsim run examples/rw_slew.py [--backend pinocchio] [--out DIR] [--quick]
Writes DIR/rw_slew.parquet (t, sigma_BR_1..3, omega_BR_B_1..3, u_s_1..3, Omega_1..3)
and DIR/rw_slew.json (metrics).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from mbsim.scenario import scenario_main
from mbsim.scenarios import rw_attitude_control as rw

SLEW_ANGLE = math.radians(30.0)  # rad, about axis 3
SIGMA_RN = (0.0, 0.0, math.tan(SLEW_ANGLE / 4.0))  # MRP of R relative to N
P_GAIN = 60.0  # N m s


def run(backend: str = "mujoco", duration: float = 600.0) -> dict[str, Any]:
    """The slew for ``duration`` (s): the paper's scenario's metrics and time series."""
    return rw.run(backend, duration, sigma_BN=(0.0, 0.0, 0.0), omega_BN_B=(0.0, 0.0, 0.0),
                  sigma_RN=SIGMA_RN, P=P_GAIN)


def _summary(m: dict[str, Any]) -> str:
    angle = math.degrees(4.0 * math.atan(m["final_sigma_BR_norm"]))
    return f"attitude error {angle:.3g} deg at t = {m['simulated_s']:.0f} s"


def main(argv: Sequence[str] | None = None) -> int:
    return scenario_main(argv, name="rw_slew", doc=__doc__, run=run, units=rw.SERIES_UNITS,
                         summary=_summary, full=600.0, quick=60.0,
                         quick_help="60 s instead of 10 min (for tests)")


if __name__ == "__main__":
    raise SystemExit(main())
