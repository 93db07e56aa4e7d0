"""The staged, resumable pipeline behind ``pitchbot reproduce``.

How a run works
---------------
1. The settings (:class:`ReportConfig`) are turned into a *key* (robot
   parameters of both planes, quick or not, seed, method, iterations, pitchbot
   version) and its SHA-256 digest.
2. Everything is written into a working folder ``DIR.partial`` beside the
   report folder ``DIR``.  Each stage (:data:`pitchbot.report.stages.STAGES`)
   writes its files there and then, atomically, its marker
   ``DIR.partial/.stages/<stage>.json``: the key digest, the stage's numbers
   (plain JSON) and its run time.
3. A rerun with the same settings finds the markers and reuses the finished
   stages (their numbers are read back from the markers), so an interrupted
   run (Ctrl-C, a crash, a kill) finishes where it stopped; a stage that was
   cut short has no marker and runs again.  The global search inside a stage
   resumes by itself (:func:`pitchbot.search.run_search`).  A working folder
   left by a run with *other* settings is discarded.
4. When every stage is done, ``report.html``, ``report.json`` (how the report
   was made) and ``numbers.json`` (every number, without run times or dates)
   are written, then the manifest ``.pitchbot-manifest.json`` (every file
   of the report with its SHA-256, :mod:`pitchbot.outputs`), the markers are
   removed, and the folder is moved into place: an existing ``DIR`` is first
   renamed away (``.DIR.old-<pid>``), then ``DIR.partial`` is renamed to
   ``DIR``, then the files of the old one's manifest are removed.  An
   existing report is therefore never half-overwritten: ``DIR`` is always
   either the old report or the new one.

Only a pitchbot report is replaced: a folder whose manifest lists every file
in it, unchanged.  A folder with any other file (a ``report.json`` of one's
own, a note added to an old report, an edited table) is refused before any
work, with one line naming those files, and left untouched.

A lock file ``.DIR.lock`` beside the folder keeps two runs from writing the
same working folder at once (POSIX ``flock``); it is removed when the run ends.

Determinism: every random choice takes ``seed`` (the annealing of throw i uses
``seed + i``, the vertical planner ``seed``, the subset of points drawn in
Fig. 7 ``seed``), so two runs with the same settings write the same
``numbers.json``.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import math
import os
import shutil
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pitchbot.params import ParameterError, RobotParams

__all__ = [
    "MARKER_DIR",
    "REPORT_MARKER",
    "ReportConfig",
    "StageRecord",
    "json_safe",
    "partial_dir_for",
    "reproduce",
    "strip_times",
]

MARKER_DIR = ".stages"
"""Folder of stage markers inside the working folder."""

REPORT_MARKER = "report.json"
"""How the report was made (version, settings, run times, files).  What makes a folder a
pitchbot report that may be replaced is its manifest (:data:`pitchbot.outputs.MANIFEST`)."""

_TIME_KEYS = frozenset({"time_s", "elapsed_s", "wall_time_s", "wall_time_s_last_run", "date", "started"})


def json_safe(value: Any) -> Any:
    """``value`` with numpy scalars/arrays as Python values and non-finite floats as None (strict JSON)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "tolist") and callable(value.tolist):  # numpy scalars and arrays
        return json_safe(value.tolist())
    return str(value)


def strip_times(value: Any) -> Any:
    """``value`` without run times and dates (keys such as ``time_s``, ``elapsed_s``, ``date``)."""
    if isinstance(value, dict):
        return {k: strip_times(v) for k, v in value.items() if k not in _TIME_KEYS}
    if isinstance(value, list):
        return [strip_times(v) for v in value]
    return value


def _dump(obj: Any) -> str:
    return json.dumps(json_safe(obj), indent=1, allow_nan=False, sort_keys=False) + "\n"


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    from pitchbot.outputs import atomic_write_text as write

    write(path, text)


