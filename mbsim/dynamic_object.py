"""Dynamic objects: owners of continuous states and of a dynamics task.

A :class:`DynamicObject` is a model whose continuous state is propagated by an
integrator over every interval between task ticks. Its *dynamics task* holds
the models that must see every derivative evaluation (gravity, joint motors,
controllers with integral states); they run in priority order before the
derivative is assembled.

State vector layout (documented once here)::

    y  = [ configuration y_c (n_yc) | model-owned states x (m) ]
    dy = [ configuration tangent (n_tc) | dx/dt (m)            ]

Stochastic model states (``register_state(..., noise=k)``) add ``n_w`` Wiener
processes, k per such state in state order; their diffusions are held in
``diffusion``, each state's (size, k) block contiguous, in state order.

The base class has no configuration (n_yc = n_tc = 0): it integrates only
model-owned states. :class:`mbsim.scene.Scene` puts the multibody state there.
"""

from __future__ import annotations

import math
import weakref
from typing import Any, TypeGuard

import numpy as np

from mbsim.compiled.interpreter import OP_NOTHING
from mbsim.compiled.planner import CompiledUpdate, ModelSequence
from mbsim.errors import ConfigurationError, IntegrationError, NonFiniteError, NotWrittenError
from mbsim.integrators import RK4, Integrator, Manifold
from mbsim.messages import bump_wiring
from mbsim.model import SWITCH_TIME_TOLERANCE, ContinuousState, Model, SwitchingModel
from mbsim.recorder import in_trial_stage

__all__ = ["DynamicObject"]

NS_PER_S = 1_000_000_000


#: Every dynamic object alive, for Simulation.initialize to name one whose outputs
#: are read but that no task propagates (it would hold still, silently).
_CREATED: weakref.WeakSet[DynamicObject] = weakref.WeakSet()


def created_dynamic_objects() -> list[DynamicObject]:
    """The dynamic objects alive in this process."""
    return list(_CREATED)


def _announces_switches(model: Model) -> TypeGuard[SwitchingModel]:
    """Whether ``model`` announces switch times (:class:`mbsim.model.Model`, item 7)."""
    if not callable(getattr(model, "next_switch_time", None)):
        return False
    missing = [hook for hook in ("begin_segment", "end_segment")
               if not callable(getattr(model, hook, None))]
    if missing:
        raise ConfigurationError(
            f"{model.name} defines next_switch_time but not {' and '.join(missing)}: a model "
            "announcing switch times holds its outputs on each segment between them "
            "(mbsim.model.Model, item 7); define both hooks, or remove next_switch_time")
    return True


