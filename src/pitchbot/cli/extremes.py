"""CLI command ``study extremes``: the largest verified change of each release variable (issue 12).

See :mod:`pitchbot.extremes`: for each variable and side, a constrained NLP (SLSQP from many
seeded starts) maximises or minimises it with the other two held at the base point and the peak
torque within ``--tau-max``; every end throw is re-simulated by the scipy reference.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from pitchbot.cli.common import (
    Command,
    add_family_options,
    add_no_slip_option,
    add_robot_options,
    check_output_path,
    family_from_args,
    print_json,
    robot_from_args,
)
from pitchbot.params import ParameterError
from pitchbot.validate import Range, seed_arg

__all__ = ["COMMANDS"]

STARTS = Range(1, 200, "starts", integer=True)
ITERATIONS = Range(1, 10_000, "iterations", integer=True)
SWEEP_TAU = Range(0.0, 1e4, "N m", lo_open=True)


def _variables(text: str) -> tuple[str, ...]:
    names = tuple(x.strip() for x in text.split(",") if x.strip())
    allowed = ("v", "direction_deg", "omega_deg_s")
    if not names or any(n not in allowed for n in names) or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not allowed; allowed: distinct names among {', '.join(allowed)}, comma-separated"
        )
    return names


def _taus(text: str) -> tuple[float, ...]:
    out = []
    for part in text.split(","):
        try:
            x = float(part)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"--sweep {text!r} is not allowed; allowed: comma-separated peak torques {SWEEP_TAU.text}"
            ) from None
        if not (math.isfinite(x) and 0 < x <= 1e4):
            raise argparse.ArgumentTypeError(
                f"--sweep value {part!r} is not allowed; allowed: {SWEEP_TAU.text}"
            )
        out.append(x)
    if not out or len(out) > 12:
        raise argparse.ArgumentTypeError(f"--sweep {text!r} is not allowed; allowed: 1 to 12 values")
    return tuple(out)


def _arguments(parser: argparse.ArgumentParser) -> None:
    add_family_options(parser)
    add_robot_options(parser, friction=True)
    g = parser.add_argument_group("extreme search")
    add_no_slip_option(g)
    g.add_argument("--variables", type=_variables, default=("v", "direction_deg"), metavar="NAMES",
                   help="comma-separated variables to push to each side, among v, direction_deg, omega_deg_s "
                   "(default: v,direction_deg, the paper's throws 1-4)")  # fmt: skip
    g.add_argument("--starts", type=STARTS.arg("--starts"), default=8,
                   help="SLSQP starts per variable and side: half the seeds nearest the base point, half "
                   "the best towards the side, random vectors if too few "
                   f"({STARTS.text}; default: %(default)s)")  # fmt: skip
    g.add_argument("--max-iter", type=ITERATIONS.arg("--max-iter"), default=150,
                   help=f"SLSQP iterations per start ({ITERATIONS.text}; default: %(default)s)")  # fmt: skip
    g.add_argument("--seed", type=seed_arg(), default=0,
                   help="seed of the random starts and the family's random seeds "
                   "(0 to 2**63-1; default: %(default)s)")  # fmt: skip
    g.add_argument("--sweep", type=_taus, default=None, metavar="NM,NM,...",
                   help="also run the search at these peak-torque limits [N m] (1 to 12 values, each > 0) "
                   "and report the full widths against tau_max (default: no sweep)")  # fmt: skip
    g.add_argument("--sensitivity", action="store_true",
                   help="also re-solve every side at tau_max + 1 mN m: the width one more mN m buys "
                   "(the Lagrange multiplier of the peak constraint) (default: off)")  # fmt: skip
    out = parser.add_argument_group("output")
    out.add_argument("--json", action="store_true",
                     help="print one JSON object: family, tau_max_Nm, mu, no_slip, ranges (per variable "
                     "minus/plus/full in m/s, deg, deg/s), extremes (each end throw: achieved, reference, "
                     "peak_torque_Nm, torque, energy), base_throw, sensitivity, sweep")  # fmt: skip
    out.add_argument("--plot", metavar="FILE", default=None,
                     help="draw the widths per side (and against tau_max with --sweep) "
                     "(png, svg, pdf) (default: no figure)")  # fmt: skip


def base_throw_peak(robot: Any, seeds: Any, plane: str = "horizontal") -> tuple[float, Any]:
    """(peak |tau| N m, plan) of the robot's own family's planned base throw (the exact planner)."""
    from pitchbot.families import command_peaks
    from pitchbot.plan import Target, plan
    from pitchbot.studies import BASE_POINT

    res = plan(Target(*BASE_POINT), seeds, "exact", params=robot, plane=plane)
    if not res.ok:
        raise ParameterError(
            "the robot's own family cannot plan the base point, so there is no default --tau-max; "
            "allowed: give --tau-max NM"
        )
    return command_peaks(res.params, res.weights)[0], res


def _run(args: argparse.Namespace) -> int:
    from pitchbot.extremes import (
        ExtremeOptions,
        extreme_search,
        extreme_sensitivity,
        extremes_figure,
        width_vs_tau,
    )
    from pitchbot.plan import seeds_from_atlas
    from pitchbot.plan.cache import cached_atlas
    from pitchbot.progress import StepBar, status

    params = robot_from_args(args)
    plot = check_output_path(args.plot, ("png", "svg", "pdf"), "--plot") if args.plot else None
    if args.no_slip and math.isinf(params.mu):
        raise ParameterError("--no-slip needs a finite --mu; allowed: e.g. --mu 1 --no-slip")
    family, limits, _robot = family_from_args(args, params)
    rolling = params.replace(mu=math.inf)
    status("loading the paper-grid atlas of the robot (rolling) for seeds")
    atlas, _path, _built = cached_atlas(rolling, args.plane, progress=True)
    seeds = seeds_from_atlas(atlas)
    base_info: dict[str, Any] | None = None
    tau = limits.tau_max
    if tau is None:
        status("planning the base throw with the robot's own family (its peak is the default --tau-max)")
        tau, res = base_throw_peak(rolling, seeds, args.plane)
        base_info = {"weights": [float(w) for w in res.weights], "achieved": [float(a) for a in res.achieved],
                     "peak_torque_Nm": tau}  # fmt: skip
    opts = ExtremeOptions(n_starts=args.starts, max_iter=args.max_iter)
    with StepBar("study extremes") as bar:
        result = extreme_search(family, tau, seeds, args.plane, args.variables,
                                tau_rate_max=limits.tau_rate_max, no_slip=args.no_slip, options=opts,
                                seed=args.seed, progress=bar.update)  # fmt: skip
    sens: dict[str, float] = {}
    if args.sensitivity:
        with StepBar("study extremes: tau_max + 1 mN m") as bar:
            bar.update(0, 1, "re-solving each side")
            sens = extreme_sensitivity(result, 1e-3, args.plane)
            bar.update(1, 1, "done")
    sweep = []
    if args.sweep:
        with StepBar("study extremes: sweep of tau_max") as bar:
            sweep = width_vs_tau(family, args.sweep, seeds, args.plane, args.variables, args.no_slip,
                                 ExtremeOptions(n_starts=max(2, args.starts // 2), max_iter=args.max_iter),
                                 args.seed, bar.update)  # fmt: skip
    figure = None
    if plot is not None:
        extremes_figure([result], sweep=sweep, path=plot)
        figure = str(plot)
    if args.json:
        d = result.to_dict()
        d["base_throw"] = base_info
        d["sensitivity_per_mNm"] = sens
        d["sweep"] = [{"tau_max_Nm": r.tau_max, "ranges": r.ranges(), "reference_ok": r.reference_ok}
                      for r in sweep]  # fmt: skip
        d["figure"] = figure
        print_json(d)
    else:
        mu = "inf" if math.isinf(result.mu) else f"{result.mu:g}"
        print(f"family {result.label}; tau_max {tau:.6g} N m; mu {mu}{' no-slip' if result.no_slip else ''}; "
              f"{result.n_throws:,} throws, {result.time_s:.1f} s")  # fmt: skip
        print(f"{'variable':<14}{'minus':>10}{'plus':>10}{'full':>10}  unit   reference")
        for v, r in result.ranges().items():
            ok = all(e.reference_ok for (var, _), e in result.extremes.items() if var == v and e.reach > 0)
            print(f"{v:<14}{r['minus']:>10.4g}{r['plus']:>10.4g}{r['full']:>10.4g}  {r['unit']:<6} "
                  f"{'ok' if ok else 'FAILED'}")  # fmt: skip
        for e in result.extremes.values():
            if e.energy:
                en = e.energy
                print(f"{e.name}: peak {e.peak_torque_Nm:.5f} N m, work {en['work_J']:.4g} J of the "
                      f"bound tau_max*swept {en['bound_J']:.4g} J ({100 * en['work_fraction']:.0f} %), "
                      f"v {en['v']:.4f} <= v_bound {en['v_bound']:.4f} m/s")  # fmt: skip
        for name, s in sens.items():
            print(f"sensitivity {name}: {s:+.4g} per mN m")
        for r in sweep:
            print(f"tau_max {r.tau_max:.5g} N m: " + ", ".join(f"{v} {x['full']:.4g} {x['unit']}"
                                                               for v, x in r.ranges().items()))  # fmt: skip
        if figure:
            print(f"wrote {figure}")
    return 0 if result.reference_ok else 1


COMMANDS = [
    Command(
        "study extremes",
        "the largest verified change of v, direction, spin with the other two held, under a peak torque",
        _arguments,
        _run,
        description=(
            "For each variable and side, maximise (minimise) it over the torque family's parameters with "
            "the other two release values held at the paper's base point (1.23 m/s, 195.0 deg, 868.4 "
            "deg/s) within the planner tolerance (1e-4 m/s, 0.01 deg, 0.1 deg/s) and the peak |tau| <= "
            "--tau-max: a constrained NLP (SLSQP from seeded starts, gradients by batched finite "
            "differences on the engine). Every end throw is re-simulated by the scipy reference. Prints "
            "each one-sided reach and the full width, and the energy bound: the motor's work <= tau_max "
            "times the swept angle, which bounds the speed at the release geometry."
        ),
        epilog=(
            "examples:\n"
            "  pitchbot study extremes --family rbf --n-basis 8 --json\n"
            "  pitchbot study extremes --family spline --n-basis 8 --mu 1 --no-slip\n"
            "  pitchbot study extremes --family rbf --n-basis 6 --free-widths \\\n"
            "      --sweep 0.0186485,0.025,0.035\n"
            "without --tau-max the limit is the peak of the robot's own family's base throw "
            "(0.0186485 N m on the default robot)."
        ),
    ),
]
