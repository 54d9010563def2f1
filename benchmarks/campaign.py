"""Campaign benchmarks: overhead of the pool, the peer's Monte Carlo Controller, memory in N.

    python benchmarks/campaign.py            # 40 runs of 600 s, memory at N = 100 and 1000
    python benchmarks/campaign.py --quick    # 12 runs of 60 s, memory at N = 50 and 200

The issue's 40-run dispersed reaction-wheel campaign: initial MRP of norm up to 0.3
(UniformAttitude of 4 atan(0.3)), rates +-0.03 rad/s per axis, the flight software's
bus inertia +-10 % per diagonal term, 600 s each, the guidance error retained every
10 s. Measured side by side:

- mbsim's runs one after the other in one process (the sum of the single runs' walls),
  and the same campaign on a 2-process pool: cold (a new pool, whose workers fork and
  warm up) and warm (the pool kept from the cold campaign), the serial and warm ones
  three times, interleaved, the best of each reported;
- Basilisk 2.12.1's ``MonteCarlo.Controller`` on 2 processes with the same cases (the
  same drawn values, handed to each of its runs by a dispersion that looks up the case
  of the run from the seed the Controller sets, ``np.random.seed(10 k)``), with and
  without a retention policy (one message every 10 s), each in its own process; the
  per-case final |sigma_BR| of the two are compared;
- the campaign process's peak memory (ru_maxrss) for short runs at two N, each in a
  fresh process.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SEED = 1
WORKERS = 2


def mbsim_campaign(runs: int, duration: float) -> Any:
    from mbsim.campaign import Campaign, Inertia, Retain, Uniform, UniformAttitude
    from mbsim.scenarios import rw_attitude_control as rw

    return Campaign(
        rw.build, duration=duration, runs=runs, seed=SEED, parameters={"backend": "mujoco"},
        dispersions={"sigma_BN": UniformAttitude(4 * np.arctan(0.3)),
                     "omega_BN_B": Uniform(-0.03, 0.03, shape=(3,)),
                     "I_sc_B": Inertia((900.0, 800.0, 600.0), Uniform(0.9, 1.1, shape=(3,)))},
        retain=[Retain("recorders.guidance.msg", ("sigma_BR", "omega_BR_B"), period=10.0)],
        metrics=rw.CAMPAIGN.metrics, name="rw_40")


def measure_mbsim(runs: int, duration: float, reps: int) -> dict:
    """The campaign one run after the other, then on a cold and a warm pool; the serial
    and warm measurements ``reps`` times, interleaved (the best of each is reported:
    the machine is shared, and its load varies within seconds)."""
    from mbsim.campaign import SerialExecutor, local_pool, run_campaign
    from mbsim.campaign.figures import write_figures

    campaign = mbsim_campaign(runs, duration)
    out: dict[str, Any] = {"serial_sums": [], "warm_walls": [], "in_pool_sums": [],
                           "parent_cpu": [], "load": []}
    with tempfile.TemporaryDirectory() as tmp:
        run_campaign(mbsim_campaign(2, 1.0), f"{tmp}/warm", executor=SerialExecutor(),
                     figures=False)  # this process's kernels loaded, as for one run alone
        start = time.perf_counter()
        pool = local_pool(WORKERS, campaign)
        run_campaign(campaign, f"{tmp}/cold", executor=pool, figures=False)
        out["cold_wall_s"] = time.perf_counter() - start
        for k in range(reps):
            serial = run_campaign(campaign, f"{tmp}/serial{k}", executor=SerialExecutor(),
                                  figures=False).summary_columns()
            out["serial_sums"].append(float(serial["wall_s"].sum()))
            before, start = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
            warm = run_campaign(campaign, f"{tmp}/pool{k}", executor=pool, figures=False)
            out["warm_walls"].append(time.perf_counter() - start)
            after = resource.getrusage(resource.RUSAGE_SELF)
            out["parent_cpu"].append(after.ru_utime - before.ru_utime
                                     + after.ru_stime - before.ru_stime)
            pooled = warm.summary_columns()
            out["in_pool_sums"].append(float(pooled["wall_s"].sum()))
            out["load"].append(os.getloadavg()[0])
            out["final_sigma"] = serial["final_sigma_BR_norm"].tolist()
            out["pool_equals_serial"] = pooled["final_sigma_BR_norm"].tolist() == \
                out["final_sigma"]
        best = int(np.argmin(out["warm_walls"]))
        out.update(sum_of_runs_s=min(out["serial_sums"]), warm_wall_s=out["warm_walls"][best],
                   sum_of_runs_in_pool_s=out["in_pool_sums"][best],
                   warm_parent_cpu_s=out["parent_cpu"][best], load_average=out["load"][best])
        start = time.perf_counter()
        write_figures(warm, campaign)
        out["figures_s"] = time.perf_counter() - start
    out["cases"] = [{k: np.asarray(v).tolist() for k, v in campaign.draw(i).items()}
                    for i in range(runs)]
    return out


# -- the peer --------------------------------------------------------------------------

class _CaseDispersion:
    """A Basilisk dispersion handing run k the case mbsim drew for run k. The Controller
    seeds numpy with 10 k before it draws a run's dispersions; the first number drawn
    after that seed names k."""

    def __init__(self, cases: list[dict]) -> None:
        self.cases = cases
        self.keys = {}
        for k in range(len(cases)):
            np.random.seed(10 * k)
            self.keys[np.random.random()] = k

    def getName(self) -> str:  # noqa: N802  (Basilisk's dispersion interface)
        return "mc_case"

    def generateString(self, sim: Any) -> str:  # noqa: N802
        return repr(self.cases[self.keys[np.random.random()]])

    def generateMagString(self) -> str:  # noqa: N802
        return ""


def _bsk_create() -> Any:
    import bsk_rw

    setup = bsk_rw.build("rw", 600.0)
    sim = setup["sim"]
    sim.mc_setup = setup
    sim.msgRecList = {"att_guid": setup["keep"][13]}
    return sim


def _bsk_execute(sim: Any, duration: float) -> None:
    from Basilisk.architecture import messaging
    from Basilisk.utilities import macros

    case, setup = sim.mc_case, sim.mc_setup
    bus = setup["scene"].getBody("bus")
    bus.setAttitude(case["sigma_BN"])
    bus.setAttitudeRate(case["omega_BN_B"])
    setup["keep"][12].write(messaging.VehicleConfigMsgPayload(
        ISCPntB_B=np.ravel(case["I_sc_B"]).tolist()))
    sim.ConfigureStopTime(macros.sec2nano(duration))
    sim.ExecuteSimulation()


def basilisk_job(cases: list[dict], duration: float, retain: bool) -> dict:
    import functools

    from Basilisk.utilities.MonteCarlo.Controller import Controller
    from Basilisk.utilities.MonteCarlo.RetentionPolicy import RetentionPolicy

    with tempfile.TemporaryDirectory() as tmp:
        mc = Controller()
        mc.setSimulationFunction(_bsk_create)
        mc.setExecutionFunction(functools.partial(_bsk_execute, duration=duration))
        mc.setExecutionCount(len(cases))
        mc.setArchiveDir(tmp + "/mc")
        mc.setShouldDisperseSeeds(False)
        mc.setThreadCount(WORKERS)
        mc.setVerbose(False)
        mc.addDispersion(_CaseDispersion(cases))
        if retain:
            policy = RetentionPolicy(rate=10_000_000_000)
            policy.addMessageLog("att_guid", ["sigma_BR"])
            mc.addRetentionPolicy(policy)
        start = time.perf_counter()
        failed = mc.executeSimulations()
        wall = time.perf_counter() - start
        final = []
        if retain:
            for k in range(len(cases)):
                sigma = mc.getRetainedData(k)["messages"]["att_guid.sigma_BR"]
                final.append(float(np.linalg.norm(sigma[-1, 1:])))
    return {"wall_s": wall, "failed": list(failed), "final_sigma": final}


def memory_job(runs: int) -> dict:
    from mbsim.campaign import run_campaign

    campaign = mbsim_campaign(runs, 1.0)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        run_campaign(campaign, tmp + "/m", workers=WORKERS, figures=False)
        wall = time.perf_counter() - start
    return {"runs": runs, "wall_s": wall,
            "peak_rss_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def _spawn(args: list[str], stdin: str = "") -> dict:
    proc = subprocess.run([sys.executable, str(HERE / "campaign.py"), *args], input=stdin,
                          capture_output=True, text=True, cwd=tempfile.gettempdir(),
                          env={**os.environ, "PYTHONPATH": f"{REPO}{os.pathsep}{HERE}"})
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    tail = " / ".join(proc.stderr.strip().splitlines()[-3:])
    return {"error": f"exit {proc.returncode}: {tail}"}


def measure(quick: bool) -> dict:
    runs, duration, reps = (12, 60.0, 2) if quick else (40, 600.0, 3)
    sizes = (50, 200) if quick else (100, 1000)
    results: dict[str, Any] = {"runs": runs, "duration_s": duration, "workers": WORKERS}
    results["mbsim"] = _spawn(["--job", "mbsim", str(runs), str(duration), str(reps)])
    cases = json.dumps(results["mbsim"].get("cases", []))
    for retain in (False, True):
        key = "basilisk_retained" if retain else "basilisk"
        results[key] = _spawn(["--job", key, "0", str(duration), "1"], cases) if cases != "[]" \
            else {"error": "no cases (the mbsim job failed)"}
    results["memory"] = [_spawn(["--job", "memory", str(n), "1.0", "1"]) for n in sizes]
    return results


def section(r: dict) -> list[str]:
    """The report's section (markdown lines)."""
    m, b, br = r["mbsim"], r["basilisk"], r["basilisk_retained"]
    lines = ["## Campaigns", "",
             f"`python benchmarks/campaign.py`: {r['runs']} dispersed reaction-wheel runs of "
             f"{r['duration_s']:.0f} s on {r['workers']} workers (the cases of issue 15: "
             "attitude, rates, assumed bus inertia; guidance error retained every 10 s).", ""]
    if "error" in m:
        return lines + [f"mbsim failed: {m['error']}", ""]
    total = m["sum_of_runs_s"]
    lines += ["| | wall (s) | / sum of single runs | Basilisk Controller / this |",
              "|---|---|---|---|",
              f"| mbsim, runs one after the other (sum of single runs) | {total:.2f} | 1 | |"]
    for label, key in (("mbsim, 2-process pool, warm", "warm_wall_s"),
                       ("mbsim, 2-process pool, cold (new pool)", "cold_wall_s")):
        peer = (f"{b['wall_s'] / m[key]:.1f} (no retention), "
                f"{br['wall_s'] / m[key]:.1f} (retention)" if "error" not in b
                and "error" not in br else "peer failed")
        lines.append(f"| {label} | {m[key]:.2f} | {m[key] / total:.2f} | {peer} |")
    for label, res in (("Basilisk 2.12.1 Controller, no retention", b),
                       ("Basilisk 2.12.1 Controller, one message retained", br)):
        lines.append(f"| {label} | " + (f"{res['wall_s']:.2f} | {res['wall_s'] / total:.2f} | |"
                                       if "error" not in res else f"failed: {res['error']} | |"))
    lines += ["", f"Best of {len(m['warm_walls'])} interleaved repetitions: warm pool "
                  f"{', '.join(f'{w:.2f}' for w in m['warm_walls'])} s, sums of single runs "
                  f"{', '.join(f'{w:.2f}' for w in m['serial_sums'])} s. "
                  f"In the best warm pool the runs' own walls add up to "
                  f"{m['sum_of_runs_in_pool_s']:.2f} s ({m['sum_of_runs_in_pool_s'] / total:.2f} "
                  "x the same runs one after the other: the cores are shared with whatever else "
                  f"runs, load average {m['load_average']:.1f} at the time), so the campaign "
                  f"wall is {m['warm_wall_s'] * r['workers'] / m['sum_of_runs_in_pool_s']:.2f} x "
                  "the runs' walls divided among the workers; the campaign process itself used "
                  f"{m['warm_parent_cpu_s']:.2f} s of CPU (submitting, receiving, writing the "
                  "folder)."]
    if br.get("final_sigma"):
        diff = np.max(np.abs(np.array(br["final_sigma"]) - np.array(m["final_sigma"])))
        lines += ["", f"Per-case final \\|sigma_BR\\| of mbsim and Basilisk agree to {diff:.1e} "
                      f"(largest difference over the {r['runs']} cases); the pool's results "
                      f"equal the serial ones bit for bit: {m['pool_equals_serial']}. "
                      f"Summary figures: {m['figures_s']:.2f} s."]
    lines += ["", "| runs (1 s each) | campaign wall (s) | campaign process peak RSS (MiB) |",
              "|---|---|---|"]
    for mem in r["memory"]:
        lines.append(f"| {mem.get('runs', '?')} | " + (
            f"{mem['wall_s']:.2f} | {mem['peak_rss_MiB']:.0f} |" if "error" not in mem
            else f"failed: {mem['error']} | |"))
    return lines + [""]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", type=Path, help="also write the raw results here")
    parser.add_argument("--job", nargs=4, metavar=("KIND", "N", "DURATION", "REPS"),
                        help=argparse.SUPPRESS)  # one measurement, in its own process
    args = parser.parse_args(argv)
    if args.job:
        kind, n, duration, reps = args.job[0], int(args.job[1]), float(args.job[2]), \
            int(args.job[3])
        if kind == "mbsim":
            result = measure_mbsim(n, duration, reps)
        elif kind == "memory":
            result = memory_job(n)
        else:
            result = basilisk_job(json.loads(sys.stdin.read()), duration,
                                  retain=kind == "basilisk_retained")
        print("RESULT " + json.dumps(result), flush=True)
        return 0
    results = measure(args.quick)
    print("\n".join(section(results)))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
