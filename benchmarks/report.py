"""Time ``pitchbot reproduce --quick`` and the default run, stage by stage, in one run.

Each run is a fresh process (``python -m pitchbot reproduce --out DIR``, stderr not a terminal,
so no bars) into a temporary folder; its stage run times are read back from the report's
``report.json`` (``stage_time_s``), and the wall time of the whole command (start-up, every
stage, writing the page and moving the folder into place) is measured around it.  The load
average is printed before and after each run: on a shared machine the figures are several
times a quiet machine's.

The cache folder (``PITCHBOT_CACHE``: the derivation of the first stage and the planners'
atlases) is a new empty one unless ``--cache DIR`` is given, so the first run of each kind is
the cold one; ``--runs 2`` runs each kind again on the now warm cache (the derivation is then
copied from the cache).  numba's compile cache is the installed one (warm it first: the first
compile takes minutes and is not part of these figures; a line on stderr says so when it
happens).  For scale, the scipy reference (solve_ivp DOP853, tight tolerance, one process) and
the compiled engine are timed on the same throws in this process.

    python benchmarks/report.py                      # --quick, cold then warm cache
    python benchmarks/report.py --default            # also the default (full) run
    python benchmarks/report.py --runs 1 --cache ~/.cache/pitchbot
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
#: Targets of issue 13 on a quiet 2-core machine (s): reproduce --quick and the default run.
TARGETS = {"quick": 60.0, "default": 180.0}


def load() -> str:
    return ", ".join(f"{x:.1f}" for x in os.getloadavg())


def run_report(kind: str, out: Path, cache: Path, workers: str = "1") -> tuple[float, dict, str, str]:
    """(wall s, report.json, load before, load after) of one ``pitchbot reproduce`` run."""
    env = dict(os.environ, PITCHBOT_CACHE=str(cache), MPLBACKEND="Agg", PITCHBOT_REPORT_WORKERS=workers)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, "-m", "pitchbot", "reproduce", "--out", str(out)]
    if kind == "quick":
        cmd.append("--quick")
    before = load()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    if "compiling the engine" in proc.stderr:
        print("  (numba compiled the engine during this run: its figures include the compile)")
    return wall, json.loads((out / "report.json").read_text()), before, load()


def engine_scale(n: int) -> tuple[float, float]:
    """(engine throws/s, scipy reference throws/s) on ``n`` random paper-range throws."""
    sys.path.insert(0, str(ROOT / "src"))
    from pitchbot import RobotParams, simulate_batch
    from pitchbot.engine.reference import reference_batch

    rng = np.random.default_rng(0)
    W = np.column_stack([rng.uniform(0, 1, n), rng.uniform(-1, 1, (n, 3))])
    simulate_batch(W[:4])
    t0 = time.perf_counter()
    simulate_batch(np.repeat(W, 200, axis=0))
    engine = 200 * n / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    reference_batch(W, RobotParams(), "horizontal", processes=1)
    return engine, n / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--default", action="store_true", help="also time the default (full) run")
    ap.add_argument("--no-quick", action="store_true", help="skip the --quick run")
    ap.add_argument("--runs", type=int, default=2, help="runs of each kind (the first on the cold cache)")
    ap.add_argument("--cache", type=Path, default=None, metavar="DIR",
                    help="PITCHBOT_CACHE of the runs (default: a new empty folder)")  # fmt: skip
    ap.add_argument("--sample", type=int, default=10, help="throws of the scipy reference (default 10)")
    ap.add_argument("--one-process", action="store_true",
                    help="also run each kind once more with PITCHBOT_REPORT_WORKERS=0 (no worker process), "
                    "on the warm cache")  # fmt: skip
    args = ap.parse_args()
    kinds = ([] if args.no_quick else ["quick"]) + (["default"] if args.default else [])
    with tempfile.TemporaryDirectory(prefix="pitchbot-bench-report-") as d:
        tmp = Path(d)
        cache = args.cache or tmp / "cache"
        results = []
        for kind in kinds:
            for run in range(args.runs):
                label = f"{kind} #{run + 1}" + (" (cold cache)" if run == 0 and args.cache is None else "")
                flag = "--quick " if kind == "quick" else ""
                print(f"running reproduce {flag}({label}), load {load()} ...", flush=True)
                wall, doc, before, after = run_report(kind, tmp / f"{kind}-{run}", cache)
                results.append((kind, label, wall, doc, before, after))
            if args.one_process:
                label = f"{kind}, one process"
                print(f"running reproduce ({label}), load {load()} ...", flush=True)
                wall, doc, before, after = run_report(kind, tmp / f"{kind}-one", cache, workers="0")
                results.append((kind, label, wall, doc, before, after))
        engine, ref = engine_scale(args.sample)
        scale_load = load()
    stages = list(dict.fromkeys(s for *_, doc, _, _ in results for s in doc["stage_time_s"]))
    width = max(len(s) for s in stages) + 2
    head = f"{'stage':<{width}}" + "".join(f"{label:>22}" for _, label, *_ in results)
    print()
    print(head)
    for s in stages:
        cells = "".join(f"{doc['stage_time_s'].get(s, float('nan')):>22.1f}" for *_, doc, _, _ in results)
        print(f"{s:<{width}}{cells}")
    print(f"{'sum of stages':<{width}}" + "".join(
        f"{sum(doc['stage_time_s'].values()):>22.1f}" for *_, doc, _, _ in results))  # fmt: skip
    print(f"{'run_time_s (report.json)':<{width}}" + "".join(
        f"{doc['run_time_s']:>22.1f}" for *_, doc, _, _ in results))  # fmt: skip
    print(f"{'wall, whole command':<{width}}" + "".join(f"{w:>22.1f}" for _, _, w, *_ in results))
    print(f"{'worker process busy':<{width}}" + "".join(
        f"{doc.get('background_busy_s', 0.0):>22.1f}" for *_, doc, _, _ in results))  # fmt: skip
    print(f"{'target (quiet machine)':<{width}}" + "".join(f"{TARGETS[k]:>22.0f}" for k, *_ in results))
    print(f"{'load before':<{width}}" + "".join(f"{b:>22}" for *_, b, _ in results))
    print(f"{'load after':<{width}}" + "".join(f"{a:>22}" for *_, a in results))
    print(
        f"\nfor scale, in this process (load {scale_load}): engine {engine:,.0f} throws/s, scipy reference "
        f"{ref:,.1f} throws/s (1 process), ratio {engine / ref:,.0f}x"
    )


if __name__ == "__main__":
    main()
