"""Cold first-compile time of the engine, per entry point, in fresh subprocesses.

Each entry point runs in its own Python process with an empty numba cache (a new
``NUMBA_CACHE_DIR``, which numba reads and writes instead of the package's
``__pycache__``, so the installed cache is neither used nor touched):

- ``simulate``: ``pitchbot simulate --weights 0.451 0.364 0.628 0.170 --json``
  (what a new user's first command compiles: ``core.simulate_one``);
- ``search``: ``pitchbot search --grid paper`` (``core.simulate_many``, the paper's
  101,871 throws; the search itself takes a few seconds of the figure);
- ``search-after-simulate``: the search run again in the cache the ``simulate`` run
  left (what a user who ran ``simulate`` first pays for ``search``);
- ``warm``: ``simulate`` once more in that cache (the cache-load time of later runs).

Printed per entry point: wall time (s) of the whole process, its CPU time (user + system,
s: on a quiet machine the compile runs on one core, so this is close to the quiet wall
time, and a loaded machine inflates it much less than the wall clock), the time inside
numba's compiles (wall, s), the number of compiles (dispatcher and signature) and the
load average (1 min) before and after; with ``--profile`` also the
functions whose compile took longest (inclusive and exclusive of the callees they
compiled, s) and every function compiled for more than one signature.  Timings
depend on the machine's load: compare figures measured in the same run.

    python benchmarks/compile.py [--entry simulate,search,...] [--profile] [--top 15]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ENTRIES = {
    "simulate": ["simulate", "--weights", "0.451", "0.364", "0.628", "0.170", "--json"],
    "search": ["search", "--grid", "paper", "--quiet", "--out", "{tmp}/atlas.parquet"],
    "search-after-simulate": ["search", "--grid", "paper", "--quiet", "--out", "{tmp}/atlas.parquet"],
    "warm": ["simulate", "--weights", "0.451", "0.364", "0.628", "0.170", "--json"],
}
# entry points that run in the cache left by the "simulate" entry point
SHARED_CACHE = ("search-after-simulate", "warm")

# The child: records numba's compile events (dispatcher, argument types, start/end) and runs the CLI.
CHILD = r"""
import json, sys, time
from numba.core import event
stack, records = [], []
class Recorder(event.Listener):
    def on_start(self, ev):
        d = ev.data or {}
        f = getattr(d.get("dispatcher"), "py_func", None)
        name = f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', '?')}"
        stack.append([name, str(d.get("args")), time.perf_counter(), 0.0])
    def on_end(self, ev):
        name, args, t0, child = stack.pop()
        dt = time.perf_counter() - t0
        records.append({"func": name, "args": args, "incl": dt, "excl": dt - child})
        if stack:
            stack[-1][3] += dt
event.register("numba:compile", Recorder())
t0 = time.perf_counter()
from pitchbot.cli import main
try:
    rc = main(sys.argv[2:])
except SystemExit as e:
    rc = e.code
json.dump({"wall": time.perf_counter() - t0, "rc": rc, "records": records}, open(sys.argv[1], "w"))
"""


def load() -> float:
    """The 1-minute load average."""
    return os.getloadavg()[0]


def run_entry(argv: list[str], cache_dir: str, tmp: str) -> dict:
    """Run the CLI with argv in a child process with NUMBA_CACHE_DIR = cache_dir; its record."""
    report = Path(tmp) / "compile-report.json"
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    before = load()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, str(report), *[a.format(tmp=tmp) for a in argv]],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, check=False,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    if proc.returncode != 0 or not report.is_file():
        raise SystemExit(f"{' '.join(argv)} failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    rec = json.loads(report.read_text())
    rec.update(process_wall=wall, cpu=cpu, load_before=before, load_after=load(), stderr=proc.stderr)
    return rec


def print_profile(rec: dict, top: int) -> None:
    records = rec["records"]
    print(f"    {'function (signature count)':60s} {'incl s':>8s} {'excl s':>8s}")
    for r in sorted(records, key=lambda r: -r["excl"])[:top]:
        print(f"    {r['func'][:60]:60s} {r['incl']:8.1f} {r['excl']:8.1f}")
    counts = Counter(r["func"] for r in records)
    multi = {f: n for f, n in counts.items() if n > 1}
    if multi:
        print("    compiled for more than one signature:")
        for f, n in sorted(multi.items(), key=lambda kv: -kv[1]):
            excl = sum(r["excl"] for r in records if r["func"] == f)
            print(f"      {f}: {n} signatures, {excl:.1f} s exclusive")
            for r in records:
                if r["func"] == f:
                    print(f"        {r['args'][:150]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--entry", default=",".join(ENTRIES),
                    help=f"comma-separated entry points (default: all: {','.join(ENTRIES)})")  # fmt: skip
    ap.add_argument(
        "--profile", action="store_true", help="print the slowest compiles and repeated signatures"
    )
    ap.add_argument("--top", type=int, default=15, help="functions listed with --profile (default 15)")
    args = ap.parse_args()
    entries = [e.strip() for e in args.entry.split(",") if e.strip()]
    unknown = [e for e in entries if e not in ENTRIES]
    if unknown:
        ap.error(f"unknown entry point {unknown[0]!r}; allowed: {', '.join(ENTRIES)}")
    if any(e in SHARED_CACHE for e in entries) and "simulate" not in entries:
        entries.insert(0, "simulate")
    print(f"cold numba compile per entry point (cpus {os.cpu_count()}, python {sys.version.split()[0]})")
    with tempfile.TemporaryDirectory(prefix="pitchbot-compile-") as tmp:
        shared = tempfile.mkdtemp(dir=tmp, prefix="cache-")
        for name in entries:
            own = name not in ("simulate", *SHARED_CACHE)
            cache = tempfile.mkdtemp(dir=tmp, prefix="cache-") if own else shared
            rec = run_entry(ENTRIES[name], cache, tmp)
            n = len(rec["records"])
            compile_s = sum(r["excl"] for r in rec["records"])
            print(
                f"  {name:22s} wall {rec['process_wall']:7.1f} s  cpu {rec['cpu']:7.1f} s  "
                f"compiling {compile_s:7.1f} s  "
                f"compiles {n:3d}  load {rec['load_before']:.1f} -> {rec['load_after']:.1f}",
                flush=True,
            )
            if args.profile and n:
                print_profile(rec, args.top)


if __name__ == "__main__":
    main()
