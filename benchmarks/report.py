"""docs/benchmarks.md from the orchestrator's results (a plain dict)."""

from __future__ import annotations

import math

import numpy as np

CONFIG_ORDER = ("mbsim-mujoco", "mbsim-pinocchio", "mbsim-mujoco-python-pid",
                "mbsim-pinocchio-python-pid", "basilisk", "basilisk-python-pid",
                "bare-mujoco", "bare-pinocchio", "reference")
LABELS = {"mbsim-mujoco": "mbsim, MuJoCo backend", "mbsim-pinocchio": "mbsim, Pinocchio backend",
          "mbsim-mujoco-python-pid": "mbsim, MuJoCo backend, PID in Python",
          "mbsim-pinocchio-python-pid": "mbsim, Pinocchio backend, PID in Python",
          "basilisk": "Basilisk (MJScene)",
          "basilisk-python-pid": "Basilisk (MJScene), PID in Python",
          "bare-mujoco": "bare loop: `mj_forward`",
          "bare-pinocchio": "bare loop: `pin.aba`", "reference": "reference (mbsim, MuJoCo)"}
# The target for the scenario with its joint PIDs in Python on both sides:
# mbsim's wall at most this fraction of Basilisk's with its Python PID model.
PYTHON_PID_TARGET = 0.2
OVERHEAD_TARGET_US = 10.0  # framework cost per evaluation above the backend call (the issue)


def _label(key: str, res: dict) -> str:
    """The row label; Basilisk's rows carry its version: "Basilisk (MJScene) 2.12.1, ..."."""
    label = LABELS[key]
    if key.startswith("basilisk") and "version" in res:
        head, _, tail = label.partition(",")
        label = f"{head} {res['version']}" + (f",{tail}" if tail else "")
    return label


def _f(x, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, int):
        return f"{x:,}"
    if x == 0:
        return "0"
    if abs(x) >= 1000 or abs(x) < 1e-3:
        return f"{x:.2e}"
    return f"{x:.{digits}g}"


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]


def state_errors(layout: list[dict], ref: dict, got: dict) -> dict[str, float]:
    """Hub (free joints) position, velocity, attitude and rate errors; joint errors.

    Attitude: the rotation angle between the two quaternions. Joint angles
    are compared as they are (no wrapping: a wheel that turned 2 pi more is
    2 pi off).
    """
    q, qr, v, vr = (np.asarray(x, dtype=float) for x in (got["q"], ref["q"], got["v"], ref["v"]))
    err = {"dr": 0.0, "dv": 0.0, "dtheta": 0.0, "domega": 0.0, "dq": 0.0, "dqd": 0.0}
    for j in layout:
        a, d = j["q"], j["v"]
        if j["type"] == "free":
            err["dr"] = max(err["dr"], float(np.linalg.norm(q[a:a + 3] - qr[a:a + 3])))
            err["dv"] = max(err["dv"], float(np.linalg.norm(v[d:d + 3] - vr[d:d + 3])))
            err["dtheta"] = max(err["dtheta"], _angle(q[a + 3:a + 7], qr[a + 3:a + 7]))
            err["domega"] = max(err["domega"],
                                float(np.linalg.norm(v[d + 3:d + 6] - vr[d + 3:d + 6])))
        elif j["type"] == "ball":
            err["dq"] = max(err["dq"], _angle(q[a:a + 4], qr[a:a + 4]))
            err["dqd"] = max(err["dqd"], float(np.linalg.norm(v[d:d + 3] - vr[d:d + 3])))
        else:
            err["dq"] = max(err["dq"], abs(float(q[a] - qr[a])))
            err["dqd"] = max(err["dqd"], abs(float(v[d] - vr[d])))
    return err


def _angle(p: np.ndarray, r: np.ndarray) -> float:
    p, r = p / np.linalg.norm(p), r / np.linalg.norm(r)
    vector_part = r[0] * p[1:] - p[0] * r[1:] - np.cross(r[1:], p[1:])
    return float(2.0 * math.atan2(np.linalg.norm(vector_part), abs(float(r @ p))))


