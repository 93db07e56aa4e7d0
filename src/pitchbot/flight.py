"""After release: the disk's free flight and the open-top goal box (paper section 6).

Flight
------
After release the disk's centre moves freely (MODEL.md section 4, mode 4):

    x(s) = x0 + vx s,    y(s) = y0 + vy s - g s^2 / 2,    s = t - t_release,

a parabola in the vertical plane (gravity g along -y) and a straight line in
the horizontal plane (g = 0; there "rim level" is just the line y = Y).

The goal box
------------
A :class:`GoalBox` is an open-top box standing in the x-y plane: the centre of
its opening is (x, y) (y is the *rim level*, the top of both walls), the
opening's inner width is ``width``, each wall is ``wall_thickness`` thick and
``wall_height`` tall, and a floor of the same thickness closes it below.  Its
solid parts are three rectangles: the left wall
``[x - W/2 - T, x - W/2] x [y - H, y]``, the right wall
``[x + W/2, x + W/2 + T] x [y - H, y]`` and the floor
``[x - W/2 - T, x + W/2 + T] x [y - H - T, y - H]``.

Entering
--------
The disk (radius r) *enters* when its centre comes **down** through the rim
level (an upward crossing never counts) with the whole disk inside the
opening, ``x - W/2 <= x_c - r`` and ``x_c + r <= x + W/2``, and nothing
happened before that: the disk did not touch a wall, a rim or the floor from
outside (disk-rectangle distance below zero), and the swinging link did not
strike it again after release.

Margins
-------
``margins["left"]`` and ``margins["right"]`` (m, signed) are, for the flight
up to its first downward rim-level crossing, the smaller of

* the horizontal clearance at the crossing: ``(x_c - r) - (x - W/2)`` on the
  left, ``(x + W/2) - (x_c + r)`` on the right (negative: that part of the disk
  is outside the opening), and
* the smallest distance between the disk's edge and that wall during the
  approach (negative: it touched it on the way).

A throw enters exactly when both margins are >= 0 and the link did not strike
the disk again.  A grazing disk has a margin near 0.

Two independent evaluations
---------------------------
:func:`landing` is the closed form used to plan (crossing times from the
quadratic, the approach clearance from a dense sample refined by a bounded
scalar minimiser); :func:`landing_batch` is its vectorised screen for whole
atlases.  :func:`check_flight_numeric` is the independent check: it integrates
the disk's flight **and** the link after release together with
:func:`scipy.integrate.solve_ivp`, with terminal events for the downward
rim-level crossing, each wall's contact and the link's re-contact.

The link after the command
--------------------------
The simulator's own re-contact check (``ThrowResult.recontact``) stops at the
end of the command ``t_end``.  :func:`check_flight_numeric` goes on to the
entry: after ``t_end`` the RBF command is zero but, as in the simulator, the
vertical-plane hold torque stays on, so the link keeps moving under gravity
and that constant torque, and a disk still within its reach can be struck.
The planner's fast path uses the simulator's flag and treats a flight that is
still within the link's reach at ``t_end`` as unchecked (``link_checked``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pitchbot.params import GOAL_BOX_DEFAULTS, ParameterError, RobotParams, finite_number

__all__ = [
    "DEFAULT_BOX",
    "GoalBox",
    "Landing",
    "RimCrossing",
    "ballistic",
    "check_flight_numeric",
    "landing",
    "landing_batch",
    "link_gap",
    "rim_crossings",
    "swing_radius",
]

# default box: inner width 0.15 m (about two disk diameters), walls 0.10 m tall, 0.01 m thick
DEFAULT_BOX = GOAL_BOX_DEFAULTS  # m (defined in pitchbot.params, which the CLI reads without numpy)
WALLS = ("left", "right", "floor")


def swing_radius(params: RobotParams) -> float:
    """Radius of the circle the link and the disk on it sweep, m: hypot(L, d/2) + 2 r."""
    return math.hypot(params.L, 0.5 * params.d) + 2.0 * params.r


@dataclass(frozen=True)
class GoalBox:
    """An open-top box: the goal of a vertical throw.

    Parameters
    ----------
    x, y : float, m
        Centre of the opening; ``y`` is the rim level (top of the walls).
    width : float, m
        Inner width of the opening.
    wall_height : float, m
        Height of the walls below the rim.
    wall_thickness : float, m
        Thickness of the walls and the floor.
    """

    x: float
    y: float
    width: float = DEFAULT_BOX["width"]
    wall_height: float = DEFAULT_BOX["wall_height"]
    wall_thickness: float = DEFAULT_BOX["wall_thickness"]

    def __post_init__(self) -> None:
        for name in ("x", "y", "width", "wall_height", "wall_thickness"):
            object.__setattr__(self, name, finite_number(f"goal {name}", getattr(self, name), "m"))
        for name in ("width", "wall_height", "wall_thickness"):
            if getattr(self, name) <= 0:
                raise ParameterError(f"goal {name} = {getattr(self, name)!r} m; allowed: a number > 0 (m)")

    @property
    def left_inner(self) -> float:
        """x of the left wall's inner face, m."""
        return self.x - 0.5 * self.width

    @property
    def right_inner(self) -> float:
        """x of the right wall's inner face, m."""
        return self.x + 0.5 * self.width

    def rectangles(self) -> dict[str, tuple[float, float, float, float]]:
        """Solid parts as ``{name: (x_min, x_max, y_min, y_max)}``, m."""
        W, H, T = 0.5 * self.width, self.wall_height, self.wall_thickness
        x, y = self.x, self.y
        return {
            "left": (x - W - T, x - W, y - H, y),
            "right": (x + W, x + W + T, y - H, y),
            "floor": (x - W - T, x + W + T, y - H - T, y - H),
        }

    def bounds(self) -> tuple[float, float, float, float]:
        """Outer extent (x_min, x_max, y_min, y_max), m."""
        W, H, T = 0.5 * self.width, self.wall_height, self.wall_thickness
        return (self.x - W - T, self.x + W + T, self.y - H - T, self.y)

    def check_for(self, params: RobotParams) -> GoalBox:
        """Raise ParameterError unless this box suits the robot (disk fits, outside the swing)."""
        if self.width <= 2.0 * params.r:
            raise ParameterError(
                f"goal width {self.width:g} m is not wider than the disk ({2 * params.r:g} m = 2 r); "
                f"allowed: a width > {2 * params.r:g} m"
            )
        x0, x1, y0, y1 = self.bounds()
        dx = 0.0 if x0 <= 0.0 <= x1 else min(abs(x0), abs(x1))
        dy = 0.0 if y0 <= 0.0 <= y1 else min(abs(y0), abs(y1))
        R = swing_radius(params)
        if math.hypot(dx, dy) < R:
            raise ParameterError(
                f"goal ({self.x:g}, {self.y:g}) m: the box comes within {math.hypot(dx, dy):.3f} m of the "
                f"joint, inside the robot's swing; allowed: a box entirely outside the circle of radius "
                f"{R:.3f} m around the joint"
            )
        return self

    def to_dict(self) -> dict[str, float]:
        return {
            "x": self.x,
            "y": self.y,
            "width": self.width,
            "wall_height": self.wall_height,
            "wall_thickness": self.wall_thickness,
        }


