"""CLI command ``calibrate``: the robot's unknown parameters from evidence.

Two kinds of evidence, one of them a run:

- ``--throws FILE.csv``: measured throws (:mod:`pitchbot.calibrate.throws`), weighted least squares
  of the ``--fit`` parameters;
- ``--paper``: the paper's published numbers as targets (:mod:`pitchbot.calibrate.paper`, imported
  only when asked; its options are added by its ``add_arguments``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Any

from pitchbot.cli.common import Command, add_robot_options, check_output_path, print_json, robot_from_args
from pitchbot.params import ParameterError
from pitchbot.validate import Range, seed_arg

__all__ = ["COMMANDS"]

STARTS = Range(1, 100, "starts", integer=True)
EVALUATIONS = Range(1, 100_000, "evaluations", integer=True)

_FIT_DEFAULT = ("L", "torque_gain")


def _paper_module() -> Any:
    try:
        return importlib.import_module("pitchbot.calibrate.paper")
    except ModuleNotFoundError as exc:
        if exc.name != "pitchbot.calibrate.paper":
            raise
        return None


def _arguments(parser: argparse.ArgumentParser) -> None:
    from pitchbot.calibrate.throws import DEFAULT_SE, FIT_NAMES, MISS

    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument(
        "--throws",
        metavar="FILE.csv",
        default=None,
        help="measured throws, one a row, with a header: w1..wN (the weights thrown), v [m/s], direction_deg "
        "[deg], omega_deg_s [deg/s, clockwise] and optionally their standard errors v_se, direction_se_deg "
        "(or direction_se), omega_se_deg_s (or omega_se), the names `pitchbot measure --json` prints "
        f"(default errors: {DEFAULT_SE['v']:g} m/s, {DEFAULT_SE['direction_deg']:g} deg, "
        f"{DEFAULT_SE['omega_deg_s']:g} deg/s)",
    )
    which.add_argument(
        "--paper",
        action="store_true",
        help="calibrate against the paper's published numbers (candidate robots and the targets each meets)",
    )
    g = parser.add_argument_group("--throws: the fit")
    g.add_argument(
        "--fit",
        nargs="+",
        metavar="NAME",
        default=list(_FIT_DEFAULT),
        help="parameters to fit, SI units (I1 fitted is a free value, no longer the uniform bar): "
        f"{', '.join(FIT_NAMES)} (default: {' '.join(_FIT_DEFAULT)})",
    )
    g.add_argument(
        "--bounds",
        metavar="NAME=LO:HI",
        action="append",
        default=[],
        help="search bounds of a fitted parameter, SI, inside its range (`pitchbot params`); repeatable "
        "(default: a factor 3 either side of the robot's value; 0..0.05 for joint_damping [N m s/rad] "
        "and joint_friction [N m] at 0)",
    )
    g.add_argument("--starts", type=STARTS.arg("--starts"), default=4,
                   help=f"least-squares starts: the robot's values, then seeded uniform draws in the bounds "
                   f"({STARTS.text}; default: %(default)s)")  # fmt: skip
    g.add_argument("--seed", type=seed_arg(), default=0,
                   help="seed of the random starts (0 to 2**63-1; default: %(default)s)")  # fmt: skip
    g.add_argument("--max-evaluations", type=EVALUATIONS.arg("--max-evaluations"), default=400,
                   help="largest number of batch simulations per start "
                   f"({EVALUATIONS.text}; default: %(default)s)")  # fmt: skip
    out = parser.add_argument_group("output")
    out.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object on stdout (nothing else): fitted, standard_errors, correlations, "
        "residuals (one object a throw), identifiable, message, config (the TOML text)",
    )
    out.add_argument(
        "--out",
        metavar="FILE.toml",
        default=None,
        help="write the calibrated robot as a --config TOML file (default: not written)",
    )
    out.add_argument(
        "--plot",
        metavar="FILE",
        default=None,
        help="write the figure measured vs fitted per variable (png, svg, pdf) (default: no figure)",
    )
    add_robot_options(parser)
    paper = _paper_module()
    if paper is not None:
        paper.add_arguments(parser.add_argument_group("--paper: candidates against the paper's numbers"))
    parser.epilog = (
        "--throws: weighted least squares (scipy least_squares) of the --fit parameters, the residuals "
        "(simulated - measured) / standard error from the fast engine, one batch per parameter vector; a "
        f"throw the candidate robot does not release counts {MISS:g} standard errors. Standard errors from "
        "the Jacobian at the optimum (the measured errors taken as true), correlations, and whether the "
        "parameters are identifiable from these throws.\n"
        "example:\n  pitchbot calibrate --throws day1.csv --fit L torque_gain I1 joint_damping "
        "--out robot.toml"
    )


def _parse_bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    from pitchbot.calibrate.throws import FIT_NAMES, check_bounds
    from pitchbot.validate import evaluate

    out: dict[str, tuple[float, float]] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        lo_text, colon, hi_text = value.partition(":")
        if not sep or not colon or name not in FIT_NAMES:
            raise ParameterError(
                f"--bounds {item!r} is not NAME=LO:HI with NAME one of {', '.join(FIT_NAMES)}; "
                "allowed: e.g. L=0.15:0.18"
            )
        lo = evaluate(lo_text, f"--bounds {name} LO", allowed="a finite number")
        hi = evaluate(hi_text, f"--bounds {name} HI", allowed="a finite number")
        out[name] = check_bounds(name, lo, hi)
    return out


def _run(args: argparse.Namespace) -> int:
    if args.paper:
        paper = _paper_module()
        if paper is None:
            raise ParameterError("--paper is not available in this installation; allowed: --throws FILE.csv")
        return int(paper.run(args))
    return _run_throws(args)


def _run_throws(args: argparse.Namespace) -> int:
    from pitchbot.calibrate.throws import FIT_NAMES, calibrate_throws, read_throws_csv
    from pitchbot.progress import StepBar, status

    for name in args.fit:
        if name not in FIT_NAMES:
            raise ParameterError(f"--fit {name!r} is not allowed; allowed: {', '.join(FIT_NAMES)}")
    bounds = _parse_bounds(args.bounds)
    out_path = check_output_path(args.out, ("toml",), "--out") if args.out else None
    plot_path = check_output_path(args.plot, ("png", "svg", "pdf"), "--plot") if args.plot else None
    base = robot_from_args(args)
    throws = read_throws_csv(args.throws, base.n_weights)
    status(f"calibrate: {throws.n} throws, fitting {' '.join(args.fit)} from {args.starts} starts")
    with StepBar("calibrate --throws", args.starts) as bar:
        result = calibrate_throws(
            throws, args.fit, base=base, plane=args.plane, bounds=bounds, starts=args.starts,
            seed=args.seed, progress=bar.update, max_evaluations=args.max_evaluations,
        )  # fmt: skip
    if out_path is not None:
        from pitchbot.outputs import atomic_write_text

        atomic_write_text(out_path, result.config)
    if plot_path is not None:
        from pitchbot.outputs import save_figure

        save_figure(result.figure(), plot_path, dpi=110)
    if args.json:
        print_json(result.to_dict())
        return 0
    _print_text(result)
    if out_path is not None:
        print(f"wrote {out_path}")
    if plot_path is not None:
        print(f"wrote {plot_path}")
    return 0


def _print_text(result: Any) -> None:
    from pitchbot.params import PARAM_DOCS

    print(f"calibrated from {len(result.residuals)} throws ({result.plane} plane), cost {result.cost:.4g}")
    for name, value in result.fitted.items():
        se = result.standard_errors[name]
        lo, hi = result.bounds[name]
        print(f"  {name:<15} {value:.6g} ± {se:.2g} [{PARAM_DOCS[name].unit}]   bounds {lo:.4g} .. {hi:.4g}")
    names = list(result.fitted)
    if len(names) > 1:
        print("correlations:")
        print("  " + " " * 15 + "".join(f"{n[:10]:>11}" for n in names))
        for a in names:
            row = [result.correlations[a][b] for b in names]
            cells = "".join(f"{'-' if c is None else format(c, '+.3f'):>11}" for c in row)
            print(f"  {a:<15}{cells}")
    print(("identifiable" if result.identifiable else "NOT identifiable") + f": {result.message}")
    print("residuals (fitted - measured) per throw:")
    print(f"  {'throw':>5} {'status':<22} {'v m/s':>10} {'dir deg':>9} {'omega deg/s':>12}")
    for r in result.residuals:

        def cell(key: str, width: int, fmt: str, r: dict = r) -> str:
            value = r[key + "_residual"]
            return f"{'-' if value is None else format(value, fmt):>{width}}"

        print(
            f"  {r['throw']:>5} {r['status']:<22} {cell('v', 10, '+.2e')} {cell('direction_deg', 9, '+.3f')} "
            f"{cell('omega_deg_s', 12, '+.2f')}"
        )
    if not result.identifiable:
        print("warning: the fitted values are not determined by these throws", file=sys.stderr)


COMMANDS = [
    Command(
        "calibrate",
        "identify the robot's unknown parameters from measured throws (--throws) or the paper (--paper)",
        _arguments,
        _run,
    )
]
