"""The paper's planner: simulated annealing on the criterion J (eq. 9).

The paper gives only the criterion, J = K_v |v_d - v| + K_d |d_d - d_b| +
K_omega |omega_d - omega| with K_v = 100, K_d = 10, K_omega = 0.1, and that the
search starts from the closest global-search throw.  The schedule here is our
choice (:class:`AnnealSchedule`, defaults in brackets):

* **start**: the seed of smallest J (the nearest atlas throw), W_0, J_0.
* **iterations**: N [3000]; one proposal, one simulated throw per iteration.
* **temperature**: geometric cooling T_k = T_0 (T_N / T_0)^(k / N) from
  T_0 = ``t0_fraction`` * J_0 [0.2 J_0] to T_N = ``t_final`` [1e-4, in units of J].
* **neighbour**: W' = W + sigma_k z, z ~ N(0, I) from a seeded
  :class:`numpy.random.Generator`, reflected back into the weight bounds
  (paper bounds 0 <= w1 <= 1, -1 <= w2..wn <= 1 unless changed).  The step
  starts at sigma_0 = ``step`` [0.02, a fifth of the paper's grid step] and
  adapts every ``adapt_every`` [50] iterations: times ``adapt_factor`` [1.5]
  when more than 40 % of the proposals were accepted, divided by it when
  fewer than 15 % were, kept within [``step_min``, ``step``] = [1e-7, 0.02].
* **acceptance**: Metropolis: always when J' <= J, else with probability
  exp(-(J' - J) / T_k).  A proposal that does not release the disk, has
  re-contact (or slip when mu is set), unless allowed, has J' = inf and is refused.
* **answer**: the best throw visited.  J of the current state is recorded at
  every iteration (``history``, N + 1 values with the start) together with
  the best so far (``best_history``).

Same seed, same numbers: all randomness comes from ``numpy.random.default_rng(seed)``.

Other torque families (beyond the paper)
----------------------------------------
The schedule above is the paper-family default (four fixed Gaussians), kept bit for bit.
For every other family (``step_scale``, ``restarts``, ``stop_at_tolerance`` left at None,
"auto") the annealing changes in three ways, because a family's parameters live on
different scales (spline coefficients in [-2, 2], centres and widths in seconds) and one
chain from one seed often stalls in a branch that cannot reach the target:

* **per-parameter steps** (``step_scale="bounds"``): parameter i moves by
  sigma_k s_i z_i with s_i = (hi_i - lo_i) / 2, the half-width of its box (1 for a
  weight in [-1, 1], 2 for a spline coefficient, t_end / 2 for a centre);
* **restarts** (``restarts`` = R [4 for a fixed basis, 1 with free centres/widths]): the
  N iterations are split into R legs of N / R (the remainder to the last); legs 1 .. R-1
  start from the R - 1 nearest valid seeds (at least 0.15 apart in parameters divided by
  s_i), each with its own cooling from 0.2 J of its start and the step reset to ``step``;
  the last leg starts from the best throw found so far (a polishing leg, cooled from 0.2
  of its J);
* **stop at tolerance** (``stop_at_tolerance``): the search ends as soon as the best
  throw is within the planner tolerance.

Measured (12 benchmark targets, 3000 iterations, load 8-22; differences of one or two
targets): rbf6 17 % -> 25 % within tolerance and median time 1.9 -> 0.8 s; rbf4 with free
centres 25 % with one leg, 8 % with four (so free-basis families keep one leg: each leg of
a longer vector needs the iterations); spline8 0 % -> 0 % (median J 1.36 -> 0.79; four of
its twelve targets lie outside what spline8 reaches in its +-2 box without re-contact, see
:class:`pitchbot.families.SplineFamily`).  Tried and not kept: one leg with the scaled
steps, faster step adaptation (every 20), 2 legs, a longer polishing leg (1/2 or 3/4 of N):
none did better on these targets.
"""

from __future__ import annotations

import math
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
    criterion,
    release_errors,
    verify_plan,
)
from pitchbot.simulate import EngineOptions

__all__ = ["AnnealSchedule", "plan_anneal"]


