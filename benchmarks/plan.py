"""Benchmark the planners on random reachable targets, per torque family.

Targets are release states of random atlas throws *perturbed*: a random
released atlas throw (no re-contact) has its weights moved by N(0, sigma^2)
per weight (default sigma = 0.03, clipped into the paper's bounds) and the
perturbed weights are simulated; the release state of a valid result is the
target, so every target is reachable by the paper's family and lies off the
atlas grid.  Each planner then plans every target in each torque family
(``--families``), and each answer is verified by simulating its weights again
from scratch (inside the planners).

Families (``--families``, comma-separated): ``rbf`` (the paper's four fixed
Gaussians, seeded by the atlas), ``rbfN`` (N fixed Gaussians), ``rbfN-free-centers``,
``rbfN-free-widths``, ``rbfN-free`` (both), ``splineN`` (clamped cubic B-spline of N
coefficients, within +-2), ``splineN-bB`` (the same within +-B, ``--spline-bound B``).
Families other than ``rbf`` are seeded as ``pitchbot plan --family`` does: the 200 atlas
throws nearest the target projected into the family (simulated for
each target, counted in the plan's time) plus 2,000 random vectors of the family's box
(simulated once per family, time printed separately).  ``--tau-max`` plans under a peak
torque limit (N m).

Prints, per family and method: success rate within tolerance (|dv| <= 1e-4 m/s,
|dd_b| <= 0.01 deg, |domega| <= 0.1 deg/s), median and worst wall time per plan
(seeds included), median J, median throws simulated per plan, and, for scale, the
scipy reference's time for one throw of that family measured in the same run (the
ratio says how many reference throws one plan's time would buy).

Run:  .venv/bin/python benchmarks/plan.py [--n 50] [--seed 0] [--atlas FILE] [--iterations 3000]
      [--families rbf,spline8,rbf4-free-centers] [--methods exact,anneal] [--tau-max NM]
(without --atlas the cached paper-grid atlas is used, built on first use).
Timing depends on the machine's load: numbers on a shared machine are noisy; `uptime` is printed.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import time

import numpy as np

from pitchbot import RobotParams, simulate_batch
from pitchbot.families import Limits, RBFFamily, SplineFamily, TorqueFamily
from pitchbot.plan import AnnealSchedule, Bounds, Seeds, Target, family_seeds, plan, seeds_from_atlas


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


def parse_family(spec: str, base: RobotParams) -> TorqueFamily | None:
    """``rbf`` -> None (the robot's own command, atlas seeds); see the module docstring."""
    if spec == "rbf":
        return None
    m = re.fullmatch(r"(rbf|spline)(\d+)(-free-centers|-free-widths|-free|-b[0-9.]+)?", spec)
    if m is None or (m.group(1) == "rbf" and (m.group(3) or "").startswith("-b")):
        raise SystemExit(
            f"family {spec!r}: allowed rbf, rbfN, rbfN-free-centers, rbfN-free-widths, rbfN-free, splineN, "
            "splineN-bB"
        )
    kind, n, free = m.group(1), int(m.group(2)), m.group(3) or ""
    if kind == "spline":
        return SplineFamily(n, base, float(free[2:]) if free.startswith("-b") else None)
    return RBFFamily(
        n,
        base,
        free_centers=free in ("-free-centers", "-free"),
        free_widths=free in ("-free-widths", "-free"),
    )


def reference_time(fam: TorqueFamily | None, params: RobotParams, rng: np.random.Generator) -> float:
    """Median wall time of the scipy reference for one throw of the family (3 throws), s."""
    from pitchbot.engine.reference import simulate_reference

    times = []
    for _ in range(3):
        if fam is None:
            robot, w = params, np.array([0.451, 0.364, 0.628, 0.170]) + rng.normal(0, 0.02, 4)
        else:
            robot, w = fam.split(fam.sample(rng, 1)[0])
        t0 = time.perf_counter()
        simulate_reference(w, robot)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50, help="number of targets (default 50)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sigma", type=float, default=0.03, help="weight perturbation (default 0.03)")
    ap.add_argument("--atlas", default=None)
    ap.add_argument("--iterations", type=int, default=3000, help="annealing iterations (default 3000)")
    ap.add_argument("--methods", default="exact,anneal")
    ap.add_argument(
        "--families", default="rbf,rbf4-free-centers,rbf6,spline8,spline8-b4,spline16",
        help="see the module docstring",
    )
    ap.add_argument("--tau-max", type=float, default=None, help="peak torque limit, N m (default none)")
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
    limits = Limits(tau_max=args.tau_max) if args.tau_max else None
    plan(targets[0], seeds, "exact", params)  # warm up (numba dispatch)
    print(f"load before: {os.getloadavg()[0]:.1f}")

    rows = []
    for spec in args.families.split(","):
        fam = parse_family(spec, params)
        t_ref = reference_time(fam, params, rng)
        pool = None
        t_pool = 0.0
        if fam is not None:
            t0 = time.perf_counter()
            pool = family_seeds(fam, target=None, n_random=2000, n_project=0, seed=args.seed, limits=limits)
            t_pool = time.perf_counter() - t0
        for method in args.methods.split(","):
            times, Js, ok, throws = [], [], 0, []
            for k, tg in enumerate(targets):
                t0 = time.perf_counter()
                if fam is None:
                    s = seeds
                else:
                    near = family_seeds(
                        fam, target=tg, base_seeds=seeds, n_random=0, n_project=200, limits=limits
                    )
                    s = near + pool
                try:
                    sched = AnnealSchedule(iterations=args.iterations)
                    r = plan(tg, s, method, params, seed=k, schedule=sched, family=fam, limits=limits)
                except ValueError:  # no valid seed (e.g. under a tight limit): a failure
                    times.append(time.perf_counter() - t0)
                    continue
                times.append(time.perf_counter() - t0)
                Js.append(r.J)
                throws.append(r.n_throws)
                ok += r.ok
            rows.append((spec, method, ok / len(targets), statistics.median(times), max(times),
                         statistics.median(Js) if Js else float("nan"),
                         statistics.median(throws) if throws else 0, t_ref, t_pool))  # fmt: skip
            rate = 100 * ok / len(targets)
            print(f"  {spec} {method}: {rate:.1f}% in {statistics.median(times):.3f} s median", flush=True)
    print(f"load after: {os.getloadavg()[0]:.1f}  (uptime: {open('/proc/loadavg').read().split()[:3]})")
    print()
    head = (f"{'family':<20}{'method':<8}{'success':>9}{'median s':>10}{'worst s':>9}{'median J':>11}"
            f"{'throws/plan':>13}{'ref s/throw':>12}{'plan/ref':>9}{'pool s':>8}")  # fmt: skip
    print(head)
    for spec, m, s, med, worst, mj, nt, tr, tp in rows:
        print(f"{spec:<20}{m:<8}{100 * s:>8.1f}%{med:>10.3f}{worst:>9.3f}{mj:>11.3g}{nt:>13.0f}"
              f"{tr:>12.3f}{med / tr:>9.1f}{tp:>8.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