@dataclass(frozen=True)
class ReportConfig:
    """Settings of one ``pitchbot reproduce`` run.

    Parameters
    ----------
    params : RobotParams
        Robot of the horizontal plane (the paper's air table).
    params_vertical : RobotParams
        Robot of the vertical plane (by default :func:`pitchbot.goal.vertical_defaults`).
    quick : bool
        Coarser grid (step 0.2: 7,986 throws per plane instead of 101,871), fewer annealing
        iterations, coarser range bisection, fewer vertical seeds, a shorter animation.
    seed : int
        Seed of every random choice.
    method : {"anneal", "exact"}
        Planner of the studies: the paper's simulated annealing (default) or the exact solver.
    iterations : int or None
        Annealing iterations per throw (default 3000, quick 1000).
    beyond_reach : bool
        Run the continuation reach walks of the "Beyond the paper" section (two torque families,
        mu = inf and mu = 1 without slip: tens of minutes on two cores). Off by default: the
        section then gives throws 1-6 with the richer family only.
    command : str
        The command line, for the report.
    sources : dict
        Where the parameters came from (``config`` file, ``set`` assignments), for the report.
    """

    params: RobotParams = field(default_factory=RobotParams)
    params_vertical: RobotParams | None = None
    quick: bool = False
    seed: int = 0
    method: str = "anneal"
    iterations: int | None = None
    beyond_reach: bool = False
    command: str = "pitchbot reproduce"
    sources: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.params_vertical is None:
            from pitchbot.goal import vertical_defaults

            object.__setattr__(self, "params_vertical", vertical_defaults())
        if self.method not in ("anneal", "exact"):
            raise ParameterError(f"method {self.method!r}; allowed: anneal, exact")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError(f"seed {self.seed!r}; allowed: an integer >= 0")
        if self.iterations is not None and (not isinstance(self.iterations, int) or self.iterations < 1):
            raise ParameterError(f"iterations {self.iterations!r}; allowed: an integer >= 1")

    # ------------------------------------------------------------------ derived settings
    @property
    def vertical(self) -> RobotParams:
        assert self.params_vertical is not None
        return self.params_vertical

    def grid_for(self, params: RobotParams) -> str:
        """Search grid of a robot (a SPEC of :func:`pitchbot.search.make_search_spec`)."""
        n = params.n_weights
        step = 0.2 if self.quick else 0.1
        if n == 4 and not self.quick:
            return "paper"
        return f"0:1:{step},-1:1:{step}" + (f"*{n - 1}" if n > 2 else "")

    @property
    def anneal_iterations(self) -> int:
        if self.iterations is not None:
            return self.iterations
        return 1000 if self.quick else 3000

    @property
    def range_resolution(self) -> dict[str, float] | None:
        """Bisection resolution of the independent-control ranges (None: the studies' default)."""
        return {"v": 0.004, "direction_deg": 0.1, "omega_deg_s": 1.0} if self.quick else None

    def key(self) -> dict[str, Any]:
        """Everything the numbers depend on."""
        from pitchbot import __version__

        return json_safe(
            {
                "version": __version__,
                "params": self.params.to_dict(),
                "params_vertical": self.vertical.to_dict(),
                "quick": self.quick,
                "seed": self.seed,
                "method": self.method,
                "iterations": self.anneal_iterations,
                "beyond_reach": self.beyond_reach,
            }
        )

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.key(), sort_keys=True).encode()).hexdigest()[:16]


@dataclass
class StageRecord:
    """A finished stage: its numbers, run time and whether this run reused it."""

    name: str
    title: str
    result: dict[str, Any]
    elapsed_s: float
    reused: bool


def partial_dir_for(out: str | Path) -> Path:
    """The working folder of a report folder: ``DIR.partial`` beside it."""
    out = Path(out)
    return out.with_name(out.name + ".partial")


def _check_out(out: Path) -> None:
    """Refuse, before any work, a report folder that is a file or holds files pitchbot did not write."""
    from pitchbot.outputs import MANIFEST, check_output_folder, foreign_files, named_files

    if out.exists() and not out.is_dir():
        raise ParameterError(
            f"--out {str(out)!r} is a file; allowed: a folder (created, or a previous report)"
        )
    if out.is_dir() and any(out.iterdir()) and foreign_files(out) is None:
        _adopt_earlier_report(out)
    if out.is_dir() and any(out.iterdir()) and foreign_files(out) is None:
        mine = sorted(str(p.relative_to(out)) for p in out.rglob("*") if not p.is_dir())
        raise ParameterError(
            f"--out {str(out)!r} is not a pitchbot report (no {MANIFEST}) and holds "
            f"{named_files(mine or [p.name for p in out.iterdir()])}; allowed: a new or empty folder, "
            "or a previous report"
        )
    check_output_folder(out, "--out")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(
            f"--out {str(out)!r}: folder {str(parent)!r} does not exist; allowed: a path "
            "in an existing folder"
        )


