"""One validation layer for every number that enters pitchbot from outside.

Command-line options, ``--set`` values, TOML config files, CSV weight files,
JSON throw files, atlas metadata and video headers all pass through the
helpers of this module, so that a bad number always ends as one
:class:`ParameterError` whose message names the value and says what is
allowed, never as a traceback, a NaN or a runaway allocation.

- :func:`evaluate`: a number or a small arithmetic expression (``-pi/2``,
  ``(1+2)/4``, ``2*pi/3``, ``1e-3``) without ``eval``; it can raise nothing but
  :class:`ParameterError`.
- :class:`Range`: a documented interval (with unit) that checks a value and
  describes itself for ``--help`` (``Range.text``); :meth:`Range.arg` makes an
  argparse ``type=`` from it.
- :func:`check_seed`: a seed for numpy's generators (0 .. 2**63 - 1).
- :func:`check_budget`: refuse work above a limit, naming the estimate and the
  option that lifts the limit.
"""

from __future__ import annotations

import argparse
import ast
import math
import operator
import unicodedata
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = [
    "MAX_SEED",
    "MAX_TEXT",
    "ParameterError",
    "Range",
    "WEIGHT_RANGE",
    "check_budget",
    "check_seed",
    "check_target",
    "evaluate",
    "normalize_number_text",
    "seed_arg",
    "show",
]

#: Longest number or expression accepted (characters).
MAX_TEXT = 200
#: Largest seed accepted (numpy accepts any non-negative integer; we keep to 63 bits).
MAX_SEED = 2**63 - 1


class ParameterError(ValueError):
    """Bad input given by a user: the message names the value and what is allowed."""


