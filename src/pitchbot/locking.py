"""An exclusive lock file that is removed when released (POSIX ``flock``).

Two processes that write the same output (a search filling a cache, two
``pitchbot reproduce`` into one folder) take turns on ``.NAME.lock`` beside it.
The holder removes the file before it lets go, so no empty ``.X.lock`` files
are left behind.  Removing a lock file races with a process that opened it
and is waiting: that process would then hold a lock on a file nobody else can
see.  So, after taking the lock, a process checks that the path still names the
file it locked, and starts again on the new file if not.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

__all__ = ["LockHeld", "exclusive_lock"]


class LockHeld(Exception):
    """Raised by :func:`exclusive_lock` with ``blocking=False`` when another process holds the lock."""


@contextlib.contextmanager
def exclusive_lock(path: str | Path, blocking: bool = True) -> Iterator[bool]:
    """Hold an exclusive lock on the file ``path`` (created if missing, removed on release).

    Parameters
    ----------
    path : path
        The lock file.
    blocking : bool
        Wait for another holder (True) or raise :class:`LockHeld` (False).

    Yields
    ------
    bool
        True if another process held the lock first (this one waited).

    Raises
    ------
    LockHeld
        ``blocking`` is False and the lock is held.
    OSError
        The lock file cannot be created.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield False
        return
    path = Path(path)
    waited = False
    while True:
        fh = open(path, "a")  # noqa: SIM115 - closed below on every path
        try:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                if not blocking:
                    raise LockHeld(str(path)) from None
                waited = True
                fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                same = os.fstat(fh.fileno()).st_ino == os.stat(path).st_ino
            except FileNotFoundError:
                same = False
        except BaseException:
            fh.close()
            raise
        if same:
            break
        fh.close()  # the holder before us removed the file: lock the new one
    try:
        yield waited
    finally:
        with contextlib.suppress(OSError):
            path.unlink()
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()
