"""Cost per derivative evaluation against the number of bodies.

Two generated vehicles of N bodies (N = 4, 16, 64, 256): a chain (each body
hinged to the previous one, hinge axes alternating between the two axes
across the link) and a branching tree (body i hinged to body
(i - 1) // 2, a binary tree), both with a free root, in a circular orbit at
7000 km with point-mass gravity on every body (mbsim.effects.NBodyGravity in
the scene's dynamics task). RK4 at 0.1 s. The bare backend (bare.py) runs
the same vehicle file beside it, without gravity: the floor at each N.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

R_ORBIT = 7000e3  # m
MU_EARTH = 3.986004415e14
STEP = 0.1  # s


def vehicle_xml(n: int, topology: str) -> str:
    """MJCF of ``n`` bodies: body 0 free, the others on hinges with alternating axes."""
    parent = [-1] + [(i - 1) if topology == "chain" else (i - 1) // 2 for i in range(1, n)]
    children: list[list[int]] = [[] for _ in range(n)]
    for i in range(1, n):
        children[parent[i]].append(i)

    def body(i: int, depth: int) -> str:
        if i == 0:
            head = '<body name="b0"><freejoint name="root"/>' \
                   '<geom type="box" size="0.5 0.5 0.5" mass="500"/>'
        else:
            side = 0.3 if (i % 2) else -0.3
            pos = "0.6 0 0" if topology == "chain" else f"0.6 {side} 0"
            # Axes across the link (never along it): a hinge about the link's own long
            # axis has almost no inertia, and a 256-link chain of those is singular.
            axis = ("0 1 0", "0 0 1")[i % 2]
            head = (f'<body name="b{i}" pos="{pos}"><joint name="j{i}" type="hinge" '
                    f'axis="{axis}"/><geom type="box" pos="0.3 0 0" size="0.3 0.1 0.1" '
                    f'mass="5"/>')
        return head + "".join(body(c, depth + 1) for c in children[i]) + "</body>"

    return ('<mujoco><option><flag contact="disable"/></option><worldbody>'
            + body(0, 0) + "</worldbody></mujoco>")


def build_mbsim(xml: str, n: int, backend: str):
    from mbsim import RK4, Scene, Simulation
    from mbsim.effects.gravity import NBodyGravity
    from mbsim.effects.gravity_models import PointMassGravityModel

    sim = Simulation(progress=False)
    sim.add_task("dynamics", STEP)
    scene = Scene.from_xml_string(xml, backend=backend, integrator=RK4())
    sim.add_model_to_task("dynamics", scene)
    # Point forces only, as the published numbers (docs/benchmarks.md) were measured.
    gravity = NBodyGravity("gravity", gravity_gradient=False)
    gravity.add_gravity_source("earth", PointMassGravityModel(mu=MU_EARTH), is_central_body=True)
    for i in range(n):
        gravity.add_gravity_target(f"b{i}", scene.get_body(f"b{i}"))
    scene.add_model_to_dynamics_task(gravity)
    root = scene.get_body("b0")
    root.set_position([R_ORBIT, 0.0, 0.0])
    root.set_velocity([0.0, math.sqrt(MU_EARTH / R_ORBIT), 0.0])
    root.set_attitude_rate([0.001, 0.002, -0.001])
    return sim, scene


def time_mbsim(xml: str, n: int, backend: str, reps: int, chunk_s: float) -> dict:
    """Median over ``reps`` chunks of one running simulation (build cost excluded)."""
    sim, scene = build_mbsim(xml, n, backend)
    sim.run(STEP)  # initialize, and one warm-up step
    integ = scene.integrator
    # Size the chunks from a probe so that each takes about chunk_s seconds.
    start, e0, t0 = time.perf_counter(), integ.n_evaluations, sim.time
    sim.run(t0 + 5 * STEP)
    per_step = (time.perf_counter() - start) / 5
    steps = max(5, min(2000, round(chunk_s / per_step)))
    samples = []
    for _ in range(reps):
        t0, e0 = sim.time, integ.n_evaluations
        start = time.perf_counter()
        sim.run(t0 + steps * STEP)
        wall = time.perf_counter() - start
        samples.append(1e6 * wall / (integ.n_evaluations - e0))
    return {"us_per_evaluation": statistics.median(samples),
            "evaluations_per_sample": integ.n_evaluations - e0}


def time_bare(xml: str, backend: str, reps: int, chunk_s: float) -> dict:
    from bare import BACKENDS, BareLoop, backend_call_us

    system = BACKENDS[backend](xml, is_string=True)
    loop = BareLoop(system, "RK4")
    q, v = system.q0.copy(), np.zeros(system.nv)
    start = time.perf_counter()
    for _ in range(5):
        loop.propagate(q, v, STEP)
    steps = max(5, min(5000, round(chunk_s / ((time.perf_counter() - start) / 5))))
    samples = []
    for _ in range(reps):
        e0, start = loop.n_evaluations, time.perf_counter()
        for _ in range(steps):
            loop.propagate(q, v, STEP)
        samples.append(1e6 * (time.perf_counter() - start) / (loop.n_evaluations - e0))
    calls = max(50, 20000 // len(system.q0))
    out = {"us_per_evaluation": statistics.median(samples),
           "call_us": backend_call_us(system, calls=calls, repeats=reps)}
    system.apply_body_forces()
    out["call_forces_us"] = backend_call_us(system, calls=calls, repeats=reps)
    return out