def _status(res: dict) -> str | None:
    if "unavailable" in res:
        return f"not available: {res['unavailable']}"
    if "error" in res:
        return f"failed: {res['error']}"
    return None


def scenario_section(name: str, sc: dict, mode: dict) -> list[str]:
    info, cfg = sc["info"], sc["configs"]
    out = [f"### {name}", "",
           f"`run(backend, {info['param']}={_f(sc['x'])})`: {_f(sc['simulated_s'])} s simulated; "
           f"integrator {info['integrator']}; vehicle `{info['xml_rel']}` "
           f"({info['nbody']} bodies). "
           f"Wall: median [min–max] ×runs, each run on a fresh build ({mode['reps']} runs, or "
           f"{mode['min_reps']} once a configuration has spent {_f(mode['budget_s'])} s); "
           "the first run is the cold one that ends the whole-process time.", ""]
    head = ["configuration", "derivative evals", "wall, run alone (s)", "us / eval",
            "whole process (s)", "imports (s)", "peak RSS (MiB)", "Python heap, short run (MiB)"]
    rows = []
    for key in CONFIG_ORDER:
        res = cfg.get(key)
        if res is None:
            continue
        status = _status(res)
        label = _label(key, res)
        if key == "reference" and not status:
            label += f", {res['label']}"
        if status:
            rows.append([label, status] + [""] * (len(head) - 2))
            continue
        evals = res["derivative_evaluations"]
        walls = res.get("walls", [res["wall_s"]])
        spread = f" [{_f(min(walls))}–{_f(max(walls))}] ×{len(walls)}" if len(walls) > 1 else ""
        rows.append([label, _f(evals), _f(res["wall_s"]) + spread, _f(1e6 * res["wall_s"] / evals),
                     _f(res.get("whole_process_s")), _f(res.get("import_s")),
                     _f(res.get("peak_rss_mib")), _f(res.get("heap_mib"))])
    out += _table(head, rows)
    fsw = cfg.get("basilisk", {}).get("fsw_s")
    if fsw is not None:
        b = cfg["basilisk"]
        out += [f"Of the Basilisk run, the Python flight software (the example's mbsim models, "
                f"through `benchmarks/bsk_bridge.py`) took {_f(fsw)} s of {_f(b['walls'][-1])} s "
                "in the last timed run.", ""]
    py = cfg.get("basilisk-python-pid")
    if _ok(py) and _ok(cfg.get("basilisk")):
        b = cfg["basilisk"]
        e = state_errors(info["layout"], b["state_end"], py["state_end"])
        extra_us = 1e6 * (py["wall_s"] / py["derivative_evaluations"]
                          - b["wall_s"] / b["derivative_evaluations"])
        out += [f"PID in Python (`PythonJointPID` in `benchmarks/bsk_panels.py`, the compiled "
                f"controller's law): {_f(py['wall_s'] / b['wall_s'])}x the wall of Basilisk's "
                f"compiled PIDs, {_f(extra_us)} us more per evaluation; "
                f"{_f(py['derivative_evaluations'])} evaluations against "
                f"{_f(b['derivative_evaluations'])}, and an end state {_f(e['dq'])} rad (joints, "
                f"max) and {_f(e['dtheta'])} rad (hub attitude) from the compiled PIDs' one.", ""]
    out += _ratios(cfg) + _pinocchio_split(cfg) + _accuracy(sc)
    return out


