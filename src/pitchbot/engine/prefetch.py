"""A software prefetch for the compiled engine: bring an array row into the cache before it is read.

The lockstep engine's second pass (:func:`pitchbot.engine.core.simulate_many` from the
blocks' hand-off states) visits the rows of a batch in a scattered order (for the
threads' balance), and most of its throws need little work there: 87 % of a
vertical batch of the paper's range is released at the fingertip's entry check
and about half of a horizontal one at the hand-off itself (stop 35, 20,000 throws).
For those the first touches of the row's hand-off state, outputs and mode sequence
wait on memory: ``perf`` put 22 % of such a throw's second pass on the first load
or store of each array's row.  :func:`prefetch` asks the CPU for a cache line
while the previous row is being worked on, so the wait overlaps with work.

It changes no value: a prefetch is a hint (``llvm.prefetch``, read, high
locality, data cache), and the hardware ignores it or fetches the line.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["prefetch"]


def _intrinsic_name(pointer: ir.Type) -> str:
    """``llvm.prefetch``'s name for this LLVM's pointers: opaque ``ptr`` (LLVM 15 on) or typed ``i8*``."""
    return "llvm.prefetch.p0" if str(pointer) == "ptr" else "llvm.prefetch.p0i8"


@intrinsic
def prefetch(typingctx, arr, i, j):  # noqa: ANN001, ANN201, ARG001
    """``prefetch(a, i, j)``: fetch the cache line of ``a[i, j]`` (a 2-D array) for a read.

    A hint only: no value changes and nothing is returned; an address outside the
    array is harmless (a prefetch never faults), so the indices need no check.
    """
    if not (isinstance(arr, types.Array) and arr.ndim == 2):
        return None
    if not (isinstance(i, types.Integer) and isinstance(j, types.Integer)):
        return None

    def codegen(context, builder, sig, args):  # noqa: ANN001, ANN202, ARG001
        ary = context.make_array(sig.args[0])(context, builder, value=args[0])
        idx = [context.cast(builder, args[k + 1], sig.args[k + 1], types.intp) for k in range(2)]
        ptr = cgutils.get_item_pointer(context, builder, sig.args[0], ary, idx, wraparound=False)
        i8p = ir.IntType(8).as_pointer()
        ptr = builder.bitcast(ptr, i8p)  # one declaration for every element type
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, _intrinsic_name(i8p))
        # read (0), high temporal locality (3), the data cache (1)
        builder.call(fn, [ptr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return types.none(arr, i, j), codegen
