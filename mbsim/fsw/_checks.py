"""Parameter checks shared by the flight-software models.

Every check raises :class:`mbsim.errors.ConfigurationError` (a ValueError)
whose message names the model and the parameter.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mbsim.errors import ConfigurationError

FloatArray = NDArray[np.float64]


def scalar(owner: str, name: str, value: Any, *, positive: bool = False,
           nonnegative: bool = False, allow_inf: bool = False) -> float:
    """``value`` as a float; finite unless ``allow_inf`` (+inf only), optionally > 0 or >= 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{owner}: {name} must be a number, got {value!r}") from None
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise ConfigurationError(f"{owner}: {name} must be finite, got {value!r}")
    if positive and not x > 0:
        raise ConfigurationError(f"{owner}: {name} must be > 0, got {value!r}")
    if nonnegative and not x >= 0:
        raise ConfigurationError(f"{owner}: {name} must be >= 0, got {value!r}")
    return x


def array(owner: str, name: str, value: ArrayLike, shape: tuple[int, ...], *,
          broadcast: bool = False, nonnegative: bool = False, positive: bool = False,
          allow_inf: bool = False) -> FloatArray:
    """``value`` as a float array of ``shape`` (a copy).

    With ``broadcast`` a scalar (or any shape broadcastable to ``shape``) is
    accepted and expanded. ``allow_inf`` admits +inf entries (limits).
    """
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"{owner}: {name} must be a numeric array of shape {shape}, got {value!r}") from None
    if broadcast:
        try:
            a = np.broadcast_to(a, shape).copy()
        except ValueError:
            raise ConfigurationError(
                f"{owner}: {name} must be a scalar or of shape {shape}, got shape {a.shape}"
            ) from None
    elif a.shape != shape:
        raise ConfigurationError(f"{owner}: {name} must have shape {shape}, got shape {a.shape}")
    bad = np.isnan(a) | (np.isinf(a) & ~(allow_inf & (a > 0)))
    if bad.any():
        raise ConfigurationError(f"{owner}: {name} must be finite, got {a.tolist()}")
    if positive and not np.all(a > 0):
        raise ConfigurationError(f"{owner}: {name} must be > 0, got {a.tolist()}")
    if nonnegative and not np.all(a >= 0):
        raise ConfigurationError(f"{owner}: {name} must be >= 0, got {a.tolist()}")
    return a


def unit_vectors(owner: str, name: str, value: ArrayLike, *, rows: bool = False,
                 what: str = "direction") -> FloatArray:
    """n >= 1 non-zero 3-vectors, normalised: columns of a (3, n) array, or with
    ``rows`` the rows of an (n, 3) one (returned in that layout)."""
    shape = np.shape(value)
    want = "(n, 3), one row" if rows else "(3, n), one column"
    if len(shape) != 2 or shape[1 if rows else 0] != 3 or shape[0 if rows else 1] == 0:
        raise ConfigurationError(f"{owner}: {name} must have shape {want} per {what}, n >= 1; "
                                 f"got shape {shape}")
    a = array(owner, name, value, shape)
    norms = np.linalg.norm(a, axis=1 if rows else 0)
    if not np.all(norms > 0):
        raise ConfigurationError(f"{owner}: {name} has a zero vector (a {what} with no axis)")
    return a / (norms[:, None] if rows else norms)
