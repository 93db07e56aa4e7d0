"""engine.prefetch: a cache hint that compiles for every element type and changes no value."""

import numpy as np
from numba import njit

from pitchbot.engine.prefetch import _intrinsic_name, prefetch


@njit
def _sum_prefetched(a, b):
    """Sum a (float64) and b (int64) row by row, prefetching the next row of both."""
    s = 0.0
    n = a.shape[0]
    for i in range(n):
        nxt = (i + 1) % n
        prefetch(a, nxt, 0)
        prefetch(a, nxt, a.shape[1] - 1)
        prefetch(b, nxt, np.int32(0))  # another integer type for the index
        for j in range(a.shape[1]):
            s += a[i, j] + b[i, j]
    return s


def test_prefetch_changes_no_value():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(37, 30))
    b = rng.integers(-5, 5, size=(37, 30))
    a0, b0 = a.copy(), b.copy()
    expected = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            expected += a[i, j] + b[i, j]
    assert _sum_prefetched(a, b) == expected
    assert np.array_equal(a, a0) and np.array_equal(b, b0)


def test_intrinsic_name_follows_the_pointer_kind():
    from llvmlite import ir

    class Opaque:
        def __str__(self) -> str:
            return "ptr"

    assert _intrinsic_name(Opaque()) == "llvm.prefetch.p0"
    assert _intrinsic_name(ir.IntType(8).as_pointer()) in ("llvm.prefetch.p0", "llvm.prefetch.p0i8")
