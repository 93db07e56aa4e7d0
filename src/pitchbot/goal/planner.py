"""The goal planner: a goal box in, a torque command that lands the disk in it out.

Steps of :func:`plan_goal` (paper section 6, with our choices):

1. **Screen** every valid throw of an atlas (a :class:`~pitchbot.goal.flights.FlightTable`):
   the closed-form flight (:func:`pitchbot.flight.landing_batch`) gives where it comes
   down through the rim level, its margins and its time to enter.
2. **Seeds**: up to ``n_seeds`` throws, diverse in time to enter: the fastest, the
   slowest and the safest throw that enter, then the best-centred throw of each
   time-to-enter bin among throws landing within one box width; if none is that
   close, the throws of smallest landing residual, at least 0.1 apart in weights.
3. **Annealing** on the landing error, all seeds as parallel chains (one batch of
   simulations per iteration): J = |x_c - x_goal| (m), or for a flight that never
   reaches the rim level the distance of its highest point to the opening's centre;
   an invalid throw (no release, re-contact, slip) is refused.  Neighbour
   W' = W + sigma z reflected into the weight bounds, Metropolis acceptance at a
   temperature falling geometrically from ``anneal_t0`` to ``anneal_t_final`` (m),
   sigma adapted every 20 iterations (x1.5 above 40 % acceptance, /1.5 below 15 %).
   Deterministic for a seed (:class:`numpy.random.Generator`).
4. **Exact refinement**: :func:`scipy.optimize.least_squares` (trust-region
   reflective, inside the weight bounds) on the residual (x_c - x_goal, y_top - y_goal
   when the rim level is not reached) from each annealed chain.
5. **Re-simulation** of every refined throw with the fast engine and the full
   closed-form box test (:func:`pitchbot.flight.landing`: walls, rims, re-contact),
   duplicates merged (weights closer than ``distinct``), and the **independent
   check** of the picked throw (or all, ``verify="all"``): the whole throw again
   with the scipy reference simulator and the flight and link integrated by
   :func:`pitchbot.flight.check_flight_numeric`.

Picks (``pick``), among candidates that enter (and pass the check when run):

* ``fastest``: smallest time from the start of the command to entering the box,
  t_release + t_flight (the paper's choice);
* ``slowest``: largest such time;
* ``safest``: largest smaller rim margin, min(margins["left"], margins["right"]).

A goal no candidate enters is *unreachable*: the result holds the nearest miss (the
candidate of the largest smaller margin) and ``status == "unreachable"``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.families import Limits, TorqueFamily, command_dict, family_of
from pitchbot.flight import GoalBox, Landing, check_flight_numeric, landing, landing_batch
from pitchbot.goal.flights import FlightTable, flight_table
from pitchbot.params import ParameterError, RobotParams, check_plane
from pitchbot.simulate import EngineOptions, ThrowResult, simulate, simulate_batch

__all__ = ["PICKS", "VERIFY", "GoalCandidate", "GoalOptions", "GoalPlan", "export_goal_plan", "plan_goal"]

PICKS = ("fastest", "slowest", "safest")
VERIFY = ("pick", "all", "none")
_INVALID = 1.0  # m: residual of a throw that is not a valid release


@dataclass(frozen=True)
class GoalOptions:
    """Settings of :func:`plan_goal` (module docstring).

    Parameters
    ----------
    n_seeds : int
        Atlas throws refined.
    anneal_iterations : int
        Iterations of the annealing (0: skip it).
    anneal_t0, anneal_t_final : float, m
        Start and final temperature.
    anneal_step : float
        Initial neighbour step, weight units.
    seed : int
        Randomness of the annealing.
    max_nfev : int
        Residual evaluations of each least-squares refinement.
    distinct : float
        Weight distance below which two solutions are the same.
    bounds : (lower, upper) tuples, optional
        Weight bounds (default the paper's: 0 <= w1 <= 1, -1 <= w2..wn <= 1).
    verify : {"pick", "all", "none"}
        Which candidates get the independent check.
    no_slip : bool
        With a finite mu, refuse throws whose disk slides before the last 1 ms
        before release (default: sliding throws are simulated and kept).
    """

    n_seeds: int = 10
    anneal_iterations: int = 60
    anneal_t0: float = 0.01
    anneal_t_final: float = 1e-4
    anneal_step: float = 0.02
    seed: int = 0
    max_nfev: int = 40
    distinct: float = 0.05
    bounds: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    verify: str = "pick"
    no_slip: bool = False

    def __post_init__(self) -> None:
        if self.n_seeds < 1:
            raise ParameterError(f"n_seeds = {self.n_seeds!r}; allowed: an integer >= 1")
        if self.anneal_iterations < 0 or self.max_nfev < 1:
            raise ParameterError("allowed: anneal_iterations >= 0 and max_nfev >= 1")
        if self.verify not in VERIFY:
            raise ParameterError(f"verify {self.verify!r}; allowed: {', '.join(VERIFY)}")

    def weight_bounds(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        if self.bounds is None:
            return np.array([0.0] + [-1.0] * (n - 1)), np.ones(n)
        lo, hi = (np.asarray(b, dtype=float) for b in self.bounds)
        if lo.shape != (n,) or hi.shape != (n,) or np.any(lo >= hi):
            raise ParameterError(f"weight bounds must give {n} pairs lower < upper")
        return lo, hi


@dataclass
class GoalCandidate:
    """One planned throw for a goal.

    Attributes
    ----------
    weights : (n_weights,) array
    throw : ThrowResult
        The fast engine's re-simulation.
    landing : Landing
        Closed-form box test of that throw.
    check : Landing or None
        The independent check (reference simulator + numerical flight), if run.
    seed_weights : (n_weights,) array
        The atlas throw it started from (its family parameter vector with a family).
    x : (family size,) array or None
        The torque family's parameter vector (weights, then free centres/widths s).
    robot : RobotParams or None
        The robot of the command (its basis); None: the plan's robot.
    """

    weights: np.ndarray
    throw: ThrowResult
    landing: Landing
    check: Landing | None = None
    seed_weights: np.ndarray | None = None
    x: np.ndarray | None = None
    robot: RobotParams | None = None

    @property
    def entered(self) -> bool:
        return self.landing.entered

    @property
    def verified(self) -> bool | None:
        return None if self.check is None else self.check.entered

    def to_dict(self) -> dict[str, Any]:
        rel = self.throw.release
        return {
            "weights": [float(x) for x in self.weights],
            "status": self.throw.status.label,
            "release": None if rel is None else rel.to_dict(),
            "landing": self.landing.to_dict(),
            "check": None if self.check is None else self.check.to_dict(),
            "seed_weights": None if self.seed_weights is None else [float(x) for x in self.seed_weights],
            "x": None if self.x is None else [float(v) for v in self.x],
            "torque": None if self.robot is None else command_dict(self.robot, self.weights),
        }


@dataclass
class GoalPlan:
    """Result of :func:`plan_goal`.

    Attributes
    ----------
    goal : GoalBox
    params : RobotParams
    plane : str
    pick : str
    status : str
        ``"ok"`` (the picked throw enters, and passed the check when run),
        ``"unverified"`` (enters by the closed form only) or ``"unreachable"``.
    message : str
    chosen : GoalCandidate or None
        The pick; for an unreachable goal, the nearest miss.
    candidates : list of GoalCandidate
        All distinct refined throws, entering ones first in pick order.
    n_throws : int
        Throws simulated by the planner.
    time_s : float
    family : TorqueFamily or None
        The torque family planned over (None: the robot's own command, weights only).
    limits : Limits or None
        Peak torque / rate limits the plan was held within.
    """

    goal: GoalBox
    params: RobotParams
    plane: str
    pick: str
    status: str
    message: str
    chosen: GoalCandidate | None
    candidates: list[GoalCandidate] = field(default_factory=list)
    n_throws: int = 0
    time_s: float = 0.0
    family: TorqueFamily | None = None
    limits: Limits | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def solutions(self) -> list[GoalCandidate]:
        """Distinct candidates that enter the box (closed form)."""
        return [c for c in self.candidates if c.entered]

    def plot(self, path: str | Path | None = None, title: str | None = None) -> Any:
        """The figure of ``pitchbot plan-goal --plot`` (Figs. 22-23): the throw and its flight into
        the box in the x-y plane (m), and the torque command (N m) against time (s).

        Parameters
        ----------
        path : str or Path, optional
            Also write the figure here (format from the extension: png, svg, pdf, ...).

        Returns
        -------
        matplotlib.figure.Figure
            A bare figure (not managed by pyplot); Jupyter shows it inline.
        """
        from pitchbot.goal.plots import goal_plan_figure
        from pitchbot.plots import shown

        return shown(goal_plan_figure(self, title), path, dpi=110)

    def to_dict(self) -> dict[str, Any]:
        ch = self.chosen
        rel = None if ch is None or ch.throw.release is None else ch.throw.release.to_dict()
        return {
            "status": self.status,
            "message": self.message,
            "goal": self.goal.to_dict(),
            "plane": self.plane,
            "pick": self.pick,
            "weights": None if ch is None else [float(x) for x in ch.weights],
            "release": rel,
            "landing": None if ch is None else ch.landing.to_dict(),
            "check": None if ch is None or ch.check is None else ch.check.to_dict(),
            "n_solutions": len(self.solutions),
            "candidates": [c.to_dict() for c in self.candidates],
            "n_throws": self.n_throws,
            "time_s": self.time_s,
            "params": self.params.to_dict(),
            "family": (self.family or family_of(self.params)).to_dict(),
            "limits": None if self.limits is None else self.limits.to_dict(),
            "torque": None
            if ch is None
            else command_dict(ch.robot if ch.robot is not None else self.params, ch.weights),
        }


# ----------------------------------------------------------------------------- residuals
class _Residual:
    """Landing residuals (m) of weight vectors, by the fast engine and the closed form."""

    def __init__(
        self,
        box: GoalBox,
        params: RobotParams,
        plane: str,
        engine: EngineOptions | None,
        family: TorqueFamily | None = None,
        limits: Limits | None = None,
    ):
        self.box, self.params, self.plane, self.engine = box, params, plane, engine
        self.g = params.gravity(plane)
        self.n_throws = 0
        self.aim_x = box.x  # m: where the centre should come down through the rim level
        self.no_slip = False  # refuse throws that slide before their last millisecond
        self.family = family  # None: the rows are weights of ``params``
        self.limits = limits if limits is not None and limits.active else None
        self._ev = None
        if family is not None and not family.fixed_basis:
            from pitchbot.plan.criterion import Evaluator

            self._ev = Evaluator(family.robot0, plane, engine, True, True, family=family)

    def __call__(self, W: np.ndarray) -> np.ndarray:
        W = np.atleast_2d(W)
        R = self._residuals(W)
        if self.limits is not None:  # a command over a limit is invalid: a constraint, never clipped
            fam = self.family or family_of(self.params)
            R[~fam.feasible(W, self.limits)] = _INVALID
        return R

    def _residuals(self, W: np.ndarray) -> np.ndarray:
        aim = GoalBox(self.aim_x, self.box.y, self.box.width, self.box.wall_height, self.box.wall_thickness)
        self.n_throws += len(W)
        if self._ev is not None:  # free centres/widths: one robot per row
            from pitchbot.engine import core
            from pitchbot.plan.criterion import slipped

            out = self._ev.outputs(W)
            st = out[:, core.O_STATUS].astype(int)
            ok = (st >= 0) & (st <= 2) & (out[:, core.O_RECONTACT] == 0.0)
            if self.no_slip:
                ok &= ~slipped(out[:, core.O_T_SLIDE], out[:, core.O_T_RELEASE], st, self.params)
            return residuals_of(
                out[:, core.O_X], out[:, core.O_Y], out[:, core.O_VX], out[:, core.O_VY], ok, aim, self.g
            )
        if len(W) <= 8:  # one throw at a time: no thread start-up of the batch engine
            rows = np.full((len(W), 4), np.nan)
            valid = np.zeros(len(W), dtype=bool)
            for i, w in enumerate(W):
                res = simulate(w, self.params, self.plane, self.engine)
                if res.release is not None:
                    rows[i] = (*res.release.position, *res.release.velocity)
                    valid[i] = not (res.recontact or (self.no_slip and res.slip))
            return residuals_of(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], valid, aim, self.g)
        b = simulate_batch(W, self.params, self.plane, self.engine)
        ok = b.released & ~b.recontact & ~(b.slip & self.no_slip)
        return residuals_of(b.x, b.y, b.vx, b.vy, ok, aim, self.g)


def residuals_of(
    x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray, valid: np.ndarray, box: GoalBox, g: float
) -> np.ndarray:
    """(N, 2) landing residuals, m: (x_c - x_goal, 0), or (x_top - x_goal, y_top - y_goal) if the
    rim level is not reached; (1, 1) for invalid throws."""
    with np.errstate(invalid="ignore", divide="ignore"):
        if g > 0:
            disc = vy * vy + 2.0 * g * (y - box.y)
            s = (vy + np.sqrt(np.where(disc > 0, disc, np.nan))) / g
            s_top = np.maximum(vy / g, 0.0)
        else:
            s = np.where(vy < 0, (box.y - y) / vy, np.nan)
            s_top = np.zeros_like(vy)
        s = np.where(s > 0, s, np.nan)
        has = np.isfinite(s)
        xa = x + vx * s_top
        ya = y + vy * s_top - 0.5 * g * s_top * s_top
        R = np.empty((len(x), 2))
        R[:, 0] = np.where(has, x + vx * s - box.x, xa - box.x)
        R[:, 1] = np.where(has, 0.0, ya - box.y)
    bad = ~np.asarray(valid, dtype=bool) | ~np.all(np.isfinite(R), axis=1)
    R[bad] = _INVALID
    return R


# ----------------------------------------------------------------------------- seeds
def _descent_time(y: np.ndarray, vy: np.ndarray, level: float, g: float) -> np.ndarray:
    """Release to the downward crossing of y = level, s (NaN if none)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        if g > 0:
            disc = vy * vy + 2.0 * g * (y - level)
            s = (vy + np.sqrt(np.where(disc > 0, disc, np.nan))) / g
        else:
            s = np.where(vy < 0, (level - y) / vy, np.nan)
    return np.where(s > 0, s, np.nan)


def select_seeds(table: FlightTable, box: GoalBox, params: RobotParams, plane: str, n: int) -> np.ndarray:
    """Row numbers of up to ``n`` seed throws for a goal (module docstring, step 2)."""
    g = params.gravity(plane)
    r = params.r
    ok = table.valid
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return idx
    R = residuals_of(
        table.x[idx], table.y[idx], table.vx[idx], table.vy[idx], np.ones(idx.size, bool), box, g
    )
    res = np.sum(np.abs(R), axis=1)
    near = res < 2.0 * box.width  # the wall clearance is sampled only for these
    lb = {k: np.full(idx.size, np.nan) for k in ("t_flight", "left", "right")}
    lb["entered"] = np.zeros(idx.size, dtype=bool)
    if near.any():
        part = landing_batch(
            table.x[idx][near], table.y[idx][near], table.vx[idx][near], table.vy[idx][near], box, r, g
        )
        for k in lb:
            lb[k][near] = part[k]
    s_all = _descent_time(table.y[idx], table.vy[idx], box.y, g)
    t_enter = table.t_release[idx] + np.where(near, lb["t_flight"], s_all)
    margin = np.minimum(lb["left"], lb["right"])
    chosen: list[int] = []

    def add(j: int, min_dist: float = 0.1) -> None:
        if len(chosen) >= n or j in chosen:
            return
        if (
            chosen
            and np.min(np.linalg.norm(table.weights[idx[chosen]] - table.weights[idx[j]], axis=1)) < min_dist
        ):
            return
        chosen.append(j)

    ent = np.flatnonzero(lb["entered"])
    if ent.size:
        add(int(ent[np.argmin(t_enter[ent])]), 0.0)
        add(int(ent[np.argmax(t_enter[ent])]))
        add(int(ent[np.argmax(margin[ent])]))
    close = np.flatnonzero(np.isfinite(t_enter) & (res < box.width))
    if close.size:
        edges = np.quantile(t_enter[close], np.linspace(0, 1, n + 1))
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            inbin = close[(t_enter[close] >= a) & (t_enter[close] <= b)]
            if inbin.size:
                add(int(inbin[np.argmin(res[inbin])]))
    for j in np.argsort(res, kind="stable"):
        if len(chosen) >= n:
            break
        add(int(j))
    return idx[np.array(chosen, dtype=int)]


# ----------------------------------------------------------------------------- refinement
def _reflect(w: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    span = hi - lo
    u = np.mod(w - lo, 2 * span)
    return lo + np.where(u > span, 2 * span - u, u)


def anneal_landing(
    W0: np.ndarray,
    fun: _Residual,
    lo: np.ndarray,
    hi: np.ndarray,
    options: GoalOptions,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Parallel annealing chains on J = sum |residual| (m); returns (best W, best J) per chain."""
    W = np.array(W0, dtype=float)
    J = np.sum(np.abs(fun(W)), axis=1)
    best_W, best_J = W.copy(), J.copy()
    n_it = options.anneal_iterations
    if n_it == 0:
        return best_W, best_J
    k = len(W)
    sigma = np.full(k, options.anneal_step)
    accepted = np.zeros(k)
    ratio = options.anneal_t_final / options.anneal_t0
    for it in range(1, n_it + 1):
        T = options.anneal_t0 * ratio ** (it / n_it)
        Wn = _reflect(W + sigma[:, None] * rng.standard_normal(W.shape), lo, hi)
        u = rng.random(k)
        Jn = np.sum(np.abs(fun(Wn)), axis=1)
        valid = Jn < 2 * _INVALID - 1e-12
        with np.errstate(over="ignore"):
            acc = valid & ((Jn <= J) | (u < np.exp(-(Jn - J) / T)))
        W[acc], J[acc] = Wn[acc], Jn[acc]
        accepted += acc
        better = J < best_J
        best_W[better], best_J[better] = W[better], J[better]
        if it % 20 == 0:
            rate = accepted / 20
            sigma = np.where(rate > 0.4, np.minimum(sigma * 1.5, options.anneal_step), sigma)
            sigma = np.where(rate < 0.15, np.maximum(sigma / 1.5, 1e-7), sigma)
            accepted[:] = 0
    return best_W, best_J


def refine_exact(w0: np.ndarray, fun: _Residual, lo: np.ndarray, hi: np.ndarray, max_nfev: int) -> np.ndarray:
    """Bounded least squares (trust-region reflective) on the landing residual from ``w0``."""
    from scipy.optimize import least_squares

    eps = 1e-9 * (hi - lo)
    x0 = np.clip(w0, lo + eps, hi - eps)
    r0 = fun(x0[None])[0]
    if np.all(r0 == _INVALID):
        return x0
    sol = least_squares(
        lambda w: fun(w[None])[0],
        x0,
        bounds=(lo, hi),
        method="trf",
        diff_step=1e-6,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=max_nfev,
    )
    r1 = fun(sol.x[None])[0]
    return sol.x if np.sum(np.abs(r1)) <= np.sum(np.abs(r0)) else x0


def refine_balanced(
    w0: np.ndarray,
    fun: _Residual,
    lo: np.ndarray,
    hi: np.ndarray,
    options: GoalOptions,
    box: GoalBox,
    params: RobotParams,
    plane: str,
    engine: EngineOptions | None,
    rounds: int = 3,
    family: TorqueFamily | None = None,
) -> tuple[np.ndarray, ThrowResult, Landing]:
    """Refine on the box centre, then move the aim to even out the two rim margins.

    A disk that comes down at a slant passes close to the near rim before its centre
    reaches the rim level, so the centre of the opening is not the safest aim: after
    each solve the aim moves by half the difference of the margins (kept inside the
    opening) and the throw is solved again from the last solution.  With ``family`` the
    vectors are the family's parameter vectors (weights, then free centres/widths).
    """

    def judge(x: np.ndarray) -> tuple[ThrowResult, Landing]:
        if family is None:
            return evaluate_throw(x, box, params, plane, engine)
        robot, w = family.split(x)
        return evaluate_throw(w, box, robot, plane, engine)

    fun.aim_x = box.x
    w = refine_exact(w0, fun, lo, hi, options.max_nfev)
    throw, land = judge(w)
    half = 0.5 * box.width - params.r
    for _ in range(rounds):
        if not (math.isfinite(land.x) and land.reason in ("entered", "hit-left", "hit-right", "outside")):
            break
        left, right = land.margins["left"], land.margins["right"]
        if abs(left - right) < 1e-3:
            break
        fun.aim_x = float(np.clip(fun.aim_x - 0.5 * (left - right), box.x - half, box.x + half))
        w2 = refine_exact(w, fun, lo, hi, options.max_nfev)
        throw2, land2 = judge(w2)
        if land2.entered >= land.entered and land2.min_margin > land.min_margin:
            w, throw, land = w2, throw2, land2
        else:
            break
    fun.aim_x = box.x
    return w, throw, land


# ----------------------------------------------------------------------------- evaluation
def evaluate_throw(
    weights: np.ndarray, box: GoalBox, params: RobotParams, plane: str, engine: EngineOptions | None = None
) -> tuple[ThrowResult, Landing]:
    """Re-simulate one throw (fast engine) and test it against the box in closed form."""
    throw = simulate(weights, params, plane, engine)
    rel = throw.release
    if rel is None:
        miss = Landing(
            False,
            "no-release",
            math.nan,
            math.nan,
            throw.end_time,
            {"left": -math.inf, "right": -math.inf},
            [],
            None,
            True,
        )
        return throw, miss
    g = params.gravity(plane)
    from pitchbot.flight import rim_crossings, swing_radius

    down = [c for c in rim_crossings(rel.position, rel.velocity, box.y, g) if c.direction == "down"]
    checked = True
    if down and rel.t + down[0].t_flight > params.t_end:
        # the engine's re-contact check stops at t_end: was the disk out of reach after it?
        s = np.linspace(max(params.t_end - rel.t, 0.0), down[0].t_flight, 200)
        px = rel.position[0] + rel.velocity[0] * s
        py = rel.position[1] + rel.velocity[1] * s - 0.5 * g * s * s
        checked = bool(np.all(np.hypot(px, py) > swing_radius(params)))
    land = landing(
        rel.position, rel.velocity, box, params.r, g, rel.t, throw.recontact, throw.recontact_time, checked
    )
    return throw, land


def verify_throw(weights: np.ndarray, box: GoalBox, params: RobotParams, plane: str) -> Landing:
    """The independent check: reference simulator for the throw, numerical flight and link after it."""
    from pitchbot.engine.reference import simulate_reference

    ref = simulate_reference(weights, params, plane)
    if ref.release is None:
        return Landing(
            False,
            "no-release",
            math.nan,
            math.nan,
            ref.end_time,
            {"left": -math.inf, "right": -math.inf},
            [],
            None,
            True,
            "numeric",
        )
    return check_flight_numeric(ref.release, box, params, plane, weights=np.asarray(weights, dtype=float))


def _score(c: GoalCandidate, pick: str) -> float:
    if pick == "fastest":
        return c.landing.t_enter
    if pick == "slowest":
        return -c.landing.t_enter
    return -c.landing.min_margin


def plan_goal(
    box: GoalBox,
    params: RobotParams | None = None,
    plane: str = "vertical",
    atlas: Any = None,
    pick: str = "fastest",
    options: GoalOptions | None = None,
    engine: EngineOptions | None = None,
    family: TorqueFamily | None = None,
    limits: Limits | None = None,
) -> GoalPlan:
    """Plan a throw into the goal box.

    Parameters
    ----------
    box : GoalBox
    params : RobotParams, optional
        Robot (default :func:`pitchbot.goal.vertical_defaults`).
    plane : {"vertical", "horizontal"}
    atlas : Atlas, BatchResult or FlightTable
        Throws to seed from (see :func:`pitchbot.goal.flights.cached_atlas`); required.
    pick : {"fastest", "slowest", "safest"}
    options : GoalOptions, optional
    engine : EngineOptions, optional
    family : TorqueFamily, optional
        Plan over this torque family (:mod:`pitchbot.families`; default: the robot's own
        command, weights only).  The atlas rows are then the family's parameter vectors
        (:func:`pitchbot.goal.flights.family_flight_table`), ``options.bounds`` bound the
        weights only (the basis parameters keep the family's box), and each candidate
        carries its robot (``robot``, the basis of its command) and vector (``x``).
    limits : Limits, optional
        Peak torque (N m) and rate (N m/s) limits: a command over one is an invalid
        throw for the annealing and the refinement (a constraint, never a clipped torque).

    Returns
    -------
    GoalPlan

    Raises
    ------
    ParameterError
        Bad pick, a box narrower than the disk or inside the swing, no atlas.
    """
    t_start = time.perf_counter()
    from pitchbot.goal.defaults import vertical_defaults

    params = params or vertical_defaults()
    check_plane(plane)
    if pick not in PICKS:
        raise ParameterError(f"--pick {pick!r} is not allowed; allowed: {', '.join(PICKS)}")
    box.check_for(params)
    options = options or GoalOptions()
    if atlas is None:
        raise ParameterError("plan_goal needs an atlas; allowed: an Atlas, BatchResult or FlightTable")
    table = atlas if isinstance(atlas, FlightTable) else flight_table(atlas, allow_slip=not options.no_slip)
    limits = limits if limits is not None and limits.active else None
    fam = family
    if fam is not None:
        params = fam.robot0
        if table.weights.shape[1] != fam.size:
            raise ParameterError(
                f"the atlas has {table.weights.shape[1]} columns but the {fam.name} family has {fam.size} "
                "parameters; allowed: a flight table of the family (pitchbot.goal.family_flight_table)"
            )
        wlo, whi = options.weight_bounds(fam.n_basis) if options.bounds else (None, None)
        if wlo is None:
            lo, hi = fam.lower.copy(), fam.upper.copy()
        else:
            lo, hi = (np.array(b) for b in fam.bounds_with(wlo, whi))
    else:
        if table.weights.shape[1] != params.n_weights:
            raise ParameterError(
                f"the atlas has {table.weights.shape[1]} weights but the robot's torque family has "
                f"{params.n_weights}; allowed: an atlas made with these parameters"
            )
        lo, hi = options.weight_bounds(params.n_weights)
    fun = _Residual(box, params, plane, engine, fam, limits)
    fun.no_slip = options.no_slip
    if limits is not None:  # seeds only from throws within the limits
        keep = (fam or family_of(params)).feasible(table.weights, limits)
        table = FlightTable(
            table.weights, table.t_release, table.x, table.y, table.vx, table.vy, table.valid & keep
        )
    rows = select_seeds(table, box, params, plane, options.n_seeds)
    candidates: list[GoalCandidate] = []
    if rows.size:
        W0 = np.clip(table.weights[rows], lo, hi)
        rng = np.random.default_rng(options.seed)
        Wa, _ = anneal_landing(W0, fun, lo, hi, options, rng)
        for k in range(len(Wa)):
            w, throw, land = refine_balanced(
                Wa[k], fun, lo, hi, options, box, params, plane, engine, family=fam
            )
            if fam is None:
                candidates.append(GoalCandidate(w, throw, land, None, W0[k].copy()))
            else:
                robot, weights = fam.split(w)
                candidates.append(GoalCandidate(weights, throw, land, None, W0[k].copy(), w.copy(), robot))
    # merge duplicates (keep the better-centred one)
    candidates.sort(key=lambda c: (not c.entered, -c.landing.min_margin))
    distinct: list[GoalCandidate] = []
    for c in candidates:
        if all(np.linalg.norm(_vec(c) - _vec(d)) >= options.distinct for d in distinct):
            distinct.append(c)
    entered = sorted((c for c in distinct if c.entered), key=lambda c: _score(c, pick))
    misses = sorted((c for c in distinct if not c.entered), key=lambda c: -c.landing.min_margin)
    chosen = None
    status = "unreachable"
    if options.verify == "all":
        for c in entered:
            c.check = verify_throw(c.weights, box, c.robot if c.robot is not None else params, plane)
    if entered:
        if options.verify == "none":
            chosen, status = entered[0], "ok"
        else:
            for c in entered:
                if c.check is None:
                    c.check = verify_throw(c.weights, box, c.robot if c.robot is not None else params, plane)
                if c.check.entered:
                    chosen, status = c, "ok"
                    break
            if chosen is None:
                chosen, status = entered[0], "unverified"
    elif misses:
        chosen = misses[0]
    if status == "ok":
        assert chosen is not None
        lm = chosen.landing
        msg = (
            f"{len(entered)} distinct throw(s) enter the box; picked the {pick}: enters at "
            f"t = {lm.t_enter:.3f} s (flight {lm.t_flight:.3f} s), rim margins "
            f"{lm.margins['left'] * 1000:.1f} / {lm.margins['right'] * 1000:.1f} mm"
        )
    elif status == "unverified":
        msg = f"{len(entered)} throw(s) enter by the closed form but none passed the independent check"
    elif chosen is not None:
        lm = chosen.landing
        where = "never comes down through the rim level"
        if math.isfinite(lm.x):
            where = f"comes down at x = {lm.x:.3f} m"
        msg = (
            f"unreachable: no refined throw enters the box; nearest miss ({lm.reason}) {where}, "
            f"margins {lm.margins['left'] * 1000:.1f} / {lm.margins['right'] * 1000:.1f} mm"
        )
    else:
        msg = "unreachable: the atlas has no valid throw to start from"
    if chosen is not None and chosen in entered:
        others = [c for c in entered if c is not chosen]
        ordered = [chosen] + others + misses
    else:
        ordered = entered + misses
    if chosen is not None and chosen.robot is not None:
        params = chosen.robot  # the robot of the picked command (its basis, with free centres/widths)
    return GoalPlan(
        box, params, plane, pick, status, msg, chosen, ordered, fun.n_throws, time.perf_counter() - t_start,
        family=fam, limits=limits,
    )  # fmt: skip


def _vec(c: GoalCandidate) -> np.ndarray:
    """The vector two candidates are told apart by: the family vector, else the weights."""
    return c.weights if c.x is None else c.x


# ----------------------------------------------------------------------------- export
def json_safe(value: Any) -> Any:
    """Plain JSON types; NaN becomes null (JSON has no NaN), +-inf the strings "inf", "-inf"."""
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return x if math.isfinite(x) else (None if math.isnan(x) else ("inf" if x > 0 else "-inf"))
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [json_safe(v) for v in value]
    return value


def export_goal_plan(plan: GoalPlan, out_dir: str | Path, rate_hz: float = 1000.0) -> dict[str, Path]:
    """Write ``torque.csv`` (time_s, torque_Nm at ``rate_hz`` from 0 to t_end, hold torque
    included) and ``plan.json`` (the :meth:`GoalPlan.to_dict` of the plan, plus the basis and
    the control rate) into ``out_dir`` (created)."""
    import json

    from pitchbot.torque import torque_profile

    if plan.chosen is None:
        raise ParameterError("nothing to export: the plan has no throw")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ParameterError(f"control rate {rate_hz!r} Hz; allowed: a number > 0")
    from pitchbot.outputs import atomic_write_text, output_file

    p = plan.params
    n = int(math.floor(p.t_end * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    tau = torque_profile(plan.chosen.weights, p, t, plan.plane)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "torque.csv"
    with output_file(csv_path) as tmp, tmp.open("w", encoding="utf-8") as fh:
        fh.write("time_s,torque_Nm\n")
        for ti, xi in zip(t, tau, strict=True):
            fh.write(f"{ti:.6f},{xi:.9e}\n")
    doc = plan.to_dict()
    doc["control_rate_hz"] = rate_hz
    doc["basis"] = {
        "centers_s": list(p.rbf_centers),
        "widths_s": list(p.rbf_widths),
        "torque_gain_Nm": p.torque_gain,
        "hold_torque_Nm": p.hold_torque_value(plan.plane),
    }
    if p.torque_family == "spline":
        doc["basis"] = {
            "family": "spline",
            "n_coefficients": p.spline_n,
            "torque_gain_Nm": p.torque_gain,
            "hold_torque_Nm": p.hold_torque_value(plan.plane),
        }
    json_path = out / "plan.json"
    atomic_write_text(json_path, json.dumps(json_safe(doc), indent=2, allow_nan=False) + "\n")
    return {"csv": csv_path, "json": json_path}
