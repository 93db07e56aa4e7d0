"""The C math library's current entry points for the compiled engine (glibc's exp, log and pow).

numba's JIT links ``exp``, ``exp2``, ``log``, ``log2`` and ``pow`` to glibc's versions of the
old ABI (``exp@GLIBC_2.2.5``, ...): wrappers kept for old binaries, which call the same
function as the current versions (``exp@@GLIBC_2.29``, ...) and then check the result for
SVID-style error handling.  Seen in stop 30's profiles: ``__pow_compat`` (``w_pow_compat.c``)
called from the lockstep block, and an ``exp`` frame above ``__ieee754_exp_fma`` taking a
third of exp's time.  Measured in a compiled loop of a million calls (stop 30, one thread):
exp 9.1-10.8 ns a call through the wrapper, 5.5-5.7 ns without it; pow 22-24 ns, 15.5 ns;
the same results bit for bit (the wrapper only inspects them).

:func:`bind_current_libm` points the JIT's symbols at the current versions
(``llvmlite.binding.add_symbol``: the addresses ``dlsym`` gives, which are the current
versions), so code compiled or loaded from numba's cache afterwards calls them.  It runs
when :mod:`pitchbot.engine.core` is imported (:func:`pitchbot.engine.announce_compiles`),
before anything of the engine compiles or loads.  Elsewhere than Linux with glibc it does
nothing.
"""

from __future__ import annotations

import ctypes
import sys

__all__ = ["LIBM_NAMES", "bind_current_libm"]

# glibc 2.29 gave these new versions without the error-handling wrapper
LIBM_NAMES = ("exp", "exp2", "log", "log2", "pow")


def bind_current_libm() -> dict[str, int]:
    """Link the JIT's libm calls in :data:`LIBM_NAMES` to the C library's current versions.

    Returns the addresses bound, by name (empty where there is no ``libm.so.6``: not Linux,
    or another C library).  Calling it again binds the same addresses.
    """
    if not sys.platform.startswith("linux"):
        return {}
    try:
        libm = ctypes.CDLL("libm.so.6")
    except OSError:
        return {}
    import llvmlite.binding as llvm

    bound = {}
    for name in LIBM_NAMES:
        fn = getattr(libm, name, None)
        if fn is None:
            continue
        address = ctypes.cast(fn, ctypes.c_void_p).value
        if address:
            llvm.add_symbol(name, address)
            bound[name] = address
    return bound
