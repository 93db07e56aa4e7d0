"""Benchmark the reach walk's smallest-peak corrector: exchange method against the whole grid.

For ``--n`` targets along the v-minus side of the base point (1.23 m/s, 195 deg, 868.4 deg/s),
each a change of ``--dv`` m/s further, the corrector :func:`pitchbot.reach.lowest_peak` is run
from the same start (the base plan's parameters) in a torque family (``--family``, e.g. rbf4,
rbf8, spline8, rbf4-free-centers) twice: with the exchange method (the constraints on a coarse
grid plus the fine grid around the peaks; the default) and with every one of the 801 grid times
as a constraint (the first version).  Prints per target the peak found by each (N m, by
:func:`pitchbot.families.command_peaks` on the parameters found) and their times; then the
medians, their ratio, and, for scale, the scipy reference's time for one throw of that family
measured in the same run.  With ``--walk`` it also times one whole continuation side (v minus)
under tau_max = the base plan's peak, wall and CPU seconds.

Run:  .venv/bin/python benchmarks/reach.py [--family rbf4] [--n 5] [--dv 0.01] [--walk]
(needs the default robot's cached atlas: built on first use).
Timing depends on the machine's load: numbers on a shared machine are noisy; `uptime` is printed.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import time

import numpy as np


def _family(spec: str):
    from pitchbot.families import family_from_options

    m = re.fullmatch(r"(rbf|spline)(\d+)(-free-centers|-free-widths|-free)?", spec)
    if not m:
        raise SystemExit(f"--family {spec!r} is not allowed; allowed: rbfN, splineN, rbfN-free-centers, ...")
    free = m.group(3) or ""
    fc = free in ("-free-centers", "-free")
    fw = free in ("-free-widths", "-free")
    return family_from_options(m.group(1), int(m.group(2)), fc, fw)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--family", default="rbf4", help="rbfN, splineN, rbfN-free-centers ... (default: rbf4)")
    ap.add_argument("--n", type=int, default=5, help="targets (default: %(default)s)")
    ap.add_argument("--dv", type=float, default=0.01, help="v change between targets, m/s (default: 0.01)")
    ap.add_argument("--walk", action="store_true", help="also time one continuation side (v minus)")
    args = ap.parse_args()

    from pitchbot.engine.reference import simulate_reference
    from pitchbot.families import Limits, command_peaks
    from pitchbot.params import RobotParams
    from pitchbot.plan import Bounds, Target, family_seeds, plan, seeds_from_atlas
    from pitchbot.plan.cache import cached_atlas
    from pitchbot.reach import continuation_reach, lowest_peak
    from pitchbot.studies import BASE_POINT

    print("load average:", os.getloadavg())
    robot = RobotParams()
    atlas, _, _ = cached_atlas(robot, "horizontal", progress=True)
    seeds = seeds_from_atlas(atlas)
    fam = _family(args.family)
    own = fam.fixed_basis and fam.robot0 == robot
    fseeds = seeds if own else family_seeds(fam, target=Target(*BASE_POINT), base_seeds=seeds, n_random=2000,
                                            n_project=5000)  # fmt: skip
    bounds = Bounds(tuple(fam.lower), tuple(fam.upper))
    famarg = None if own else fam
    base = plan(Target(*BASE_POINT), fseeds, "exact", fam.robot0, bounds=bounds, family=famarg)
    x0 = np.array(base.weights if own else base.x)
    pk = command_peaks(base.params, base.weights)[0]
    print(f"family {args.family}: base plan {base.status}, peak {pk:.6f} N m")

    def peak(x: np.ndarray) -> float:
        return fam.peaks(x)[0]

    rows = []
    for i in range(1, args.n + 1):
        t = list(BASE_POINT)
        t[0] -= i * args.dv
        target = Target(*t)
        out = []
        for exchange in (True, False):
            c0 = time.perf_counter()
            x = lowest_peak(x0, target, fam.robot0, bounds=bounds, family=famarg, exchange=exchange)
            out += [peak(x), time.perf_counter() - c0]
        rows.append(out)
        print(f"v - {i * args.dv:.3f}: exchange peak {out[0]:.6f} N m in {out[1]:.2f} s; "
              f"whole grid peak {out[2]:.6f} N m in {out[3]:.2f} s", flush=True)  # fmt: skip
    ex = statistics.median(r[1] for r in rows)
    whole = statistics.median(r[3] for r in rows)
    c0 = time.perf_counter()
    simulate_reference(base.weights, base.params, "horizontal")
    ref = time.perf_counter() - c0
    print(f"median: exchange {ex:.2f} s, whole grid {whole:.2f} s, ratio {whole / ex:.2f}x; largest peak "
          f"difference {max(abs(r[0] - r[2]) for r in rows):.2e} N m")  # fmt: skip
    print(f"scipy reference, one throw: {ref:.2f} s (exchange corrector = {ex / ref:.2f} reference throws)")
    if args.walk:
        tau = command_peaks(base.params, base.weights)[0]
        w0, c0 = time.perf_counter(), time.process_time()
        lim = Limits(tau_max=tau)
        r = continuation_reach(fseeds, fam.robot0, variables=("v",), bounds=bounds, limits=lim,
                               base_result=base, family=famarg)["v"]  # fmt: skip
        print(f"walk v (both sides) at tau_max {tau:.6f} N m: minus {r.minus.reach:.5f}, plus "
              f"{r.plus.reach:.5f} m/s, {r.minus.n_plans + r.plus.n_plans} planner calls, "
              f"{time.perf_counter() - w0:.1f} s wall, {time.process_time() - c0:.1f} s CPU")  # fmt: skip
    print("load average:", os.getloadavg())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
