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

1. Write a module, e.g. ``src/pitchbot/cli/search.py``::

       from pitchbot.cli.common import Command, add_robot_options, robot_from_args, print_json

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

2. Add ``"pitchbot.cli.search"`` to :data:`COMMAND_MODULES` below (and, for a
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
  :func:`print_json`), nothing else.  :func:`main` prints it as one line of at
  most 200 characters (long values cut by :func:`~pitchbot.cli.common.fit_line`).
- Check every output path before the work (:func:`check_output_path` for a
  file, :func:`pitchbot.outputs.check_output_folder` for a folder), and write
  through :mod:`pitchbot.outputs` (``output_file``, ``save_figure``,
  ``atomic_write_text``, ``output_folder``): temporary names moved into place
  when complete; folders only new, empty or pitchbot-made (a manifest).
- Options that take numbers need nothing special: the parser
  (:class:`~pitchbot.cli.common.Parser`) reads ``-1e-3``, ``-1:1``, ``-inf``
  as values.
"""

from __future__ import annotations

import argparse
import csv
import errno
import importlib
import os
import sys
import tomllib
from collections.abc import Sequence
from typing import Any

from pitchbot.cli.common import (
    MAX_ERROR_LINE,
    Command,
    Parser,
    _Formatter,
    add_robot_options,
    check_output_path,
    fit_line,
    print_json,
    read_weights_csv,
    robot_from_args,
    to_json,
)
from pitchbot.params import ParameterError

__all__ = [
    "COMMAND_MODULES",
    "Command",
    "GROUP_HELP",
    "add_robot_options",
    "all_commands",
    "build_parser",
    "check_output_path",
    "main",
    "print_json",
    "read_weights_csv",
    "robot_from_args",
    "to_json",
]

#: Exit code of an internal error (a bug in pitchbot, not the user's input; see :func:`main`).
INTERNAL_ERROR = 3

# Modules that define the commands (each has a module-level ``COMMANDS`` list), in --help order.
COMMAND_MODULES: tuple[str, ...] = (
    "pitchbot.cli.simulate",
    "pitchbot.cli.search",
    "pitchbot.cli.measure",
    "pitchbot.cli.plan",
    "pitchbot.cli.goal",
    "pitchbot.cli.report",
    "pitchbot.cli.calibrate",
    "pitchbot.cli.extremes",
)

# One-line help of command groups (the first word of nested commands).
GROUP_HELP: dict[str, str] = {
    "atlas": "inspect a stored atlas of throws",
    "plot": "draw figures",
    "study": "the paper's planning studies (independent control of v, direction, spin)",
}


# ----------------------------------------------------------------------------- parser and main
def all_commands() -> list[Command]:
    """The commands of :data:`COMMAND_MODULES`, in order."""
    commands: list[Command] = []
    for name in COMMAND_MODULES:
        commands.extend(importlib.import_module(name).COMMANDS)
    return commands


def chosen_command(argv: Sequence[str], commands: Sequence[Command]) -> str | None:
    """The name of the command ``argv`` runs (its leading words), or None (``--help``, a group, a typo)."""
    names = {cmd.name for cmd in commands}
    words: list[str] = []
    for arg in argv:
        if arg.startswith("-"):
            break
        words.append(arg)
        if " ".join(words) in names:
            return " ".join(words)
    return None


def build_parser(
    commands: Sequence[Command] | None = None, argv: Sequence[str] | None = None
) -> argparse.ArgumentParser:
    """The argparse parser of all commands (nested names become sub-parsers).

    Parameters
    ----------
    commands : sequence of Command, optional
        Default: :func:`all_commands`.
    argv : sequence of str, optional
        The arguments to be parsed: only the command they name gets its options (its
        ``add_arguments`` runs, with whatever it imports); the others are listed with their help
        line.  So ``pitchbot --help`` and ``pitchbot simulate --help`` import no numpy.  Default:
        every command gets its options.
    """
    from pitchbot import __version__

    parser = Parser(
        prog="pitchbot",
        formatter_class=_Formatter,
        description="Simulate, search and plan throws of the one-joint pitching robot of Mori, Ueda and "
        "Ogasawara.\nRun `pitchbot COMMAND --help` for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"pitchbot {__version__}")
    top = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    groups: dict[tuple[str, ...], Any] = {(): top}
    commands = all_commands() if commands is None else commands
    only = None if argv is None else chosen_command(argv, commands)
    for cmd in commands:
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
        if argv is None or cmd.name == only:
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
    """Run the CLI; returns the exit code.

    0 ok; 1 planned nothing (an unreachable target); 2 bad input or usage (one line on
    stderr naming the bad value and what is allowed); 3 a fault that is not the input: out
    of memory, a full disk, or an internal error (one line; ``PITCHBOT_TRACEBACK=1`` shows
    the traceback of an internal error); 130 interrupted.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments after the program name (default: ``sys.argv[1:]``).
    """
    try:
        argv = sys.argv[1:] if argv is None else list(argv)
        parser = build_parser(argv=argv)  # only the chosen command's options (and imports)
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, --version, usage errors: argparse has printed them
            code = exc.code
            return code if isinstance(code, int) else (0 if code is None else 2)
        try:
            with _cluster(args):
                return int(args._run(args) or 0)
        except (ParameterError, OSError, tomllib.TOMLDecodeError, csv.Error, UnicodeDecodeError) as exc:
            if isinstance(exc, BrokenPipeError):
                return _broken_pipe()
            prefix = f"pitchbot {args._name}: error: "
            if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
                text = (
                    f"the disk is full ({_one_line(exc)}); finished work is kept; free space and run the "
                    "same command again (search and reproduce resume)"
                )
                print(prefix + fit_line(text, MAX_ERROR_LINE - len(prefix)), file=sys.stderr)
                return INTERNAL_ERROR
            print(prefix + fit_line(_one_line(exc), MAX_ERROR_LINE - len(prefix)), file=sys.stderr)
            return 2
        except MemoryError:
            print(
                f"pitchbot {args._name}: error: out of memory; allowed: smaller work (see the --max-* "
                "options of the command)",
                file=sys.stderr,
            )
            return INTERNAL_ERROR
        except Exception as exc:  # a bug, not the user's input: one line, and the traceback on request
            if type(exc).__name__ == "ClusterError" and type(exc).__module__ == "pitchbot.search.cluster":
                # a chunk that failed on a Dask cluster even after its retries
                prefix = f"pitchbot {args._name}: error: "
                print(prefix + fit_line(_one_line(exc), MAX_ERROR_LINE - len(prefix)), file=sys.stderr)
                return 1
            if os.environ.get("PITCHBOT_TRACEBACK"):
                raise
            prefix = f"pitchbot {args._name}: internal error (a bug, please report it): "
            text = f"{type(exc).__name__}: {_one_line(exc)}; PITCHBOT_TRACEBACK=1 shows the traceback"
            print(prefix + fit_line(text, MAX_ERROR_LINE - len(prefix)), file=sys.stderr)
            return INTERNAL_ERROR
    except KeyboardInterrupt:  # at any point: parser set-up, imports, numba's cache, the work
        print("pitchbot: interrupted", file=sys.stderr)
        return 130


def _cluster(args: argparse.Namespace) -> Any:
    """The Dask cluster of ``--scheduler``/``--workers`` for the command's searches (opened on first use)."""
    import contextlib

    if not hasattr(args, "scheduler"):
        return contextlib.nullcontext()
    from pitchbot.cli.common import cluster_from_args
    from pitchbot.search.cluster import use_cluster

    return use_cluster(cluster_from_args(args))


def _broken_pipe() -> int:
    # stdout was closed early (e.g. `| head`): silence the flush at exit
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
