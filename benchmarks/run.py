"""Run the benchmark suite and write docs/benchmarks.md.

    python benchmarks/run.py            # full: ~10 min on 2 cores
    python benchmarks/run.py --quick    # scenarios at a tenth, 3 runs each: under 2 min
    python benchmarks/run.py --quick --sections scenarios --scenarios branching_panels \
        --out /tmp/benchmarks.md        # a part only (not for docs/benchmarks.md)

For each paper scenario in mbsim/scenarios/ (skipped, with the reason, while its file
or its build/run is missing): mbsim on both backends, Basilisk 2.12.1 running
the same scenario (branching_panels a second time with its joint PIDs as a
Python model), the bare backend loops, and a tight reference for the
accuracy columns; then scaling with the number of bodies, the framework's own
floor and a profile of each scenario. Each configuration runs in its own
process (worker.py), one at a time.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent

# quick_factor scales each example's run parameter (its duration, or leg duration).
# A tight reference of a scenario whose run takes longer than reference_max_run_s
# is computed for the short (x / 10) run only: it would take minutes.
# reps runs per configuration, fewer (min_reps) once a configuration has run budget_s.
FULL = {"quick": False, "quick_factor": 1.0, "reps": 5, "min_reps": 3, "budget_s": 60.0,
        "heap": True, "scaling_reps": 5, "profile_backends": ("mujoco", "pinocchio"),
        "scaling_chunk_s": 0.25, "kernel_steps": 5000, "reference_max_run_s": 15.0,
        "timeout_s": 900}
QUICK = {"quick": True, "quick_factor": 0.1, "reps": 3, "min_reps": 2, "budget_s": 6.0,
         "heap": False, "scaling_reps": 3, "profile_backends": ("mujoco",),
         "scaling_chunk_s": 0.06, "kernel_steps": 1500, "reference_max_run_s": 2.0,
         "timeout_s": 300}
SIZES = [4, 16, 64, 256]
# Scenarios that also run with their joint PIDs as a Python model in the dynamics task,
# on both sides (bsk_panels.py, python_pid=True; python_pid.py for mbsim): the rows
# "..., PID in Python".
PYTHON_PID_SCENARIOS = ("branching_panels",)


def spawn(spec: dict, timeout: float) -> dict:
    """Run one worker; returns its RESULT, plus ``whole_process_s`` if it reported COLD."""
    start = time.perf_counter()
    with tempfile.TemporaryFile(mode="w+") as err:  # a file, not a pipe: MuJoCo may warn a lot
        proc = subprocess.Popen([sys.executable, str(HERE / "worker.py"), json.dumps(spec)],
                                cwd=tempfile.gettempdir(),  # MuJoCo drops MUJOCO_LOG.TXT in cwd
                                stdout=subprocess.PIPE, stderr=err, text=True)
        result, cold = None, None
        try:
            for line in proc.stdout:  # the worker flushes each line as it happens
                if line.startswith("COLD"):
                    cold = time.perf_counter() - start
                elif line.startswith("RESULT "):
                    result = json.loads(line[7:])
                if time.perf_counter() - start > timeout:
                    raise TimeoutError
            proc.wait(timeout=max(1.0, timeout - (time.perf_counter() - start)))
        except (TimeoutError, subprocess.TimeoutExpired):
            proc.kill()  # this worker only, by its own handle
            proc.wait()
            result = {"error": f"timed out after {timeout:.0f} s"}
        if result is None:
            err.seek(0)
            tail = err.read().strip().splitlines()[-3:]
            result = {"error": f"worker exited with {proc.returncode}: {' / '.join(tail)}"}
    if cold is not None:
        result["whole_process_s"] = cold
    return result


def environment() -> dict:
    def version(module: str) -> str:
        try:
            from importlib.metadata import version as v

            return v(module)
        except Exception:
            return "not installed"

    cpu = platform.processor() or "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"date": datetime.date.today().isoformat(), "cpu": cpu, "cores": os.cpu_count(),
            "python": platform.python_version(), "numpy": version("numpy"),
            "mujoco": version("mujoco"), "pin": version("pin"), "bsk": version("bsk"),
            "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE", "unset")}


def log(msg: str) -> None:
    print(msg, flush=True)


def _relative_to_repo(path: str) -> str:
    try:
        return str(Path(path).resolve().relative_to(REPO))
    except ValueError:
        return path


def scenario(name: str, info: dict, mode: dict) -> dict:
    """All configurations of one scenario, one process each, in a fixed order."""
    x = info["full"] * (mode["quick_factor"] if mode["quick"] else 1.0)
    x_short = x / 10.0  # the accuracy checkpoint: run(backend, x / 10)
    base = {"scenario": name, "x": x, "x_short": x_short, "reps": mode["reps"],
            "heap": mode["heap"], "min_reps": mode["min_reps"], "budget_s": mode["budget_s"]}
    configs: dict = {}

    def do(key: str, spec: dict) -> None:
        start = time.perf_counter()
        res = configs[key] = spawn(spec, mode["timeout_s"])
        note = res.get("unavailable") or res.get("error") or (
            f"{res.get('wall_s', 0):.3f} s, {res.get('derivative_evaluations', '?')} evals")
        log(f"  {name:20s} {key:19s} {note}  [{time.perf_counter() - start:.1f} s]")

    do("mbsim-mujoco", {**base, "job": "mbsim", "backend": "mujoco"})
    do("mbsim-pinocchio", {**base, "job": "mbsim", "backend": "pinocchio"})
    do("basilisk", {**base, "job": "basilisk"})
    if name in PYTHON_PID_SCENARIOS:
        do("basilisk-python-pid", {**base, "job": "basilisk", "python_pid": True})
        for backend in ("mujoco", "pinocchio"):
            do(f"mbsim-{backend}-python-pid", {**base, "job": "mbsim", "backend": backend,
                                               "python_pid": True, "heap": False})
    first = configs["mbsim-mujoco"]
    simulated = first.get("simulated_s", x)
    if info["method"] in ("RK4", "RKF45") and info["max_step"] is None:
        for backend in ("mujoco", "pinocchio"):
            do(f"bare-{backend}", {"job": "bare", "backend": backend, "xml": info["xml"],
                                   "method": info["method"], "interval": min(info["periods"]),
                                   "duration": simulated, "rtol": info["rtol"],
                                   "atol": info["atol"], "reps": mode["reps"],
                                   "min_reps": mode["min_reps"], "budget_s": mode["budget_s"]})
    long_run = first.get("wall_s", 0.0) > mode["reference_max_run_s"]
    do("reference", {**base, "job": "reference", "full_reference": not long_run})
    xml_rel = " + ".join(_relative_to_repo(part) for part in info["xml"].split(" + "))
    return {"info": {**info, "xml_rel": xml_rel}, "x": x, "x_short": x_short,
            "simulated_s": simulated, "configs": configs}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="short scenarios, fewer runs")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    parser.add_argument("--json", type=Path, help="also write the raw results here")
    parser.add_argument("--sections", default="scenarios,scaling,kernel,profile,campaign",
                        help="comma-separated subset of scenarios,scaling,kernel,profile,"
                             "campaign")
    parser.add_argument("--scenarios", help="comma-separated scenario names (default: all); "
                        "the others are left out of the report")
    args = parser.parse_args(argv)
    mode = QUICK if args.quick else FULL
    sections = set(args.sections.split(","))
    start = time.perf_counter()
    results: dict = {"env": environment(), "mode": mode, "scenarios": {}, "scaling": [],
                     "profiles": []}

    probe = spawn({"job": "probe"}, mode["timeout_s"])
    if "scenarios" not in probe:
        log(f"probe failed: {probe}")
        return 1
    if args.scenarios:
        wanted = args.scenarios.split(",")
        unknown = sorted(set(wanted) - set(probe["scenarios"]))
        if unknown:
            log(f"unknown scenarios {unknown}; known: {sorted(probe['scenarios'])}")
            return 1
        probe["scenarios"] = {n: i for n, i in probe["scenarios"].items() if n in wanted}
    available = {n: i for n, i in probe["scenarios"].items() if "unavailable" not in i}
    for name, info in probe["scenarios"].items():
        if "unavailable" in info:
            results["scenarios"][name] = {"skipped": info["unavailable"]}
            log(f"  {name:22s} skipped: {info['unavailable']}")
        elif "scenarios" in sections:
            results["scenarios"][name] = scenario(name, info, mode)
    if "scaling" in sections:
        for backend in ("mujoco", "pinocchio"):
            part = spawn({"job": "scaling", "backend": backend, "topologies": ["chain", "tree"],
                          "sizes": SIZES, "reps": mode["scaling_reps"],
                          "chunk_s": mode["scaling_chunk_s"]}, mode["timeout_s"])
            part.setdefault("backend", backend)
            results["scaling"].append(part)
            log(f"  scaling {backend}: {part.get('error') or 'done'}")
    if "kernel" in sections:
        results["kernel"] = spawn({"job": "kernel", "reps": mode["reps"],
                                   "steps": mode["kernel_steps"]}, mode["timeout_s"])
        log(f"  kernel: {results['kernel'].get('error') or 'done'}")
    if "profile" in sections:
        for name, info in available.items():
            for backend in mode["profile_backends"]:
                # profiled at a tenth of the scenario (the quick run): enough to rank
                p = spawn({"job": "profile", "scenario": name, "backend": backend,
                           "x": info["full"] * 0.1}, mode["timeout_s"])
                p.update(scenario=name, backend=backend)
                results["profiles"].append(p)
        log("  profiles: done")
    if "campaign" in sections:
        from campaign import measure as measure_campaign

        results["campaign"] = measure_campaign(mode["quick"])
        log("  campaign: done")
    results["suite_s"] = time.perf_counter() - start

    from report import render

    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(render(results))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    log(f"wrote {args.out} in {results['suite_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
