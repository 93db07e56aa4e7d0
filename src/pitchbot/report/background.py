"""Work of ``pitchbot reproduce`` that runs beside the stages, in one worker process.

Two kinds of work need no result from the stage that follows them, so the pipeline
(:func:`pitchbot.report.pipeline.reproduce`) hands them to a second process while the main
one goes on computing (two cores: the planners and studies are mostly one thread):

- **figures**: a stage builds its figures through :func:`draw` (a module-level builder
  function and its arguments, pickled to the worker, which builds the figure once and saves
  it in every format);
- **independent stages** (``Stage.background``, the symbolic derivation): the whole stage runs
  in the worker from the start of the run.

A stage's marker (what makes a rerun reuse it) is written only once its figures are on disk,
so an interrupted run still redoes exactly the stages that are not complete.  Without an
active :class:`Background` (a library call of a stage function, a test), :func:`draw` draws
at once in the calling process.  The figures and numbers are the same either way: the same
functions run on the same arguments.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future
from pathlib import Path
from typing import Any

__all__ = ["Background", "active", "call", "draw", "pending", "result"]

_active: Background | None = None
_pending: list[Future] | None = None


class Background:
    """One worker process (spawned on first use) and the work handed to it.

    Parameters
    ----------
    workers : int
        Worker processes (default 1: the second core of a two-core machine).
    """

    def __init__(self, workers: int = 1) -> None:
        self.workers = workers
        self._pool: Any = None
        self.busy_s = 0.0

    def submit(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Future:
        """Run ``fn(*args, **kwargs)`` in the worker; ``fn`` and the arguments must pickle."""
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            # spawn, not fork: the parent may hold numba's worker threads; the worker ends itself
            # when the parent dies (a SIGKILLed reproduce leaves no process behind)
            self._pool = ProcessPoolExecutor(
                self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_watch_parent,
                initargs=(os.getpid(),),
            )
        fut = self._pool.submit(_timed, fn, args, kwargs)
        fut.add_done_callback(self._count)
        return fut

    def _count(self, fut: Future) -> None:
        if not fut.cancelled() and fut.exception() is None:
            self.busy_s += fut.result()[1]

    def close(self, cancel: bool = False) -> None:
        """Wait for the work handed out (or drop what has not started, with ``cancel``)."""
        if self._pool is not None:
            if cancel:  # stop the work in progress too (a failed or interrupted run)
                for proc in list(getattr(self._pool, "_processes", {}).values()):
                    proc.terminate()
            self._pool.shutdown(wait=not cancel, cancel_futures=cancel)
            self._pool = None


def _watch_parent(parent: int, every_s: float = 0.5) -> None:
    """In the worker: a daemon thread that ends the process once ``parent`` (a pid) is gone.

    A killed parent (SIGKILL, no clean-up) would otherwise leave the worker waiting on its call
    queue for ever; a dead parent's child is re-parented, so ``os.getppid()`` changes.
    """
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every_s)
        os._exit(0)

    threading.Thread(target=watch, name="pitchbot-parent-watch", daemon=True).start()


def _timed(fn: Callable[..., Any], args: tuple, kwargs: dict) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def result(fut: Future) -> Any:
    """The value of work handed to :meth:`Background.submit` (re-raises its error)."""
    return fut.result()[0]


@contextlib.contextmanager
def active(bg: Background | None) -> Iterator[None]:
    """Make ``bg`` the worker that :func:`draw` hands figures to (None: draw at once)."""
    global _active
    old, _active = _active, bg
    try:
        yield
    finally:
        _active = old


@contextlib.contextmanager
def pending() -> Iterator[list[Future]]:
    """Collect the figures handed out inside the block (the caller waits for them)."""
    global _pending
    old, _pending = _pending, []
    try:
        yield _pending
    finally:
        _pending = old


def draw_now(builder: Callable[..., Any], args: Sequence[Any], paths: Sequence[Path | str],
             save: dict[str, Any], kwargs: dict[str, Any] | None = None) -> None:  # fmt: skip
    """Build ``builder(*args, **kwargs)`` (a matplotlib Figure) once and save it to each path."""
    from pitchbot.outputs import save_figure

    fig = builder(*args, **(kwargs or {}))
    for p in paths:
        save_figure(fig, Path(p), **save)


def draw(builder: Callable[..., Any], args: Sequence[Any], paths: Sequence[Path | str],
         kwargs: dict[str, Any] | None = None, **save: Any) -> None:  # fmt: skip
    """Draw a figure into ``paths``: in the worker when one is active, else at once.

    Parameters
    ----------
    builder : callable
        A module-level function returning a :class:`matplotlib.figure.Figure`.
    args, kwargs
        Its arguments (picklable).
    paths : sequence of path
        Files to save it to (format by extension).
    **save
        Keyword arguments of ``savefig`` (``dpi``, ``bbox_inches``).
    """
    if _active is None or _pending is None:
        draw_now(builder, args, paths, save, kwargs)
        return
    _pending.append(_active.submit(draw_now, builder, tuple(args), [str(p) for p in paths], save, kwargs))


def call(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
    """Run ``fn(*args, **kwargs)`` (a module-level function that writes figure files) in the
    worker when one is active, else at once; its return value is not kept."""
    if _active is None or _pending is None:
        fn(*args, **kwargs)
        return
    _pending.append(_active.submit(fn, *args, **kwargs))
