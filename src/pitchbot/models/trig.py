"""cos and sin of a link angle in plain arithmetic, so that a loop over throws vectorizes.

The vertical plane's finger-link mode needs cos(theta) and sin(theta) at every stage
of every step (the gravity terms, the normal force).  Through libm they are a call a
throw, which keeps the lockstep engine's loops over its lanes scalar (a third of a
vertical batch's time in stop 26's profile).  :func:`cos_sin` is the same function as
arithmetic only (no branch, no call), so the compiler turns a loop of it into vector
code, and the scalar engine calls the very same function, so the two engines stay
equal bit for bit.

The method is fdlibm's (Sun Microsystems, 1993; as in FreeBSD's msun): the argument
reduced by the nearest multiple k of pi/2 (``__ieee754_rem_pio2``'s medium case with
its second round, pi/2 in three pieces, the reduced argument as a head and a tail), then the kernels
``__kernel_sin`` / ``__kernel_cos`` (their minimax polynomials on [-pi/4, pi/4], error
below 1 ulp) and the quadrant k mod 4.  Tested (``tests/test_trig.py``) against
``math.cos``/``math.sin``: within 1 ulp for |x| up to ``ACCURATE_TO``.  Beyond it the
reduction loses bits (k times the first piece of pi/2 is no longer exact): the error grows like
|x| 2**-53, the size of the rounding of x itself there, up to |x| of about 1e15 (past
that the values are meaningless; a link angle in a throw is a few radians).  NaN and
+-inf give NaN, as libm.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["ACCURATE_TO", "cos_sin", "cos_sin_inline"]

ACCURATE_TO = 8.0e5  # rad: |x| below this, cos_sin is within 1 ulp of libm (tests/test_trig.py)

_INV_PIO2 = 6.36619772367581382433e-01  # 2/pi
_PIO2_1 = 1.57079632673412561417e00  # the first 33 bits of pi/2
_PIO2_2 = 6.07710050630396597660e-11  # the next 33 bits
_PIO2_2T = 2.02226624879595063154e-21  # pi/2 - _PIO2_1 - _PIO2_2
_ROUND = 6755399441055744.0  # 1.5 * 2**52: (u + _ROUND) - _ROUND rounds u to an integer, |u| < 2**51

# __kernel_sin
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
# __kernel_cos
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@njit(cache=True, error_model="numpy")
def cos_sin(x: float) -> tuple[float, float]:
    """(cos x, sin x) of an angle x, rad: within 1 ulp of libm for |x| < ``ACCURATE_TO``.

    Arithmetic only, so a loop over many angles compiles to vector code; the same
    numbers in a vector loop and in a scalar call.
    """
    k = (x * _INV_PIO2 + _ROUND) - _ROUND  # the nearest integer to x / (pi/2)
    r0 = x - k * _PIO2_1  # exact for |k| < 2**20
    # pi/2 - _PIO2_1 in two more pieces (rem_pio2's second round, taken always: near a zero
    # of cos or sin the first round's x - k pi/2 keeps too few bits)
    w = k * _PIO2_2
    r = r0 - w
    w = k * _PIO2_2T - ((r0 - r) - w)
    y0 = r - w  # the reduced argument, |y0| <= pi/4 (about), as head y0 ...
    y1 = (r - y0) - w  # ... and tail y1
    z = y0 * y0
    zz = z * z
    # __kernel_sin(y0, y1)
    rs = _S2 + z * (_S3 + z * _S4) + z * zz * (_S5 + z * _S6)
    v = z * y0
    ks = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * _S1)
    # __kernel_cos(y0, y1)
    rc = z * (_C1 + z * (_C2 + z * _C3)) + zz * zz * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    one_hz = 1.0 - hz
    kc = one_hz + (((1.0 - one_hz) - hz) + (z * rc - y0 * y1))
    # the quadrant: x = k pi/2 + y; cos, sin of quadrant 0..3 are (kc, ks), (-ks, kc), (-kc, -ks), (ks, -kc)
    q = k - 4.0 * np.floor(0.25 * k)  # k mod 4 as a float (no integer conversion: none out of range)
    odd = q == 1.0 or q == 3.0
    c = ks if odd else kc
    s = kc if odd else ks
    if q == 1.0 or q == 2.0:
        c = -c
    if q >= 2.0:
        s = -s
    return c, s


# cos_sin is a plain call where the models use it (finger_link, finger_link_sliding): numba's own
# IR inlining of it into every user of the gravity terms cost ~70 s of the first simulate's compile
# (159-168 s CPU against 79-103 s, stop 28).  This IR-inlined twin (the same Python function, so the
# same numbers) is taken where the time goes: the lockstep engine's lane loop over the angles (without
# it that loop stays scalar) and the scalar engine's right-hand side (finger_link.accelerations_hot:
# a call there cost its vertical throws ~10 %).
cos_sin_inline = njit(error_model="numpy", inline="always")(cos_sin.py_func)
