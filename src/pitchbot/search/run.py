"""The chunked, resumable runner of the global search.

:func:`run_search` cuts the search's ordered points into chunks, simulates
each chunk with :func:`pitchbot.simulate_batch` (all cores) and writes it as a
*part* file into a sidecar directory ``OUT.parts/`` (written to a temporary
name, then renamed, so a part either exists complete or not at all).  When
every row is done, the parts are streamed into the final Parquet atlas
(again a temporary file and :func:`os.replace`) and the sidecar is removed.

Interrupting (Ctrl-C, a crash, SIGKILL) keeps every finished part; running
the same search again finds the sidecar, checks from its manifest that it
belongs to the same search (spec, parameters, plane, engine options,
version), and simulates only the missing rows.  Rows are a pure function of
the search (each throw depends only on its weights, and the points of any
row range can be regenerated on their own), so the atlas is identical to an
uninterrupted run; only the ``date`` in its metadata differs.

Two processes asked for the same atlas at once (e.g. parallel tests filling
a cache) take turns on a lock file ``.OUT.lock``; the second one finds the
atlas built and returns it.

Memory stays bounded by the chunk size: no stage holds all its results.
The refinement stage reads only the first stage's release values, part by
part, to pick its centres.

Back ends: by default the chunks run one after the other in this process
(each on all cores through numba).  With ``backend=`` (or inside
:func:`pitchbot.search.cluster.use_cluster`) they run as Dask tasks on a
cluster (:mod:`pitchbot.search.cluster`); the workers write the parts into
the same sidecar, which may then live at any fsspec URL every worker reaches
(``parts=``, see :mod:`pitchbot.search.store`).  The atlas is the same on
every back end except its ``backend`` and timing metadata.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import os
import re
import shutil
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pitchbot.engine import engine_fingerprint
from pitchbot.params import ParameterError, RobotParams, check_plane
from pitchbot.search.atlas import (
    COLUMNS,
    FORMAT,
    FORMAT_VERSION,
    NAME_COLUMNS,
    atlas_schema,
    batch_table,
    criterion,
    with_names,
)
from pitchbot.search.grids import GridSpec, SearchSpec
from pitchbot.search.store import PartStore
from pitchbot.simulate import EngineOptions, simulate_batch

__all__ = ["run_search", "DEFAULT_CHUNK", "part_name", "parts_dir_for", "search_key", "SearchInterrupted"]

#: Rows per chunk (about 0.5-1 s of simulation on two cores).
DEFAULT_CHUNK = 20_000

#: Rows per Parquet row group of the atlas, whatever the chunk size or back end, so that the
#: file's layout does not depend on how the work was cut.
ROW_GROUP = 20_000

#: Smallest automatic chunk on a Dask cluster (a Dask task costs about a millisecond).
MIN_DASK_CHUNK = 2_000

#: Automatic chunks on a Dask cluster: at least this many per worker thread, for balance.
DASK_CHUNKS_PER_THREAD = 8

_PART_RE = re.compile(r"^s(\d)-(\d{12})-(\d{12})\.parquet$")
MANIFEST = "manifest.json"


class SearchInterrupted(KeyboardInterrupt):
    """Ctrl-C during a search; finished chunks are kept in ``parts_dir``."""

    def __init__(self, parts_dir: Path | str, done: int, total: int) -> None:
        super().__init__(f"interrupted with {done:,} of {total:,} throws kept in {parts_dir}")
        self.parts_dir = parts_dir
        self.done = done
        self.total = total


def parts_dir_for(out: str | Path) -> Path:
    """The sidecar directory that holds the finished chunks of a search into ``out``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


def part_name(stage: int, start: int, stop: int) -> str:
    """The file name of the part holding rows [start, stop) of a stage."""
    return f"s{stage}-{start:012d}-{stop:012d}.parquet"


def _version() -> str:
    from pitchbot import __version__

    return __version__


def search_key(spec: SearchSpec, params: RobotParams, plane: str, options: EngineOptions) -> dict[str, Any]:
    """What identifies a search's results (the manifest and the atlas both record it)."""
    return {
        "format_version": FORMAT_VERSION,
        "spec": spec.to_dict(),
        "params": json.loads(json.dumps(params.to_dict())),
        "plane": plane,
        # the batch engine (lockstep or scalar) gives the same numbers bit for bit
        "engine_options": {k: v for k, v in asdict(options).items() if k != "batch_engine"},
        "version": _version(),
        "engine": engine_fingerprint(),
    }


