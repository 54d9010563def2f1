"""``NUMBA_DISABLE_JIT=1`` runs the same source as Python (to debug the kernels
step by step), with the compiled run's results bit for bit."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mbsim.scenarios import rw_attitude_control as rw

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import sys
import numpy as np
from mbsim.scenarios import rw_attitude_control as rw
setup = rw.build(sys.argv[1])
setup["sim"].run(2.0)
print(setup["scene"]._plan.python_reason())
np.save(sys.argv[2], setup["scene"].y)
"""


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_pure_python_run_is_the_compiled_run(tmp_path, backend):
    out = tmp_path / "y.npy"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", SCRIPT, backend, str(out)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "NUMBA_DISABLE_JIT=1: no fused path"
    setup = rw.build(backend)
    setup["sim"].run(2.0)
    np.testing.assert_array_equal(np.load(out), setup["scene"].y)
