"""``pitchbot params`` and ``pitchbot simulate``: the parameters in force, one throw or a CSV batch."""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING

from pitchbot.cli.common import (
    Command,
    add_robot_options,
    check_output_path,
    print_json,
    read_weights_csv,
    robot_from_args,
    to_json,
)
from pitchbot.params import ParameterError
from pitchbot.validate import WEIGHT_RANGE, Range

#: --max-throws of simulate --weights-file: allowed values and default.
MAX_THROWS = Range(1, 10**9, "throws", integer=True)
DEFAULT_MAX_BATCH = 1_000_000

if TYPE_CHECKING:
    from pitchbot.simulate import BatchResult, ThrowResult

__all__ = ["COMMANDS", "format_throw"]


# ----------------------------------------------------------------------------- output
def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}f}" if math.isfinite(x) else str(x)


def format_throw(result: ThrowResult) -> str:
    """A short readable summary of one :class:`~pitchbot.ThrowResult`."""
    lines = [
        f"status      {result.status.label}: {result.message}",
        f"plane       {result.plane}",
        "weights     " + " ".join(f"{w:g}" for w in result.weights),
        "modes       " + " -> ".join(f"{m.label} ({t:.4f} s)" for m, t in result.modes),
    ]
    rel = result.release
    if rel is None:
        lines.append(f"release     none (throw ended at t = {result.end_time:.4f} s)")
    else:
        lines += [
            f"release     t = {rel.t:.4f} s, from the {rel.mode.label} contact",
            f"  v         {rel.v:.4f} m/s",
            f"  direction {rel.direction_deg:.2f} deg (atan2(vy, vx), in [0, 360))",
            f"  omega     {rel.omega_deg_s:.1f} deg/s (positive clockwise)",
            f"  position  ({rel.position[0]:.5f}, {rel.position[1]:.5f}) m",
            f"  velocity  ({rel.velocity[0]:.5f}, {rel.velocity[1]:.5f}) m/s",
        ]
    mu = result.params.mu
    recontact = "no"
    if result.recontact:
        recontact = "yes" + (f" (t = {result.recontact_time:.4f} s)" if result.recontact_time else "")
    lines.append(
        f"flags       slip: {'yes' if result.slip else 'no'} (peak |f_t|/f_n = "
        f"{_fmt(result.peak_friction_ratio, 3)}, mu = {_fmt(mu, 3)}); recontact: {recontact}"
    )
    return "\n".join(lines)


def _print_batch_table(batch: BatchResult) -> None:
    from rich import box
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from pitchbot.hybrid import Mode, Status

    n_w = batch.weights.shape[1]
    table = Table(box=box.SIMPLE_HEAD, header_style="bold", pad_edge=False, show_edge=False)
    table.add_column("row", justify="right")
    for k in range(n_w):
        table.add_column(f"w{k + 1}", justify="right")
    table.add_column("status")
    table.add_column("modes")
    for name in ("t [s]", "v [m/s]", "dir [deg]", "omega [deg/s]"):
        table.add_column(escape(name), justify="right")
    table.add_column("slip")
    table.add_column("recontact")
    for i in range(len(batch)):
        modes = " > ".join(Mode(int(m)).label for m in batch.modes[i, : int(batch.n_modes[i])])
        released = bool(batch.released[i])
        table.add_row(
            str(i + 1),
            *(f"{w:g}" for w in batch.weights[i]),
            Status(int(batch.status[i])).label,
            modes,
            f"{batch.t_release[i]:.4f}",
            f"{batch.v[i]:.4f}" if released else "-",
            f"{batch.direction_deg[i]:.2f}" if released else "-",
            f"{batch.omega_deg_s[i]:.1f}" if released else "-",
            "yes" if batch.slip[i] else "no",
            "yes" if batch.recontact[i] else "no",
        )
    console = Console(soft_wrap=False, width=None if sys.stdout.isatty() else 200)
    console.print(table)


# ----------------------------------------------------------------------------- params
def _params_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_options(parser)


def _params_run(args: argparse.Namespace) -> int:
    from pitchbot.params import params_to_toml

    print(params_to_toml(robot_from_args(args), args.plane), end="")
    return 0