def ballistic(
    position: tuple[float, float], velocity: tuple[float, float], s: np.ndarray | float, g: float
) -> tuple[np.ndarray, np.ndarray]:
    """Disk centre (x, y), m, a time ``s`` (s) after release, in free flight under gravity ``g`` (m/s^2)."""
    s = np.asarray(s, dtype=float)
    return position[0] + velocity[0] * s, position[1] + velocity[1] * s - 0.5 * g * s * s


@dataclass(frozen=True)
class RimCrossing:
    """One crossing of the rim level by the disk centre.

    Attributes
    ----------
    t_flight : float, s after release
    x : float, m
    direction : str
        ``"down"`` or ``"up"``.
    """

    t_flight: float
    x: float
    direction: str

    def to_dict(self) -> dict[str, Any]:
        return {"t_flight": self.t_flight, "x": self.x, "direction": self.direction}


def rim_crossings(
    position: tuple[float, float], velocity: tuple[float, float], level: float, g: float
) -> list[RimCrossing]:
    """Every time s > 0 the disk centre crosses ``y = level`` (m), in time order."""
    x0, y0 = position
    vx, vy = velocity
    out: list[RimCrossing] = []
    if g == 0.0:
        if vy != 0.0:
            s = (level - y0) / vy
            if s > 0:
                out.append(RimCrossing(s, x0 + vx * s, "down" if vy < 0 else "up"))
        return out
    disc = vy * vy + 2.0 * g * (y0 - level)
    if disc <= 0.0:
        return out
    q = math.sqrt(disc)
    s_up, s_down = (vy - q) / g, (vy + q) / g
    if s_up > 0:
        out.append(RimCrossing(s_up, x0 + vx * s_up, "up"))
    if s_down > 0:
        out.append(RimCrossing(s_down, x0 + vx * s_down, "down"))
    return out


