"""Issue 12's headline measurement: continuation reach of richer torque families at the paper's peak torque.

For each family given (``rbf:4`` is the paper's), plans the base point (1.23 m/s, 195 deg,
868.4 deg/s) under the peak-torque limit tau_max = the paper family's base throw's peak
(:func:`pitchbot.families.command_peaks`), walks the reach of v and d_b by continuation
(:func:`pitchbot.reach.continuation_reach`), re-simulates every end throw with the scipy
reference, and prints one row per family (minus / plus / full width, reference check).
``--mu 1 --no-slip`` repeats it with friction mu = 1 and only throws that do not slide.

Run:  .venv/bin/python scripts/beyond_paper.py [--families rbf:4,rbf:4:fc,rbf:8:fw,spline:8]
      [--mu 1 --no-slip]
      [--no-limit] [--plot reach.png]
(needs the default robot's cached atlas: built on first use, about 10 minutes on a loaded machine).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from pitchbot.families import command_peaks, family_from_options
from pitchbot.params import RobotParams
from pitchbot.plan import Target, plan, seeds_from_atlas
from pitchbot.plan.cache import cached_atlas
from pitchbot.reach import family_reach, reach_figure, reachable_figure
from pitchbot.studies import BASE_POINT


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--families", default="rbf:4,rbf:6,rbf:8",
                    help="NAME:N[:fc][:fw],... (fc free centres, fw free widths; e.g. rbf:4:fc, rbf:8:fw, "
                    "spline:8) (default: %(default)s)")  # fmt: skip
    ap.add_argument("--mu", type=float, default=None, help="friction coefficient (default: the robot's, inf)")
    ap.add_argument("--no-slip", action="store_true", help="accept only throws that do not slide")
    ap.add_argument("--no-limit", action="store_true", help="no peak-torque limit (weight box only)")
    ap.add_argument("--tau-scales", default="1", help="tau_max as these multiples of the paper base throw's "
                    "peak, comma-separated (several: the reach-against-tau_max plot) (default: %(default)s)")
    ap.add_argument("--variables", default="v,direction_deg", help="(default: %(default)s)")
    ap.add_argument("--workers", type=int, default=1, help="sides walked at once, in separate processes "
                    "(default: %(default)s)")  # fmt: skip
    ap.add_argument("--plot", default=None, help="write the reach figure here (png)")
    ap.add_argument("--slices", default=None, help="write the reachable-set slices here (png)")
    ap.add_argument("--save", default=None, metavar="JSON",
                    help="also write the rows (one per family and tau_max) to this JSON file")  # fmt: skip
    ap.add_argument("--replot", default=None, metavar="JSON,...",
                    help="only draw --plot from rows saved by earlier runs' --save (comma-separated files)")
    args = ap.parse_args()
    if args.replot:
        saved = [row for f in args.replot.split(",") for row in json.loads(Path(f).read_text())]
        for row in saved:  # rows with friction are another line of the figure
            mu = float(row.get("mu", math.inf))
            if math.isfinite(mu) and f"mu = {mu:g}" not in row["family"]:
                row["family"] += f", mu = {mu:g}" + (" no slip" if row.get("no_slip") else "")
        reach_figure(saved, args.plot or "reach.png")
        print(f"wrote {args.plot or 'reach.png'} from {len(saved)} rows")
        return 0
    robot = RobotParams() if args.mu is None else RobotParams().replace(mu=args.mu)
    atlas, _, _ = cached_atlas(robot, "horizontal", progress=True)
    seeds = seeds_from_atlas(atlas, allow_slip=not args.no_slip)
    paper = plan(Target(*BASE_POINT), seeds, "exact", robot, allow_slip=not args.no_slip)
    tau = None if args.no_limit else command_peaks(robot, paper.weights)[0]
    print(f"paper-family base throw: {paper.status}, peak {command_peaks(robot, paper.weights)[0]:.6f} N m; "
          f"tau_max = {tau}; mu = {robot.mu}; no-slip: {args.no_slip}", flush=True)  # fmt: skip
    rows = []
    scales = [float(x) for x in args.tau_scales.split(",")]
    for spec in args.families.split(","):
        name, n, *free = spec.split(":")
        fc, fw = "fc" in free, "fw" in free
        fam = family_from_options(name, int(n), fc, fw, base=robot)
        plain = name == "rbf" and int(n) == 4 and not (fc or fw)
        label = f"{name} {n}" + (" free centres" if fc else "") + (" free widths" if fw else "")
        label += " (paper)" if plain else ""
        if math.isfinite(robot.mu):
            label += f", mu = {robot.mu:g}" + (" no slip" if args.no_slip else "")
        for k in scales:
            fr = family_reach(fam, seeds, None if tau is None else k * tau,
                              variables=tuple(args.variables.split(",")), allow_slip=not args.no_slip,
                              label=label, workers=args.workers)  # fmt: skip
            rows.append(fr)
            print(json.dumps(fr.row()), flush=True)
            print("   reference errors (m/s, deg, deg/s):", json.dumps(fr.reference_errors), flush=True)
            print("   walk:", json.dumps({v: r.to_dict() for v, r in fr.reach.items()}), flush=True)
            if args.save:
                Path(args.save).write_text(json.dumps([dict(r.row(), no_slip=args.no_slip) for r in rows]))
    sets = []
    for fr in rows:
        rs = fr.reachable()
        sets.append(rs)
        print(f"reachable set {fr.label} (tau_max {fr.tau_max}):", json.dumps(rs.to_dict()), flush=True)
    if args.plot:
        reach_figure(rows, args.plot)
        print(f"wrote {args.plot}")
    if args.slices:
        reachable_figure(sets, args.slices)
        print(f"wrote {args.slices}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
