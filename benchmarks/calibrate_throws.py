"""Time of a ``pitchbot calibrate --throws`` fit, and the same fit's cost on the scipy reference.

A hidden robot (L = 0.170 m, torque_gain = 0.030 N m, I1 = 1.3 x the uniform bar, joint_damping
= 2e-3 N m s/rad) throws ``--n`` clean throws, noise of the size ``pitchbot measure`` reports is
added (5e-4 m/s, 0.05 deg, 1 deg/s), and ``calibrate_throws`` fits L, torque_gain, I1 and
joint_damping back from the default robot (``--starts`` starts).  Printed: the wall time, the
number of batch evaluations, the time per evaluation, the fit's errors; then the time of one
evaluation (the same throws) on the scipy reference engine, measured in the same run, and the
ratio (the reference would need evaluations x that time for the same fit).  The load average is
printed next to the figures (the machine may be shared).

Run::

    python benchmarks/calibrate_throws.py [--n 10] [--starts 2] [--repeat 1]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import pitchbot
from pitchbot import RobotParams
from pitchbot.calibrate.throws import Throws, calibrate_throws
from pitchbot.engine.reference import simulate_reference

HIDDEN = RobotParams(
    L=0.170, torque_gain=0.030, I1=1.3 * 0.096 * (0.170**2 + 0.015**2) / 12, joint_damping=2e-3
)
SE = (5e-4, 0.05, 1.0)


def load() -> str:
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=10, help="throws (default: 10)")
    ap.add_argument("--starts", type=int, default=2, help="least-squares starts (default: 2)")
    ap.add_argument("--repeat", type=int, default=1, help="timed repeats of the fit (default: 1)")
    args = ap.parse_args()
    rng = np.random.default_rng(4)
    W = []
    while len(W) < args.n:
        w = np.array([rng.uniform(0.3, 1.0), *rng.uniform(-0.6, 0.8, 3)])
        r = pitchbot.simulate(w, HIDDEN)
        if r.release is not None and not r.recontact:
            W.append(w)
    W = np.array(W)
    b = pitchbot.simulate_batch(W, HIDDEN)
    noise = np.random.default_rng(9)
    throws = Throws.from_arrays(
        W,
        b.v + noise.normal(0, SE[0], args.n),
        b.direction_deg + noise.normal(0, SE[1], args.n),
        b.omega_deg_s + noise.normal(0, SE[2], args.n),
        *SE,
    )
    fit = ("L", "torque_gain", "I1", "joint_damping")
    calibrate_throws(throws, ("L",), starts=1, max_evaluations=3)  # warm-up (compiled engine loaded)
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        res = calibrate_throws(throws, fit, base=RobotParams(), starts=args.starts, seed=1)
        times.append(time.perf_counter() - t0)
    best = min(times)
    per_eval = best / res.n_evaluations
    print(f"calibrate --throws: {args.n} throws, fit {' '.join(fit)}, {args.starts} starts ({load()})")
    print(f"  wall time {best:.2f} s (best of {args.repeat}), {res.n_evaluations} batch evaluations, "
          f"{1e3 * per_eval:.2f} ms each")  # fmt: skip
    true = {"L": HIDDEN.L, "torque_gain": HIDDEN.torque_gain, "I1": HIDDEN.I1_value, "joint_damping": 2e-3}
    for k, v in res.fitted.items():
        print(f"  {k:<14} fitted {v:.6g} +- {res.standard_errors[k]:.2g}, true {true[k]:.6g}")
    print(f"  identifiable: {res.identifiable} ({res.message})")
    t0 = time.perf_counter()
    for w in W:
        simulate_reference(w, res.params)
    t_ref = time.perf_counter() - t0
    print(f"scipy reference: one evaluation ({args.n} throws) {t_ref:.2f} s ({load()})")
    print(f"  the same fit on the reference: about {t_ref * res.n_evaluations:.0f} s; "
          f"fast engine {t_ref / per_eval:.0f}x faster per evaluation")  # fmt: skip


if __name__ == "__main__":
    main()
