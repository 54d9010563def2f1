"""Typed messages: the only way models talk to each other.

A message type is a subclass of :class:`Message` that lists its :class:`Field` s.
Every message owns one contiguous float64 slot ``[time, field values...]`` carved
out of the shared arena (:mod:`mbsim.arena`). Payload fields are numpy *views*
into that slot, so

* writing is a copy into preallocated memory (no allocation per call);
* a subscribed input's payload *is* the writer's payload (reading costs nothing);
* a model that reads or writes many messages of one type at once (gravity on
  256 bodies) gathers or scatters them with one fancy-index operation through
  :class:`MessageGroup`, instead of a Python loop over messages.

Ownership: a message is written by exactly one owner (a model, the scene, or a
script). Inputs (:class:`InMsg`) bind to a message with ``subscribe_to``.

Units are SI; every field documents its unit and frame. Frame naming follows the
monogram convention described in :mod:`mbsim.notation`.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, ClassVar, TypeAlias

import numpy as np

from mbsim.arena import _ARENA, ArenaSlot, bump_wiring, wiring_version
from mbsim.errors import (
    MessageError,
    NotWrittenError,
    UnlinkedInputError,
    unknown_field,
)
from mbsim.recorder import Recorder

__all__ = [
    "ActivationMsg",
    "ArenaSlot",
    "CenterOfMassStateMsg",
    "Field",
    "ForceAtSiteMsg",
    "FrameStateMsg",
    "InMsg",
    "InertialForceAtSiteMsg",
    "JointConstraintForceMsg",
    "MassPropertiesMsg",
    "MassPropertiesRateMsg",
    "Message",
    "MessageGroup",
    "Payload",
    "PrescribedJointMotionMsg",
    "Recorder",
    "ScalarJointStateMsg",
    "SingleActuatorMsg",
    "TorqueAtSiteMsg",
    "bump_wiring",
    "generalized_forces_msg_type",
    "mass_matrix_msg_type",
    "wiring_version",
]


@dataclass(frozen=True)
class Field:
    """One named numeric field of a message: shape, SI unit and frame."""

    name: str
    shape: tuple[int, ...] = ()
    unit: str = "-"
    frame: str = ""
    doc: str = ""
    default: float = 0.0

    @property
    def size(self) -> int:
        return math.prod(self.shape)


class Payload:
    """Field values of one message type, as attributes.

    Created stand-alone (``ScalarJointStateMsg.Payload(state=0.3)``) it holds its
    own arrays; obtained from a message (``msg.payload``) its arrays are views
    into the message's slot. Assigning an attribute copies into the existing
    array, so views stay valid; like ``Message.write`` it rejects a wrong shape
    or a non-finite value, naming the message (or the type) and the field.
    Writing into the arrays in place (``payload.state[...] = x``) is unchecked.
    """

    _fields: ClassVar[tuple[Field, ...]] = ()
    _msg_name: ClassVar[str] = "Message"
    __slots__ = ("_arrays", "_label")
    _arrays: dict[str, np.ndarray]
    _label: str

    def __init__(self, _arrays: dict[str, np.ndarray] | None = None, _label: str | None = None,
                 **values: Any):
        if _arrays is None:
            _arrays = {f.name: np.full(f.shape, f.default, dtype=float) for f in self._fields}
        object.__setattr__(self, "_arrays", _arrays)
        object.__setattr__(self, "_label", _label or f"{self._msg_name}.Payload")
        for name, value in values.items():
            setattr(self, name, value)

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self._arrays[name]
        except KeyError:
            raise AttributeError(unknown_field(self._msg_name, name, self._fields)) from None

    def __setattr__(self, name: str, value: Any) -> None:
        array = self._arrays.get(name)
        if array is None:
            raise AttributeError(unknown_field(self._msg_name, name, self._fields))
        what = f"{self._label}.{name}"
        value = _as_float_array(value, what)
        if value.shape != array.shape and not (value.size == array.size == 1):
            raise MessageError(f"{what}: expected shape {array.shape}, got {value.shape}")
        if not np.all(np.isfinite(value)):
            raise MessageError(f"{what}: non-finite value {value.tolist()}")
        array[...] = value.reshape(array.shape)

    def __repr__(self) -> str:
        body = ", ".join(f"{f.name}={self._arrays[f.name].tolist()}" for f in self._fields)
        return f"{self._msg_name}.Payload({body})"


#: :class:`Payload`, for annotations inside :class:`Message`, where the name
#: ``Payload`` is the message type's own payload class.
_AnyPayload: TypeAlias = Payload


def _as_float_array(value: Any, what: str) -> np.ndarray:
    """``value`` as a float64 array; MessageError naming ``what`` if it is not numeric."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise MessageError(f"{what}: expected numbers, got {value!r} ({exc})") from None


