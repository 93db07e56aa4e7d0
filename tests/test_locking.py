"""The lock file of searches and reports: exclusive, taken in turns, removed on release."""

from __future__ import annotations

import os
import threading
import time

import pytest

from pitchbot.locking import LockHeld, exclusive_lock


def test_lock_is_exclusive_and_removed(tmp_path):
    path = tmp_path / ".x.lock"
    with exclusive_lock(path) as waited:
        assert not waited and path.exists()
        with pytest.raises(LockHeld), exclusive_lock(path, blocking=False):
            pass
    assert not path.exists()


def test_a_waiter_gets_the_lock_after_the_file_is_removed(tmp_path):
    # the holder removes the file on release; the waiter must not end up holding a lock on the
    # removed file while a third process locks a new one
    path = tmp_path / ".x.lock"
    got = {}
    inside = threading.Event()

    def waiter() -> None:
        with exclusive_lock(path) as waited:
            got["waited"] = waited
            got["same_file"] = os.stat(path).st_ino
            inside.set()
            time.sleep(0.3)

    with exclusive_lock(path):
        t = threading.Thread(target=waiter)
        t.start()
        time.sleep(0.2)
        assert not inside.is_set()  # still waiting
    assert inside.wait(5)
    with pytest.raises(LockHeld), exclusive_lock(path, blocking=False):
        pass  # the waiter holds the lock on the file that is there now
    t.join()
    assert got["waited"] is True
    assert not path.exists()
