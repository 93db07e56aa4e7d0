"""Progress bars and status lines: on stderr, and only when stderr is a terminal.

Every sign of life pitchbot gives while it works goes through this module, so
that stdout carries results only (``--json`` stdout is one JSON document, always)
and a log file or a pipe never fills with bar redraws:

- :func:`status` prints one line on stderr when stderr is a terminal;
- :func:`throw_bar` is the search's bar (throws done, throws/s, time left);
- :class:`StepBar` is a bar over the steps of a long job (a study's throws, a
  video's frames, the report's stages); library functions take a plain callback
  ``progress(done, total, what)`` (:data:`ProgressCallback`) so that they know
  nothing of rich, and the CLI passes :meth:`StepBar.update`.

Bars are drawn with rich on a ``Console(stderr=True)`` and fitted to the
terminal's width: at 80 columns or fewer the words "throws", "elapsed" and
"left" are dropped and the bar shrinks, so the line never wraps or cuts numbers.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any

__all__ = [
    "ProgressCallback",
    "StepBar",
    "quiet",
    "status",
    "stderr_console",
    "stderr_is_terminal",
    "throw_bar",
]

ProgressCallback = Callable[[int, int, str], None]
"""``progress(done, total, what)``: ``done`` of ``total`` steps finished, ``what`` the step under way."""


_QUIET = False


def quiet(flag: bool = True) -> None:
    """Silence (or, with False, allow again) every bar and status line of this process (``--quiet``)."""
    global _QUIET
    _QUIET = bool(flag)


def stderr_is_terminal() -> bool:
    """True when stderr is an interactive terminal and progress is not silenced (see :func:`quiet`)."""
    if _QUIET:
        return False
    try:
        return sys.stderr is not None and sys.stderr.isatty()
    except (AttributeError, ValueError):  # closed or replaced stream
        return False


def stderr_console() -> Any:
    """A rich ``Console`` on stderr (never stdout)."""
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def status(message: str) -> None:
    """Print one status line on stderr, only when stderr is a terminal."""
    if stderr_is_terminal():
        print(message, file=sys.stderr, flush=True)


def _width() -> int:
    try:
        return os.get_terminal_size(sys.stderr.fileno()).columns
    except (OSError, AttributeError, ValueError):
        return 80


def _columns(unit: str | None, width: int) -> list[Any]:
    """Bar columns that fit ``width``: the words are dropped on narrow terminals."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        ProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.table import Column
    from rich.text import Text

    wide = width > 100

    class Speed(ProgressColumn):
        def render(self, task):  # noqa: ANN001, ANN202
            s = task.finished_speed or task.speed
            text = "--" if s is None else f"{s:,.0f}"
            return Text(f"{text} {unit}/s" if wide else f"{text}/s")

    cols: list[Any] = [
        TextColumn("[bold]{task.description}", table_column=Column(no_wrap=True, overflow="ellipsis")),
        BarColumn(bar_width=None, table_column=Column(ratio=1, min_width=4)),
        MofNCompleteColumn(table_column=Column(no_wrap=True)),
    ]
    if unit is not None:
        if wide:
            cols.append(TextColumn(unit))
        cols.append(Speed(table_column=Column(no_wrap=True)))
    else:
        cols.append(TextColumn("{task.fields[what]}", table_column=Column(no_wrap=True, overflow="ellipsis",
                                                                          ratio=1)))  # fmt: skip
    if wide:
        cols += [TextColumn("elapsed"), TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn()]
    else:
        cols += [TimeElapsedColumn()] if unit is None else [TimeRemainingColumn()]
    return cols


def _progress(unit: str | None) -> Any:
    from rich.progress import Progress

    console = stderr_console()
    return Progress(*_columns(unit, console.width), console=console, transient=False, expand=True)


def throw_bar(label: str, total: int, done: int = 0) -> Any:
    """A started rich ``Progress`` on stderr counting throws (the caller stops it).

    Parameters
    ----------
    label : str
        Task description ("search").
    total, done : int
        Throws in all and already finished (a resumed search).

    Returns
    -------
    (rich.progress.Progress, task id)
    """
    bar = _progress("throws")
    bar.start()
    return bar, bar.add_task(label, total=total, completed=done)


class StepBar:
    """A progress bar over the steps of one job, on stderr when stderr is a terminal.

    Use as a context manager; pass :meth:`update` as the ``progress`` callback of
    a library function.  When stderr is not a terminal (or ``enabled`` is false)
    every method does nothing.

    Parameters
    ----------
    label : str
        What the job is ("study independent").
    total : int
        Steps expected (the callback may change it).
    enabled : bool
        Show the bar at all (e.g. false with ``--quiet``); it is never shown when
        stderr is not a terminal.
    """

    def __init__(self, label: str, total: int = 1, enabled: bool = True) -> None:
        self.label = label
        self.total = max(1, int(total))
        self.enabled = bool(enabled) and stderr_is_terminal()
        self._bar: Any = None
        self._task: Any = None

    def __enter__(self) -> StepBar:
        if self.enabled:
            self._bar = _progress(None)
            self._bar.start()
            self._task = self._bar.add_task(self.label, total=self.total, what="")
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def update(self, done: int, total: int, what: str = "") -> None:
        """Show ``done`` of ``total`` steps finished, ``what`` under way."""
        if self._bar is not None:
            self._bar.update(self._task, completed=done, total=max(1, total), what=what)

    def close(self) -> None:
        """Stop drawing (idempotent)."""
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
