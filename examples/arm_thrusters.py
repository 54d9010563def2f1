"""The paper's scenario :mod:`mbsim.scenarios.arm_thrusters`, as a script.

``python examples/arm_thrusters.py [--backend pinocchio] [--out DIR] [--quick]``
is ``mbsim run arm_thrusters`` with the same options.
"""

from mbsim.scenarios.arm_thrusters import main

if __name__ == "__main__":
    raise SystemExit(main())
