"""CLI command ``pitchbot reproduce``: the whole paper into a report folder.

Registered in :mod:`pitchbot.cli` through :data:`COMMANDS`.  The command only
parses, calls :func:`pitchbot.report.reproduce` and prints: progress lines on
stderr (when it is a terminal), each stage's results on stdout.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from pitchbot.cli.common import Command, add_cluster_options, add_robot_options, format_arc
from pitchbot.params import ParameterError
from pitchbot.validate import Range, seed_arg

ITERATIONS = Range(1, 100_000, "iterations", integer=True)

__all__ = ["COMMANDS", "format_stage"]

_EPILOG = """\
The report folder DIR holds report.html (one self-contained page: open it in any browser), every
figure as PNG and SVG (figures/), every table as CSV (tables/), each planned throw's torque command
at 1 kHz with its plan (throws/NAME/torque.csv, plan.json), the atlases of both searches
(atlases/*.parquet), an animation of the base throw (animation/base-throw.gif), the derivation in
LaTeX (derivation/), the parameters in force (params/*.toml), numbers.json (every number, without
run times: the same seed gives the same file) and report.json (version, settings, seeds, run times).

Resuming: the run writes into DIR.partial beside DIR, one marker per finished stage. After Ctrl-C,
a crash or a kill, run the same command again: finished stages are reused. DIR is replaced only at
the end, in one move (an existing report is renamed away first), so it is never half-overwritten.
Only a report pitchbot wrote is replaced: its .pitchbot-manifest.json lists every file in it with
its SHA-256. Any other file in DIR (or a listed file changed since) stops the run before any work,
with one line naming it; nothing in DIR is touched.

Two processes: the figures are drawn, and the derivation and the animation run, in one worker
process beside the stages (the numbers and files are the same; PITCHBOT_REPORT_WORKERS=0 runs
everything in this process). The sympy derivation is kept in the cache folder ($PITCHBOT_CACHE, by
default ~/.cache/pitchbot, as derivation-KEY; the key covers the sources and library versions it
depends on), so only the first run derives (about a minute); PITCHBOT_NO_DERIVATION_CACHE=1 derives.

Robots: the horizontal stages use the built-in robot, then --config, then --set; the vertical
stages start from the vertical-plane defaults (theta0 = 0, torque_gain = 0.25 N m, hold torque on;
see pitchbot.goal.defaults), then the same --config and --set (a config file written by `pitchbot
params` names every parameter, so it replaces the vertical defaults too).

examples:
  pitchbot reproduce                       # into ./report (about 1-3 minutes)
  pitchbot reproduce --quick --out quick   # coarse grid, fewer iterations (under a minute)
  pitchbot reproduce --set L=0.17 --out report-L170
  pitchbot reproduce --method exact --seed 1
"""


def _arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("report")
    g.add_argument(
        "--out",
        default="report",
        metavar="DIR",
        help="report folder: a new or empty folder, or an earlier report (replaced; a folder with "
        "other files is refused) (default: %(default)s)",
    )
    g.add_argument(
        "--quick",
        action="store_true",
        help="coarser search grid (step 0.2: 7,986 throws per plane instead of 101,871), 1000 annealing "
        "iterations instead of 3000, coarser range bisection, 4 vertical seeds, a shorter animation",
    )
    g.add_argument(
        "--beyond-reach",
        action="store_true",
        help="also run the continuation reach walks of the 'Beyond the paper' section (the paper's "
        "torque family and an 8-RBF family at the same peak torque, mu = inf and mu = 1 without slip) "
        "and its whole extreme search (four families, both frictions, 6 starts): tens of minutes or "
        "more on two cores; without it the section plans throws 1-6 with the richer family and runs the "
        "extreme search of rbf 4 and rbf 8 at mu = inf with one start (scripts/beyond_paper.py and "
        "scripts/extremes_families.py run the long parts on their own)",
    )
    g.add_argument(
        "--seed",
        type=seed_arg(),
        default=0,
        help="seed of every random choice (annealing, vertical planner, figure subsets), 0 to 2**63-1 "
        "(default: %(default)s)",
    )
    g.add_argument(
        "--method",
        choices=("anneal", "exact"),
        default="anneal",
        help="planner of the studies: anneal, the paper's simulated annealing on J (eq. 9), or exact, "
        "the bounded Gauss-Newton solver (default: %(default)s)",
    )
    g.add_argument(
        "--iterations",
        type=ITERATIONS.arg(),
        default=None,
        metavar="N",
        help="annealing iterations per throw, 1 to 1e5 (default: 3000, --quick 1000)",
    )
    g.add_argument("--quiet", action="store_true", help="no progress lines or bars on stderr (they are "
                   "shown only when stderr is a terminal anyway)")  # fmt: skip
    add_robot_options(parser, plane=False)
    add_cluster_options(parser)


def _f(x: Any, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}f}"
    return str(x)


def _study_lines(throws: list[dict[str, Any]]) -> list[str]:
    lines = [f"  {'throw':<6}{'target v, d_b, omega':>28}   {'achieved v, d_b, omega':>30}   status"]
    for t in throws:
        tgt = ", ".join("free" if x is None else f"{x:g}" for x in t["target"])
        a = t["achieved"]
        ach = f"{_f(a[0], 5)}, {_f(a[1], 3)}, {_f(a[2], 2)}"
        mode = (t["release_mode"] or "-").replace("released-", "")
        lines.append(f"  {t['name']:<6}{tgt:>28}   {ach:>30}   {t['status']} by {t['method']} ({mode})")
    return lines


def format_stage(name: str, result: dict[str, Any]) -> str:
    """A short text summary of one stage's numbers (printed on stdout)."""
    if name == "derivation":
        n_hold = sum(c["holds"] for c in result["checks"])
        return (
            result["text"].rstrip()
            + f"\n  ({n_hold} of {len(result['checks'])} paper-equation checks hold as printed)"
        )
    if name.startswith("search-"):
        info = result["info"]
        c = info["correlations"]
        rg = info["ranges"]
        return (
            f"{result['plane']} plane: {info['n_throws']:,} throws, {info['n_released']:,} released; "
            f"v {rg['v'][0]:.3f}..{rg['v'][1]:.3f} m/s, d_b {format_arc(*rg['direction_deg'])}, "
            f"omega {rg['omega_deg_s'][0]:.0f}..{rg['omega_deg_s'][1]:.0f} "
            f"deg/s; r(v,d_b) {_f(c['v-d'], 3)}, r(omega,d_b) {_f(c['w-d'], 3)}, r(v,omega) {_f(c['v-w'], 3)}"
        )
    if name == "two-variable":
        return "\n".join(["throws A-E (spin free):", *_study_lines(result["throws"])])
    if name == "three-variable":
        lines = ["base point and throws 1-6:", *_study_lines(result["throws"]), "independent-control ranges:"]
        for var, r in result["ranges"].items():
            paper = "lost" if r["paper_width"] is None else f"{r['paper_width']:g}"
            lines.append(f"  {var:<14} full width {r['width']:.4g} {r['unit']} (paper: {paper})")
        return "\n".join(lines)
    if name == "vertical-throws":
        lines = []
        for t in result["throws"]:
            lines.append(f"{t['name']}: {t['status']}: {t['message']}")
        return "\n".join(lines)
    if name == "animation":
        modes = " -> ".join(result["modes_shown"])
        return f"animation {result['gif']}: {result['frames']} frames, modes {modes}"
    if name == "comparison":
        lines = ["comparison with the paper:"]
        for r in result["numbers"]:
            ours = r["ours"]
            ours = f"{ours:.5g}" if isinstance(ours, float) else str(ours)
            paper = "not given" if r["paper"] is None else r["paper"]
            lines.append(f"  {r['quantity']}: paper {paper}, ours {ours} {r['unit']}: {r['verdict']}")
        return "\n".join(lines)
    return ""


def _run(args: argparse.Namespace) -> int:
    from pitchbot.goal import vertical_defaults
    from pitchbot.params import load_params
    from pitchbot.report import ReportConfig, partial_dir_for, reproduce

    params = load_params(args.config, args.assignments)
    params_v = load_params(args.config, args.assignments, base=vertical_defaults())
    if args.iterations is not None and args.iterations < 1:
        raise ParameterError(f"--iterations {args.iterations}; allowed: an integer >= 1")
    if args.seed < 0:
        raise ParameterError(f"--seed {args.seed}; allowed: an integer >= 0")
    command = (
        "pitchbot reproduce " + " ".join(shlex.quote(a) for a in sys.argv[2:])
        if sys.argv[1:2] == ["reproduce"]
        else "pitchbot reproduce"
    )
    sources = {}
    if args.config:
        sources["config"] = args.config
    if args.assignments:
        sources["set"] = list(args.assignments)
    cfg = ReportConfig(
        params=params,
        params_vertical=params_v,
        quick=args.quick,
        seed=args.seed,
        method=args.method,
        iterations=args.iterations,
        beyond_reach=args.beyond_reach,
        command=command.strip(),
        sources=sources,
    )

    def on_stage(rec) -> None:  # noqa: ANN001
        text = format_stage(rec.name, rec.result)
        if text:
            print(f"== {rec.title}" + (" (reused)" if rec.reused else ""))
            print(text, flush=True)

    from pitchbot.progress import quiet

    try:
        quiet(args.quiet)
        reproduce(args.out, cfg, progress=None if args.quiet else _err, on_stage=on_stage)
    except KeyboardInterrupt:
        print(
            f"pitchbot reproduce: interrupted; finished stages are kept in {partial_dir_for(args.out)}; "
            "run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    finally:
        quiet(False)
    print(f"report     {args.out}/report.html")
    return 0


def _err(msg: str) -> None:
    from pitchbot.progress import status

    status(msg)  # progress lines go to stderr only when it is a terminal


COMMANDS = [
    Command(
        "reproduce",
        "reproduce the paper end to end into a report folder (report.html, figures, tables, commands)",
        _arguments,
        _run,
        description="Reproduce the paper on the default robot: the symbolic derivation and Appendix A, the "
        "global searches\nin both planes (Figs. 7, 20), the two- and three-variable studies (Table 2's "
        "simulation column, Table 3,\nFigs. 8, 9, 15-19) and the independent-control ranges, the vertical "
        "throws V1, V2 (Figs. 22-23), an\nanimation of the base throw, and a comparison with every number "
        "the paper's text gives.",
        epilog=_EPILOG,
    ),
]