class Message:
    """A typed message: one writer, any number of subscribed inputs.

    Subclasses only declare ``fields``. ``time`` is the simulation time (s) of the
    last write; a message that was never written has ``time`` NaN.

    Args:
        name: Label used in error messages (defaults to the type name).
    """

    fields: ClassVar[tuple[Field, ...]] = ()
    Payload: ClassVar[type[Payload]]
    _size: ClassVar[int]
    _offsets: ClassVar[dict[str, int]]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        offsets, offset = {}, 1  # slot 0 holds the write time
        for f in cls.fields:
            offsets[f.name] = offset
            offset += f.size
        cls._offsets, cls._size = offsets, offset
        cls.Payload = type(f"{cls.__name__}Payload", (Payload,), {
            "_fields": cls.fields, "_msg_name": cls.__name__, "__slots__": ()})

    def __init__(self, name: str | None = None) -> None:
        self.name = name or type(self).__name__
        self._block_id, self._offset = _ARENA.allocate(self._size)
        block = _ARENA.blocks[self._block_id]
        self.buffer = block[self._offset : self._offset + self._size]
        arrays = {}
        for f in self.fields:
            start = self._offset + self._offsets[f.name]
            arrays[f.name] = block[start : start + f.size].reshape(f.shape)
            arrays[f.name][...] = f.default
        self.payload = self.Payload(arrays, self.name)
        self._recorders: list[Recorder] = []
        weakref.finalize(self, _ARENA.release, self._block_id, self._offset, self._size)

    # -- writing -------------------------------------------------------------
    def write(self, payload: _AnyPayload | None = None, time: float = 0.0,
              **values: Any) -> None:
        """Copy ``payload`` and/or keyword field values in, and stamp ``time`` (s).

        Shapes and finiteness are checked; the error names the message and field.
        Everything is checked before anything is copied, so a rejected write
        leaves the message as it was.
        """
        try:
            finite_time = math.isfinite(time)
        except TypeError:
            finite_time = False
        if not finite_time:
            raise MessageError(f"{self.name}: write time must be a finite number of seconds, "
                               f"got {time!r}")
        checked = []
        if payload is not None:
            if not isinstance(payload, self.Payload):
                raise MessageError(
                    f"{self.name}: cannot write a {type(payload).__name__} into a "
                    f"{type(self).__name__} (expected {self.Payload.__name__})")
            for f in self.fields:
                checked.append((f, self._checked_value(f, payload._arrays[f.name])))
        for key, value in values.items():
            f = self._field(key)
            checked.append((f, self._checked_value(f, value)))
        arrays = self.payload._arrays
        for f, value in checked:
            arrays[f.name][...] = value
        self.stamp(time)

    def _field(self, key: str) -> Field:
        for f in self.fields:
            if f.name == key:
                return f
        raise MessageError(unknown_field(self.name, key, self.fields))

    def _checked_value(self, f: Field, value: Any) -> np.ndarray:
        value = _as_float_array(value, f"{self.name}.{f.name}")
        if value.shape != f.shape and not (value.size == f.size == 1):
            raise MessageError(
                f"{self.name}.{f.name}: expected shape {f.shape} ({f.unit}), got {value.shape}")
        if not np.all(np.isfinite(value)):
            raise MessageError(f"{self.name}.{f.name}: non-finite value {value.tolist()}")
        return value.reshape(f.shape)

    def stamp(self, time: float) -> None:
        """Mark the message written at ``time`` (s) after filling ``payload`` in place.

        The fast path for models on the per-evaluation path: no checks here; the
        simulation's non-finite guard catches bad values at the end of the
        evaluation and names the model.
        """
        self.buffer[0] = time
        if self._recorders:
            for rec in self._recorders:
                rec._on_write(self)

    @property
    def time(self) -> float:
        """Time (s) of the last write; NaN if never written."""
        return float(self.buffer[0])

    def is_written(self) -> bool:
        return not math.isnan(self.buffer[0])

    def read(self) -> _AnyPayload:
        """The payload (views into this message's slot)."""
        return self.payload

    def recorder(self, max_samples: int | None = None) -> Recorder:
        """A recorder of this message.

        On its own it records every write. Added to a task
        (``sim.add_model_to_task(task, rec)``) it samples at the task's rate instead.
        """
        return Recorder(self, max_samples=max_samples)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} t={self.time}>"


