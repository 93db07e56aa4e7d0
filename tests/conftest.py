"""Test-session settings shared by every test module."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

# The planners fall back on an atlas cached in $PITCHBOT_CACHE (default ~/.cache/pitchbot).
# Tests get a cache of their own, shared by the xdist workers of one run (the search
# serialises concurrent builds with a lock), so they neither read nor fill the user's.
_run = os.environ.get("PYTEST_XDIST_TESTRUNUID") or f"pid{os.getpid()}"
os.environ["PITCHBOT_CACHE"] = str(Path(tempfile.gettempdir()) / f"pitchbot-test-cache-{_run}")


def _compile_simulate() -> None:
    """What ``pitchbot.simulate`` and the scalar batch compile: core.simulate_one, core.simulate_many."""
    import pitchbot
    from pitchbot.simulate import EngineOptions

    pitchbot.simulate([0.451, 0.364, 0.628, 0.170])
    pitchbot.simulate_batch(np.full((2, 4), 0.3), options=EngineOptions(batch_engine="scalar"))


def _compile_lockstep() -> None:
    """The lockstep engine's blocks alone (lockstep.simulate_many_lockstep, the first of its two
    passes; the second is core.simulate_many, which _compile_simulate compiles), with the argument
    types pitchbot.simulate.BatchSimulator.run gives it."""
    from pitchbot.engine import core, lockstep
    from pitchbot.hybrid import MAX_SEGMENTS
    from pitchbot.params import RobotParams
    from pitchbot.simulate import BatchSimulator, EngineOptions

    sim = BatchSimulator(RobotParams(), options=EngineOptions(batch_engine="lockstep"))
    n = 8
    W = np.full((n, 4), 0.3)
    seq = np.empty((n, MAX_SEGMENTS), dtype=np.int64)
    seq_t = np.empty((n, MAX_SEGMENTS))
    stats = np.zeros((n, lockstep.N_STATS))
    starts = np.empty((n, core.N_RESUME))
    basis, P, opts = sim.engine_arrays
    lanes = np.int64(lockstep.LANES)
    lockstep.simulate_many_lockstep(W, basis, P, opts, seq, seq_t, stats, starts, lanes, 1.0)


@pytest.fixture(scope="session", autouse=True)
def compiled_engine(tmp_path_factory) -> None:
    """Compile the engine once a run, before the first test, and share it through numba's disk cache.

    On a fresh clone nothing is cached, and every process that meets a jitted function before
    its cache file exists compiles it again: both xdist workers at once, and the pitchbot
    subprocesses some tests start (each a minute or two of CPU).  So each part is compiled
    under a file lock of the run's shared temp folder by one worker (gw0 the scalar path,
    gw1 the lockstep blocks, at the same time on two cores), and every worker waits for both
    before its first test; a later process loads the cache.  With a warm cache it costs the
    loading only.
    """
    import fcntl

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    parts = [("simulate", _compile_simulate), ("lockstep", _compile_lockstep)]
    if os.environ.get("PYTEST_XDIST_WORKER", "gw0") != "gw0":
        parts.reverse()
    for name, compile_part in parts:
        done = shared / f"compiled-{name}.done"
        with open(shared / f"compiled-{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not done.exists():
                compile_part()
                done.write_text("ok")
