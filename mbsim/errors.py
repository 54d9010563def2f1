"""Exceptions raised by mbsim. Every message names the thing at fault and the fix."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mbsim.messages import Field


class MbsimError(Exception):
    """Base class of mbsim's errors."""


class MessageError(MbsimError, ValueError):
    """A message was written or linked wrongly (type, field, shape, value)."""


class UnlinkedInputError(MbsimError, RuntimeError):
    """A required input is not linked."""


class NotWrittenError(MbsimError, RuntimeError):
    """An input's message was read before anybody wrote it."""


class VehicleFileError(MbsimError, ValueError):
    """A vehicle description (MJCF) could not be loaded."""


class VehicleFileNotFoundError(VehicleFileError, FileNotFoundError):
    """A vehicle file that does not exist (also a FileNotFoundError)."""


class UnknownNameError(MbsimError, KeyError):
    """A body, joint, site, actuator or equality name that does not exist."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class IntegrationError(MbsimError, RuntimeError):
    """The integrator could not advance the state (step below its floor)."""


class NonFiniteError(MbsimError, FloatingPointError):
    """A derivative or model output became NaN or infinite.

    Attributes (None when unknown): ``time`` (s) of the failing evaluation,
    ``model`` the name of the dynamic object that detected it, ``message`` the
    non-finite message read from outside the dynamics task, if that is the cause.
    """

    def __init__(self, text: str, *, time: float | None = None, model: str | None = None,
                 message: object = None) -> None:
        super().__init__(text)
        self.time = time
        self.model = model
        self.message = message


class ConfigurationError(MbsimError, ValueError):
    """A model or simulation was set up inconsistently."""


class UnsupportedFeatureError(MbsimError, NotImplementedError):
    """The selected backend (or mbsim) does not implement something the vehicle asks for."""


class RenderingUnavailableError(MbsimError, RuntimeError):
    """No offscreen OpenGL (EGL or OSMesa) to render video frames with; the message says
    what is missing and how to install it."""


class SlowPathWarning(UserWarning):
    """A library model, or a scene evaluation, runs outside mbsim's compiled path.

    The results are the same; only the speed differs. The message says which
    and why; ``Simulation.describe()`` lists what runs where.
    """


class ContactStiffnessWarning(UserWarning):
    """Contact began with a stiffness-limited step that the integrator may exceed
    (fixed step), or that now bounds its step (adaptive); the message gives it."""


class ContactOverlapWarning(UserWarning):
    """Two geoms start deep in each other: most likely parts not meant to touch."""


class CheckpointError(ConfigurationError):
    """A checkpoint cannot be read, or does not fit the simulation it is loaded into."""


class FileFormatError(MbsimError, ValueError):
    """A file mbsim reads (a checkpoint, a campaign folder's file) is malformed or not mbsim's."""


class CampaignError(ConfigurationError):
    """A campaign is defined inconsistently, or its folder does not fit it."""


def unknown_name(kind: str, name: str, available: Iterable[str]) -> UnknownNameError:
    """An UnknownNameError that lists the closest existing names."""
    available = list(available)
    close = difflib.get_close_matches(name, available, n=5, cutoff=0.4)
    if close:
        hint = "did you mean " + ", ".join(repr(c) for c in close) + "?"
    elif available:
        shown = ", ".join(repr(a) for a in available[:10])
        hint = f"available: {shown}" + (" ..." if len(available) > 10 else "")
    else:
        hint = f"no {kind} exists"
    return UnknownNameError(f"unknown {kind} {name!r}; {hint}")


def unknown_field(msg_name: str, name: str, fields: Iterable[Field]) -> str:
    """The text of an error about a field ``name`` that a message type lacks: its fields."""
    names = ", ".join(f.name for f in fields)
    return f"{msg_name} has no field {name!r}; its fields are: {names}"
