"""The numerical engine: the compiled hybrid integrator (:mod:`pitchbot.engine.core`),
its Butcher tableau (:mod:`pitchbot.engine.tableau`) and the slow scipy reference
(:mod:`pitchbot.engine.reference`)."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

__all__ = ["engine_fingerprint"]


@functools.cache
def engine_fingerprint() -> str:
    """A short hash of the source of everything that decides a throw's numbers.

    It covers the compiled engine, the contact models, the torque command and
    the parameter packing, so stored results (cached atlases, resumable search
    parts) made by other code are not mistaken for this code's, even within one
    pitchbot version.
    """
    root = Path(__file__).resolve().parent.parent
    files = sorted(
        [*root.joinpath("engine").glob("core.py"), *root.joinpath("engine").glob("tableau.py"),
         *root.joinpath("engine").glob("lockstep.py"),
         *root.joinpath("models").glob("*.py"), root / "torque.py", root / "params.py",
         root / "hybrid.py"]
    )  # fmt: skip
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


COMPILE_MESSAGE = "pitchbot: compiling the engine (first run only, about a minute)"
_compile_listener = None


def announce_compiles(stream=None) -> None:
    """Print :data:`COMPILE_MESSAGE` on stderr (once a process) when numba compiles pitchbot code.

    numba caches the compiled engine on disk (``cache=True``); a compile happens
    on the first run, after an engine change, or when the cache is unusable
    (another CPU, another numba).  It takes about a minute, so it is never silent.
    numba's ``numba:compile`` event fires only for a real compile, not for a
    cache load.  Installed on import of :mod:`pitchbot.engine.core`; calling it
    again does nothing.

    Parameters
    ----------
    stream : file-like, optional
        Where to write (default: ``sys.stderr`` at the time of the compile).
    """
    global _compile_listener
    if _compile_listener is not None:
        return
    import sys

    from numba.core import event

    class _Listener(event.Listener):
        announced = False

        def on_start(self, ev) -> None:  # noqa: ANN001
            if self.announced:
                return
            dispatcher = (ev.data or {}).get("dispatcher")
            module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
            if module.startswith("pitchbot"):
                self.announced = True
                print(COMPILE_MESSAGE, file=stream or sys.stderr, flush=True)

        def on_end(self, ev) -> None:  # noqa: ANN001
            pass

    _compile_listener = _Listener()
    event.register("numba:compile", _compile_listener)
