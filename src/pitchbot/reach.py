"""How far independent control reaches: continuation along the solution family (issue 12).

The old measure (:func:`pitchbot.studies.independent_ranges`) doubles a symmetric
change +-delta and bisects; it assumes every smaller change is feasible and counts
a planner failure at one trial point as the edge of the reachable range, so it can
under-report badly (a single failed trial inside the range ends the search).

:func:`continuation_reach` walks instead, for each variable and each side
separately, from the base point outwards along the family of solutions:

1. the base point is planned (exact planner, smallest peak torque);
2. the next change ``delta + step`` is solved from *warm starts*: the previous
   solution and a linear predictor through the last two (the tangent of the
   solution path), with the exact planner's Gauss-Newton corrector;
3. *step control*: after a success the step grows by 1.6 (up to ``max_step``),
   after a failure it halves;
4. when the step has shrunk to ``min_step`` and the warm starts still fail, the
   change is retried from *other seeds* (the atlas seeds nearest to the target,
   the planner's own retry rule, plus every solution met on the path); only if
   that fails too is the change a *real failure*, and the walk stops there,
   after :data:`REFINE` more halvings of the step from the last planned change
   (warm starts only), which locate the edge to ``min_step / 2**REFINE``.

A change counts as planned when the exact planner reaches the target within
:data:`MARGIN` (half) of the tolerance, a fresh simulation agrees (:func:`pitchbot.studies.recheck`), and the
command's peak torque |tau| (N m, :func:`pitchbot.families.command_peaks`) and
peak rate |dtau/dt| (N m/s) are within ``limits``.  The one-sided reaches
``minus`` and ``plus`` are the largest changes planned on each side (>= 0, in the
variable's unit) and ``full = minus + plus`` the full width.

The same robot with another torque family is a robot whose ``torque_family``,
``rbf_centers``/``rbf_widths`` or ``spline_n`` differ (:mod:`pitchbot.families`);
:func:`project_seeds` carries the atlas of the paper's family over to it
(least-squares fit of each seed's torque command in the new basis, simulated again).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pitchbot.params import ParameterError, RobotParams
from pitchbot.plan import Bounds, ExactOptions, PlanResult, Seeds, Target, Tolerance, plan
from pitchbot.plan.criterion import VARIABLES
from pitchbot.progress import ProgressCallback

__all__ = [
    "CONTINUATION_STEPS",
    "FamilyReach",
    "REACH_CELL",
    "Reach",
    "ReachableSet",
    "SideReach",
    "command_of",
    "continuation_reach",
    "lowest_peak",
    "family_reach",
    "plan_limited",
    "project_seeds",
    "reach_figure",
    "reference_check",
    "reachable_figure",
    "reachable_set",
]

#: Extra halvings of the smallest step after the real failure (finer edge, warm starts only).
REFINE = 3

_UNIT = {"v": "m/s", "direction_deg": "deg", "omega_deg_s": "deg/s"}

#: Cell of the reachable-set grid: (v m/s, d_b deg, omega deg/s).
REACH_CELL: tuple[float, float, float] = (0.01, 0.25, 5.0)

#: (first step, smallest step, largest step, cap) of the walk per variable, in its unit.
CONTINUATION_STEPS: dict[str, tuple[float, float, float, float]] = {
    "v": (0.005, 0.001, 0.04, 1.0),
    "direction_deg": (0.2, 0.02, 1.5, 45.0),
    "omega_deg_s": (4.0, 0.2, 40.0, 600.0),
}


def command_of(result: PlanResult) -> dict[str, Any]:
    """The whole torque command of a plan as JSON (family, gain and the family's own keys)."""
    from pitchbot.families import command_dict

    return command_dict(result.params, result.weights)


def _peaks(result: PlanResult) -> tuple[float, float]:
    from pitchbot.families import command_peaks

    return command_peaks(result.params, result.weights)


def _limits_ok(result: PlanResult, limits: Any) -> bool:
    if limits is None or not getattr(limits, "active", False):
        return True
    return bool(limits.ok(*_peaks(result)))


#: A planned change counts only when its engine errors are within this fraction of the tolerance,
#: so that the scipy reference (which differs from the engine by up to ~1e-3 deg on some throws)
#: also lands within the tolerance.
MARGIN = 0.5


def _good(result: PlanResult, limits: Any) -> bool:
    from pitchbot.studies import recheck

    tol = result.tolerance.as_array()
    err = np.where(result.target.mask, np.abs(np.nan_to_num(result.errors, nan=np.inf)), 0.0)
    inside = bool(np.all(err <= MARGIN * tol))
    return bool(result.ok and inside and _limits_ok(result, limits) and recheck(result))


def _command_grid(
    family: Any, x: np.ndarray, t: np.ndarray, deriv: int, fd_step: float
) -> tuple[np.ndarray, np.ndarray]:
    """tau(t_j) (deriv 0, N m) or dtau/dt(t_j) (deriv 1, N m/s) of the command of parameter vector ``x``
    and its Jacobian (n_t, size): exact in the weights (the command is linear in them), forward
    differences of step ``fd_step`` (s) in the basis parameters (centres, widths)."""
    from pitchbot.families import command_values

    robot, w = family.split(x)
    n = family.n_basis
    f = command_values(robot, w, t, deriv)
    jac = np.zeros((len(t), family.size))
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        jac[:, i] = command_values(robot, e, t, deriv)
    for k in range(n, family.size):
        xk = np.array(x, dtype=float)
        h = fd_step if xk[k] + fd_step <= family.upper[k] else -fd_step
        xk[k] += h
        rk, wk = family.split(xk)
        jac[:, k] = (command_values(rk, wk, t, deriv) - f) / h
    return f, jac


def lowest_peak(
    w0: np.ndarray,
    target: Target,
    params: RobotParams,
    plane: str = "horizontal",
    bounds: Bounds | None = None,
    tolerance: Tolerance | None = None,
    limits: Any = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    max_iter: int = 60,
    n_grid: int = 801,
    fd_step: float = 1e-6,
    family: Any = None,
    basis_step: float = 1e-7,
    exchange: bool = True,
) -> np.ndarray:
    """The parameter vector of the smallest-peak command reaching ``target``, from ``w0`` (any family).

    Minimises s subject to -s <= tau(t_j) <= s on a grid of ``n_grid`` times over [0, t_end],
    |dtau/dt| <= ``limits.tau_rate_max`` on the same grid when set (an exchange method: the
    constraints are those of every ``(n_grid - 1) / 100``-th time plus the fine grid around the
    peaks; peaks of the fine grid above s after a solve join, up to 4 solves), the three release
    equations (scaled by the tolerances) = 0 and the parameter box, by scipy's SLSQP.  For a
    fixed-basis family the torque constraints are linear in the weights; with free centres
    or widths (``family``) they are linearised at each iterate (:func:`_command_grid`: exact
    in the weights, forward differences of ``basis_step`` s in the basis parameters).  The
    release Jacobian is a forward difference of ``fd_step`` (one batch of the compiled engine
    through :class:`pitchbot.plan.Evaluator` with the family).  The answer still has to be
    verified (:func:`plan_limited` does).

    Parameters
    ----------
    w0 : ndarray
        Start: weights (fixed basis) or the family's parameter vector.
    target, params, plane, tolerance, allow_recontact, allow_slip : as in :func:`pitchbot.plan.plan`
    bounds : Bounds, optional
        Box of the parameter vector (default the paper's weight box; a free family's own box).
    limits : Limits, optional
        Only its ``tau_rate_max`` (N m/s) enters, as a constraint.
    max_iter, n_grid : int
        SLSQP iterations; torque grid points.
    fd_step : float
        Forward-difference step of the release Jacobian (parameter units).
    family : TorqueFamily, optional
        The family of ``w0`` (default the fixed-basis family of ``params``).
    basis_step : float, s
        Forward-difference step of the torque grid in centres/widths.
    exchange : bool
        False: every grid time is a constraint in one solve (the first version; slower, for
        ``benchmarks/reach.py``).

    Returns
    -------
    ndarray
        The vector found (``w0`` clipped into the box if SLSQP made no progress).
    """
    from scipy.optimize import minimize

    from pitchbot.families import family_of
    from pitchbot.plan import Evaluator
    from pitchbot.plan.exact import _scaled_residual

    fam = family if family is not None else family_of(params)
    if bounds is None:
        own = family is None
        bounds = Bounds.paper(params.n_weights) if own else Bounds(tuple(fam.lower), tuple(fam.upper))
    tolerance = tolerance or Tolerance()
    n = fam.size
    t = np.linspace(0.0, fam.robot0.t_end, int(n_grid))
    ev = Evaluator(params, plane, None, allow_recontact, allow_slip, family=None if family is None else fam)
    w_start = bounds.clip(np.asarray(w0, dtype=float))
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
    grid: dict[tuple[bytes, int], tuple[np.ndarray, np.ndarray]] = {}

    def res_jac(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = z[:n]
        key = w.tobytes()
        if key not in cache:
            W = np.vstack([w, w + np.eye(n) * fd_step])
            vals, _valid, _st = ev(W)
            r = _scaled_residual(vals, target, tolerance)
            r = np.where(np.isfinite(r), r, 1e3)
            jac = np.zeros((r.shape[1], n + 1))
            jac[:, :n] = ((r[1:] - r[0]) / fd_step).T
            cache.clear()
            cache[key] = (r[0], jac)
        return cache[key]

    def command(z: np.ndarray, deriv: int) -> tuple[np.ndarray, np.ndarray]:
        key = (z[:n].tobytes(), deriv)
        if key not in grid:
            if len(grid) > 8:
                grid.clear()
            grid[key] = _command_grid(fam, z[:n], t, deriv, basis_step)
        return grid[key]

    rate = None if limits is None else getattr(limits, "tau_rate_max", None)

    def constraints(idx: np.ndarray) -> list[dict[str, Any]]:
        ones, zero = np.ones(len(idx)), np.zeros(len(idx))
        cons = [
            {"type": "eq", "fun": lambda z: res_jac(z)[0], "jac": lambda z: res_jac(z)[1]},
            {"type": "ineq", "fun": lambda z: z[n] - command(z, 0)[0][idx],
             "jac": lambda z: np.column_stack([-command(z, 0)[1][idx], ones])},
            {"type": "ineq", "fun": lambda z: z[n] + command(z, 0)[0][idx],
             "jac": lambda z: np.column_stack([command(z, 0)[1][idx], ones])},
        ]  # fmt: skip
        if rate is not None:
            cons.append({"type": "ineq", "fun": lambda z: rate - command(z, 1)[0][idx],
                         "jac": lambda z: np.column_stack([-command(z, 1)[1][idx], zero])})  # fmt: skip
            cons.append({"type": "ineq", "fun": lambda z: rate + command(z, 1)[0][idx],
                         "jac": lambda z: np.column_stack([command(z, 1)[1][idx], zero])})  # fmt: skip
        return cons

    def near_peaks(z: np.ndarray, floor: float, deriv: int) -> np.ndarray:
        """Fine-grid indices within ``stride`` of each local maximum of |tau| (or |dtau/dt|) above floor."""
        a = np.abs(command(z, deriv)[0])
        inner = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1
        tops = np.concatenate([[0], inner, [len(a) - 1]])
        tops = tops[a[tops] >= floor]
        return (tops[:, None] + np.arange(-stride, stride + 1)[None, :]).ravel()

    # exchange method: the constraints sit on a coarse grid plus the fine grid around the peaks of
    # |tau| (and |dtau/dt|); after each solve, peaks of the fine grid above s join and it is solved again
    stride = max(1, (len(t) - 1) // 100)
    z = np.append(w_start, float(np.max(np.abs(command(np.append(w_start, 0.0), 0)[0]))))
    idx = np.union1d(np.arange(0, len(t), stride), [len(t) - 1])
    idx = np.union1d(idx, near_peaks(z, 0.5 * z[n], 0))
    if rate is not None:
        idx = np.union1d(idx, near_peaks(z, 0.5 * rate, 1))
    if not exchange:
        idx = np.arange(len(t))
    box = list(zip(bounds.lo, bounds.hi, strict=True)) + [(0.0, None)]
    for _round in range(4):
        idx = idx[(idx >= 0) & (idx < len(t))]
        try:
            sol = minimize(
                lambda z: z[n], z, jac=lambda z: np.eye(n + 1)[n], method="SLSQP", bounds=box,
                constraints=constraints(idx), options={"maxiter": int(max_iter), "ftol": 1e-12},
            )  # fmt: skip
        except (ValueError, np.linalg.LinAlgError):
            break
        if not np.all(np.isfinite(sol.x)):
            break
        z = np.asarray(sol.x, dtype=float)
        over = near_peaks(z, z[n] * (1 + 1e-9) + 1e-15, 0)
        if rate is not None:
            over = np.union1d(over, near_peaks(z, rate * (1 + 1e-9), 1))
        new = np.setdiff1d(over[(over >= 0) & (over < len(t))], idx)
        if new.size == 0:
            break
        idx = np.union1d(idx, new)
    return bounds.clip(z[:n])


def plan_limited(
    target: Target,
    seeds: Seeds,
    params: RobotParams,
    plane: str = "horizontal",
    bounds: Bounds | None = None,
    tolerance: Tolerance | None = None,
    exact: ExactOptions | None = None,
    limits: Any = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    family: Any = None,
    corrector: bool = True,
) -> tuple[PlanResult, bool]:
    """Plan with the exact planner under ``limits`` and, if that fails, by the smallest-peak corrector.

    Parameters
    ----------
    target, seeds, params, plane, bounds, tolerance, exact, allow_recontact, allow_slip :
        as in :func:`pitchbot.plan.plan`
    limits : pitchbot.families.Limits, optional
        Peak torque (N m) / rate (N m/s) limits: a constraint of the planner.
    family : pitchbot.families.TorqueFamily, optional
        The torque family of the seeds (default: the fixed-basis family of ``params``).
    corrector : bool
        With active limits (any family, free centres/widths too): when the planner fails, run
        :func:`lowest_peak` from the first seed (the continuation's predictor) and verify its answer.

    Returns
    -------
    (PlanResult, bool)
        The plan and whether it is *good*: within tolerance, confirmed by a fresh simulation,
        and the command within ``limits``.
    """
    kw = dict(
        params=params, plane=plane, bounds=bounds, tolerance=tolerance, exact=exact,
        allow_recontact=allow_recontact, allow_slip=allow_slip, family=family, limits=limits,
    )  # fmt: skip
    r = _plan_or_none(target, seeds, **kw)
    if r is not None and _good(r, limits):
        return r, True
    active = limits is not None and getattr(limits, "active", False)
    if corrector and active and len(seeds):
        start = seeds.weights[0] if len(seeds) <= 2 else seeds.nearest(target, 1).weights[0]
        w = lowest_peak(start, target, params, plane, bounds, tolerance, limits, allow_recontact, allow_slip,
                        family=family)  # fmt: skip
        value = np.array([[x if x is not None else 0.0 for x in target.values()]])
        one = Seeds(w[None], value, np.zeros(1, int))
        opts = ExactOptions(n_seeds=1, min_seed_distance=0.0, retry_seeds=0)
        # polish the corrector's answer without the limits (a tiny minimum-norm step), then check them
        q = _plan_or_none(target, one, **dict(kw, exact=opts, limits=None))
        if q is not None and _good(q, limits):
            return q, True
        r = r if r is not None else q
    if r is None:  # no seed within the limits at all: plan without them to report the nearest throw
        r = plan(target, seeds, "exact", **dict(kw, limits=None))
    return r, False


def _vector(result: PlanResult) -> np.ndarray:
    """The family parameter vector of a plan (its weights for a fixed-basis family)."""
    x = getattr(result, "x", None)
    return np.array(result.weights if x is None else x, dtype=float)


def _plan_or_none(target: Target, seeds: Seeds, **kw: Any) -> PlanResult | None:
    try:
        return plan(target, seeds, "exact", **kw)
    except ParameterError:
        if kw.get("limits") is None:
            raise
        return None  # no seed within the limits


@dataclass
class SideReach:
    """One side of one variable's continuation.

    Attributes
    ----------
    variable : str
    sign : int, -1 or +1
    reach : float
        Largest change planned on this side (>= 0; m/s, deg or deg/s).
    failed_at : float or None
        The change that failed at the smallest step after the retries (None when the cap stopped the walk).
    stop : str
        "failure" (a real failure), "cap" (the search cap was reached) or "base" (the base point itself
        could not be planned).
    result : PlanResult or None
        The plan at ``reach`` (the base plan when reach is 0).
    path : list of (change, planned)
        Every change tried, in order, and whether it was planned.
    n_plans : int
        Planner calls made.
    """

    variable: str
    sign: int
    reach: float
    failed_at: float | None
    stop: str
    result: PlanResult | None
    path: list[tuple[float, bool]] = field(default_factory=list)
    n_plans: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "reach": self.reach,
            "failed_at": self.failed_at,
            "stop": self.stop,
            "n_plans": self.n_plans,
            "n_steps": sum(1 for _, ok in self.path if ok),
        }


@dataclass
class Reach:
    """The continuation reach of one variable: one-sided reaches and full width.

    Attributes
    ----------
    variable : str
    minus, plus : SideReach
    base : PlanResult
        The plan of the base point.
    """

    variable: str
    minus: SideReach
    plus: SideReach
    base: PlanResult

    @property
    def full(self) -> float:
        """minus + plus (units of the variable)."""
        return self.minus.reach + self.plus.reach

    def to_dict(self) -> dict[str, Any]:
        return {
            "minus": self.minus.reach,
            "plus": self.plus.reach,
            "full": self.full,
            "unit": _UNIT[self.variable],
            "minus_detail": self.minus.to_dict(),
            "plus_detail": self.plus.to_dict(),
        }


def _warm_seeds(path_w: list[np.ndarray], path_d: list[float], trial: float, value: np.ndarray) -> Seeds:
    """The previous solution and the linear predictor through the last two, as seeds."""
    ws = [path_w[-1]]
    if len(path_w) >= 2 and path_d[-1] != path_d[-2]:
        slope = (path_w[-1] - path_w[-2]) / (path_d[-1] - path_d[-2])
        ws.insert(0, path_w[-1] + slope * (trial - path_d[-1]))
    W = np.array(ws)
    return Seeds(W, np.tile(value, (len(W), 1)), np.zeros(len(W), dtype=int))


def continuation_reach(
    seeds: Seeds,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    base: Sequence[float] | None = None,
    variables: Sequence[str] = VARIABLES,
    bounds: Bounds | None = None,
    tolerance: Tolerance | None = None,
    exact: ExactOptions | None = None,
    limits: Any = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    steps: dict[str, tuple[float, float, float, float]] | None = None,
    base_result: PlanResult | None = None,
    family: Any = None,
    progress: ProgressCallback | None = None,
    workers: int = 1,
) -> dict[str, Reach]:
    """For each variable, the one-sided reaches from ``base`` by continuation (module docstring).

    Parameters
    ----------
    seeds : Seeds
        Seeds of the robot's torque family (e.g. an atlas, or :func:`project_seeds`).
    params, plane, bounds, tolerance, allow_recontact, allow_slip : as in :func:`pitchbot.plan.plan`
    base : (v m/s, d_b deg, omega deg/s), optional
        Default the paper's base point :data:`pitchbot.studies.BASE_POINT`.
    variables : names among "v", "direction_deg", "omega_deg_s"
    exact : ExactOptions, optional
        Options of the retries from other seeds (and of the base plan); the warm solves use the
        same with only the warm seeds.
    limits : pitchbot.families.Limits, optional
        Peak torque (N m) and rate (N m/s) limits every planned change must keep.
    steps : dict variable -> (first, smallest, largest step, cap), optional
        Default :data:`CONTINUATION_STEPS`.
    base_result : PlanResult, optional
        An already planned base throw (skips planning it).
    family : pitchbot.families.TorqueFamily, optional
        The torque family (default: the fixed-basis family of ``params``); seeds and solutions are
        its parameter vectors.
    progress : callable(done, total, what), optional
        One step per side of each variable.
    workers : int
        Walk the sides in this many processes at once (spawned; 1: in this process, in order).
        The walks are independent, so the answer is the same.

    Returns
    -------
    dict of variable -> Reach

    Raises
    ------
    ParameterError
        An unknown variable name.
    """
    from pitchbot.studies import BASE_POINT

    params = params or RobotParams()
    base = tuple(float(x) for x in (base or BASE_POINT))
    exact = exact or ExactOptions()
    st = dict(CONTINUATION_STEPS, **(steps or {}))
    for var in variables:
        if var not in VARIABLES:
            raise ParameterError(f"variable {var!r} is not allowed; allowed: {', '.join(VARIABLES)}")
    warm_opts = ExactOptions(
        n_seeds=2, min_seed_distance=0.0, max_iter=exact.max_iter, goal=exact.goal, fd_step=exact.fd_step,
        dampings=exact.dampings, cluster_distance=exact.cluster_distance, select=exact.select,
        keep_branch=False, central=exact.central, retry_seeds=0,
    )  # fmt: skip
    kw = dict(
        params=params, plane=plane, bounds=bounds, tolerance=tolerance, limits=limits,
        allow_recontact=allow_recontact, allow_slip=allow_slip, family=family,
    )  # fmt: skip
    tell = progress or (lambda _d, _n, _w: None)
    total = 2 * len(variables)
    if base_result is None:
        base_result, base_good = plan_limited(Target(*base), seeds, exact=exact, **kw)
    else:
        base_good = _good(base_result, limits)
    jobs = [(var, sign) for var in variables for sign in (-1, 1)]
    done: dict[tuple[str, int], SideReach] = {}
    if not base_good:
        done = {(var, sign): SideReach(var, sign, 0.0, 0.0, "base", base_result) for var, sign in jobs}
    elif workers > 1 and len(jobs) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        # spawn, not fork: numba's OpenMP threading layer refuses a forked child; each child loads the
        # engine from numba's cache and gets its side's arguments pickled
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(int(workers), len(jobs)), mp_context=ctx) as pool:
            args = (base, base_result, seeds)
            futs = {
                pool.submit(_walk_side, var, sign, *args, st[var], exact, warm_opts, kw): (var, sign)
                for var, sign in jobs
            }
            for fut in as_completed(futs):
                done[futs[fut]] = fut.result()
                var, sign = futs[fut]
                tell(len(done), total, f"reach of {var} {'-+'[(sign + 1) // 2]}: {done[futs[fut]].reach:.4g}")
    else:
        for i, (var, sign) in enumerate(jobs):
            side_name = f"reach of {var} {'-+'[(sign + 1) // 2]}"
            tell(i, total, side_name)

            def note(msg: str, _i: int = i, _name: str = side_name) -> None:
                tell(_i, total, f"{_name}: {msg}")

            done[(var, sign)] = _walk_side(var, sign, base, base_result, seeds, st[var], exact, warm_opts, kw,
                                           note)  # fmt: skip
    out = {var: Reach(var, done[(var, -1)], done[(var, 1)], base_result) for var in variables}
    tell(total, total, "reach done")
    return out


def _walk_side(
    var: str,
    sign: int,
    base: tuple[float, ...],
    base_result: PlanResult,
    seeds: Seeds,
    steps: tuple[float, float, float, float],
    exact: ExactOptions,
    warm_opts: ExactOptions,
    kw: dict[str, Any],
    note: Any = None,
) -> SideReach:
    """One side of one variable's continuation (module docstring); ``kw`` as :func:`plan_limited`'s."""
    k = VARIABLES.index(var)
    first, smallest, largest, cap = steps
    path_w = [_vector(base_result)]
    path_d = [0.0]
    path: list[tuple[float, bool]] = []
    best = base_result
    current, step, n_plans = 0.0, first, 0
    failed_at: float | None = None
    stop = "cap"
    refine = False  # after the real failure: halve the step REFINE times more, warm starts only
    while current < cap - 1e-12:
        trial = min(current + step, cap)
        t = list(base)
        t[k] += sign * trial
        target = Target(*t)
        warm = _warm_seeds(path_w, path_d, trial, np.array(t))
        r, good = plan_limited(target, warm, exact=warm_opts, **kw)
        n_plans += 1
        if not good and not refine and step <= smallest * (1 + 1e-9):
            # retries from other seeds: the atlas's nearest and every solution on the path
            pool = seeds + Seeds(np.array(path_w), np.tile(np.array(t), (len(path_w), 1)),
                                 np.zeros(len(path_w), dtype=int))  # fmt: skip
            r, good = plan_limited(target, pool, exact=exact, **kw)
            n_plans += 1
        path.append((trial, good))
        if note is not None:
            note(f"{trial:.4g} {'ok' if good else 'failed'}")
        if good:
            current, best = trial, r
            path_w.append(_vector(r))
            path_d.append(trial)
        if refine:
            if not good:
                failed_at = trial
            step /= 2
            if step < smallest / 2**REFINE * (1 - 1e-9):
                break
        elif good:
            step = min(step * 1.6, largest)
        elif step <= smallest * (1 + 1e-9):
            failed_at, stop, refine = trial, "failure", True
            step = smallest / 2
        else:
            step = max(step / 2, smallest)
    return SideReach(var, sign, current, failed_at, stop, best, path, n_plans)


def project_seeds(
    seeds: Seeds,
    source: RobotParams,
    params: RobotParams,
    plane: str = "horizontal",
    bounds: Bounds | None = None,
    n_samples: int = 401,
    allow_recontact: bool = False,
    allow_slip: bool = True,
) -> Seeds:
    """Seeds of another torque family: each seed's command fitted in the new basis and simulated again.

    Parameters
    ----------
    seeds : Seeds
        Seeds of the robot ``source`` (e.g. the paper's atlas).
    source, params : RobotParams
        The robot of the seeds and the robot with the new family (same mechanics, other command).
    plane : str
    bounds : Bounds, optional
        The new family's weight box (the fitted weights are clipped into it; default the paper's rule).
    n_samples : int
        Time samples of the least-squares fit over [0, t_end].
    allow_recontact, allow_slip : bool
        Keep projected throws with re-contact / early slip.

    Returns
    -------
    Seeds
        The released projected throws with their new release values.
    """
    from pitchbot.plan import seeds_from_batch
    from pitchbot.simulate import simulate_batch
    from pitchbot.torque import torque_profile

    t = np.linspace(0.0, params.t_end, int(n_samples))
    bounds = bounds or Bounds.paper(params.n_weights)

    def design(robot: RobotParams) -> np.ndarray:  # (n_t, n_weights): each basis function sampled
        cols = [torque_profile(e, robot, t) - robot.hold_torque_value(plane) for e in np.eye(robot.n_weights)]
        return np.column_stack(cols)

    old = design(source) @ np.asarray(seeds.weights, dtype=float).T  # (n_t, N)
    fit = np.linalg.lstsq(design(params), old, rcond=None)[0].T
    W = bounds.clip(fit)
    return seeds_from_batch(simulate_batch(W, params, plane), allow_recontact, allow_slip)


# ----------------------------------------------------------------------------- checks and comparisons
def reference_check(result: PlanResult, plane: str | None = None) -> tuple[bool, np.ndarray]:
    """Re-simulate a plan with the tight scipy reference and compare with its target.

    Returns
    -------
    (bool, ndarray)
        Whether the reference's release lies within the plan's tolerance of the target, and the
        errors (reference - target: m/s, deg, deg/s; NaN where the target is free or no release).
    """
    from pitchbot.engine.reference import simulate_reference
    from pitchbot.plan import release_errors

    ref = simulate_reference(result.weights, result.params, plane or result.plane)
    if ref.release is None:
        return False, np.full(3, np.nan)
    rel = ref.release
    err = release_errors(np.array([rel.v, rel.direction_deg, rel.omega_deg_s]), result.target)
    free = ~result.target.mask
    err = np.where(free, np.nan, err)
    ok = bool(np.all(np.abs(err[~free]) <= result.tolerance.as_array()[~free]))
    return ok, err


@dataclass
class FamilyReach:
    """The continuation reach of one torque family under one set of limits (:func:`compare_families`).

    Attributes
    ----------
    label : str
        E.g. "rbf 4 (paper)", "rbf 8".
    family : TorqueFamily
    tau_max : float or None, N m
    mu : float
        Friction coefficient of the robot.
    reach : dict of Reach
    base_peak : float, N m
        Peak |tau| of the family's base throw.
    reference_ok : bool
        Every end throw re-simulated by the scipy reference lies within the planner tolerance.
    reference_errors : dict name -> errors (m/s, deg, deg/s)
    time_s : float
        Wall-clock time of :func:`family_reach`, s.
    cpu_s : float or None
        CPU time of this process, s (the walk workers of ``workers`` > 1 not counted):
        on a loaded machine the fairer measure of the work.
    """

    label: str
    family: Any
    tau_max: float | None
    mu: float
    reach: dict[str, Reach]
    base_peak: float
    reference_ok: bool
    reference_errors: dict[str, list[float]]
    time_s: float
    seeds: Any = None
    cpu_s: float | None = None

    def reachable(self, cell: Sequence[float] = REACH_CELL) -> ReachableSet:
        """The family's reachable set under ``tau_max``: its seeds (dense sample) and the end throws."""
        own = self.family.fixed_basis and self.family.robot0 == self.family.base
        ends = [side.result for r in self.reach.values() for side in (r.minus, r.plus)]
        return reachable_set(self.seeds, self.family.robot0, self.tau_max, ends, cell=cell, label=self.label,
                             family=None if own else self.family)  # fmt: skip

    def row(self) -> dict[str, Any]:
        """A flat table row: family, limits, each variable's minus/plus/full, checks."""
        out: dict[str, Any] = {
            "family": self.label, "n_basis": self.family.n_basis, "tau_max_Nm": self.tau_max, "mu": self.mu,
            "base_peak_Nm": self.base_peak,
        }  # fmt: skip
        for var, r in self.reach.items():
            out[f"{var}_minus"] = r.minus.reach
            out[f"{var}_plus"] = r.plus.reach
            out[f"{var}_full"] = r.full
        out["reference_ok"] = self.reference_ok
        out["time_s"] = self.time_s
        out["cpu_s"] = self.cpu_s
        return out


def family_reach(
    family: Any,
    atlas_seeds: Seeds,
    tau_max: float | None = None,
    plane: str = "horizontal",
    base: Sequence[float] | None = None,
    variables: Sequence[str] = ("v", "direction_deg"),
    tolerance: Tolerance | None = None,
    allow_slip: bool = True,
    label: str | None = None,
    n_random: int = 2000,
    n_project: int = 5000,
    reference: bool = True,
    seed: int = 0,
    progress: ProgressCallback | None = None,
    workers: int = 1,
) -> FamilyReach:
    """The continuation reach of one family, seeded from the base robot's atlas, under ``tau_max``.

    Parameters
    ----------
    family : pitchbot.families.TorqueFamily
    atlas_seeds : Seeds
        Seeds of the base robot's own family (e.g. its atlas); projected into ``family``
        (:func:`pitchbot.plan.family_seeds`) unless ``family`` is the robot's own.
    tau_max : float or None, N m
        Peak torque limit of every command (None: none).
    plane, base, variables, tolerance : as in :func:`continuation_reach`
    allow_slip : bool
        False: only throws whose disk does not slide before the last 1 ms (``--no-slip``).
    label : str, optional
    n_random, n_project, seed : seeds of the family (see :func:`pitchbot.plan.family_seeds`)
    reference : bool
        Re-simulate every end throw with the scipy reference.
    progress : callable(done, total, what), optional
    workers : int
        Sides walked at once in spawned processes (:func:`continuation_reach`).
    """
    import time

    from pitchbot.families import Limits, command_peaks
    from pitchbot.plan import family_seeds
    from pitchbot.studies import BASE_POINT

    t0, c0 = time.perf_counter(), time.process_time()
    base = tuple(base or BASE_POINT)
    robot = family.robot0
    own = family.fixed_basis and robot == family.base
    limits = Limits(tau_max=tau_max) if tau_max is not None else None
    seeds = atlas_seeds if own else family_seeds(
        family, plane, Target(*base), base_seeds=atlas_seeds, n_random=n_random, n_project=n_project,
        seed=seed, allow_slip=allow_slip,
    )  # fmt: skip
    bounds = Bounds(tuple(family.lower), tuple(family.upper))
    fam = None if own else family
    reach = continuation_reach(
        seeds, robot, plane, base, variables, bounds, tolerance, limits=limits, allow_slip=allow_slip,
        family=fam, progress=progress, workers=workers,
    )  # fmt: skip
    first = next(iter(reach.values()))
    errors: dict[str, list[float]] = {}
    ok_all = True
    if reference:
        ends = [("base", first.base)] + [
            (f"{v}{s}", side.result)
            for v, r in reach.items()
            for side, s in ((r.minus, "-"), (r.plus, "+"))
            if side.result is not None and side.reach > 0
        ]
        for name, res in ends:
            ok, err = reference_check(res, plane)
            ok_all &= ok
            errors[name] = [float(x) for x in err]
    return FamilyReach(
        label or f"{family.name} {family.n_basis}", family, tau_max, float(robot.mu), reach,
        command_peaks(first.base.params, first.base.weights)[0], ok_all, errors, time.perf_counter() - t0,
        seeds, time.process_time() - c0,
    )  # fmt: skip


def _row_of(r: Any) -> dict[str, Any]:
    """A :meth:`FamilyReach.row` (or such a row already, e.g. read back from JSON)."""
    return r.row() if isinstance(r, FamilyReach) else dict(r)


def reach_figure(rows: Sequence[Any], path: Any = None) -> Any:
    """Full widths by continuation against the torque family (bars) and against tau_max (lines).

    Parameters
    ----------
    rows : sequence of FamilyReach or of their :meth:`FamilyReach.row` dicts
        From :func:`family_reach`; rows of one family at several ``tau_max`` (N m) make its line.
        The bars compare the families at one tau_max, the one most rows share (each family's row
        nearest it), split into the minus (blue) and plus (orange) one-sided reaches.
    path : str or Path, optional
        Also write the figure here.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    from pitchbot.plots import shown
    from pitchbot.studies import PAPER_CHANGES

    rows = [_row_of(r) for r in rows]
    variables = [v for v in VARIABLES if rows and f"{v}_full" in rows[0]]
    fig = Figure(figsize=(5.0 * max(1, len(variables)), 7.5), layout="constrained")
    axes = fig.subplots(2, max(1, len(variables)), squeeze=False)
    labels = list(dict.fromkeys(r["family"] for r in rows))

    def tau(r: dict[str, Any]) -> float:
        return np.inf if r.get("tau_max_Nm") is None else float(r["tau_max_Nm"])

    taus = [round(tau(r), 12) for r in rows]
    common = max(set(taus), key=taus.count) if taus else np.inf
    for j, var in enumerate(variables):
        ax = axes[0, j]
        for i, lab in enumerate(labels):
            r0 = min((r for r in rows if r["family"] == lab), key=lambda r: abs(tau(r) - common))
            lo, hi = r0[f"{var}_minus"], r0[f"{var}_plus"]
            ax.bar(i, lo, color="tab:blue", label="minus" if i == 0 else None)
            ax.bar(i, hi, bottom=lo, color="tab:orange", label="plus" if i == 0 else None)
        if var in PAPER_CHANGES:
            ax.axhline(PAPER_CHANGES[var], color="k", ls="--", lw=1, label="paper's change")
        ax.set_xticks(range(len(labels)), labels, rotation=20)
        ax.set_ylabel(f"full width [{_UNIT[var]}]")
        at = f", tau_max {common:.4g} N m" if np.isfinite(common) else ""
        ax.set_title(f"reach of {var} by family{at}", fontsize=10)
        ax.legend(fontsize=8)
        ax = axes[1, j]
        for lab in labels:
            mine = [r for r in rows if r["family"] == lab and r.get("tau_max_Nm") is not None]
            mine.sort(key=tau)
            if mine:
                ax.plot([tau(r) for r in mine], [r[f"{var}_full"] for r in mine], "o-", label=lab)
        if var in PAPER_CHANGES:
            ax.axhline(PAPER_CHANGES[var], color="k", ls="--", lw=1, label="paper's change")
        ax.set_xlabel("tau_max [N m]")
        ax.set_ylabel(f"full width [{_UNIT[var]}]")
        ax.set_title(f"reach of {var} against the peak-torque limit")
        ax.legend(fontsize=8)
    return shown(fig, path)


# ----------------------------------------------------------------------------- the reachable set


@dataclass
class ReachableSet:
    """The (v, d_b, omega) a family reaches under its limits, from a dense sample and boundary points.

    Attributes
    ----------
    label : str
    points : (N, 3) ndarray
        Release values (m/s, deg, deg/s) of every throw within the limits (dense search) and the
        planners' boundary points (the continuation's end throws).
    cell : (3,) ndarray
        Grid cell (m/s, deg, deg/s).
    n_cells : int
        Occupied cells.
    volume : float
        n_cells times the cell volume, m/s * deg * deg/s (an outer estimate at this resolution).
    base : (3,) ndarray
    """

    label: str
    points: np.ndarray
    cell: np.ndarray
    n_cells: int
    volume: float
    base: np.ndarray

    def slice(self, fixed: str, half_width: float | None = None) -> np.ndarray:
        """The points within one cell (or ``half_width``) of the base point in variable ``fixed``,
        projected on the other two, shape (k, 2)."""
        k = VARIABLES.index(fixed)
        hw = self.cell[k] if half_width is None else half_width
        keep = np.abs(self.points[:, k] - self.base[k]) <= hw
        others = [i for i in range(3) if i != k]
        return self.points[keep][:, others]

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "n_points": len(self.points), "cell": self.cell.tolist(),
                "n_cells": self.n_cells, "volume": self.volume, "unit": "m/s * deg * deg/s"}  # fmt: skip


def reachable_set(
    seeds: Seeds,
    params: RobotParams,
    tau_max: float | None = None,
    boundary: Sequence[PlanResult] = (),
    base: Sequence[float] | None = None,
    cell: Sequence[float] = REACH_CELL,
    label: str = "",
    family: Any = None,
) -> ReachableSet:
    """The reachable set of a family: its dense sample within ``tau_max`` plus boundary points.

    Parameters
    ----------
    seeds : Seeds
        A dense search of the family (an atlas, :func:`pitchbot.plan.family_seeds`): parameter
        vectors and release values.
    params : RobotParams
        The family's robot (for the peaks of fixed-basis families).
    tau_max : float or None, N m
        Keep only commands whose peak |tau| is within it.
    boundary : sequence of PlanResult
        Planned throws on the boundary (e.g. each Reach side's ``result``), added to the points.
    base : (v, d_b, omega), optional
        Default the paper's base point.
    cell : (3,) m/s, deg, deg/s
    label : str
    family : TorqueFamily, optional
        The seeds' family (default: the fixed-basis family of ``params``).
    """
    from pitchbot.families import Limits, family_of
    from pitchbot.studies import BASE_POINT

    fam = family or family_of(params)
    vals = np.asarray(seeds.values, dtype=float)
    if tau_max is not None and len(vals):
        keep = fam.feasible(np.asarray(seeds.weights, dtype=float), Limits(tau_max=tau_max))
        vals = vals[keep]
    extra = [np.asarray(r.achieved, dtype=float) for r in boundary if r is not None and r.ok]
    pts = np.vstack([vals.reshape(-1, 3)] + ([np.array(extra)] if extra else []))
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    c = np.asarray(cell, dtype=float)
    if np.any(c <= 0) or c.shape != (3,):
        raise ParameterError(f"cell {list(cell)!r} is not allowed; allowed: three sizes > 0 (m/s, deg, deg/s"
                             ")")  # fmt: skip
    n_cells = len(np.unique(np.floor(pts / c).astype(np.int64), axis=0)) if len(pts) else 0
    return ReachableSet(label, pts, c, int(n_cells), float(n_cells * np.prod(c)),
                        np.asarray(base or BASE_POINT, dtype=float))  # fmt: skip


def reachable_figure(sets: Sequence[ReachableSet], path: Any = None) -> Any:
    """The paper's Fig. 7 (b)-(d) through the base point, each family's slice with its boundary.

    Three panels: v-d_b at the base omega, v-omega at the base d_b, d_b-omega at the base v
    (slabs one cell thick); each family's points and the convex hull of its slice drawn as the
    boundary; the base point marked.
    """
    from matplotlib.figure import Figure

    from pitchbot.plots import shown

    fig = Figure(figsize=(15, 4.8), layout="constrained")
    axes = fig.subplots(1, 3)
    names = {"v": "v [m/s]", "direction_deg": "d_b [deg]", "omega_deg_s": "omega [deg/s]"}
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]
    for ax, fixed in zip(axes, ("omega_deg_s", "direction_deg", "v"), strict=True):
        others = [v for v in VARIABLES if v != fixed]
        for i, rs in enumerate(sets):
            col = colors[i % len(colors)]
            sl = rs.slice(fixed)
            ax.plot(sl[:, 0], sl[:, 1], ".", ms=2, color=col, alpha=0.4)
            if len(sl) >= 3:
                try:
                    from scipy.spatial import ConvexHull

                    hull = ConvexHull(sl)
                    ring = np.append(hull.vertices, hull.vertices[0])
                    ax.plot(sl[ring, 0], sl[ring, 1], "-", color=col,
                            label=f"{rs.label} ({len(sl)} throws)")  # fmt: skip
                except Exception:  # noqa: BLE001 - a degenerate slice: points only
                    ax.plot([], [], "-", color=col, label=f"{rs.label} ({len(sl)} throws)")
        if sets:
            b = sets[0].base
            i0, i1 = VARIABLES.index(others[0]), VARIABLES.index(others[1])
            ax.plot(b[i0], b[i1], "k*", ms=12, label="base point")
        ax.set_xlabel(names[others[0]])
        ax.set_ylabel(names[others[1]])
        ax.set_title(f"slice at the base {names[fixed].split(' ')[0]}")
        ax.legend(fontsize=7)
    return shown(fig, path)