def _pinocchio_split(cfg: dict) -> list[str]:
    """Where a Pinocchio evaluation's time goes: pin's own calls against the glue
    around them, beside the bare `pin.aba` RK4 loop."""
    m, bare = cfg.get("mbsim-pinocchio"), cfg.get("bare-pinocchio")
    if not _ok(m) or "solver_us" not in m:
        return []
    glue = m["evaluation_us"] - m["solver_us"] - m["models_us"]
    row = [_f(m["evaluation_us"]), f"{_f(m['solver_us'])} ({m['solver_calls']})",
           _f(m["models_us"]), f"{_f(glue)} ({100 * glue / m['evaluation_us']:.0f} %)",
           _f(1e6 * m["wall_s"] / m["derivative_evaluations"])]
    row += ([_f(bare["us_per_evaluation"]), _f(bare["call_us"])] if _ok(bare) else ["–", "–"])
    head = ["one evaluation alone (us)", "of it in pin's calls, timed alone (us)",
            "in dynamics-task models (us)", "glue: the rest (us, share)",
            "us / eval, whole run", "bare `pin.aba` RK4 loop, us / eval",
            "its `pin.aba` call alone (us)"]
    return (["Where a Pinocchio evaluation's time goes (same run): pin's calls of one "
             "evaluation at the short run's end state, timed alone, against the rest of the "
             "evaluation (the compiled kernels around them, their calls from Python, the stage "
             "loop); beside it the bare Python RK4 loop around `pin.aba` alone (Pinocchio's own "
             "MJCF parse, no frames, no forces, numpy stage arithmetic).", ""]
            + _table(head, [row]))


def _ok(res: dict | None) -> bool:
    return res is not None and _status(res) is None


def _ratios(cfg: dict) -> list[str]:
    rows = []
    bsk, bsk_py = cfg.get("basilisk"), cfg.get("basilisk-python-pid")
    with_py = bsk_py is not None  # the column exists for the scenarios that run it
    for backend in ("mujoco", "pinocchio"):
        m, bare = cfg.get(f"mbsim-{backend}"), cfg.get(f"bare-{backend}")
        if not _ok(m):
            continue
        per_eval = 1e6 * m["wall_s"] / m["derivative_evaluations"]
        r = [f"mbsim, {backend}"]
        r.append(_f(m["wall_s"] / bsk["wall_s"]) if _ok(bsk) else "–")
        r.append(_f(m["whole_process_s"] / bsk["whole_process_s"]) if _ok(bsk) else "–")
        if with_py:
            m_py = cfg.get(f"mbsim-{backend}-python-pid")
            if _ok(bsk_py) and _ok(m_py):
                ratio = m_py["wall_s"] / bsk_py["wall_s"]
                r.append(f"{_f(ratio)} ({'met' if ratio <= PYTHON_PID_TARGET else 'not met'})")
            else:
                r.append("–")
        if _ok(bare):
            r += [_f(per_eval / bare["us_per_evaluation"]),
                  _f(per_eval - bare["us_per_evaluation"]),
                  _f(bare["call_us"])]
        else:
            r += ["–", "–", "–"]
        if "evaluation_us" in m and _ok(bare):
            framework = m["evaluation_us"] - m["models_us"] - bare["call_us"]
            r += [_f(m["evaluation_us"]), _f(m["models_us"]),
                  f"{_f(framework)} ({'met' if framework <= OVERHEAD_TARGET_US else 'not met'})"]
        else:
            r += ["–", "–", "–"]
        rows.append(r)
    if not rows:
        return []
    head = ["", "wall / Basilisk wall", "whole process / Basilisk's"]
    if with_py:
        head.append(f"PID in Python: wall / Basilisk's (target ≤ {_f(PYTHON_PID_TARGET)})")
    head += ["us per eval / bare loop's", "us per eval above the bare loop",
             "backend call alone (us)", "one evaluation alone (us)",
             "of it in dynamics-task models (us)",
             f"framework per evaluation (us, target ≤ {_f(OVERHEAD_TARGET_US)})"]
    note = []
    if with_py:
        note = [f"Target (the issue): with the joint PIDs in Python on both sides (the rows "
                f"'PID in Python': `PythonJointPID` of `benchmarks/python_pid.py`, JointPID's "
                f"law as a user's Python model, in its scene's dynamics task; Basilisk's "
                f"`PythonJointPID` in "
                f"MJScene's dynamics task), mbsim's wall is at most {_f(PYTHON_PID_TARGET)} of "
                f"Basilisk's, i.e. mbsim at least {_f(1 / PYTHON_PID_TARGET)}x faster.", ""]
    note += ["One evaluation alone: a Runge-Kutta step of the scenario's integrator at the end of "
             "the short run, per evaluation (derivative and stage arithmetic, no flight software, "
             "no task ticks); the framework's part is that less the dynamics-task models' time "
             "(the dynamics task run as the evaluation runs it: a compiled program timed in "
             "compiled code, Python models from Python) and less the backend call alone (the "
             "issue's overhead target).", ""]
    return ["Ratios, all measured in this run:", ""] + _table(head, rows) + note