def _adopt_earlier_report(out: Path) -> bool:
    """Give a report of an earlier pitchbot (no manifest yet) its manifest, if it is one.

    It is one if its ``report.json`` says ``"format": "pitchbot-report"`` and its ``"files"``
    list every file in the folder: a ``report.json`` from anything else, or any file it does
    not list, and the folder stays a stranger's (refused, untouched).
    """
    from pitchbot.outputs import write_manifest

    try:
        doc = json.loads((out / REPORT_MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if not isinstance(doc, dict) or doc.get("format") != "pitchbot-report":
        return False
    listed = doc.get("files")
    if not isinstance(listed, list) or not all(isinstance(f, str) for f in listed):
        return False
    present = {p.relative_to(out).as_posix() for p in out.rglob("*") if not p.is_dir()}
    if not present or not present <= set(listed):
        return False
    write_manifest(out)
    return True


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    from pitchbot.locking import LockHeld, exclusive_lock

    try:
        with exclusive_lock(out.with_name(f".{out.name}.lock"), blocking=False):
            yield
    except LockHeld:
        raise ParameterError(
            f"another pitchbot reproduce is writing {str(out)!r}; allowed: one run per folder at a time"
        ) from None


def _open_partial(work: Path, cfg: ReportConfig) -> bool:
    """Create or reuse the working folder; True if it was reused."""
    from pitchbot.outputs import foreign_files

    key_file = work / MARKER_DIR / "key.json"
    if work.exists() and not work.is_dir():
        raise ParameterError(
            f"the working folder {str(work)!r} is a file; allowed: no file of that name (move it away)"
        )
    if work.is_dir():
        try:
            key = json.loads(key_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            key = None
        if isinstance(key, dict) and key.get("digest") == cfg.digest():
            return True
        ours = isinstance(key, dict) and "digest" in key  # a working folder of other settings
        if not ours and any(work.iterdir()) and foreign_files(work) != []:
            raise ParameterError(
                f"the working folder {str(work)!r} exists and is not pitchbot's (no {MARKER_DIR}/key.json); "
                "allowed: no folder of that name (move it away)"
            )
        shutil.rmtree(work)
    (work / MARKER_DIR).mkdir(parents=True)
    atomic_write_text(key_file, _dump({"digest": cfg.digest(), "key": cfg.key()}))
    return False


def _load_marker(path: Path, digest: str) -> dict[str, Any] | None:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if doc.get("digest") == digest else None


def _print_err(msg: str) -> None:
    from pitchbot.progress import status

    status(msg)  # on stderr, only when it is a terminal


def reproduce(
    out: str | Path,
    cfg: ReportConfig | None = None,
    progress: Callable[[str], None] | None = _print_err,
    on_stage: Callable[[StageRecord], None] | None = None,
    stages: Sequence[Any] | None = None,
    background: bool = True,
) -> dict[str, Any]:
    """Reproduce the paper into the report folder ``out`` (module docstring).

    Parameters
    ----------
    out : path
        The report folder (``report.html`` and the rest; see :mod:`pitchbot.report`).
    cfg : ReportConfig, optional
        Settings (default: the built-in robots, seed 0, full size).
    progress : callable(str), optional
        Receives one line per stage start and end (default: print to stderr when it is a terminal;
        None: silent).
    on_stage : callable(StageRecord), optional
        Called after each stage, finished now or reused.
    stages : sequence of Stage, optional
        The stages to run (default :data:`pitchbot.report.stages.STAGES`; tests pass small ones).
    background : bool
        Draw figures and run the independent stages (derivation, animation) in a second
        process beside the stages (:mod:`pitchbot.report.background`; default True;
        ``PITCHBOT_REPORT_WORKERS=0`` or False: all in this process).  The numbers and files
        are the same either way.

    Returns
    -------
    dict
        The manifest written to ``report.json`` (version, settings, stage run times, files).

    Raises
    ------
    ParameterError
        Bad settings, or an ``out`` that is a file or a folder other than a pitchbot report.
    KeyboardInterrupt
        On Ctrl-C: finished stages are kept in ``DIR.partial``; run again to resume.
    """
    from pitchbot.report.stages import STAGES

    stages = STAGES if stages is None else tuple(stages)
    cfg = cfg or ReportConfig()
    out = Path(out)
    _check_out(out)
    say = progress or (lambda _msg: None)
    t_start = time.perf_counter()
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    with _lock(out):
        work = partial_dir_for(out)
        resumed = _open_partial(work, cfg)
        if resumed:
            say(f"resuming in {work} (finished stages are reused)")
        digest = cfg.digest()
        records: dict[str, StageRecord] = {}
        bg = _background_worker() if background else None
        try:
            _run_stages(stages, cfg, work, digest, records, say, on_stage, bg)
        except BaseException:
            if bg is not None:
                bg.close(cancel=True)
            raise
        busy = 0.0 if bg is None else bg.busy_s
        if bg is not None:
            bg.close()
        records = {s.name: records[s.name] for s in stages}
        n = len(stages)
        say(f"[{n}/{n}] writing report.html ...")
        manifest = _finish(out, work, cfg, records, started, time.perf_counter() - t_start, resumed, busy)
    say(f"report written to {out / 'report.html'} ({manifest['run_time_s']:.1f} s this run)")
    return manifest


def _background_worker() -> Any:
    """The worker process of figures and independent stages (:mod:`pitchbot.report.background`),
    or None when ``PITCHBOT_REPORT_WORKERS=0`` asks for everything in this process."""
    from pitchbot.report.background import Background

    workers = os.environ.get("PITCHBOT_REPORT_WORKERS", "1").strip()
    if workers not in ("0", "1", "2"):
        raise ParameterError(f"PITCHBOT_REPORT_WORKERS = {workers!r}; allowed: 0, 1 or 2")
    return Background(int(workers)) if workers != "0" else None


def _run_stages(
    stages: Sequence[Any],
    cfg: ReportConfig,
    work: Path,
    digest: str,
    records: dict[str, StageRecord],
    say: Callable[[str], None],
    on_stage: Callable[[StageRecord], None] | None,
    bg: Any,
) -> None:
    """Run (or reuse) every stage into ``records``.

    With a worker ``bg``, a stage's figures are drawn there while the next stage computes, and
    its marker is written once they are on disk; a ``background`` stage runs there whole and is
    collected at the end.
    """
    from pitchbot.report import background

    n = len(stages)
    waiting: list[tuple[Path, StageRecord, list[Any]]] = []  # stages whose figures are being drawn
    aside: list[tuple[int, Any, Path, Any]] = []  # background stages running in the worker

    def write_marker(marker: Path, rec: StageRecord) -> None:
        atomic_write_text(marker, _dump({"digest": digest, "elapsed_s": rec.elapsed_s, "result": rec.result}))

    def settle(wait: bool) -> None:
        for item in list(waiting):
            marker, rec, figs = item
            if wait or all(f.done() for f in figs):
                for f in figs:
                    background.result(f)  # a failed drawing fails the run here
                write_marker(marker, rec)
                waiting.remove(item)
        for item in list(aside):
            k, stage, marker, fut = item
            if wait or fut.done():
                out, elapsed = fut.result()
                rec = StageRecord(stage.name, stage.title, json_safe(out), elapsed, False)
                write_marker(marker, rec)
                records[stage.name] = rec
                aside.remove(item)
                say(f"[{k}/{n}] {stage.title}: done beside the other stages in {elapsed:.1f} s")
                if on_stage is not None:
                    on_stage(rec)

    aside_names = {s.name for s in stages if getattr(s, "background", False)}

    def earlier() -> dict[str, dict[str, Any]]:
        # a background stage's numbers are for the page only: no stage reads them, in either mode
        return {s: r.result for s, r in records.items() if s not in aside_names}

    with background.active(bg):
        for k, stage in enumerate(stages, start=1):
            marker = work / MARKER_DIR / f"{stage.name}.json"
            doc = _load_marker(marker, digest)
            if doc is not None:
                rec = StageRecord(stage.name, stage.title, doc["result"], float(doc["elapsed_s"]), True)
                say(f"[{k}/{n}] {stage.title}: reused ({rec.elapsed_s:.1f} s when it ran)")
            elif bg is not None and getattr(stage, "background", False):
                aside.append((k, stage, marker, bg.submit(stage.run, cfg, work, earlier())))
                say(f"[{k}/{n}] {stage.title}: runs beside the next stages ...")
                continue
            else:
                say(f"[{k}/{n}] {stage.title} ...")
                t0 = time.perf_counter()
                with background.pending() as figs:
                    result = json_safe(stage.run(cfg, work, earlier()))
                elapsed = time.perf_counter() - t0
                rec = StageRecord(stage.name, stage.title, result, elapsed, False)
                if figs:
                    waiting.append((marker, rec, figs))
                else:
                    write_marker(marker, rec)
                extra = f" ({len(figs)} figures drawn beside)" if figs else ""
                say(f"[{k}/{n}] {stage.title}: done in {elapsed:.1f} s{extra}")
            records[stage.name] = rec
            if on_stage is not None:
                on_stage(rec)
            settle(wait=False)
        if waiting or aside:
            say(f"[{n}/{n}] waiting for the work beside the stages ...")
        settle(wait=True)


def _environment() -> dict[str, str]:
    import platform

    import matplotlib
    import numba
    import numpy
    import scipy

    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "matplotlib": matplotlib.__version__,
        "cpus": str(os.cpu_count()),
    }


def _finish(
    out: Path,
    work: Path,
    cfg: ReportConfig,
    records: dict[str, StageRecord],
    started: str,
    run_time: float,
    resumed: bool,
    background_s: float = 0.0,
) -> dict[str, Any]:
    from pitchbot import __version__
    from pitchbot.params import params_to_toml
    from pitchbot.report.html import write_html

    numbers = {"settings": cfg.key(), "stages": {k: strip_times(r.result) for k, r in records.items()}}
    atomic_write_text(work / "numbers.json", _dump(numbers))
    (work / "params").mkdir(exist_ok=True)
    (work / "params" / "horizontal.toml").write_text(
        params_to_toml(cfg.params, "horizontal"), encoding="utf-8"
    )
    (work / "params" / "vertical.toml").write_text(params_to_toml(cfg.vertical, "vertical"), encoding="utf-8")
    manifest: dict[str, Any] = {
        "format": "pitchbot-report",
        "version": __version__,
        "command": cfg.command,
        "started": started,
        "finished": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "run_time_s": run_time,
        "resumed": resumed,
        "stage_time_s": {k: r.elapsed_s for k, r in records.items()},
        "stage_reused": {k: r.reused for k, r in records.items()},
        "background_busy_s": background_s,
        "settings": cfg.key(),
        "sources": cfg.sources,
        "digest": cfg.digest(),
        "environment": _environment(),
    }
    write_html(work / "report.html", cfg, records, manifest)
    files = sorted(
        str(p.relative_to(work)) for p in work.rglob("*") if p.is_file() and MARKER_DIR not in p.parts
    )
    manifest["files"] = files + [REPORT_MARKER]
    atomic_write_text(work / REPORT_MARKER, _dump(manifest))
    _move_into_place(work, out)
    return manifest


def _move_into_place(work: Path, out: Path) -> None:
    """Replace ``out`` by ``work`` (:func:`pitchbot.outputs.replace_folder`).

    ``work`` gets its manifest; ``out`` is checked again (files may have been added during
    the run: then nothing moves, the markers stay, and a rerun after moving them away only
    writes the report), the markers are removed, the old report is renamed away, the new one
    renamed in, and the old one's manifest files are removed.
    """
    from pitchbot.outputs import check_output_folder, replace_folder, write_manifest

    write_manifest(work, exclude=(MARKER_DIR,))
    if out.exists():
        check_output_folder(out, "--out")
    shutil.rmtree(work / MARKER_DIR, ignore_errors=True)
    replace_folder(work, out, "--out")
