"""The exact planner (beyond the paper): solve the release equations for the weights.

The release map W -> (v, d_b, omega) is smooth on each *branch* (a fixed mode
sequence: release from the finger-link or from the fingertip, ...) and has
kinks where the branch changes.  With n_w = 4 weights and 3 targets the
solutions form a one-parameter family, so the planner:

1. takes several seeds (nearest atlas throws by J, at least ``min_seed_distance``
   apart in weight space so that they explore different parts of the family);
2. from each seed runs a bounded, damped Gauss-Newton (Levenberg-Marquardt)
   iteration on the residuals scaled by the tolerances,
   r_k = (achieved_k - target_k) / tol_k (direction on the circle):

   * the Jacobian is a forward finite difference (step ``fd_step``; central
     with ``central=True``), all perturbed throws in one batch call of the
     compiled engine;
   * the step is the minimum-norm damped solution
     dW = -J^T (J J^T + lambda s I)^-1 r over the weights not held at a bound
     (s = trace(J J^T) / m): first the undamped step and its half; if neither
     lowers |r|, the damped steps of all ``dampings`` (and their halves) in one
     batch, the best valid trial kept (a line search along the damping path);
   * a trial is valid when it releases the disk, has no re-contact (and no slip
     if ``mu`` is set) unless allowed, and, with ``keep_branch``, releases from
     the same contact mode as the seed: the solver stays on its branch;
   * it stops when every |r_k| <= ``goal`` (default 0.01, a hundred times inside
     the tolerance) or no trial lowers |r|;
   if no seed converges, up to ``retry_seeds`` more seeds (nearest by J, closer
   together) are tried until one does;
3. clusters the converged answers by weight distance (``cluster_distance``) into
   distinct solutions and picks one by the rule ``select``: ``"peak-torque"``
   (default: the smallest peak |torque| of the command), ``"nearest-seed"``
   (smallest weight change from its seed) or ``"first"``;
4. simulates the chosen weights again from scratch (:func:`pitchbot.simulate`)
   and checks them against the tolerance.

A target no seed reaches gets status ``"unreachable"`` with the nearest throw
found (smallest largest scaled residual) and its errors; never a silent bad result.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pitchbot.families import Limits, TorqueFamily, family_of
from pitchbot.params import ParameterError, RobotParams
from pitchbot.plan.criterion import (
    Bounds,
    Evaluator,
    Gains,
    PlanResult,
    Seeds,
    Target,
    Tolerance,
    angle_diff,
    criterion,
    verify_plan,
)
from pitchbot.simulate import EngineOptions
from pitchbot.torque import peak_torque

__all__ = ["ExactOptions", "plan_exact", "solve_from_seed"]

SELECTION_RULES = ("peak-torque", "nearest-seed", "first")


@dataclass(frozen=True)
class ExactOptions:
    """Settings of the exact planner (see the module docstring).

    Parameters
    ----------
    n_seeds : int
        Seeds tried (nearest atlas throws by J).
    min_seed_distance : float
        Smallest weight distance between two seeds.
    max_iter : int
        Gauss-Newton iterations per seed.
    goal : float
        Stop when every residual is within ``goal`` times its tolerance.
    fd_step : float
        Finite-difference step on the weights.
    dampings : tuple of float
        Relative dampings lambda tried at each iteration.
    cluster_distance : float
        Two answers closer than this (Euclidean, weights) are the same solution.
    select : str
        Rule to pick among solutions: "peak-torque", "nearest-seed" or "first".
    keep_branch : bool
        Reject steps that change the seed's release mode.
    central : bool
        Central differences (2 n_w throws per Jacobian) instead of forward ones (n_w throws).
    max_solutions : int or None
        Stop trying seeds once this many distinct solutions are found (None: try all).
    retry_seeds : int
        When no seed converged: try this many more seeds, the next nearest by J at least
        ``retry_distance`` apart (0: no retry).
    retry_distance : float
    """

    n_seeds: int = 8
    min_seed_distance: float = 0.15
    max_iter: int = 25
    goal: float = 0.01
    fd_step: float = 1e-6
    dampings: tuple[float, ...] = (0.0, 1e-3, 1e-2, 1e-1, 1.0)
    cluster_distance: float = 0.02
    select: str = "peak-torque"
    keep_branch: bool = True
    central: bool = False
    max_solutions: int | None = None
    retry_seeds: int = 16
    retry_distance: float = 0.05

    def __post_init__(self) -> None:
        if self.select not in SELECTION_RULES:
            raise ParameterError(
                f"selection rule {self.select!r} is not allowed; allowed: {', '.join(SELECTION_RULES)}"
            )
        if self.n_seeds < 1 or self.max_iter < 1:
            raise ParameterError("n_seeds and max_iter must be >= 1")


@dataclass
class SeedRun:
    """Outcome of the solver from one seed."""

    weights: np.ndarray
    values: np.ndarray
    residual: np.ndarray  # scaled, over the set variables
    iterations: int
    converged: bool
    seed: np.ndarray
    status: int
    history: np.ndarray | None = None  # J at the start and after every iteration

    @property
    def worst(self) -> float:
        return float(np.max(np.abs(self.residual))) if self.residual.size else 0.0


def _scaled_residual(values: np.ndarray, target: Target, tol: Tolerance) -> np.ndarray:
    """(..., m) residuals over the set variables, scaled by the tolerances; NaN if not released."""
    t = target.as_array()
    err = values - np.where(target.mask, t, 0.0)
    err[..., 1] = angle_diff(values[..., 1], np.nan_to_num(t[1]))
    return (err / tol.as_array())[..., target.mask]


def solve_from_seed(
    w0: np.ndarray,
    target: Target,
    evaluator: Evaluator,
    bounds: Bounds,
    tolerance: Tolerance,
    options: ExactOptions,
) -> SeedRun:
    """Bounded damped Gauss-Newton from one seed (see the module docstring).

    Parameters
    ----------
    w0 : (n_weights,) seed weights (clipped into the bounds)
    target, evaluator, bounds, tolerance, options : as in :func:`plan_exact`
    """
    lo, hi = bounds.lo, bounds.hi
    w = bounds.clip(np.asarray(w0, dtype=float))
    vals, valid, status = evaluator(w[None])
    seed = w.copy()
    if not valid[0]:
        return SeedRun(w, vals[0], np.full(int(target.mask.sum()), np.inf), 0, False, seed, int(status[0]))
    branch = int(status[0])
    v = vals[0]
    r = _scaled_residual(v, target, tolerance)
    history = [float(criterion(v, target))]
    n = w.size
    h = options.fd_step
    dampings = np.asarray(options.dampings, dtype=float)
    it = 0
    while it < options.max_iter and np.max(np.abs(r)) > options.goal:
        it += 1
        jac = _jacobian(w, r, target, evaluator, lo, hi, tolerance, branch, h, options.central)
        # hold weights at a bound when the Gauss-Newton gradient pushes them out
        grad = jac.T @ r
        held = ((w <= lo + 1e-12) & (grad > 0)) | ((w >= hi - 1e-12) & (grad < 0))
        free = ~held & np.any(jac != 0, axis=0)
        if not free.any():
            break
        Jf = jac[:, free]
        rhs = -r
        rows, vals = _limit_rows(w, evaluator, free, h)
        if rows:
            # limits that are (nearly) active: keep the peak at 0.999 of the limit to first order
            # (gradient projection), so the step walks along the constraint instead of into it
            Jf = np.vstack([Jf, *rows])
            rhs = np.concatenate([rhs, vals])
        JJ = Jf @ Jf.T
        scale = np.trace(JJ) / max(JJ.shape[0], 1)
        eye = np.eye(JJ.shape[0])
        norm_r = float(np.linalg.norm(r))
        step = None
        # first the undamped step and its half; only if both fail, the damped ones
        for group in (dampings[:1], dampings[1:]):
            trials = []
            for lam in group:
                y = np.linalg.lstsq(JJ + lam * scale * eye, rhs, rcond=None)[0]
                dw = np.zeros(n)
                dw[free] = Jf.T @ y
                trials.append(np.clip(w + dw, lo, hi))
                trials.append(np.clip(w + 0.5 * dw, lo, hi))
            if not trials:
                continue
            T = np.vstack(trials)
            tv, tvalid, tst = evaluator(T)
            tr = _scaled_residual(tv, target, tolerance)
            ok = tvalid & ((not options.keep_branch) | (tst == branch)) & np.all(np.isfinite(tr), axis=1)
            norms = np.where(ok, np.linalg.norm(tr, axis=1), np.inf)
            best = int(np.argmin(norms))
            if np.isfinite(norms[best]) and norms[best] < norm_r:
                step = (T[best], tv[best], tr[best])
                break
        if step is None:
            break
        w, v, r = step
        history.append(float(criterion(v, target)))
    converged = bool(np.max(np.abs(r)) <= 1.0)
    return SeedRun(w, v, r, it, converged, seed, branch, np.array(history))


LIMIT_ACTIVE = 0.99  # a limit counts as active from this fraction of it
LIMIT_AIM = 0.999  # the constrained step aims the peak at this fraction of the limit


def _limit_rows(w, evaluator, free, h):
    """Rows and right-hand sides of the active torque limits, scaled like the residuals.

    The peak of a command is a max over time, so each local maximum of |tau(t)| (or
    |dtau/dt|) on a grid of 4,001 times that lies above ``LIMIT_ACTIVE`` of its limit is one
    constraint (a flattened command has several).  By the envelope theorem the gradient of a
    local maximum is the gradient of |tau(t_j)| at its time t_j: forward differences over
    the free parameters (no throw is simulated).  Each row asks for the change that takes
    the maximum to ``LIMIT_AIM`` of the limit; rows and values are over 1e-4 of the limit.
    """
    from pitchbot.families import command_values

    lim = getattr(evaluator, "limits", None)
    fam = getattr(evaluator, "family", None)
    if lim is None or fam is None:
        return [], np.zeros(0)
    robot, weights = fam.split(w)
    t = np.linspace(0.0, robot.t_end, 4001)
    rows, vals = [], []
    for deriv, cap in enumerate((lim.tau_max, lim.tau_rate_max)):
        if cap is None:
            continue
        f = command_values(robot, weights, t, deriv)
        a = np.abs(f)
        inner = (a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])
        peaks = np.concatenate([[a[0] >= a[1]], inner, [a[-1] >= a[-2]]]) & (a >= LIMIT_ACTIVE * cap)
        idx = np.flatnonzero(peaks)
        if idx.size == 0:
            continue
        idx = idx[np.argsort(-a[idx])][:8]
        tj = t[idx]
        base = np.abs(command_values(robot, weights, tj, deriv))
        grads = np.zeros((idx.size, w.size))
        for k in np.flatnonzero(free):
            wk = w.copy()
            wk[k] += h
            rk, qk = fam.split(wk)
            grads[:, k] = (np.abs(command_values(rk, qk, tj, deriv)) - base) / h
        unit = 1e-4 * cap
        for j in range(idx.size):
            rows.append(grads[j, free][None, :] / unit)
            vals.append((LIMIT_AIM * cap - base[j]) / unit)
    return rows, np.array(vals)


def _jacobian(w, r, target, evaluator, lo, hi, tolerance, branch, h, central):
    """d(scaled residual)/dW by finite differences, all perturbed throws in one batch.

    Steps go inward at a bound; a perturbed throw that leaves the branch or
    is invalid is replaced by the one-sided difference on the other side
    (a zero column if both sides fail).
    """
    n = w.size
    E = np.eye(n) * h
    plus = np.minimum(w + E, hi)
    at_hi = (hi - w) < h
    plus[at_hi] = (w - E)[at_hi]  # forward step would leave the box: step backwards
    rows = [plus]
    if central:
        rows.append(np.maximum(w - E, lo))
    pv, pvalid, pst = evaluator(np.vstack(rows))
    ok = pvalid & (pst == branch)
    res = _scaled_residual(pv, target, tolerance)
    dp = (plus - w).diagonal()
    jac = np.zeros((r.size, n))
    for i in range(n):
        fwd = (res[i] - r) / dp[i] if ok[i] and dp[i] != 0 else None
        if central:
            dm = w[i] - rows[1][i, i]
            bwd = (r - res[n + i]) / dm if ok[n + i] and dm != 0 else None
            if fwd is not None and bwd is not None and dp[i] > 0:
                jac[:, i] = (res[i] - res[n + i]) / (dp[i] + dm)
                continue
            fwd = fwd if fwd is not None else bwd
        if fwd is not None:
            jac[:, i] = fwd
    return jac


def _cluster(runs: list[SeedRun], distance: float) -> list[SeedRun]:
    """One representative per group of converged answers closer than ``distance`` (best residual kept)."""
    reps: list[SeedRun] = []
    for run in sorted(runs, key=lambda s: s.worst):
        if all(np.linalg.norm(run.weights - o.weights) >= distance for o in reps):
            reps.append(run)
    return reps


def plan_exact(
    target: Target,
    seeds: Seeds,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    bounds: Bounds | None = None,
    tolerance: Tolerance | None = None,
    gains: Gains | None = None,
    options: ExactOptions | None = None,
    engine: EngineOptions | None = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    family: TorqueFamily | None = None,
    limits: Limits | None = None,
) -> PlanResult:
    """Solve the release equations for the weights (exact planner).

    Parameters
    ----------
    target : Target
        Wanted (v m/s, direction deg, omega deg/s); None entries are free.
    seeds : Seeds
        Candidate start points (e.g. an atlas via :func:`pitchbot.plan.seeds_from_atlas`);
        the ``options.n_seeds`` nearest by J are used.
    params : RobotParams, optional
    plane : str
    bounds : Bounds, optional
        Box on the weights (default: the paper's 0 <= w1 <= 1, -1 <= w2..wn <= 1).
    tolerance : Tolerance, optional
    gains : Gains, optional
        Only used to rank seeds and report J.
    options : ExactOptions, optional
    engine : EngineOptions, optional
    allow_recontact, allow_slip : bool
        Accept throws whose disk touches the link again after release / that need more friction than mu.
        allow_slip (default true, as the CLI without ``--no-slip``): accept throws that slide
        (with a finite ``mu``) earlier than 1 ms before release; false asks for throws that
        never slide before their last millisecond.
    family : TorqueFamily, optional
        The torque family solved over (default: the robot's own, weights only); seeds and
        bounds are then the family's parameter vectors (:mod:`pitchbot.families`).
    limits : Limits, optional
        Peak torque (N m) and rate (N m/s) limits, a constraint of the solve: seeds and
        trial steps outside them are invalid, so the solver only walks through commands
        within them (a constrained solve, never a clipped torque).

    Returns
    -------
    PlanResult
        ``status`` "ok" (verified within tolerance) or "unreachable" (nearest throw found).
    """
    t0 = time.perf_counter()
    fam = family or family_of(params or RobotParams())
    params = fam.robot0
    bounds = bounds or Bounds(tuple(fam.lower), tuple(fam.upper))
    tolerance = tolerance or Tolerance()
    options = options or ExactOptions()
    if seeds.weights.shape[1] != fam.size:
        raise ParameterError(
            f"seeds have {seeds.weights.shape[1]} weights but the robot has {fam.size} "
            "basis functions" + ("" if fam.fixed_basis else " and basis parameters")
        )
    ev = Evaluator(params, plane, engine, allow_recontact, allow_slip, family=fam, limits=limits)
    if ev.limits is not None:
        # only seeds within the limits can start the constrained solve
        pool = seeds.nearest(target, 20 * (options.n_seeds + options.retry_seeds), gains)
        keep = fam.feasible(bounds.clip(pool.weights), ev.limits)
        seeds = Seeds(pool.weights[keep], pool.values[keep], pool.status[keep])
    start = seeds.nearest(target, options.n_seeds, gains, options.min_seed_distance)
    if len(start) == 0:
        start = seeds.nearest(target, options.n_seeds, gains)
    runs: list[SeedRun] = []
    for w0 in start.weights:
        runs.append(solve_from_seed(w0, target, ev, bounds, tolerance, options))
        if options.max_solutions is not None:
            good = _cluster([s for s in runs if s.converged], options.cluster_distance)
            if len(good) >= options.max_solutions:
                break
    if options.retry_seeds > 0 and not any(s.converged for s in runs):
        more = seeds.nearest(target, options.n_seeds + options.retry_seeds, gains, options.retry_distance)
        tried = start.weights
        for w0 in more.weights:
            if len(tried) and np.min(np.linalg.norm(tried - w0, axis=1)) < 1e-12:
                continue
            runs.append(solve_from_seed(w0, target, ev, bounds, tolerance, options))
            if runs[-1].converged:
                break
    iterations = sum(s.iterations for s in runs)
    solutions = _cluster([s for s in runs if s.converged], options.cluster_distance)
    if options.select == "peak-torque":
        solutions.sort(key=lambda s: peak_torque(fam.weights(s.weights), fam.robot(s.weights)))
    elif options.select == "nearest-seed":
        solutions.sort(key=lambda s: float(np.linalg.norm(s.weights - s.seed)))
    chosen = None
    for s in solutions:
        robot, w = fam.split(s.weights)
        throw, ach, err, J, ok = verify_plan(
            w, target, robot, plane, tolerance, gains, engine, allow_recontact, allow_slip, limits
        )
        if ok:
            chosen = (s, throw, ach, err, J)
            break
    if chosen is not None:
        s, throw, ach, err, J = chosen
        status, msg = (
            "ok",
            (
                f"planned within tolerance; {len(solutions)} distinct solution(s) from {len(runs)} seed(s), "
                f"chosen by {options.select}"
            ),
        )
    else:
        finite = [s for s in runs if np.all(np.isfinite(s.residual))]
        if not finite:
            finite = runs
        s = min(finite, key=lambda s: s.worst) if finite else None
        if s is None:
            if ev.limits is not None:
                raise ParameterError(
                    "no seed within the torque limits "
                    f"(tau_max {ev.limits.tau_max}, tau_rate_max {ev.limits.tau_rate_max}); allowed: limits "
                    "that some seed meets (seeds from pitchbot.plan.family_seeds with the same limits)"
                )
            raise ParameterError("no seeds to start from; allowed: an atlas with released throws")
        robot, w = fam.split(s.weights)
        throw, ach, err, J, _ = verify_plan(
            w, target, robot, plane, tolerance, gains, engine, allow_recontact, allow_slip, limits
        )
        status, msg = (
            "unreachable",
            (
                f"target not reached within tolerance from {len(runs)} seed(s); nearest throw found "
                f"is {s.worst:.3g} tolerances off in its worst variable"
            ),
        )
    return PlanResult(
        target=target,
        weights=np.array(fam.weights(s.weights)),
        achieved=ach,
        errors=err,
        J=J,
        method="exact",
        iterations=iterations,
        status=status,
        within_tolerance=status == "ok",
        throw=throw,
        params=fam.robot(s.weights),
        plane=plane,
        tolerance=tolerance,
        solutions=np.array([q.weights for q in solutions]) if solutions else np.zeros((0, fam.size)),
        n_solutions=len(solutions),
        n_throws=ev.n_throws + 1,
        time_s=time.perf_counter() - t0,
        selection=options.select,
        message=msg,
        seed_weights=np.array(s.seed),
        history=s.history,
        family=fam,
        x=np.array(s.weights),
        limits=limits,
    )
