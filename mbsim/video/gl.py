"""The offscreen OpenGL context that video frames are rendered in.

MuJoCo's Python package reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported,
which mbsim does long before a video is asked for; setting the variable later would
not reach it. So mbsim opens the context itself, with MuJoCo's own context classes,
when a frame renderer is made:

* ``MUJOCO_GL`` set to ``egl``, ``osmesa`` or ``glfw``: that platform;
* ``MUJOCO_GL`` unset: EGL where ``libEGL`` is found (Mesa's software EGL renders
  without a GPU or a display), else OSMesa where ``libOSMesa`` is found.

PyOpenGL binds one platform per process (``PYOPENGL_PLATFORM``, which MuJoCo's EGL
and OSMesa modules set when imported), so a platform that fails is reported with
how to get the other one, not silently followed by it.
"""

from __future__ import annotations

import ctypes.util
import os
from typing import Any

from mbsim.errors import RenderingUnavailableError

__all__ = ["open_gl_context", "platform_name"]

# The shared library each offscreen platform loads, and how to install it.
_LIBRARY = {"egl": "EGL", "osmesa": "OSMesa"}
_INSTALL = {
    "egl": "install Mesa's EGL (Debian/Ubuntu: apt install libegl1 libgl1-mesa-dri; no GPU "
           "needed)",
    "osmesa": "install OSMesa (Debian/Ubuntu: apt install libosmesa6) and set "
              "MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa",
    "glfw": "glfw needs a display; unset MUJOCO_GL to render offscreen with EGL or OSMesa",
}


def platform_name() -> str:
    """The OpenGL platform :func:`open_gl_context` uses: ``egl``, ``osmesa`` or ``glfw``.

    Raises RenderingUnavailableError when ``MUJOCO_GL`` names another one, or when it
    is unset and neither libEGL nor libOSMesa is installed.
    """
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    if requested in ("egl", "osmesa", "glfw"):
        return requested
    if requested:
        raise RenderingUnavailableError(
            f"MUJOCO_GL={requested!r}: mbsim renders video with 'egl', 'osmesa' or 'glfw'; "
            "unset MUJOCO_GL (EGL is then used where present) or set one of them")
    for name, library in _LIBRARY.items():
        if ctypes.util.find_library(library):
            return name
    raise RenderingUnavailableError(
        "video rendering needs an offscreen OpenGL library and neither libEGL nor libOSMesa "
        f"is installed: {_INSTALL['egl']}, or {_INSTALL['osmesa']}")


def open_gl_context(width: int, height: int) -> Any:
    """A current OpenGL context for ``width`` x ``height`` pixel frames (MuJoCo's
    ``GLContext`` of the platform :func:`platform_name` picks); ``free()`` it when done."""
    name = platform_name()
    try:
        if name == "egl":
            from mujoco.egl import GLContext
        elif name == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            from mujoco.glfw import GLContext
        context = GLContext(width, height)
        context.make_current()
    except Exception as exc:  # ImportError, RuntimeError, OpenGL errors: all mean "no context"
        raise RenderingUnavailableError(
            f"cannot open an offscreen OpenGL context with {name} "
            f"(MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}, PYOPENGL_PLATFORM="
            f"{os.environ.get('PYOPENGL_PLATFORM', '')!r}): {type(exc).__name__}: {exc}; "
            f"{_INSTALL[name]}") from exc
    return context
