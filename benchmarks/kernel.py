"""The framework's own floor: a DynamicObject with no multibody scene at all.

Three dynamics tasks, RK4 at 0.1 s in a Simulation: empty; ten models whose
``update`` does nothing; ten models that each own one scalar state and write
its derivative (dx/dt = -x). Two numbers each: microseconds per derivative
evaluation with everything the run does (``sim.run``: intervals, integrator
stages, the tick's re-run of the dynamics task), and ``derivative()`` alone.
"""

from __future__ import annotations

import statistics
import time


def _configs():
    from mbsim import DynamicObject, Model, Simulation

    class Idle(Model):
        def update(self, t: float) -> None:
            pass

    class Decay(Model):
        def __init__(self, name: str) -> None:
            super().__init__(name)
            self.x = self.register_state("x", (), initial=1.0)

        def update(self, t: float) -> None:
            self.x.derivative[()] = -self.x.value

    def make(models):
        sim = Simulation(progress=False)
        sim.add_task("dynamics", 0.1)
        obj = DynamicObject("object")
        for m in models:
            obj.add_model_to_dynamics_task(m)
        sim.add_model_to_task("dynamics", obj)
        return sim, obj

    return {
        "empty dynamics task": lambda: make([]),
        "10 models, update() does nothing": lambda: make([Idle(f"idle{i}") for i in range(10)]),
        "10 models, one state each (dx/dt = -x)":
            lambda: make([Decay(f"decay{i}") for i in range(10)]),
    }


def measure(reps: int, steps: int) -> list[dict]:
    rows = []
    for label, make in _configs().items():
        sim, obj = make()
        sim.run(0.1)  # initialize and warm up
        run_us, call_us = [], []
        for _ in range(reps):
            e0, t0 = obj.integrator.n_evaluations, sim.time
            start = time.perf_counter()
            sim.run(t0 + steps * 0.1)
            run_us.append(1e6 * (time.perf_counter() - start) / (obj.integrator.n_evaluations - e0))
            y, t = obj.y.copy(), obj.time
            start = time.perf_counter()
            for _ in range(4 * steps):
                obj.derivative(t, y)
            call_us.append(1e6 * (time.perf_counter() - start) / (4 * steps))
        rows.append({"configuration": label, "us_per_evaluation": statistics.median(run_us),
                     "derivative_us": statistics.median(call_us)})
    return rows
