"""The linearized plant of a scene about an operating point: ``A, B, C, D``.

Convention (documented once here). The state ``x`` is the scene's *tangent*
``dy`` (``scene.tangent_names()``: ``bus.r_x``, ``bus.theta_x``, ``bus.v_x``,
``bus.omega_x``, ``rw1Spin.q``, ``rw1Spin.q_dot``, model states), never the
quaternion coordinates: the state near the operating point ``y0`` is
``y = y0 ⊕ x`` (``scene.manifold.step``; a free or ball joint turns by
``exp(x_theta)`` in its own axes, everything else adds). In that chart the
scene's ODE is ``dx/dt = F(x, u)`` and the plant is its first-order Taylor
expansion about ``(x = 0, u0)``::

    dx/dt = f0 + A x + B (u - u0)        y_out = y_out0 + C x + D (u - u0)

``f0 = F(0, u0)`` is the scene's derivative at the operating point: zero only
at an equilibrium. Off one (a spinning body, an orbit) the expansion is still
the plant's, and ``plant.f0`` says how far off it is; nothing is refused.
The chart's rotation rows carry the term of ``dexp^-1``: the attitude error
moves as ``dx_theta/dt = omega + x_theta x omega / 2 + O(x^2)``, so
``A[theta, theta] = -[omega0 x] / 2`` besides ``A[theta, omega] = I``.

Inputs ``u`` are the fields of actuator input messages, chosen by actuator
handle (``bus_thruster``, ``scene.get_single_actuator("rw1Act")``); their
operating values are what the inputs read now (flight software's last
command, or a value written into the linked message). Outputs are fields of
messages the scene's evaluation writes: frame and joint states, joint
constraint forces, and every output of a dynamics-task model. The dynamics
task is part of the plant: gravity, drag, joint motors, a controller in it
(then its loop is closed inside the plant and its states are states of x).

Two methods:

``"fd"``
    Central differences of ``scene.derivative`` in the tangent space, on any
    backend and with any effect: ``(F(h e_j) - F(-h e_j)) / 2h``. Step
    ``h_j = eps^(1/3) max(1, |y_j|)`` (SI units; 1 rad for rotations), the
    step that balances the truncation error ``h^2 F'''/6`` against rounding
    ``eps F / h`` when ``F`` varies on the scale of the coordinate (or of 1 in
    SI units, e.g. a joint angle near zero): about 1e-10 relative error. An
    orbital position of 1e7 m is stepped by 60 m (gravity varies on the scale
    of r), a rotation by 6e-6 rad. Inputs are stepped the same way around u0.
``"analytic"``
    Pinocchio's ``computeABADerivatives`` on mbsim's own Pinocchio model (the
    scene's, or one built from the same vehicle for a MuJoCo scene) for the
    multibody part, mapped to mbsim's state convention (free joints:
    ``[v_BN_N, omega_BN_B]``, forces in world axes, ``a_N = R (a_B + omega x
    v_B)``; see :mod:`mbsim.backends.base`). The loads' dependence on the
    state (every effect of the dynamics task, and frame loads) has no
    analytic form in mbsim: it is the central difference of the generalized
    forces ``tau + J^T w`` that the scene assembles, with the steps above,
    mapped through ``M^-1``. Without dynamics-task models and with no frame
    load at the operating point, the loads' Jacobian is exact (joint damping
    and springs) and no difference is taken. The rows of model-owned states,
    joint locks and stops in contact, active weld and connect equalities,
    time-varying mass properties and free joints with armature are not
    covered: they raise, naming ``method="fd"``.

C and D are central differences of the outputs for both methods.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg

from mbsim.actuators import SingleActuator, _Actuator
from mbsim.compiled.jit import jit
from mbsim.compiled.scene_kernels import manifold_step
from mbsim.errors import ConfigurationError
from mbsim.messages import Message, wiring_version
from mbsim.recorder import in_trial_stage
from mbsim.scene_plan import ONE_CALL

if TYPE_CHECKING:
    from mbsim.scene import Scene

__all__ = ["LinearPlant", "DiscretePlant", "Linearizer", "linearize", "fd_steps",
           "rotation_chart", "METHODS"]

METHODS = ("fd", "analytic")

#: The central-difference step per unit of a coordinate's scale (see the module docstring).
STEP = float(np.finfo(float).eps) ** (1.0 / 3.0)
#: |f0| per component (SI units per s) below which the operating point is an equilibrium.
EQUILIBRIUM_TOL = 1e-12


@dataclass(frozen=True)
class DiscretePlant:
    """The zero-order-hold discretisation of a :class:`LinearPlant` at step ``dt`` (s)::

        x[k+1] = Ad x[k] + Bd (u[k] - u0) + cd        y_out[k] = y_out0 + C x[k] + D (u[k] - u0)

    with ``Ad = exp(A dt)``, ``Bd = int_0^dt exp(A s) ds B`` and ``cd`` the
    same integral of ``f0`` (zero at an equilibrium), all exact through one
    matrix exponential of the augmented matrix ``[[A, B, f0], [0, 0, 0]] dt``.
    """

    Ad: np.ndarray  #: (n, n)
    Bd: np.ndarray  #: (n, m)
    cd: np.ndarray  #: (n,) state units
    C: np.ndarray  #: (p, n)
    D: np.ndarray  #: (p, m)
    dt: float  #: s


@dataclass(frozen=True)
class LinearPlant:
    """A scene's plant about an operating point (see :mod:`mbsim.linearization`).

    Units: each row and column in the SI unit of its named component (m,
    rad, m/s, rad/s for states; N, N m for inputs), time in s, so ``A`` is in
    1/s scaled by the ratio of the units it connects.
    """

    A: np.ndarray  #: (n, n) d(dx/dt)/dx
    B: np.ndarray  #: (n, m) d(dx/dt)/du
    C: np.ndarray  #: (p, n) dy_out/dx
    D: np.ndarray  #: (p, m) dy_out/du
    state_names: tuple[str, ...]  #: (n,) the scene's tangent names
    input_names: tuple[str, ...]  #: (m,) ``actuator.field`` (``[i]`` per element)
    output_names: tuple[str, ...]  #: (p,) ``message.field`` (``[i]`` per element)
    t: float  #: s, time of the operating point
    y0: np.ndarray  #: (n_y,) the operating state, coordinates (quaternions included)
    u0: np.ndarray  #: (m,) operating inputs
    f0: np.ndarray  #: (n,) dx/dt at the operating point: zero at an equilibrium
    y_out0: np.ndarray  #: (p,) outputs at the operating point
    method: str  #: "fd" or "analytic"
    backend: str  #: the scene's backend
    notes: tuple[str, ...] = field(default=())  #: what the user should know (saturated inputs)

    @property
    def at_equilibrium(self) -> bool:
        """Whether ``f0`` is zero, every component within 1e-12 of its SI unit per s."""
        return bool(np.all(np.abs(self.f0) <= EQUILIBRIUM_TOL))

    def describe(self) -> str:
        """A few lines: sizes, method, and whether (and how far) it is off equilibrium."""
        n, m, p = self.B.shape[0], self.B.shape[1], self.C.shape[0]
        lines = [f"linear plant at t = {self.t:g} s ({self.backend} backend, method "
                 f"{self.method!r}): {n} states, {m} inputs, {p} outputs"]
        if self.at_equilibrium:
            lines.append("at an equilibrium (f0 = 0)")
        else:
            k = int(np.argmax(np.abs(self.f0)))
            lines.append(f"off equilibrium: |f0| = {np.linalg.norm(self.f0):.3e}, largest in "
                         f"{self.state_names[k]} ({self.f0[k]:.3e} per s)")
        return "\n".join(lines + list(self.notes))

    def discretize(self, dt: float) -> DiscretePlant:
        """Zero-order hold at ``dt`` (s), exact (see :class:`DiscretePlant`)."""
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"discretize(dt={dt!r}): give a positive step in seconds")
        n, m = self.B.shape
        aug = np.zeros((n + m + 1, n + m + 1))
        aug[:n, :n], aug[:n, n : n + m], aug[:n, -1] = self.A, self.B, self.f0
        E = scipy.linalg.expm(aug * float(dt))
        return DiscretePlant(E[:n, :n], E[:n, n : n + m], E[:n, -1], self.C, self.D, float(dt))


def fd_steps(scene: Scene, y: np.ndarray, step: float = STEP) -> np.ndarray:
    """The central-difference steps (n_t,) of the tangent components at ``y``:
    ``step * max(1, |y_i|)`` for a Euclidean component ``i``, ``step`` rad
    for a rotation (see the module docstring)."""
    man = scene.manifold
    h = np.full(scene.n_t, step)
    h[man.eu_t] = step * np.maximum(1.0, np.abs(y[man.eu_y]))
    return h


# -- inputs and outputs ------------------------------------------------------------

@dataclass
class _Port:
    """A block of inputs or outputs: views of message fields, with their names."""

    views: list[np.ndarray]
    names: list[str]
    blocks: list[tuple[Any, int]] = field(default_factory=list)  #: (owner, its size) in order

    def read(self) -> np.ndarray:
        return np.concatenate([v.reshape(-1) for v in self.views]) if self.views else np.zeros(0)

    def __post_init__(self) -> None:
        # Component j of the port is element k of the flat view: set one in O(1).
        self._slots = [(v.reshape(-1), k) for v in self.views for k in range(v.size)]

    def write(self, values: np.ndarray) -> None:
        for (flat, k), value in zip(self._slots, values.tolist()):
            flat[k] = value

    def set(self, j: int, value: float) -> None:
        """Component ``j`` to ``value``."""
        flat, k = self._slots[j]
        flat[k] = value


def _field_names(label: str, name: str, size: int) -> list[str]:
    return [f"{label}.{name}"] if size == 1 else [f"{label}.{name}[{i}]" for i in range(size)]


def _dynamics_outputs(scene: Scene) -> dict[int, str]:
    return {id(msg): model.name for model in scene.dynamics_models
            for msg in model.output_messages()}


def _inputs(scene: Scene, actuators: Sequence[_Actuator]) -> _Port:
    """The input fields of ``actuators`` (the messages their inputs read)."""
    written_in_task = _dynamics_outputs(scene)
    views, names = [], []
    blocks: list[tuple[Any, int]] = []
    for act in actuators:
        if not isinstance(act, _Actuator) or act.scene is not scene:
            raise ConfigurationError(
                f"linearize: input {act!r} is not an actuator of {scene.name}; give actuator "
                "handles (scene.get_actuator(name), scene.add_*_actuator(...))")
        inputs = list(act.input_messages())
        if not inputs:
            raise ConfigurationError(
                f"linearize: actuator {act.name!r} is declared unused and has no linked input; "
                "link its input to a message holding the operating value")
        for inp in inputs:
            src = inp.source
            if src is None:
                raise ConfigurationError(
                    f"linearize: {inp.label} is not linked; subscribe it to a message and "
                    "write the operating value into it (msg.write(None, t, ...))")
            if id(src) in written_in_task:
                raise ConfigurationError(
                    f"linearize: {inp.label} reads {src.name!r}, written by "
                    f"{written_in_task[id(src)]!r} in {scene.name}'s dynamics task: that loop is "
                    "closed inside the plant, so the actuator is not one of its inputs; give "
                    "the inputs of that model's command instead, or none")
            inp.require_written()
            for f in src.fields:
                views.append(getattr(src.payload, f.name))
                names += _field_names(act.name, f.name, f.size)
        blocks.append((act, sum(inp.msg_type._size - 1 for inp in inputs)))
    return _Port(views, names, blocks)


def _outputs(scene: Scene, outputs: Sequence[tuple[Message, str]]) -> _Port:
    """The output fields: each (message, field name) written at every evaluation."""
    evaluated = {id(m) for m in scene.output_messages()} | set(_dynamics_outputs(scene))
    sampled = {id(scene.com_state_out_msg), id(scene.mass_matrix_out_msg)}
    if scene._forces is not None:
        sampled.add(id(scene._forces.msg))
    views, names = [], []
    for item in outputs:
        if not (isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], Message)):
            raise ConfigurationError(
                f"linearize: output {item!r} is not a (message, field name) pair; give e.g. "
                "(body.get_origin().state_out_msg, 'sigma_BN')")
        msg, name = item
        if id(msg) in sampled or id(msg) not in evaluated:
            raise ConfigurationError(
                f"linearize: output {msg.name!r} is not written at every evaluation of "
                f"{scene.name} ({'tick-sampled' if id(msg) in sampled else 'not its output'}); "
                "give a frame or joint state, a joint constraint force, or an output of a "
                "dynamics-task model")
        f = msg._field(name)
        views.append(getattr(msg.payload, name))
        names += _field_names(msg.name, name, f.size)
    return _Port(views, names)


# -- the linearization ----------------------------------------------------------------

@jit
def _finite(y: np.ndarray) -> bool:
    """Whether every component of ``y`` is finite."""
    for value in y:
        if not math.isfinite(value):
            return False
    return True


def _check_operating_point(scene: Scene, y: Any, t: float | None
                           ) -> tuple[np.ndarray, float]:
    if not scene._initialized:
        raise ConfigurationError(
            f"{scene.name}.linearize: the scene has no state yet; call sim.initialize() first "
            "(or linearize after a run)")
    y0 = scene.y.copy() if y is None else np.array(y, dtype=float).reshape(-1)
    if y0.shape != scene.y.shape or not _finite(y0):
        raise ConfigurationError(
            f"{scene.name}.linearize: y must be {scene.n_y} finite numbers in the layout of "
            f"scene.state_names(), got shape {np.shape(y)}")
    rot_q = scene.manifold.rot_q
    if y is not None and len(rot_q):  # (the scene's own are unit: the integrator keeps them)
        norms = np.sqrt(np.square(y0[rot_q[:, None] + np.arange(4)]).sum(axis=1))
        for i, norm in zip(rot_q, norms):
            if abs(norm - 1.0) > 1e-9:
                raise ConfigurationError(
                    f"{scene.name}.linearize: quaternion {scene.state_names()[i]}.. has norm "
                    f"{norm:.12g}; give a unit quaternion")
    t0 = scene.time if t is None else float(t)
    if not math.isfinite(t0):
        raise ConfigurationError(f"{scene.name}.linearize: t must be finite seconds, got {t!r}")
    return y0, t0


@jit
def rotation_chart(A: np.ndarray, f0: np.ndarray, rot_v: np.ndarray) -> None:
    """Add the chart's ``-[omega0 x] / 2`` to each rotation's block of A, in place."""
    for j in rot_v:
        x, y, z = 0.5 * f0[j], 0.5 * f0[j + 1], 0.5 * f0[j + 2]
        A[j, j + 1] += z
        A[j, j + 2] -= y
        A[j + 1, j] -= z
        A[j + 1, j + 2] += x
        A[j + 2, j] += y
        A[j + 2, j + 1] -= x


class _Probe:
    """Evaluations of a scene around an operating point (:meth:`at`); ``touched``
    once one changed the scene's messages (its caller then restores them)."""

    def __init__(self, scene: Scene, inputs: _Port, outputs: _Port) -> None:
        self.scene, self.inputs, self.outputs = scene, inputs, outputs
        self._unit = np.eye(scene.n_t)
        self._y = np.empty(scene.n_y)
        self.touched = False

    def at(self, y0: np.ndarray, t: float, step: float) -> None:
        self.y0, self.t, self.u0 = y0, t, self.inputs.read()
        self.touched = False
        self._step = step
        self._steps: np.ndarray | None = None

    @property
    def steps(self) -> np.ndarray:
        """The central differences' steps of the state (:func:`fd_steps`), on first use."""
        steps = self._steps
        if steps is None:
            steps = self._steps = fd_steps(self.scene, self.y0, self._step)
        return steps

    @property
    def u_steps(self) -> np.ndarray:
        """The inputs' steps, ``step * max(1, |u0|)``."""
        return self._step * np.maximum(1.0, np.abs(self.u0))

    def state(self, j: int, h: float) -> np.ndarray:
        """y0 ⊕ h e_j (a reused array)."""
        self.scene.manifold.step(self.y0, self._unit[j], h, self._y)
        return self._y

    def evaluate(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dx/dt, outputs) at state ``y`` and the inputs u0; copies."""
        self.touched = True
        return self.scene.derivative(self.t, y).copy(), self.outputs.read()

    def jacobians(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` by central differences, each column j
        ``(g(+h_j) - g(-h_j)) / 2 h_j`` (:attr:`steps`, :attr:`u_steps`); A without
        the chart's rotation term (:func:`rotation_chart`)."""
        scene, n, m = self.scene, self.scene.n_t, len(self.u0)
        steps, u_steps = self.steps, self.u_steps
        p = self.outputs.read().size
        # Rows 2k and 2k + 1: the evaluations at +/- the k-th step (states, then
        # inputs: at y0, input j at u0[j] +/- its step).
        rows, out_rows = np.empty((2 * (n + m), n)), np.empty((2 * (n + m), p))
        self.touched = True
        man = scene.manifold
        states = np.empty((n + m, 2, scene.n_y))
        states[n:] = self.y0
        _perturbed_states(self.y0, steps, man.eu_y, man.eu_t, man.rot_q, man.rot_v, states)
        u_probes = np.stack((self.u0 + u_steps, self.u0 - u_steps), axis=1).reshape(-1)
        self._evaluate(states.reshape(2 * (n + m), -1), u_probes, rows, out_rows if p else None)
        scale = 0.5 / np.concatenate((steps, u_steps))
        AB = ((rows[0::2] - rows[1::2]) * scale[:, None]).T
        CD = ((out_rows[0::2] - out_rows[1::2]) * scale[:, None]).T
        return AB[:, :n], AB[:, n:], CD[:, :n], CD[:, n:]

    def _evaluate(self, states: np.ndarray, u_probes: np.ndarray, rows: np.ndarray,
                  out_rows: np.ndarray | None) -> None:
        """``rows[k]`` = the scene's derivative at ``(t, states[k])`` (states (k,
        n_y)), ``out_rows[k]`` the outputs then (None: none); the last ``2 m`` with
        input ``j`` at ``u_probes[2 j]`` and ``u_probes[2 j + 1]``, u0 after.
        Where the scene's evaluation is one compiled call, that call alone per
        probe (``scene.derivative``'s Python around it is ~1 us against the
        call's 5-11); a non-finite one is evaluated again by ``scene.derivative``,
        which applies a changed mass input or names the culprit."""
        scene, t, inputs, u0, outputs = self.scene, self.t, self.inputs, self.u0, self.outputs
        derivative, first_input = scene.derivative, len(states) - len(u_probes)

        def evaluate(state: np.ndarray, row: np.ndarray) -> None:
            row[:] = derivative(t, state)

        def direct_call() -> Any:
            """The scene's one compiled call per evaluation, when it has one (known
            after a scene.derivative, which makes its evaluation plan current)."""
            plan = scene._plan.evaluation
            if plan is None or plan[2] != ONE_CALL:
                return evaluate
            call, bundle, y, ydot = plan[3], plan[5], scene.y, scene.ydot

            def evaluate_directly(state: np.ndarray, row: np.ndarray) -> None:
                y[:] = state
                if not math.isfinite(call(bundle, t)):
                    derivative(t, state)
                row[:] = ydot
            return evaluate_directly

        # Views taken in one go (list() of an array), then one call per probe.
        state_list, row_list = list(states), list(rows)
        out_list = list(out_rows) if out_rows is not None else None
        for k in range(len(states)):
            i = k - first_input
            if i >= 0:
                inputs.set(i // 2, float(u_probes[i]))
            evaluate(state_list[k], row_list[k])
            if not k:
                evaluate = direct_call()
            if out_list is not None:
                out_list[k][:] = outputs.read()
            if i >= 0 and i % 2:
                inputs.set(i // 2, float(u0[i // 2]))


@jit
def _perturbed_states(y0: np.ndarray, steps: np.ndarray, eu_y: np.ndarray, eu_t: np.ndarray,
                      rot_q: np.ndarray, rot_v: np.ndarray, out: np.ndarray) -> None:
    """``out[j, 0] = y0 ⊕ steps[j] e_j``, ``out[j, 1] = y0 ⊕ -steps[j] e_j`` (out (>= n,
    2, n_y)) by the manifold's step, in one call."""
    unit = np.zeros(steps.size)
    for j in range(steps.size):
        unit[j] = 1.0
        manifold_step(y0, unit, steps[j], out[j, 0], eu_y, eu_t, rot_q, rot_v)
        manifold_step(y0, unit, -steps[j], out[j, 1], eu_y, eu_t, rot_q, rot_v)
        unit[j] = 0.0


def _ranged(inputs: _Port) -> list[tuple[SingleActuator, int]]:
    """The single actuators of ``inputs`` with a ctrl_range, and their columns."""
    ranged, col = [], 0
    for act, size in inputs.blocks:
        if isinstance(act, SingleActuator) and act.ctrl_range is not None:
            ranged.append((act, col))
        col += size
    return ranged


def _saturated(ranged: list[tuple[SingleActuator, int]], u0: np.ndarray) -> tuple[str, ...]:
    """A note for each actuator of ``ranged`` whose operating input is at its ctrl_range."""
    notes = []
    for act, col in ranged:
        lo, hi = act.ctrl_range  # type: ignore[misc]
        if not lo < u0[col] < hi:
            notes.append(f"{act.name}.input = {u0[col]:g} is saturated at its ctrl_range "
                         f"[{lo:g}, {hi:g}]: its column of B and D is not the unsaturated "
                         "actuator's")
    return tuple(notes)


class Linearizer:
    """A scene's linearization with its inputs and outputs resolved once, for
    repeated calls (:meth:`linearize`); arguments as :func:`linearize`'s. The
    inputs and outputs are resolved again when the scene's wiring changed."""

    def __init__(self, scene: Scene, inputs: Sequence[_Actuator] = (),
                 outputs: Sequence[tuple[Message, str]] = (), *, method: str = "fd",
                 step: float = STEP) -> None:
        if method not in METHODS:
            raise ConfigurationError(
                f"linearize: method {method!r} unknown; give one of {METHODS}")
        if not 0 < step < 1:
            raise ConfigurationError(f"linearize: step {step!r} must be in (0, 1) (default "
                                     f"{STEP:.3g}, eps^(1/3))")
        self.scene, self.method, self.step = scene, method, float(step)
        self._actuators, self._outputs = list(inputs), list(outputs)
        self._version = -1

    def _probe(self) -> _Probe:
        if self._version != wiring_version():
            scene = self.scene
            inputs = _inputs(scene, self._actuators)
            probe = self._probe_ = _Probe(scene, inputs, _outputs(scene, self._outputs))
            # What every plant of this wiring shares: names, and the empty C and D
            # (no elements to share) when there are no outputs.
            self._names = (tuple(scene.tangent_names()), tuple(inputs.names),
                           tuple(probe.outputs.names))
            self._ranged = _ranged(inputs)
            self._no_outputs = (np.zeros((0, scene.n_t)), np.zeros((0, len(inputs.names))),
                                np.zeros(0))
            self._fast: Any = None
            if self.method == "analytic" and not self._outputs:
                # Imported here: pinocchio loads only when it is asked for.
                from mbsim.aba_linearization import FastAnalytic

                if FastAnalytic.applies(scene, inputs):
                    self._fast = FastAnalytic(scene, inputs)
            self._version = wiring_version()
        return self._probe_

    def linearize(self, y: Any = None, t: float | None = None) -> LinearPlant:
        """The plant about ``y`` (n_y,) at ``t`` (s), defaults the scene's state and time."""
        scene = self.scene
        y0, t0 = _check_operating_point(scene, y, t)
        probe = self._probe()
        fast = self._fast(y0) if self._fast is not None else None
        if fast is not None:  # the scene untouched: its own backend's state stays
            A, B, f0, u0 = fast
            C, D, out0 = self._no_outputs
            return self._plant(A, B, C, D, t0, y0, f0, out0, u0)
        probe.at(y0, t0, self.step)
        saved_y, saved_ydot = scene.y.copy(), scene.ydot.copy()
        # At the scene's own state and time the evaluation at the operating point is
        # the one that restores the scene's messages (with the inputs at u0 again).
        at_scene, restored = y is None and t is None, False
        with in_trial_stage():
            try:
                if self.method == "analytic":
                    # Imported here: pinocchio loads only when it is asked for.
                    from mbsim.aba_linearization import analytic_jacobians

                    A, B, f0 = analytic_jacobians(scene, probe)
                    if probe.outputs.views:
                        _, out0 = probe.evaluate(y0)
                        _, _, C, D = probe.jacobians()
                    else:
                        C, D, out0 = self._no_outputs
                elif at_scene:  # f0 last: its evaluation leaves the scene's messages its own
                    A, B, C, D = probe.jacobians()
                    f0, out0 = probe.evaluate(y0)
                    restored = True
                else:
                    f0, out0 = probe.evaluate(y0)
                    A, B, C, D = probe.jacobians()
                rotation_chart(A, f0, scene.manifold.rot_v)
            finally:
                if probe.touched and not restored:
                    probe.inputs.write(probe.u0)
                    scene.derivative(scene.time, saved_y)
                scene.y[:], scene.ydot[:] = saved_y, saved_ydot
        return self._plant(A, B, C, D, t0, y0, f0, out0, probe.u0)

    def _plant(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, t0: float,
               y0: np.ndarray, f0: np.ndarray, out0: np.ndarray, u0: np.ndarray
               ) -> LinearPlant:
        states, inputs, outputs = self._names
        return LinearPlant(A, B, C, D, states, inputs, outputs, t0, y0, u0, f0, out0,
                           self.method, self.scene.backend_name,
                           _saturated(self._ranged, u0) if self._ranged else ())


def linearize(scene: Scene, inputs: Sequence[_Actuator] = (),
              outputs: Sequence[tuple[Message, str]] = (), *, y: Any = None,
              t: float | None = None, method: str = "fd", step: float = STEP) -> LinearPlant:
    """The plant of ``scene`` about ``(y, u0)`` (see :mod:`mbsim.linearization`).

    Args:
        scene: An initialized scene (after ``sim.initialize()`` or a run).
        inputs: Actuator handles; u is their input messages' fields (N, N m),
            u0 what they read now.
        outputs: ``(message, field)`` pairs of messages written at every evaluation.
        y: Operating state (n_y,) in the layout of ``scene.state_names()``
            (quaternions unit); default the scene's current state.
        t: Operating time (s); default the scene's time.
        method: ``"fd"`` or ``"analytic"``.
        step: Central-difference step per unit of scale (see the module docstring).

    The scene's state and its messages are those of its current state again
    on return; the evaluations are trial stages for the recorders. Repeated
    linearizations of one scene: :class:`Linearizer` resolves the inputs and
    outputs once.
    """
    return Linearizer(scene, inputs, outputs, method=method, step=step).linearize(y, t)