class InMsg:
    """A model's input: binds to a :class:`Message` of one type.

    Args:
        msg_type: The accepted message type.
        owner: The model owning the input (for error messages).
        name: The input's attribute name, e.g. ``"state_in_msg"``.
        optional: If True, an unlinked input reads ``default`` instead of raising.
        default: Field values read while unlinked (optional inputs only); fields
            not given take the type's defaults.
        hint: The other way out of a required input left unlinked, appended to
            the error of :meth:`check` (e.g. ``"or, if ..., call x()"``).
    """

    __slots__ = ("msg_type", "owner", "name", "optional", "hint", "_source", "_default",
                 "_checked", "__weakref__")

    def __init__(self, msg_type: type[Message], owner: Any = None, name: str = "in_msg",
                 optional: bool = False, default: dict[str, Any] | None = None,
                 hint: str = "") -> None:
        self.msg_type = msg_type
        self.owner = owner
        self.name = name
        self.optional = optional
        self.hint = hint
        self._source: Message | None = None
        self._default: Message | None = None
        if optional:
            self._default = msg_type(name=f"default of {self.label}")
            self._default.write(None, 0.0, **(default or {}))
        elif default:
            raise ValueError(f"{self.label}: only optional inputs take a default")
        self._checked = False

    @property
    def label(self) -> str:
        owner = getattr(self.owner, "name", None) or type(self.owner).__name__
        return f"{owner}.{self.name}" if self.owner is not None else self.name

    def subscribe_to(self, msg: Message) -> None:
        """Read ``msg`` from now on. Relinking replaces the previous source."""
        if not isinstance(msg, Message):
            raise TypeError(
                f"{self.label}.subscribe_to expects a message, got {type(msg).__name__}")
        if not isinstance(msg, self.msg_type):
            raise MessageError(
                f"{self.label} takes a {self.msg_type.__name__}, "
                f"cannot subscribe it to {msg.name!r} ({type(msg).__name__})")
        self._source = msg
        self._checked = False
        bump_wiring()

    def unsubscribe(self) -> None:
        """Unlink; an optional input reads its default again."""
        self._source = None
        self._checked = False
        bump_wiring()

    def is_linked(self) -> bool:
        return self._source is not None

    @property
    def source(self) -> Message | None:
        """The linked message, its default when optional and unlinked, else None."""
        return self._source if self._source is not None else self._default

    def check(self) -> None:
        """Raise if the input cannot be read: unlinked and required."""
        if self._source is None and not self.optional:
            raise UnlinkedInputError(
                f"input {self.label} ({self.msg_type.__name__}) is not linked: call "
                f"{self.name}.subscribe_to(<a {self.msg_type.__name__}>) before initialize()"
                + (f", {self.hint}" if self.hint else ""))

    def require_written(self) -> None:
        """Raise if the input is unlinked (and required) or its message was never written."""
        self._written_source()

    def _written_source(self) -> Message:
        """:attr:`source`, checked as :meth:`require_written` describes."""
        self.check()
        src = self.source
        if src is None:  # check() raised already: a required input that is not linked
            raise UnlinkedInputError(f"input {self.label} is not linked")
        if not src.is_written():
            raise NotWrittenError(
                f"input {self.label} reads {src.name!r}, which was never written: "
                f"its writer must run before {self.label.split('.')[0]} "
                f"(give the writer a higher priority or write the message first)")
        return src

    def read(self) -> Payload:
        """The linked message's payload (views; copy if you keep values)."""
        if self._checked:
            if self._source is not None:
                return self._source.payload
            if self._default is None:  # _checked: linked, or optional with a default
                raise UnlinkedInputError(f"input {self.label} is not linked")
            return self._default.payload
        src = self._written_source()
        self._checked = True
        return src.payload

    def __repr__(self) -> str:
        src = self._source.name if self._source is not None else None
        return f"<InMsg {self.label} -> {src}>"


