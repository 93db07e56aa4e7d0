"""Robot parameters: the paper's Table 1 plus the values the paper left out.

All values are SI (kg, m, s, rad, N m).  A :class:`RobotParams` is frozen and
validated when it is built; change it with :meth:`RobotParams.replace` (which
re-validates) or build one from a mapping / TOML file with
:meth:`RobotParams.from_mapping` and :func:`load_params`.

Canonical names (MODEL.md section 2) are the field names below.  ``I1`` and
``I2`` may be left unset (``None``): they are then derived from the uniform
bar ``m1 (L^2 + d^2) / 12`` and the uniform disk ``m2 r^2 / 2``, so that
changing ``L`` also changes the link inertia.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pitchbot.validate import ParameterError, Range, evaluate, show

__all__ = [
    "PARAM_RANGES",
    "RBF_COUNT",
    "SPLINE_COUNT",
    "TORQUE_FAMILIES",
    "PLANES",
    "VERTICAL_DEFAULTS",
    "default_params",
    "finite_number",
    "ParameterError",
    "RobotParams",
    "PARAM_DOCS",
    "load_params",
    "parse_assignment",
    "params_to_toml",
    "inertia_warnings",
    "uniform_inertia",
]

PLANES = ("horizontal", "vertical")

#: Default goal box of the vertical plane, m: inner width, wall height, wall thickness
#: (:class:`pitchbot.flight.GoalBox`; here so that the CLI's parser needs no numpy).
GOAL_BOX_DEFAULTS: dict[str, float] = {"width": 0.15, "wall_height": 0.10, "wall_thickness": 0.01}


@dataclass(frozen=True)
class ParamDoc:
    unit: str
    source: str


# Where each value comes from, shown by ``pitchbot params``.
PARAM_DOCS: dict[str, ParamDoc] = {
    "m1": ParamDoc("kg", "paper, Table 1 (mass of finger, 96.0 g)"),
    "m2": ParamDoc("kg", "paper, Table 1 (mass of disk, 7.5 g)"),
    "L": ParamDoc(
        "m",
        "our choice: the value was lost from Table 1; 0.165 m puts the paper's base "
        "point (1.23 m/s, 195.0 deg, 868.4 deg/s) inside the paper's weight grid; kept after "
        "`calibrate --paper` at mu = 1.5 (none of 12 candidates reaches the paper's widths "
        "without sliding; `pitchbot params --list-robots` lists the others)",
    ),
    "d": ParamDoc("m", "paper, Table 1 (width of finger, 15 mm)"),
    "r_g1": ParamDoc("m", "paper, Table 1 (joint to finger centre of gravity, 72.5 mm)"),
    "r": ParamDoc("m", "paper, Table 1 (radius of disk, 36.5 mm)"),
    "I1": ParamDoc(
        "kg m^2",
        "our choice: not in the paper; uniform bar about its centre of gravity, "
        "m1 (L^2 + d^2) / 12, unless set",
    ),
    "I2": ParamDoc("kg m^2", "our choice: not in the paper; uniform disk, m2 r^2 / 2, unless set"),
    "theta0": ParamDoc("rad", "paper, Table 1 (initial finger angle, pi/4)"),
    "l0": ParamDoc("m", "paper, Table 1 (initial displacement of disk, 60 mm)"),
    "torque_gain": ParamDoc(
        "N m per unit weight",
        "our choice: the paper's weights are dimensionless here; 0.025 N m per unit "
        "weight stands in for the motor, belt and losses the paper does not list and "
        "puts the base point inside the paper's grid; kept after `calibrate --paper` at mu = 1.5 "
        "(stronger gains widen the ranges only with sliding or a shorter link; --list-robots)",
    ),
    "g": ParamDoc("m/s^2", "standard gravity; used only in the vertical plane"),
    "t_end": ParamDoc("s", "paper, section 4.2 (torque command from 0.0 s to 1.0 s)"),
    "hold_torque": ParamDoc(
        "bool",
        "our addition: in the vertical plane the motor adds the constant torque that "
        "holds the initial pose (link and disk on the stopper)",
    ),
    "mu": ParamDoc(
        "-",
        "our addition: kinetic Coulomb friction coefficient between link and disk; a finite "
        "value simulates sliding (pitchbot.hybrid); inf = the paper's assumption that the "
        "disk never slips",
    ),
    "mu_static": ParamDoc(
        "-",
        "our addition: static friction coefficient (>= mu): rolling turns to sliding when "
        "the friction it needs exceeds mu_static times the normal force; equal to mu unless set",
    ),
    "joint_damping": ParamDoc(
        "N m s/rad",
        "our addition: viscous friction of the joint (motor, belt, bearing), a torque "
        "-joint_damping * dtheta on the link; 0 = the paper's ideal joint",
    ),
    "joint_friction": ParamDoc(
        "N m",
        "our addition: Coulomb friction of the joint, a torque of this size against the "
        "link's motion; at rest the link sticks until the rest of the torque exceeds it; "
        "0 = the paper's ideal joint",
    ),
    "rbf_centers": ParamDoc("s", "paper, section 4.2 (c_i = 2/7, 3/7, 4/7, 5/7 s)"),
    "rbf_widths": ParamDoc("s", "paper, section 4.2 (sigma_i = 0.08 s)"),
    "torque_family": ParamDoc(
        "-",
        "our addition (beyond the paper): the torque family, rbf (the paper's Gaussians, centres and "
        "widths from rbf_centers, rbf_widths) or spline (a clamped cubic B-spline of spline_n "
        "coefficients on uniform knots over [0, t_end]; pitchbot.families)",
    ),
    "spline_n": ParamDoc(
        "-",
        "our addition: number of coefficients (weights) of the spline family; used only when "
        "torque_family = spline",
    ),
}

# Documented physical ranges (shown by `pitchbot params` and in --help of --set).  Wide enough for any
# real one-joint arm, narrow enough that the engine's work fits (t_end / min(rbf_widths) sets the size
# of its torque tables) and that angles mean what they say (theta0 within one turn either way).
PARAM_RANGES: dict[str, Range] = {
    "m1": Range(1e-4, 100.0, "kg"),
    "m2": Range(1e-5, 10.0, "kg"),
    "L": Range(1e-3, 10.0, "m"),
    "d": Range(1e-4, 1.0, "m"),
    "r_g1": Range(0.0, 10.0, "m"),
    "r": Range(1e-4, 1.0, "m"),
    "I1": Range(1e-12, 100.0, "kg m^2"),
    "I2": Range(1e-12, 100.0, "kg m^2"),
    "theta0": Range(-2 * math.pi, 2 * math.pi, "rad"),
    "l0": Range(1e-4, 10.0, "m", hi_open=True),
    "torque_gain": Range(-1000.0, 1000.0, "N m per unit weight"),
    "g": Range(0.0, 100.0, "m/s^2"),
    "t_end": Range(1e-3, 10.0, "s"),
    "mu": Range(0.0, 1e12, "", allow_inf=True),
    "mu_static": Range(0.0, 1e12, "", allow_inf=True),  # static friction of the sliding contact
    "joint_damping": Range(0.0, 100.0, "N m s/rad"),
    "joint_friction": Range(0.0, 1000.0, "N m"),
    "rbf_centers": Range(-10.0, 20.0, "s"),
    "rbf_widths": Range(1e-3, 10.0, "s"),
}
#: Number of basis functions allowed (length of rbf_centers and rbf_widths).
RBF_COUNT = Range(1, 32, integer=True)
#: Number of spline coefficients allowed (spline_n).
SPLINE_COUNT = Range(4, 32, integer=True)
#: Torque families (pitchbot.families).
TORQUE_FAMILIES = ("rbf", "spline")


def range_text(name: str) -> str:
    """The documented range of a parameter, in words (e.g. ``"a number from 0.001 to 10 m"``)."""
    if name == "hold_torque":
        return "true or false"
    if name == "torque_family":
        return "one of " + ", ".join(TORQUE_FAMILIES)
    if name == "spline_n":
        return SPLINE_COUNT.text
    if name not in PARAM_RANGES:
        return "a finite number"
    text = PARAM_RANGES[name].text
    if name == "l0":
        text += ", and below L"
    if name in ("I1", "I2"):
        text += ", or unset (uniform body)"
    if name in _TUPLE_NAMES:
        text = f"a list of 1 to {RBF_COUNT.hi:g} values, each " + text.removeprefix("a number ")
    return text


_FLOAT_NAMES = (
    "m1", "m2", "L", "d", "r_g1", "r", "I1", "I2", "theta0", "l0",
    "torque_gain", "g", "t_end", "mu", "mu_static", "joint_damping", "joint_friction",
)  # fmt: skip
_OPTIONAL_NAMES = ("I1", "I2", "mu_static")
_TUPLE_NAMES = ("rbf_centers", "rbf_widths")
_BOOL_NAMES = ("hold_torque",)
_FAMILY_NAMES = ("torque_family", "spline_n")
CANONICAL_NAMES: tuple[str, ...] = tuple(PARAM_DOCS)


def _fmt_allowed() -> str:
    return ", ".join(CANONICAL_NAMES)


@dataclass(frozen=True)
class RobotParams:
    """Physical parameters of the one-joint pitching robot and its torque family.

    Parameters
    ----------
    m1 : float, kg
        Link (finger) mass.
    m2 : float, kg
        Disk (ball) mass.
    L : float, m
        Link length: the fingertip corner is at ``L`` along the link.
    d : float, m
        Link width; the disk rolls on the face ``d/2`` from the centre line.
    r_g1 : float, m
        Joint to link centre of gravity.
    r : float, m
        Disk radius.
    I1 : float or None, kg m^2
        Link inertia about its centre of gravity (None: uniform bar).
    I2 : float or None, kg m^2
        Disk inertia about its centre (None: uniform disk).
    theta0 : float, rad
        Initial link angle from +x, counter-clockwise.
    l0 : float, m
        Initial disk displacement along the link (set by the stopper).
    torque_gain : float, N m per unit weight
        Scale of the RBF weights.
    g : float, m/s^2
        Gravity, applied only in the vertical plane (along -y).
    t_end : float, s
        End of the torque command; a throw not released by then fails.
    hold_torque : bool
        Vertical plane: add the constant torque that holds the initial pose.
    mu : float
        Kinetic Coulomb friction coefficient between link face (or tip edge) and
        disk (inf: the disk never slides, the paper's rolling models).
    mu_static : float or None
        Static friction coefficient, >= mu (None: equal to mu).
    joint_damping : float, N m s/rad
        Viscous joint friction: the torque -joint_damping * dtheta acts on the link
        (0: none, the paper's ideal joint).
    joint_friction : float, N m
        Coulomb joint friction: while the link turns, the torque
        -joint_friction * sign(dtheta) acts on it; at rest (dtheta = 0) the link
        sticks while the torque that holds it at rest (the joint torque that keeps
        ddtheta = 0 given the contact) differs from the motor's by at most
        joint_friction, and breaks away, in the direction of that difference, when
        it exceeds it (0: none).
    rbf_centers, rbf_widths : tuple of float, s
        Centres c_i and widths sigma_i of the Gaussian basis functions; their
        number is the number of weights (torque_family "rbf").
    torque_family : {"rbf", "spline"}
        The torque family (:mod:`pitchbot.families`): "rbf" the paper's Gaussians,
        "spline" a clamped cubic B-spline on uniform knots over [0, t_end].
    spline_n : int
        Number of spline coefficients (weights) when ``torque_family`` is "spline".
    """

    m1: float = 0.096
    m2: float = 0.0075
    L: float = 0.165
    d: float = 0.015
    r_g1: float = 0.0725
    r: float = 0.0365
    I1: float | None = None
    I2: float | None = None
    theta0: float = math.pi / 4
    l0: float = 0.060
    torque_gain: float = 0.025
    g: float = 9.81
    t_end: float = 1.0
    hold_torque: bool = True
    mu: float = math.inf
    mu_static: float | None = None
    joint_damping: float = 0.0
    joint_friction: float = 0.0
    rbf_centers: tuple[float, ...] = (2 / 7, 3 / 7, 4 / 7, 5 / 7)
    rbf_widths: tuple[float, ...] = (0.08, 0.08, 0.08, 0.08)
    torque_family: str = "rbf"
    spline_n: int = 8
    # names the user set explicitly (for provenance in `pitchbot params`)
    user_set: frozenset[str] = field(default=frozenset(), compare=False, repr=False)
    # the preset (``--robot NAME``) the robot was built from, and the names its values set
    preset: str = field(default="", compare=False, repr=False)
    preset_set: frozenset[str] = field(default=frozenset(), compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in _TUPLE_NAMES:
            value = getattr(self, name)
            try:
                object.__setattr__(self, name, tuple(float(x) for x in value))
            except (TypeError, ValueError, OverflowError):
                raise ParameterError(
                    f"{name} = {value!r} is not a list of numbers; allowed: a list of "
                    "finite numbers, e.g. [0.2, 0.4]"
                ) from None
        self._validate()

    # ------------------------------------------------------------------ checks
    def _validate(self) -> None:
        def bad(name: str, value: Any, allowed: str) -> ParameterError:
            return ParameterError(f"{name} = {value!r} is not allowed; allowed: {allowed}")

        for name in _FLOAT_NAMES:
            value = getattr(self, name)
            if value is None and name in _OPTIONAL_NAMES:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise bad(name, value, "a number")
            inf_ok = name in ("mu", "mu_static")  # inf: a rolling disk that never slides
            if math.isnan(value) or (math.isinf(value) and not inf_ok):
                raise bad(name, value, range_text(name) if inf_ok else "a finite number")
            rng = PARAM_RANGES.get(name)
            if rng is not None and not _in_range(rng, value):
                raise ParameterError(f"{name} = {show(value)} is out of range; allowed: {range_text(name)}")
        if self.mu_static is not None and not self.mu_static >= self.mu:
            raise bad("mu_static", self.mu_static, f"a number >= mu = {self.mu!r} (or unset: equal to mu)")
        if not 0 < self.l0 < self.L:
            raise bad("l0", self.l0, f"0 < l0 < L = {self.L!r} m (the disk starts on the face)")
        if not isinstance(self.hold_torque, bool):
            raise bad("hold_torque", self.hold_torque, "true or false")
        n = len(self.rbf_centers)
        if not RBF_COUNT.lo <= n <= RBF_COUNT.hi:
            raise bad("rbf_centers", list(self.rbf_centers), range_text("rbf_centers"))
        if len(self.rbf_widths) != n:
            raise ParameterError(
                f"rbf_widths has {len(self.rbf_widths)} values but rbf_centers has {n}; "
                "allowed: one width per centre"
            )
        if self.torque_family not in TORQUE_FAMILIES:
            raise bad("torque_family", self.torque_family, range_text("torque_family"))
        if (
            isinstance(self.spline_n, bool)
            or not isinstance(self.spline_n, int)
            or not SPLINE_COUNT.lo <= self.spline_n <= SPLINE_COUNT.hi
        ):
            raise bad("spline_n", self.spline_n, range_text("spline_n"))
        for name in _TUPLE_NAMES:
            for x in getattr(self, name):
                if not (math.isfinite(x) and _in_range(PARAM_RANGES[name], x)):
                    raise ParameterError(
                        f"{name} = {show(list(getattr(self, name)))} has {x!r}; allowed: {range_text(name)}"
                    )

    # --------------------------------------------------------------- derived
    @property
    def n_weights(self) -> int:
        """Number of torque weights (basis functions of the torque family)."""
        if self.torque_family == "spline":
            return int(self.spline_n)
        return len(self.rbf_centers)

    @property
    def I1_value(self) -> float:
        """Link inertia about its centre of gravity, kg m^2 (resolved)."""
        if self.I1 is not None:
            return float(self.I1)
        return self.m1 * (self.L**2 + self.d**2) / 12.0

    @property
    def I2_value(self) -> float:
        """Disk inertia about its centre, kg m^2 (resolved)."""
        if self.I2 is not None:
            return float(self.I2)
        return 0.5 * self.m2 * self.r**2

    @property
    def mu_static_value(self) -> float:
        """Static friction coefficient (resolved: ``mu`` unless set)."""
        return float(self.mu) if self.mu_static is None else float(self.mu_static)

    @property
    def sliding(self) -> bool:
        """True when friction is finite, so that the disk can slide."""
        return math.isfinite(self.mu)

    def hold_torque_value(self, plane: str) -> float:
        """Constant holding torque, N m, added to the command in the given plane.

        The torque that balances gravity on link and disk at the initial pose
        with the disk on the stopper; zero in the horizontal plane or when
        ``hold_torque`` is false.
        """
        check_plane(plane)
        if plane != "vertical" or not self.hold_torque:
            return 0.0
        a = self.r + self.d / 2
        th = self.theta0
        return self.g * (
            self.m1 * self.r_g1 * math.cos(th) + self.m2 * (self.l0 * math.cos(th) - a * math.sin(th))
        )

    def gravity(self, plane: str) -> float:
        """Gravity in force for a plane, m/s^2 (0 in the horizontal plane)."""
        check_plane(plane)
        return self.g if plane == "vertical" else 0.0

    def __repr__(self) -> str:
        """``RobotParams(...)`` with the values that differ from the built-in robot (eval-able)."""
        base = _defaults()
        changed = []
        for f in dataclasses.fields(self):
            if f.name in ("user_set", "preset", "preset_set"):
                continue
            value = getattr(self, f.name)
            if value != getattr(base, f.name):
                changed.append(f"{f.name}={value!r}")
        return f"RobotParams({', '.join(changed)})"

    def describe(self) -> str:
        """Every parameter with its value, unit and source, one a line (derived inertias resolved)."""
        values = self.to_dict()
        names = [n for n in CANONICAL_NAMES if n in values]  # the family's names only beyond rbf
        width = max(len(n) for n in names)
        lines = []
        for name in names:
            doc = PARAM_DOCS[name]
            value = values.get(name, getattr(self, name))
            if isinstance(value, list):
                text = ", ".join(f"{x:g}" for x in value)
            else:
                text = f"{value:.6g}" if isinstance(value, float) else repr(value)
            if name in _OPTIONAL_NAMES and getattr(self, name) is None:
                note = "derived (uniform body)"
            elif name in self.user_set:
                note = "set"
            elif name in self.preset_set:
                note = f"preset {self.preset}"
            else:
                note = "default"
            lines.append(f"{name.ljust(width)}  {text} [{doc.unit}]  {note}")
        return "\n".join(lines)

    def _repr_pretty_(self, printer: Any, cycle: bool) -> None:  # IPython / Jupyter display
        printer.text(repr(self) if cycle else repr(self) + "\n" + self.describe())

    def replace(self, **changes: Any) -> RobotParams:
        """A copy with some values changed (validated); the names count as user-set.

        Derived values follow: ``I1`` and ``I2`` left unset (None) are the uniform
        bar m1 (L^2 + d^2) / 12 and the uniform disk m2 r^2 / 2 of the new values,
        kg m^2; set them (or pass ``I1=None`` to go back to the derived value).

        Parameters
        ----------
        **changes
            Canonical names and new values in SI units (e.g. ``L=0.17``, m).

        Returns
        -------
        RobotParams

        Raises
        ------
        ParameterError
            An unknown name or a bad value.
        """
        unknown = set(changes) - set(CANONICAL_NAMES)
        if unknown:
            name = sorted(unknown)[0]
            raise ParameterError(f"unknown parameter {name!r}; allowed: {_fmt_allowed()}")
        return dataclasses.replace(self, **changes, user_set=self.user_set | set(changes))

    def to_dict(self) -> dict[str, Any]:
        """Canonical names and resolved values (I1, I2 filled in), JSON-friendly.

        ``torque_family`` and ``spline_n`` appear only for a family other than "rbf" (the
        default they take when left out), so that the dictionaries, hashes and atlas metadata
        of rbf robots are those of the time before the torque families.
        """
        out: dict[str, Any] = {}
        for name in CANONICAL_NAMES:
            if name in _FAMILY_NAMES and self.torque_family == "rbf":
                continue
            if name == "I1":
                out[name] = self.I1_value
            elif name == "I2":
                out[name] = self.I2_value
            elif name == "mu_static":
                out[name] = self.mu_static_value
            elif name in _TUPLE_NAMES:
                out[name] = list(getattr(self, name))
            else:
                out[name] = getattr(self, name)
        return out

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], base: RobotParams | None = None) -> RobotParams:
        """Build from canonical names (e.g. a parsed TOML table) over ``base``."""
        base = base or cls()
        changes: dict[str, Any] = {}
        for name, value in values.items():
            if name not in CANONICAL_NAMES:
                raise ParameterError(f"unknown parameter {name!r}; allowed: {_fmt_allowed()}")
            changes[name] = _coerce(name, value)
        out = base.replace(**changes)
        # an inertia equal to the uniform body's (as `to_dict` and `pitchbot params` write it)
        # stays derived, so that a later change of m1, L, d, m2 or r moves it
        for name in _OPTIONAL_NAMES:
            value = getattr(out, name)
            if name in changes and value is not None:
                derived = getattr(dataclasses.replace(out, **{name: None}), f"{name}_value")
                if math.isclose(value, derived, rel_tol=1e-12, abs_tol=0.0):
                    out = dataclasses.replace(out, **{name: None}, user_set=out.user_set - {name})
        return out


# Vertical-plane defaults (our choice; the paper gives no vertical set-up).  With
# the horizontal defaults the arm at theta0 = pi/4 cannot throw upward, so in the
# vertical plane the link starts horizontal with the disk on top (a catapult
# stroke) and the gain is ten times larger to lift the link against gravity.
# The measurements behind the choice are in pitchbot.goal.defaults.
VERTICAL_DEFAULTS: dict[str, Any] = {"theta0": 0.0, "torque_gain": 0.25, "hold_torque": True}
VERTICAL_SOURCES: dict[str, str] = {
    "theta0": "our choice for the vertical plane: the link starts horizontal with the disk on top, "
    "a rest state from which a counter-clockwise stroke throws up and to the left "
    "(pitchbot.goal.defaults explains the measurements)",
    "torque_gain": "our choice for the vertical plane: ten times the horizontal gain, to lift the "
    "link against gravity (pitchbot.goal.defaults)",
    "hold_torque": "our addition: the motor holds the initial pose against gravity and keeps that "
    "constant torque on (MODEL.md section 3)",
}


@functools.cache
def _defaults() -> RobotParams:
    return RobotParams()


def default_params(plane: str = "horizontal") -> RobotParams:
    """The built-in robot for a plane: the horizontal defaults, or those with
    :data:`VERTICAL_DEFAULTS` applied in the vertical plane (not counted as user-set)."""
    check_plane(plane)
    base = RobotParams()
    if plane == "vertical":
        base = dataclasses.replace(base, **VERTICAL_DEFAULTS)
    return base


def finite_number(name: str, value: Any, unit: str = "") -> float:
    """``value`` as a float, or a ParameterError naming ``name`` when it is not a finite number.

    ``unit`` (e.g. "m") is shown in the message after "allowed: a finite number".
    """
    allowed = f"a finite number ({unit})" if unit else "a finite number"
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not a number; allowed: {allowed}") from None
    if not math.isfinite(x):
        raise ParameterError(f"{name} = {value!r} is not allowed; allowed: {allowed}")
    return x


def _in_range(rng: Range, x: float) -> bool:
    if math.isinf(x) and x > 0 and rng.allow_inf:
        return True
    if rng.lo is not None and not (x > rng.lo if rng.lo_open else x >= rng.lo):
        return False
    return rng.hi is None or (x < rng.hi if rng.hi_open else x <= rng.hi)


def check_plane(plane: str) -> str:
    """Return ``plane`` if it is one of :data:`PLANES`, else raise ParameterError."""
    if plane not in PLANES:
        raise ParameterError(f"plane {plane!r} is not allowed; allowed: {', '.join(PLANES)}")
    return plane


def _coerce(name: str, value: Any) -> Any:
    """A value from TOML or ``--set`` as the type of parameter ``name`` (ParameterError if not)."""
    if name == "torque_family":
        text = str(value).strip().lower() if isinstance(value, str) else None
        if text not in TORQUE_FAMILIES:
            raise ParameterError(f"{name} = {show(value)} is not allowed; allowed: {range_text(name)}")
        return text
    if name == "spline_n":
        if isinstance(value, bool):
            raise ParameterError(f"{name} = {show(value)} is not allowed; allowed: {range_text(name)}")
        x = evaluate(value, name, allowed=range_text(name)) if isinstance(value, str) else value
        if not isinstance(x, (int, float)) or x != int(x) or not SPLINE_COUNT.lo <= x <= SPLINE_COUNT.hi:
            raise ParameterError(f"{name} = {show(value)} is not allowed; allowed: {range_text(name)}")
        return int(x)
    if name in _BOOL_NAMES:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in ("true", "false"):
            return value.strip().lower() == "true"
        raise ParameterError(f"{name} = {show(value)} is not allowed; allowed: true or false")
    allow_inf = name in ("mu", "mu_static")
    if name in _TUPLE_NAMES:
        if isinstance(value, str):
            text = value.strip()
            if text.startswith("[") and text.endswith("]"):
                text = text[1:-1]
            items: list[Any] = [x for x in text.replace(",", " ").split() if x]
        elif isinstance(value, (list, tuple)):
            items = list(value)
        else:
            items = []
        if not items or len(items) > RBF_COUNT.hi:
            raise ParameterError(f"{name} = {show(value)} is not allowed; allowed: {range_text(name)}")
        allowed = range_text(name) + " (expressions such as 2/7 work)"
        return tuple(evaluate(x, f"{name} item", allowed=allowed) for x in items)
    if name in _OPTIONAL_NAMES and (value is None or (isinstance(value, str) and value.strip() == "")):
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(f"{name} = {show(value)} is not allowed; allowed: {range_text(name)}")
    return evaluate(value, name, allow_inf=allow_inf, allowed=range_text(name) + _EXPR_NOTE)


_EXPR_NOTE = " (expressions such as -pi/2 or (1+2)/4 work)"


def parse_assignment(text: str) -> tuple[str, str]:
    """Split a ``NAME=VALUE`` command-line assignment."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ParameterError(f"--set {show(text)} is not NAME=VALUE; allowed names: {_fmt_allowed()}")
    if name not in CANONICAL_NAMES:
        raise ParameterError(f"unknown parameter {show(name)}; allowed: {_fmt_allowed()}")
    return name, value.strip()


def _not_utf8(path: str, raw: bytes, exc: UnicodeDecodeError) -> str:
    """The error line of a --config file that is not UTF-8 (with a guess of what it is)."""
    if raw[:4] in (b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff"):
        guess = "UTF-32"
    elif raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        guess = "UTF-16"
    elif b"\x00" in raw[:200]:
        guess = "UTF-16 or UTF-32"
    else:
        guess = "Latin-1 or another 8-bit code"
    return (
        f"--config file {path!r} is not UTF-8 (byte 0x{raw[exc.start]:02x} at {exc.start}: {guess}?); "
        "allowed: a TOML file in UTF-8"
    )


def load_params(
    config: str | Path | None = None,
    assignments: Iterable[str] = (),
    base: RobotParams | None = None,
    plane: str | None = None,
    robot: str | None = None,
) -> RobotParams:
    """Parameters from defaults, then a named robot, then a TOML file, then ``NAME=VALUE`` overrides.

    The defaults are ``base`` if given, else :func:`default_params` of
    ``plane`` (the horizontal robot when no plane is given).  ``robot`` names a
    preset (:mod:`pitchbot.presets`, ``--robot NAME``) whose values are applied
    over the defaults.  The TOML file holds canonical names at top level, or
    under a ``[robot]`` table.  Later wins.
    """
    params = base or default_params(plane or "horizontal")
    if robot is not None:
        from pitchbot.presets import preset_params

        params = preset_params(robot, base=params, plane=plane or "horizontal")
    if config is not None:
        path = Path(config)
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise ParameterError(f"cannot read config file {str(path)!r}: {exc.strerror}") from None
        try:
            text = raw.decode("utf-8-sig")  # a UTF-8 byte-order mark (Windows editors) is fine
        except UnicodeDecodeError as exc:
            raise ParameterError(_not_utf8(str(path), raw, exc)) from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"config file {str(path)!r} is not valid TOML: {exc}") from None
        if "robot" in data and isinstance(data["robot"], dict):
            data = data["robot"]
        try:
            params = RobotParams.from_mapping(data, base=params)
        except ParameterError as exc:
            raise ParameterError(f"config file {str(path)!r}: {exc}") from None
    changes: dict[str, Any] = {}
    for item in assignments:
        name, value = parse_assignment(item)
        changes[name] = value
    if changes:
        params = RobotParams.from_mapping(changes, base=params)
    return params


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    return repr(value)


_UNIFORM = {"I1": "uniform bar, m1 (L^2 + d^2) / 12", "I2": "uniform disk, m2 r^2 / 2"}


def uniform_inertia(params: RobotParams, name: str) -> float:
    """The uniform-body value of ``"I1"`` (bar about its centre of gravity) or ``"I2"`` (disk), kg m^2."""
    if name == "I1":
        return params.m1 * (params.L**2 + params.d**2) / 12.0
    if name == "I2":
        return 0.5 * params.m2 * params.r**2
    raise ValueError(name)


def inertia_warnings(params: RobotParams, rtol: float = 1e-6) -> list[str]:
    """A sentence for each set inertia (I1, I2) that differs from the uniform-body value of the masses
    and lengths in force (e.g. a value copied from an older parameter file before L was changed)."""
    out = []
    for name in ("I1", "I2"):
        value = getattr(params, name)
        if value is None:
            continue
        uniform = uniform_inertia(params, name)
        if abs(value - uniform) > rtol * uniform:
            out.append(
                f"{name} = {value:.6g} kg m^2 is set, but the {_UNIFORM[name]} of these parameters is "
                f"{uniform:.6g} kg m^2 ({100 * (value / uniform - 1):+.1f} %); remove {name} to derive it"
            )
    return out


def params_to_toml(params: RobotParams, plane: str = "horizontal") -> str:
    """The parameters in force as TOML, each with its unit and source as a comment.

    Derived values are written as comments, so that a user who edits the file
    (say, changes ``L``) gets a consistent robot: an inertia left unset (I1, I2)
    appears as ``# I1 = ...`` with how it is derived, and is recomputed from the
    edited values when the file is loaded.  A set inertia that no longer matches
    the uniform body gets a ``# warning:`` line (:func:`inertia_warnings`).
    """
    lines = [
        "# pitchbot robot parameters (SI units); load with --config FILE",
        f"# plane: {plane}; gravity in force {params.gravity(plane)} m/s^2; "
        f"hold torque in force {params.hold_torque_value(plane):.6g} N m (derived, not a parameter)",
        "# Lines starting with '# NAME =' are derived from the others when the file is loaded;",
        "# uncomment one to fix its value.",
    ]
    values = params.to_dict()
    warnings = {w.split(" ", 1)[0]: w for w in inertia_warnings(params)}
    for name in CANONICAL_NAMES:
        doc = PARAM_DOCS[name]
        if name in params.user_set:
            source = "set by you"
        elif name in params.preset_set:
            source = f"preset {params.preset!r} (pitchbot params --list-robots)"
        else:
            source = doc.source
        if (
            plane == "vertical"
            and name in VERTICAL_DEFAULTS
            and name not in params.user_set
            and getattr(params, name) == VERTICAL_DEFAULTS[name]
        ):
            source = VERTICAL_SOURCES[name]
        if name in ("I1", "I2") and getattr(params, name) is None:
            lines.append(f"# [{doc.unit}] derived: {_UNIFORM[name]} (not in the paper); recomputed on load")
            lines.append("#   inertia model: uniform body (set a value to make it a free value)")
            lines.append(f"#   allowed: {range_text(name)}")
            lines.append(f"# {name} = {_toml_value(values.get(name, getattr(params, name)))}")
            continue
        lines.append(f"# [{doc.unit}] {source}")
        if name in ("I1", "I2"):
            lines.append(
                f"#   inertia model: free value (the {_UNIFORM[name]} would give "
                f"{uniform_inertia(params, name):.6g}; remove the line to use it)"
            )
        lines.append(f"#   allowed: {range_text(name)}")
        if name == "mu_static" and params.mu_static is None:
            # unset follows mu; written out it would pin a value that a later --set mu would not move
            lines.append(f"# {name} = {_toml_value(values.get(name, getattr(params, name)))}")
            continue
        if name in warnings:
            lines.append(f"# warning: {warnings[name]}")
        lines.append(f"{name} = {_toml_value(values.get(name, getattr(params, name)))}")
    return "\n".join(lines) + "\n"
