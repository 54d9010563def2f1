"""What one linearization costs: ``scene.linearize`` (fd and analytic, both
backends) beside the bare library calls, in one run.

    python benchmarks/linearization.py [--repeats 5] [--calls 50]

Per paper vehicle: a scene of the file with a motor on every hinge (the file's
own motors as well: the arm's thrusters are site motors, frame loads, which the
analytic method differences), no dynamics task, at a random state (seeded),
inputs zero; the arm with its hinge motors only (the analytic method's compiled
path: joint motors, no dynamics task); and the reaction-wheel scenario's scene
(gravity on four bodies in the dynamics task, the three wheel motors). An fd
call at the scene's own state takes 2 (n + m) + 1 scene evaluations (n
tangent states, m inputs, and f0, evaluated last: it restores the scene's
messages): its cost per evaluation is shown beside one bare ``scene.derivative``. Each
method runs as a prepared :class:`mbsim.linearization.Linearizer` (inputs resolved once). Columns:
microseconds per call (median of ``repeats`` batches of ``calls``), scene
evaluations per fd call, and the ratios (of medians) to the bare calls:
``pinocchio.computeABADerivatives`` on mbsim's
Pinocchio model of the same vehicle at the same state, and
``mujoco.mjd_transitionFD`` (centred, eps 1e-6) on the MuJoCo backend's model,
which differentiates MuJoCo's own discrete step (its timestep and integrator,
not the plant mbsim integrates) in the tangent space (2 nv states, nu inputs).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

MODELS = ("reaction_wheels", "branching_panels", "arm_thrusters")


def per_call_us(fn: Callable[[], Any], repeats: int, calls: int) -> float:
    """Median over ``repeats`` batches of the microseconds per call."""
    return statistics.median(batches_us(fn, repeats, calls))


def batches_us(fn: Callable[[], Any], repeats: int, calls: int) -> list[float]:
    fn()  # warm (compiles, caches)
    batches = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        batches.append(1e6 * (time.perf_counter() - start) / calls)
    return batches


def vehicle_scene(path: Path, backend: str, seed: int, file_motors: bool = True
                  ) -> tuple[Any, list]:
    """The file's scene, a motor on every hinge and slide (and the file's own
    motors, or these declared unused), at a random state."""
    from mbsim import Scene, Simulation
    from mbsim.messages import SingleActuatorMsg
    from mbsim.validate import random_state

    scene = Scene.from_file(path, backend=backend)
    v = scene.vehicle
    acts = list(scene.actuators)
    if not file_motors:
        for act in acts:
            act.declare_unused()
        acts = []
    for k, jtype in enumerate(v.joints.type):
        if jtype in ("hinge", "slide"):
            body = scene.get_body(v.bodies.names[v.joints.body[k]])
            joint = body.get_scalar_joint(v.joints.names[k])
            acts.append(scene.add_joint_single_actuator(f"motor_{joint.name}", joint))
    for act in acts:
        msg = SingleActuatorMsg(f"{act.name}.command")
        msg.write(None, 0.0, input=0.0)
        act.actuator_in_msg.subscribe_to(msg)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 1.0)
    sim.add_model_to_task("dynamics", scene)
    sim.initialize()
    q, qd = random_state(v, np.random.default_rng(seed))
    scene.y[: scene.nq + scene.nv] = np.r_[q, qd]
    return scene, acts


def rw_scenario_scene(backend: str) -> tuple[Any, list]:
    from mbsim.scenarios import rw_attitude_control as rw

    setup = rw.build(backend)
    setup["sim"].initialize()
    scene = setup["scene"]
    acts = [scene.get_actuator(f"rw{i}Act") for i in (1, 2, 3)]
    for act in acts:
        act.actuator_in_msg.source.write(None, 0.0, input=0.0)
    return scene, acts


def bare_aba_derivatives(scene: Any) -> Callable[[], Any]:
    """computeABADerivatives on mbsim's Pinocchio model at the scene's state."""
    import pinocchio as pin

    from mbsim.backends.pinocchio_backend import PinocchioBackend

    be = PinocchioBackend(scene.vehicle)
    be.set_state(scene.y[: scene.nq], scene.y[scene.nq : scene.nq + scene.nv])
    q, v, tau = be._q_pin.copy(), be._v_pin.copy(), np.zeros(scene.nv)
    return lambda: pin.computeABADerivatives(be.model, be.data, q, v, tau)


def bare_transition_fd(scene: Any) -> tuple[Callable[[], Any], int]:
    """mjd_transitionFD on the MuJoCo backend's model at the scene's state."""
    import mujoco

    from mbsim.backends.mujoco_backend import MujocoBackend

    be = MujocoBackend(scene.vehicle)
    m, d = be.model, be.data
    d.qpos[:] = scene.y[: scene.nq]
    d.qvel[:] = scene.y[scene.nq : scene.nq + scene.nv]
    nx = 2 * m.nv + m.na
    A, B = np.zeros((nx, nx)), np.zeros((nx, m.nu))
    return (lambda: mujoco.mjd_transitionFD(m, d, 1e-6, True, A, B, None, None)), int(m.nu)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--calls", type=int, default=50)
    args = parser.parse_args(argv)
    from mbsim.linearization import Linearizer

    cases = [(name, lambda be, n=name: vehicle_scene(REPO / "mbsim" / "vehicles" / f"{n}.xml",
                                                      be, seed=1)) for name in MODELS]
    cases.append(("arm_thrusters, joint motors only", lambda be: vehicle_scene(
        REPO / "mbsim" / "vehicles" / "arm_thrusters.xml", be, seed=1, file_motors=False)))
    cases.append(("reaction_wheels + gravity (rw scenario)", rw_scenario_scene))
    header = (f"| {'case':<40} | nv | nu | backend   | fd us median / min (evals) | "
              "us/eval (scene derivative) | analytic us median / min | bare ABA derivs us | "
              "mjd_transitionFD us (nu) | fd / mjd | analytic / ABA |")
    print(header)
    print("|" + "|".join("-" * (len(c)) for c in header.split("|")[1:-1]) + "|")
    for name, make in cases:
        for backend in ("mujoco", "pinocchio"):
            scene, acts = make(backend)
            n_eval = 2 * (scene.n_t + sum(
                inp.source.buffer.size - 1 for a in acts for inp in a.input_messages())) + 1
            fd_runs = batches_us(Linearizer(scene, acts, method="fd").linearize, args.repeats,
                                 args.calls)
            an_runs = batches_us(Linearizer(scene, acts, method="analytic").linearize,
                                 args.repeats, args.calls)
            fd, an = statistics.median(fd_runs), statistics.median(an_runs)
            aba = per_call_us(bare_aba_derivatives(scene), args.repeats, args.calls)
            der = per_call_us(partial(scene.derivative, scene.time, scene.y.copy()),
                              args.repeats, 20 * args.calls)
            mjd_call, nu = bare_transition_fd(scene)
            mjd = per_call_us(mjd_call, args.repeats, args.calls)
            print(f"| {name:<40} | {scene.nv:>2} | {len(acts):>2} | {backend:<9} | "
                  f"{fd:>5.0f} / {min(fd_runs):>5.0f} ({n_eval:>3}) | {fd / n_eval:>8.1f} "
                  f"({der:>8.1f}) | {an:>7.1f} / {min(an_runs):>7.1f} | {aba:>18.1f} | "
                  f"{mjd:>19.0f} ({nu:>2}) | {fd / mjd:>8.2f} | {an / aba:>14.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
