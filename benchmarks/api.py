"""The notebook API's batch line: ``pitchbot.simulate_batch(W).to_pandas()`` on 10,000 throws.

Prints, after a warm-up (which compiles the engine or loads it from numba's cache), the best of
``--repeat`` runs of: the batch simulation, ``.to_pandas()``, ``.to_arrow()`` and their sum, for
``--n`` throws from the paper's weight ranges; the scipy reference (solve_ivp DOP853, one
process) on a sample in the same run, and the ratio of the two throughputs; and the load
average, since the machine may be shared.  The issue's goal: the sum under 0.5 s.

    python benchmarks/api.py [--n 10000] [--sample 40] [--repeat 3] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import pitchbot


def paper_random(n: int, rng: np.random.Generator) -> np.ndarray:
    """Random weight vectors in the paper's ranges (0 <= w1 <= 1, -1 <= w2..w4 <= 1)."""
    return np.column_stack([rng.uniform(0, 1, n), rng.uniform(-1, 1, (n, 3))])


def best_of(repeat: int, fn) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=10_000, help="throws (default 10000)")
    ap.add_argument("--sample", type=int, default=40, help="throws run on the scipy reference (default 40)")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs; the best is reported (default 3)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    args = ap.parse_args()
    from pitchbot.engine.reference import reference_batch

    W = paper_random(args.n, np.random.default_rng(args.seed))
    batch = pitchbot.simulate_batch(W)  # warm-up: engine, pandas and pyarrow imports
    batch.to_pandas()
    batch.to_arrow()
    load = os.getloadavg()
    t_sim = best_of(args.repeat, lambda: pitchbot.simulate_batch(W))
    t_pd = best_of(args.repeat, batch.to_pandas)
    t_pa = best_of(args.repeat, batch.to_arrow)
    t_both = best_of(args.repeat, lambda: pitchbot.simulate_batch(W).to_pandas())
    t0 = time.perf_counter()
    reference_batch(W[: args.sample], pitchbot.RobotParams(), "horizontal", processes=1)
    ref_rate = args.sample / (time.perf_counter() - t0)
    load_after = os.getloadavg()
    n = args.n
    la = " ".join(f"{x:.2f}" for x in load)
    lb = " ".join(f"{x:.2f}" for x in load_after)
    print(f"load average (1, 5, 15 min): before {la}, after {lb}; {os.cpu_count()} cores")
    print(f"{'step':<44}{'time [s]':>10}{'throws/s':>12}{'x scipy':>10}")
    rows = [
        ("simulate_batch(W)", t_sim),
        ("BatchResult.to_pandas()", t_pd),
        ("BatchResult.to_arrow()", t_pa),
        ("simulate_batch(W).to_pandas()  [goal < 0.5 s]", t_both),
    ]
    for name, t in rows:
        print(f"{name:<44}{t:>10.3f}{n / t:>12,.0f}{n / t / ref_rate:>10,.0f}")
    print(f"{'scipy reference (1 process, ' + str(args.sample) + ' throws)':<44}"
          f"{args.sample / ref_rate:>10.3f}{ref_rate:>12,.0f}{1:>10}")  # fmt: skip


if __name__ == "__main__":
    main()
