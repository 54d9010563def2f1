"""The floor: the backend's forward dynamics in a plain Python Runge-Kutta loop.

No framework: no messages, no models, no effects (no gravity, no control),
just ``mj_forward`` or ``pin.aba`` on the vehicle file and the stage
arithmetic of the scenario's integrator (same tableau, same step, for RKF45
the same tolerances). The state values do not change what one evaluation
costs, so each loop starts from the file's reference configuration with the
velocities zero; what it measures is microseconds per evaluation, the lowest
a Python-driven simulation of that vehicle can reach.
"""

from __future__ import annotations

import math
import time

import numpy as np

# Butcher tableaus (A, B, C, E = B - B_embedded), the same methods as mbsim.integrators.
RK4 = (np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]]),
       np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]), np.array([0, 0.5, 0.5, 1.0]), None)
_RKF45_B4 = np.array([25 / 216, 0, 1408 / 2565, 2197 / 4104, -1 / 5, 0])
_RKF45_B = np.array([16 / 135, 0, 6656 / 12825, 28561 / 56430, -9 / 50, 2 / 55])
RKF45 = (np.array([[0, 0, 0, 0, 0, 0], [1 / 4, 0, 0, 0, 0, 0], [3 / 32, 9 / 32, 0, 0, 0, 0],
                   [1932 / 2197, -7200 / 2197, 7296 / 2197, 0, 0, 0],
                   [439 / 216, -8, 3680 / 513, -845 / 4104, 0, 0],
                   [-8 / 27, 2, -3544 / 2565, 1859 / 4104, -11 / 40, 0]]),
         _RKF45_B, np.array([0, 1 / 4, 3 / 8, 12 / 13, 1, 1 / 2]), _RKF45_B - _RKF45_B4)
TABLEAUS = {"RK4": RK4, "RKF45": RKF45}


