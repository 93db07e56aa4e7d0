"""Benchmark of the global search: the paper's coarse grid (101,871 throws) into an atlas.

    python benchmarks/search.py                    # wall time, throughput, identity check, findings
    python benchmarks/search.py --memory 10000000  # peak memory of a 10M-throw search (stand-in engine)
    python benchmarks/search.py --scheduler local --workers 2   # Dask against in-process, same run

The Dask mode times the paper's grid in process and on a Dask cluster (a
LocalCluster of N workers, or a running scheduler at tcp://HOST:PORT),
alternately, best of --repeat each, checks that both atlases hold the same
rows bit for bit, and prints throws/s of both, the overhead per chunk and in
per cent, the cluster's start-up (not in the timings), the per-chunk costs
the workers measured, the merge rate and the scheduler's rate on empty tasks;
from these it models the 820-million-throw fine grid (step 0.01 over the whole
box) on 1, 8, 64 and 512 workers.

The first mode warms the compile cache, then times ``run_search`` on the
paper's grid (chunks, part files, merge into Parquet: the whole command's
work), checks that a seeded sample of atlas rows is identical to simulating
each throw alone, and prints the paper's qualitative findings: correlations
of (v, d_b, omega), the throws nearest the base point (1.23 m/s, 195.0 deg,
868.4 deg/s) and how many lie within J < 5 of it.

The second mode runs a Sobol search of N throws with the engine replaced by
a cheap stand-in (the runner, part files and merge are the real ones) and
prints the process's peak resident memory, to show that memory is bounded
by the chunk size, not by N.  Timings on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _load() -> str:
    import os

    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def _cli_wall(args: list[str], repeat: int) -> float:
    """Best wall time of ``python -m pitchbot ARGS`` (a fresh process: imports, cache loading)."""
    import subprocess

    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pitchbot", *args], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)  # fmt: skip
        times.append(time.perf_counter() - t)
    return min(times)


def paper_grid_benchmark(check_rows: int, seed: int, keep: Path | None, raw: bool, repeat: int) -> None:
    from pitchbot import RobotParams, simulate, simulate_batch
    from pitchbot.engine.reference import reference_batch
    from pitchbot.search.atlas import atlas_info, load_atlas
    from pitchbot.search.grids import BASE_POINT, make_search_spec
    from pitchbot.search.run import run_search
    from pitchbot.simulate import EngineOptions

    t = time.perf_counter()
    simulate_batch(np.array([[0.451, 0.364, 0.628, 0.170]] * 4))
    simulate_batch(np.array([[0.451, 0.364, 0.628, 0.170]] * 4), options=EngineOptions(recontact=False))
    print(f"warm-up (compile cache)      {time.perf_counter() - t:8.2f} s")
    spec = make_search_spec("paper")
    n = spec.first.n_points
    print(f"paper grid                   {n:,} throws (0<=w1<=1, -1<=w2..w4<=1, step 0.1)")
    W_ref = spec.first.points(0, n)[np.random.default_rng(seed).choice(n, 20, replace=False)]
    t = time.perf_counter()
    reference_batch(W_ref, RobotParams(), "horizontal", processes=1)
    ref = len(W_ref) / (time.perf_counter() - t)
    print(f"scipy reference              {ref:8,.0f} throws/s (20 grid throws, 1 process; load {_load()})")
    with tempfile.TemporaryDirectory() as tmp:
        out = keep or Path(tmp) / "paper.parquet"
        unchecked = Path(tmp) / "paper-unchecked.parquet"
        rates = {}
        for label, path, opts in (
            ("search, no re-contact check", unchecked, EngineOptions(recontact=False)),
            ("search --recontact", out, EngineOptions()),
        ):
            walls = []
            for _ in range(repeat):
                t = time.perf_counter()
                run_search(spec, out=path, progress=False, options=opts)
                walls.append(time.perf_counter() - t)
            wall = min(walls)
            rates[label] = n / wall
            print(
                f"{label:<28} {wall:8.2f} s   {n / wall:8,.0f} throws/s = {n / wall / ref:,.0f}x scipy "
                f"(run_search, best of {repeat}: " + ", ".join(f"{x:.2f}" for x in walls)
                + f" s; target < 1.5 s; load {_load()})"
            )
        a, b = rates["search, no re-contact check"], rates["search --recontact"]
        print(f"  skipping the check         {a / b:8.2f}x the throughput of the checked search")
        t_start = _cli_wall(["search", "--grid", "0,0,0,0", "--out", str(Path(tmp) / "one.parquet"),
                             "--quiet"], repeat)  # fmt: skip
        t_cli = _cli_wall(["search", "--grid", "paper", "--out", str(Path(tmp) / "cli.parquet"), "--quiet"],
                          repeat)  # fmt: skip
        print(
            f"pitchbot search --grid paper {t_cli:8.2f} s wall incl. start-up (a fresh process, best of "
            f"{repeat}; target < 3 s); start-up alone (1-throw search) {t_start:.2f} s; load {_load()}"
        )
        t = time.perf_counter()
        done = load_atlas(unchecked).check_recontact()
        t_second = time.perf_counter() - t
        full = load_atlas(out)
        same = all(
            np.array_equal(getattr(done, c), getattr(full, c), equal_nan=getattr(full, c).dtype.kind == "f")
            for c in ("status", "t_release", "v", "direction_deg", "omega_deg_s", "recontact", "ending")
        )  # fmt: skip
        print(
            f"second pass (check_recontact) {t_second:7.2f} s for the whole unchecked atlas (load, the "
            f"check from the stored release states, full re-runs where the link meets the disk again); "
            f"equals the checked atlas: {same}; load {_load()}"
        )
        print(f"atlas file                   {out.stat().st_size / 2**20:8.2f} MiB")
        wall = n / b
        if raw:
            W = spec.first.points(0, n)
            raws = []
            for _ in range(repeat):
                t = time.perf_counter()
                simulate_batch(W)
                raws.append(time.perf_counter() - t)
            t_raw = min(raws)
            print(
                f"simulate_batch alone         {t_raw:8.2f} s  ({n / t_raw:,.0f} throws/s best of {repeat}; "
                f"the runner adds {100 * (wall / t_raw - 1):+.0f}%, noisy)"
            )
        atlas = load_atlas(out)
        rng = np.random.default_rng(seed)
        rows = np.sort(rng.choice(len(atlas), size=min(check_rows, len(atlas)), replace=False))
        mismatches = 0
        for i in rows:
            r = simulate(atlas.weights[i])
            same = int(atlas.status[i]) == int(r.status) and bool(atlas.recontact[i]) == r.recontact
            same &= atlas.t_release[i] == r.end_time and bool(atlas.slip[i]) == r.slip
            if r.release is not None:
                rel = r.release
                same &= (atlas.v[i], atlas.direction_deg[i], atlas.omega_deg_s[i]) == (
                    rel.v, rel.direction_deg, rel.omega_deg_s,
                )  # fmt: skip
                same &= (atlas.x[i], atlas.y[i]) == rel.position and (
                    atlas.vx[i],
                    atlas.vy[i],
                ) == rel.velocity
                same &= int(atlas.final_mode[i]) == int(rel.mode)
            else:
                same &= bool(np.isnan(atlas.v[i]))
            mismatches += not same
        print(
            f"identity check               {len(rows)} seeded rows vs simulate() alone: {mismatches} differ"
        )
        info = atlas_info(atlas)
        c = info["correlations"]
        print(f"released                     {info['n_released']:,} ({info['n_at_rest']:,} at rest left out)")
        print(
            f"Pearson r (released, moving) v-d_b {c['v-d']:+.3f}  omega-d_b {c['w-d']:+.3f}  "
            f"v-omega {c['v-w']:+.3f}"
        )
        for mode, cm in info["correlations_by_release_mode"].items():
            print(
                f"  released from {mode:<11}  v-d_b {cm['v-d']:+.3f}  omega-d_b {cm['w-d']:+.3f}  "
                f"v-omega {cm['v-w']:+.3f}  ({cm['n']:,})"
            )
        sl = info["slices"]
        s_v = sl["v"]
        print(
            f"at v = 1.23 +- 0.01 m/s      {s_v['n']:,} throws: d_b {s_v['direction_deg']['range'][0]:.1f}.."
            f"{s_v['direction_deg']['range'][1]:.1f} deg, omega {s_v['omega_deg_s']['range'][0]:.0f}.."
            f"{s_v['omega_deg_s']['range'][1]:.0f} deg/s"
        )
        t = time.perf_counter()
        idx, J = atlas.nearest(BASE_POINT, k=5)
        dt_q = time.perf_counter() - t
        t = time.perf_counter()
        atlas.nearest((1.0, 190.0, 700.0), k=5)
        dt_q2 = time.perf_counter() - t
        print(
            f"nearest query                first {dt_q * 1e3:.1f} ms (builds the KD-tree), "
            f"then {dt_q2 * 1e3:.2f} ms"
        )
        within = atlas.within(BASE_POINT, 5.0)
        print(
            f"throws with J < 5 of base    {within.size}  (base point v=1.23 m/s, d_b=195.0 deg, "
            "omega=868.4 deg/s)"
        )
        for i, j in zip(idx, J, strict=True):
            w = ", ".join(f"{x:+.1f}" for x in atlas.weights[i])
            print(
                f"  J={j:6.3f}  W=({w})  v={atlas.v[i]:.4f} m/s  d_b={atlas.direction_deg[i]:.2f} deg  "
                f"omega={atlas.omega_deg_s[i]:.1f} deg/s"
            )
    print(f"peak memory                  {_rss_mib():8.0f} MiB")


def memory_benchmark(n: int, chunk: int) -> None:
    import pitchbot.search.run as run
    from pitchbot import RobotParams
    from pitchbot.search.grids import make_search_spec
    from pitchbot.simulate import BatchResult

    def stand_in(W, params=None, plane="horizontal", options=None):
        m = W.shape[0]
        s = W.sum(axis=1)
        z = np.zeros(m)
        return BatchResult(
            weights=W, plane=plane, status=np.full(m, 2, np.int8), t_release=0.5 + 0.01 * s, v=np.abs(s),
            direction_deg=190 + s, omega_deg_s=700 * np.abs(s), x=W[:, 0], y=W[:, 1], vx=W[:, 2], vy=W[:, 3],
            final_mode=np.full(m, 2, np.int8), n_modes=np.full(m, 3, np.int8),
            modes=np.zeros((m, 32), np.int8), mode_times=np.zeros((m, 32)), peak_friction_ratio=z,
            slip=np.zeros(m, bool), recontact=np.zeros(m, bool), params=params or RobotParams(),
        )  # fmt: skip

    run.simulate_batch = stand_in
    spec = make_search_spec("0:1,-1:1*3", samples=n, sampler="sobol", seed=0)
    base = _rss_mib()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "big.parquet"
        t = time.perf_counter()
        run.run_search(spec, out=out, progress=sys.stderr.isatty(), chunk_size=chunk)
        wall = time.perf_counter() - t
        size = out.stat().st_size
    print(f"throws                       {n:,} (Sobol, stand-in engine, chunks of {chunk:,})")
    print(f"wall time                    {wall:8.1f} s (runner, part files, merge; no physics)")
    print(f"atlas file                   {size / 2**20:8.0f} MiB")
    print(f"peak memory                  {_rss_mib():8.0f} MiB (of which {base:.0f} MiB before the search)")


FINE_GRID = 101 * 201**3  # step 0.01: 0<=w1<=1 (101 values), -1<=w2..w4<=1 (201 values each)


def _noop(i: int) -> int:
    return i


def dask_benchmark(scheduler: str | None, workers: int | None, repeat: int, chunk: int | None) -> None:
    import math
    import os

    import pyarrow.parquet as pq

    from pitchbot import simulate_batch
    from pitchbot.search.cluster import DaskBackend, parse_cluster
    from pitchbot.search.grids import make_search_spec
    from pitchbot.search.run import DEFAULT_CHUNK, run_search

    t = time.perf_counter()
    simulate_batch(np.array([[0.451, 0.364, 0.628, 0.170]] * 4))
    print(f"warm-up (compile cache)      {time.perf_counter() - t:8.2f} s")
    spec = make_search_spec("paper")
    n = spec.first.n_points
    t = time.perf_counter()
    backend = DaskBackend(parse_cluster(scheduler, workers)).open()
    try:
        backend.warm()
        t_start = time.perf_counter() - t
        threads = backend.threads()
        print(f"cluster                      {backend.describe()}, {threads} worker threads, "
              f"started in {t_start:.2f} s (not in the timings below)")  # fmt: skip
        with tempfile.TemporaryDirectory() as tmp:
            results: dict[str, list[tuple[float, float]]] = {"in-process": [], "dask": []}
            n_chunks = {}
            for r in range(repeat):
                for kind in ("in-process", "dask") if r % 2 == 0 else ("dask", "in-process"):
                    out = Path(tmp) / f"{kind}.parquet"
                    stamps: list[float] = []
                    backend.chunk_times.clear()
                    t = time.perf_counter()
                    run_search(spec, out=out, progress=False, chunk_size=chunk,
                               backend=backend if kind == "dask" else None,
                               on_chunk=lambda *_, s=stamps: s.append(time.perf_counter()))  # fmt: skip
                    end = time.perf_counter()
                    results[kind].append((end - t, end - stamps[-1]))
                    n_chunks[kind] = len(stamps)
                    if kind == "dask":
                        chunk_times = list(backend.chunk_times)
            t1 = pq.read_table(Path(tmp) / "in-process.parquet")
            t2 = pq.read_table(Path(tmp) / "dask.parquet")
            same = t1.num_rows == t2.num_rows and all(
                np.array_equal(
                    t1.column(c).to_numpy().view(np.uint64) if t1.column(c).type == "double"
                    else t1.column(c).to_numpy(),
                    t2.column(c).to_numpy().view(np.uint64) if t2.column(c).type == "double"
                    else t2.column(c).to_numpy(),
                )  # fmt: skip
                for c in t1.column_names
            )
        w_in, m_in = min(results["in-process"])
        w_dk, m_dk = min(results["dask"])
        c_in, c_dk = n_chunks["in-process"], n_chunks["dask"]
        print(f"paper grid                   {n:,} throws; best of {repeat} runs each, alternating")
        print(f"in-process                   {w_in:8.2f} s  {n / w_in:9,.0f} throws/s  ({c_in} chunks)")
        print(f"dask                         {w_dk:8.2f} s  {n / w_dk:9,.0f} throws/s  ({c_dk} chunks)  "
              f"= {w_in / w_dk:.2f} x in-process")  # fmt: skip
        over = w_dk - w_in
        print(f"overhead                     {100 * over / w_in:+8.1f} %  "
              f"({1e3 * over / c_dk:+.1f} ms per chunk; target <= 20 %)")  # fmt: skip
        runs_in = ", ".join(f"{w:.2f}" for w, _ in results["in-process"])
        runs_dk = ", ".join(f"{w:.2f}" for w, _ in results["dask"])
        print(f"all runs (s)                 in-process {runs_in}; dask {runs_dk}")
        print(f"same rows bit for bit        {same}")
        rows = np.array([c[0] for c in chunk_times], dtype=float)
        sim = np.array([c[1] for c in chunk_times])
        wri = np.array([c[2] for c in chunk_times])
        per_throw = float(sim.sum() / rows.sum())
        per_write = float(wri.sum() / rows.sum())
        eng = int(os.environ.get("PITCHBOT_ENGINE_THREADS", "0")) or max(1, (os.cpu_count() or 1) // threads)
        print(f"per chunk on a worker        simulate {1e6 * per_throw:.1f} us/throw, write "
              f"{1e6 * per_write:.2f} us/throw ({len(chunk_times)} chunks of the last dask run, "
              f"{eng} engine thread(s) each)")  # fmt: skip
        merge_rate = n / min(m_in, m_dk)
        print(f"merge into one file          {min(m_in, m_dk):8.2f} s  "
              f"({merge_rate:,.0f} rows/s on the client)")  # fmt: skip
        k = 2000
        t = time.perf_counter()
        futs = backend.client.map(_noop, range(k), pure=False)
        backend.client.gather(futs)
        sched = (time.perf_counter() - t) / k
        del futs
        print(f"scheduler, empty tasks       {1e3 * sched:8.3f} ms per task ({k} tasks)")
    finally:
        backend.close()
    # model: one worker = one core running one chunk at a time (per-throw cost as measured above,
    # times the engine threads it had); rounds of equal chunks; the scheduler's per-task cost bounds
    # the task rate; the merge runs on the client after the last chunk.
    core_s = (per_throw + per_write) * eng
    ch = DEFAULT_CHUNK
    n_ch = math.ceil(FINE_GRID / ch)
    print()
    print(f"model: fine grid, step 0.01 over the whole box: {FINE_GRID:,} throws in {n_ch:,} chunks "
          f"of {ch:,}")  # fmt: skip
    print(f"  per throw on one core {1e6 * core_s:.1f} us, scheduler {1e3 * sched:.2f} ms/task, "
          f"merge {merge_rate:,.0f} rows/s")  # fmt: skip
    print("  workers  chunks/worker    compute       merge       total")
    for w in (1, 8, 64, 512):
        rounds = math.ceil(n_ch / w)
        compute = max(rounds * ch * core_s, n_ch * sched)
        merge = FINE_GRID / merge_rate
        print(f"  {w:7d}  {rounds:13,d}  {_hms(compute):>9}  {_hms(merge):>10}  {_hms(compute + merge):>10}")


def _hms(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--check-rows", type=int, default=300, help="rows to compare with simulate() (default 300)"
    )
    ap.add_argument("--seed", type=int, default=0, help="seed of the rows checked (default 0)")
    ap.add_argument(
        "--keep", type=Path, default=None, help="write the paper atlas here instead of a temp dir"
    )
    ap.add_argument("--repeat", type=int, default=2, help="timed runs; the best is reported (default 2)")
    ap.add_argument("--no-raw", action="store_true", help="skip timing simulate_batch on the whole grid")
    ap.add_argument("--memory", type=int, default=None, metavar="N", help="memory benchmark with N throws")
    ap.add_argument("--chunk-size", type=int, default=None,
                    help="chunk size (default: 20,000 for the memory benchmark, the runner's own otherwise)")
    ap.add_argument("--scheduler", default=None, metavar="local|tcp://HOST:PORT",
                    help="compare the Dask back end with in-process on the paper grid")
    ap.add_argument("--workers", type=int, default=None, metavar="N", help="local cluster workers")
    args = ap.parse_args()
    if args.scheduler or args.workers:
        dask_benchmark(args.scheduler, args.workers, args.repeat, args.chunk_size)
    elif args.memory:
        memory_benchmark(args.memory, args.chunk_size or 20_000)
    else:
        paper_grid_benchmark(args.check_rows, args.seed, args.keep, not args.no_raw, args.repeat)


if __name__ == "__main__":
    main()
