"""What every command shares: :class:`Command`, the robot options, JSON output, output paths, CSV input."""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from pitchbot.params import PARAM_DOCS, PLANES, ParameterError
from pitchbot.text import format_arc
from pitchbot.validate import Range

#: Limits of the cluster options (stated in --help).
WORKERS = Range(1, 4096, "workers", integer=True)
#: Limits of the torque-family options (stated in --help).
N_BASIS = Range(1, 32, "basis functions", integer=True)
TAU_MAX = Range(0.0, 1e4, "N m", lo_open=True)
SPLINE_BOUND_RANGE = Range(0.0, 100.0, "weight units", lo_open=True)
TAU_RATE_MAX = Range(0.0, 1e7, "N m/s", lo_open=True)
SCHEDULER_TIMEOUT = Range(0.1, 3600.0, "s")

if TYPE_CHECKING:
    import numpy as np

    from pitchbot.params import RobotParams

__all__ = [
    "MAX_ERROR_LINE",
    "NUMBER_LIKE",
    "Command",
    "Parser",
    "add_cluster_options",
    "add_family_options",
    "add_robot_name_option",
    "family_from_args",
    "add_robot_options",
    "add_recontact_option",
    "add_batch_engine_option",
    "check_output_path",
    "cluster_from_args",
    "fit_line",
    "format_arc",
    "print_json",
    "read_weights_csv",
    "robot_from_args",
    "to_json",
]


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


NUMBER_LIKE = re.compile(r"^-(?:\.?\d|inf(?:inity)?$|nan$)", re.IGNORECASE)
"""What argparse must read as a value, not an option: anything a user types that starts like a
negative number (``-1e-3``, ``-.5``, ``-inf``, ``-1:1``, ``-50:50:50*4``, ``-0.4,0.3``)."""


MAX_ERROR_LINE = 200
"""Longest error line (characters) that pitchbot prints; longer bad values are cut (:func:`fit_line`)."""

# a quoted value (a repr): the quotes not inside a word, so that "the file's" is no quote
_QUOTED = re.compile(r"(?<!\w)(?:'(?:[^'\\]|\\.)*'|\"(?:[^\"\\]|\\.)*\")(?!\w)")