# ----------------------------------------------------------------------------- simulate
def _simulate_arguments(parser: argparse.ArgumentParser) -> None:
    src = parser.add_argument_group("torque command (one of)")
    which = src.add_mutually_exclusive_group(required=True)
    which.add_argument(
        "--weights",
        nargs="+",
        type=WEIGHT_RANGE.arg(),
        metavar="W",
        help="RBF weights w1 .. wN (dimensionless, each from -1000 to 1000; torque = torque_gain [N m] * "
        "sum w_i psi_i(t)); N = number of rbf_centers, 4 by default (paper eqs. 7-8)",
    )
    which.add_argument(
        "--weights-file",
        metavar="FILE",
        help="CSV file, one weight vector per row, each weight from -1000 to 1000 (optional header "
        "w1,w2,...; blank lines and "
        "#-lines ignored): simulates the batch in parallel and prints one line per throw",
    )
    src.add_argument(
        "--max-throws",
        type=MAX_THROWS.arg(),
        default=DEFAULT_MAX_BATCH,
        metavar="N",
        help="refuse a --weights-file of more than N rows before simulating, from 1 to 1e9 "
        "(default: %(default)s, about 20 s on two cores)",
    )
    add_robot_options(parser)
    out = parser.add_argument_group("output")
    out.add_argument(
        "--json",
        action="store_true",
        help="print JSON instead of text: one object (keys status, message, modes, mode_times [s], "
        "release {t [s], v [m/s], direction_deg [deg], omega_deg_s [deg/s, clockwise], position [m], "
        "velocity [m/s]} or null, flags, weights, plane, params); with --weights-file one compact "
        'object per line without params. Infinite numbers are written as "inf" strings, undefined ones '
        "(NaN) as null",
    )
    out.add_argument(
        "--plot",
        metavar="FILE",
        help="draw the throw (link and disk snapshots in the x-y plane [m], torque [N m] and contact "
        "forces [N] against time [s]); format from the extension: png, svg, pdf, ... (one throw only)",
    )


_SIMULATE_EPILOG = """\
examples:
  pitchbot simulate --weights 0.451 0.364 0.628 0.170
  pitchbot simulate --weights 0.451 0.364 0.628 0.170 --json
  pitchbot simulate --weights 0.451 0.364 0.628 0.170 --plot throw.png
  pitchbot simulate --weights 0.5 0 0 0 --plane vertical --set L=0.18
  pitchbot simulate --weights-file weights.csv --json > throws.jsonl
"""


def _simulate_run(args: argparse.Namespace) -> int:
    params = robot_from_args(args)
    from pitchbot.params import check_plane

    check_plane(args.plane)
    n = params.n_weights
    if args.plot is not None:
        if args.weights_file is not None:
            raise ParameterError(
                f"--plot {args.plot!r} draws one throw; allowed with --weights, not with --weights-file"
            )
        from pitchbot.plots import PLOT_FORMATS

        check_output_path(args.plot, PLOT_FORMATS, "--plot")

    if args.weights_file is not None:
        from pitchbot import simulate_batch

        W = read_weights_csv(args.weights_file, n, max_rows=args.max_throws)
        batch = simulate_batch(W, params=params, plane=args.plane)
        if args.json:
            for i in range(len(batch)):
                print(to_json(batch.row(i).to_dict(include_params=False), compact=True))
        else:
            _print_batch_table(batch)
        return 0

    weights = list(args.weights)
    if len(weights) != n:
        raise ParameterError(
            f"--weights got {len(weights)} values ({' '.join(f'{w:g}' for w in weights)}); allowed: "
            f"exactly {n} numbers, one per basis function in rbf_centers"
        )
    for k, w in enumerate(weights):
        if not math.isfinite(w):
            raise ParameterError(f"--weights: w{k + 1} = {w!r}; allowed: finite numbers")

    from pitchbot import simulate

    result = simulate(weights, params=params, plane=args.plane, trajectory=args.plot is not None)
    if args.plot is not None:  # before printing, so that a failed plot prints only the error
        from pitchbot.plots import plot_throw

        try:
            plot_throw(result, args.plot)
        except OSError as exc:
            raise ParameterError(
                f"cannot write --plot {args.plot!r}: {exc.strerror or exc}; allowed: a path in a "
                "writable folder"
            ) from None
    if args.json:
        print_json(result.to_dict())
    else:
        print(format_throw(result))
        if args.plot is not None:
            print(f"plot        {args.plot}")
    return 0


COMMANDS = [
    Command(
        "params",
        "print the robot parameters in force as TOML, with units and sources",
        _params_arguments,
        _params_run,
        description="Print the robot parameters in force (defaults, then --config, then --set) as TOML, "
        "each with its unit and where the value comes from (the paper or our choice).\n"
        "The output can be saved, edited and passed back with --config.",
        epilog="example:\n  pitchbot params --set L=0.17 > robot.toml\n"
        "  pitchbot simulate --config robot.toml --weights 0.451 0.364 0.628 0.170\n",
    ),
    Command(
        "simulate",
        "simulate one throw (or a CSV batch) and print the release",
        _simulate_arguments,
        _simulate_run,
        description="Simulate a throw with the hybrid model (stopper, finger-link, fingertip contact) "
        "and report how it ended:\nthe mode sequence, the release state (speed, direction, "
        "clockwise spin, position, velocity) and flags\n(slip against mu, re-contact after release).",
        epilog=_SIMULATE_EPILOG,
    ),
]
