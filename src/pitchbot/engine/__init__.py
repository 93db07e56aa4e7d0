"""The numerical engine: the compiled hybrid integrator (:mod:`pitchbot.engine.core`),
its Butcher tableau (:mod:`pitchbot.engine.tableau`) and the slow scipy reference
(:mod:`pitchbot.engine.reference`)."""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

__all__ = ["drop_stale_numba_cache", "engine_fingerprint"]


@functools.cache
def engine_fingerprint() -> str:
    """A short hash of the source of everything that decides a throw's numbers.

    It covers the compiled engine, the contact models, the torque command and
    the parameter packing, so stored results (cached atlases, resumable search
    parts) made by other code are not mistaken for this code's, even within one
    pitchbot version.
    """
    return _digest(_engine_sources())


def _engine_sources(root: Path | None = None) -> list[Path]:
    root = root or Path(__file__).resolve().parent.parent
    return sorted(
        [*root.joinpath("engine").glob("core.py"), *root.joinpath("engine").glob("tableau.py"),
         *root.joinpath("engine").glob("lockstep.py"), *root.joinpath("engine").glob("recontact.py"),
         *root.joinpath("models").glob("*.py"), root / "torque.py", root / "params.py",
         root / "hybrid.py"]
    )  # fmt: skip


def _digest(files: list[Path]) -> str:
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


CACHE_MARKER = "pitchbot-numba-sources"


def drop_stale_numba_cache(root: Path | None = None) -> bool:
    """Remove pitchbot's numba cache files when any source they were compiled from changed.

    numba's on-disk cache (``cache=True``) checks only the file of the function
    itself: an engine function that inlines the torque (``torque.py``) or reads
    the packed-parameter indices (``models/common.py``) would load a stale
    compile after only those files changed.  So the digest of every file the
    compiled code is built from is kept in ``engine/__pycache__`` next to
    numba's files, and when it differs every ``*.nbi``/``*.nbc`` file of the
    package is removed (the next call compiles, with the usual notice).  Runs
    once a process, before anything compiles; a read-only install is left as it
    is.  Returns whether files were removed.

    Parameters
    ----------
    root : Path, optional
        The package folder (default: this pitchbot's).
    """
    root = root or Path(__file__).resolve().parent.parent
    try:
        sources = set(_engine_sources(root))
        for path in root.rglob("*.py"):
            text = path.read_text(encoding="utf-8", errors="replace")
            if "njit(" in text or "@intrinsic" in text:  # compiled code, or code generated into it
                sources.add(path)
        digest = _digest(sorted(sources))
        marker = root / "engine" / "__pycache__" / CACHE_MARKER
        if marker.is_file() and marker.read_text().strip() == digest:
            return False
        removed = False
        for cache in root.rglob("__pycache__"):
            for f in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
                f.unlink(missing_ok=True)
                removed = True
        marker.parent.mkdir(exist_ok=True)
        tmp = marker.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(digest + "\n")
        os.replace(tmp, marker)
        return removed
    except OSError:
        return False


COMPILE_MESSAGE = "pitchbot: compiling the engine (first run only, about two minutes; longer when busy)"
_compile_listener = None


def announce_compiles(stream=None) -> None:
    """Print :data:`COMPILE_MESSAGE` on stderr (once a process) when numba compiles pitchbot code.

    numba caches the compiled engine on disk (``cache=True``); a compile happens
    on the first run, after an engine change, or when the cache is unusable
    (another CPU, another numba).  The first ``pitchbot simulate`` compiles for about
    130 s of CPU time (``benchmarks/compile.py``; the wall time on a loaded machine is
    several times that), so it is never silent.
    numba's ``numba:compile`` event fires only for a real compile, not for a
    cache load.  Installed on import of :mod:`pitchbot.engine.core`; calling it
    again does nothing.  It also links the JIT's exp, log and pow to the C
    library's current versions first (:mod:`pitchbot.engine.libm`).

    Parameters
    ----------
    stream : file-like, optional
        Where to write (default: ``sys.stderr`` at the time of the compile).
    """
    global _compile_listener
    if _compile_listener is not None:
        return
    drop_stale_numba_cache()
    from pitchbot.engine.libm import bind_current_libm

    bind_current_libm()  # exp, log, pow without glibc's compat wrappers (pitchbot.engine.libm)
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