def fit_line(text: str, limit: int = MAX_ERROR_LINE) -> str:
    """``text`` as one line of at most ``limit`` characters, long quoted values cut in the middle.

    Whitespace runs become one space.  While the line is too long, the longest quoted value
    (a ``repr`` such as ``'0.1x...'``) keeps its first third and last two thirds around ``...`` and
    gets its length, e.g. ``'aaaaaaaaaaaa...aaaa' (5000 characters)``; what names the option
    and what is allowed stays.  If that is not enough, the middle of the line is cut.

    Parameters
    ----------
    text : str
    limit : int
        Characters, at least 40.
    """
    line = " ".join(str(text).split())
    for _ in range(20):
        if len(line) <= limit:
            return line
        spans = [m for m in _QUOTED.finditer(line) if m.end() - m.start() > 24]
        if not spans:
            break
        m = max(spans, key=lambda m: m.end() - m.start())
        value = m.group()
        q, inner = value[0], value[1:-1]
        note = f" ({len(inner)} characters)"
        keep = max(16, len(value) - (len(line) - limit) - len(note) - 5)  # 5: quotes and "..."
        head, tail = inner[: keep // 3], inner[len(inner) - (keep - keep // 3) :]  # paths: the name
        cut = f"{q}{head}...{tail}{q}{note}"
        if len(cut) >= len(value):
            break
        line = line[: m.start()] + cut + line[m.end() :]
    if len(line) <= limit:
        return line
    tail = min(80, limit // 2)
    return line[: limit - tail - 3] + "..." + line[-tail:]


class Parser(argparse.ArgumentParser):
    """The parser of every pitchbot command: values starting like negative numbers are values.

    argparse's own test (``-1``, ``-1.5``) misses exponents (``-1e-3``), ``-inf`` and ranges such
    as ``-1:1``, and takes them for options ("unrecognized arguments").  This parser and its
    sub-parsers use :data:`NUMBER_LIKE` instead (no pitchbot option looks like a number).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._set_number_matcher(self)

    def add_argument_group(self, *args: Any, **kwargs: Any) -> Any:
        group = super().add_argument_group(*args, **kwargs)
        self._set_number_matcher(group)
        return group

    def add_mutually_exclusive_group(self, *args: Any, **kwargs: Any) -> Any:
        group = super().add_mutually_exclusive_group(*args, **kwargs)
        self._set_number_matcher(group)
        return group

    def error(self, message: str) -> NoReturn:
        """One error line of at most :data:`MAX_ERROR_LINE` characters (no usage block); exit 2."""
        prefix = f"{self.prog}: error: "
        hint = f" (see {self.prog} --help)"
        self.exit(2, prefix + fit_line(message, MAX_ERROR_LINE - len(prefix) - len(hint)) + hint + "\n")

    @staticmethod
    def _set_number_matcher(container: Any) -> None:
        # argparse (3.11-3.14) reads this private attribute in _parse_optional and _add_action
        container._negative_number_matcher = NUMBER_LIKE
        for group in getattr(container, "_action_groups", ()):
            group._negative_number_matcher = NUMBER_LIKE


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
    from pitchbot.params import PARAM_RANGES

    return ", ".join(
        f"{name} [{doc.unit}] {PARAM_RANGES[name].bounds if name in PARAM_RANGES else 'true/false'}"
        for name, doc in PARAM_DOCS.items()
    )


def add_robot_options(parser: argparse.ArgumentParser, plane: bool = True, friction: bool = False) -> None:
    """Add ``--plane``, ``--robot NAME``, ``--config FILE`` and ``--set NAME=VALUE`` to a command.

    Read them back with :func:`robot_from_args`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    plane : bool
        Also add ``--plane`` (the result is ``args.plane``).
    friction : bool
        Also add ``--mu`` and ``--mu-static`` (applied after ``--set``).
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
    add_robot_name_option(group)
    group.add_argument(
        "--config",
        metavar="FILE",
        default=None,
        help="TOML file of robot parameters by canonical name, at top level or under [robot] "
        "(the output of `pitchbot params` is one), applied after --robot; values in SI units "
        "(default: the built-in robot)",
    )
    group.add_argument(
        "--set",
        dest="assignments",
        metavar="NAME=VALUE",
        action="append",
        default=[],
        help="set one parameter, after --config; repeatable. Numbers may be written as expressions "
        "(-pi/2, (1+2)/4, 2*pi/3, 1e-3; mu also inf), lists as 0.2,0.4 (1 to 32 values), booleans as "
        "true/false. Names [allowed range and unit] (`pitchbot params` lists them too): " + _param_list(),
    )
    if friction:
        add_friction_options(group)


def add_friction_options(group: Any) -> None:
    """Add ``--mu`` and ``--mu-static`` to a parser or argument group.

    Read them back with :func:`friction_assignments` (``--set`` style pairs, applied last).
    """
    group.add_argument(
        "--mu",
        metavar="MU",
        default=None,
        help="kinetic Coulomb friction coefficient between link and disk [-], after --set: a finite "
        "value simulates the disk sliding when rolling needs more friction than it has; inf is "
        "the paper's disk that never slides (default: the robot's mu, inf unless set)",
    )
    group.add_argument(
        "--mu-static",
        metavar="MU_S",
        default=None,
        help="static friction coefficient [-], >= mu: rolling turns to sliding when the friction "
        "it needs exceeds MU_S times the normal force (default: equal to mu)",
    )


def add_no_slip_option(group: Any) -> None:
    """Add ``--no-slip`` (``args.no_slip``; the library's ``allow_slip`` is its negation, default True)."""
    group.add_argument(
        "--no-slip",
        action="store_true",
        help="with a finite --mu, accept only throws whose disk does not slide before the last 1 ms "
        "before release (default: sliding throws are simulated and accepted)",
    )


def friction_assignments(args: argparse.Namespace) -> list[str]:
    """``NAME=VALUE`` assignments of ``--mu`` / ``--mu-static`` (those given), to apply after ``--set``."""
    pairs = (("mu", getattr(args, "mu", None)), ("mu_static", getattr(args, "mu_static", None)))
    return [f"{name}={value}" for name, value in pairs if value is not None]


def add_robot_name_option(group: Any) -> None:
    """Add ``--robot NAME`` (a shipped preset, :mod:`pitchbot.presets`; the result is ``args.robot``)."""
    from pitchbot.presets import preset_names

    group.add_argument(
        "--robot",
        metavar="NAME",
        default=None,
        help="start from a named robot shipped with pitchbot: "
        + ", ".join(preset_names())
        + " (`pitchbot params --list-robots` says what each reaches and the friction it needs); "
        "then --config, then --set, then --mu apply, later wins (default: the built-in robot)",
    )


def add_recontact_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--on-recontact continue|flag`` (the result is ``args.on_recontact``)."""
    parser.add_argument(
        "--on-recontact",
        choices=("continue", "flag"),
        default="continue",
        help="when the link meets the disk again after a release, or the freed link moves into the "
        "disk where the normal force reached zero (no clean release): continue the throw through a "
        "plastic impact (no rebound along the normal, sticking along the tangent: rolling resumes) "
        "into contact and on to the next release, the mode sequence showing a flight segment for "
        "each; or flag it (a re-contact is reported, a disk that does not separate ends the throw "
        "as no-clean-release) (default: %(default)s)",
    )


def add_batch_engine_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--batch-engine auto|lockstep|shared|scalar`` (the result is ``args.batch_engine``)."""
    parser.add_argument(
        "--batch-engine",
        choices=("auto", "lockstep", "shared", "scalar"),
        default="auto",
        help="how a batch of throws is integrated: lockstep (throws that take the same step at the same "
        "time are stepped together, the scalar path finishing each throw from its first event; the "
        "scalar numbers bit for bit), shared (the same, kept for scripts that name it), scalar (one "
        "throw after another), auto (lockstep for batches of 512 throws or more, else scalar) "
        "(default: %(default)s)",
    )


def robot_from_args(args: argparse.Namespace) -> RobotParams:
    """The :class:`~pitchbot.params.RobotParams` given by ``--robot``, ``--config`` and ``--set``.

    Raises
    ------
    ParameterError
        Unknown name, bad value, unreadable or malformed config file.
    """
    from pitchbot.params import load_params

    # defaults follow the plane: the vertical plane starts from the vertical
    # defaults (pitchbot.params.default_params), then --robot, then --config, then --set,
    # then --mu / --mu-static
    return load_params(
        getattr(args, "config", None),
        [*getattr(args, "assignments", ()), *friction_assignments(args)],
        plane=getattr(args, "plane", None) or "horizontal",
        robot=getattr(args, "robot", None),
    )


def add_family_options(parser: argparse.ArgumentParser, free: bool = True, limits: bool = True) -> None:
    """Add ``--family``, ``--n-basis`` (and ``--free-centers``, ``--free-widths``, ``--tau-max``,
    ``--tau-rate-max`` if asked).  Read them back with :func:`family_from_args`."""
    g = parser.add_argument_group("torque family (beyond the paper; pitchbot.families)")
    g.add_argument(
        "--family",
        choices=("rbf", "spline"),
        default=None,
        help="torque family: rbf (the paper's Gaussians, tau = torque_gain sum w_i exp(-(t - c_i)^2 / "
        "(2 sigma_i^2))) or spline (a clamped cubic B-spline of N coefficients on uniform knots over "
        "[0, t_end], tau = torque_gain sum c_i B_i(t), c_1 >= 0) (default: the robot's, "
        "torque_family, rbf)",
    )
    g.add_argument(
        "--n-basis",
        type=N_BASIS.arg(),
        default=None,
        metavar="N",
        help="number of basis functions (weights): rbf 1 to 32 (other than the robot's count: centres "
        "(i+1) t_end/(N+3) s, widths 0.56 t_end/(N+3) s), spline 4 to 32 (default: rbf the robot's 4, "
        "spline 8)",
    )
    g.add_argument(
        "--spline-bound",
        type=SPLINE_BOUND_RANGE.arg(),
        default=None,
        metavar="B",
        help="spline: bound on the coefficients (weight units, N m per torque_gain): c_1 in [0, B], "
        "c_2..c_N in [-B, B], > 0 and <= 100 (default: 2; a spline of few coefficients may need more to "
        "make the paper's short pulses)",
    )
    if free:
        g.add_argument(
            "--free-centers",
            action="store_true",
            help="rbf: the centres c_i [s] join the planned parameters, each within 0 .. t_end "
            "(default: fixed)",
        )
        g.add_argument(
            "--free-widths",
            action="store_true",
            help="rbf: the widths sigma_i [s] join the planned parameters, each within 0.02 .. 0.3 t_end "
            "(default: fixed)",
        )
    if limits:
        g.add_argument(
            "--tau-max",
            type=TAU_MAX.arg(),
            default=None,
            metavar="NM",
            help="limit on the peak |tau| of the command over [0, t_end] [N m], > 0 and <= 1e4, a "
            "constraint of the planners (commands above it are rejected, never clipped) (default: none)",
        )
        g.add_argument(
            "--tau-rate-max",
            type=TAU_RATE_MAX.arg(),
            default=None,
            metavar="NM_S",
            help="limit on the peak |dtau/dt| over [0, t_end] [N m/s], > 0 and <= 1e7 (the switch-on/off "
            "steps at 0 and t_end not counted), a constraint like --tau-max (default: none)",
        )


def family_from_args(args: argparse.Namespace, params: RobotParams) -> tuple[Any, Any, RobotParams]:
    """(family, limits, robot) from the options of :func:`add_family_options`.

    The robot is ``params`` with the family's basis (``torque_family``, ``spline_n``, and the rbf
    layout); without any family option, the robot's own family (weights only).

    Raises
    ------
    ParameterError
        A family option that does not fit (free centres with the spline, N out of range).
    """
    from pitchbot.families import Limits, family_from_options, family_of

    name = getattr(args, "family", None)
    n = getattr(args, "n_basis", None)
    fc = bool(getattr(args, "free_centers", False))
    fw = bool(getattr(args, "free_widths", False))
    sb = getattr(args, "spline_bound", None)
    limits = Limits(getattr(args, "tau_max", None), getattr(args, "tau_rate_max", None))
    if name is None and n is None and not fc and not fw and sb is None:
        fam = family_of(params)
    else:
        fam = family_from_options(name or params.torque_family, n, fc, fw, params, sb)
    return fam, limits, fam.robot0


_SCHEDULER_HELP = (
    "run the searches as Dask tasks: 'local' starts a cluster of --workers processes on this machine "
    "(127.0.0.1), stopped at the end; tcp://HOST:PORT uses a running scheduler (`dask scheduler` prints "
    "its address; dask-jobqueue and dask-kubernetes clusters have one too); each worker needs the same "
    "pitchbot installed. The atlas is the same on every back end. Default: in this process, no Dask"
)


def add_cluster_options(parser: argparse.ArgumentParser, parts: bool = False) -> None:
    """Add ``--scheduler``, ``--workers``, ``--scheduler-timeout`` (and ``--parts`` if asked).

    Parameters
    ----------
    parser : argparse.ArgumentParser
    parts : bool
        Also add ``--parts URL`` (where the part files live; the ``search`` command).
    """
    g = parser.add_argument_group("cluster (optional: Dask distributed, `pip install 'pitchbot[dask]'`)")
    g.add_argument("--scheduler", metavar="local|tcp://HOST:PORT", default=None, help=_SCHEDULER_HELP)
    g.add_argument(
        "--workers",
        type=WORKERS.arg(),
        metavar="N",
        default=None,
        help="worker processes of the local cluster, 1 to 4096; alone it means --scheduler local (default: "
        "one per core; each chunk then runs on cores/N numba threads)",
    )
    g.add_argument(
        "--scheduler-timeout",
        type=SCHEDULER_TIMEOUT.arg(),
        metavar="S",
        default=10.0,
        help="seconds to wait for the scheduler to answer before giving up, 0.1 to 3600 (default: "
        "%(default)s)",
    )
    if parts:
        g.add_argument(
            "--parts",
            metavar="DIR|URL",
            default=None,
            help="where the finished chunks live until the atlas is complete: a folder every worker can "
            "reach (shared filesystem) or an fsspec URL such as s3://bucket/run.parts (needs s3fs on the "
            "client and the workers) (default: FILE.parts/ next to --out)",
        )


def cluster_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~pitchbot.search.cluster.ClusterSpec` of the cluster options (None: in-process).

    Raises
    ------
    ParameterError
        A malformed address, ``--workers`` with an address, a bad number.
    """
    if getattr(args, "scheduler", None) is None and getattr(args, "workers", None) is None:
        return None
    from pitchbot.search.cluster import parse_cluster

    return parse_cluster(args.scheduler, args.workers, args.scheduler_timeout)


def _json_safe(value: Any) -> Any:
    """Strict JSON values: NaN becomes null (JSON has no NaN), +-inf the strings "inf", "-inf"."""
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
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
    """Strict JSON text of ``obj``; NaN becomes null, +-inf the strings "inf", "-inf"."""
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
        from pitchbot.outputs import check_output_file

        check_output_file(p, what)  # names a file in the way, if there is one
        raise ParameterError(
            f"{what} {path!r}: folder {str(parent)!r} does not exist; allowed: a path "
            "in an existing, writable folder"
        )
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ParameterError(f"{what} {path!r} is not writable; allowed: a path in a writable folder")
    return p


def read_weights_csv(path: str, n_weights: int, max_rows: int | None = None) -> np.ndarray:
    """Weight vectors from a CSV file, one throw per row.

    Blank lines and lines starting with ``#`` are ignored; the first other
    line may be a header of names (``w1,w2,...``: no cell is a number).

    Parameters
    ----------
    path : str
    n_weights : int
        Weights per row (``RobotParams.n_weights``).
    max_rows : int, optional
        Refuse files with more weight rows (the message names ``--max-throws``).

    Returns
    -------
    numpy.ndarray, shape (N, n_weights)

    Raises
    ------
    ParameterError
        Unreadable file, no rows, or a bad row; the message gives the file's
        line number, the bad value and what is allowed.
    """

    from pitchbot.validate import check_budget

    if max_rows is not None:
        try:
            size = os.path.getsize(path)
        except OSError:
            size = 0
        # a cheap bound before reading: a sane row has at most 40 bytes a weight
        check_budget(f"weights file {path!r}", size, 40 * n_weights * max_rows, "--max-throws",
                     f"bytes (at most {40 * n_weights} bytes a row)")  # fmt: skip
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:  # Excel's "CSV UTF-8" starts with a BOM
            text = fh.read()
    except OSError as exc:
        raise ParameterError(
            f"cannot read weights file {path!r}: {exc.strerror or exc}; allowed: a readable CSV file"
        ) from None
    except UnicodeDecodeError:
        raise ParameterError(
            f"--weights-file {path!r} is not UTF-8 text; allowed: a CSV text file in UTF-8"
        ) from None
    fast = _read_weights_fast(text, n_weights)
    if fast is None:
        return _read_weights_checked(text, path, n_weights, max_rows)
    if max_rows is not None:
        check_budget(f"weights file {path!r}", len(fast), max_rows, "--max-throws", "throws")
    return fast


def _read_weights_fast(text: str, n_weights: int) -> np.ndarray | None:
    """The weights of a plain file (no quotes, every row right) in a few numpy calls, or None.

    None means "not sure": the row-by-row reader then reads the file again and
    names the bad line.  A finite number numpy's text parser reads is the double
    Python's ``float`` reads (both round correctly); what numpy does not read
    (underscores, non-ASCII digits) or reads as non-finite goes row by row.
    """
    import numpy as np

    if '"' in text:
        return None
    kept = [s for s in map(str.strip, text.splitlines()) if s and s[0] != "#" and s.strip(", \t")]
    if not kept:
        return None
    first = [c.strip() for c in kept[0].split(",")]
    numeric = []
    for cell in first:
        try:
            float(cell)
            numeric.append(True)
        except ValueError:
            numeric.append(False)
    if not any(numeric):  # a header row
        if len(first) != n_weights:
            return None
        kept = kept[1:]
        if not kept:
            return None
    elif not all(numeric):
        return None
    commas = n_weights - 1
    if any(line.count(",") != commas for line in kept):
        return None
    import warnings

    with warnings.catch_warnings():  # numpy < 2 warns (and stops) at a cell it cannot read
        warnings.simplefilter("error")
        try:
            W = np.fromstring(",".join(kept), dtype=np.float64, sep=",")
        except (ValueError, DeprecationWarning):
            return None
    if W.size != len(kept) * n_weights:
        return None
    W = W.reshape(len(kept), n_weights)
    from pitchbot.validate import WEIGHT_RANGE

    if not np.isfinite(W).all() or np.abs(W).max() > WEIGHT_RANGE.hi:  # the checked reader names the cell
        return None
    return W


def _read_weights_checked(text: str, path: str, n_weights: int, max_rows: int | None = None) -> np.ndarray:
    """Row by row with the csv module: the same result, and a message naming any bad line."""
    import numpy as np

    from pitchbot.validate import WEIGHT_RANGE, check_budget, normalize_number_text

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
                    values.append(float(normalize_number_text(cell)))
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
                WEIGHT_RANGE.check(f"{where}: w{k + 1}", x)
            rows.append(values)
            if max_rows is not None and len(rows) > max_rows:
                check_budget(f"weights file {path!r}", len(rows), max_rows, "--max-throws", "throws")
    except csv.Error as exc:
        raise ParameterError(f"weights file {path!r} row {reader.line_num}: bad CSV ({exc})") from None
    if not rows:
        raise ParameterError(
            f"weights file {path!r} has no weight rows; allowed: one row of {n_weights} numbers per throw"
        )
    return np.array(rows, dtype=np.float64)