def _rect_distance(px: np.ndarray, py: np.ndarray, rect: tuple[float, float, float, float]) -> np.ndarray:
    """Distance from points to a rectangle, m (0 inside)."""
    x0, x1, y0, y1 = rect
    dx = np.maximum(np.maximum(x0 - px, px - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - py, py - y1), 0.0)
    return np.hypot(dx, dy)


def link_gap(theta: float, bx: float, by: float, params: RobotParams) -> float:
    """Distance from the disk's rim to the link's rectangle, m (< 0: overlap).

    The link occupies ``0 <= s <= L`` along e = (cos theta, sin theta) and
    ``|w| <= d/2`` across it; (bx, by) is the disk centre.
    """
    c, s = math.cos(theta), math.sin(theta)
    sb = bx * c + by * s
    wb = -bx * s + by * c
    hd = 0.5 * params.d
    dx = max(0.0, sb - params.L, -sb)
    dw = max(0.0, wb - hd, -hd - wb)
    if dx == 0.0 and dw == 0.0:
        return -min(params.L - sb, sb, hd - wb, wb + hd) - params.r
    return math.hypot(dx, dw) - params.r


@dataclass
class Landing:
    """How one flight meets the goal box.

    Attributes
    ----------
    entered : bool
        The disk entered the box (see the module docstring).
    reason : str
        ``"entered"``, ``"outside"`` (came down through the rim level outside the
        opening), ``"hit-left"``, ``"hit-right"``, ``"hit-floor"`` (touched that
        part of the box from outside first), ``"link"`` (struck again by the
        link), ``"no-crossing"`` (never comes down through the rim level).
    x : float, m
        Centre's x where it first comes down through the rim level (NaN if never).
    t_flight : float, s
        Release to that crossing (NaN if never).
    t_release : float, s
        Release time of the throw (from the start of the command).
    margins : dict
        ``{"left": m, "right": m}``, signed (module docstring).
    crossings : list of RimCrossing
        Every crossing of the rim level (up and down) up to the first downward one.
    contact : (str, float) or None
        First part touched before the crossing and when (s after release).
    link_checked : bool
        The re-contact check covers the flight up to the crossing.
    method : str
        ``"closed-form"`` or ``"numeric"``.
    """

    entered: bool
    reason: str
    x: float
    t_flight: float
    t_release: float
    margins: dict[str, float]
    crossings: list[RimCrossing] = field(default_factory=list)
    contact: tuple[str, float] | None = None
    link_checked: bool = True
    method: str = "closed-form"

    @property
    def t_enter(self) -> float:
        """Start of the command to the downward rim crossing, s (NaN if none)."""
        return self.t_release + self.t_flight

    @property
    def min_margin(self) -> float:
        """The smaller rim margin, m."""
        return min(self.margins["left"], self.margins["right"])

    def to_dict(self) -> dict[str, Any]:
        return {
            "entered": self.entered,
            "reason": self.reason,
            "x": self.x,
            "t_flight": self.t_flight,
            "t_enter": self.t_enter,
            "margins": dict(self.margins),
            "crossings": [c.to_dict() for c in self.crossings],
            "contact": None
            if self.contact is None
            else {"part": self.contact[0], "t_flight": self.contact[1]},
            "link_checked": self.link_checked,
            "method": self.method,
        }


def _min_clearance(
    dist: Callable[[np.ndarray], np.ndarray], s_end: float, n: int = 400
) -> tuple[float, float | None]:
    """(smallest value of dist on [0, s_end], first s where it turns negative or None)."""
    from scipy.optimize import brentq, minimize_scalar

    s = np.linspace(0.0, s_end, n + 1)
    dv = dist(s)
    k = int(np.argmin(dv))
    lo, hi = s[max(k - 1, 0)], s[min(k + 1, n)]
    best = float(dv[k])
    if hi > lo:
        res = minimize_scalar(
            lambda u: float(dist(np.array([u]))[0]),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12},
        )
        best = min(best, float(res.fun))
    if best >= 0.0:
        return best, None
    neg = np.flatnonzero(dv < 0.0)
    j = int(neg[0]) if neg.size else k
    if j == 0:
        return best, 0.0
    a = s[j - 1]
    b = s[j] if dv[j] < 0.0 else s[k]
    if dist(np.array([a]))[0] > 0.0 and dist(np.array([b]))[0] < 0.0:
        t_hit = brentq(lambda u: float(dist(np.array([u]))[0]), a, b, xtol=1e-14)
    else:  # the dip lies between samples: the minimiser found it
        t_hit = float(res.x) if hi > lo else float(s[k])
    return best, float(t_hit)


