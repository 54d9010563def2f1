"""The one ``jit`` of mbsim's kernels, and the guard of their on-disk cache.

Every kernel file of the package (:data:`KERNEL_FILES`) compiles with the same
options. Their machine code is cached next to the sources (``__pycache__``) and
loaded by later processes in well under a second.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

from numba import njit, typeof

__all__ = ["jit", "jit_inline", "as_python", "entry_point", "cache_was_stale",
           "KERNEL_FILES"]

_PACKAGE = Path(__file__).resolve().parents[1]
#: The source files of compiled kernels: one hash over all of them guards their caches.
KERNEL_FILES = (_PACKAGE / "compiled" / "scene_kernels.py",
                _PACKAGE / "compiled" / "borrow.py",
                _PACKAGE / "compiled" / "layouts.py",
                _PACKAGE / "compiled" / "interpreter.py",
                _PACKAGE / "backends" / "_mujoco_kernels.py",
                _PACKAGE / "backends" / "_pinocchio_kernels.py",
                _PACKAGE / "effects" / "contact_law.py",
                _PACKAGE / "effects" / "contact_kernels.py",
                _PACKAGE / "linearization.py",
                _PACKAGE / "aba_linearization.py")


def _drop_stale_caches() -> None:
    """Delete the cached machine code of every kernel file when any of them changed.

    numba keys a cached function on its own source file only, but a kernel that
    calls kernels of another file has their code compiled into it: after an
    edit of ``interpreter.py`` (a new model kernel), the cached MuJoCo
    evaluation would go on running the old one. One hash over all kernel files
    guards them together. Where the cache directory is not writable numba uses
    its user cache instead, unguarded (installs replace every file, and with it
    every numba cache key, anyway).
    """
    global cache_was_stale
    digest = hashlib.sha256(b"".join(f.read_bytes() for f in KERNEL_FILES)).hexdigest()
    stamp = _PACKAGE / "__pycache__" / "mbsim-kernels.sha256"
    try:
        if stamp.exists() and stamp.read_text() == digest:
            return
        cache_was_stale = True
        for folder in {f.parent / "__pycache__" for f in KERNEL_FILES}:
            for name in {f.stem for f in KERNEL_FILES}:
                for cached in folder.glob(f"{name}.*.nb[ic]"):
                    cached.unlink()
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:
        pass


#: True when this process found no valid kernel cache (its first calls compile).
cache_was_stale = False
_drop_stale_caches()

# error_model="numpy": a division by zero gives inf or NaN (caught by the
# evaluation's non-finite guard, which names the culprit) instead of raising
# from compiled code without context.
jit = njit(cache=True, nogil=True, error_model="numpy")
# For helpers that take tuples of tens of arrays: inlined into their compiled
# callers, the tuples are not passed element by element at each call.
jit_inline = njit(cache=True, nogil=True, error_model="numpy", inline="always")




def as_python(kernel: Callable) -> Callable:
    """The Python function of a compiled kernel, for a loop that calls Python
    (a solver only Python can call, a user's system): the same source,
    interpreted, its compiled callees still compiled."""
    return getattr(kernel, "py_func", kernel)


def entry_point(kernel: Callable, *args: object) -> Callable:
    """The machine code of ``kernel`` for the types of ``args``, called without
    typing its arguments again: for a loop that calls Python (a solver only
    Python can call) between compiled calls on the same objects. A call
    through numba's dispatcher types every argument anew, and a structref's
    type (a bundle of tens of arrays) costs ~0.7 us to hash; the entry point
    unboxes the values as they are. Callers pass values of exactly the types
    of ``args`` (compiled on first use, or loaded from the cache)."""
    sig = tuple(typeof(a) for a in args)
    compiled = kernel.overloads.get(sig)  # type: ignore[attr-defined]
    if compiled is None:
        kernel.compile(sig)  # type: ignore[attr-defined]
        compiled = kernel.overloads[sig]  # type: ignore[attr-defined]
    return compiled.entry_point
