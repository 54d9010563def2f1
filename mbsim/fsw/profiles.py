"""Reference trajectories: point-to-point profiles, table interpolation, and their models.

Profiles are pure functions of time (s); their ``position``, ``velocity`` and
``acceleration`` accept a float (returning a float) or an array of times
(returning an array of the same shape). Before ``t_start`` a profile holds
``initial``; from ``t_end`` on it holds ``final`` with zero rate, exactly.

The models (:class:`ProfileInterpolator`, :class:`TableInterpolator`) depend
only on the time they are called with, so they can run in a fixed-rate task
or in a dynamics task (the paper's Listing 3 puts them there, ahead of the
PID controller, so the reference is exact at every integrator substep).
"""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from mbsim.arena import ArenaSlot
from mbsim.compiled.interpreter import (
    OP_CUBIC,
    OP_JOINT_MOTION,
    OP_TRAPEZOID,
    profile_value,
    profile_values,
)
from mbsim.compiled.planner import CompiledUpdate, PythonOnly
from mbsim.errors import ConfigurationError
from mbsim.fsw import _checks
from mbsim.fsw.messages import ArrayMsg
from mbsim.messages import Message, PrescribedJointMotionMsg, ScalarJointStateMsg
from mbsim.model import SWITCH_TIME_TOLERANCE, Model

__all__ = [
    "CubicProfile",
    "JointMotionProfile",
    "Profile",
    "ProfileInterpolator",
    "TableInterpolator",
    "TrapezoidalProfile",
    "generate_profiles",
]


class Profile(ABC):
    """A scalar point-to-point trajectory from ``initial`` to ``final``.

    Subclasses set ``initial``, ``final``, ``t_start`` and ``duration`` and
    implement the evaluation for scalars and arrays of time.
    """

    initial: float
    final: float
    t_start: float
    duration: float

    @property
    def t_end(self) -> float:
        """The time (s) the profile reaches ``final``: ``t_start + duration``."""
        return self.t_start + self.duration

    def evaluate(self, t: ArrayLike, derivative: int = 0) -> float | np.ndarray:
        """Position (0), velocity (1) or acceleration (2) at ``t`` (s)."""
        if derivative not in (0, 1, 2):
            raise ValueError(f"derivative must be 0, 1 or 2, got {derivative!r}")
        times = np.asarray(t, dtype=float)
        if times.ndim == 0:
            return self._scalar(float(times), derivative)
        return self._array(times, derivative)

    def position(self, t: ArrayLike) -> float | np.ndarray:
        """Position at ``t`` (s); unit of ``initial``."""
        return self.evaluate(t, 0)

    def velocity(self, t: ArrayLike) -> float | np.ndarray:
        """Rate at ``t`` (s); unit of ``initial`` per second."""
        return self.evaluate(t, 1)

    def acceleration(self, t: ArrayLike) -> float | np.ndarray:
        """Second derivative at ``t`` (s); unit of ``initial`` per second squared."""
        return self.evaluate(t, 2)

    @property
    def switch_times(self) -> tuple[float, ...]:
        """Times (s) at which the acceleration jumps; none for a user's subclass
        unless it lists them and evaluates on pieces (:meth:`_on_piece`)."""
        return ()

    @abstractmethod
    def _scalar(self, t: float, derivative: int) -> float:
        """The evaluation for one time (the per-substep path: no numpy)."""

    def _on_piece(self, t: float, derivative: int, t_piece: float) -> float:
        """The evaluation at ``t`` (s) of the piece between switch times that
        contains ``t_piece`` (s): what a segment's end sees (Model item 7)."""
        return self._scalar(t, derivative)

    @abstractmethod
    def _array(self, t: np.ndarray, derivative: int) -> np.ndarray:
        """The evaluation for an array of times."""


class _KernelProfile(Profile):
    """A library profile: evaluated by its kernel of :mod:`mbsim.compiled.interpreter`
    alone, for one time, for an array of times and in a compiled program.

    Subclasses set ``_op`` and, once constructed (the profile does not change
    after), ``_params``: the kernel's parameters.
    """

    _op: int
    _params: np.ndarray

    def _scalar(self, t: float, derivative: int) -> float:
        return profile_value(self._op, self._params, derivative, t, t)

    def _on_piece(self, t: float, derivative: int, t_piece: float) -> float:
        return profile_value(self._op, self._params, derivative, t, t_piece)

    def _array(self, t: np.ndarray, derivative: int) -> np.ndarray:
        times = np.ascontiguousarray(t, dtype=float)
        out = np.empty(times.shape)
        profile_values(self._op, self._params, derivative, times.reshape(-1), out.reshape(-1))
        return out

    def _kernel(self) -> tuple[int, np.ndarray]:
        """Opcode and parameters of this profile's compiled evaluation."""
        return self._op, self._params


