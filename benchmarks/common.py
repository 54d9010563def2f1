"""Helpers shared by the benchmark workers: the scenario contract, memory, end states.

A scenario is ``mbsim/scenarios/NAME.py`` with ``build(backend, ...)`` returning a dict
with at least ``sim`` and ``scene``, and ``run(backend, x)`` whose metrics hold
``wall_s`` (the run alone), ``derivative_evaluations`` and ``simulated_s``;
``x`` is the run's one parameter (a duration, or a leg duration for a staged
scenario), its default the full scenario. The suite calls ``run`` itself, so
that staged scenarios run exactly as the example runs them, and sees the
scene that ``run`` builds by wrapping the module's ``build`` for that call.
"""

from __future__ import annotations

import inspect
import json
import resource
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "mbsim" / "vehicles"


def emit(tag: str, payload: Any) -> None:
    """One line on stdout for the orchestrator: ``TAG {json}`` (flushed at once,
    because the orchestrator timestamps the COLD line as it arrives)."""
    print(tag, json.dumps(payload), flush=True)


def peak_rss_mib() -> float:
    """High-water resident set of this process (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def heap_peak_mib(fn: Callable[[], Any]) -> float:
    """Peak of Python-allocated memory (numpy buffers included) while ``fn`` runs.

    Run it apart from the timed repetitions: tracemalloc slows Python code.
    Memory that C libraries allocate themselves (MuJoCo's mjData, Basilisk's
    C++ objects) is not seen; the RSS column covers those.
    """
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


class Unavailable(Exception):
    """A configuration that cannot run; its message goes into the report."""


def load_example(name: str) -> Any:
    """The example module, or Unavailable saying why the suite skips it."""
    from mbsim.cli import load_scenario

    try:
        module = load_scenario(name)
    except FileNotFoundError:
        raise Unavailable(f"mbsim/scenarios/{name}.py does not exist yet") from None
    except Exception as exc:  # an example under construction may not import yet
        raise Unavailable(
            f"mbsim/scenarios/{name}.py does not import: {type(exc).__name__}: {exc}") from None
    missing = [f for f in ("build", "run") if not callable(getattr(module, f, None))]
    if missing:
        raise Unavailable(
            f"mbsim/scenarios/{name}.py has no {' or '.join(f + '()' for f in missing)}")
    return module


def run_parameter(module: Any) -> tuple[str, float]:
    """Name and default of ``run``'s parameter after the backend (the full scenario)."""
    params = list(inspect.signature(module.run).parameters.values())
    if len(params) < 2 or params[1].default is inspect.Parameter.empty:
        raise Unavailable("run(backend, x) needs a second parameter with a default")
    return params[1].name, float(params[1].default)


def run_example(module: Any, backend: str, x: float,
                adjust: Callable[[dict], Any] | None = None) -> tuple[dict, dict]:
    """``module.run(backend, x)``; returns its metrics and the setup it built.

    ``adjust(setup)`` runs right after the build, before anything is run (the
    reference swaps the integrator there).
    """
    original, seen = module.build, {}

    def build(*args: Any, **kwargs: Any) -> dict:
        setup = original(*args, **kwargs)
        seen.update(setup)
        if adjust is not None:
            adjust(setup)
        return setup

    module.build = build  # run() looks build up in its module at call time
    try:
        metrics = module.run(backend, x)
    finally:
        module.build = original
    if "scene" not in seen:
        raise Unavailable("run() did not call build(); the suite cannot see its scene")
    missing = [k for k in ("wall_s", "derivative_evaluations") if k not in metrics]
    if missing:
        raise Unavailable(f"run() metrics lack {', '.join(missing)}")
    return metrics, seen


def build_setup(module: Any, backend: str) -> tuple[Any, Any, dict]:
    setup = module.build(backend)
    if not isinstance(setup, dict) or "sim" not in setup or "scene" not in setup:
        raise Unavailable("build() must return a dict with 'sim' and 'scene'")
    return setup["sim"], setup["scene"], setup


def end_state(scene: Any) -> dict[str, list[float]]:
    """``q`` and ``v`` (MuJoCo's qpos/qvel layout, which mbsim's state is)."""
    return {"q": scene.q.tolist(), "v": scene.v.tolist()}


def integrator_label(integ: Any, periods: list[float]) -> str:
    name = type(integ).__name__
    if getattr(integ, "adaptive", False):
        return f"{name} rtol {integ.rtol:g} atol {integ.atol:g}, task {min(periods):g} s"
    step = integ.max_step or min(periods)
    return f"{name} {step:g} s"


def task_periods(sim: Any) -> list[float]:
    return [t.period for t in sim.tasks]


