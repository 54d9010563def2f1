"""Borrowed arrays: views inside a compiled bundle that carry no reference count.

Why: numba reference-counts every array it takes out of a tuple or a structref
field (an atomic increment and decrement, ~10 ns each). A scene evaluation
reads ~100 arrays, so composing it from its parts (the kinematics, the
dynamics-task program, the dynamics, the constraint solve), each taking its
tuples, cost 0.8 us an evaluation, +18 % on the reaction-wheel run, which
is why the stage loop used to be written out again on unpacked arrays. A
borrowed array has no owner to count (its ``meminfo`` is null, as for a
``numba.carray`` view), so taking it out of a tuple is free and the parts
compose at no cost.

The bundle that holds borrowed arrays does not keep them alive: its builder
keeps the Python objects (see ``keep_alive`` of the backends' ``scene_bundle``)
for as long as the bundle exists, and no borrowed array is ever returned to
Python.
"""

from __future__ import annotations

from typing import Any

import numba
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["borrowed"]


def _borrow(context: Any, builder: Any, typ: types.Type, value: Any) -> Any:
    """``value`` of numba type ``typ`` with its arrays' owners nulled; other
    values (scalars, structrefs) are returned with a reference of their own."""
    if isinstance(typ, types.Array):
        ary = context.make_array(typ)(context, builder, value)
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()
    if isinstance(typ, types.BaseTuple):  # NamedTuples included: the same LLVM struct
        out = value
        for i, item in enumerate(typ.types):  # type: ignore[attr-defined]
            out = builder.insert_value(
                out, _borrow(context, builder, item, builder.extract_value(value, i)), i)
        return out
    context.nrt.incref(builder, typ, value)
    return value


@intrinsic
def _borrowed(typingctx: Any, value: types.Type) -> tuple:
    """``value`` (an array, or a tuple of arrays, tuples and scalars, nested)
    with every array in it borrowed: same data, shape and strides, no reference
    count. Call it only on arrays that outlive every use of the result."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return _borrow(context, builder, signature.args[0], args[0])

    return value(value), codegen


def _unchanged(value: Any) -> Any:
    return value


#: Under ``NUMBA_DISABLE_JIT=1`` the kernels run as Python, where nothing is
#: reference-counted by numba: the identity.
borrowed = _unchanged if numba.config.DISABLE_JIT else _borrowed  # type: ignore[attr-defined]
