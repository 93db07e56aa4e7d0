"""Borrowed array views: the engine's arrays passed down its call tree without reference counting.

Every array a compiled function receives is reference counted by numba: the
callee increments the count of each array argument on entry and decrements it
on exit, with an atomic instruction each (``NRT_incref``/``NRT_decref``), and a
view (``K[s]``, ``work[0:16]``) does the same.  The engine's hot path passes its
parameter, torque and work arrays through several calls a right-hand side
evaluation, so those atomics cost more than the physics (measured with
``perf``: 45 % of a throw's time, one thread; with two threads the counts of
the shared arrays bounce between the cores' caches).

:func:`borrow` returns a view of the same memory with no owner (a null
``meminfo``, as numba's views of constant arrays have): numba skips the
count of such an array, and views of it are ownerless too.  A borrowed view is
only valid while the array it was taken from lives, so the engine takes them
at the top of a throw from arrays the caller holds for the whole call, never
returns them, and never stores them anywhere that outlives the call.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["borrow", "keep_alive"]


@intrinsic
def borrow(typingctx, arr):  # noqa: ANN001, ANN201, ARG001
    """``borrow(a)``: a view of array ``a`` (same type, shape, strides, data) without an owner."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):  # noqa: ANN001, ANN202, ARG001
        view = context.make_array(arr)(context, builder, value=args[0])
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()

    return arr(arr), codegen


@intrinsic
def keep_alive(typingctx, owners):  # noqa: ANN001, ANN201, ARG001
    """``keep_alive((a, b, ...))``: a use of the owners, so that numba frees them no earlier than here.

    Numba releases an array right after its last use in the code; the owner of
    a borrowed view must outlive every use of the view, so a function that
    borrows its own arrays calls this at its end.  It does nothing itself.
    """

    def codegen(context, builder, sig, args):  # noqa: ANN001, ANN202, ARG001
        return context.get_dummy_value()

    return types.none(owners), codegen