def _accuracy(sc: dict) -> list[str]:
    cfg, layout = sc["configs"], sc["info"]["layout"]
    ref = cfg.get("reference")
    if not _ok(ref):
        return []
    rows = []
    for key in ("mbsim-mujoco", "mbsim-pinocchio", "mbsim-mujoco-python-pid",
                "mbsim-pinocchio-python-pid", "basilisk", "basilisk-python-pid"):
        res = cfg.get(key)
        if not _ok(res):
            continue
        for when, x in (("mid", sc["x_short"]), ("end", sc["x"])):
            if f"state_{when}" not in ref:
                continue
            e = state_errors(layout, ref[f"state_{when}"], res[f"state_{when}"])
            rows.append([LABELS[key], _f(x)] + [_f(e[k]) for k in
                                                ("dr", "dv", "dtheta", "domega", "dq", "dqd")])
    param = sc["info"]["param"]
    note = ("" if "state_end" in ref else
            " The full run has no reference here: a tight integration of it takes minutes.")
    return [f"End-state error against the reference ({ref['label']}, MuJoCo backend), for the "
            f"full run and for a short one, `run(backend, {param}={_f(sc['x_short'])})`; hub = the "
            f"free joint, joints = all hinges (max over them).{note}", ""] + _table(
        ["configuration", param, "hub \\|Δr\\| (m)", "hub \\|Δv\\| (m/s)", "hub Δθ (rad)",
         "hub \\|Δω\\| (rad/s)", "joints \\|Δq\\| (rad)", "joints \\|Δq̇\\| (rad/s)"], rows)


def scaling_section(results: dict) -> list[str]:
    if not results.get("scaling"):  # not run (run.py --sections)
        return []
    rows = []
    for part in results.get("scaling", []):
        status = _status(part)
        if status:
            rows.append([part.get("backend", "?"), status] + [""] * 9)
            continue
        for r in part["rows"]:
            m, b = r["mbsim"]["us_per_evaluation"], r["bare"]["us_per_evaluation"]
            call, forced = r["bare"]["call_us"], r["bare"].get("call_forces_us", math.nan)
            rows.append([r["topology"], str(r["n"]), r["backend"], _f(m), _f(b), _f(call),
                         _f(forced), _f(m / b), _f(m - b), _f(m - b - (forced - call)),
                         _f(r["build_s"])])
    rows.sort(key=lambda r: (r[0], r[2], int(r[1]) if r[1].isdigit() else 0))
    return ["## Scaling with the number of bodies", "",
            "Generated vehicles (`benchmarks/scaling.py`): a chain and a binary tree of N bodies, "
            "free root, circular orbit at 7000 km, point-mass gravity on every body "
            "(`NBodyGravity`), RK4 at 0.1 s, no flight software. us per evaluation, all included "
            "(median of the timed chunks); the bare loop runs the same file without gravity. "
            "The backend applies mbsim's per-body forces at a cost of its own (MuJoCo: a "
            "Jacobian per body with `xfrc_applied`): the backend call with a force on every "
            "body measures it, and the last column takes it out of mbsim's excess.", ""
            ] + _table(["topology", "N", "backend", "mbsim us/eval", "bare loop us/eval",
                        "backend call (us)", "backend call, a force on every body (us)",
                        "mbsim / bare", "mbsim − bare (us)",
                        "mbsim − bare − the forces' own cost (us)", "scene build (s)"], rows)