class MessageGroup:
    """Vectorised access to one field of many messages of the same type.

    ``gather()`` returns an ``(n, *field.shape)`` array with the field of every
    message (``field="*"``: all fields flattened, ``(n, size)``);
    ``scatter(values, time)`` writes such an array back and stamps the messages.
    Both are one numpy fancy-index operation per arena block (in practice one
    block), so models acting on many bodies avoid Python loops.

    The group resolves the messages once; build it at ``reset`` (after wiring),
    or call :meth:`rebind` when links change.
    """

    def __init__(self, field: str, messages: Iterable[Message | InMsg] = ()) -> None:
        self.field = field
        self._items = list(messages)
        self.rebind()

    def rebind(self) -> None:
        sources = [m.source if isinstance(m, InMsg) else m for m in self._items]
        msgs = [m for m in sources if m is not None]
        if len(msgs) != len(sources):
            bad = [m.label for m in self._items if isinstance(m, InMsg) and m.source is None]
            raise UnlinkedInputError(f"unlinked inputs: {', '.join(bad)}")
        self.messages = msgs
        n = len(msgs)
        #: (block, rows, element indices, time indices, first-element indices) per block
        self._plans: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
        self._shape: tuple[int, ...]
        if n == 0:
            self._shape = (0,)
            self._plans = []
            self.out = np.zeros((0,))
            return
        if self.field == "*":  # every field, in declaration order, flattened
            size, first = msgs[0]._size - 1, 1
            self._shape = (n, size)
        else:
            f = msgs[0]._field(self.field)
            size, first = f.size, msgs[0]._offsets[self.field]
            self._shape = (n, *f.shape)
        if any(type(m) is not type(msgs[0]) for m in msgs):
            raise MessageError(f"MessageGroup({self.field!r}) needs messages of one type")
        by_block: dict[int, list[int]] = {}
        for i, m in enumerate(msgs):
            by_block.setdefault(m._block_id, []).append(i)
        self._plans = []
        for block_id, rows in by_block.items():
            rows_a = np.asarray(rows)
            starts = np.array([msgs[i]._offset + first for i in rows])
            idx = (starts[:, None] + np.arange(size)[None, :]).ravel()
            times = np.array([msgs[i]._offset for i in rows])
            self._plans.append((_ARENA.blocks[block_id], rows_a, idx, times, starts))
        self._single = len(self._plans) == 1 and len(self._plans[0][1]) == n
        self.out = np.zeros(self._shape)
        self._recorded = [m for m in msgs if m._recorders]

    def gather(self) -> np.ndarray:
        """The field of every message, shape ``(n, *field.shape)`` (a reused array)."""
        if self._single:
            block, _, idx, _, _ = self._plans[0]
            np.take(block, idx, out=self.out.reshape(-1))
            return self.out
        flat = self.out.reshape(self._shape[0], -1)
        for block, rows, idx, _, _ in self._plans:
            flat[rows] = block[idx].reshape(len(rows), -1)
        return self.out

    def scatter(self, values: np.ndarray, time: float) -> None:
        """Write ``values`` (shape ``(n, *field.shape)``) into the messages at ``time``."""
        if self._single:
            block, _, idx, times, _ = self._plans[0]
            block[idx] = values.reshape(-1)
            block[times] = time
        else:
            flat = np.reshape(values, (self._shape[0], -1))
            for block, rows, idx, times, _ in self._plans:
                block[idx] = flat[rows].reshape(-1)
                block[times] = time
        self.notify_recorders()

    def notify_recorders(self) -> None:
        """Tell the recorders of the group's messages that they were written."""
        for m in self._recorded:
            for rec in m._recorders:
                rec._on_write(m)

    @property
    def size(self) -> int:
        """Floats per message in the group's field."""
        return int(np.prod(self._shape[1:], dtype=int))

    def times(self) -> np.ndarray:
        """Write times of the messages (s), NaN where never written."""
        return np.array([m.time for m in self.messages])


