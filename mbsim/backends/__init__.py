"""Multibody backends, imported only when selected.

A backend is a module defining a :class:`~mbsim.backends.base.MultibodyBackend`
subclass; adding one takes that module and one line in ``_REGISTRY``.
"""

from __future__ import annotations

import importlib

from mbsim.backends.base import MultibodyBackend
from mbsim.errors import ConfigurationError

__all__ = ["MultibodyBackend", "get_backend_class", "available_backends"]

# name -> (module, class); importing Pinocchio costs ~0.3 s, so only on demand
_REGISTRY: dict[str, tuple[str, str]] = {
    "mujoco": ("mbsim.backends.mujoco_backend", "MujocoBackend"),
    "pinocchio": ("mbsim.backends.pinocchio_backend", "PinocchioBackend"),
}
_ALIASES = {"mj": "mujoco", "pin": "pinocchio"}


def available_backends() -> list[str]:
    """Names accepted by :func:`get_backend_class` (aliases excluded)."""
    return list(_REGISTRY)


def get_backend_class(name: str) -> type[MultibodyBackend]:
    """The backend class registered as ``name`` ('mujoco', 'pinocchio' or an
    alias); a ConfigurationError (a ValueError) lists the names there are."""
    key = _ALIASES.get(name.lower(), name.lower())
    if key not in _REGISTRY:
        raise ConfigurationError(
            f"unknown backend {name!r}; pass one of: {', '.join(_REGISTRY)} "
            f"(aliases: {', '.join(f'{a}={k}' for a, k in _ALIASES.items())})"
        )
    module, cls = _REGISTRY[key]
    return getattr(importlib.import_module(module), cls)
