"""pitchbot.engine.libm: compiled code calls the C library's current exp/log/pow, with the same results."""

from __future__ import annotations

import ctypes
import math
import sys

import numpy as np
import pytest
from numba import njit

from pitchbot.engine import core  # noqa: F401  (its import binds the symbols)
from pitchbot.engine.libm import LIBM_NAMES, bind_current_libm


@njit(cache=False)
def _calls(x, y, out):
    for i in range(x.shape[0]):
        out[0, i] = math.exp(x[i])
        out[1, i] = math.log(y[i])
        out[2, i] = y[i] ** x[i]
        out[3, i] = math.log2(y[i])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's symbol versions")
def test_bound_to_the_current_versions():
    """The JIT's symbols are the addresses dlsym gives (glibc's current versions, not the compat wrappers)."""
    import llvmlite.binding as llvm

    bound = bind_current_libm()
    try:
        libm = ctypes.CDLL("libm.so.6")
    except OSError:
        pytest.skip("no libm.so.6")
    assert set(bound) == set(LIBM_NAMES)
    for name in LIBM_NAMES:
        address = ctypes.cast(getattr(libm, name), ctypes.c_void_p).value
        assert bound[name] == address
        assert llvm.address_of_symbol(name) == address


def test_compiled_calls_equal_pythons_math():
    """exp, log, pow and log2 in compiled code equal CPython's math (the same libm) bit for bit."""
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-700.0, 700.0, 500), rng.uniform(-20.0, 20.0, 500), [0.0, -0.125]])
    y = np.concatenate([10.0 ** rng.uniform(-300, 300, 500), 10.0 ** rng.uniform(-3, 3, 500), [1.0, 0.5]])
    out = np.empty((4, x.size))
    _calls(x, y, out)
    assert np.array_equal(out[0], [math.exp(a) for a in x])
    assert np.array_equal(out[1], [math.log(b) for b in y])
    small = slice(500, None)  # |x log y| < 140: no overflow
    assert np.array_equal(out[2, small], [b**a for a, b in zip(x[small], y[small], strict=True)])
    assert np.array_equal(out[3], [math.log2(b) for b in y])
