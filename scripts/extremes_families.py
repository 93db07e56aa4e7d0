"""Issue 12 by extreme search: the widest verified change of v and d_b per torque family.

For each family (``rbf:4`` the paper's; ``rbf:4:cw`` free centres and widths; ``rbf:8:w`` free
widths; ``spline:8``), maximises and minimises v and d_b with the other two held at the base point
under tau_max = the paper-family base throw's peak (:mod:`pitchbot.extremes`), at mu = inf and
(``--mu 1 --no-slip``) with no sliding at mu = 1; every end throw is re-simulated by the scipy
reference.  Prints one row per family and writes everything as JSON (``--out``, not committed).

Run:  .venv/bin/python scripts/extremes_families.py [--families rbf:4,rbf:8,spline:8]
      [--mu 1 --no-slip] [--starts 8] [--tau-scales 1,1.5,2] [--out extremes.json] [--plot f.png]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from pitchbot.extremes import ExtremeOptions, extreme_search, extremes_figure
from pitchbot.families import RBFFamily, SplineFamily, command_peaks
from pitchbot.params import RobotParams
from pitchbot.plan import Target, plan, seeds_from_atlas
from pitchbot.plan.cache import cached_atlas
from pitchbot.studies import BASE_POINT


def family(spec: str, robot: RobotParams):
    parts = spec.split(":")
    name, n = parts[0], int(parts[1])
    flags = parts[2] if len(parts) > 2 else ""
    if name == "spline":
        return SplineFamily(n, robot)
    return RBFFamily(n, robot, free_centers="c" in flags, free_widths="w" in flags)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--families", default="rbf:4,rbf:4:cw,rbf:6:w,rbf:8:w,rbf:12:w,spline:6,spline:8,"
                    "spline:12")  # fmt: skip
    ap.add_argument("--mu", type=float, default=None)
    ap.add_argument("--no-slip", action="store_true")
    ap.add_argument("--starts", type=int, default=8)
    ap.add_argument("--max-iter", type=int, default=150)
    ap.add_argument("--tau-scales", default="1", help="multiples of the base throw's peak")
    ap.add_argument("--variables", default="v,direction_deg")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None)
    ap.add_argument("--plot", default=None)
    args = ap.parse_args()
    rolling = RobotParams()
    robot = rolling if args.mu is None else rolling.replace(mu=args.mu)
    atlas, _, _ = cached_atlas(rolling, "horizontal", progress=True)
    seeds = seeds_from_atlas(atlas)
    base = plan(Target(*BASE_POINT), seeds, "exact", rolling)
    tau0 = command_peaks(rolling, base.weights)[0]
    print(f"paper-family base throw: {base.status}, peak {tau0:.7f} N m; mu {robot.mu}; "
          f"no-slip {args.no_slip}", flush=True)  # fmt: skip
    opts = ExtremeOptions(n_starts=args.starts, max_iter=args.max_iter)
    variables = tuple(args.variables.split(","))
    results, rows = [], []
    for scale in (float(x) for x in args.tau_scales.split(",")):
        tau = tau0 * scale
        for spec in args.families.split(","):
            fam = family(spec, robot)
            t0 = time.perf_counter()
            r = extreme_search(fam, tau, seeds, "horizontal", variables, no_slip=args.no_slip, options=opts,
                               seed=args.seed)  # fmt: skip
            results.append(r)
            row = {"spec": spec, **r.row(), "wall_s": time.perf_counter() - t0, "n_throws": r.n_throws}
            rows.append({"row": row, "result": r.to_dict()})
            cells = " ".join(f"{v}: {r.side(v, -1):.4g}/{r.side(v, 1):.4g}/{r.full(v):.4g}"
                             for v in variables)  # fmt: skip
            print(f"tau {tau:.6g} {r.label:<26} {cells} ref {'ok' if r.reference_ok else 'FAIL'} "
                  f"{row['wall_s']:.0f} s {r.n_throws} throws", flush=True)  # fmt: skip
            for e in r.extremes.values():
                if e.energy:
                    en = e.energy
                    print(f"    {e.name}: peak {e.peak_torque_Nm:.6f} work {en['work_J']:.5g} bound "
                          f"{en['bound_J']:.5g} ({en['work_fraction']:.3f}) swept {en['swept_rad']:.4f} rad "
                          f"c {en['effective_mass_kg']:.4g} kg v {en['v']:.4f} v_bound {en['v_bound']:.4f}",
                          flush=True)  # fmt: skip
            if args.out:
                with open(args.out, "w") as fh:
                    mu = robot.mu if math.isfinite(robot.mu) else None
                    json.dump({"tau0_Nm": tau0, "mu": mu, "no_slip": args.no_slip, "runs": rows}, fh,
                              indent=1, default=float)  # fmt: skip
    if args.plot:
        extremes_figure(results, path=args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
