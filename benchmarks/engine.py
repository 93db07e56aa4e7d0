"""Throughput and accuracy of the batch engines against the scipy reference, in one run.

Prints, for each plane, mu and re-contact setting: throws per second on N random throws
from the paper's weight ranges (after an untimed warm-up run of all N: see below) of the lockstep
engine (``lock/s``, ``batch_engine="lockstep"``, what ``"auto"`` takes for batches of
512 or more) and of the scalar one (``scalar/s``, ``core.simulate_many``), their ratio
(``lk/sc``, from each engine's best run), the median of the ratios of the rounds
(``pair``: in each round the two engines run one after the other, so a burst of load
from another tenant that slows one round does not make the ratio; the two figures
differ by the noise of the run), the share of the lockstep engine's best run spent in
its second pass (``tail``: the scalar path finishing each throw from its hand-off,
:func:`pitchbot.engine.lockstep.run_lockstep`) and the ratio with the blocks alone
(``bl/sc``: the scalar engine's best run over the blocks' time in the lockstep engine's
best run, what the ratio would be if the second pass cost nothing), the throws per
CPU-second (``lk/cpu``, ``sc/cpu``: process CPU time over all threads, the per-core
figure, which the machine's load inflates much less than the wall clock), the fraction
of integrator steps taken inside blocks (``inblk``), and
``same``: whether the lockstep and scalar rows are bit-identical on all N throws (every
output column, mode sequence and entry time).  ``check``: ``off`` is a search's setting
(no post-release re-contact check; ``search --recontact`` and the second pass add it),
``on`` what ``simulate`` runs.  With the check on, the scipy reference (solve_ivp,
DOP853, rtol 1e-11, re-contacts continued as the engine does) runs on a sample:
``scipy/s`` (one process), the lockstep engine's ratio to it, the largest differences
between the two on that sample and the fractions of equal statuses and mode sequences.
Each plane runs its built-in default robot (``default_params(plane)``, what ``--plane``
gives); before stop 24 the vertical rows ran the horizontal robot (theta0 45 deg, gain
0.025), on which 78 % of vertical throws meet the link again after the release (0.5 % on
the vertical robot), so its "check on" rows timed mostly impacts and contact resumed on
the scalar path.  Each plane runs at mu = inf (the paper's rolling disk) and at ``--mu``
(default 1: the sliding modes).  The load average is printed next to the figures.  Timings depend on the
machine's load; run it on a quiet machine.

The warm-up runs each engine once on the whole batch, untimed: it compiles (or loads the
cache) and it makes each engine's buffers (its outputs, the lockstep engine's hand-off
buffer, 15 MB) reuse memory the process has touched before.  On this machine's VM a
page of memory the guest has never touched costs about 15 us on its first touch (400 MB
first touched: 1.5 s; touched again: 0.3-0.4 us a page), and a warm-up of 600 throws left
that to the first timed round: the lockstep engine's first round ran 0.64-0.77 s against
0.44-0.61 s after it (100,000 throws, stop 36), and that round was one of the three whose
median is the ``pair`` column (stop 36's first runs: ``pair`` 2.83 and 3.08 horizontal where
the best runs gave 4.09 and 4.13).

    python benchmarks/engine.py [--n 100000] [--sample 200] [--seed 0] [--mu 1] [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time

import numpy as np

from pitchbot import simulate_batch
from pitchbot.engine import core
from pitchbot.engine.lockstep import S_BLOCK_STEPS
from pitchbot.engine.reference import reference_batch
from pitchbot.params import ParameterError, default_params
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
    ap.add_argument("--repeat", type=int, default=3,
                    help="timed rounds, each engine once a round (default 3): best runs, rounds' ratio")
    ap.add_argument("--mu", type=float, default=1.0, help="friction of the sliding run (default 1)")
    args = ap.parse_args()
    for name in ("n", "sample", "repeat"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be at least 1, got {getattr(args, name)}")
    try:
        dataclasses.replace(default_params("horizontal"), mu=args.mu)
    except ParameterError as err:
        ap.error(f"--mu: {err}")
    rng = np.random.default_rng(args.seed)
    print(f"{'plane':<11}{'mu':>5}{'check':>6}{'lock/s':>9}{'scalar/s':>9}{'lk/sc':>6}{'pair':>6}{'tail':>5}{'bl/sc':>6}{'lk/cpu':>8}{'sc/cpu':>8}"
          f"{'inblk':>6}{'same':>5}{'scipy/s':>8}{'ratio':>7}{'max|dv|':>9}{'max|dd|':>9}{'max|dw|':>9}"
          f"{'max|dt|':>9}{'status=':>8}{'modes=':>7}{'load':>6}")  # fmt: skip
    for plane in ("horizontal", "vertical"):
        W = paper_random(args.n, rng)
        for mu in (math.inf, args.mu):
            for check in (False, True):
                run_one(plane, mu, check, W, args)
    print(
        "units: v m/s, d deg, w deg/s, t s; lock/s, scalar/s on all cores (wall clock), lk/cpu, "
        "sc/cpu per CPU-second, scipy/s on one process; ratio = lock/s / scipy/s; "
        f"load = 1-minute load average; {os.cpu_count()} cores"
    )


def run_one(plane: str, mu: float, check: bool, W: np.ndarray, args: argparse.Namespace) -> None:
    """Time the two batch engines at one mu and check setting, compare a sample with the reference."""
    params = dataclasses.replace(default_params(plane), mu=mu)
    engines = ("lockstep", "scalar")
    sims = {e: BatchSimulator(params, plane, EngineOptions(batch_engine=e, recontact=check)) for e in engines}
    rows = {}
    wall = {}
    cpu = {}
    rounds: dict[str, list[float]] = {e: [] for e in engines}
    passes: list[np.ndarray] = []  # the lockstep rounds' (blocks, second pass) wall times, s
    for engine, sim in sims.items():
        sim.run(W)  # warm-up: compile or load the cache, and touch the engine's buffers (docstring)
        wall[engine] = cpu[engine] = np.inf
    # the engines' timed runs alternate, so that a burst of load on this shared machine hits both alike
    for _ in range(args.repeat):
        for engine, sim in sims.items():
            t0 = time.perf_counter()
            c0 = time.process_time()
            rows[engine] = sim.run(W)
            rounds[engine].append(time.perf_counter() - t0)
            if engine == "lockstep":
                passes.append(np.array(sim.last_pass_times))
            wall[engine] = min(wall[engine], rounds[engine][-1])
            cpu[engine] = min(cpu[engine], time.process_time() - c0)
    stats = sims["lockstep"].last_stats
    blk = stats[:, S_BLOCK_STEPS].sum() / rows["lockstep"][1][:, core.O_N_STEPS].sum()
    pairs = zip(rows["lockstep"][1:], rows["scalar"][1:], strict=True)
    same = all(np.array_equal(a, b, equal_nan=True) for a, b in pairs)
    rate = args.n / wall["lockstep"]
    pair = float(np.median(np.array(rounds["scalar"]) / np.array(rounds["lockstep"])))
    split = passes[int(np.argmin(rounds["lockstep"]))]  # the best lockstep round's two passes
    tail = split[1] / split.sum()
    blocks_ratio = wall["scalar"] / split[0]
    ref_cols = f"{'-':>8}{'-':>7}{'-':>9}{'-':>9}{'-':>9}{'-':>9}{'-':>8}{'-':>7}"
    if check:
        Ws = W[: args.sample]
        fast = simulate_batch(Ws, params, plane, EngineOptions(batch_engine="lockstep"))
        t0 = time.perf_counter()
        ref = reference_batch(Ws, params, plane, processes=1)  # re-contact checked and continued
        ref_rate = len(Ws) / (time.perf_counter() - t0)
        same_status = fast.status.astype(int) == ref["status"]
        same_modes = np.all(fast.modes.astype(int) == ref["modes"], axis=1)
        both = fast.released & (ref["status"] <= 2)
        dv = np.abs(fast.v[both] - ref["v"][both])
        dd = np.abs(angle_diff(fast.direction_deg[both], ref["direction_deg"][both]))
        dw = np.abs(fast.omega_deg_s[both] - ref["omega_deg_s"][both])
        dt = np.abs(fast.t_release - ref["t_release"])
        ref_cols = (
            f"{ref_rate:>8.1f}{rate / ref_rate:>7.0f}"
            f"{dv.max(initial=0):>9.1e}{dd.max(initial=0):>9.1e}{dw.max(initial=0):>9.1e}"
            f"{dt.max(initial=0):>9.1e}{same_status.mean():>8.1%}{same_modes.mean():>7.1%}"
        )
    print(
        f"{plane:<11}{mu:>5g}{'on' if check else 'off':>6}{rate:>9.0f}{args.n / wall['scalar']:>9.0f}"
        f"{wall['scalar'] / wall['lockstep']:>6.2f}{pair:>6.2f}{tail:>5.0%}{blocks_ratio:>6.2f}"
        f"{args.n / cpu['lockstep']:>8.0f}{args.n / cpu['scalar']:>8.0f}"
        f"{blk:>6.0%}{'yes' if same else 'NO':>5}{ref_cols}{os.getloadavg()[0]:>6.2f}",
        flush=True,
    )


if __name__ == "__main__":
    main()