class DynamicObject(Model):
    """A model with continuous states, propagated between task ticks.

    Add it to a simulation task like any model; the simulation propagates it to
    every tick of every task before that tick's models run, so an integration
    step never crosses a tick.
    """

    #: Sizes of the configuration block; subclasses with one override them.
    n_yc: int = 0
    n_tc: int = 0

    def __init__(self, name: str | None = None, integrator: Integrator | None = None) -> None:
        super().__init__(name)
        _CREATED.add(self)
        self.integrator: Integrator = integrator or RK4()
        self._dynamics_models: list[tuple[int, int, Model]] = []
        self._dynamics_sequence = ModelSequence()
        self._switching: list[SwitchingModel] = []  # dynamics-task models with switch times
        self._states: list[ContinuousState] = []
        self.n_w = 0  # Wiener processes of the stochastic states
        self.diffusion = np.zeros(0)
        self._noisy: list[tuple[int, int, int, int, int]] = []  # (j, size, w, k, start)
        self._initialized = False
        self.time_ns = 0
        self.y = np.zeros(0)
        self.ydot = np.zeros(0)
        self._y_prop = np.zeros(0)
        self.manifold = Manifold.euclidean(0)

    # -- configuration -------------------------------------------------------
    def set_integrator(self, integrator: Integrator) -> None:
        if not isinstance(integrator, Integrator):
            raise TypeError(f"{self.name}.set_integrator expects an mbsim Integrator, "
                            f"got {type(integrator).__name__}")
        self.integrator = integrator

    def add_model_to_dynamics_task(self, model: Model, priority: int = -1) -> None:
        """Evaluate ``model`` at every derivative evaluation; higher priority first."""
        if not isinstance(model, Model):
            raise TypeError(
                f"add_model_to_dynamics_task expects a Model, got {type(model).__name__}")
        if any(m is model for _, _, m in self._dynamics_models):
            raise ConfigurationError(f"{model.name} is already in {self.name}'s dynamics task")
        _announces_switches(model)  # a half-defined protocol raises before anything changes
        if self._initialized and model.continuous_states:
            raise ConfigurationError(
                f"{model.name} owns continuous states; add it before initialize()")
        self._dynamics_models.append((-priority, len(self._dynamics_models), model))
        self._dynamics_models.sort(key=lambda e: (e[0], e[1]))
        self._dynamics_sequence = ModelSequence(m for _, _, m in self._dynamics_models)
        self._switching = [m for _, _, m in self._dynamics_models if _announces_switches(m)]
        if self._initialized:
            for inp in model.input_messages():
                inp.check()
            model.reset(self.time)

    @property
    def dynamics_models(self) -> list[Model]:
        return [m for _, _, m in self._dynamics_models]

    @property
    def switching_models(self) -> list[SwitchingModel]:
        """The dynamics-task models that announce switch times, in task order:
        every interval is split at them (see :meth:`propagate_to`)."""
        return list(self._switching)

    @property
    def time(self) -> float:
        return self.time_ns / NS_PER_S

    # -- subclass hooks ------------------------------------------------------
    def _config_initial(self, y_c: np.ndarray) -> None:
        """Fill the initial configuration block (n_yc,)."""

    def _config_manifold(self) -> tuple[list[int], list[int], list[int], list[int]]:
        """The configuration block's layout ``(eu_y, eu_t, rot_q, rot_v)``, indices
        within the block (see :class:`mbsim.integrators.Manifold`)."""
        return [], [], [], []

    def _config_names(self) -> list[str]:
        return []

    def _before_models(self, t: float) -> None:
        """Per evaluation, before the dynamics task: publish kinematics of ``self.y``."""

    def _after_models(self, t: float) -> float:
        """Per evaluation, after the dynamics task: fill ``self.ydot``'s configuration
        block; return ``sum(self.ydot)`` (the non-finite checksum)."""
        return float(self.ydot.sum())

    def _publish(self, t: float) -> None:
        """At a tick, after propagation: publish the outputs of the current state."""

    # -- lifecycle -------------------------------------------------------------
    def reset(self, t: float) -> None:
        for _, _, model in self._dynamics_models:
            for inp in model.input_messages():
                inp.check()
        self._bind_states()
        self._initialized = True
        for _, _, model in self._dynamics_models:
            model.reset(t)
        self._publish(t)

    def _bind_states(self) -> None:
        # The object's own states (e.g. a scene's integrated mass properties) come first.
        states = self.continuous_states + [
            s for _, _, m in self._dynamics_models for s in m.continuous_states]
        m = sum(s.size for s in states)
        self.y = np.zeros(self.n_yc + m)
        self.ydot = np.zeros(self.n_tc + m)
        self._config_initial(self.y[: self.n_yc])
        self.diffusion = np.zeros(sum(s.size * s.noise for s in states))
        self._noisy, w, g = [], 0, 0
        i, j = self.n_yc, self.n_tc
        for s in states:
            diffusion = None
            if s.noise:
                block = s.size * s.noise
                diffusion = self.diffusion[g : g + block].reshape(s.shape + (s.noise,))
                self._noisy.append((j, s.size, w, s.noise, g))
                w += s.noise
                g += block
            s._bind(self.y[i : i + s.size].reshape(s.shape),
                    self.ydot[j : j + s.size].reshape(s.shape), diffusion)
            i += s.size
            j += s.size
        self._states = states
        self.n_w = w
        if w and not getattr(self.integrator, "stochastic", False):
            noisy = [s.label for s in states if s.noise]
            raise ConfigurationError(
                f"{self.name}: the states {', '.join(noisy)} are stochastic (noise > 0), but "
                f"{type(self.integrator).__name__} integrates ordinary differential equations "
                f"and would drop their diffusion; integrate with "
                f"mbsim.integrators.EulerMaruyama")
        self._y_prop = self.y.copy()
        bump_wiring()  # compiled updates address the old state vectors: rebuild them
        self.n_y, self.n_t = len(self.y), len(self.ydot)
        # Model-owned states are Euclidean, after the configuration block.
        eu_y, eu_t, rot_q, rot_v = self._config_manifold()
        self.manifold = Manifold.of(
            self.n_y, self.n_t, list(eu_y) + list(range(self.n_yc, self.n_y)),
            list(eu_t) + list(range(self.n_tc, self.n_t)), rot_q, rot_v)

    def update(self, t: float) -> None:
        # Propagation happens in propagate_to, called by the simulation at every
        # tick of every task; nothing is left to do at this object's own ticks.
        pass

    def compiled_update(self) -> CompiledUpdate:
        """Nothing to do at a tick (see update), compiled as such."""
        return CompiledUpdate(OP_NOTHING, self)

    def propagate_to(self, t_ns: int) -> None:
        """Integrate from the current time to ``t_ns`` (integer ns) and publish.

        When dynamics-task models announce switch times (:class:`mbsim.model.Model`,
        item 7), the interval is integrated in segments between them, each on its
        own (fixed-step methods take equal substeps of at most ``max_step`` in each
        segment), so that no step straddles a switch."""
        if t_ns == self.time_ns:
            return
        if t_ns < self.time_ns:
            raise ConfigurationError(f"{self.name}: cannot propagate backwards to {t_ns} ns")
        self._begin_interval()
        y = self._y_prop
        y[:] = self.y
        t0, t1 = self.time_ns / NS_PER_S, t_ns / NS_PER_S
        try:
            # What the stages write is theirs, not the accepted state's (recorders
            # in no task skip it), whichever path evaluates them.
            with in_trial_stage():
                if self._switching:
                    self._propagate_segments(t0, t1, y)
                else:
                    self.integrator.propagate(self, t0, t1, y)
        except IntegrationError as exc:
            exc.args = (f"{self.name}: {exc.args[0]}",)
            raise
        self.y[:] = y
        self.time_ns = t_ns
        self.publish_state()

    def publish_state(self) -> None:
        """Publish the outputs of the current state, as the end of :meth:`propagate_to`
        does (again, for a propagation made as a trial: :mod:`mbsim.events`)."""
        t = self.time_ns / NS_PER_S
        self._publish(t)
        # Re-run the dynamics task at the accepted state, so that its outputs at a
        # tick belong to that state and not to the integrator's last trial stage
        # (Basilisk's "extra EoM call").
        self._dynamics_sequence.run(t)

    def start(self, t: float) -> None:
        """The dynamics task at the initial state, before the first tick's tasks
        (``Simulation.initialize``): its outputs (a controller's command, a
        thruster's force) exist when flight software and recorders first read
        them. Its models' inputs must be written by then."""
        try:
            self._dynamics_sequence.run(t)
        except NotWrittenError as exc:
            exc.args = (f"{exc.args[0]}. The dynamics task of {self.name} runs at the initial "
                        f"state before the t = {t:g} s tasks: write that message before the "
                        "run (msg.write(None, 0.0, ...)) to give it its initial value",)
            raise

    def _propagate_segments(self, t0: float, t1: float, y: np.ndarray) -> None:
        """Integrate ``y`` in place from ``t0`` to ``t1`` (s) in segments ending at
        the switch times of ``self._switching``, each bracketed by their segment
        hooks. A switch within SWITCH_TIME_TOLERANCE of ``t1`` is taken at ``t1``
        (the models do not announce one that close to a segment's start)."""
        t_a = t0
        while t_a < t1:
            t_b = t1
            for model in self._switching:
                t_s = model.next_switch_time(t_a)
                if not t_s > t_a + SWITCH_TIME_TOLERANCE:  # also NaN
                    raise ConfigurationError(
                        f"{model.name}.next_switch_time({t_a!r}) returned {t_s!r}; it must "
                        f"return a time later than t + {SWITCH_TIME_TOLERANCE} s, or inf "
                        "(mbsim.model.Model, item 7)")
                if t_s < t_b - SWITCH_TIME_TOLERANCE:
                    t_b = t_s
            for model in self._switching:
                model.begin_segment(t_a, t_b)
            try:
                self.integrator.propagate(self, t_a, t_b, y)
            finally:
                for model in self._switching:
                    model.end_segment()
            t_a = t_b

    def _begin_interval(self) -> None:
        """Hook run once per interval before integration (rewiring checks)."""

    # -- the OdeSystem protocol used by integrators ---------------------------------
    def event_error(self, y0: np.ndarray, y1: np.ndarray, scale: np.ndarray) -> float:
        """Events inside a step from ``y0`` to ``y1`` (e.g. a joint reaching its
        stop), in units of the integrator's tolerance ``scale`` (n_t,); > 1
        makes an adaptive integrator retry with a shorter step. 0: none."""
        return 0.0

    def diffusion_increment(self, dW: np.ndarray, out: np.ndarray) -> None:
        """``out`` (n_t,) = G dW: the tangent increment of the Wiener increments
        ``dW`` (n_w,) through the diffusions of the last evaluation (zero outside
        the stochastic states)."""
        out[:] = 0.0
        for j, size, w, k, g in self._noisy:
            out[j : j + size] = self.diffusion[g : g + size * k].reshape(size, k) @ dW[w : w + k]

    def accept_step(self, t: float, y: np.ndarray, h: float) -> None:
        """An accepted step of size ``h`` ended at ``(t, y)``; subclasses may
        project ``y`` in place onto their constraints."""

    def derivative(self, t: float, y: np.ndarray) -> np.ndarray:
        """dy/dt at ``(t, y)``; returns the reused buffer ``self.ydot`` (n_t,)."""
        self.y[:] = y
        self._before_models(t)
        self._dynamics_sequence.run(t)
        # One sum instead of np.isfinite(...).all(): a NaN or inf anywhere makes
        # it non-finite. The rare false alarm (a finite overflow) is cleared by
        # the diagnosis, which checks element by element.
        if not math.isfinite(self._after_models(t)):
            self._diagnose_non_finite(t, y)
        return self.ydot

    # -- where the work runs ----------------------------------------------------
    def describe(self) -> list[str]:
        """Where its evaluation and its dynamics-task models run (compiled or
        Python, and why): lines of ``Simulation.describe``."""
        lines = [f"{self.name} ({type(self).__name__}, integrator "
                 f"{type(self.integrator).__name__}):"]
        for model, where, reason in self._dynamics_sequence.placements():
            lines.append(f"  dynamics task: [{where}] {model.name}"
                         + (f": {reason}" if reason else ""))
        if self._switching:
            lines.append("  intervals: split at the switch times of "
                         + ", ".join(m.name for m in self._switching)
                         + " (next_switch_time), each segment integrated on its own")
        return lines

    def slow_paths(self) -> list[str]:
        """Library code of this object that runs Python arithmetic where mbsim has
        a compiled path, each with its reason (warned of at ``Simulation.run``)."""
        return [f"{model.name} (dynamics task of {self.name}) runs in Python: {reason}"
                for model, reason in self._dynamics_sequence.fallbacks()]

    def state_names(self) -> list[str]:
        """A name for every component of ``y`` (n_y,), in error messages and
        checkpoints: the configuration's, then ``<model>.<state>`` (``[i]`` per
        element of a state with several) for the model-owned states."""
        return self._config_names_y() + self.tangent_names()[self.n_tc :]

    def tangent_names(self) -> list[str]:
        """A name for every component of ``ydot`` (n_t,), as :meth:`state_names`
        (the integrators' error messages name the worst one)."""
        names = self._config_names()
        for s in self._states:
            if s.size == 1:
                names.append(s.label)
            else:
                names.extend(f"{s.label}[{i}]" for i in range(s.size))
        return names

    # -- non-finite diagnosis --------------------------------------------------
    def _diagnose_non_finite(self, t: float, y: np.ndarray) -> None:
        """Re-run the evaluation at ``(t, y)`` step by step and raise NonFiniteError
        naming the first place a non-finite value appears: the state itself, the
        kinematics outputs, a message read by a dynamics model or by this object
        (written elsewhere, e.g. by flight software), a dynamics model's outputs or
        state derivatives, or the forward dynamics. Returns if nothing is non-finite
        (a finite overflow of the checksum in ``derivative``)."""
        names = self.tangent_names()
        state_names = self.state_names()
        bad_y = [state_names[i] for i in np.flatnonzero(~np.isfinite(y))]
        if bad_y:
            raise NonFiniteError(
                f"{self.name}: the state became non-finite at t = {t:.9g} s in "
                f"{', '.join(bad_y[:8])}. The integrator's step is unstable for this "
                f"system: reduce the step or use an adaptive integrator.",
                time=t, model=self.name)
        self.y[:] = y
        self._before_models(t)
        culprit = self._non_finite_outputs(self, "kinematics outputs")
        message = None
        for _, _, model in self._dynamics_models:
            if culprit:
                break
            # An input already non-finite before the model runs was written outside
            # the dynamics task (flight software, a script): blame that message.
            message, culprit = self._non_finite_inputs(model)
            if culprit:
                break
            model.update(t)
            culprit = self._non_finite_outputs(model, f"model {model.name!r}")
            if not culprit:
                bad = [s.label for s in model.continuous_states
                       if not np.all(np.isfinite(s.derivative))]
                culprit = f"model {model.name!r} state derivative {', '.join(bad)}" if bad else ""
        if not culprit:
            message, culprit = self._non_finite_inputs(self)
        if not culprit:
            self._after_models(t)
            bad_dy = [names[i] for i in np.flatnonzero(~np.isfinite(self.ydot))]
            if not bad_dy:
                return  # a finite overflow of the checksum, not a non-finite value
            culprit = f"the forward dynamics ({', '.join(bad_dy[:8])})"
        raise NonFiniteError(
            f"{self.name}: non-finite value at t = {t:.9g} s, first produced by {culprit}. "
            f"State: {self._state_summary(y)}", time=t, model=self.name, message=message)

    @staticmethod
    def _non_finite_inputs(model: Model) -> tuple[Any, str]:
        """The first message read by ``model`` that holds a non-finite value, and a description."""
        for inp in model.input_messages():
            src = inp.source
            if src is None:
                continue
            bad = [f"{src.name}.{f.name}" for f in src.fields
                   if not np.all(np.isfinite(src.payload._arrays[f.name]))]
            if bad:
                return src, (f"message {src.name!r} (read by {inp.label}, written at "
                             f"t = {src.time:.9g} s): {', '.join(bad)}")
        return None, ""

    def _config_names_y(self) -> list[str]:
        """Names of the configuration coordinates (n_yc,)."""
        return [f"y[{i}]" for i in range(self.n_yc)]

    @staticmethod
    def _non_finite_outputs(model: Model, label: str) -> str:
        bad = []
        for msg in model.output_messages():
            for f in msg.fields:
                if not np.all(np.isfinite(msg.payload._arrays[f.name])):
                    bad.append(f"{msg.name}.{f.name}")
        return f"{label}: {', '.join(bad)}" if bad else ""

    def _state_summary(self, y: np.ndarray) -> str:
        names = self.state_names()
        parts = [f"{n}={v:.6g}" for n, v in zip(names, y)]
        return ", ".join(parts[:40]) + (" ..." if len(parts) > 40 else "")

    # -- checkpoints ---------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {"time_ns": self.time_ns, "y": self.y.copy(),
                "integrator": self.integrator.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if len(state["y"]) != len(self.y):
            raise ConfigurationError(
                f"{self.name}: checkpoint has {len(state['y'])} states, this object {len(self.y)}")
        self.time_ns = int(state["time_ns"])
        self.y[:] = state["y"]
        self.integrator.load_state_dict(state["integrator"])
        # No publish here: the checkpoint restores the output messages themselves,
        # and a publish would add a write the uninterrupted run never made.
