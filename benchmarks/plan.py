"""Benchmark the planners on random reachable targets.

Targets are release states of random atlas throws *perturbed*: a random
released atlas throw (no re-contact) has its weights moved by N(0, sigma^2)
per weight (default sigma = 0.03, clipped into the paper's bounds) and the
perturbed weights are simulated; the release state of a valid result is the
target, so every target is reachable and lies off the atlas grid.  Both
planners then plan every target from the atlas, and each answer is verified by
simulating its weights again from scratch (inside the planners).

Prints, per method: success rate within tolerance (|dv| <= 1e-4 m/s,
|dd_b| <= 0.01 deg, |domega| <= 0.1 deg/s), median and worst wall time per
plan, median J and median throws simulated per plan.

Run:  /work/venv/bin/python benchmarks/plan.py [--n 200] [--seed 0] [--atlas FILE] [--iterations 3000]
(without --atlas the cached paper-grid atlas is used, built on first use).
Timing depends on the machine's load: numbers on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from pitchbot import RobotParams, simulate_batch
from pitchbot.plan import AnnealSchedule, Bounds, Seeds, Target, plan, seeds_from_atlas


def make_targets(seeds: Seeds, n: int, rng: np.random.Generator, sigma: float, params: RobotParams):
    bounds = Bounds.paper(params.n_weights)
    out: list[Target] = []
    while len(out) < n:
        idx = rng.integers(0, len(seeds), size=2 * n)
        W = bounds.clip(seeds.weights[idx] + rng.normal(0.0, sigma, size=(idx.size, params.n_weights)))
        b = simulate_batch(W, params)
        ok = b.released & ~b.recontact & (b.v > 0.05)
        for i in np.flatnonzero(ok):
            if len(out) < n:
                out.append(Target(float(b.v[i]), float(b.direction_deg[i]), float(b.omega_deg_s[i])))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="number of targets (default 200)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sigma", type=float, default=0.03, help="weight perturbation (default 0.03)")
    ap.add_argument("--atlas", default=None)
    ap.add_argument("--iterations", type=int, default=3000, help="annealing iterations (default 3000)")
    ap.add_argument("--methods", default="exact,anneal")
    args = ap.parse_args()

    params = RobotParams()
    if args.atlas:
        from pitchbot.search.atlas import load_atlas

        atlas = load_atlas(args.atlas, params=params, plane="horizontal")
    else:
        from pitchbot.plan.cache import cached_atlas

        atlas, path, _ = cached_atlas(params, "horizontal", progress=False)
        print(f"atlas: {path}")
    seeds = seeds_from_atlas(atlas)
    rng = np.random.default_rng(args.seed)
    targets = make_targets(seeds, args.n, rng, args.sigma, params)
    print(f"{len(targets)} reachable targets (atlas throws with weights perturbed by N(0, {args.sigma}^2))")
    # warm up (numba dispatch)
    plan(targets[0], seeds, "exact", params)

    rows = []
    for method in args.methods.split(","):
        times, Js, ok, throws = [], [], 0, []
        for k, tg in enumerate(targets):
            t0 = time.perf_counter()
            r = plan(tg, seeds, method, params, seed=k, schedule=AnnealSchedule(iterations=args.iterations))
            times.append(time.perf_counter() - t0)
            Js.append(r.J)
            throws.append(r.n_throws)
            ok += r.ok
        rows.append((method, ok / len(targets), statistics.median(times), max(times),
                     statistics.median(Js), statistics.median(throws)))  # fmt: skip
    print()
    print(f"{'method':<8}{'success':>9}{'median s':>10}{'worst s':>9}{'median J':>11}{'throws/plan':>13}")
    for m, s, med, worst, mj, nt in rows:
        print(f"{m:<8}{100 * s:>8.1f}%{med:>10.3f}{worst:>9.3f}{mj:>11.3g}{nt:>13.0f}")


if __name__ == "__main__":
    main()