class TrapezoidalProfile(_KernelProfile):
    r"""Trapezoidal velocity profile: constant acceleration, coast, constant deceleration.

    With ``d = |final - initial|``, ``v = v_max``, ``a = a_max``:

    * trapezoid (``d >= v^2/a``): accelerate for ``v/a``, coast at ``v`` for
      ``d/v - v/a``, decelerate for ``v/a``; ``duration = d/v + v/a``;
    * triangle (``d < v^2/a``, v_max not reached): accelerate for
      ``sqrt(d/a)`` up to ``v_peak = sqrt(a d)``, then decelerate;
      ``duration = 2 sqrt(d/a)``.

    The deceleration phase is written from the end, ``final - 1/2 a (t_end - t)^2``,
    so the profile lands on ``final`` with zero rate at ``t_end`` without rounding.

    Args:
        initial, final: End points (rad or m).
        v_max: Largest rate (> 0; rad/s or m/s).
        a_max: Acceleration and deceleration magnitude (> 0; rad/s^2 or m/s^2).
        t_start: Start time (s).
    """

    def __init__(self, initial: float, final: float, v_max: float, a_max: float,
                 t_start: float = 0.0) -> None:
        owner = type(self).__name__
        self.initial = _checks.scalar(owner, "initial", initial)
        self.final = _checks.scalar(owner, "final", final)
        self.v_max = _checks.scalar(owner, "v_max", v_max, positive=True)
        self.a_max = _checks.scalar(owner, "a_max", a_max, positive=True)
        self.t_start = _checks.scalar(owner, "t_start", t_start)
        d = abs(self.final - self.initial)
        self.distance = d
        self._sign = 1.0 if self.final >= self.initial else -1.0
        self.triangular = d < self.v_max**2 / self.a_max
        if self.triangular:
            self.t_accel = math.sqrt(d / self.a_max)
            self.v_peak = self.a_max * self.t_accel
            self.duration = 2.0 * self.t_accel
        else:
            self.t_accel = self.v_max / self.a_max
            self.v_peak = self.v_max
            self.duration = d / self.v_max + self.v_max / self.a_max
        self._d_accel = 0.5 * self.a_max * self.t_accel**2
        self._t1 = self.t_start + self.t_accel       # end of acceleration
        self._t2 = self.t_end - self.t_accel         # start of deceleration
        self._op = OP_TRAPEZOID
        self._params = np.array([self.initial, self.final, self._sign, self.a_max, self.t_start,
                                 self.t_end, self._t1, self._t2, self._d_accel, self.v_peak])

    @property
    def switch_times(self) -> tuple[float, ...]:
        """The start, the ends of acceleration and coast, and the end (s)."""
        return tuple(sorted({self.t_start, self._t1, self._t2, self.t_end}))


class CubicProfile(_KernelProfile):
    r"""Cubic polynomial from rest to rest over ``duration`` (s).

    With ``s = (t - t_start) / T`` and ``d = final - initial``::

        x(t) = initial + d (3 s^2 - 2 s^3),   x' = 6 d s (1 - s) / T,   x'' = 6 d (1 - 2 s) / T^2

    Args:
        initial, final: End points (rad or m).
        duration: T > 0 (s).
        t_start: Start time (s).
    """

    def __init__(self, initial: float, final: float, duration: float, t_start: float = 0.0
                 ) -> None:
        owner = type(self).__name__
        self.initial = _checks.scalar(owner, "initial", initial)
        self.final = _checks.scalar(owner, "final", final)
        self.duration = _checks.scalar(owner, "duration", duration, positive=True)
        self.t_start = _checks.scalar(owner, "t_start", t_start)
        self._op = OP_CUBIC
        self._params = np.array([self.initial, self.final, self.t_start, self.duration])

    @property
    def switch_times(self) -> tuple[float, ...]:
        """The start and the end (s), where the acceleration jumps."""
        return (self.t_start, self.t_end)


def _library_kernel(profile: Profile) -> tuple[int, np.ndarray] | PythonOnly:
    """Opcode and parameters of a library profile's kernel; a user's Profile
    subclass has none (its model then runs in Python, saying why)."""
    # (Both are _KernelProfile: isinstance only tells the type checker so.)
    if (type(profile) not in (TrapezoidalProfile, CubicProfile)
            or not isinstance(profile, _KernelProfile)):
        return PythonOnly(f"its profile is a {type(profile).__name__}; only "
                          "TrapezoidalProfile and CubicProfile have kernels")
    return profile._kernel()