class KernelSlots:
    """The slots of several message groups, addressed in one float64 array by
    compiled kernels (``mbsim.compiled.scene_kernels``).

    Element k of message i of group ``g`` is ``array[starts[g][i] + k]``, its
    write time ``array[times[g][i]]``. In practice every message lives in one
    arena block and ``array`` *is* that block: kernels read and write the
    messages themselves, with no copy. When the groups span several blocks
    (more than one arena block of messages exists), ``array`` is a
    private staging array instead: :meth:`pull` copies the ``inputs`` in before
    a kernel runs, :meth:`push` copies the ``outputs`` out after it. Either way
    :meth:`push` notifies the outputs' recorders.

    Args:
        inputs: Groups the kernels read, by name.
        outputs: Groups the kernels write, by name.
    """

    def __init__(self, inputs: dict[str, MessageGroup], outputs: dict[str, MessageGroup]) -> None:
        self._inputs = [g for g in inputs.values() if g.messages]
        self._outputs = [g for g in outputs.values() if g.messages]
        groups = {**inputs, **outputs}
        blocks = {id(p[0]): p[0] for g in groups.values() for p in g._plans}
        self.direct = len(blocks) <= 1
        self.starts: dict[str, np.ndarray] = {}
        self.times: dict[str, np.ndarray] = {}
        self._staged: list[tuple[MessageGroup, slice, slice]] = []
        #: Whether :meth:`pull` / :meth:`push` have anything to do (callers on the
        #: per-evaluation path test these instead of calling).
        self.needs_pull = not self.direct and bool(self._inputs)
        self.needs_push = not self.direct or any(g._recorded for g in self._outputs)
        if self.direct:
            self.array = next(iter(blocks.values())) if blocks else np.zeros(1)
            for name, g in groups.items():
                if g.messages:
                    _, _, _, times, starts = g._plans[0]
                    self.starts[name] = starts.astype(np.int64)
                    self.times[name] = times.astype(np.int64)
                else:
                    self.starts[name] = self.times[name] = np.zeros(0, dtype=np.int64)
            return
        offset, where = 0, {}
        for name, g in groups.items():
            n, size = len(g.messages), g.size
            self.starts[name] = offset + size * np.arange(n, dtype=np.int64)
            self.times[name] = offset + n * size + np.arange(n, dtype=np.int64)
            where[id(g)] = (slice(offset, offset + n * size),
                            slice(offset + n * size, offset + n * (size + 1)))
            offset += n * (size + 1)
        self.array = np.zeros(max(offset, 1))
        self._staged = [(g, *where[id(g)]) for g in self._inputs]
        self._out_staged = [(g, *where[id(g)]) for g in self._outputs]

    def pull(self) -> None:
        """Before a kernel reads: copy the inputs into the staging array (if staged)."""
        for g, values, _ in self._staged:
            self.array[values] = g.gather().reshape(-1)

    def push(self) -> None:
        """After a kernel wrote: copy the outputs out (if staged); notify recorders."""
        if self.direct:
            for g in self._outputs:
                if g._recorded:
                    g.notify_recorders()
            return
        for g, values, times in self._out_staged:
            t = self.array[times]
            g.scatter(self.array[values].reshape(g._shape), float(t[0]) if len(t) else 0.0)