def kernel_section(results: dict) -> list[str]:
    k = results.get("kernel")
    if not k:
        return []
    status = _status(k)
    if status:
        return ["## Framework floor", "", status, ""]
    rows = [[r["configuration"], _f(r["us_per_evaluation"]), _f(r["derivative_us"])]
            for r in k["rows"]]
    return ["## Framework floor (no scene)", "",
            "`mbsim.dynamic_object.DynamicObject` in a `Simulation`, RK4 at 0.1 s "
            "(`benchmarks/kernel.py`).",
            ""] + _table(["dynamics task", "us per eval, `sim.run` all included",
                          "`derivative()` alone (us)"], rows)


def profile_section(results: dict) -> list[str]:
    out = []
    for p in results.get("profiles", []):
        status = _status(p)
        if status:
            out += [f"### {p['scenario']} ({p.get('backend', '?')})", "", status, ""]
            continue
        out += [f"### {p['scenario']}, {p['backend']} backend, {_f(p['simulated_s'])} s simulated",
                "",
                f"{_f(p['profiled_us_per_evaluation'])} us per evaluation under the profiler.",
                ""]
        out += _table(["function (own time)", "us / eval", "calls / eval", "share"],
                      [[f"`{r['where']}`", _f(r["us_per_evaluation"]),
                        _f(r["calls_per_evaluation"]), f"{100 * r['share']:.0f} %"]
                       for r in p["rows"]])
    if not out:
        return []
    return ["## Where the time goes (cProfile)", "",
            "Own time per function, per derivative evaluation. The profiler inflates every "
            "Python call; rank by it, time by the tables above.", ""] + out


