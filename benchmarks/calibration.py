"""Calibration study: how the robot's free parameters change the independent-control ranges.

The paper's Table 1 lost the link length L, and gives neither the inertias I1,
I2 nor the torque scale (pitchbot's ``torque_gain``, N m per unit weight).  For
each candidate robot (L, torque_gain, I1; d and r_g1 kept at the paper's values,
I2 the uniform disk) this script

1. builds (or loads) the robot's own paper-grid atlas (0 <= w1 <= 1,
   -1 <= w2..w4 <= 1 step 0.1, 101,871 throws) with
   :func:`pitchbot.plan.cache.cached_atlas`,
2. plans the paper's base point (1.23 m/s, 195.0 deg, 868.4 deg/s) with the
   exact planner from that atlas and re-simulates the answer from scratch
   (:func:`pitchbot.studies.recheck`): "reachable" means within tolerance
   (1e-4 m/s, 0.01 deg, 0.1 deg/s) and verified,
3. if it is reachable, measures the widest symmetric change of each variable
   around the base point with :func:`pitchbot.studies.independent_ranges`
   (its defaults: bisection to 0.001 m/s, 0.02 deg, 0.2 deg/s; the other two
   variables held within tolerance),

and prints one row per robot: L, torque_gain, I1, base point reachable (its
errors, release mode and the peak |torque| of its command, N m), the three full
widths, the wall time.  The robot closest to the paper's
widths (0.26 m/s, 9.8 deg; the spin width was lost) is the one with the smallest
``miss`` = sqrt(ln(w_v / 0.26)^2 + ln(w_d / 9.8)^2).

I1 is the uniform bar m1 (L^2 + d^2) / 12 times ``I1 scale`` (1.5: a motor and
belt inertia on top of the bar).

Run (atlases go to ``--cache``, default /tmp/calib_cache, not the user's cache):

    python benchmarks/calibration.py            # 4 L x 4 gains x I1 scale {1, 1.5}: 32 robots
    python benchmarks/calibration.py --quick    # 4 robots
    python benchmarks/calibration.py --refined  # L 0.15-0.165 x gain 0.06-0.10 x I1 scale {1, 1.5}: 24
    python benchmarks/calibration.py --L 0.165,0.2 --gain 0.03 --i1-scale 1 --bounds -2:2
    python benchmarks/calibration.py --paper    # time `pitchbot calibrate --paper` (default grid, mu 1.5)
    python benchmarks/calibration.py --paper --store   # ... and store it for the report

Each robot costs an atlas (3-10 s on two cores) plus the range search (10-60 s).
Wall times on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field

from pitchbot.outputs import atomic_write_text, check_output_file
from pitchbot.params import ParameterError, RobotParams
from pitchbot.plan import Bounds, Target, plan, seeds_from_atlas
from pitchbot.studies import BASE_POINT, PAPER_CHANGES, independent_ranges, recheck
from pitchbot.torque import peak_torque

PLANE = "horizontal"
DEFAULT_CACHE = "/tmp/calib_cache"

FULL_L = (0.15, 0.165, 0.18, 0.20)
FULL_GAIN = (0.02, 0.025, 0.03, 0.04)
FULL_I1_SCALE = (1.0, 1.5)
#: --refined: shorter links and stronger torque, where the paper's widths are reached.
REFINED_L = (0.15, 0.155, 0.16, 0.165)
REFINED_GAIN = (0.06, 0.08, 0.10)
#: --quick: the default robot, one robot that misses the base point, and two near the paper's widths.
QUICK = ((0.165, 0.025, 1.0), (0.20, 0.025, 1.0), (0.15, 0.08, 1.0), (0.16, 0.08, 1.5))


@dataclass(frozen=True)
class Candidate:
    """One candidate robot.

    Parameters
    ----------
    L : float, m
        Link length.
    torque_gain : float, N m per unit weight
    I1_scale : float
        I1 = I1_scale * m1 (L^2 + d^2) / 12 (1: the uniform bar, pitchbot's default).
    """

    L: float
    torque_gain: float
    I1_scale: float = 1.0

    def params(self, base: RobotParams | None = None) -> RobotParams:
        """The robot: ``base`` (default robot) with L, torque_gain and I1 replaced."""
        if not (self.I1_scale > 0 and math.isfinite(self.I1_scale)):
            raise ParameterError(f"I1 scale = {self.I1_scale!r} is not allowed; allowed: a number > 0")
        p = (base or RobotParams()).replace(L=self.L, torque_gain=self.torque_gain, I1=None)
        if self.I1_scale != 1.0:
            p = p.replace(I1=self.I1_scale * p.I1_value)
        return p


@dataclass
class Row:
    """What was measured for one candidate (widths are full widths; NaN: not measured)."""

    L: float
    torque_gain: float
    I1_scale: float
    I1: float
    reachable: bool
    base_status: str
    base_errors: tuple[float, float, float]
    base_mode: str
    base_peak_torque: float = math.nan
    widths: dict[str, float] = field(default_factory=dict)
    failed_side: dict[str, str] = field(default_factory=dict)
    n_plans: int = 0
    atlas_built: bool = False
    atlas_s: float = math.nan
    total_s: float = math.nan

    @property
    def miss(self) -> float:
        """sqrt(ln(w_v / 0.26)^2 + ln(w_d / 9.8)^2); inf when a width is 0 or not measured."""
        s = 0.0
        for var, paper in PAPER_CHANGES.items():
            w = self.widths.get(var, math.nan)
            if not (math.isfinite(w) and w > 0):
                return math.inf
            s += math.log(w / paper) ** 2
        return math.sqrt(s)


def parse_floats(text: str, name: str) -> tuple[float, ...]:
    """``"0.15,0.2"`` -> (0.15, 0.2); a bad item raises ParameterError."""
    out = []
    for item in text.split(","):
        try:
            x = float(item)
        except ValueError:
            raise ParameterError(
                f"--{name} item {item!r} is not allowed; allowed: numbers, comma-separated"
            ) from None
        if not (math.isfinite(x) and x > 0):
            raise ParameterError(f"--{name} item {item!r} is not allowed; allowed: a number > 0")
        out.append(x)
    return tuple(out)


def candidates(
    Ls: tuple[float, ...] = FULL_L,
    gains: tuple[float, ...] = FULL_GAIN,
    i1_scales: tuple[float, ...] = FULL_I1_SCALE,
) -> list[Candidate]:
    """The full grid of candidates, I1 scale slowest, then L, then torque_gain."""
    return [Candidate(L, g, s) for s in i1_scales for L in Ls for g in gains]


def evaluate(cand: Candidate, bounds: Bounds | None = None, ranges: bool = True) -> Row:
    """Atlas, base point and (if the base point is reachable) the three ranges of one candidate.

    Parameters
    ----------
    cand : Candidate
    bounds : Bounds, optional
        Weight bounds of the planner (default: the paper's); the atlas is always the paper's grid.
    ranges : bool
        Measure the ranges (skipped anyway when the base point is unreachable).
    """
    from pitchbot.plan.cache import cached_atlas

    t0 = time.perf_counter()
    params = cand.params()
    atlas, _, built = cached_atlas(params, PLANE, progress=False)
    seeds = seeds_from_atlas(atlas)
    t_atlas = time.perf_counter() - t0
    r = plan(Target(*BASE_POINT), seeds, "exact", params, PLANE, bounds)
    reachable = bool(r.ok and recheck(r))
    mode = "-" if r.throw is None else r.throw.status.label.replace("released-", "")
    row = Row(
        L=cand.L, torque_gain=cand.torque_gain, I1_scale=cand.I1_scale, I1=params.I1_value,
        reachable=reachable, base_status=r.status, base_errors=tuple(float(e) for e in r.errors),  # type: ignore[arg-type]
        base_mode=mode, base_peak_torque=peak_torque(r.weights, params), atlas_built=built, atlas_s=t_atlas,
    )  # fmt: skip
    if reachable and ranges:
        res = independent_ranges(seeds, params, PLANE, BASE_POINT, bounds=bounds)
        row.widths = {k: v.width for k, v in res.items()}
        row.failed_side = {k: v.failed_side for k, v in res.items()}
        row.n_plans = sum(v.n_plans for v in res.values())
    row.total_s = time.perf_counter() - t0
    return row


HEADER = (
    f"{'L':>6}{'gain':>7}{'I1 x':>5}{'I1':>10} | {'base':<5}{'mode':<12}{'err v':>10}{'d_b':>9}{'omega':>8}"
    f"{'tau':>6} |{'v width':>8}{'d width':>8}{'w width':>8} |{'miss':>6}{'plans':>6}{'atlas':>7}{'total':>7}"
)
UNITS = (
    f"{'[m]':>6}{'[Nm]':>7}{'':>5}{'[kg m2]':>10} | {'':<17}{'[m/s]':>10}{'[deg]':>9}{'[deg/s]':>8}"
    f"{'[Nm]':>6} |{'[m/s]':>8}{'[deg]':>8}{'[deg/s]':>8} |{'':>6}{'':>6}{'[s]':>7}{'[s]':>7}"
)


def _w(x: float, digits: int) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{digits}f}"


def format_row(row: Row) -> str:
    """One line of the table."""
    ev, ed, ew = row.base_errors
    errs = f"{ev:>+10.1e}{ed:>+9.1e}{ew:>+8.2f}" if all(map(math.isfinite, row.base_errors)) else f"{'-':>27}"
    wv = row.widths.get("v", math.nan)
    wd = row.widths.get("direction_deg", math.nan)
    ww = row.widths.get("omega_deg_s", math.nan)
    miss = "-" if not math.isfinite(row.miss) else f"{row.miss:.2f}"
    return (
        f"{row.L:>6.3f}{row.torque_gain:>7.3f}{row.I1_scale:>5.1f}{row.I1:>10.3e} | "
        f"{'yes' if row.reachable else 'NO':<5}{row.base_mode:<12}{errs}{row.base_peak_torque:>6.3f} |"
        f"{_w(wv, 3):>8}{_w(wd, 2):>8}{_w(ww, 1):>8} |{miss:>6}{row.n_plans:>6}"
        f"{row.atlas_s:>7.1f}{row.total_s:>7.1f}"
    )


STORE = os.path.join(os.path.dirname(__file__), "..", "src", "pitchbot", "calibrate", "paper_run.json")


def _load() -> str:
    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "-"


def paper_main(args: argparse.Namespace) -> int:
    """``--paper``: time ``pitchbot calibrate --paper`` (default grid unless --vary), print its table."""
    from pitchbot.calibrate import paper

    try:
        grid = (
            paper.parse_vary(args.vary)
            if args.vary
            else (paper.QUICK_GRID if args.quick else paper.DEFAULT_GRID)
        )
        base = RobotParams(mu=float(args.mu))
        n = len(paper.candidate_grid(base, grid))
    except (ParameterError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    load0 = _load()
    print(f"calibrate --paper: {n} candidates at mu = {args.mu}; atlases in {args.cache}; "
          f"load (1/5/15 min) {load0}", flush=True)  # fmt: skip
    t0 = time.perf_counter()
    cal = paper.calibrate_paper(
        base, grid, allow_slip=not args.no_slip, resolution=paper.QUICK_RESOLUTION if args.quick else None,
        progress=lambda d, k, w: print(f"  [{d}/{k}] {w} ({_load()})", file=sys.stderr, flush=True),
    )  # fmt: skip
    wall = time.perf_counter() - t0
    load1 = _load()
    print(cal.table())
    print(f"total wall time {wall:.0f} s for {n} candidates ({wall / max(n, 1):.0f} s each; limit 600 s); "
          f"load before {load0}, after {load1} (shared machine: noisy)")  # fmt: skip
    if args.store:
        data = cal.to_dict()
        cmd = "python benchmarks/calibration.py --paper" + (f" --mu {args.mu}" if args.mu != "1.5" else "")
        cmd += "".join(f" --vary {v}" for v in args.vary) + (" --quick" if args.quick else "")
        cmd += " --no-slip" if args.no_slip else ""
        import pitchbot

        data.update(command=cmd, date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                    version=getattr(pitchbot, "__version__", "?"), load=f"{load0} -> {load1}")  # fmt: skip
        atomic_write_text(args.store, json.dumps(data, indent=1) + "\n")
        print(f"stored in {args.store}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--paper", action="store_true",
                    help="time `pitchbot calibrate --paper` instead (default grid)")  # fmt: skip
    ap.add_argument(
        "--mu", default="1.5", help="--paper: friction coefficient simulated (default: %(default)s)"
    )
    ap.add_argument("--no-slip", action="store_true", help="--paper: reject throws that slide early")
    ap.add_argument("--vary", action="append", default=[], metavar="NAME=VALUES",
                    help="--paper: the candidate grid, as calibrate --paper --vary")  # fmt: skip
    ap.add_argument("--store", nargs="?", const=STORE, default=None, metavar="FILE",
                    help="--paper: store the run (the report's table) in FILE (default: the package's "
                    "paper_run.json)")  # fmt: skip
    ap.add_argument("--quick", action="store_true", help=f"only the {len(QUICK)} robots of QUICK")
    ap.add_argument(
        "--refined",
        action="store_true",
        help="L in REFINED_L, torque_gain in REFINED_GAIN (overrides --L, --gain)",
    )
    ap.add_argument("--L", default=",".join(map(str, FULL_L)), help="link lengths, m (default: %(default)s)")
    ap.add_argument("--gain", default=",".join(map(str, FULL_GAIN)),
                    help="torque gains, N m per unit weight (default: %(default)s)")  # fmt: skip
    ap.add_argument("--i1-scale", default=",".join(map(str, FULL_I1_SCALE)),
                    help="I1 as multiples of the uniform bar (default: %(default)s)")  # fmt: skip
    ap.add_argument("--bounds", default=None, help="planner weight bounds, e.g. -2:2 (default: the paper's)")
    ap.add_argument("--cache", default=DEFAULT_CACHE, help="atlas cache directory (default: %(default)s)")
    ap.add_argument("--json", default=None, metavar="FILE", help="also write the rows as JSON")
    args = ap.parse_args(argv)
    if args.paper:
        os.environ["PITCHBOT_CACHE"] = args.cache
        return paper_main(args)
    try:
        if args.quick:
            cands = [Candidate(*c) for c in QUICK]
        elif args.refined:
            cands = candidates(REFINED_L, REFINED_GAIN, parse_floats(args.i1_scale, "i1-scale"))
        else:
            cands = candidates(
                parse_floats(args.L, "L"),
                parse_floats(args.gain, "gain"),
                parse_floats(args.i1_scale, "i1-scale"),
            )
        bounds = None if args.bounds is None else Bounds.parse(args.bounds, RobotParams().n_weights)
        if args.json:
            check_output_file(args.json, "--json")  # before the work
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    os.environ["PITCHBOT_CACHE"] = args.cache

    print(f"base point {BASE_POINT} (v m/s, d_b deg, omega deg/s); paper widths v {PAPER_CHANGES['v']} m/s, "
          f"direction {PAPER_CHANGES['direction_deg']} deg; bounds {args.bounds or 'paper'}; "
          f"{len(cands)} robots; atlases in {args.cache}")  # fmt: skip
    print(HEADER)
    print(UNITS)
    print("-" * len(HEADER))
    rows: list[Row] = []
    t0 = time.perf_counter()
    for cand in cands:
        row = evaluate(cand, bounds)
        rows.append(row)
        print(format_row(row), flush=True)
    print("-" * len(HEADER))
    print(f"total wall time {time.perf_counter() - t0:.0f} s (shared machine: noisy)")
    measured = [r for r in rows if math.isfinite(r.miss)]
    if measured:
        best = min(measured, key=lambda r: r.miss)
        w = best.widths
        print(
            f"closest to the paper's widths (smallest miss {best.miss:.2f}): L = {best.L} m, "
            f"torque_gain = {best.torque_gain} N m, I1 = {best.I1_scale} x bar = {best.I1:.3e} kg m^2: "
            f"v {w['v']:.3f} m/s (paper 0.26), direction {w['direction_deg']:.2f} deg (paper 9.8), "
            f"spin {w['omega_deg_s']:.1f} deg/s; base point reachable: {'yes' if best.reachable else 'no'}"
        )
    n_unreach = sum(not r.reachable for r in rows)
    print(f"base point unreachable for {n_unreach} of {len(rows)} robots")
    if args.json:
        atomic_write_text(args.json, json.dumps([dict(asdict(r), miss=r.miss) for r in rows], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