# ---------------------------------------------------------------------------
# The message types. Frames: N inertial, B the frame a message describes
# (body, site, CoM frame), S a site frame. See mbsim.notation.
# ---------------------------------------------------------------------------

class FrameStateMsg(Message):
    """Pose and twist of a frame B relative to the inertial frame N."""

    fields = (
        Field("r_BN_N", (3,), "m", "N", "position of B's origin relative to N's"),
        Field("v_BN_N", (3,), "m/s", "N", "inertial velocity of B's origin"),
        Field("sigma_BN", (3,), "-", "B/N", "MRP attitude of B relative to N, |sigma| <= 1"),
        Field("omega_BN_B", (3,), "rad/s", "B", "angular velocity of B relative to N"),
    )


class ScalarJointStateMsg(Message):
    """A scalar joint coordinate (hinge angle in rad, slide position in m) or its rate."""

    fields = (Field("state", (), "rad | m (rad/s | m/s for rates)", "", "joint coordinate"),)


class PrescribedJointMotionMsg(Message):
    """The motion a prescribed joint follows (a joint's ``prescribed_motion_in_msg``).

    The motion at the write time; until the next write it continues at the
    constant acceleration ``state_ddot`` (:mod:`mbsim.joint_constraints`).
    """

    fields = (
        Field("state", (), "rad | m", "", "joint coordinate"),
        Field("state_dot", (), "rad/s | m/s", "", "joint rate"),
        Field("state_ddot", (), "rad/s^2 | m/s^2", "", "joint acceleration"),
    )


class SingleActuatorMsg(Message):
    """Input of a single actuator: joint torque (N m), joint force (N) or thrust (N)."""

    fields = (Field("input", (), "N m | N", "", "actuator input"),)


class ForceAtSiteMsg(Message):
    """A force applied at a site's origin, in the site frame S."""

    fields = (Field("force_S", (3,), "N", "S", "force in site-frame components"),)


class InertialForceAtSiteMsg(Message):
    """A force applied at a site's origin, in inertial-frame (N) components.

    For effects computed in N (gravity): no rotation into the site frame and back.
    """

    fields = (Field("force_N", (3,), "N", "N", "force in inertial components"),)


class TorqueAtSiteMsg(Message):
    """A torque applied to the site's body, in the site frame S."""

    fields = (Field("torque_S", (3,), "N m", "S", "torque in site-frame components"),)


class MassPropertiesMsg(Message):
    """Mass properties of a body B."""

    fields = (
        Field("mass", (), "kg", "", "body mass"),
        Field("c_B", (3,), "m", "B", "centre of mass relative to B's origin"),
        Field("I_B", (3, 3), "kg m^2", "B", "inertia about the centre of mass"),
    )


class MassPropertiesRateMsg(Message):
    """Rates of change of a body B's mass properties (a body's
    ``derivative_mass_properties_in_msg``).

    ``I_B_dot`` all zero with a nonzero ``mass_dot`` means uniform depletion: the
    inertia scales with the mass, dI_B/dt = I_B mass_dot / mass.
    """

    fields = (
        Field("mass_dot", (), "kg/s", "", "rate of the body mass"),
        Field("c_B_dot", (3,), "m/s", "B", "rate of the CoM relative to B's origin"),
        Field("I_B_dot", (3, 3), "kg m^2/s", "B", "rate of the inertia about the CoM"),
    )


