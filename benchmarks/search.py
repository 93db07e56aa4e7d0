"""Benchmark of the global search: the paper's coarse grid (101,871 throws) into an atlas.

    python benchmarks/search.py                    # wall time, throughput, identity check, findings
    python benchmarks/search.py --memory 10000000  # peak memory of a 10M-throw search (stand-in engine)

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


def paper_grid_benchmark(check_rows: int, seed: int, keep: Path | None, raw: bool, repeat: int) -> None:
    from pitchbot import simulate, simulate_batch
    from pitchbot.search.atlas import atlas_info, load_atlas
    from pitchbot.search.grids import BASE_POINT, make_search_spec
    from pitchbot.search.run import run_search

    t = time.perf_counter()
    simulate_batch(np.array([[0.451, 0.364, 0.628, 0.170]] * 4))
    print(f"warm-up (compile cache)      {time.perf_counter() - t:8.2f} s")
    spec = make_search_spec("paper")
    with tempfile.TemporaryDirectory() as tmp:
        out = keep or Path(tmp) / "paper.parquet"
        walls = []
        for _ in range(repeat):
            t = time.perf_counter()
            run_search(spec, out=out, progress=False)
            walls.append(time.perf_counter() - t)
        wall = min(walls)
        n = spec.first.n_points
        print(f"paper grid                   {n:,} throws (0<=w1<=1, -1<=w2..w4<=1, step 0.1)")
        print(
            f"wall time (run_search)       {wall:8.2f} s   (best of {repeat}: "
            + ", ".join(f"{x:.2f}" for x in walls)
            + " s; target < 5 s with a warm cache)"
        )
        print(f"throughput                   {n / wall:8,.0f} throws/s")
        print(f"atlas file                   {out.stat().st_size / 2**20:8.2f} MiB")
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
    ap.add_argument("--chunk-size", type=int, default=20_000, help="chunk size of the memory benchmark")
    args = ap.parse_args()
    if args.memory:
        memory_benchmark(args.memory, args.chunk_size)
    else:
        paper_grid_benchmark(args.check_rows, args.seed, args.keep, not args.no_raw, args.repeat)


if __name__ == "__main__":
    main()
