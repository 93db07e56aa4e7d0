"""Start-up of a command: what is imported when, so that ``pitchbot simulate`` starts quickly.

numba imports scipy twice without needing it here: ``import numba`` checks scipy's version
(``import scipy``, about 10 ms), and its CPU target, when it first loads or compiles a function (a
cache load included), imports :mod:`numba.np.arraymath`, whose BLAS probe (``_HAVE_BLAS``) runs
``import scipy.linalg.cython_blas``, which imports the whole of ``scipy.linalg``: 0.14 s of every
``pitchbot simulate`` at load 2, 0.65 s at load 12.  :func:`load_numba_without_scipy` runs both
imports with scipy hidden; an import of it then fails, which numba takes as "no scipy".

Why that is safe: the compiled engine calls no BLAS (no ``np.dot``, ``@`` or ``np.linalg`` in
jitted code).  The probe's answer only decides that ``np.convolve``/``np.correlate`` in jitted
code use numba's own loop for their inner product; ``np.dot`` and ``np.linalg`` in jitted code
still compile (they import scipy then), and scipy imports as usual afterwards.

This module is not part of the engine's numba cache digest
(:func:`pitchbot.engine.drop_stale_numba_cache`), so changing it does not recompile the engine.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["load_numba_without_scipy"]


class _NoScipy:
    """A meta-path finder that makes ``import scipy...`` fail while it is installed."""

    def find_spec(self, name: str, path: object = None, target: object = None) -> None:
        if name == "scipy" or name.startswith("scipy."):
            raise ImportError(f"{name} is not imported while numba loads (pitchbot.startup)")
        return None


def load_numba_without_scipy() -> None:
    """Import numba and :mod:`numba.np.arraymath` with scipy hidden (see the module's notes).

    Each step is skipped when its module, or the scipy module it would import, is loaded already,
    so calling it again, or after scipy was imported for another reason, costs nothing.  Called by
    ``pitchbot simulate`` and by ``pitchbot.simulate`` (the library's first use of the engine).
    """
    steps = (("numba", "scipy"), ("numba.np.arraymath", "scipy.linalg"))
    for module, avoided in steps:
        if module in sys.modules or avoided in sys.modules:
            continue
        finder = _NoScipy()
        sys.meta_path.insert(0, finder)
        try:
            importlib.import_module(module)
        finally:
            sys.meta_path.remove(finder)