def reference_integrator(scene: Any, sim: Any, loosen: int = 0) -> tuple[Any, str]:
    """A tight reference for the scenario's own integrator.

    Fixed-step scenarios: RK4 at a tenth of the step. (DOP853 at tight
    tolerances is not usable on orbit: MuJoCo applies body forces about points
    1e7 m from the origin, which leaves ~1e-7 rad/s^2 of round-off in the wheel
    accelerations, and the step controller chases it; a relative tolerance on
    a wheel angle that grows by 30 rad/s is loose as well.) Adaptive
    scenarios: DOP853 at 1e-4 times the scenario's tolerances (at most 1e-12),
    ``loosen`` times 10x looser where that fails (joint stops and lock switches
    are discontinuities no step can resolve to 1e-12).
    """
    from mbsim import DOP853, RK4

    integ = scene.integrator
    if getattr(integ, "adaptive", False):
        tol = max(1e-12, 1e-4 * max(float(np.max(integ.rtol)), float(np.max(integ.atol))))
        tol *= 10.0 ** loosen
        return DOP853(rtol=tol, atol=tol), f"DOP853 rtol = atol = {tol:g}"
    step = (integ.max_step or min(task_periods(sim))) / 10.0
    return RK4(max_step=step), f"RK4 {step:g} s (a tenth of the step)"


def joint_layout(scene: Any) -> list[dict]:
    """Joint types and addresses, for the end-state error (computed by the orchestrator)."""
    j = scene.vehicle.joints
    return [{"type": j.type[i], "q": int(j.qpos_adr[i]), "v": int(j.dof_adr[i])}
            for i in range(len(j.type))]


def now() -> float:
    return time.perf_counter()


def evaluation_cost_us(scene: Any, repeats: int = 5, steps: int = 400) -> dict[str, float]:
    """What one derivative evaluation costs at the scene's present state, without
    flight software or task ticks: ``evaluation_us``, one Runge-Kutta step of the
    scenario's integrator per evaluation (stage glue included; 1 ms steps, so
    that no event or step control enters), and ``models_us``, the part spent in
    the dynamics-task models (user and effect code, not the framework): one run
    of the dynamics task as the evaluation runs it: a compiled program timed in
    a compiled loop when the whole task is one (the evaluation runs it inside
    its own compiled call), else the task's Python run; on Pinocchio also
    ``solver_us``, the backend's own calls of an evaluation timed alone
    (:func:`_solver_calls`, named in ``solver_calls``). Medians of ``repeats``."""
    integ, y, t = scene.integrator, scene.y.copy(), scene.time
    out = y.copy()
    stages = len(integ.B)
    sequence = scene._dynamics_sequence
    program = sequence.program_args()
    solver = _solver_calls(scene)
    evals, model_us, solver_us = [], [], []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            integ.step(scene, t, y, 1e-3, out)
        evals.append(1e6 * (time.perf_counter() - start) / (steps * stages))
        start = time.perf_counter()
        if program is None:
            for _ in range(steps):
                sequence.run(t)
        else:
            _program_loop()(*program, steps, t)
        model_us.append(1e6 * (time.perf_counter() - start) / steps)
        if solver is not None:
            start = time.perf_counter()
            for _ in range(steps):
                solver[1]()
            solver_us.append(1e6 * (time.perf_counter() - start) / steps)
    result = {"evaluation_us": float(np.median(evals)), "models_us": float(np.median(model_us))}
    if solver is not None:
        result["solver_calls"], result["solver_us"] = solver[0], float(np.median(solver_us))
    return result


def _solver_calls(scene: Any) -> tuple[str, Callable[[], None]] | None:
    """The Pinocchio backend's calls of one fused evaluation at the scene's state
    (``pin.forwardKinematics`` where the scene has frames, then ``pin.aba`` with
    its fext; ``pin.computeMinverse`` only while joint-constraint rows are
    engaged, not timed here), as (their names, a function making them); None
    on MuJoCo, whose calls run inside the compiled evaluation."""
    be = scene.backend
    if be.name != "pinocchio":
        return None
    import pinocchio as pin

    model, data, q, v, tau, fext = be.model, be.data, be._q_pin, be._v_pin, be._tau_pin, be._fext
    if not be.nframes:
        return "pin.aba", lambda: pin.aba(model, data, q, v, tau, fext)

    def calls() -> None:
        pin.forwardKinematics(model, data, q, v)
        pin.aba(model, data, q, v, tau, fext)

    return "pin.forwardKinematics + pin.aba", calls


_LOOP: list[Callable] = []


def _program_loop() -> Callable:
    """A compiled loop running a compiled dynamics-task program ``steps`` times
    (built on first use: Basilisk's workers import this module too)."""
    if not _LOOP:
        from numba import njit

        from mbsim.compiled.interpreter import run_program

        @njit
        def loop(ops, i_start, ints, f_start, floats, arena, n, steps, t):  # noqa: ANN001
            for _ in range(steps):
                run_program(ops, i_start, ints, f_start, floats, arena, 0, n, t)

        from mbsim.compiled.planner import NO_PROGRAM

        loop(*NO_PROGRAM, 1, 0.0)  # compile outside the timing
        _LOOP.append(loop)
    return _LOOP[0]
