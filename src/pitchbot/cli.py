"""The ``pitchbot`` command line (also ``python -m pitchbot``).

The CLI only parses, calls the library and prints.  Bad input raises
:class:`~pitchbot.params.ParameterError` (or an ``OSError`` for files);
:func:`main` turns every such error into one line on stderr and exit code 2,
never a traceback.  argparse's own usage errors also exit with 2.

Adding a command
----------------
A command is a :class:`Command`: a name (several words make a nested command,
e.g. ``"atlas info"`` or ``"plot atlas"``; the group parser is made for you),
a one-line help, a function that adds the command's options to its argparse
parser, and a function that runs it and returns the exit code.

1. Write a module, e.g. ``src/pitchbot/cli_search.py``::

       from pitchbot.cli import Command, add_robot_options, robot_from_args, print_json

       def _arguments(parser):
           add_robot_options(parser)  # --plane, --config FILE, --set NAME=VALUE
           parser.add_argument("--step", type=float, default=0.1,
                               help="grid step of the weights (default: %(default)s)")

       def _run(args) -> int:
           from pitchbot.search import global_search  # heavy imports here, not at the top
           params = robot_from_args(args)
           ...
           return 0

       COMMANDS = [Command("search", "run the paper's global search of the weights", _arguments, _run)]

2. Add ``"pitchbot.cli_search"`` to :data:`COMMAND_MODULES` below (and, for a
   new group such as ``atlas``, a line to :data:`GROUP_HELP`).

Rules for command modules:

- Keep top-level imports light: every module in :data:`COMMAND_MODULES` is
  imported to build the parser on each call, ``--help`` included.  Import
  matplotlib (via :mod:`pitchbot.plots`), scipy-heavy or sympy modules inside
  the run function.
- Commands that simulate call :func:`add_robot_options` and
  :func:`robot_from_args`, so that ``--config FILE`` and ``--set NAME=VALUE``
  mean the same everywhere.
- Say the unit and the default of every option in its help text.
- Raise :class:`~pitchbot.params.ParameterError` with a message naming the bad
  value and what is allowed; print results to stdout (JSON through
  :func:`print_json`), nothing else.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import math
import os
import sys
import tomllib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pitchbot.params import PARAM_DOCS, PLANES, ParameterError

if TYPE_CHECKING:
    import numpy as np

    from pitchbot.params import RobotParams
    from pitchbot.simulate import BatchResult, ThrowResult

__all__ = [
    "COMMAND_MODULES",
    "Command",
    "GROUP_HELP",
    "add_robot_options",
    "all_commands",
    "build_parser",
    "check_output_path",
    "format_throw",
    "main",
    "print_json",
    "read_weights_csv",
    "robot_from_args",
    "to_json",
]

# Modules that define more commands (each has a module-level ``COMMANDS`` list).
COMMAND_MODULES: tuple[str, ...] = (
    "pitchbot.cli_search",
    "pitchbot.cli_measure",
    "pitchbot.cli_plan",
    "pitchbot.cli_goal",
    "pitchbot.cli_report",
)

# One-line help of command groups (the first word of nested commands).
GROUP_HELP: dict[str, str] = {
    "atlas": "inspect a stored atlas of throws",
    "plot": "draw figures",
    "study": "the paper's planning studies (independent control of v, direction, spin)",
}


@dataclass(frozen=True)
class Command:
    """One CLI command.

    Parameters
    ----------
    name : str
        The words after ``pitchbot`` (``"simulate"``, ``"atlas info"``).
    help : str
        One line shown in the command list.
    add_arguments : callable(argparse.ArgumentParser) -> None
        Adds the command's options.
    run : callable(argparse.Namespace) -> int
        Does the work; returns the exit code (0 on success).
    description : str, optional
        Longer text at the top of the command's ``--help`` (default: ``help``).
    epilog : str, optional
        Text at the bottom of ``--help``, e.g. examples (kept as written).
    """

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    description: str = ""
    epilog: str = ""


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Keeps descriptions and epilogs as written; wraps option help."""

    def __init__(self, prog: str) -> None:
        super().__init__(prog, max_help_position=30, width=min(100, _terminal_width()))


def _terminal_width() -> int:
    try:
        return os.get_terminal_size().columns
    except OSError:
        return 100


# ----------------------------------------------------------------------------- shared helpers
def _param_list() -> str:
    return ", ".join(f"{name} [{doc.unit}]" for name, doc in PARAM_DOCS.items())