def show(value: Any, limit: int = 60) -> str:
    """``repr(value)``, a long one cut to about ``limit`` characters around ``...`` with its length.

    The form is that of :func:`pitchbot.cli.common.fit_line`: ``'777xx...xxx' (5003 characters)``
    (a string's length counts its characters, without the quotes).
    """
    text = repr(value)
    if len(text) <= limit:
        return text
    n = len(value) if isinstance(value, str) else len(text)
    head = max(4, (limit - 3) // 3)
    tail = max(4, limit - 3 - head)
    return f"{text[:head]}...{text[-tail:]} ({n} characters)"


# ----------------------------------------------------------------------------- expressions
_NAMES = {"pi": math.pi, "tau": math.tau, "e": math.e, "inf": math.inf, "infinity": math.inf}
_BINARY: dict[type, Callable[[float, float], float]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
EXPRESSION_HELP = "a number or an expression of numbers, pi, + - * / ** and parentheses (e.g. -pi/2, (1+2)/4)"


class _Refused(Exception):
    """Internal: the expression uses something not allowed (message says what)."""


def _eval_node(node: ast.AST, depth: int = 0) -> float:
    if depth > 50:
        raise _Refused("nested too deeply")
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _Refused(f"{value!r} is not a number")
        try:
            return float(value)
        except OverflowError:
            raise _Refused("a number too large for a float") from None
    if isinstance(node, ast.Name):
        key = node.id.lower()
        if key not in _NAMES:
            raise _Refused(f"unknown name {node.id!r}")
        return _NAMES[key]
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        x = _eval_node(node.operand, depth + 1)
        return -x if isinstance(node.op, ast.USub) else x
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        a = _eval_node(node.left, depth + 1)
        b = _eval_node(node.right, depth + 1)
        try:
            out = _BINARY[type(node.op)](a, b)
        except ZeroDivisionError:
            raise _Refused("it divides by zero") from None
        except OverflowError:
            raise _Refused("the result is too large for a float") from None
        if isinstance(out, complex):
            raise _Refused("the result is not a real number")
        return float(out)
    raise _Refused("only numbers, pi, tau, e, inf, + - * / ** and parentheses are allowed")


def normalize_number_text(text: str) -> str:
    """``text`` with Unicode digits, full-width forms and the minus sign U+2212 made ASCII."""
    if text.isascii():
        return text
    return unicodedata.normalize("NFKC", text).replace("\u2212", "-").replace("\u066b", ".")


def evaluate(text: Any, name: str = "value", allow_inf: bool = False, allowed: str | None = None) -> float:
    """The number written in ``text``: a float literal or a small arithmetic expression.

    Accepts what :func:`float` accepts and expressions of numbers, ``pi``,
    ``tau``, ``e``, ``inf``, unary ``+``/``-``, ``+ - * / **`` and parentheses,
    e.g. ``-pi/2``, ``(1+2)/4``, ``2*pi/3``. No names, calls or attributes are
    evaluated (no :func:`eval`).

    Parameters
    ----------
    text : str (or a number, returned as a float after the same checks)
    name : str
        What the value is, for the message (e.g. ``"theta0"`` or ``"--fps"``).
    allow_inf : bool
        Accept +-inf (NaN is never accepted).
    allowed : str, optional
        What is allowed, for the message (default: a description of the syntax).

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        For anything that is not a finite (or, with ``allow_inf``, infinite) real
        number; the message names ``name``, the text and what is allowed.
    """
    if allowed is None:
        allowed = EXPRESSION_HELP + ("" if not allow_inf else ", or inf")
    if isinstance(text, bool):
        raise ParameterError(f"{name} = {show(text)} is not a number; allowed: {allowed}")
    if isinstance(text, (int, float)):
        try:
            value = float(text)
        except OverflowError:
            raise ParameterError(
                f"{name} = {show(text)} is too large for a float; allowed: {allowed}"
            ) from None
    elif isinstance(text, str):
        s = text.strip()
        if len(s) > MAX_TEXT:
            raise ParameterError(
                f"{name} = {show(text)} is longer than {MAX_TEXT} characters; allowed: {allowed}"
            )
        if not s:
            raise ParameterError(f"{name} is empty; allowed: {allowed}")
        s = normalize_number_text(s)
        try:
            value = float(s)
        except ValueError:
            try:
                with warnings.catch_warnings():  # e.g. SyntaxWarning "invalid decimal literal"
                    warnings.simplefilter("ignore")
                    tree = ast.parse(s, mode="eval")
                value = _eval_node(tree.body)
            except _Refused as exc:
                raise ParameterError(
                    f"{name} = {show(text)} is not a number ({exc}); allowed: {allowed}"
                ) from None
            except (SyntaxError, ValueError, TypeError, RecursionError, MemoryError, OverflowError):
                raise ParameterError(f"{name} = {show(text)} is not a number; allowed: {allowed}") from None
    else:
        raise ParameterError(f"{name} = {show(text)} is not a number; allowed: {allowed}")
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        what = "NaN (not a finite number)" if math.isnan(value) else "not finite"
        raise ParameterError(f"{name} = {show(text)} is {what}; allowed: {allowed}")
    return value


# ----------------------------------------------------------------------------- ranges
def _g(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x != 0 and (abs(x) >= 1e5 or abs(x) < 1e-3):
        return f"{x:.3g}"
    return f"{x:.6g}"


@dataclass(frozen=True)
class Range:
    """A documented interval of allowed values.

    Parameters
    ----------
    lo, hi : float or None
        Bounds (None: unbounded on that side).
    unit : str
        Unit shown with the bounds (e.g. ``"m"``, ``"frames/s"``).
    lo_open, hi_open : bool
        Exclude the bound itself (``0 < x`` rather than ``0 <= x``).
    integer : bool
        Only integers.
    allow_inf : bool
        Also accept +inf (e.g. ``mu = inf``: no slip check).
    """

    lo: float | None = None
    hi: float | None = None
    unit: str = ""
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    allow_inf: bool = False

    def _fmt(self, x: float) -> str:
        return f"{int(x):,}" if self.integer and math.isfinite(x) else _g(x)

    @property
    def text(self) -> str:
        """The range in words, e.g. ``"0 < x <= 10 s"`` -> ``"> 0 and <= 10 s"``."""
        _g = self._fmt  # noqa: N806
        kind = "an integer" if self.integer else "a number"
        unit = f" {self.unit}" if self.unit else ""
        if self.lo is not None and self.hi is not None:
            if not self.lo_open and not self.hi_open:
                body = f"{kind} from {_g(self.lo)} to {_g(self.hi)}{unit}"
            else:
                lo = ">" if self.lo_open else ">="
                hi = "<" if self.hi_open else "<="
                body = f"{kind} {lo} {_g(self.lo)} and {hi} {_g(self.hi)}{unit}"
        elif self.lo is not None:
            body = f"{kind} {'>' if self.lo_open else '>='} {_g(self.lo)}{unit}"
        elif self.hi is not None:
            body = f"{kind} {'<' if self.hi_open else '<='} {_g(self.hi)}{unit}"
        else:
            body = f"{'an integer' if self.integer else 'a finite number'}{unit}"
        return body + (", or inf" if self.allow_inf else "")

    @property
    def bounds(self) -> str:
        """Compact bounds without the unit, e.g. ``"0..10"``, ``">0..<10"``, ``"0..100 or inf"``."""
        _g = self._fmt  # noqa: N806
        lo = "" if self.lo is None else (">" if self.lo_open else "") + _g(self.lo)
        hi = "" if self.hi is None else ("<" if self.hi_open else "") + _g(self.hi)
        return f"{lo}..{hi}" + (" or inf" if self.allow_inf else "")

    @property
    def short(self) -> str:
        """Compact form for lists, e.g. ``"0..10 s"`` or ``">0..10 s"``."""
        return self.bounds + (f" {self.unit}" if self.unit else "")

    def check(self, name: str, value: Any) -> Any:
        """``value`` as a float (int if ``integer``) inside the range, else ParameterError.

        Strings are read with :func:`evaluate` (so ``"pi/4"`` and ``"-1e-3"`` work).
        """
        if self.integer:
            x = _to_int(name, value, self.text)
        else:
            x = evaluate(value, name, allow_inf=self.allow_inf, allowed=self.text)
            if math.isinf(x) and x > 0 and self.allow_inf:
                return x
        ok = True
        if self.lo is not None:
            ok = x > self.lo if self.lo_open else x >= self.lo
        if ok and self.hi is not None:
            ok = x < self.hi if self.hi_open else x <= self.hi
        if not ok:
            raise ParameterError(f"{name} = {show(value)} is out of range; allowed: {self.text}")
        return x

    def arg(self, name: str = "value") -> Callable[[str], Any]:
        """An argparse ``type=`` that checks the range (errors become one usage line)."""

        def parse(text: str) -> Any:
            try:
                return self.check("", text)
            except ParameterError as exc:
                raise argparse.ArgumentTypeError(str(exc).lstrip(" =")) from None

        parse.__name__ = "integer" if self.integer else "number"
        return parse


def _to_int(name: str, value: Any, allowed: str) -> int:
    if isinstance(value, bool):
        raise ParameterError(f"{name} = {show(value)} is not an integer; allowed: {allowed}")
    if isinstance(value, int):
        return value
    if isinstance(value, str):
        s = value.strip().replace("_", "")
        if len(s) <= 30:
            try:
                return int(s)
            except ValueError:
                pass
    try:
        x = evaluate(value, name, allowed=allowed)
    except ParameterError:
        raise ParameterError(f"{name} = {show(value)} is not an integer; allowed: {allowed}") from None
    if not x.is_integer():
        raise ParameterError(f"{name} = {show(value)} is not an integer; allowed: {allowed}")
    return int(x)


#: Torque weights (dimensionless): wide enough for any real use, small enough that the engine copes.
WEIGHT_RANGE = Range(-1000.0, 1000.0, "(dimensionless)")
#: Release speed of a target or atlas query, m/s.
SPEED_RANGE = Range(0.0, 100.0, "m/s", lo_open=True)
#: Release direction of a target, deg (wrapped into [0, 360) where used).
DIRECTION_RANGE = Range(-360.0, 720.0, "deg")
#: Release spin of a target, deg/s (clockwise positive).
SPIN_RANGE = Range(-1e6, 1e6, "deg/s")
#: Seeds of random generators.
SEED_RANGE = Range(0, MAX_SEED, integer=True)


def check_target(text: str, option: str) -> tuple[float, float, float]:
    """``V,D,OMEGA`` (m/s, deg, deg/s clockwise) from text, each in its documented range."""
    parts = [p for p in str(text).replace(" ", "").split(",") if p]
    allowed = (
        f"V,D,OMEGA with v {SPEED_RANGE.short}, d_b {DIRECTION_RANGE.short}, omega {SPIN_RANGE.short} "
        "(clockwise), e.g. 1.23,195.0,868.4"
    )
    if len(parts) != 3:
        raise ParameterError(f"{option} {show(text)} has {len(parts)} values; allowed: {allowed}")
    out = []
    for part, rng, what in zip(parts, (SPEED_RANGE, DIRECTION_RANGE, SPIN_RANGE), "VDW", strict=True):
        try:
            out.append(float(rng.check(option, part)))
        except ParameterError:
            label = {"V": "v", "D": "d_b", "W": "omega"}[what]
            raise ParameterError(f"{option} {show(text)}: {label} = {part!r}; allowed: {allowed}") from None
    return out[0], out[1], out[2]


def check_seed(value: Any, name: str = "--seed") -> int:
    """A seed for :func:`numpy.random.default_rng`: an integer from 0 to 2**63 - 1."""
    return int(SEED_RANGE.check(name, value))


def seed_arg() -> Callable[[str], int]:
    """argparse ``type=`` for ``--seed`` (0 .. 2**63 - 1)."""
    return SEED_RANGE.arg("--seed")


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.0f} h"
    return f"{seconds / 86400:,.0f} days"


def check_budget(
    what: str, estimate: float, limit: float, option: str, unit: str = "", rate: float | None = None
) -> None:
    """Refuse work above ``limit`` before it starts.

    Parameters
    ----------
    what : str
        The work, e.g. ``"search --grid '0:1:0.001*4'"``.
    estimate, limit : float
        Estimated amount and the limit in force (same unit).
    option : str
        The option that lifts the limit, e.g. ``"--max-throws"``.
    unit : str
        What is counted, e.g. ``"throws"``, ``"frames"``, ``"bytes"``.
    rate : float, optional
        ``unit`` per second; the message then also gives the time it would take.

    Raises
    ------
    ParameterError
        When ``estimate > limit``.
    """
    if not estimate <= limit:  # also refuses a NaN estimate
        est = f"{estimate:,.0f}" if math.isfinite(estimate) and estimate < 1e18 else f"{estimate:.3g}"
        when = ""
        if rate and math.isfinite(estimate):
            when = f" (about {_duration(estimate / rate)} at {rate:,.0f} {unit}/s)"
        raise ParameterError(
            f"{what} would need {est} {unit}{when}; allowed: at most {limit:,.0f} {unit} "
            f"(raise the limit with {option} N)".replace("  ", " ")
        )
