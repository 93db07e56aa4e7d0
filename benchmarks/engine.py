"""Throughput and accuracy of the fast engine against the scipy reference, in one run.

Prints, for each plane: throws per second of the batch engine on N random
throws from the paper's weight ranges (after a warm-up that also compiles),
both ways it can run a batch: the lockstep engine (``lock/s``,
:mod:`pitchbot.engine.lockstep`) and the scalar one (``scalar/s``,
``core.simulate_many``), their ratio (``lk/sc``), the throws per CPU-second of
each (``lk/cpu``, ``sc/cpu``: process CPU time over all threads, the per-core
figure, which the machine's load inflates much less than the wall clock), the
fraction of integrator steps the lockstep engine took inside its blocks
(``inblk``), throws per second of the scipy reference (solve_ivp, DOP853,
rtol 1e-11) on a sample, the lockstep engine's ratio to it, the largest
differences between the two on that sample, and ``same``: whether the
lockstep and scalar rows are bit-identical on all N throws.  Each plane is run
at mu = inf (the paper's rolling disk) and at ``--mu`` (default 1: the
sliding modes); ``cost`` is the lockstep engine's time at that mu over its
time at mu = inf.  The load average is printed next to the figures.  Timings
depend on the machine's load; run it on a quiet machine.

    python benchmarks/engine.py [--n 100000] [--sample 200] [--seed 0] [--mu 1] [--repeat 2]
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from pitchbot import RobotParams, simulate_batch
from pitchbot.engine import core
from pitchbot.engine.lockstep import S_BLOCK_STEPS
from pitchbot.engine.reference import reference_batch
from pitchbot.simulate import BatchSimulator, EngineOptions


def paper_random(n: int, rng: np.random.Generator) -> np.ndarray:
    """Random weight vectors in the paper's ranges (0<=w1<=1, -1<=w2..w4<=1)."""
    return np.column_stack([rng.uniform(0, 1, n), rng.uniform(-1, 1, (n, 3))])


def angle_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a - b + 180.0) % 360.0 - 180.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100000, help="throws timed on the batch engine (default 100000)")
    ap.add_argument("--sample", type=int, default=200, help="throws run on the scipy reference (default 200)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    ap.add_argument("--repeat", type=int, default=2, help="timed runs of each engine; the best is reported")
    ap.add_argument("--mu", type=float, default=1.0, help="friction of the sliding run (default 1)")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"{'plane':<11}{'mu':>5}{'lock/s':>9}{'scalar/s':>9}{'lk/sc':>6}{'lk/cpu':>8}{'sc/cpu':>8}{'inblk':>6}"
          f"{'scipy/s':>8}{'ratio':>7}{'max|dv|':>9}{'max|dd|':>9}{'max|dw|':>9}{'max|dt|':>9}{'status=':>8}"
          f"{'modes=':>7}{'same':>5}{'cost':>6}{'load':>6}")  # fmt: skip
    for plane in ("horizontal", "vertical"):
        W = paper_random(args.n, rng)
        best_inf = None
        for mu in (math.inf, args.mu):
            best_inf = run_one(plane, mu, W, args, best_inf)
    print("units: v m/s, d deg, w deg/s, t s; lock/s, scalar/s on all cores (wall clock), lk/cpu, sc/cpu per "
          "CPU-second, scipy/s on one process; ratio = lock/s / scipy/s; "
          "cost = lockstep time at mu / at mu = inf; "
          f"load = 1-minute load average; {os.cpu_count()} cores")


def run_one(
    plane: str, mu: float, W: np.ndarray, args: argparse.Namespace, best_inf: float | None
) -> float:
    """Time the engine at one mu, compare a sample with the reference, print a row;
    returns the engine's best time at mu = inf (this one's when best_inf is None), s."""
    params = RobotParams(mu=mu)
    sims = {e: BatchSimulator(params, plane, EngineOptions(batch_engine=e)) for e in ("lockstep", "scalar")}
    rows = {}
    wall = {}
    cpu = {}
    for engine, sim in sims.items():
        sim.run(W[:100])  # warm-up (compile or load the cache)
        wall[engine] = cpu[engine] = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            c0 = time.process_time()
            rows[engine] = sim.run(W)
            wall[engine] = min(wall[engine], time.perf_counter() - t0)
            cpu[engine] = min(cpu[engine], time.process_time() - c0)
    lock, scalar = rows["lockstep"][1:], rows["scalar"][1:]
    same = all(np.array_equal(a, b, equal_nan=True) for a, b in zip(lock, scalar, strict=True))
    in_block = sims["lockstep"].last_stats[:, S_BLOCK_STEPS].sum() / lock[0][:, core.O_N_STEPS].sum()
    best = wall["lockstep"]
    rate = args.n / best
    Ws = W[: args.sample]
    fast = simulate_batch(Ws, params, plane, EngineOptions(batch_engine="lockstep"))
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
        f"{plane:<11}{mu:>5g}{rate:>9.0f}{args.n / wall['scalar']:>9.0f}{wall['scalar'] / best:>6.2f}"
        f"{args.n / cpu['lockstep']:>8.0f}{args.n / cpu['scalar']:>8.0f}{in_block:>6.0%}"
        f"{ref_rate:>8.1f}{rate / ref_rate:>7.0f}"
        f"{dv.max(initial=0):>9.1e}{dd.max(initial=0):>9.1e}{dw.max(initial=0):>9.1e}"
        f"{dt.max(initial=0):>9.1e}{same_status.mean():>8.1%}{same_modes.mean():>7.1%}"
        f"{'yes' if same else 'NO':>5}"
        f"{cost:>6.2f}{os.getloadavg()[0]:>6.2f}",
        flush=True,
    )
    return best if best_inf is None else best_inf


if __name__ == "__main__":
    main()
