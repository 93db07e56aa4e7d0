"""Throughput and accuracy of the fast engine against the scipy reference, in one run.

Prints, for each plane: throws per second of the batch engine on N random
throws from the paper's weight ranges (after a warm-up that also compiles),
throws per second of the scipy reference (solve_ivp, DOP853, rtol 1e-11) on a
sample, their ratio, and the largest differences between the two on that
sample.  Each plane is run at mu = inf (the paper's rolling disk) and at
``--mu`` (default 1: the sliding modes), and the last column gives the cost
of sliding: the engine's time at that mu over its time at mu = inf.  The
load average is printed next to the figures.  Timings depend on the machine's
load; run it on a quiet machine.

    python benchmarks/engine.py [--n 20000] [--sample 200] [--seed 0] [--mu 1]
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from pitchbot import RobotParams, simulate_batch
from pitchbot.engine.reference import reference_batch


def paper_random(n: int, rng: np.random.Generator) -> np.ndarray:
    """Random weight vectors in the paper's ranges (0<=w1<=1, -1<=w2..w4<=1)."""
    return np.column_stack([rng.uniform(0, 1, n), rng.uniform(-1, 1, (n, 3))])


def angle_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a - b + 180.0) % 360.0 - 180.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20000, help="throws timed on the batch engine (default 20000)")
    ap.add_argument("--sample", type=int, default=200, help="throws run on the scipy reference (default 200)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    ap.add_argument("--repeat", type=int, default=3, help="timed batch runs; the best is reported")
    ap.add_argument("--mu", type=float, default=1.0, help="friction of the sliding run (default 1)")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"{'plane':<11}{'mu':>5}{'engine/s':>11}{'scipy/s':>10}{'ratio':>9}{'max|dv|':>11}{'max|dd|':>11}"
          f"{'max|dw|':>11}{'max|dt|':>11}{'status=':>9}{'modes=':>8}{'cost':>7}{'load':>7}")  # fmt: skip
    for plane in ("horizontal", "vertical"):
        W = paper_random(args.n, rng)
        best_inf = None
        for mu in (math.inf, args.mu):
            best_inf = run_one(plane, mu, W, args, best_inf)
    print("units: v m/s, d deg, w deg/s, t s; engine/s on all cores, scipy/s on one process; "
          "cost = engine time at mu / engine time at mu = inf; load = 1-minute load average")


def run_one(
    plane: str, mu: float, W: np.ndarray, args: argparse.Namespace, best_inf: float | None
) -> float:
    """Time the engine at one mu, compare a sample with the reference, print a row;
    returns the engine's best time at mu = inf (this one's when best_inf is None), s."""
    params = RobotParams(mu=mu)
    simulate_batch(W[:100], params, plane)  # warm-up (compile or load the cache)
    best = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        simulate_batch(W, params, plane)
        best = min(best, time.perf_counter() - t0)
    rate = args.n / best
    Ws = W[: args.sample]
    fast = simulate_batch(Ws, params, plane)
    t0 = time.perf_counter()
    ref = reference_batch(Ws, params, plane, processes=1)  # re-contact checked and continued, as the engine
    ref_rate = len(Ws) / (time.perf_counter() - t0)
    same_status = fast.status.astype(int) == ref["status"]
    same_modes = np.all(fast.modes.astype(int) == ref["modes"], axis=1)
    both = fast.released & (ref["status"] <= 2)
    dv = np.abs(fast.v[both] - ref["v"][both])
    dd = np.abs(angle_diff(fast.direction_deg[both], ref["direction_deg"][both]))
    dw = np.abs(fast.omega_deg_s[both] - ref["omega_deg_s"][both])
    dt = np.abs(fast.t_release - ref["t_release"])
    cost = 1.0 if best_inf is None else best / best_inf
    print(
        f"{plane:<11}{mu:>5g}{rate:>11.0f}{ref_rate:>10.1f}{rate / ref_rate:>9.0f}"
        f"{dv.max(initial=0):>11.2e}{dd.max(initial=0):>11.2e}{dw.max(initial=0):>11.2e}"
        f"{dt.max(initial=0):>11.2e}{same_status.mean():>9.1%}{same_modes.mean():>8.1%}"
        f"{cost:>7.2f}{os.getloadavg()[0]:>7.2f}",
        flush=True,
    )
    return best if best_inf is None else best_inf


if __name__ == "__main__":
    main()
