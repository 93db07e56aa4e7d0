"""``pitchbot params`` and ``pitchbot simulate``: the parameters in force, one throw or a CSV batch."""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING

from pitchbot.cli.common import (
    Command,
    add_batch_engine_option,
    add_recontact_option,
    add_robot_options,
    check_output_path,
    print_json,
    read_weights_csv,
    robot_from_args,
)
from pitchbot.params import ParameterError
from pitchbot.validate import WEIGHT_RANGE, Range

#: --max-throws of simulate --weights-file: allowed values and default.
MAX_THROWS = Range(1, 10**9, "throws", integer=True)
DEFAULT_MAX_BATCH = 1_000_000

if TYPE_CHECKING:
    from pitchbot.simulate import BatchResult, ThrowResult

__all__ = ["COMMANDS", "TABLE_HINT_ROWS", "format_batch_table", "format_throw"]


# ----------------------------------------------------------------------------- output
def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}f}" if math.isfinite(x) else str(x)


def format_throw(result: ThrowResult) -> str:
    """A short readable summary of one :class:`~pitchbot.ThrowResult`."""
    lines = [
        f"status      {result.status.label}: {result.message}",
        f"plane       {result.plane}",
        "weights     " + " ".join(f"{w:g}" for w in result.weights),
        "modes       " + " -> ".join(f"{m.label} at {t:.4f} s" for m, t in result.modes),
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
    ending = {
        "clean": "clean (the disk separated and the link never met it again)",
        "after-recontact": f"after re-contact: {result.impacts} plastic impact(s) continued through "
        f"({result.not_separated} where the disk did not separate), then this release",
        "recontact": "re-contact after release (flagged, not continued)",
        "no-clean-release": "no clean release",
        "left-at-rest": "left at rest (not a release)",
        "failed": "failed",
    }[result.ending]
    lines.append(f"ending      {ending}; on re-contact: {result.on_recontact}")
    if result.params.sliding:
        start = "never" if result.slide_start is None else f"from t = {result.slide_start:.4f} s"
        lines.append(f"sliding     {result.slide_time * 1e3:.3f} ms in all, {start}")
    e = result.energy
    if e is not None:
        lines.append(
            f"energy      work {e.work * 1e3:.4f} mJ = kinetic {e.kinetic_release * 1e3:.4f} + potential "
            f"{e.potential_change * 1e3:.4f} + dissipated {e.dissipated * 1e3:.4f} mJ "
            f"(stopper impacts {e.impact_loss * 1e3:.4f} mJ)"
        )
    return "\n".join(lines)


#: Rows above which the readable table of a batch suggests ``--out`` (on stderr).
TABLE_HINT_ROWS = 5000


def format_batch_table(batch: BatchResult, chunk: int = 20_000):
    """The readable table of a batch, one row a throw, built column by column.

    Columns: row, w1 .. wn, status, modes, t [s], v [m/s], dir [deg], omega [deg/s]
    (clockwise), slip, recontact, ending, work [mJ], dissipated [mJ], slide [ms]; ``-`` where a
    throw did not release.

    Yields
    ------
    str
        Chunks of text (the header first), each ending with a newline.
    """
    import numpy as np

    from pitchbot.columns import mode_sequences
    from pitchbot.hybrid import Status
    from pitchbot.simulate import ENDINGS

    n = len(batch)
    codes, seq = mode_sequences(batch)  # labels joined by " > "
    status_label = {int(s): s.label for s in Status}
    released = np.asarray(batch.released)

    def num(values, digits: int) -> list[str]:
        out = [f"{x:.{digits}f}" for x in np.asarray(values, dtype=float).tolist()]
        for i in np.flatnonzero(~released).tolist():
            out[i] = "-"
        return out

    W = np.asarray(batch.weights)
    cols: list[tuple[str, list[str], bool]] = [("row", [str(i + 1) for i in range(n)], True)]
    cols += [(f"w{k + 1}", [f"{w:g}" for w in W[:, k].tolist()], True) for k in range(W.shape[1])]
    cols += [
        ("status", [status_label.get(s, str(s)) for s in np.asarray(batch.status).tolist()], False),
        ("modes", [seq[c] for c in codes.tolist()], False),
        ("t [s]", [f"{x:.4f}" for x in np.asarray(batch.t_release, dtype=float).tolist()], True),
        ("v [m/s]", num(batch.v, 4), True),
        ("dir [deg]", num(batch.direction_deg, 2), True),
        ("omega [deg/s]", num(batch.omega_deg_s, 1), True),
        ("slip", ["yes" if b else "no" for b in np.asarray(batch.slip).tolist()], False),
        ("recontact", ["yes" if b else "no" for b in np.asarray(batch.recontact).tolist()], False),
        ("ending", [ENDINGS[e] for e in np.asarray(batch.ending).tolist()], False),
    ]
    if batch.work is not None:

        def milli(values, digits: int) -> list[str]:
            return [f"{x * 1e3:.{digits}f}" for x in np.asarray(values, dtype=float).tolist()]

        cols += [
            ("work [mJ]", milli(batch.work, 4), True),
            ("dissipated [mJ]", milli(batch.dissipated, 4), True),
            ("slide [ms]", milli(batch.slide_time, 3), True),
        ]
    widths = [max([len(name), *map(len, values)]) for name, values, _ in cols]
    header = "  ".join(
        name.rjust(w) if right else name.ljust(w) for (name, _, right), w in zip(cols, widths, strict=True)
    ).rstrip()
    yield header + "\n" + "  ".join("-" * w for w in widths) + "\n"
    # one %-template a row, the padding in it: a left-aligned last column is not padded (the rows
    # carry no trailing blanks; no cell is empty)
    specs = [f"%{w}s" if right else f"%-{w}s" for (_, _, right), w in zip(cols, widths, strict=True)]
    if not cols[-1][2]:
        specs[-1] = "%s"
    template = "  ".join(specs) + "\n"
    m = len(cols)
    for lo in range(0, n, chunk):
        k = min(chunk, n - lo)
        flat: list[str] = [""] * (k * m)
        for j, (_, values, _) in enumerate(cols):
            flat[j::m] = values[lo : lo + k]
        yield (template * k) % tuple(flat)


# ----------------------------------------------------------------------------- params
def _params_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_options(parser, friction=True)
    g = parser.add_argument_group("output")
    g.add_argument(
        "--list-robots",
        action="store_true",
        help="list the named robots of --robot instead: name, the values each sets (SI units), what "
        "it reaches of the paper's numbers and the friction it needs, as measured by "
        "`pitchbot calibrate --paper` (default: print the parameters in force)",
    )
    g.add_argument(
        "--json",
        action="store_true",
        help="print JSON instead of TOML: the parameters in force by canonical name (SI units; "
        'inf as "inf"), or with --list-robots a list of robots {name, description, values, vertical, '
        "reaches, targets_met, friction, measured_by}",
    )


def format_robot_list() -> str:
    """The text of ``pitchbot params --list-robots``: each named robot, its values and evidence."""
    import textwrap

    from pitchbot.presets import load_preset, preset_names

    out = []
    for name in preset_names():
        p = load_preset(name)
        values = ", ".join(
            f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in p.values.items()
        )
        vert = ", ".join(f"{k} = {v:g}" for k, v in p.vertical.items())
        out.append(f"{name}")
        for label, text in (
            ("robot", values or "the built-in robot (no change)"),
            ("vertical", vert),
            ("what", p.description),
            ("reaches", p.reaches),
            ("friction", p.friction),
            ("measured", p.measured_by),
        ):
            if text:
                out.append(
                    textwrap.fill(text, 98, initial_indent=f"  {label:<9} ", subsequent_indent=" " * 12)
                )
    out.append("use: --robot NAME on any command with robot options (then --config, --set, --mu; later wins)")
    return "\n".join(out)


def _params_run(args: argparse.Namespace) -> int:
    from pitchbot.params import inertia_warnings, params_to_toml

    if args.list_robots:
        if args.json:
            from pitchbot.presets import load_preset, preset_names

            print_json([load_preset(n).to_dict() for n in preset_names()])
        else:
            print(format_robot_list())
        return 0
    params = robot_from_args(args)
    if args.json:
        for w in inertia_warnings(params):
            print(f"pitchbot params: warning: {w}", file=sys.stderr)
        print_json({"plane": args.plane, "params": params.to_dict()})
        return 0
    for w in inertia_warnings(params):
        print(f"pitchbot params: warning: {w}", file=sys.stderr)
    print(params_to_toml(params, args.plane), end="")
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
        "sum w_i psi_i(t)); N = number of rbf_centers, 4 by default (paper eqs. 7-8), or spline_n with "
        "torque_family = spline",
    )
    which.add_argument(
        "--plan",
        metavar="FILE",
        help="a plan.json of `pitchbot plan --export`: simulate the throw it describes (any torque "
        "family) with the robot, plane and command of the file alone, and compare the release with the "
        "file's prediction (--config, --set, --mu, --mu-static are refused with it; --plane is the file's)",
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
    add_robot_options(parser, friction=True)
    add_recontact_option(parser.add_argument_group("contact"))
    add_batch_engine_option(parser.add_argument_group("engine"))
    out = parser.add_argument_group("output")
    out.add_argument(
        "--json",
        action="store_true",
        help="print JSON instead of text: one object (keys status, message, modes, mode_times [s], "
        "release {t [s], v [m/s], direction_deg [deg], omega_deg_s [deg/s, clockwise], position [m], "
        "velocity [m/s]} or null, flags {slip, recontact, impacts, not_separated, peak_friction_ratio}, "
        "ending (clean, after-recontact, recontact, no-clean-release, left-at-rest, failed), weights, "
        "plane, slide_time_s [s], slide_start_s [s] or null, energy {work_J, kinetic_release_J, "
        "potential_change_J, dissipated_J, impact_loss_J [J]}, params); with --weights-file one compact "
        'object per line without params. Infinite numbers are written as "inf" strings, undefined ones '
        "(NaN) as null",
    )
    out.add_argument(
        "--out",
        metavar="FILE",
        help="with --weights-file: write the batch to FILE instead of printing the table (--json still "
        "prints), column by column: .parquet (Arrow columns w1..wn, status and modes as categories, "
        "t_release [s], v [m/s], direction_deg [deg], omega_deg_s [deg/s, clockwise], x, y [m], vx, vy "
        "[m/s], flags; plane and parameters in the metadata), .csv (the same columns as text) or .jsonl "
        "(the --json lines); written complete or not at all (default: no file, print the table)",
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
  pitchbot simulate --weights-file weights.csv --out throws.parquet
  pitchbot simulate --plan out/plan.json --json
"""


def _options(args: argparse.Namespace):
    from pitchbot.simulate import EngineOptions

    return EngineOptions(on_recontact=args.on_recontact, batch_engine=args.batch_engine)


def _plan_file_run(args: argparse.Namespace) -> int:
    """``simulate --plan FILE``: the throw of a plan file, compared with its predicted release."""
    for opt, given in (("--config", args.config), ("--set", args.assignments),
                       ("--mu", getattr(args, "mu", None)), ("--mu-static", getattr(args, "mu_static", None)),
                       ("--out", args.out)):  # fmt: skip
        if given:
            raise ParameterError(
                f"{opt} is not allowed with --plan {args.plan!r}; allowed: the plan file's own robot "
                "(edit the file's params, or plan again)"
            )
    from pitchbot.plan.export import load_plan

    params, plane, weights, doc = load_plan(args.plan)
    if args.plot is not None:
        from pitchbot.plots import PLOT_FORMATS

        check_output_path(args.plot, PLOT_FORMATS, "--plot")
    from pitchbot import simulate

    result = simulate(weights, params=params, plane=plane, trajectory=args.plot is not None,
                      options=_options(args))  # fmt: skip
    if args.plot is not None:
        from pitchbot.plots import plot_throw

        try:
            plot_throw(result, args.plot)
        except OSError as exc:
            raise ParameterError(
                f"cannot write --plot {args.plot!r}: {exc.strerror or exc}; "
                "allowed: a path in a writable folder"
            ) from None
    pred = doc.get("predicted_release") if isinstance(doc.get("predicted_release"), dict) else None
    keys = (("t_s", "t"), ("v_m_s", "v"), ("direction_deg", "direction_deg"), ("omega_deg_s", "omega_deg_s"))
    diff = None
    if pred is not None and result.release is not None:
        diff = {}
        for fk, attr in keys:
            x = pred.get(fk)
            if isinstance(x, (int, float)) and not isinstance(x, bool):
                d = getattr(result.release, attr) - float(x)
                if attr == "direction_deg":
                    d = (d + 180.0) % 360.0 - 180.0
                diff[fk] = d
    if args.json:
        d = result.to_dict()
        d["plan_file"] = str(args.plan)
        d["torque"] = doc.get("torque")
        d["predicted_release"] = pred
        d["difference"] = diff
        print_json(d)
    else:
        print(format_throw(result))
        fam = params.torque_family
        print(f"plan        {args.plan}: family {fam}, {len(weights)} weights, plane {plane}")
        if diff is not None:
            print("difference  " + ", ".join(f"{k} {v:+.3e}" for k, v in diff.items()) + " (this run - plan)")
        elif pred is None:
            print("difference  the plan file predicts no release")
        if args.plot is not None:
            print(f"plot        {args.plot}")
    return 0


def _simulate_run(args: argparse.Namespace) -> int:
    from pitchbot.startup import load_numba_without_scipy

    load_numba_without_scipy()  # numba's scipy imports are 0.15-0.65 s of start-up, and not needed
    if args.plan is not None:
        return _plan_file_run(args)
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

    if args.out is not None:
        if args.weights_file is None:
            raise ParameterError(
                f"--out {args.out!r} writes a batch; allowed with --weights-file, not with --weights"
            )
        from pitchbot.columns import OUT_FORMATS

        check_output_path(args.out, OUT_FORMATS, "--out")

    if args.weights_file is not None:
        from pitchbot import simulate_batch

        W = read_weights_csv(args.weights_file, n, max_rows=args.max_throws)
        batch = simulate_batch(W, params=params, plane=args.plane, options=_options(args))
        if args.out is not None:
            from pitchbot.columns import write_batch

            try:
                write_batch(batch, args.out)
            except OSError as exc:
                raise ParameterError(
                    f"cannot write --out {args.out!r}: {exc.strerror or exc}; allowed: a path in a "
                    "writable folder"
                ) from None
            print(f"pitchbot simulate: wrote {len(batch)} throws to {args.out}", file=sys.stderr)
        if args.json:
            from pitchbot.columns import json_lines

            for text in json_lines(batch):
                sys.stdout.write(text)
        elif args.out is None:
            if len(batch) > TABLE_HINT_ROWS:
                print(
                    f"pitchbot simulate: {len(batch)} rows; --out FILE.parquet|.csv|.jsonl keeps "
                    "every column in a file",
                    file=sys.stderr,
                )
            for text in format_batch_table(batch):
                sys.stdout.write(text)
        return 0

    weights = list(args.weights)
    if len(weights) != n:
        raise ParameterError(
            f"--weights got {len(weights)} values ({' '.join(f'{w:g}' for w in weights)}); allowed: "
            f"exactly {n} numbers, one per basis function of the torque family"
        )
    for k, w in enumerate(weights):
        if not math.isfinite(w):
            raise ParameterError(f"--weights: w{k + 1} = {w!r}; allowed: finite numbers")

    from pitchbot import simulate

    result = simulate(
        weights, params=params, plane=args.plane, trajectory=args.plot is not None, options=_options(args)
    )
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
        description="Print the robot parameters in force (defaults, then --robot, then --config, then --set) "
        "as TOML, "
        "each with its unit and where the value comes from (the paper or our choice).\n"
        "The output can be saved, edited and passed back with --config.",
        epilog="example:\n  pitchbot params --set L=0.17 > robot.toml\n  pitchbot params --list-robots\n"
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
