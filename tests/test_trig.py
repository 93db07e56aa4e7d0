"""pitchbot.models.trig.cos_sin: libm's cos and sin to 1 ulp, the same numbers in a vector loop."""

import math

import numpy as np
import pytest
from numba import njit

from pitchbot.models.trig import ACCURATE_TO, cos_sin


@njit(cache=True)
def _many(x, c, s):
    # a loop the compiler vectorizes (cos_sin is arithmetic only)
    for i in range(x.shape[0]):
        ci, si = cos_sin(x[i])
        c[i] = ci
        s[i] = si


def _ulps(got, want):
    """|got - want| in units of the last place of want (the spacing at |want|)."""
    return np.abs(got - want) / np.spacing(np.abs(want))


def _angles():
    rng = np.random.default_rng(3)
    k = np.arange(-400, 401) * (np.pi / 2)  # near the zeros of cos and sin: the reduction's hard cases
    return np.concatenate([
        rng.uniform(-4.0, 4.0, 300_000),  # link angles in a throw
        rng.uniform(-ACCURATE_TO, ACCURATE_TO, 100_000),
        k, np.nextafter(k, np.inf), np.nextafter(k, -np.inf),
        [0.0, -0.0, 5e-324, 1e-300, -1e-8, np.pi / 4, -np.pi / 4, ACCURATE_TO, -ACCURATE_TO],
    ])  # fmt: skip


def test_cos_sin_is_libm_to_one_ulp():
    x = _angles()
    c = np.empty_like(x)
    s = np.empty_like(x)
    _many(x, c, s)
    assert _ulps(c, np.cos(x)).max() <= 1.0
    assert _ulps(s, np.sin(x)).max() <= 1.0
    # mostly the very same double (the kernels are fdlibm's, libm correctly rounds)
    assert np.mean(c == np.cos(x)) > 0.9 and np.mean(s == np.sin(x)) > 0.9
    assert c[-9] == 1.0 and s[-9] == 0.0 and math.copysign(1.0, s[-8]) == -1.0  # sin(-0.0) = -0.0


def test_a_vector_loop_and_a_scalar_call_give_the_same_bits():
    x = _angles()[:20_000]
    c = np.empty_like(x)
    s = np.empty_like(x)
    _many(x, c, s)
    one = np.array([cos_sin(v) for v in x[:: 97]])  # each a call of the compiled function
    np.testing.assert_array_equal(one[:, 0], c[:: 97])
    np.testing.assert_array_equal(one[:, 1], s[:: 97])


@pytest.mark.parametrize("x", [math.nan, math.inf, -math.inf])
def test_nan_and_infinity_give_nan(x):
    c, s = cos_sin(x)
    assert math.isnan(c) and math.isnan(s)


def test_beyond_the_accurate_range_the_error_is_the_rounding_of_x():
    x = np.random.default_rng(4).uniform(1e6, 1e12, 10_000)
    c = np.empty_like(x)
    s = np.empty_like(x)
    _many(x, c, s)
    # cos is only known to |x| 2**-53 there (the rounding of x itself)
    tol = 4.0 * x * 2.0**-53
    assert np.all(np.abs(c - np.cos(x)) <= tol) and np.all(np.abs(s - np.sin(x)) <= tol)
    assert np.all(np.abs(c) <= 1.0) and np.all(np.abs(s) <= 1.0)