class ProfileInterpolator(Model):
    """Publishes a profile's position (``derivative=0``) or rate (1) at each update.

    The paper's ``positionInterpolator`` / ``velocityInterpolator``.

    Output:
        interpolated_out_msg (ScalarJointStateMsg): ``state`` = the profile's
            value (rad or m; per second for the rate) at the update time. Also
            written at reset.
    """

    def __init__(self, profile: Profile, derivative: int = 0, name: str | None = None) -> None:
        super().__init__(name)
        if not isinstance(profile, Profile):
            raise ConfigurationError(
                f"{self.name}: profile must be a Profile, got {type(profile).__name__}")
        if derivative not in (0, 1, 2) or isinstance(derivative, bool):
            raise ConfigurationError(
                f"{self.name}: derivative must be 0, 1 or 2, got {derivative!r}")
        self.profile = profile
        self.derivative = int(derivative)
        self.interpolated_out_msg = ScalarJointStateMsg(f"{self.name}.interpolated_out_msg")
        self._out = self.interpolated_out_msg.payload.state

    def reset(self, t: float) -> None:
        self.update(t)

    def update(self, t: float) -> None:
        self._out[()] = self.profile._scalar(t, self.derivative)
        self.interpolated_out_msg.stamp(t)

    def compiled_update(self) -> CompiledUpdate | PythonOnly:
        """The library's profiles; a user's Profile subclass runs in Python."""
        kernel = _library_kernel(self.profile)
        if isinstance(kernel, PythonOnly):
            return kernel
        op, params = kernel
        out = self.interpolated_out_msg
        cu = CompiledUpdate(op, self).int(self.derivative)
        return cu.field(out, "state").stamp(out).floats(params)


class JointMotionProfile(Model):
    """Publishes a profile's position, rate and acceleration: the motion of a
    prescribed joint (link ``motion_out_msg`` to the joint's
    ``prescribed_motion_in_msg``).

    Run it in the scene's dynamics task (``scene.add_model_to_dynamics_task``):
    the message is then written at every evaluation, the profile's switch
    times (where its acceleration jumps) end integration segments
    (:class:`mbsim.model.Model`, item 7), and the joint follows the profile
    to round-off. In a fixed-rate task the joint follows the profile's motion
    at each tick continued at constant acceleration until the next.

    Output:
        motion_out_msg (PrescribedJointMotionMsg): ``state`` (rad or m),
            ``state_dot`` (per second) and ``state_ddot`` (per second squared)
            of the profile at the update time. Also written at reset.
    """

    def __init__(self, profile: Profile, name: str | None = None) -> None:
        super().__init__(name)
        if not isinstance(profile, Profile):
            raise ConfigurationError(
                f"{self.name}: profile must be a Profile, got {type(profile).__name__}")
        self.profile = profile
        self.motion_out_msg = PrescribedJointMotionMsg(f"{self.name}.motion_out_msg")
        p = self.motion_out_msg.payload
        self._out = (p.state, p.state_dot, p.state_ddot)
        # Within a segment between switch times: a time inside it (s), whose
        # piece of the profile the segment's evaluations use; NaN outside.
        self._piece = ArenaSlot(1)

    def reset(self, t: float) -> None:
        self._piece.values[0] = math.nan
        self.update(t)

    def update(self, t: float) -> None:
        t_piece = float(self._piece.values[0])
        if math.isnan(t_piece):
            t_piece = t
        for derivative, out in enumerate(self._out):
            out[()] = self.profile._on_piece(t, derivative, t_piece)
        self.motion_out_msg.stamp(t)

    def next_switch_time(self, t: float) -> float:
        """The profile's first switch time (s) later than t + SWITCH_TIME_TOLERANCE, or inf."""
        t_late = t + SWITCH_TIME_TOLERANCE
        return next((t_s for t_s in self.profile.switch_times if t_s > t_late), math.inf)

    def begin_segment(self, t_a: float, t_b: float) -> None:
        """Evaluate the profile's piece between t_a and t_b (s) until end_segment()."""
        self._piece.values[0] = 0.5 * (t_a + t_b)

    def end_segment(self) -> None:
        self._piece.values[0] = math.nan

    def compiled_update(self) -> CompiledUpdate | PythonOnly:
        """The library's profiles; a user's Profile subclass runs in Python."""
        kernel = _library_kernel(self.profile)
        if isinstance(kernel, PythonOnly):
            return kernel
        op, params = kernel
        out = self.motion_out_msg
        cu = CompiledUpdate(OP_JOINT_MOTION, self).int(op).field(out, "state").stamp(out)
        return cu.slot(self._piece).floats(params)


def generate_profiles(initial_point: float, final_point: float, v_max: float, a_max: float,
                      time_offset: float = 0.0, name: str | None = None
                      ) -> tuple[ProfileInterpolator, ProfileInterpolator]:
    """Position and velocity interpolators of one trapezoidal profile (the paper's Listing 3).

    Unlike the paper's helper, which samples the profile at 100 points and
    interpolates linearly between them, the models evaluate the profile
    exactly. ``time_offset`` is the start time in seconds (the paper's is in ns).

    Returns:
        (position_interpolator, velocity_interpolator)
    """
    profile = TrapezoidalProfile(initial_point, final_point, v_max, a_max, t_start=time_offset)
    prefix = f"{name}." if name else ""
    return (ProfileInterpolator(profile, 0, name=f"{prefix}position_interpolator"),
            ProfileInterpolator(profile, 1, name=f"{prefix}velocity_interpolator"))