def add_robot_options(parser: argparse.ArgumentParser, plane: bool = True) -> None:
    """Add ``--plane``, ``--config FILE`` and ``--set NAME=VALUE`` to a command.

    Read them back with :func:`robot_from_args`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    plane : bool
        Also add ``--plane`` (the result is ``args.plane``).
    """
    group = parser.add_argument_group("robot")
    if plane:
        group.add_argument(
            "--plane",
            choices=PLANES,
            default="horizontal",
            help="plane of the throw: horizontal (air table, no gravity) or vertical (gravity g "
            "along -y, plus the hold torque when hold_torque is true) (default: %(default)s)",
        )
    group.add_argument(
        "--config",
        metavar="FILE",
        default=None,
        help="TOML file of robot parameters by canonical name, at top level or under [robot] "
        "(the output of `pitchbot params` is one); values in SI units (default: the built-in robot)",
    )
    group.add_argument(
        "--set",
        dest="assignments",
        metavar="NAME=VALUE",
        action="append",
        default=[],
        help="set one parameter, after --config; repeatable. Numbers may be written as pi/4 or inf, "
        "lists as 0.2,0.4, booleans as true/false. Names [units]: " + _param_list(),
    )


def robot_from_args(args: argparse.Namespace) -> RobotParams:
    """The :class:`~pitchbot.params.RobotParams` given by ``--config`` and ``--set``.

    Raises
    ------
    ParameterError
        Unknown name, bad value, unreadable or malformed config file.
    """
    from pitchbot.params import load_params

    # defaults follow the plane: the vertical plane starts from the vertical
    # defaults (pitchbot.params.default_params), then --config, then --set
    return load_params(
        getattr(args, "config", None),
        getattr(args, "assignments", ()),
        plane=getattr(args, "plane", None) or "horizontal",
    )


def _json_safe(value: Any) -> Any:
    """Replace non-finite floats by the strings "inf", "-inf", "nan" (strict JSON)."""
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return _json_safe(value.item())
    if hasattr(value, "tolist") and callable(value.tolist):  # numpy arrays
        return _json_safe(value.tolist())
    return value


def to_json(obj: Any, compact: bool = False) -> str:
    """Strict JSON text of ``obj``; non-finite floats become "inf", "-inf", "nan"."""
    if compact:
        return json.dumps(_json_safe(obj), allow_nan=False, separators=(",", ":"))
    return json.dumps(_json_safe(obj), allow_nan=False, indent=2)


def print_json(obj: Any, compact: bool = False) -> None:
    """Print ``obj`` as strict JSON on stdout (see :func:`to_json`)."""
    print(to_json(obj, compact=compact))


def check_output_path(path: str, formats: Iterable[str], what: str = "output") -> Path:
    """Check, before any work, that a file can be written at ``path`` in a known format.

    Parameters
    ----------
    path : str
    formats : iterable of str
        Allowed extensions without the dot (lower case).
    what : str
        What the file is, for the message (e.g. ``"--plot"``).

    Raises
    ------
    ParameterError
        Unknown extension, missing or unwritable folder, or a folder at ``path``.
    """
    formats = tuple(formats)
    p = Path(path)
    ext = p.suffix.lower().lstrip(".")
    if ext not in formats:
        raise ParameterError(
            f"{what} {path!r} has extension {p.suffix or '(none)'!r}; allowed: "
            + ", ".join("." + f for f in formats)
        )
    if p.is_dir():
        raise ParameterError(f"{what} {path!r} is a folder; allowed: a file path")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(
            f"{what} {path!r}: folder {str(parent)!r} does not exist; allowed: a path "
            "in an existing, writable folder"
        )
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ParameterError(f"{what} {path!r} is not writable; allowed: a path in a writable folder")
    return p


