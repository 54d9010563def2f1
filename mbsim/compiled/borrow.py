"""Borrowed arrays: arrays inside compiled bundles that carry no reference count.

Why: numba reference-counts every array it takes out of a tuple or a
structref field, by a call (``NRT_incref`` is never inlined) and its
``NRT_decref``. A scene evaluation reads ~100 arrays through two or three
levels of tuples, so composing it from its parts (the kinematics, the
dynamics-task program, the dynamics, the constraint solve) at each
Runge-Kutta stage cost ~0.5 us an evaluation, +10 to +18 % on the
reaction-wheel run: the reason the stage loop used to be written out again on
arrays unpacked once per interval. A :class:`BorrowedArray` is an array type
whose data model has no owner to count, so numba emits no reference counting
for it at all, and the parts compose at no cost.

The bundle that holds borrowed arrays does not keep them alive: its builder
keeps the Python objects (``keep_alive`` of the backends' ``scene_bundle``) for
as long as the bundle exists. Views taken of a borrowed array (``K[i]``) are
ordinary arrays with a null owner, which numba's reference counting skips.
"""

from __future__ import annotations

from typing import Any

import numba
from numba import types
from numba.core import cgutils
from numba.core.datamodel import models, register_default
from numba.extending import intrinsic

__all__ = ["borrowed", "borrowed_type", "BorrowedArray"]


class BorrowedArray(types.Array):
    """An array type whose values own nothing (see the module docstring)."""

    def __init__(self, dtype: Any, ndim: int, layout: str, readonly: bool = False,
                 aligned: bool = True) -> None:
        super().__init__(dtype, ndim, layout, readonly=readonly,  # type: ignore[call-overload]
                         aligned=aligned,
                         name=f"borrowed array({dtype}, {ndim}d, {layout})")


@register_default(BorrowedArray)
class _BorrowedArrayModel(models.ArrayModel):
    # No members to traverse and no meminfo: reference counting emits nothing.
    def traverse(self, builder: Any) -> list:
        return []

    def has_nrt_meminfo(self) -> bool:
        return False


def borrowed_type(typ: types.Type) -> types.Type:
    """The numba type :func:`borrowed` gives a value of type ``typ``."""
    if isinstance(typ, types.Array):
        return BorrowedArray(typ.dtype, typ.ndim, typ.layout, readonly=not typ.mutable,
                             aligned=typ.aligned)
    if isinstance(typ, types.BaseNamedTuple):
        items = [borrowed_type(t) for t in typ.types]  # type: ignore[attr-defined]
        cls = typ.instance_class  # type: ignore[attr-defined]
        if all(t == items[0] for t in items):
            return types.NamedUniTuple(items[0], len(items), cls)
        return types.NamedTuple(items, cls)
    if isinstance(typ, types.BaseTuple):
        return types.Tuple([borrowed_type(t) for t in typ.types])  # type: ignore[attr-defined]
    return typ


def _borrow(context: Any, builder: Any, typ: types.Type, out_typ: types.Type,
            value: Any) -> Any:
    """``value`` of numba type ``typ`` as a value of ``out_typ``: arrays with a
    null owner, tuples rebuilt element by element; other values (scalars,
    structrefs) keep a reference of their own."""
    if isinstance(typ, types.Array):
        src = context.make_array(typ)(context, builder, value)
        dst = context.make_array(out_typ)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(dst, name, getattr(src, name))
        dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
        dst.parent = cgutils.get_null_value(dst.parent.type)
        return dst._getvalue()
    if isinstance(typ, types.BaseTuple):
        out = cgutils.get_null_value(context.get_value_type(out_typ))
        for i, (item, out_item) in enumerate(zip(typ.types, out_typ.types)):  # type: ignore[attr-defined]
            out = builder.insert_value(
                out, _borrow(context, builder, item, out_item, builder.extract_value(value, i)),
                i)
        return out
    context.nrt.incref(builder, typ, value)
    return value


@intrinsic
def _borrowed(typingctx: Any, value: types.Type) -> tuple:
    """``value`` (an array, or a tuple of arrays, tuples and scalars, nested)
    with every array in it borrowed: same data, shape and strides, no reference
    count. Call it only on arrays that outlive every use of the result."""
    out_typ = borrowed_type(value)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return _borrow(context, builder, signature.args[0], signature.return_type, args[0])

    return out_typ(value), codegen


def _unchanged(value: Any) -> Any:
    return value


#: Under ``NUMBA_DISABLE_JIT=1`` the kernels run as Python, where nothing is
#: reference-counted by numba: the identity.
borrowed = _unchanged if numba.config.DISABLE_JIT else _borrowed  # type: ignore[attr-defined]