class TableInterpolator(Model):
    """Interpolates a table of values over time and publishes the value at each update.

    ``kind``:

    * ``'previous'``: zero-order hold, the value of the last time <= t;
    * ``'linear'``: piecewise linear, exact at the table times;
    * ``'spline'``: :class:`scipy.interpolate.CubicSpline` (not-a-knot).

    Outside ``[times[0], times[-1]]`` the first and last values are held.

    Args:
        times: (n,) strictly increasing times (s); n >= 1 (n >= 2 for 'spline').
        values: (n,) scalars, or (n, m) vectors.

    Output:
        interpolated_out_msg: ScalarJointStateMsg (``state``) for scalar
            values, ``ArrayMsg.of(m)`` (``values``) for vectors. Also written
            at reset.
    """

    def __init__(self, times: ArrayLike, values: ArrayLike,
                 kind: Literal["previous", "linear", "spline"] = "linear",
                 name: str | None = None) -> None:
        super().__init__(name)
        owner = self.name
        n = len(np.atleast_1d(np.asarray(times, dtype=object)))
        self.times = _checks.array(owner, "times", times, (n,))
        if n == 0:
            raise ConfigurationError(f"{owner}: times must hold at least one time")
        if np.any(np.diff(self.times) <= 0):
            raise ConfigurationError(f"{owner}: times must be strictly increasing")
        try:
            vshape = np.shape(values)
        except ValueError:  # ragged rows
            vshape = ()
        if len(vshape) not in (1, 2) or vshape[0] != n:
            raise ConfigurationError(
                f"{owner}: values must have shape ({n},) or ({n}, m) to match times, "
                f"got shape {vshape}")
        self.values = _checks.array(owner, "values", values, vshape)
        if kind not in ("previous", "linear", "spline"):
            raise ConfigurationError(
                f"{owner}: kind must be 'previous', 'linear' or 'spline', got {kind!r}")
        if kind == "spline" and n < 2:
            raise ConfigurationError(f"{owner}: kind='spline' needs at least 2 times, got {n}")
        self.kind = kind
        self._spline: Any = None
        if kind == "spline":
            from scipy.interpolate import CubicSpline

            self._spline = CubicSpline(self.times, self.values, axis=0)
        self._times_list = self.times.tolist()
        if self.values.ndim == 1:
            self.interpolated_out_msg: Message = ScalarJointStateMsg(
                f"{self.name}.interpolated_out_msg")
            self._out = self.interpolated_out_msg.payload.state
        else:
            self.interpolated_out_msg = ArrayMsg.of(self.values.shape[1])(
                f"{self.name}.interpolated_out_msg")
            self._out = self.interpolated_out_msg.payload.values

    def evaluate(self, t: ArrayLike) -> np.ndarray:
        """The interpolated value(s) at ``t`` (s): shape ``t.shape + values.shape[1:]``."""
        t = np.asarray(t, dtype=float)
        times, values = self.times, self.values
        tc = np.clip(t, times[0], times[-1])
        if self.kind == "spline":
            return self._spline(tc)
        i = np.searchsorted(times, tc, side="right") - 1
        if self.kind == "previous" or len(times) == 1:
            return values[np.maximum(i, 0)]
        i = np.clip(i, 0, len(times) - 2)
        w = (tc - times[i]) / (times[i + 1] - times[i])
        w = w.reshape(w.shape + (1,) * (values.ndim - 1))
        # (1 - w) a + w b is exact at both knots (w = 0 and w = 1).
        return (1.0 - w) * values[i] + w * values[i + 1]

    def _scalar_value(self, t: float) -> float:
        # Hot path for scalar tables (dynamics task): bisect on a list, no numpy.
        times = self._times_list
        tc = min(max(t, times[0]), times[-1])
        if self.kind == "spline":
            return float(self._spline(tc))
        i = max(bisect.bisect_right(times, tc) - 1, 0)
        if self.kind == "previous" or len(times) == 1:
            return float(self.values[i])
        i = min(i, len(times) - 2)
        w = (tc - times[i]) / (times[i + 1] - times[i])
        return (1.0 - w) * float(self.values[i]) + w * float(self.values[i + 1])

    def reset(self, t: float) -> None:
        self.update(t)

    def update(self, t: float) -> None:
        if self.values.ndim == 1:
            self._out[()] = self._scalar_value(t)
        else:
            self._out[:] = self.evaluate(t)
        self.interpolated_out_msg.stamp(t)
