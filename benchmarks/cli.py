"""End to end: ``pitchbot simulate --weights-file`` of 50,000 rows, and start-up, in one run.

Writes ``--n`` random weight vectors from the paper's ranges to a CSV file, then times, as
separate processes (``python -m pitchbot``), the best of ``--repeat`` runs of:

- start-up: ``simulate --weights-file`` of a 1-row file with ``--json`` (imports, numba cache
  loading, parser, one throw): what every call pays;
- ``simulate --weights-file F --out F.parquet``, ``--out F.jsonl`` and ``--json > F.jsonl``;
- ``--help`` (the parser only);

and, in this process, the steps around the engine for the same N rows: the CSV reader (row by
row with the csv module against the numpy fast path), the ``--json`` lines (``row(i).to_dict()``
and ``json.dumps`` per row against the column-wise lines), the ``--out`` files and the plain
table, each also with the ``--before`` tree's code.  Each tree also times, in
one warm process of its own, every command without the engine (``BatchSimulator.run`` answering
from a stored run of the same rows) and the engine alone: the split "engine against the rest"
that does not depend on the engine's run-to-run noise.

Throughput "net of start-up" is N / (wall time - start-up time).  With ``--before SRC`` the
same commands run on another checkout's ``src`` folder (e.g. ``/work/main/src``, the code
before this change) in the same run, with its own numba cache folder (so nothing is written
into that checkout); its first call compiles (about a minute, not timed).  The scipy
reference (solve_ivp DOP853, one process) runs on a sample for the ratio.  Timings depend
on the load, printed alongside.

    python benchmarks/cli.py [--n 50000] [--repeat 2] [--before /work/main/src [--before-cache DIR]]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def run(cmd: list[str], env: dict[str, str], stdout=subprocess.DEVNULL) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, stdout=stdout, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def best(repeat: int, cmd: list[str], env: dict[str, str], out: Path | None = None) -> float:
    times = []
    for _ in range(repeat):
        if out is not None:
            with open(out, "w") as fh:
                times.append(run(cmd, env, fh))
        else:
            times.append(run(cmd, env))
    return min(times)


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def measure(label: str, src: Path, tmp: Path, n: int, repeat: int, cache: Path | None) -> list[tuple]:
    env = dict(os.environ, PYTHONPATH=str(src))
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    py = [sys.executable, "-m", "pitchbot", "simulate"]
    one, big = tmp / "one.csv", tmp / "w.csv"
    run([*py, "--weights-file", str(one), "--json"], env)  # warm-up (compiles on a cold cache)
    rows = []
    t_start = best(repeat, [*py, "--weights-file", str(one), "--json"], env)
    rows.append((label, "start-up (1 row, --json)", t_start, None, load()))
    t_help = best(repeat, [sys.executable, "-m", "pitchbot", "--help"], env)
    rows.append((label, "--help", t_help, None, load()))
    t = best(repeat, [*py, "--weights-file", str(big), "--json"], env, tmp / "out.jsonl")
    rows.append((label, f"--json > F.jsonl ({n} rows)", t, n / max(t - t_start, 1e-9), load()))
    help_text = subprocess.run([*py, "--help"], env=env, capture_output=True, text=True).stdout
    if "--out" in help_text:
        for ext in ("parquet", "jsonl", "csv"):
            t = best(repeat, [*py, "--weights-file", str(big), "--out", str(tmp / f"o.{ext}")], env)
            rows.append((label, f"--out F.{ext} ({n} rows)", t, n / max(t - t_start, 1e-9), load()))
    # the same commands without the engine (a stored run), and the engine: in one warm process
    cmd = [sys.executable, str(Path(__file__).resolve()), "--rest-of", str(big), "--repeat", str(repeat)]
    proc = subprocess.run([*cmd, "--tmp", str(tmp)], env=env, capture_output=True, text=True, check=True)
    for what, t in json.loads(proc.stdout.splitlines()[-1]).items():
        rows.append((label, what, t, None, load()))
    return rows


def rest_of_simulate(path: Path, tmp: Path, repeat: int) -> dict[str, float]:
    """In this process (run with the code to time on PYTHONPATH): ``pitchbot simulate`` of the rows
    of ``path`` without the engine, s (best of ``repeat``), for each output, with
    ``BatchSimulator.run`` answering from a stored run; and the engine itself (that run)."""
    import contextlib
    import io

    from pitchbot.cli import main
    from pitchbot.cli.common import read_weights_csv
    from pitchbot.simulate import BatchSimulator, RobotParams

    W = read_weights_csv(str(path), 4)
    sim = BatchSimulator(RobotParams())
    sim.run(W[:10])  # loads the engine
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        stored = sim.run(W)
        times.append(time.perf_counter() - t0)
    out = {"the engine (BatchSimulator.run)": min(times)}
    BatchSimulator.run = lambda self, weights: stored  # the stored engine rows, same weights
    cases = {
        "--json": ["--json"],
        **{f"--out .{e}": ["--out", str(tmp / f"r.{e}")] for e in ("parquet", "jsonl", "csv")},
    }
    for label, extra in cases.items():
        times = []
        for _ in range(repeat):
            with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink), \
                    contextlib.redirect_stderr(io.StringIO()):  # fmt: skip
                t0 = time.perf_counter()
                main(["simulate", "--weights-file", str(path), *extra])
                times.append(time.perf_counter() - t0)
        out[f"{label}: all but the engine"] = min(times)
    return out


def _load_module(path: Path, name: str):
    """A module of another checkout (e.g. the ``--before`` tree's pitchbot/columns.py), under its own
    name; its ``pitchbot.*`` imports resolve to this checkout's package."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def in_process(tmp: Path, n: int, before: Path | None, repeat: int) -> list[tuple[str, float, float, float]]:
    """(step, row-by-row s, before s, this s) of the work around the engine, on ``tmp / "w.csv"``.

    "row-by-row" is the old way (the csv module; ``row(i).to_dict()`` and ``json.dumps`` a row),
    "before" the ``--before`` tree's code for the same step (NaN without it), each the best of
    ``repeat`` runs.
    """
    sys.path.insert(0, str(ROOT / "src"))
    from pitchbot import simulate_batch
    from pitchbot.cli.common import _read_weights_checked, read_weights_csv, to_json
    from pitchbot.cli.simulate import format_batch_table
    from pitchbot.columns import json_lines, write_batch

    old_cols = old_sim = None
    if before is not None:
        old_cols = _load_module(before / "pitchbot" / "columns.py", "before_columns")
        old_sim = _load_module(before / "pitchbot" / "cli" / "simulate.py", "before_cli_simulate")
    path = tmp / "w.csv"
    text = path.read_text()
    nan = float("nan")

    def timed(fn) -> float:
        if fn is None:
            return nan
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return min(times)

    rows = [("read the CSV", timed(lambda: _read_weights_checked(text, str(path), 4)), nan,
             timed(lambda: read_weights_csv(str(path), 4)))]  # fmt: skip
    batch = simulate_batch(read_weights_csv(str(path), 4))
    t_engine = timed(lambda: simulate_batch(read_weights_csv(str(path), 4)))

    def old_json() -> None:
        for i in range(len(batch)):
            to_json(batch.row(i).to_dict(include_params=False), compact=True)

    def maybe(module, fn):
        return None if module is None else (lambda: fn(module))

    old_lines = maybe(old_cols, lambda m: "".join(m.json_lines(batch)))
    rows.append(
        ("--json lines", timed(old_json), timed(old_lines), timed(lambda: "".join(json_lines(batch))))
    )
    for ext in ("parquet", "jsonl", "csv"):
        out = tmp / f"x.{ext}"
        old_write = maybe(old_cols, lambda m, out=out: m.write_batch(batch, out))
        rows.append(
            (f"--out .{ext} (write)", nan, timed(old_write), timed(lambda out=out: write_batch(batch, out)))
        )
    rows.append(("plain table", nan, timed(maybe(old_sim, lambda m: "".join(m.format_batch_table(batch)))),
                 timed(lambda: "".join(format_batch_table(batch)))))  # fmt: skip
    rows.append(("the engine (simulate_batch)", nan, nan, t_engine))

    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=50_000, help="rows of the weights file (default 50000)")
    ap.add_argument("--repeat", type=int, default=2, help="timed runs of each command; the best counts")
    ap.add_argument("--before", type=Path, default=None, metavar="SRC",
                    help="also time the pitchbot in this src folder (e.g. /work/main/src)")  # fmt: skip
    ap.add_argument("--before-cache", type=Path, default=None, metavar="DIR",
                    help="numba cache folder of the --before code (default: a temporary one, compiled "
                    "afresh each run); kept between runs, its compile is paid once")  # fmt: skip
    ap.add_argument("--sample", type=int, default=20, help="throws run on the scipy reference (default 20)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    ap.add_argument("--steps-only", action="store_true", help="only the in-process steps (no subprocesses)")
    ap.add_argument("--rest-of", type=Path, default=None, help=argparse.SUPPRESS)  # a subprocess's work
    ap.add_argument("--tmp", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.rest_of is not None:
        print(json.dumps(rest_of_simulate(args.rest_of, args.tmp, args.repeat)))
        return
    rng = np.random.default_rng(args.seed)
    W = np.column_stack([rng.uniform(0, 1, args.n), rng.uniform(-1, 1, (args.n, 3))])
    with tempfile.TemporaryDirectory(prefix="pitchbot-bench-cli-") as d:
        tmp = Path(d)
        np.savetxt(tmp / "w.csv", W, delimiter=",", header="w1,w2,w3,w4", comments="", fmt="%.6f")
        (tmp / "one.csv").write_text("0.451,0.364,0.628,0.170\n")
        rows = [] if args.steps_only else measure("this", ROOT / "src", tmp, args.n, args.repeat, None)
        if args.before is not None and not args.steps_only:
            cache = args.before_cache or tmp / "numba-before"
            rows += measure("before", args.before.resolve(), tmp, args.n, args.repeat, cache)
        steps_load = load()
        steps = in_process(tmp, args.n, None if args.before is None else args.before.resolve(), args.repeat)
    sys.path.insert(0, str(ROOT / "src"))
    from pitchbot import RobotParams
    from pitchbot.engine.reference import reference_batch

    t0 = time.perf_counter()
    reference_batch(W[: args.sample], RobotParams(), "horizontal", processes=1)
    ref = args.sample / (time.perf_counter() - t0)
    head = f"{'code':<8}{'command':<40}{'wall [s]':>10}{'net throws/s':>14}{'x scipy':>9}"
    print(head + "  load (1, 5, 15 min)")
    for label, what, t, rate, ld in rows:
        r = "" if rate is None else f"{rate:,.0f}"
        x = "" if rate is None else f"{rate / ref:,.0f}"
        print(f"{label:<8}{what:<40}{t:>10.2f}{r:>14}{x:>9}  {ld}")
    print(f"{'scipy':<8}{'reference, 1 process':<40}{args.sample / ref:>10.2f}{ref:>14,.0f}{1:>9}  {load()}")
    print(f"\nin one process, {args.n} rows, best of {args.repeat} (load {steps_load}, then {load()}):")
    print(f"{'step':<42}{'row-by-row':>11}{'before':>9}{'this':>9}{'before/this':>12}")

    def cell(x: float, width: int) -> str:
        return f"{'':>{width}}" if x != x else f"{x:>{width}.3f}"  # NaN: not measured

    for what, slow, old, new in steps:
        ratio = "" if old != old else f"{old / new:.1f}x"
        print(f"{what:<42}{cell(slow, 11)}{cell(old, 9)}{cell(new, 9)}{ratio:>12}")


if __name__ == "__main__":
    main()
