"""The contact example :mod:`mbsim.scenarios.asteroid_landing`, as a script.

``python examples/asteroid_landing.py [--backend pinocchio] [--out DIR] [--quick]``
is ``mbsim run asteroid_landing`` with the same options.
"""

from mbsim.scenarios.asteroid_landing import main

if __name__ == "__main__":
    raise SystemExit(main())
