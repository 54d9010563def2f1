"""The paper's scenario :mod:`mbsim.scenarios.branching_panels`, as a script.

``python examples/branching_panels.py [--backend pinocchio] [--out DIR] [--quick]``
is ``mbsim run branching_panels`` with the same options.
"""

from mbsim.scenarios.branching_panels import main

if __name__ == "__main__":
    raise SystemExit(main())