class MujocoBare:
    """``mj_forward`` on the file's model (gravity off: in orbit it is an effect)."""

    def __init__(self, xml: str, is_string: bool = False) -> None:
        import mujoco

        self._mj = mujoco
        m = mujoco.MjModel.from_xml_string(xml) if is_string else mujoco.MjModel.from_xml_path(xml)
        m.opt.gravity[:] = 0.0
        self.m, self.d = m, mujoco.MjData(m)
        self.nq, self.nv = m.nq, m.nv
        self.q0 = np.array(m.qpos0)
        # mjData views fetched once: each attribute access costs ~0.3 us.
        self._qpos, self._qvel, self._qacc = self.d.qpos, self.d.qvel, self.d.qacc

    def accel(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        self._qpos[:] = q
        self._qvel[:] = v
        self._mj.mj_forward(self.m, self.d)
        out[:] = self._qacc

    def apply_body_forces(self) -> None:
        """From now on a force on every body (``xfrc_applied``), as gravity on
        every body is in mbsim: MuJoCo's own cost of applying them."""
        self.d.xfrc_applied[1:, :3] = 1.0

    def integrate(self, q: np.ndarray, dq: np.ndarray, h: float, out: np.ndarray) -> None:
        out[:] = q
        self._mj.mj_integratePos(self.m, out, dq, h)


class PinocchioBare:
    """``pin.aba`` on the model of Pinocchio's own MJCF parser (gravity set to zero)."""

    def __init__(self, xml: str, is_string: bool = False) -> None:
        import pinocchio as pin

        self._pin = pin
        if is_string:
            import os
            import tempfile

            fd, path = tempfile.mkstemp(suffix=".xml")
            with os.fdopen(fd, "w") as fh:
                fh.write(xml)
            try:
                model = pin.buildModelFromMJCF(path)
            finally:
                os.unlink(path)
        else:
            model = pin.buildModelFromMJCF(xml)
        model.gravity = pin.Motion.Zero()  # the parser ignores <option gravity>
        self.model, self.data = model, model.createData()
        self.nq, self.nv = model.nq, model.nv
        self.q0 = pin.neutral(model)
        self._tau = np.zeros(model.nv)
        self._fext = None

    def accel(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        if self._fext is None:
            out[:] = self._pin.aba(self.model, self.data, q, v, self._tau)
        else:
            out[:] = self._pin.aba(self.model, self.data, q, v, self._tau, self._fext)

    def apply_body_forces(self) -> None:
        """From now on a force on every joint's body (``fext``), as gravity on
        every body is in mbsim: aba's own cost of them."""
        pin = self._pin
        self._fext = pin.StdVec_Force()
        for _ in range(self.model.njoints):
            self._fext.append(pin.Force(np.array([1.0, 0.0, 0.0]), np.zeros(3)))

    def integrate(self, q: np.ndarray, dq: np.ndarray, h: float, out: np.ndarray) -> None:
        out[:] = self._pin.integrate(self.model, q, dq * h)


BACKENDS = {"mujoco": MujocoBare, "pinocchio": PinocchioBare}


class BareLoop:
    """An explicit Runge-Kutta loop on (q, v): the tangent is (v, qacc).

    Fixed-step methods take one step per interval (the scenarios' task period);
    adaptive ones control the step inside each interval with the max norm of
    ``err / (atol + rtol |x|)`` (1 rad as the magnitude of positions).
    """

    def __init__(self, system, method: str, rtol: float = 1e-6, atol: float = 1e-9) -> None:
        self.sys = system
        self.A, self.B, self.C, self.E = TABLEAUS[method]
        s, nq, nv = len(self.B), system.nq, system.nv
        self.rtol, self.atol = rtol, atol
        self.Kv, self.Ka = np.zeros((s, nv)), np.zeros((s, nv))
        self.dq, self.dv = np.zeros(nv), np.zeros(nv)
        self.qs, self.vs = np.zeros(nq), np.zeros(nv)
        self.q_new, self.v_new = np.zeros(nq), np.zeros(nv)
        self.n_evaluations = 0
        self.h_next: float | None = None

    def step(self, q: np.ndarray, v: np.ndarray, h: float) -> float:
        A, Kv, Ka, sys = self.A, self.Kv, self.Ka, self.sys
        Kv[0] = v
        sys.accel(q, v, Ka[0])
        for i in range(1, len(self.B)):
            np.dot(A[i, :i], Kv[:i], out=self.dq)
            np.dot(A[i, :i], Ka[:i], out=self.dv)
            sys.integrate(q, self.dq, h, self.qs)
            np.multiply(self.dv, h, out=self.vs)
            self.vs += v
            Kv[i] = self.vs
            sys.accel(self.qs, self.vs, Ka[i])
        self.n_evaluations += len(self.B)
        np.dot(self.B, Kv, out=self.dq)
        np.dot(self.B, Ka, out=self.dv)
        sys.integrate(q, self.dq, h, self.q_new)
        np.multiply(self.dv, h, out=self.v_new)
        self.v_new += v
        if self.E is None:
            return 0.0
        err_q = np.abs(self.E @ Kv) * h / (self.atol + self.rtol)
        scale_v = self.atol + self.rtol * np.maximum(np.abs(v), np.abs(self.v_new))
        err_v = np.abs(self.E @ Ka) * h / scale_v
        return float(max(err_q.max(), err_v.max()))

    def propagate(self, q: np.ndarray, v: np.ndarray, interval: float) -> None:
        """Advance (q, v) in place by one interval."""
        if self.E is None:
            self.step(q, v, interval)
            q[:], v[:] = self.q_new, self.v_new
            return
        t, h = 0.0, min(self.h_next or interval, interval)
        while t < interval * (1 - 1e-12):
            h = min(h, interval - t)
            err = self.step(q, v, h)
            factor = 5.0 if err == 0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
            if err <= 1.0:
                q[:], v[:] = self.q_new, self.v_new
                t += h
                self.h_next = h * factor
            h *= factor


def run_bare(backend: str, xml: str, method: str, interval: float, duration: float,
             rtol: float = 1e-6, atol: float = 1e-9, is_string: bool = False
             ) -> dict[str, float]:
    """Propagate ``duration`` seconds in intervals; wall time of the loop alone."""
    system = BACKENDS[backend](xml, is_string=is_string)
    loop = BareLoop(system, method, rtol, atol)
    q, v = system.q0.copy(), np.zeros(system.nv)
    n = max(1, math.ceil(duration / interval - 1e-9))
    start = time.perf_counter()
    for _ in range(n):
        loop.propagate(q, v, interval)
    wall = time.perf_counter() - start
    return {"wall_s": wall, "derivative_evaluations": loop.n_evaluations,
            "us_per_evaluation": 1e6 * wall / loop.n_evaluations,
            "call_us": backend_call_us(system)}


def backend_call_us(system, calls: int = 2000, repeats: int = 5) -> float:
    """The backend call alone (state copy-in, mj_forward or aba, qacc out), median
    over ``repeats`` batches: the part of an evaluation no Python code can remove."""
    q, v, out = system.q0.copy(), np.zeros(system.nv), np.zeros(system.nv)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            system.accel(q, v, out)
        times.append((time.perf_counter() - start) / calls)
    return 1e6 * sorted(times)[len(times) // 2]