@dataclass(frozen=True)
class AnnealSchedule:
    """Schedule of the simulated annealing (see the module docstring).

    Parameters
    ----------
    iterations : int
    t0_fraction : float
        Start temperature as a fraction of the start J.
    t_final : float
        Final temperature, units of J.
    step : float
        Initial (and largest) neighbour step, weight units.
    step_min : float
        Smallest neighbour step.
    adapt_every : int
        Iterations between step adaptations.
    adapt_factor : float
        Factor of one adaptation.
    stop_J : float
        Stop early when the best J falls below this (0: never).
    step_scale : {"weights", "bounds"} or None
        "weights": one step for every parameter (the paper's); "bounds": parameter i's step
        times the half-width of its box; None: "weights" for the paper's family (fixed rbf,
        4 Gaussians), "bounds" for any other.
    restarts : int or None
        Legs of the search (module docstring); None: 1 for the paper's family and for families
        with free centres/widths, 4 for the other fixed-basis families.
    stop_at_tolerance : bool or None
        End when the best throw is within tolerance; None: False for the paper's family,
        True otherwise.
    """

    def resolved(self, family: TorqueFamily) -> AnnealSchedule:
        """The schedule with every None ("auto") setting decided for ``family``."""
        from dataclasses import replace

        paper = is_paper_family(family)
        return replace(
            self,
            step_scale=self.step_scale or ("weights" if paper else "bounds"),
            restarts=self.restarts
            or (1 if paper or not family.fixed_basis else min(DEFAULT_RESTARTS, self.iterations)),
            stop_at_tolerance=(not paper) if self.stop_at_tolerance is None else self.stop_at_tolerance,
        )

    iterations: int = 3000
    t0_fraction: float = 0.2
    t_final: float = 1e-4
    step: float = 0.02
    step_min: float = 1e-7
    adapt_every: int = 50
    adapt_factor: float = 1.5
    stop_J: float = 0.0
    step_scale: str | None = None
    restarts: int | None = None
    stop_at_tolerance: bool | None = None

    def __post_init__(self) -> None:
        if self.step_scale not in (None, "weights", "bounds"):
            raise ParameterError(
                f"step_scale {self.step_scale!r} is not allowed; allowed: None (auto), weights, bounds"
            )
        if self.restarts is not None and not 1 <= self.restarts <= self.iterations:
            raise ParameterError(
                f"restarts = {self.restarts!r}; allowed: an integer from 1 to iterations ({self.iterations})"
            )
        if self.iterations < 1:
            raise ParameterError(f"iterations = {self.iterations!r}; allowed: an integer >= 1")
        if not (self.t0_fraction > 0 and self.t_final > 0 and self.step > self.step_min > 0):
            raise ParameterError(
                "annealing schedule: allowed t0_fraction > 0, t_final > 0, step > step_min > 0"
            )
        if self.adapt_every < 1 or self.adapt_factor <= 1:
            raise ParameterError("annealing schedule: allowed adapt_every >= 1 and adapt_factor > 1")


#: Legs of the annealing for a family other than the paper's (AnnealSchedule.restarts).
DEFAULT_RESTARTS = 4
#: Smallest distance between two restart seeds, in box half-widths.
RESTART_DISTANCE = 0.15


def is_paper_family(family: TorqueFamily) -> bool:
    """True for the paper's family: fixed-basis Gaussians, four of them (the paper's schedule)."""
    return family.name == "rbf" and family.fixed_basis and family.n_basis == 4


