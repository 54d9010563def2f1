"""The paper's scenario :mod:`mbsim.scenarios.rw_attitude_control`, as a script.

``python examples/rw_attitude_control.py [--backend pinocchio] [--out DIR] [--quick]``
is ``mbsim run rw_attitude_control`` with the same options.
"""

from mbsim.scenarios.rw_attitude_control import main

if __name__ == "__main__":
    raise SystemExit(main())
