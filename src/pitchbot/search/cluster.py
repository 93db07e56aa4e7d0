"""Dask distributed as the parallel back end of the global search.

The unit of work is the runner's chunk (:mod:`pitchbot.search.run`): a Dask
task simulates the throws of one chunk on a worker and writes them as a part
file into the search's :class:`~pitchbot.search.store.PartStore` (a folder
or fsspec URL every worker can reach); the client only keeps track of which
chunks are done and, at the end, merges the parts in chunk order exactly as
the in-process path does.  Rows are a pure function of the search, so the
atlas is the same on every back end: rows, order and metadata, except the
recorded ``backend`` and the timings.

- ``ClusterSpec("local", workers=N)``: a :class:`distributed.LocalCluster`
  of N worker processes on 127.0.0.1 (one task at a time each; the numba
  engine inside a task uses ``cores // N`` threads).
- ``ClusterSpec("tcp://HOST:PORT")``: an existing scheduler (``dask
  scheduler``, dask-jobqueue, dask-kubernetes, ...).  Workers need the same
  pitchbot (version and engine source); a task on a worker with other code
  fails instead of writing different numbers.

Worker failure: each task is retried (``retries``) and Dask reschedules the
tasks of a worker that dies; a killed client leaves the finished parts in the
store, and the same command resumes from them.

Numba on workers: the engine is compiled with ``cache=True``; before the
chunks fan out, one warm-up task runs on one worker, so that a cold cache is
compiled once and written to disk, and every other worker sharing that
installation (every LocalCluster worker, or nodes on a shared filesystem)
loads it instead of recompiling.  :func:`worker_engine_stats` reports cache
hits and misses per worker.

Use from Python::

    from pitchbot.search import make_search_spec, run_search
    from pitchbot.search.cluster import ClusterSpec, use_cluster

    with use_cluster(ClusterSpec("local", workers=2)):
        run_search(make_search_spec("paper"), out="paper.parquet")

or pass ``backend=ClusterSpec(...)`` (or a :class:`distributed.Client`) to
:func:`~pitchbot.search.run.run_search`.  A script that starts a local
cluster needs the ``if __name__ == "__main__":`` guard: the workers are new
Python processes that import the script's main module (multiprocessing
"spawn").
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
import math
import os
import re
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from pitchbot.params import ParameterError, RobotParams

__all__ = [
    "ChunkJob",
    "ClusterError",
    "ClusterSpec",
    "DaskBackend",
    "current_backend",
    "parse_cluster",
    "simulate_chunk",
    "use_cluster",
    "worker_engine_stats",
]

#: Seconds to wait for a scheduler (and, for a local cluster, its workers) by default.
DEFAULT_TIMEOUT_S = 10.0

#: Environment variable of a worker: numba threads per chunk task (default: numba's own default).
ENGINE_THREADS_ENV = "PITCHBOT_ENGINE_THREADS"

#: Times a failed chunk task is retried (on any worker) before the search stops.
RETRIES = 3

_ADDRESS_RE = re.compile(r"^(tcp|tls)://(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9._-]+):(\d{1,5})$")


class ClusterError(RuntimeError):
    """A chunk failed on the cluster even after its retries (the parts already written stay)."""


@dataclass(frozen=True)
class ClusterSpec:
    """Which Dask cluster to run a search on.

    Attributes
    ----------
    scheduler : str
        ``"local"`` (a LocalCluster started and stopped here) or a scheduler
        address ``tcp://HOST:PORT`` / ``tls://HOST:PORT``.
    workers : int or None
        Worker processes of a local cluster (default: one per core); must be
        None for an address.
    timeout_s : float
        Seconds to wait for the scheduler to answer (s).
    """

    scheduler: str = "local"
    workers: int | None = None
    timeout_s: float = DEFAULT_TIMEOUT_S

    def __post_init__(self) -> None:
        scheduler, workers, timeout_s = _validate(self.scheduler, self.workers, self.timeout_s)
        object.__setattr__(self, "scheduler", scheduler)
        object.__setattr__(self, "timeout_s", timeout_s)

    @property
    def is_local(self) -> bool:
        return self.scheduler == "local"


def parse_cluster(
    scheduler: str | None, workers: int | None, timeout_s: float = DEFAULT_TIMEOUT_S
) -> ClusterSpec | None:
    """Check the ``--scheduler`` / ``--workers`` / ``--scheduler-timeout`` values.

    Parameters
    ----------
    scheduler : str or None
        ``"local"``, ``tcp://HOST:PORT``, ``tls://HOST:PORT`` or None.
    workers : int or None
        Local worker processes (>= 1); given alone, it means ``local``.
    timeout_s : float
        Seconds to wait for the scheduler (> 0).

    Returns
    -------
    ClusterSpec or None
        None for the in-process path (neither option given).

    Raises
    ------
    ParameterError
        A malformed address, ``--workers`` with an address, or a bad number.
    """
    if scheduler is None and workers is None:
        return None
    return ClusterSpec(*_validate(scheduler, workers, timeout_s))


def _validate(
    scheduler: str | None, workers: int | None, timeout_s: float
) -> tuple[str, int | None, float]:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"--workers {workers!r}; allowed: an integer >= 1")
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)) or not (
        math.isfinite(timeout_s) and timeout_s > 0
    ):
        raise ParameterError(f"--scheduler-timeout {timeout_s!r}; allowed: a number of seconds > 0")
    sched = "local" if scheduler is None else str(scheduler).strip()
    if sched != "local":
        m = _ADDRESS_RE.match(sched)
        if not m or not 0 < int(m.group(3)) < 65536:
            raise ParameterError(
                f"--scheduler {scheduler!r}; allowed: local, or a scheduler address tcp://HOST:PORT "
                "(or tls://HOST:PORT), e.g. tcp://127.0.0.1:8786"
            )
        if workers is not None:
            raise ParameterError(
                f"--workers {workers} with --scheduler {sched}; allowed: --workers only with a local "
                "cluster (an existing cluster has its own workers)"
            )
    return sched, workers, float(timeout_s)


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _code_identity() -> dict[str, str]:
    from pitchbot import __version__
    from pitchbot.engine import engine_fingerprint

    return {"version": __version__, "engine": engine_fingerprint()}


@dataclass
class ChunkJob:
    """One chunk of a search, as shipped to a worker.

    Attributes
    ----------
    store : PartStore
        Where the part file goes.
    stage, start, stop : int
        The search stage (0 first, 1 refinement) and the row range [start, stop).
    source : object
        Stage 0: the first-stage spec (points regenerated on the worker from
        ``source.points(start, stop)``); stage 1: the chunk's points, an
        array of shape (stop - start, n_weights).
    params, plane, options :
        As in :func:`pitchbot.simulate_batch`.
    code : dict
        pitchbot version and engine fingerprint of the client.
    """

    store: Any
    stage: int
    start: int
    stop: int
    source: Any
    params: RobotParams
    plane: str
    options: Any
    code: dict[str, str]

    @property
    def key(self) -> str:
        return f"s{self.stage}-{self.start:012d}-{self.stop:012d}"


_ENGINE_LOCK = threading.Lock()


def simulate_chunk(job: ChunkJob) -> tuple[int, int, int, float, float]:
    """Run on a worker: simulate one chunk and write its part file.

    Returns
    -------
    (stage, start, stop, simulate_s, write_s)
        The chunk, and the seconds spent simulating it and writing its part.

    Raises
    ------
    RuntimeError
        The worker runs other pitchbot code than the client.
    """
    from pitchbot.search.atlas import batch_table
    from pitchbot.search.run import MANIFEST, part_name
    from pitchbot.simulate import simulate_batch

    mine = _code_identity()
    if mine != job.code:
        raise RuntimeError(
            f"worker runs pitchbot {mine['version']} (engine {mine['engine']}), the client "
            f"{job.code['version']} (engine {job.code['engine']}); install the same pitchbot on every worker"
        )
    if not job.store.exists(MANIFEST):
        raise RuntimeError(
            f"worker cannot see {job.store}/{MANIFEST}: the parts folder is not shared with the client; "
            "put it on a shared filesystem or an fsspec URL (--parts)"
        )
    t0 = time.perf_counter()
    W = job.source if isinstance(job.source, np.ndarray) else job.source.points(job.start, job.stop)
    # one engine call at a time per process: numba's parallel region is not re-entrant
    with _ENGINE_LOCK, _engine_threads():
        batch = simulate_batch(W, params=job.params, plane=job.plane, options=job.options)
    t1 = time.perf_counter()
    job.store.write_table(part_name(job.stage, job.start, job.stop), batch_table(batch, stage=job.stage))
    return job.stage, job.start, job.stop, t1 - t0, time.perf_counter() - t1


@contextlib.contextmanager
def _engine_threads() -> Iterator[None]:
    """Numba threads for one task: ``$PITCHBOT_ENGINE_THREADS`` if set (a local cluster sets it to
    cores // workers), else numba's default (``$NUMBA_NUM_THREADS`` or all cores)."""
    import numba

    want = os.environ.get(ENGINE_THREADS_ENV, "").strip()
    if not want.isdigit() or int(want) < 1:
        yield
        return
    old = numba.get_num_threads()
    numba.set_num_threads(min(int(want), numba.config.NUMBA_NUM_THREADS))
    try:
        yield
    finally:
        numba.set_num_threads(old)


def _warm_engine() -> dict[str, int]:
    """Run on a worker: one throw through each batch engine (compiles or loads the numba cache)."""
    from pitchbot.simulate import EngineOptions, simulate_batch

    with _ENGINE_LOCK, _engine_threads():
        # the engine "auto" uses (the lockstep engine compiles only when a run forces it)
        w = np.array([[0.451, 0.364, 0.628, 0.170]])
        simulate_batch(w, options=EngineOptions(batch_engine="scalar"))
    return _engine_stats()


def _engine_stats() -> dict[str, int]:
    from pitchbot.engine import core, lockstep

    both = (core.simulate_many.stats, lockstep.simulate_many_lockstep.stats)  # the two batch engines
    return {
        "cache_hits": int(sum(sum(stats.cache_hits.values()) for stats in both)),
        "cache_misses": int(sum(sum(stats.cache_misses.values()) for stats in both)),
        "engine_threads": int(os.environ.get(ENGINE_THREADS_ENV, "0") or 0)
        or int(__import__("numba").config.NUMBA_NUM_THREADS),
        "pid": os.getpid(),
    }


class DaskBackend:
    """An open connection to a Dask cluster that runs search chunks.

    Parameters
    ----------
    spec : ClusterSpec, optional
        What to open (ignored when ``client`` is given).
    client : distributed.Client, optional
        An existing client to use (not closed by :meth:`close`).
    log : callable(str), optional
        Where status lines go (default: stderr).
    """

    def __init__(
        self,
        spec: ClusterSpec | None = None,
        client: Any = None,
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.spec = spec or ClusterSpec()
        self.log = log or _stderr
        self.client = client
        self._owns = client is None
        self._cluster: Any = None
        self._warm = False
        #: (rows, simulate_s, write_s) of every chunk this back end ran, as the workers timed them
        self.chunk_times: list[tuple[int, float, float]] = []

    # -- opening and closing -------------------------------------------------------------------
    def open(self) -> DaskBackend:
        """Start the local cluster or connect to the scheduler; print the dashboard address.

        Raises
        ------
        ParameterError
            Dask is not installed, or no scheduler answered at the address in time.
        """
        if self.client is not None:
            return self
        try:
            import distributed
        except ImportError:
            raise ParameterError(
                "--scheduler needs Dask distributed, which is not installed; allowed: "
                "pip install 'pitchbot[dask]', or no --scheduler/--workers (in-process)"
            ) from None
        timeout = f"{self.spec.timeout_s}s"
        if self.spec.is_local:
            n = self.spec.workers or (os.cpu_count() or 1)
            threads = max(1, (os.cpu_count() or 1) // n)
            try:
                self._cluster = distributed.LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address="127.0.0.1:0",
                    silence_logs=logging.CRITICAL,  # workers report errors through their tasks
                    env={ENGINE_THREADS_ENV: str(threads)},
                )
            except Exception as exc:  # noqa: BLE001 - e.g. a script without the __main__ guard
                raise ClusterError(
                    f"could not start a local Dask cluster of {n} workers: {type(exc).__name__}: {exc} "
                    "(a Python script that starts one needs the `if __name__ == '__main__':` guard)"
                ) from exc
            self.client = distributed.Client(self._cluster, timeout=timeout)
            self.log(f"dask: local cluster of {n} workers at {self._cluster.scheduler_address}")
        else:
            try:
                self.client = distributed.Client(self.spec.scheduler, timeout=timeout)
            except (OSError, TimeoutError) as exc:
                raise ParameterError(
                    f"--scheduler {self.spec.scheduler}: no Dask scheduler answered within "
                    f"{self.spec.timeout_s:g} s ({type(exc).__name__}); allowed: the address of a running "
                    "scheduler (as `dask scheduler` prints it), or local"
                ) from None
            n = len(self.client.scheduler_info().get("workers", {}))
            self.log(f"dask: scheduler {self.spec.scheduler} with {n} workers")
            if n == 0:
                self.log("dask: no workers yet; the search waits for them (Ctrl-C keeps its parts)")
        link = self._dashboard()
        if link:
            self.log(f"dask: dashboard {link}")
        return self

    def _dashboard(self) -> str | None:
        try:
            return self.client.dashboard_link or None
        except Exception:  # noqa: BLE001 - no dashboard (bokeh missing) is fine
            return None

    def close(self) -> None:
        """Close the client and a local cluster opened here."""
        if self._owns and self.client is not None:
            with contextlib.suppress(Exception):
                self.client.close()
            self.client = None
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()
            self._cluster = None

    def __enter__(self) -> DaskBackend:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- work -------------------------------------------------------------------------------------
    def describe(self) -> dict[str, Any]:
        """What the atlas metadata records about this back end."""
        self.open()
        workers = self.client.scheduler_info().get("workers", {})
        if self._cluster is not None:
            scheduler = "local"
        elif not self._owns:  # a client given by the caller
            scheduler = str(self.client.scheduler.address)
        else:
            scheduler = self.spec.scheduler
        return {"kind": "dask", "scheduler": scheduler, "workers": len(workers)}

    def threads(self) -> int:
        """Total worker threads (task slots) in the cluster now (at least 1)."""
        return max(1, sum(self.client.nthreads().values()))

    def warm(self) -> None:
        """Run the engine once on one worker so the numba cache exists before the fan-out."""
        if self._warm:
            return
        self.open()
        key = f"pitchbot-warm-{uuid.uuid4().hex[:12]}"
        fut = self.client.submit(_warm_engine, pure=False, retries=RETRIES, key=key)
        fut.result()
        self._warm = True

    def engine_stats(self) -> dict[str, dict[str, int]]:
        """Numba cache hits and misses of the engine on every worker (address -> stats)."""
        self.open()
        return self.client.run(_engine_stats)

    def run_chunks(
        self,
        jobs: Iterable[ChunkJob],
        on_done: Callable[[ChunkJob], None],
        stop_event: threading.Event | None = None,
    ) -> None:
        """Run chunk jobs on the cluster, calling ``on_done(job)`` on the client as each one finishes.

        At most a few tasks per worker thread are in flight at once, so the
        scheduler never holds a whole 800-million-throw search.  A task that
        fails is retried up to :data:`RETRIES` times; if it still fails the
        error is raised (the parts already written stay).

        Raises
        ------
        KeyboardInterrupt
            Pending tasks are cancelled; the finished parts stay in the store.
        """
        from distributed import as_completed

        self.open()
        self.warm()
        client = self.client
        it = iter(jobs)
        by_key: dict[str, ChunkJob] = {}
        pending = as_completed()

        run_id = uuid.uuid4().hex[:12]
        window = [0, -math.inf]  # tasks in flight, time it was computed

        def submit_more() -> None:
            now = time.monotonic()
            if now - window[1] > 2.0:  # follow a cluster that grows or shrinks, without an RPC per chunk
                window[:] = [4 * self.threads(), now]
            while pending.count() < window[0]:
                job = next(it, None)
                if job is None:
                    return
                tag = f"pitchbot-chunk-{job.key}-{run_id}"
                fut = client.submit(simulate_chunk, job, key=tag, pure=False, retries=RETRIES)
                by_key[fut.key] = job
                pending.add(fut)

        try:
            submit_more()
            while pending.count():
                fut = next(pending)
                job = by_key.pop(fut.key)
                if fut.status == "error":
                    exc = fut.exception()
                    raise ClusterError(
                        f"chunk {job.key} failed on the cluster after {RETRIES} retries: "
                        f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
                    )
                if fut.status != "finished":
                    raise ClusterError(
                        f"chunk {job.key} was {fut.status} by the cluster (a scheduler restart or a lost "
                        "connection); the finished parts are kept: run the same command again to resume"
                    )
                _, a, b, t_sim, t_write = fut.result()
                fut.release()
                self.chunk_times.append((b - a, t_sim, t_write))
                on_done(job)
                submit_more()
        except BaseException:
            with contextlib.suppress(Exception):
                client.cancel(list(pending.futures))
            raise


def worker_engine_stats(backend: DaskBackend) -> dict[str, dict[str, int]]:
    """Numba cache statistics of the engine on every worker (see :meth:`DaskBackend.engine_stats`)."""
    return backend.engine_stats()


# -- the back end in force for searches started from a command -------------------------------------
_CURRENT: contextvars.ContextVar[_Lazy | None] = contextvars.ContextVar("pitchbot_cluster", default=None)


class _Lazy:
    """A cluster opened on first use (a command whose atlas is cached never starts one)."""

    def __init__(self, spec: ClusterSpec, log: Callable[[str], None] | None) -> None:
        self.spec = spec
        self.log = log
        self.backend: DaskBackend | None = None

    def get(self) -> DaskBackend:
        if self.backend is None:
            self.backend = DaskBackend(self.spec, log=self.log)
            try:
                self.backend.open()
            except BaseException:
                self.backend.close()
                self.backend = None
                raise
        return self.backend


@contextlib.contextmanager
def use_cluster(spec: ClusterSpec | None, log: Callable[[str], None] | None = None) -> Iterator[None]:
    """Run every :func:`~pitchbot.search.run.run_search` inside on this cluster.

    The cluster is opened when the first search needs it and closed on exit;
    ``spec=None`` leaves the in-process path in force.
    """
    if spec is None:
        yield
        return
    lazy = _Lazy(spec, log)
    token = _CURRENT.set(lazy)
    try:
        yield
    finally:
        _CURRENT.reset(token)
        if lazy.backend is not None:
            lazy.backend.close()


def current_backend() -> DaskBackend | None:
    """The back end of the enclosing :func:`use_cluster`, opened now if needed; None = in-process."""
    lazy = _CURRENT.get()
    return None if lazy is None else lazy.get()