def _reflect(w: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Reflect a point back into the box [lo, hi]."""
    span = hi - lo
    u = np.mod(w - lo, 2 * span)
    return lo + np.where(u > span, 2 * span - u, u)


def plan_anneal(
    target: Target,
    seeds: Seeds,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    bounds: Bounds | None = None,
    tolerance: Tolerance | None = None,
    gains: Gains | None = None,
    schedule: AnnealSchedule | None = None,
    seed: int | np.random.Generator | None = 0,
    engine: EngineOptions | None = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    family: TorqueFamily | None = None,
    limits: Limits | None = None,
) -> PlanResult:
    """Simulated annealing on J (the paper's method), from the nearest seed.

    Parameters
    ----------
    target : Target
        Wanted (v m/s, direction deg, omega deg/s); None entries are free (left out of J).
    seeds : Seeds
        Start candidates; the one of smallest J is the start.
    params, plane, bounds, tolerance : as in :func:`pitchbot.plan.plan_exact`
    gains : Gains, optional
        K_v, K_d, K_omega (default the paper's 100, 10, 0.1).
    schedule : AnnealSchedule, optional
    seed : int or numpy.random.Generator
        Randomness of the proposals and of the Metropolis test.
    engine : EngineOptions, optional
    allow_recontact, allow_slip : bool
        allow_slip (default true, as the CLI without ``--no-slip``): accept throws that slide
        (with a finite ``mu``) earlier than 1 ms before release; false asks for throws that
        never slide before their last millisecond.
    family : TorqueFamily, optional
        The torque family searched (default: the robot's own, weights only); the seeds
        and bounds are then the family's parameter vectors (:mod:`pitchbot.families`).
    limits : Limits, optional
        Peak torque (N m) and rate (N m/s) limits: a proposal outside them counts as
        invalid (J = inf), so every visited command, and the answer, is within them.

    Returns
    -------
    PlanResult
        With ``history`` (J of the current state per iteration) and ``best_history``;
        ``status`` "ok" when the best throw is within tolerance, else "unreachable".
    """
    t_start = time.perf_counter()
    fam = family or family_of(params or RobotParams())
    params = fam.robot0
    bounds = bounds or Bounds(tuple(fam.lower), tuple(fam.upper))
    tolerance = tolerance or Tolerance()
    gains = gains or Gains()
    schedule = schedule or AnnealSchedule()
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    ev = Evaluator(params, plane, engine, allow_recontact, allow_slip, family=fam, limits=limits)
    lo, hi = bounds.lo, bounds.hi
    if len(seeds) and seeds.weights.shape[1] != fam.size:
        raise ParameterError(
            f"seeds have {seeds.weights.shape[1]} parameters but the {fam.name} family has {fam.size}; "
            "allowed: seeds of the family (pitchbot.plan.family_seeds)"
        )

    sched = schedule.resolved(fam)
    n_legs = int(sched.restarts or 1)
    scales = np.ones(fam.size)
    if sched.step_scale == "bounds":
        scales = np.maximum(0.5 * (hi - lo), 1e-12)
    # the starts: the nearest valid seed (inside the limits, when there are limits), and for more
    # legs the next nearest valid ones, at least RESTART_DISTANCE box half-widths apart
    k_near = 1 if ev.limits is None and n_legs == 1 else max(64, 16 * n_legs)
    near = seeds.nearest(target, k_near, gains)
    if len(near) == 0:
        raise ParameterError("no seeds to start from; allowed: an atlas with released throws")
    cand = bounds.clip(near.weights)
    cv, cok, _ = ev(cand)
    if not cok.any():
        raise ParameterError(
            "the start throw does not release the disk validly"
            + (" within the torque limits" if ev.limits is not None else "")
            + "; try another atlas"
            + (" or wider limits" if ev.limits is not None else "")
        )
    starts: list[int] = []
    for i in np.flatnonzero(cok):
        if len(starts) >= max(n_legs - 1, 1):
            break
        if starts and np.min(np.linalg.norm((cand[starts] - cand[i]) / scales, axis=1)) < RESTART_DISTANCE:
            continue
        starts.append(int(i))
    i0 = starts[0]
    start = Seeds(near.weights[i0 : i0 + 1], near.values[i0 : i0 + 1], near.status[i0 : i0 + 1])
    w = cand[i0]
    J = float(criterion(cv[i0], target, gains))
    best_w, best_J = w.copy(), J
    n = schedule.iterations
    history = np.empty(n + 1)
    best_history = np.empty(n + 1)
    history[0] = best_history[0] = J
    tol_arr = tolerance.as_array()
    legs = [n // n_legs] * (n_legs - 1)
    legs.append(n - sum(legs))
    k = 0
    done = False
    for leg, n_leg in enumerate(legs):
        if leg > 0:  # restart: the next seed, or for the last leg (and when seeds run out) the best so far
            if leg < n_legs - 1 and leg < len(starts):
                w, J = cand[starts[leg]].copy(), float(criterion(cv[starts[leg]], target, gains))
            else:
                w, J = best_w.copy(), best_J
        T0 = schedule.t0_fraction * max(J, 10 * schedule.t_final)
        ratio = schedule.t_final / T0
        sigma = schedule.step
        accepted = 0
        for j in range(1, n_leg + 1):
            k += 1
            T = T0 * ratio ** (j / n_leg)
            w_new = _reflect(w + sigma * scales * rng.standard_normal(w.size), lo, hi)
            u = rng.random()  # drawn every iteration, so the stream does not depend on outcomes
            v_new, ok_new, _ = ev(w_new[None])
            J_new = float(criterion(v_new[0], target, gains)) if ok_new[0] else math.inf
            if J_new <= J or (math.isfinite(J_new) and u < math.exp(-(J_new - J) / T)):
                w, J = w_new, J_new
                accepted += 1
                if J < best_J:
                    best_w, best_J = w.copy(), J
                    if sched.stop_at_tolerance and np.all(
                        np.abs(release_errors(v_new[0], target)) <= tol_arr
                    ):
                        done = True
            history[k] = J
            best_history[k] = best_J
            if j % schedule.adapt_every == 0:
                rate = accepted / schedule.adapt_every
                if rate > 0.4:
                    sigma = min(sigma * schedule.adapt_factor, schedule.step)
                elif rate < 0.15:
                    sigma = max(sigma / schedule.adapt_factor, schedule.step_min)
                accepted = 0
            if best_J < schedule.stop_J or done:
                done = True
                break
        if done:
            break
    history, best_history = history[: k + 1], best_history[: k + 1]

    robot, best_weights = fam.split(best_w)
    throw, ach, err, Jv, ok = verify_plan(
        best_weights, target, robot, plane, tolerance, gains, engine, allow_recontact, allow_slip, limits
    )
    if ok:
        status, msg = "ok", f"annealing reached the target within tolerance (best J = {Jv:.4g})"
    else:
        worst = np.nanmax(np.abs(release_errors(ach, target)) / tolerance.as_array())
        status, msg = (
            "unreachable",
            (
                f"annealing ended {worst:.3g} tolerances off in its worst variable (best J = {Jv:.4g}); "
                "try --method exact or more iterations"
            ),
        )
    return PlanResult(
        target=target,
        weights=best_weights,
        achieved=ach,
        errors=err,
        J=Jv,
        method="anneal",
        iterations=k,
        status=status,
        within_tolerance=ok,
        throw=throw,
        params=robot,
        plane=plane,
        tolerance=tolerance,
        history=history,
        best_history=best_history,
        n_solutions=1 if ok else 0,
        n_throws=ev.n_throws + 1,
        time_s=time.perf_counter() - t_start,
        selection="best visited",
        message=msg,
        seed_weights=start.weights[0].copy(),
        family=fam,
        x=best_w.copy(),
        limits=limits,
    )
