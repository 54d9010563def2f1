"""One benchmark configuration in its own process: ``python worker.py '<json spec>'``.

Why a process per configuration: the peak resident memory (``ru_maxrss``) and
the import cost belong to one configuration only, Basilisk and mbsim never
share an interpreter, and the orchestrator can time the whole process (start
to the end of the first run) from outside. Prints ``COLD {}`` right after the
first run and ``RESULT {json}`` at the end.
"""

from __future__ import annotations

import json
import statistics
import sys
import traceback

from common import (
    Unavailable,
    build_setup,
    emit,
    end_state,
    evaluation_cost_us,
    heap_peak_mib,
    integrator_label,
    joint_layout,
    load_example,
    now,
    peak_rss_mib,
    reference_integrator,
    run_example,
    run_parameter,
    task_periods,
)

# The heap is measured on the short run (x / 10) under tracemalloc, which slows Python
# code several-fold: only where that run is short (the suite has a time budget).
HEAP_MAX_SHORT_RUN_S = 1.5


def _more_runs(walls: list[float], spec: dict) -> bool:
    """Up to ``reps`` runs, but stop at ``min_reps`` once ``budget_s`` is spent: the
    suite has a time budget, and a scenario of 30 s per run would take it all."""
    if len(walls) >= spec["reps"]:
        return False
    return len(walls) < spec["min_reps"] or sum(walls) < spec["budget_s"]


def job_probe(spec: dict) -> dict:
    from mbsim.scenarios import SCENARIOS

    found = {}
    for name in SCENARIOS:
        try:
            module = load_example(name)
            param, full = run_parameter(module)
            sim, scene, _ = build_setup(module, "mujoco")
            periods = task_periods(sim)
            integ = scene.integrator
            found[name] = {
                "param": param, "full": full, "periods": periods,
                "integrator": integrator_label(integ, periods),
                "method": type(integ).__name__, "adaptive": bool(getattr(integ, "adaptive", False)),
                "rtol": float(getattr(integ, "rtol", 1e-6)),
                "atol": float(getattr(integ, "atol", 1e-9)),
                "max_step": integ.max_step, "xml": scene.vehicle.source,
                "layout": joint_layout(scene), "nbody": scene.vehicle.nbody - 1,
            }
        except Unavailable as exc:
            found[name] = {"unavailable": str(exc)}
    return {"scenarios": found}


def job_mbsim(spec: dict) -> dict:
    """``reps`` runs of the example (the first one cold: its end marks the whole
    process), one short run for the checkpoint, and the heap on a short scenario."""
    t0 = now()
    from mbsim.backends import get_backend_class

    module = load_example(spec["scenario"])
    if spec.get("python_pid"):
        # The PIDs as a user's Python model (python_pid.py) at every evaluation,
        # between the scene's compiled calls, as any user model runs.
        from python_pid import PythonJointPID

        module.JointPID = PythonJointPID
    get_backend_class(spec["backend"])  # backends are imported on demand: count it here
    out: dict = {"import_s": now() - t0, "walls": []}
    while _more_runs(out["walls"], spec):
        metrics, setup = run_example(module, spec["backend"], spec["x"])
        if not out["walls"]:
            emit("COLD", {})
            out["state_end"] = end_state(setup["scene"])
            out["derivative_evaluations"] = int(metrics["derivative_evaluations"])
            out["simulated_s"] = float(metrics.get("simulated_s", spec["x"]))
        out["walls"].append(float(metrics["wall_s"]))
    out["wall_s"] = statistics.median(out["walls"])
    short = run_example(module, spec["backend"], spec["x_short"])[1]["scene"]
    out["state_mid"] = end_state(short)
    out.update(evaluation_cost_us(short))
    if spec["heap"] and out["wall_s"] / 10 < HEAP_MAX_SHORT_RUN_S:
        out["heap_mib"] = heap_peak_mib(
            lambda: run_example(module, spec["backend"], spec["x_short"]))
    return out


def job_reference(spec: dict) -> dict:
    """The scenario with a tight integrator: the short run, and the full one if asked
    (a tight reference of a long scenario can take minutes)."""
    from mbsim.errors import IntegrationError

    module = load_example(spec["scenario"])
    runs = [("mid", spec["x_short"])] + ([("end", spec["x"])] if spec["full_reference"] else [])
    out: dict = {"wall_s": 0.0, "derivative_evaluations": 0}
    failed = ""
    for loosen in range(4):
        label: list[str] = []

        # loosen and label bound now: tighten runs inside this iteration only.
        def tighten(setup: dict, loosen: int = loosen, label: list[str] = label) -> None:
            integ, text = reference_integrator(setup["scene"], setup["sim"], loosen)
            setup["scene"].set_integrator(integ)
            label[:] = [text]

        try:
            for key, x in runs:
                start = now()
                metrics, setup = run_example(module, "mujoco", x, tighten)
                out[f"state_{key}"] = end_state(setup["scene"])
                out["wall_s"] += now() - start
                out["derivative_evaluations"] += int(metrics["derivative_evaluations"])
            out["label"] = label[0] + (f" (tighter failed: {failed})" if loosen else "")
            return out
        except IntegrationError as exc:
            failed = str(exc).split(":")[1].strip()[:80] if ":" in str(exc) else str(exc)[:80]
    raise Unavailable(f"no reference integrator succeeded ({failed})")


