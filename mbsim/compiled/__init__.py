"""mbsim's compiled code, by role.

* :mod:`mbsim.compiled.planner` — the planner: which models of a task (or of a
  scene's dynamics task) fuse into one compiled program
  (:class:`~mbsim.compiled.planner.ModelSequence`, :class:`~mbsim.compiled.planner.CompiledUpdate`).
* :mod:`mbsim.compiled.interpreter` — the interpreter that runs such a program,
  and the library models' kernels it dispatches to (their opcodes).
* :mod:`mbsim.compiled.scene_kernels` — the kernels of a scene evaluation and of
  the Runge-Kutta stages (kinematics publishing, loads, constraints, manifold).
* :mod:`mbsim.compiled.jit` — the one ``jit`` they all compile with, and the
  guard of their on-disk cache.

The backends' own compiled paths live beside them (``mbsim.backends``).
"""

from __future__ import annotations

#: False fuses nothing: every model runs its own ``update`` (a library model
#: its own kernel, alone: the same arithmetic) and every scene evaluation runs
#: in Python (to compare, or to debug step by step); takes effect at the next
#: ``Simulation.run``.
enabled = True

from mbsim.compiled.planner import CompiledUpdate, ModelSequence  # noqa: E402

__all__ = ["enabled", "CompiledUpdate", "ModelSequence"]
