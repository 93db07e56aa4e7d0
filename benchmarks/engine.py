"""Throughput and accuracy of the batch engines against the scipy reference, in one run.

Prints, for each plane: throws per second on N random throws from the paper's
weight ranges (after a warm-up that also compiles) of the three ways a batch
can run: the lockstep engine with steps shared by a block (``shr/s``,
``batch_engine="shared"``), the lockstep engine keeping each throw's own steps
(``lock/s``, ``"lockstep"``, bit for bit the scalar engine) and the scalar one
(``scalar/s``, ``core.simulate_many``); the ratios to the scalar engine
(``sh/sc``, ``lk/sc``), the throws per CPU-second (``sh/cpu``, ``sc/cpu``:
process CPU time over all threads, the per-core figure, which the machine's
load inflates much less than the wall clock), the fraction of integrator steps
taken inside blocks (``inblk`` shared, ``lkblk`` own steps), the largest
differences of the shared engine from the scalar one on all N throws
(``sh|dv|``, ``sh|dt|``) and the fraction of equal statuses and mode sequences
(``sh=``), throws per second of the scipy reference (solve_ivp, DOP853, rtol
1e-11) on a sample, the shared engine's ratio to it, the largest differences
between the two on that sample, and ``same``: whether the lockstep (own steps)
and scalar rows are bit-identical on all N throws.  Each plane is run at mu =
inf (the paper's rolling disk) and at ``--mu`` (default 1: the sliding modes).
The load average is printed next to the figures.  Timings depend on the
machine's load; run it on a quiet machine.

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
    print(f"{'plane':<11}{'mu':>5}{'shr/s':>9}{'lock/s':>9}{'scalar/s':>9}{'sh/sc':>6}{'lk/sc':>6}{'sh/cpu':>8}"
          f"{'sc/cpu':>8}{'inblk':>6}{'lkblk':>6}{'sh|dv|':>8}{'sh|dt|':>8}{'sh=':>7}"
          f"{'scipy/s':>8}{'ratio':>7}{'max|dv|':>9}{'max|dd|':>9}{'max|dw|':>9}{'max|dt|':>9}{'status=':>8}"
          f"{'modes=':>7}{'same':>5}{'load':>6}")  # fmt: skip
    for plane in ("horizontal", "vertical"):
        W = paper_random(args.n, rng)
        for mu in (math.inf, args.mu):
            run_one(plane, mu, W, args)
    print(
        "units: v m/s, d deg, w deg/s, t s; shr/s, lock/s, scalar/s on all cores (wall clock), sh/cpu, "
        "sc/cpu per CPU-second, scipy/s on one process; ratio = shr/s / scipy/s; "
        f"load = 1-minute load average; {os.cpu_count()} cores"
    )


def run_one(plane: str, mu: float, W: np.ndarray, args: argparse.Namespace) -> None:
    """Time the three batch engines at one mu, compare a sample with the reference, print a row."""
    params = RobotParams(mu=mu)
    engines = ("shared", "lockstep", "scalar")
    sims = {e: BatchSimulator(params, plane, EngineOptions(batch_engine=e)) for e in engines}
    rows = {}
    wall = {}
    cpu = {}
    blk = {}
    for engine, sim in sims.items():
        sim.run(W[:100])  # warm-up (compile or load the cache)
        wall[engine] = cpu[engine] = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            c0 = time.process_time()
            rows[engine] = sim.run(W)
            wall[engine] = min(wall[engine], time.perf_counter() - t0)
            cpu[engine] = min(cpu[engine], time.process_time() - c0)
        if sim.last_stats is not None:
            blk[engine] = sim.last_stats[:, S_BLOCK_STEPS].sum() / rows[engine][1][:, core.O_N_STEPS].sum()
    lock, scalar, shared = rows["lockstep"][1:], rows["scalar"][1:], rows["shared"][1:]
    same = all(np.array_equal(a, b, equal_nan=True) for a, b in zip(lock, scalar, strict=True))
    o_sh, o_sc = shared[0], scalar[0]
    rel = (o_sh[:, core.O_STATUS] <= 2) & (o_sc[:, core.O_STATUS] <= 2)
    sh_dv = np.hypot(o_sh[rel, core.O_VX] - o_sc[rel, core.O_VX], o_sh[rel, core.O_VY] - o_sc[rel, core.O_VY])
    sh_dt = np.abs(o_sh[:, core.O_T_RELEASE] - o_sc[:, core.O_T_RELEASE])
    sh_eq = np.mean((o_sh[:, core.O_STATUS] == o_sc[:, core.O_STATUS]) & np.all(shared[1] == scalar[1], 1))
    rate = args.n / wall["shared"]
    Ws = W[: args.sample]
    fast = simulate_batch(Ws, params, plane, EngineOptions(batch_engine="shared"))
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
    print(
        f"{plane:<11}{mu:>5g}{rate:>9.0f}{args.n / wall['lockstep']:>9.0f}{args.n / wall['scalar']:>9.0f}"
        f"{wall['scalar'] / wall['shared']:>6.2f}{wall['scalar'] / wall['lockstep']:>6.2f}"
        f"{args.n / cpu['shared']:>8.0f}{args.n / cpu['scalar']:>8.0f}"
        f"{blk['shared']:>6.0%}{blk['lockstep']:>6.0%}"
        f"{sh_dv.max(initial=0):>8.0e}{np.nanmax(sh_dt, initial=0):>8.0e}{sh_eq:>7.2%}"
        f"{ref_rate:>8.1f}{rate / ref_rate:>7.0f}"
        f"{dv.max(initial=0):>9.1e}{dd.max(initial=0):>9.1e}{dw.max(initial=0):>9.1e}"
        f"{dt.max(initial=0):>9.1e}{same_status.mean():>8.1%}{same_modes.mean():>7.1%}"
        f"{'yes' if same else 'NO':>5}{os.getloadavg()[0]:>6.2f}",
        flush=True,
    )


if __name__ == "__main__":
    main()