METHOD = """## Method

- One command: `python benchmarks/run.py` (full) or `python benchmarks/run.py --quick`.
  Every configuration runs in its own process (`benchmarks/worker.py`), one after the
  other, so that peak memory and import cost are its own and mbsim and Basilisk never
  share an interpreter. Ratios are taken within one run of the suite.
- **wall, run alone**: the example's own `run(backend, x)` times its simulation (its
  `wall_s`: `sim.run`, or the legs of a staged scenario); Basilisk's rows time
  `ExecuteSimulation()` on an initialized setup. Each run on a fresh build; median,
  [min–max] and the number of runs.
- **whole process**: from starting the process to the end of its first run: interpreter
  start, imports, build, initialization and one run, as a user waits for it.
- **us / eval**: wall / derivative evaluations, everything included (flight software,
  recorders, integrator arithmetic). Basilisk keeps no count: a Python model in its
  dynamics task counts them in a separate, untimed run.
- **peak RSS**: `ru_maxrss` of the configuration's process (all repetitions, imports
  included). **Python heap, short run**: tracemalloc peak during one extra, untimed short
  run (`x / 10`; full mode only, and only where that run takes under 1.5 s: tracemalloc
  slows Python code several-fold); it does not
  see memory that MuJoCo or Basilisk's C++ allocate themselves.
- **bare loop** (`benchmarks/bare.py`): the backend's forward dynamics (`mj_forward` on
  the file's model; `pin.aba` on Pinocchio's own MJCF parse), driven by a plain Python
  Runge-Kutta loop with the scenario's tableau, step and tolerances; no messages, no
  effects, no control. **backend call alone**: one state copy-in, the call, qacc out.
- **Basilisk**: `benchmarks/bsk_rw.py` writes the reaction-wheel scenario with Basilisk's
  C modules, `benchmarks/bsk_panels.py` the branching-panel one with its compiled
  `MJJointPIDController`; scenarios without a Basilisk control module run the example's
  own mbsim flight software in one Python `SysModel` on Basilisk's MJScene
  (`benchmarks/bsk_bridge.py`). **PID in Python**: the branching-panel port once more with
  the six compiled PIDs replaced by `PythonJointPID`, a Python `sysModel.SysModel` in
  MJScene's dynamics task (priority 25, as the C++ ones), reading its four joint-state
  inputs through their readers at every evaluation as Basilisk's own Python PID example
  does; the compiled controller's law and gains, with its integral, which stays 0 (the
  C++ controller registers the state but never sets its derivative, so K_i does nothing
  in either; mbsim's `JointPID` integrates it, as a continuous state). Its PIDs count
  their updates, which gives the evaluations of the timed run. Same vehicle file,
  integrator, tolerances, gains and initial state; no visualization, one recorder.
  Basilisk's MJScene uses its own bundled MuJoCo build.
- **mbsim, PID in Python**: the same mbsim scenario with its `JointPID`s replaced by
  `benchmarks/python_pid.py`'s `PythonJointPID` (the same law, written as a user's Python
  model), whose `update` runs at every evaluation between the scene's compiled calls; the
  other library models stay compiled. The plain mbsim rows run the library as shipped:
  library models (gravity, navigation, guidance, MRP feedback, wheel torques, profiles,
  dynamics-task PIDs, recorders) as compiled programs (`mbsim/compiled/planner.py`), and, where
  everything is compiled (one scene, a fixed-step integrator: the reaction wheels), the
  whole tick loop in one compiled call on MuJoCo; on Pinocchio, which only Python can
  call, the tick loop runs in Python around pin's calls, a few compiled calls a tick.
- **accuracy**: the end state (qpos/qvel) of the run, and of a short run
  `run(backend, x / 10)` (for a plain duration, the same trajectory at a tenth of the
  time), against the same runs of mbsim's MuJoCo backend with a tight integrator: RK4 at
  a tenth of the step for fixed-step scenarios, DOP853 at 1e-4 times the scenario's
  tolerances (at most 1e-12; 10x looser if a discontinuity defeats it, as the label
  says) for adaptive ones. A scenario that regulates to rest agrees to round-off at its
  end, so the short run shows the integration error there. Basilisk's error also holds
  its modelling differences (its own MuJoCo build and attitude integration, its
  modules), not only integration error.
- Scenarios come from `mbsim/scenarios/NAME.py` (`mbsim.cli.load_scenario`); one whose file,
  `build` or `run` is missing is skipped with the reason in the table above.
- If `OPENBLAS_CORETYPE`/`OPENBLAS_L2_SIZE` are set on your machine (older OpenBLAS
  builds need them), benchmark with them unset, in that command only:
  `env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python benchmarks/run.py`.
"""


def render(results: dict) -> str:
    env, mode = results["env"], results["mode"]
    out = ["# Benchmarks", "",
           f"Generated by `python benchmarks/run.py{' --quick' if mode['quick'] else ''}` on "
           f"{env['date']} in {_f(results['suite_s'])} s. "
           f"Machine: {env['cpu']}, {env['cores']} cores; "
           f"Python {env['python']}, numpy {env['numpy']}, mujoco {env['mujoco']}, "
           f"pin {env['pin']}, bsk {env['bsk']}; OPENBLAS_CORETYPE={env['openblas_coretype']}.", ""]
    skipped = [(n, s["skipped"]) for n, s in results["scenarios"].items() if "skipped" in s]
    if skipped:
        out += ["Skipped scenarios:", ""] + [f"- `{n}`: {why}" for n, why in skipped] + [""]
    out += ["## Paper scenarios", ""]
    for name, sc in results["scenarios"].items():
        if "skipped" not in sc:
            out += scenario_section(name, sc, mode)
    out += scaling_section(results) + kernel_section(results) + profile_section(results)
    if "campaign" in results:
        from campaign import section as campaign_section

        out += campaign_section(results["campaign"])
    return "\n".join(out + [METHOD])