def _first_contact(
    position: tuple[float, float],
    velocity: tuple[float, float],
    box: GoalBox,
    r: float,
    g: float,
    s_end: float,
) -> tuple[dict[str, float], tuple[str, float] | None]:
    """Smallest disk-wall clearance per part of the box over [0, s_end], and the first contact."""
    rects = box.rectangles()
    clear: dict[str, float] = {}
    first: tuple[str, float] | None = None
    for name in WALLS:
        rect = rects[name]

        def dist(s: np.ndarray, rect=rect) -> np.ndarray:
            px, py = ballistic(position, velocity, s, g)
            return _rect_distance(px, py, rect) - r

        c, t_hit = _min_clearance(dist, s_end)
        clear[name] = c
        if t_hit is not None and (first is None or t_hit < first[1]):
            first = (name, t_hit)
    return clear, first


def landing(
    position: tuple[float, float],
    velocity: tuple[float, float],
    box: GoalBox,
    r: float,
    g: float,
    t_release: float = 0.0,
    struck: bool = False,
    struck_time: float | None = None,
    link_checked: bool = True,
) -> Landing:
    """Closed-form landing of one flight in the goal box (the planner's evaluation).

    Parameters
    ----------
    position, velocity : (float, float), m and m/s
        Disk centre and velocity at release.
    box : GoalBox
    r : float, m
        Disk radius.
    g : float, m/s^2
        Gravity along -y (0 in the horizontal plane).
    t_release : float, s
    struck : bool
        The link strikes the disk again after release (from the simulator).
    struck_time : float, s from the start of the command, optional
    link_checked : bool
        Whether the re-contact check covered the flight.

    Returns
    -------
    Landing
    """
    crossings = rim_crossings(position, velocity, box.y, g)
    down = [c for c in crossings if c.direction == "down"]
    nan = math.nan
    if not down:
        # never comes down through the rim level: margins from the highest point
        s_top = max(velocity[1] / g, 0.0) if g > 0 else 0.0
        xa, ya = ballistic(position, velocity, s_top, g)
        gap = float(ya) - box.y  # < 0
        left = min(float(xa) - r - box.left_inner, gap)
        right = min(box.right_inner - float(xa) - r, gap)
        # it may still run into the box from outside before falling below its floor
        low = [c for c in rim_crossings(position, velocity, box.bounds()[2] - r, g) if c.direction == "down"]
        s_lim = low[0].t_flight if low else max(s_top, 1.0)
        first = _first_contact(position, velocity, box, r, g, s_lim)[1]
        reason = "no-crossing" if first is None else f"hit-{first[0]}"
        return Landing(
            False, reason, nan, nan, t_release, {"left": left, "right": right}, crossings, first, link_checked
        )
    cross = down[0]
    s_end = cross.t_flight
    left_h = (cross.x - r) - box.left_inner
    right_h = box.right_inner - (cross.x + r)
    clear, first = _first_contact(position, velocity, box, r, g, s_end)
    margins = {"left": min(left_h, clear["left"]), "right": min(right_h, clear["right"])}
    struck_flight = None if struck_time is None else struck_time - t_release
    if struck and (struck_flight is None or first is None or struck_flight <= first[1]):
        reason = "link"
    elif first is not None and first[1] < s_end - 1e-12:
        reason = f"hit-{first[0]}"
    elif left_h >= 0.0 and right_h >= 0.0 and clear["floor"] >= 0.0:
        reason = "entered"
    else:
        reason = "outside"
    entered = reason == "entered"
    return Landing(entered, reason, cross.x, s_end, t_release, margins, crossings, first, link_checked)