class JointConstraintForceMsg(Message):
    """Generalized force a joint lock or stop applies to its joint (N m or N)."""

    fields = (Field("force", (), "N m | N", "", "constraint force on the joint coordinate"),)


class ActivationMsg(Message):
    """Switches a constraint: active != 0 engages it."""

    fields = (Field("active", (), "-", "", "1 engaged, 0 released"),)


class CenterOfMassStateMsg(Message):
    """The system centre of mass C: total mass, position and velocity in N.

    A vehicle without mass (``<mujoco/>``, a container for models with
    continuous states) has mass 0 with C at N's origin at rest.
    """

    fields = (
        Field("mass", (), "kg", "", "total mass"),
        Field("r_CN_N", (3,), "m", "N", "position of the system CoM"),
        Field("v_CN_N", (3,), "m/s", "N", "inertial velocity of the system CoM"),
    )


_MASS_MATRIX_TYPES: dict[int, type[Message]] = {}


def mass_matrix_msg_type(nv: int) -> type[Message]:
    """The message type holding an (nv, nv) mass matrix (cached per size)."""
    if nv not in _MASS_MATRIX_TYPES:
        _MASS_MATRIX_TYPES[nv] = type(f"MassMatrixMsg{nv}", (Message,), {
            "__doc__": "Generalized mass matrix in mbsim's velocity convention.",
            "fields": (Field("M", (nv, nv), "kg | kg m | kg m^2", "", "mass matrix"),),
        })
    return _MASS_MATRIX_TYPES[nv]


_GENERALIZED_FORCES_TYPES: dict[int, type[Message]] = {}

_GENERALIZED_FORCES_DOC = """A scene's generalized forces by kind, and the acceleration they give.

Each field is (nv,), row i dual to the scene's velocity component v[i]
(``scene.tangent_names()[nv + i]`` names it): N m for a hinge, N for a slide.
The kinds add up to the equation of motion, with M the mass matrix
(``mass_matrix_out_msg``)::

    M qacc = tau_actuator + tau_passive + tau_external + tau_constraint - tau_bias

A free joint's six rows are [force (N) in world axes N, torque (N m) about the
body origin in body axes B], dual to v = [v_BN_N, omega_BN_B] (power
tau . v, MuJoCo's ``qfrc`` convention); its qacc rows are the world-frame
acceleration of the body origin (m/s^2) and d omega_BN_B / dt (rad/s^2).
"""


def generalized_forces_msg_type(nv: int) -> type[Message]:
    """The message type of a scene's generalized forces for nv velocities
    (cached per size; its docstring states the convention)."""
    if nv not in _GENERALIZED_FORCES_TYPES:
        unit = "N m | N"
        _GENERALIZED_FORCES_TYPES[nv] = type(f"GeneralizedForcesMsg{nv}", (Message,), {
            "__doc__": _GENERALIZED_FORCES_DOC,
            "fields": (
                Field("tau_actuator", (nv,), unit, "v", "joint actuators: gear times the "
                      "clamped input, on the joint's dof"),
                Field("tau_passive", (nv,), unit, "v", "joint damping and stiffness: "
                      "-damping v - stiffness (q - springref)"),
                Field("tau_external", (nv,), unit, "v", "every frame load (site motors, "
                      "force, torque and inertial-force actuators: gravity, thrusters, ...) "
                      "as generalized forces, J^T w"),
                Field("tau_constraint", (nv,), unit, "v", "joint locks and stops in contact, "
                      "and the weld and connect equalities MuJoCo solves"),
                Field("tau_bias", (nv,), unit, "v", "Coriolis and centrifugal forces, on the "
                      "left side: M qacc + tau_bias = the other kinds"),
                Field("qacc", (nv,), "rad/s^2 | m/s^2", "v", "the acceleration dv/dt"),
            ),
        })
    return _GENERALIZED_FORCES_TYPES[nv]