# Scenarios with a port written with Basilisk's own modules; the others go
# through the bridge (the example's flight software on Basilisk's MJScene).
BASILISK_PORTS = {"rw_attitude_control": "bsk_rw", "branching_panels": "bsk_panels"}


def job_basilisk(spec: dict) -> dict:
    import importlib

    t0 = now()
    import bsk_common
    name, x = spec["scenario"], spec["x"]
    port = importlib.import_module(BASILISK_PORTS.get(name, "bsk_bridge"))
    try:
        port.import_basilisk()
        import Basilisk
    except ImportError as exc:
        raise Unavailable(f"Basilisk is not importable ({exc}); install the [bench] extra "
                          "(bsk 2.12.1)") from None

    options = {"python_pid": True} if spec.get("python_pid") else {}  # bsk_panels only

    def build(x: float, counter: object = None) -> dict:
        return port.build(name, x, counter, **options)

    out: dict = {"import_s": now() - t0, "walls": []}
    while _more_runs(out["walls"], spec):
        setup = build(x)
        out["walls"].append(port.run(setup, x))
        if len(out["walls"]) == 1:
            emit("COLD", {})
            out["state_end"] = bsk_common.end_state(setup)
            out["integrator"] = setup["integrator"]
            if "evaluations" in setup:  # a Python model of the dynamics task counted them
                out["derivative_evaluations"] = int(setup["evaluations"]())
        if "fsw" in setup:  # the bridge's Python flight software: its share of the run
            out["fsw_s"] = setup["fsw"].seconds
    out["wall_s"] = statistics.median(out["walls"])
    out["simulated_s"] = setup.get("simulated_s", x)
    short = build(spec["x_short"])
    port.run(short, spec["x_short"])
    out["state_mid"] = bsk_common.end_state(short)
    if "derivative_evaluations" not in out:
        counter = bsk_common.make_counter()  # untimed: a Python counter in the dynamics task
        port.run(build(x, counter), x)
        out["derivative_evaluations"] = counter.count
    out["version"] = getattr(Basilisk, "__version__", "?")
    if spec["heap"] and out["wall_s"] / 10 < HEAP_MAX_SHORT_RUN_S:
        short = spec["x_short"]
        out["heap_mib"] = heap_peak_mib(lambda: port.run(build(short), short))
    return out


def job_bare(spec: dict) -> dict:
    from bare import run_bare

    walls, result = [], None
    while not walls or _more_runs(walls, spec):
        result = run_bare(spec["backend"], spec["xml"], spec["method"], spec["interval"],
                          spec["duration"], spec["rtol"], spec["atol"])
        walls.append(result["wall_s"])
    result["walls"] = walls
    result["wall_s"] = statistics.median(walls)
    result["us_per_evaluation"] = 1e6 * result["wall_s"] / result["derivative_evaluations"]
    return result


def job_scaling(spec: dict) -> dict:
    import scaling

    rows = []
    for topology in spec["topologies"]:
        for n in spec["sizes"]:
            xml = scaling.vehicle_xml(n, topology)
            start = now()
            scaling.build_mbsim(xml, n, spec["backend"])
            build_s = now() - start
            row = {"topology": topology, "n": n, "backend": spec["backend"], "build_s": build_s}
            row["mbsim"] = scaling.time_mbsim(xml, n, spec["backend"], spec["reps"],
                                              spec["chunk_s"])
            row["bare"] = scaling.time_bare(xml, spec["backend"], spec["reps"], spec["chunk_s"])
            rows.append(row)
    return {"rows": rows}


def job_kernel(spec: dict) -> dict:
    import kernel

    return {"rows": kernel.measure(spec["reps"], spec["steps"])}


def job_profile(spec: dict) -> dict:
    import profiling

    return profiling.profile_scenario(load_example(spec["scenario"]), spec["backend"], spec["x"])


JOBS = {"probe": job_probe, "mbsim": job_mbsim, "reference": job_reference,
        "basilisk": job_basilisk, "bare": job_bare, "scaling": job_scaling,
        "kernel": job_kernel, "profile": job_profile}


def main() -> int:
    spec = json.loads(sys.argv[1])
    try:
        result = JOBS[spec["job"]](spec)
    except Unavailable as exc:
        result = {"unavailable": str(exc)}
    except Exception as exc:  # reported in the table, with the traceback on stderr
        traceback.print_exc()
        result = {"error": f"{type(exc).__name__}: {exc}"}
    result["peak_rss_mib"] = peak_rss_mib()
    emit("RESULT", result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