def landing_batch(
    x: np.ndarray,
    y: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    box: GoalBox,
    r: float,
    g: float,
    n_samples: int = 48,
) -> dict[str, np.ndarray]:
    """Vectorised closed-form screen of many flights against one box.

    Parameters
    ----------
    x, y, vx, vy : (N,) arrays, m and m/s
        Release states (NaN rows give NaN / False).
    box : GoalBox
    r, g : float
        Disk radius (m), gravity (m/s^2).
    n_samples : int
        Samples of each approach for the wall clearance (a screen; :func:`landing`
        is exact).

    Returns
    -------
    dict of (N,) arrays
        ``x_cross`` (m, NaN if no downward crossing), ``t_flight`` (s), ``left``,
        ``right`` (margins, m), ``entered`` (bool), ``residual`` (m: x_cross - box.x,
        or for flights that never reach the rim level the distance of their highest
        point to the centre of the opening).
    """
    x, y, vx, vy = (np.asarray(a, dtype=float) for a in (x, y, vx, vy))
    with np.errstate(invalid="ignore", divide="ignore"):
        if g > 0:
            disc = vy * vy + 2.0 * g * (y - box.y)
            s = (vy + np.sqrt(np.where(disc > 0, disc, np.nan))) / g
        else:
            s = np.where(vy < 0, (box.y - y) / vy, np.nan)
        s = np.where(s > 0, s, np.nan)
        xc = x + vx * s
        left_h = (xc - r) - box.left_inner
        right_h = box.right_inner - (xc + r)
        u = np.linspace(0.0, 1.0, n_samples + 1)[None, :]
        ss = np.nan_to_num(s)[:, None] * u
        px = x[:, None] + vx[:, None] * ss
        py = y[:, None] + vy[:, None] * ss - 0.5 * g * ss * ss
        rects = box.rectangles()
        cl = {k: np.min(_rect_distance(px, py, rects[k]), axis=1) - r for k in WALLS}
        left = np.minimum(left_h, cl["left"])
        right = np.minimum(right_h, cl["right"])
        entered = (left >= 0) & (right >= 0) & (cl["floor"] >= 0) & np.isfinite(s)
        s_top = np.maximum(vy / g, 0.0) if g > 0 else np.zeros_like(vy)
        xa = x + vx * s_top
        ya = y + vy * s_top - 0.5 * g * s_top * s_top
        residual = np.where(np.isfinite(s), xc - box.x, np.hypot(xa - box.x, ya - box.y))
    return {
        "x_cross": xc,
        "t_flight": s,
        "left": left,
        "right": right,
        "entered": entered,
        "residual": residual,
    }