def read_weights_csv(path: str, n_weights: int) -> np.ndarray:
    """Weight vectors from a CSV file, one throw per row.

    Blank lines and lines starting with ``#`` are ignored; the first other
    line may be a header of names (``w1,w2,...``: no cell is a number).

    Parameters
    ----------
    path : str
    n_weights : int
        Weights per row (``RobotParams.n_weights``).

    Returns
    -------
    numpy.ndarray, shape (N, n_weights)

    Raises
    ------
    ParameterError
        Unreadable file, no rows, or a bad row; the message gives the file's
        line number, the bad value and what is allowed.
    """
    import numpy as np

    try:
        with open(path, newline="", encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise ParameterError(
            f"cannot read weights file {path!r}: {exc.strerror or exc}; allowed: a readable CSV file"
        ) from None
    except UnicodeDecodeError:
        raise ParameterError(f"weights file {path!r} is not UTF-8 text; allowed: a CSV text file") from None
    rows: list[list[float]] = []
    header_allowed = True
    reader = csv.reader(text.splitlines())
    try:
        for cells in reader:
            line = reader.line_num
            cells = [c.strip() for c in cells]
            if not any(cells) or cells[0].startswith("#"):
                continue
            where = f"weights file {path!r} row {line}"
            values = []
            bad = None
            for k, cell in enumerate(cells):
                try:
                    values.append(float(cell))
                except ValueError:
                    bad = (k, cell) if bad is None else bad
            if bad is not None:
                if header_allowed and not values:
                    header_allowed = False
                    if len(cells) != n_weights:
                        raise ParameterError(
                            f"{where}: header has {len(cells)} names; allowed: exactly {n_weights} "
                            f"(one per weight, e.g. {','.join(f'w{i + 1}' for i in range(n_weights))})"
                        )
                    continue
                k, cell = bad
                raise ParameterError(
                    f"{where}, column {k + 1}: {cell!r} is not a number; allowed: finite numbers"
                )
            header_allowed = False
            if len(values) != n_weights:
                raise ParameterError(
                    f"{where}: {len(values)} values; allowed: exactly {n_weights} weights per row"
                )
            for k, x in enumerate(values):
                if not math.isfinite(x):
                    raise ParameterError(f"{where}: w{k + 1} = {cells[k]!r}; allowed: finite numbers")
            rows.append(values)
    except csv.Error as exc:
        raise ParameterError(f"weights file {path!r} row {reader.line_num}: bad CSV ({exc})") from None
    if not rows:
        raise ParameterError(
            f"weights file {path!r} has no weight rows; allowed: one row of {n_weights} numbers per throw"
        )
    return np.array(rows, dtype=np.float64)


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
        type=float,
        metavar="W",
        help="RBF weights w1 .. wN (dimensionless; torque = torque_gain [N m] * sum w_i psi_i(t)); "
        "N = number of rbf_centers, 4 by default (paper eqs. 7-8)",
    )
    which.add_argument(
        "--weights-file",
        metavar="FILE",
        help="CSV file, one weight vector per row (optional header w1,w2,...; blank lines and "
        "#-lines ignored): simulates the batch in parallel and prints one line per throw",
    )
    add_robot_options(parser)
    out = parser.add_argument_group("output")
    out.add_argument(
        "--json",
        action="store_true",
        help="print JSON instead of text: one object (keys status, message, modes, mode_times [s], "
        "release {t [s], v [m/s], direction_deg [deg], omega_deg_s [deg/s, clockwise], position [m], "
        "velocity [m/s]} or null, flags, weights, plane, params); with --weights-file one compact "
        'object per line without params. Non-finite numbers are written as "inf"/"nan" strings',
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

        W = read_weights_csv(args.weights_file, n)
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


_BUILTIN_COMMANDS = [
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


# ----------------------------------------------------------------------------- parser and main
def all_commands() -> list[Command]:
    """The built-in commands, then those of :data:`COMMAND_MODULES`, in order."""
    commands = list(_BUILTIN_COMMANDS)
    for name in COMMAND_MODULES:
        commands.extend(importlib.import_module(name).COMMANDS)
    return commands


def build_parser(commands: Sequence[Command] | None = None) -> argparse.ArgumentParser:
    """The argparse parser of all commands (nested names become sub-parsers)."""
    from pitchbot import __version__

    parser = argparse.ArgumentParser(
        prog="pitchbot",
        formatter_class=_Formatter,
        description="Simulate, search and plan throws of the one-joint pitching robot of Mori, Ueda and "
        "Ogasawara.\nRun `pitchbot COMMAND --help` for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"pitchbot {__version__}")
    top = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    groups: dict[tuple[str, ...], Any] = {(): top}
    for cmd in all_commands() if commands is None else commands:
        words = tuple(cmd.name.split())
        if not words:
            raise ValueError("a Command needs a name")
        for k in range(1, len(words)):
            prefix = words[:k]
            if prefix not in groups:
                name = " ".join(prefix)
                helptext = GROUP_HELP.get(name, f"{name} commands")
                gp = groups[prefix[:-1]].add_parser(
                    prefix[-1], help=helptext, description=helptext, formatter_class=_Formatter
                )
                groups[prefix] = gp.add_subparsers(
                    dest="_".join(("command",) + prefix), metavar="COMMAND", required=True
                )
        sub = groups[words[:-1]].add_parser(
            words[-1],
            help=cmd.help,
            description=cmd.description or cmd.help,
            epilog=cmd.epilog or None,
            formatter_class=_Formatter,
        )
        cmd.add_arguments(sub)
        sub.set_defaults(_run=cmd.run, _name=cmd.name)
    return parser


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and not isinstance(exc, ParameterError):
        what = f" {str(exc.filename)!r}" if exc.filename else ""
        return f"cannot use file{what}: {exc.strerror or exc}"
    text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 2 bad input or usage).

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments after the program name (default: ``sys.argv[1:]``).
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors: argparse has printed them
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    try:
        return int(args._run(args) or 0)
    except (ParameterError, OSError, tomllib.TOMLDecodeError, csv.Error, UnicodeDecodeError) as exc:
        if isinstance(exc, BrokenPipeError):
            return _broken_pipe()
        print(f"pitchbot {args._name}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pitchbot: interrupted", file=sys.stderr)
        return 130


def _broken_pipe() -> int:
    # stdout was closed early (e.g. `| head`): silence the flush at exit
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