def _hash(key: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def _check_out(out: Path, layout: str = "file") -> None:
    parent = out.parent if str(out.parent) else Path(".")
    if layout == "dataset":
        if out.is_file():
            raise ParameterError(
                f"--out {str(out)!r} is a file; allowed: a folder path with --layout dataset"
            )
        if out.is_dir() and not out.is_symlink():
            from pitchbot.search.atlas import DATASET_META

            for p in sorted(out.iterdir()):
                ours = p.name == DATASET_META or _PART_RE.match(p.name)
                if p.is_symlink() or not p.is_file() or not ours:
                    raise ParameterError(
                        f"--out {str(out)!r} holds {p.name!r} (not an atlas part); allowed: a new folder, "
                        "or an atlas dataset to replace"
                    )
        elif out.is_symlink():
            raise ParameterError(f"--out {str(out)!r} is a link; allowed: a new folder or an atlas dataset")
    elif out.is_dir():
        raise ParameterError(f"--out {str(out)!r} is a directory; allowed: a file path such as atlas.parquet")
    if not parent.is_dir():
        raise ParameterError(f"cannot write {str(out)!r}: directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError(f"cannot write {str(out)!r}: directory {str(parent)!r} is not writable")
    if out.exists():
        if not os.access(out, os.W_OK) and layout == "file":
            raise ParameterError(f"cannot write {str(out)!r}: the file is not writable")
        from pitchbot.search.atlas import read_meta

        try:
            read_meta(out)
        except ParameterError:
            raise ParameterError(
                f"--out {str(out)!r} exists and is not a pitchbot atlas; allowed: a new path, or an "
                "atlas to replace"
            ) from None


def _open_parts(out: Path, key: dict[str, Any], fresh: bool, location: str | Path | None) -> PartStore:
    store = PartStore(parts_dir_for(out) if location is None else location)
    digest = _hash(key)
    if store.exists():
        try:
            manifest = json.loads(store.read_text(MANIFEST))
            same = manifest.get("hash") == digest
        except (OSError, ValueError, AttributeError):
            manifest, same = None, False
        theirs = [n for n in store.names() if not _is_leftover(n)]
        if not isinstance(manifest, dict) and theirs:
            # not a parts folder pitchbot wrote (no manifest.json): never removed, not even by --fresh
            # (a folder holding only our own leftover of a killed write, e.g. of the manifest itself
            # when a run was killed right after creating the folder, is ours: resumed below)
            raise ParameterError(
                f"{str(store)!r} exists and is not a parts folder of a search (no {MANIFEST}); allowed: "
                "another --out, or move that folder away"
            )
        if isinstance(manifest, dict) and not same:
            if not fresh:
                raise ParameterError(
                    f"{str(store)!r} holds the parts of a different search; allowed: the same "
                    "command to resume it, --fresh to discard it, or another --out"
                )
            store.remove_all()
    if not store.exists(MANIFEST):
        if store.is_local and not store.exists():
            try:
                os.mkdir(store.root)
            except OSError as exc:
                raise ParameterError(f"cannot create {str(store)!r}: {exc.strerror}") from None
        else:
            store.makedirs()
        started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        store.write_text(MANIFEST, json.dumps({"hash": digest, "started": started, "key": key}, indent=1))
    # leftovers of a killed write
    for name in store.names():
        if _is_leftover(name):
            store.remove_quietly(name)
    return store


def _is_leftover(name: str) -> bool:
    """Whether a file name is the temporary file of a write this runner did not finish (PartStore._tmp)."""
    return name.startswith(".") and ".tmp-" in name


def _done_parts(store: PartStore, stage: int) -> list[tuple[int, int, str]]:
    """Finished parts of a stage as (start, stop, name), sorted; unreadable ones are deleted."""
    found = []
    for name in store.names():
        m = _PART_RE.match(name)
        if not m or int(m.group(1)) != stage:
            continue
        a, b = int(m.group(2)), int(m.group(3))
        try:
            ok = store.num_rows(name) == b - a
        except (pa.ArrowException, OSError):
            ok = False
        if not ok:
            store.remove_quietly(name)
            continue
        found.append((a, b, name))
    found.sort()
    # keep a non-overlapping cover (overlaps cannot arise from this runner; be safe)
    kept: list[tuple[int, int, str]] = []
    end = 0
    for a, b, p in found:
        if a >= end:
            kept.append((a, b, p))
            end = b
    return kept


def _missing(done: list[tuple[int, int, str]], n: int, chunk: int) -> Iterator[tuple[int, int]]:
    """Row ranges not yet done, cut into chunks aligned to multiples of ``chunk``."""
    pos = 0
    for a, b, _ in done + [(n, n, None)]:
        while pos < a:
            stop = min(a, (pos // chunk + 1) * chunk)
            yield pos, stop
            pos = stop
        pos = max(pos, b)


def _write_part(store: PartStore, stage: int, start: int, stop: int, table: pa.Table) -> None:
    store.write_table(part_name(stage, start, stop), table)


class _Progress:
    """A rich progress bar (throws done, throws/s, time left) on stderr, or nothing.

    Drawn only when ``enabled`` and stderr is a terminal (:mod:`pitchbot.progress`).
    """

    def __init__(self, enabled: bool, total: int, done: int, label: str) -> None:
        from pitchbot.progress import stderr_is_terminal, throw_bar

        self.bar = None
        if not (enabled and stderr_is_terminal()):
            return
        self.bar, self.task = throw_bar(label, total, done)

    def advance(self, n: int) -> None:
        if self.bar is not None:
            self.bar.advance(self.task, n)

    def grow(self, extra: int, label: str) -> None:
        if self.bar is not None:
            t = self.bar.tasks[0]
            self.bar.update(self.task, total=(t.total or 0) + extra, description=label)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _run_stage(
    parts: PartStore,
    stage: int,
    n: int,
    points: Callable[[int, int], np.ndarray],
    params: RobotParams,
    plane: str,
    options: EngineOptions,
    chunk: int | None,
    bar: _Progress,
    on_chunk: Callable[[int, int, int], None] | None,
    backend: Any = None,
    source: Any = None,
) -> None:
    done = _done_parts(parts, stage)
    if chunk is None:
        if backend is None:
            chunk = DEFAULT_CHUNK
        else:
            per = -(-n // (DASK_CHUNKS_PER_THREAD * backend.threads()))
            chunk = min(DEFAULT_CHUNK, max(MIN_DASK_CHUNK, per))
    if backend is not None:
        _run_stage_dask(parts, stage, n, done, params, plane, options, chunk, bar, on_chunk, backend, source)
        return
    for a, b in _missing(done, n, chunk):
        W = points(a, b)
        batch = simulate_batch(W, params=params, plane=plane, options=options)
        _write_part(parts, stage, a, b, batch_table(batch, stage=stage))
        bar.advance(b - a)
        if on_chunk is not None:
            on_chunk(stage, a, b)


def _run_stage_dask(
    parts: PartStore,
    stage: int,
    n: int,
    done: list[tuple[int, int, str]],
    params: RobotParams,
    plane: str,
    options: EngineOptions,
    chunk: int,
    bar: _Progress,
    on_chunk: Callable[[int, int, int], None] | None,
    backend: Any,
    source: Any,
) -> None:
    """The chunks of a stage as Dask tasks; ``source`` is the stage-0 spec or the stage-1 points."""
    from pitchbot.search.cluster import ChunkJob, _code_identity

    code = _code_identity()

    def jobs() -> Iterator[ChunkJob]:
        for a, b in _missing(done, n, chunk):
            src = source[a:b] if isinstance(source, np.ndarray) else source
            yield ChunkJob(parts, stage, a, b, src, params, plane, options, code)

    def finished(job: ChunkJob) -> None:
        bar.advance(job.stop - job.start)
        if on_chunk is not None:
            on_chunk(job.stage, job.start, job.stop)

    backend.run_chunks(jobs(), finished)
    have = _stage_rows(parts, stage)
    if have != n:
        raise ParameterError(
            f"the workers finished every chunk but {str(parts)!r} holds {have:,} of {n:,} rows of stage "
            f"{stage}: the workers write to a folder the client cannot see; allowed: --parts on a "
            "shared filesystem or an fsspec URL (s3://...) that the client and every worker reach"
        )


def _stage_rows(parts: PartStore, stage: int) -> int:
    return sum(b - a for a, b, _ in _done_parts(parts, stage))


def _refine_centres(parts: PartStore, spec: SearchSpec, n_w: int) -> np.ndarray:
    """Weights of the first-stage throws nearest the refinement target (streamed, exact top-k)."""
    refine = spec.refine
    assert refine is not None
    names = [f"w{i + 1}" for i in range(n_w)]
    best_J = np.zeros(0)
    best_W = np.zeros((0, n_w))
    best_row = np.zeros(0, dtype=np.int64)
    for a, _, p in _done_parts(parts, 0):
        t = parts.read_table(p, columns=names + ["status", "v", "direction_deg", "omega_deg_s"])
        v = t.column("v").to_numpy()
        J = criterion(
            v, t.column("direction_deg").to_numpy(), t.column("omega_deg_s").to_numpy(), refine.target
        )
        ok = (t.column("status").to_numpy() <= 2) & np.isfinite(J)
        rows = np.flatnonzero(ok)
        W = np.stack([t.column(n).to_numpy() for n in names], axis=1)[rows]
        best_J = np.concatenate([best_J, J[rows]])
        best_W = np.concatenate([best_W, W])
        best_row = np.concatenate([best_row, a + rows])
        order = np.lexsort((best_row, best_J))[: refine.k]
        best_J, best_W, best_row = best_J[order], best_W[order], best_row[order]
    return best_W


def _merge(out: Path, parts: PartStore, n_w: int, meta: dict[str, Any], stages: int) -> None:
    schema = atlas_schema(n_w, meta)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    try:
        with pq.ParquetWriter(tmp, schema, compression="zstd") as writer:
            buffered: list[pa.Table] = []
            rows = 0
            for stage in range(stages):
                for _, _, p in _done_parts(parts, stage):
                    # parts from before the name columns too
                    t = with_names(parts.read_table(p)).replace_schema_metadata(schema.metadata)
                    buffered.append(t)
                    rows += t.num_rows
                    if rows >= ROW_GROUP:
                        whole = pa.concat_tables(buffered)
                        cut = rows - rows % ROW_GROUP
                        writer.write_table(whole.slice(0, cut), row_group_size=ROW_GROUP)
                        buffered, rows = [whole.slice(cut)], rows - cut
            if rows:
                writer.write_table(pa.concat_tables(buffered), row_group_size=ROW_GROUP)
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def run_search(
    spec: SearchSpec,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    out: str | Path = "atlas.parquet",
    progress: bool = True,
    chunk_size: int | None = None,
    options: EngineOptions | None = None,
    fresh: bool = False,
    on_chunk: Callable[[int, int, int], None] | None = None,
    parts: str | Path | None = None,
    backend: Any = None,
    layout: str = "file",
) -> Path:
    """Run a global search into a Parquet atlas, resumably.

    Parameters
    ----------
    spec : SearchSpec
        What to search (see :func:`pitchbot.search.grids.make_search_spec`).
    params : RobotParams, optional
        Robot parameters (default robot if None); its torque family must have
        ``spec.n_weights`` weights.
    plane : {"horizontal", "vertical"}
    out : str or Path
        The atlas file to write.  Finished chunks live in ``OUT.parts/`` until
        the atlas is complete.
    progress : bool
        Show a progress bar (throws done, throws/s, time left) on stderr, when stderr is a terminal.
    chunk_size : int, optional
        Rows per chunk (does not change the result, nor the file's row
        groups).  Default: :data:`DEFAULT_CHUNK` in this process; on a Dask
        cluster, enough chunks for every worker thread (at least
        :data:`DASK_CHUNKS_PER_THREAD` each, of :data:`MIN_DASK_CHUNK` to
        :data:`DEFAULT_CHUNK` rows).
    options : EngineOptions, optional
    fresh : bool
        Discard the parts of a *different* search found in ``OUT.parts/``
        (without it, that is an error).  Parts of the same search are always
        reused.
    on_chunk : callable(stage, start, stop), optional
        Called (in this process) after each chunk is on disk.
    parts : str or Path, optional
        Where the finished chunks live until the atlas is complete: a folder
        or an fsspec URL (``s3://bucket/run.parts``) that every worker can
        reach (default: ``OUT.parts/`` next to ``out``).
    backend : ClusterSpec, DaskBackend or distributed.Client, optional
        Run the chunks as Dask tasks on this cluster (a ClusterSpec is opened
        for this call and closed after it).  Default: the cluster of an
        enclosing :func:`pitchbot.search.cluster.use_cluster`, else in this
        process.  The atlas does not depend on it (except its ``backend``
        and timing metadata).
    layout : {"file", "dataset"}
        ``file``: one Parquet file at ``out`` (the parts are merged into it).
        ``dataset``: ``out`` becomes a folder, a partitioned Parquet dataset
        made of the part files themselves plus ``_common_metadata`` (no merge:
        for searches too big for one file; ``parts`` must then be a folder on
        the same filesystem, not a URL).

    Returns
    -------
    Path
        The atlas file.

    Raises
    ------
    ParameterError
        Bad spec/parameters, an unwritable path, or a sidecar of another search.
    SearchInterrupted
        On Ctrl-C; every finished chunk is kept, and the same call resumes.
    """
    params = params or RobotParams()
    options = options or EngineOptions()
    check_plane(plane)
    if spec.n_weights != params.n_weights:
        raise ParameterError(
            f"the search has {spec.n_weights} weights but the torque family has {params.n_weights} "
            "(rbf_centers); allowed: one axis per basis function"
        )
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise ParameterError(f"chunk size {chunk_size!r}; allowed: an integer >= 1")
    if layout not in ("file", "dataset"):
        raise ParameterError(f"layout {layout!r}; allowed: file, dataset")
    out = Path(out)
    _check_out(out, layout)
    if layout == "dataset" and parts is not None and PartStore(parts).local_path() is None:
        raise ParameterError(
            f"--parts {str(parts)!r} with --layout dataset; allowed: a folder (the parts become the "
            "dataset at --out), or --layout file to merge parts at a URL into one file"
        )
    key = search_key(spec, params, plane, options)
    with _search_lock(out) as waited:
        if waited and _up_to_date(out, _hash(key)):
            return out  # another process just built this very atlas
        with _backend(backend) as dask:
            return _run(
                spec, params, plane, out, progress, chunk_size, options, fresh, on_chunk, key, parts, dask,
                layout,
            )  # fmt: skip


@contextlib.contextmanager
def _backend(backend: Any) -> Iterator[Any]:
    """The DaskBackend to run on (None: in-process), opened and closed here if made here."""
    from pitchbot.search import cluster

    if backend is None:
        yield cluster.current_backend()
    elif isinstance(backend, cluster.DaskBackend):
        yield backend.open()
    elif isinstance(backend, cluster.ClusterSpec):
        with cluster.DaskBackend(backend) as opened:
            yield opened
    elif type(backend).__name__ == "Client" and hasattr(backend, "submit"):
        yield cluster.DaskBackend(client=backend)
    else:
        raise ParameterError(
            f"backend {backend!r}; allowed: None (in-process), a ClusterSpec, a DaskBackend or a "
            "distributed.Client"
        )


@contextlib.contextmanager
def _search_lock(out: Path) -> Iterator[bool]:
    """Hold an exclusive lock on ``.OUT.lock`` (POSIX); yields True if another process held it first.

    Two processes building the same atlas (e.g. parallel tests filling a
    cache) then take turns instead of sharing one sidecar directory.  The
    lock file is removed on release (:mod:`pitchbot.locking`).
    """
    from pitchbot.locking import exclusive_lock

    lock = out.with_name(f".{out.name}.lock")
    try:
        with exclusive_lock(lock) as waited:
            yield waited
    except OSError as exc:
        if exc.filename is not None and Path(exc.filename) == lock:
            raise ParameterError(f"cannot write {str(out)!r}: {exc.strerror}") from None
        raise


def _up_to_date(out: Path, digest: str) -> bool:
    from pitchbot.search.atlas import read_meta

    try:
        return out.exists() and read_meta(out).get("search_hash") == digest
    except ParameterError:
        return False


def _run(
    spec: SearchSpec,
    params: RobotParams,
    plane: str,
    out: Path,
    progress: bool,
    chunk_size: int | None,
    options: EngineOptions,
    fresh: bool,
    on_chunk: Callable[[int, int, int], None] | None,
    key: dict[str, Any],
    location: str | Path | None = None,
    dask: Any = None,
    layout: str = "file",
) -> Path:
    parts = _open_parts(out, key, fresh, location)
    manifest = json.loads(parts.read_text(MANIFEST))
    n_w = spec.n_weights
    n0 = spec.first.n_points
    stages = 1 if spec.refine is None else 2
    done0 = _stage_rows(parts, 0)
    bar = _Progress(progress, n0, done0, "search" if stages == 1 else "search (coarse)")
    t0 = time.perf_counter()
    refine_meta: dict[str, Any] | None = None
    try:
        _run_stage(
            parts, 0, n0, spec.first.points, params, plane, options, chunk_size, bar, on_chunk,
            backend=dask, source=spec.first,
        )  # fmt: skip
        if spec.refine is not None:
            centres = _refine_centres(parts, spec, n_w)
            lows, highs = spec.ranges()
            assert isinstance(spec.first, GridSpec)
            pts = spec.refine.box_points(
                centres, lows, highs, _grid_points_in_boxes(spec.first, centres, spec)
            )
            n1 = int(pts.shape[0])
            bar.grow(n1, "search (0.01 refinement)")
            bar.advance(_stage_rows(parts, 1))
            _run_stage(
                parts, 1, n1, lambda a, b: pts[a:b], params, plane, options, chunk_size, bar, on_chunk,
                backend=dask, source=pts,
            )  # fmt: skip
            refine_meta = {
                "centres": centres.tolist(),
                "boxes": [spec.refine.box_bounds(c, lows, highs) for c in centres],
                "n_points": n1,
            }
    except KeyboardInterrupt:
        bar.close()
        total = _stage_rows(parts, 0) + _stage_rows(parts, 1)
        where = parts_dir_for(out) if location is None else location
        raise SearchInterrupted(where, total, n0) from None
    bar.close()
    spec_meta = spec.to_dict()
    if refine_meta is not None:
        spec_meta["refine"]["result"] = refine_meta
    n_rows = n0 + (0 if refine_meta is None else refine_meta["n_points"])
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "params": key["params"],
        "plane": plane,
        "torque_family": {
            "kind": "rbf",
            "n_weights": n_w,
            "centers_s": list(params.rbf_centers),
            "widths_s": list(params.rbf_widths),
            "torque_gain_Nm": params.torque_gain,
            "t_end_s": params.t_end,
        },
        "spec": spec_meta,
        "engine_options": key["engine_options"],
        # the post-release re-contact check: run on every row, or skipped (rows labelled
        # recontact_checked False, ending "unchecked"; Atlas.check_recontact completes them)
        "recontact": "checked" if options.recontact else "unchecked",
        "version": key["version"],
        "search_hash": manifest["hash"],
        "started": manifest.get("started"),
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "n_throws": n_rows,
        "backend": {"kind": "in-process"} if dask is None else dask.describe(),
        "wall_time_s_last_run": round(time.perf_counter() - t0, 3),
        "columns": {
            **{name: unit for name, (_, unit) in COLUMNS.items()},
            **{name: f"name of {code}" for name, (code, _) in NAME_COLUMNS.items()},
        },
    }
    if layout == "dataset":
        _finish_dataset(out, parts, n_w, meta, stages)
    else:
        _merge(out, parts, n_w, meta, stages)
        parts.remove_all()
    return out


def _finish_dataset(out: Path, parts: PartStore, n_w: int, meta: dict[str, Any], stages: int) -> None:
    """Turn the parts folder into the partitioned atlas at ``out`` (metadata file, then one move)."""
    from pitchbot.search.atlas import DATASET_META

    root = parts.local_path()
    assert root is not None
    keep = {name for stage in range(stages) for _, _, name in _done_parts(parts, stage)}
    for name in parts.names():
        if name not in keep:
            parts.remove_quietly(name)  # the manifest, leftovers of killed writes
    pq.write_metadata(atlas_schema(n_w, meta), root / DATASET_META)
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
    try:
        shutil.move(str(root), str(out))
    except BaseException:
        if old is not None and not out.exists():
            os.replace(old, out)
        raise
    if old is not None:
        if old.is_dir():
            shutil.rmtree(old, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                old.unlink()


def _grid_points_in_boxes(grid: GridSpec, centres: np.ndarray, spec: SearchSpec) -> np.ndarray:
    """First-stage grid points inside the refinement boxes (to leave them out of stage 1)."""
    refine = spec.refine
    assert refine is not None
    lows, highs = spec.ranges()
    out = []
    for c in np.atleast_2d(centres):
        axes = []
        for a, (lo, hi) in zip(grid.axes, refine.box_bounds(c, lows, highs), strict=True):
            vals = a.values()
            axes.append(vals[(vals >= lo - 1e-9) & (vals <= hi + 1e-9)])
        mesh = np.meshgrid(*axes, indexing="ij")
        out.append(np.stack([m.ravel() for m in mesh], axis=1))
    return np.concatenate(out) if out else np.zeros((0, grid.n_weights))