def check_flight_numeric(
    release: Any,
    box: GoalBox,
    params: RobotParams,
    plane: str,
    weights: np.ndarray | None = None,
    t_max: float = 5.0,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    max_step: float = 2e-3,
) -> Landing:
    """The independent check: integrate the flight (and the link) numerically with solve_ivp.

    The state ``(x, y, vx, vy, theta, dtheta)`` starts at the release; the disk
    flies freely under gravity, the link moves alone
    (:func:`pitchbot.models.free_link.acceleration`) under the command of
    ``weights`` (zero after ``t_end``, the hold torque stays on as in the
    simulator).  Terminal events (direction -1): the centre coming down
    through the rim level, the disk touching each part of the box, and the
    link-disk gap falling below ``-1e-6`` m after it was positive (re-contact);
    upward rim crossings are recorded.  Margins are taken on the dense output
    (2,000 samples refined by a bounded minimiser).

    Parameters
    ----------
    release : pitchbot.Release
        Release state (``t``, ``position``, ``velocity``, ``link_angle``, ``link_rate``).
    box : GoalBox
    params : RobotParams
    plane : {"horizontal", "vertical"}
    weights : (n_weights,) array, optional
        The throw's weights; without them (or without a finite link state) the
        link is not checked (``link_checked`` False).
    t_max : float, s
        Longest flight integrated.
    rtol, atol, max_step : solve_ivp settings

    Returns
    -------
    Landing
        With ``method == "numeric"``.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import minimize_scalar

    from pitchbot.engine.reference import reference_torque
    from pitchbot.models import free_link
    from pitchbot.models.common import pack_params

    g = params.gravity(plane)
    r = params.r
    P = pack_params(params, plane)
    t0 = float(release.t)
    th0 = float(getattr(release, "link_angle", math.nan))
    dth0 = float(getattr(release, "link_rate", math.nan))
    with_link = weights is not None and math.isfinite(th0) and math.isfinite(dth0)
    tau = reference_torque(weights, params, plane) if with_link else (lambda t: 0.0)

    def rhs(t: float, s: np.ndarray) -> list[float]:
        dd = free_link.acceleration(s[4], s[5], tau(t), P) if with_link else 0.0
        return [s[2], s[3], 0.0, -g, s[5], dd]

    rects = box.rectangles()

    def ev_rim(t: float, s: np.ndarray) -> float:
        return s[1] - box.y

    ev_rim.terminal = True  # type: ignore[attr-defined]
    ev_rim.direction = -1  # type: ignore[attr-defined]

    def ev_up(t: float, s: np.ndarray) -> float:
        return s[1] - box.y

    ev_up.direction = 1  # type: ignore[attr-defined]

    def make_wall(rect: tuple[float, float, float, float]):
        def ev(t: float, s: np.ndarray) -> float:
            return float(_rect_distance(np.array(s[0]), np.array(s[1]), rect)) - r

        ev.terminal = True  # type: ignore[attr-defined]
        ev.direction = -1  # type: ignore[attr-defined]
        return ev

    def ev_link(t: float, s: np.ndarray) -> float:
        return link_gap(s[4], s[0], s[1], params) + 1e-6 if with_link else 1.0

    ev_link.terminal = True  # type: ignore[attr-defined]
    ev_link.direction = -1  # type: ignore[attr-defined]

    def ev_gone(t: float, s: np.ndarray) -> float:  # far below the box: stop
        return s[1] - (box.y - box.wall_height - 2.0)

    ev_gone.terminal = True  # type: ignore[attr-defined]
    ev_gone.direction = -1  # type: ignore[attr-defined]

    walls = [make_wall(rects[k]) for k in WALLS]
    events = [ev_rim, ev_up, *walls, ev_link, ev_gone]
    y0 = [
        release.position[0],
        release.position[1],
        release.velocity[0],
        release.velocity[1],
        th0 if with_link else 0.0,
        dth0 if with_link else 0.0,
    ]
    sol = solve_ivp(
        rhs,
        (t0, t0 + t_max),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        max_step=max_step,
        events=events,
        dense_output=True,
    )
    t_stop = float(sol.t[-1])
    ups = [
        RimCrossing(float(t) - t0, float(s[0]), "up")
        for t, s in zip(sol.t_events[1], sol.y_events[1], strict=True)
    ]
    which = None
    for k, name in enumerate(("rim", "up", *WALLS, "link", "gone")):
        if name == "up":
            continue
        if len(sol.t_events[k]) and abs(float(sol.t_events[k][-1]) - t_stop) < 1e-12:
            which = name
            break
    nan = math.nan

    def dist_of(rect: tuple[float, float, float, float]) -> Callable[[np.ndarray], np.ndarray]:
        def f(s: np.ndarray) -> np.ndarray:
            st = sol.sol(t0 + np.asarray(s))
            return _rect_distance(st[0], st[1], rect) - r

        return f

    s_end = t_stop - t0
    clear = {k: _min_clearance(dist_of(rects[k]), s_end, 2000)[0] for k in ("left", "right")}
    if which == "rim":
        xc = float(sol.y_events[0][-1][0])
        left = min((xc - r) - box.left_inner, clear["left"])
        right = min(box.right_inner - (xc + r), clear["right"])
        crossings = ups + [RimCrossing(s_end, xc, "down")]
        reason = "entered" if left >= 0 and right >= 0 else "outside"
        return Landing(
            reason == "entered",
            reason,
            xc,
            s_end,
            t0,
            {"left": left, "right": right},
            crossings,
            None,
            with_link,
            "numeric",
        )
    if which in WALLS or which == "link":
        # the flight ended on a contact: report the would-be crossing of the free parabola too
        cl = rim_crossings(tuple(release.position), tuple(release.velocity), box.y, g)
        down = [c for c in cl if c.direction == "down"]
        xc = down[0].x if down else nan
        tf = down[0].t_flight if down else nan
        left = clear["left"] if which != "left" else min(clear["left"], 0.0)
        right = clear["right"] if which != "right" else min(clear["right"], 0.0)
        if down:
            left = min(left, (xc - r) - box.left_inner)
            right = min(right, box.right_inner - (xc + r))
        reason = "link" if which == "link" else f"hit-{which}"
        return Landing(
            False,
            reason,
            xc,
            tf,
            t0,
            {"left": left, "right": right},
            ups,
            (which, s_end),
            with_link,
            "numeric",
        )
    # never came down through the rim level within t_max
    res = minimize_scalar(lambda s: -float(sol.sol(t0 + s)[1]), bounds=(0.0, s_end), method="bounded")
    top = sol.sol(t0 + float(res.x))
    gap = float(top[1]) - box.y
    left = min(float(top[0]) - r - box.left_inner, gap)
    right = min(box.right_inner - float(top[0]) - r, gap)
    return Landing(
        False, "no-crossing", nan, nan, t0, {"left": left, "right": right}, ups, None, with_link, "numeric"
    )
