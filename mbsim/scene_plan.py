"""How a scene evaluates: its kernel arguments and the compiled paths they allow.

Built once per plan (wiring) and state binding, because the attribute, slice
and dict lookups they replace would cost more than the kernels' arithmetic.
A :class:`ScenePlan` decides, for the backend's fused scene
(:mod:`mbsim.backends.fused`), whether an evaluation is one compiled call, two
around Python dynamics-task models, or Python; and
whether a fixed-step interval (``propagate_rk``) or the whole tick loop
(``run_ticks``) runs in the backend's fused path (one compiled call on MuJoCo;
compiled calls around pin's on Pinocchio).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple, NoReturn

import numpy as np

from mbsim import compiled as compiled_updates
from mbsim.backends.fused import no_jit
from mbsim.compiled.layouts import (
    MASS_CHANGED_AT_TICK,
    MASS_CHANGED_IN_INTERVAL,
    ConstraintBuffers,
    ConstraintRows,
    Loads,
    Publish,
    Shift,
    SolveTail,
)
from mbsim.compiled.planner import FUSED, NO_PROGRAM, PythonOnly
from mbsim.compiled.scene_kernels import tick_ns
from mbsim.dynamic_object import NS_PER_S
from mbsim.errors import IntegrationError
from mbsim.integrators import ExplicitRungeKutta
from mbsim.messages import wiring_version

if TYPE_CHECKING:
    from mbsim.scene import Scene

__all__ = ["KernelArgs", "ScenePlan"]

#: Kinds of evaluation (:meth:`ScenePlan.evaluation_plan`).
PYTHON, ONE_CALL, AROUND_MODELS = 0, 1, 2


class KernelArgs(NamedTuple):
    """The argument tuples of one plan and state binding (see mbsim.compiled.layouts)."""

    q: np.ndarray  #: (nq,) view of the scene's state
    v: np.ndarray  #: (nv,) view of the scene's state
    shift: Shift
    publish: Publish
    loads: Loads
    rows: ConstraintRows
    buffers: ConstraintBuffers
    solve_tail: SolveTail


class ScenePlan:
    """The kernel arguments and compiled evaluation of ``scene``.

    ``args``, ``compiled`` and ``evaluation`` are rebuilt on demand after
    :meth:`invalidate`, which the scene calls wherever what they were built
    from changes: the plan, the frame set or the state vector.
    """

    def __init__(self, scene: Scene) -> None:
        self._scene = scene
        self.args: KernelArgs | None = None
        self._compiled: Any = None  # the backend's compiled scene, or None
        self._reason: str | None = None  # why _compiled is None (python_reason)
        # The total mass the compiled CoM publish reads, and the mass inputs'
        # status (MassChecks): the arrays of the last kernel_args.
        self._total, self._mass_status = np.zeros(1), np.zeros(1, dtype=np.int64)
        self._falls_back = False  # see kernel_args
        #: How Scene.derivative evaluates, and until when (evaluation_plan), or None.
        self.evaluation: tuple | None = None
        # bundle()'s last answer for split False and True, with what it was built from.
        self._last_bundle: dict[bool, tuple | None] = {False: None, True: None}
        # The integrator arrays of the last compiled interval; placeholders of the
        # same types before one, so that derivative() alone compiles the same bundle.
        self._rk_arrays: tuple = ((np.zeros((1, 1)), np.zeros(1), np.zeros(1), False),
                                  (np.zeros((1, 1)), np.zeros(1), np.zeros(1), np.zeros(1)))

    def invalidate(self) -> None:
        self.args = self.evaluation = None
        self._last_bundle = {False: None, True: None}

    def kernel_args(self) -> KernelArgs:
        """The argument tuples of the per-evaluation kernels, and the compiled
        scene built on them when nothing needs Python between its phases."""
        sc = self._scene
        nq, nv = sc.nq, sc.nv
        q, v = sc.y[:nq], sc.y[nq : nq + nv]
        be, ks, ls, lt, jl = sc.backend, sc._kin_slots, sc._load_slots, sc._load_table, sc._layout
        shift = Shift(q, v, jl.free_pos, jl.free_vel, sc._q_shifted, sc._v_shifted, sc._origin,
                      sc._origin_v)
        publish = Publish(be.frame_r_N, be.frame_v_N, be.frame_dcm_NF, be.frame_omega_F,
                          sc._frame_rows, sc._origin, sc._origin_v, q, v, sc._joint_q,
                          sc._joint_v, ks.array, ks.starts["frames"], ks.times["frames"],
                          ks.starts["pos"], ks.times["pos"], ks.starts["vel"], ks.times["vel"])
        loads = Loads(ls.array, q, v, lt.ja_starts, lt.ja_dof, lt.ja_gear, lt.ja_lo, lt.ja_hi,
                      jl.damping, jl.stiff_q, jl.stiff_v, jl.stiff_k, jl.stiff_ref, lt.load_kind,
                      lt.load_frame, lt.load_starts, lt.load_gear, lt.load_lo, lt.load_hi,
                      be.frame_dcm_NF, lt.tau, lt.frame_wrench)
        cons = sc._constraints
        self.args = KernelArgs(q, v, shift, publish, loads, cons.rows, cons.buffers,
                               cons.solve_tail)
        # One compiled call per evaluation (or per fixed-step interval) where the
        # backend offers it and nothing needs Python between its phases.
        # (Model-owned states need nothing: their models write their rates.)
        if sc._mass_inputs.has_rates:
            self._reason = ("a body's mass properties are integrated states "
                            "(derivative_mass_properties_in_msg), which run in Python")
        elif any(sc._eq_active):
            self._reason = ("a weld or connect equality is engaged: its rows come from the "
                            "backend's frame_jacobians, called in Python")
        elif ks.needs_push or ls.needs_pull or ls.needs_push:
            self._reason = ("the scene's messages lie in more than one arena block, or a "
                            "per-write recorder records a kinematics output")
        else:
            self._reason = None
        self._total = np.array([be.total_mass()])
        com = (sc._origin, sc._origin_v, self._total, sc.com_state_out_msg.buffer)
        mass = sc._mass_inputs.checks(len(sc.y)) if sc._mass_inputs.has_absolute else None
        self._mass_status = np.zeros(1, dtype=np.int64) if mass is None else mass.status
        constraints = (cons.active, cons.rows, cons.buffers,
                       np.zeros((max(1, len(cons.buffers.unit)), nv)), cons.solve_tail)
        compiled = (None if self._reason else
                    be.compiled_scene(jl.galilean, shift, publish, loads, com, constraints,
                                      mass))
        # Whether _reason is a fall-back from a path the backend offers (falls_back).
        self._falls_back = self._reason is not None
        if isinstance(compiled, PythonOnly):
            self._reason, compiled = compiled.reason, None
            self._falls_back = no_jit() is None  # pure Python was asked for: no news
        elif compiled is None and self._reason is None:
            self._reason = f"the {be.name} backend has no fused path"
        self._compiled = compiled
        return self.args

    def refresh_total_mass(self) -> None:
        """The backend's total mass into the compiled CoM publish (after a body's
        mass changed)."""
        self._total[0] = self._scene.backend.total_mass()

    def take_mass_change(self) -> int:
        """0, or where the last fused call found a mass input changed
        (MASS_CHANGED_BEFORE or _AFTER, see mbsim.backends.fused); clears it."""
        stage = int(self._mass_status[0])
        self._mass_status[0] = 0
        return stage

    def falls_back(self) -> bool:
        """Whether :meth:`python_reason` is a fall-back from a fused path the backend
        offers (warned of at ``Simulation.run``); not when pure Python was asked
        for (``mbsim.compiled.enabled = False``, ``NUMBA_DISABLE_JIT=1``) or the
        backend has no fused path."""
        if self.args is None:
            self.kernel_args()
        return bool(compiled_updates.enabled) and self._falls_back

    def python_reason(self) -> str | None:
        """Why the scene's evaluations compose the backend's service calls in
        Python instead of running its fused scene (:mod:`mbsim.backends.fused`),
        e.g. ``"NUMBA_DISABLE_JIT=1: no fused path"``; None when they run fused."""
        if self.args is None:
            self.kernel_args()
        if not compiled_updates.enabled:
            return "mbsim.compiled.enabled = False"
        return self._reason

    def describe(self) -> list[str]:
        """How an evaluation, a fixed-step interval and the tick loop run, and why
        not compiled where they are not (lines for ``Simulation.describe``)."""
        if self.args is None:
            self.kernel_args()
        seq = self._scene._dynamics_sequence
        reason = self.python_reason()
        if reason is not None:
            evaluation = f"Python: {reason}"
        elif all(where == FUSED for _, where, _ in seq.placements()):
            evaluation = f"compiled: {self._compiled.summary}"
        else:
            evaluation = (f"compiled: {self._compiled.summary}; split around the dynamics-task "
                          "models that run on their own")
        lines = [f"evaluation: {evaluation}"]
        reason = self.tick_loop_reason()
        lines.append("tick loop: " + (f"{self._compiled.tick_loop}, when every task is one "
                                      "compiled program" if reason is None
                                      else f"Python ({reason})"))
        return lines

    def tick_loop_reason(self) -> str | None:
        """Why this scene cannot run the simulation's tick loop in one compiled
        call (see :meth:`run_ticks`); None: it can."""
        sc = self._scene
        if self.args is None:
            self.kernel_args()
        if self.python_reason() is not None:
            return "the evaluation is not compiled"
        if not self._compiled.runs_ticks:
            return f"the {sc.backend_name} backend's fused path has no tick loop"
        if sc.integrator.adaptive:
            return (f"the integrator {type(sc.integrator).__name__} is adaptive; each step is "
                    "a compiled call")
        if not isinstance(sc.integrator, ExplicitRungeKutta):
            return (f"the integrator {type(sc.integrator).__name__} is no Runge-Kutta tableau: "
                    "it steps in Python, one compiled evaluation per stage")
        if sc._constraints.active:
            return "joint locks or stops: each step ends in a projection in Python"
        if sc._forces is not None:
            return "generalized_forces_out_msg is computed in Python at each tick"
        if sc.com_state_out_msg._recorders or sc.mass_matrix_out_msg._recorders:
            return "a system output has a recorder of every write"
        if any(eq.active_in_msg.is_linked() for eq in sc._equalities.values()):
            return "an equality is switched by message"
        if sc.switching_models:
            names = ", ".join(m.name for m in sc.switching_models)
            return (f"switch times announced by {names}: each interval is split at them "
                    "(DynamicObject.propagate_to)")
        return None

    def compiled_program(self, split: bool = False) -> tuple | None:
        """The compiled scene and the dynamics-task program's arguments, when the
        dynamics task is one compiled program (the evaluation is then one
        compiled call on MuJoCo); with ``split`` also when it is not (an empty
        program then stands in, and the task runs between the scene's
        ``before_models`` and ``after_models``). Else None."""
        if self.args is None:
            self.kernel_args()
        if self._compiled is None or not compiled_updates.enabled:
            return None
        program = self._scene._dynamics_sequence.program_args()
        if program is None:
            if not split:
                return None
            program = NO_PROGRAM
        return self._compiled, program

    def bundle(self, tableau: tuple | None, work: tuple | None, split: bool = False
               ) -> tuple | None:
        """(compiled scene, its argument bundle) for these integrator arrays (None:
        the last ones, or placeholders), or None when no compiled evaluation
        applies (``split``: see :meth:`compiled_program`)."""
        if tableau is None:
            tableau, work = self._rk_arrays
        elif self._rk_arrays[0] is not tableau or self._rk_arrays[1] is not work:
            self._rk_arrays = (tableau, work)
            self.evaluation = None
        # The last answer holds while the plan's arguments, the wiring and the
        # dynamics task are unchanged (a tick asks twice: publish, then propagate).
        counts = (wiring_version(), self._scene._dynamics_sequence.changes,
                  bool(compiled_updates.enabled))
        last = self._last_bundle[split]
        if (last is not None and last[0] is self.args and last[1] is tableau
                and last[2] is work and last[3] == counts):
            return last[4]
        compiled = self.compiled_program(split)
        if compiled is None:
            return None
        scene, program = compiled
        sc, args = self._scene, self.args or self.kernel_args()
        mf = sc.manifold
        result = scene, scene.bundle(program, args.v, sc.ydot,
                                     (mf.eu_y, mf.eu_t, mf.rot_q, mf.rot_v), sc.y, tableau,
                                     work)
        self._last_bundle[split] = (args, tableau, work, counts, result)
        return result

    def evaluation_plan(self) -> tuple:
        """How :meth:`Scene.derivative` evaluates, and until when: ``(wiring
        version, dynamics-task changes, kind, first call, second call, bundle)``
        with kind PYTHON, ONE_CALL or AROUND_MODELS (two calls around the
        Python models)."""
        seq = self._scene._dynamics_sequence
        compiled = self.bundle(None, None, split=True)
        token = (wiring_version(), seq.changes)
        if compiled is None:
            self.evaluation = (*token, PYTHON, None, None, None)
        else:
            scene, bundle = compiled
            if seq.program_args() is not None:
                self.evaluation = (*token, ONE_CALL, scene.derivative, None, bundle)
            else:
                self.evaluation = (*token, AROUND_MODELS, scene.before_models,
                                   scene.after_models, bundle)
        return self.evaluation

    def publish(self, t: float) -> bool:
        """A tick's kinematics and CoM in one compiled call, where the backend
        offers it; False: not done (the scene publishes in Python)."""
        sc = self._scene
        compiled = None if sc.com_state_out_msg._recorders else self.bundle(None, None, True)
        if compiled is None or not compiled[0].publishes:
            return False
        scene, bundle = compiled
        scene.publish(bundle, t)
        return not self.take_mass_change()  # a changed mass input: publish in Python

    def run_ticks(self, until_ns: int, schedule: Callable[[], tuple | None]) -> bool:
        """See :meth:`Scene.run_ticks`."""
        sc = self._scene
        integ = sc.integrator
        sc._ensure_plan()
        if self.tick_loop_reason() is not None:
            return False
        if not integ.is_prepared_for(sc):
            integ.prepare(sc)  # as the first propagate would: the loop may start at tick 0
        arrays = integ.fixed_step_arrays(sc)
        if arrays is None:
            return False
        tableau, work = arrays
        compiled = self.bundle(tableau, work)
        if compiled is None or not compiled[0].runs_ticks:
            return False
        plan = schedule()
        if plan is None:
            return False
        periods, ticks, firsts, stops, tasks = plan
        while True:
            scene, bundle = compiled
            status, scene_ns, n_eval, n_steps = scene.run_ticks(
                bundle, sc._y_prop, integ.max_step or 0.0, sc._tick_outputs[3],
                sc.mass_matrix_out_msg.buffer, sc.time_ns, until_ns, periods, ticks, firsts,
                stops, tasks)
            integ.n_evaluations += n_eval
            integ.n_steps += n_steps
            sc.time_ns = scene_ns
            if status != MASS_CHANGED_AT_TICK:
                break
            # The tick's tasks changed a mass input: applied as the next
            # evaluation would apply it, then on in compiled code (on a new
            # bundle when a moved CoM reallocated the frames).
            self.take_mass_change()
            sc._mass_inputs.apply(scene_ns / NS_PER_S)
            compiled = self.bundle(tableau, work)
            if compiled is None:  # the change took the plan off the compiled path
                return False  # the simulation's Python loop goes on from here
        if status == MASS_CHANGED_IN_INTERVAL:  # the simulation's Python loop goes on
            self.take_mass_change()
            return False
        if status:  # a non-finite evaluation in the interval after scene_ns
            t1_ns = min(tick_ns(int(k), float(p)) for k, p in zip(ticks, periods))
            t0, t1 = scene_ns / NS_PER_S, t1_ns / NS_PER_S
            self.non_finite_stage(t0, (t1 - t0) / integ.substeps(t1 - t0), status, tableau)
        return True

    def propagate_rk(self, t0: float, h: float, n: int, y: np.ndarray, tableau: tuple,
                     work: tuple) -> int | None:
        """See :meth:`Scene.propagate_rk`."""
        if self._scene._constraints.active and n != 1:
            return None  # each step ends in a projection (accept_step), in Python
        compiled = self.bundle(tableau, work)
        if compiled is None or not compiled[0].propagates_rk:
            return None
        scene, bundle = compiled
        start = y.copy() if self._scene._mass_inputs.has_absolute else None
        done = scene.propagate_rk(bundle, y, t0, h, n)
        if done < 0:
            return n * len(tableau[1])
        if self.take_mass_change():  # the integrator steps in Python, which applies it
            y[:] = start
            return None
        self.non_finite_stage(t0, h, done, tableau)

    def non_finite_stage(self, t0: float, h: float, evaluation: int, tableau: tuple
                         ) -> NoReturn:
        """Evaluation ``evaluation`` (from 1) of Runge-Kutta steps of size ``h``
        from ``t0`` was non-finite, its state left in the scene's state: raise
        naming the culprit (NonFiniteError), or the overflow of the checksum itself."""
        sc = self._scene
        s, C = len(tableau[1]), tableau[2]
        step, stage = divmod(evaluation - 1, s)
        t = t0 + step * h + (C[stage] * h if stage else 0.0)
        sc._diagnose_non_finite(t, sc.y.copy())
        raise IntegrationError(f"{sc.name}: the state derivative at t = {t:.9g} s overflows "
                               f"float64 (components beyond ~1e307); state: "
                               f"{sc._state_summary(sc.y)}")
