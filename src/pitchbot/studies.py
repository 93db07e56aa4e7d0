"""The paper's planning studies as code (paper sections 4.4-4.5, 5.2; MODEL.md section 5).

Three variables (Table 3, Fig. 9, Figs. 17-19): :func:`study_independent`
plans the base point (1.23 m/s, 195.0 deg, 868.4 deg/s) and throws 1-6, each
changing one variable and holding the other two:

========  =============================================
throw 1   v - dv/2      (dv = 0.26 m/s, as in the paper)
throw 2   v + dv/2
throw 3   d_b - dd/2    (dd = 9.8 deg, as in the paper)
throw 4   d_b + dd/2
throw 5   omega - dw/2  (dw = :data:`SPIN_CHANGE`; the paper's value was lost)
throw 6   omega + dw/2
========  =============================================

With the default robot and the paper's weight bounds the paper's velocity and
direction changes are *not* reachable with the other two variables held: the
planners report the nearest throws (status "unreachable") and
:func:`independent_ranges` measures how far each variable can be changed.
:data:`SPIN_CHANGE` = 40 deg/s (throws 5, 6 at 848.4 and 888.4 deg/s) was
chosen inside the spin range the default robot reaches at the base point
(+-23.9 deg/s with the paper's bounds, measured by :func:`independent_ranges`).

Range (:func:`independent_ranges`): for each variable the widest symmetric
change +-delta around the base point for which both base +- delta can be planned
(within tolerance, the other two variables held), found by doubling delta from a
small start until a side fails and then bisecting to a set resolution; each
step reuses the solutions of the previous one as extra seeds (continuation).

Two variables (Figs. 8, 15, 16; Table 2's simulation column): throws A-C share
a velocity and differ in direction, C-E share a direction and differ in
velocity; the spin is left free, as in the paper.  :data:`TWO_VARIABLE_THROWS`
was chosen from the default robot's atlas: C is the base point's velocity and
direction (1.23 m/s, 195 deg); A, B turn the direction by -5 and -2.5 deg
(at 1.23 m/s the planner reaches about 190 to 199 deg, 185 deg is out of
reach); D, E lower the velocity to 1.0 and 0.8 m/s (0.6 m/s is out of reach
at 195 deg).  All five are fingertip releases: the default robot's
finger-link releases stay below about 0.9 m/s and 186 deg, so the paper's
finger-link throw E has no counterpart at 195 deg.

Every planned throw is checked by simulating its weights again from scratch
(:func:`recheck`): the ``verified`` column says the fresh simulation gives the
same release state and lies within tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.params import ParameterError, RobotParams
from pitchbot.plan import (
    AnnealSchedule,
    Bounds,
    ExactOptions,
    PlanResult,
    Seeds,
    Target,
    Tolerance,
    plan,
)
from pitchbot.plan.criterion import VARIABLES, release_errors
from pitchbot.progress import ProgressCallback
from pitchbot.simulate import simulate

__all__ = [
    "BASE_POINT",
    "PAPER_CHANGES",
    "SPIN_CHANGE",
    "TWO_VARIABLE_THROWS",
    "IndependentStudy",
    "RangeResult",
    "StudyThrow",
    "TwoVariableStudy",
    "independent_ranges",
    "independent_targets",
    "recheck",
    "study_independent",
    "study_two_variable",
    "two_variable_seeds",
]

BASE_POINT: tuple[float, float, float] = (1.23, 195.0, 868.4)
"""The paper's base point: v m/s, d_b deg, omega deg/s (clockwise)."""

PAPER_CHANGES: dict[str, float] = {"v": 0.26, "direction_deg": 9.8}
"""Full widths of the paper's changes (throws 1-2 and 3-4), m/s and deg."""

SPIN_CHANGE: float = 40.0
"""Our full width of the spin change of throws 5-6, deg/s (the paper's value was lost)."""

TWO_VARIABLE_THROWS: dict[str, tuple[float, float]] = {
    "A": (1.23, 190.0),
    "B": (1.23, 192.5),
    "C": (1.23, 195.0),
    "D": (1.00, 195.0),
    "E": (0.80, 195.0),
}
"""Throws A-E: (v m/s, d_b deg); the spin is free."""

_LABEL = {"v": "velocity", "direction_deg": "direction", "omega_deg_s": "angular velocity"}
_UNIT = {"v": "m/s", "direction_deg": "deg", "omega_deg_s": "deg/s"}


@dataclass
class StudyThrow:
    """One planned throw of a study.

    Attributes
    ----------
    name : str ("base", "1".."6", "A".."E")
    target : Target
    result : PlanResult
    varied : str or None, the variable this throw changes
    verified : bool, a fresh simulation agrees with the plan and is within tolerance
    """

    name: str
    target: Target
    result: PlanResult
    varied: str | None = None
    verified: bool = False

    def to_dict(self) -> dict[str, Any]:
        d = self.result.to_dict()
        d.pop("J_history", None)
        return {"name": self.name, "varied": self.varied, "verified": self.verified, **d}


def recheck(result: PlanResult) -> bool:
    """Simulate the planned weights again from scratch and check the plan's claims.

    True when the fresh :func:`~pitchbot.simulate` gives the same release state as
    the plan reports and, for a plan with status "ok", lies within tolerance.
    """
    throw = simulate(result.weights, result.params, result.plane)
    if throw.release is None:
        return False
    rel = throw.release
    got = np.array([rel.v, rel.direction_deg, rel.omega_deg_s])
    same = bool(np.allclose(got, result.achieved, rtol=0, atol=1e-9))
    if not result.ok:
        return same
    err = release_errors(got, result.target)
    return same and bool(np.all(np.abs(err) <= result.tolerance.as_array()))


def independent_targets(
    base: Sequence[float] = BASE_POINT,
    dv: float = PAPER_CHANGES["v"],
    dd: float = PAPER_CHANGES["direction_deg"],
    domega: float = SPIN_CHANGE,
) -> list[tuple[str, Target, str | None]]:
    """Base point and throws 1-6 as (name, target, varied variable); changes are full widths."""
    v, d, w = (float(x) for x in base)
    return [
        ("base", Target(v, d, w), None),
        ("1", Target(v - dv / 2, d, w), "v"),
        ("2", Target(v + dv / 2, d, w), "v"),
        ("3", Target(v, d - dd / 2, w), "direction_deg"),
        ("4", Target(v, d + dd / 2, w), "direction_deg"),
        ("5", Target(v, d, w - domega / 2), "omega_deg_s"),
        ("6", Target(v, d, w + domega / 2), "omega_deg_s"),
    ]


@dataclass
class RangeResult:
    """Widest symmetric change of one variable that can be planned.

    Attributes
    ----------
    variable : str
    half_width : float, the largest delta with base +- delta both planned (units of the variable)
    width : float, 2 * half_width (compare with the paper's full widths)
    paper_width : float or None
    failed_at : float, the smallest delta tried that failed (the bisection bracket's upper end)
    failed_side : str, which side failed there ("-", "+" or "both")
    n_plans : int
    low, high : PlanResult, the plans at base - half_width and base + half_width (None if delta = 0)
    """

    variable: str
    half_width: float
    width: float
    paper_width: float | None
    failed_at: float
    failed_side: str
    n_plans: int
    low: PlanResult | None = None
    high: PlanResult | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "variable": self.variable,
            "unit": _UNIT[self.variable],
            "half_width": self.half_width,
            "width": self.width,
            "paper_width": self.paper_width,
            "failed_at_half_width": self.failed_at,
            "failed_side": self.failed_side,
            "n_plans": self.n_plans,
        }


_RANGE_START = {"v": 0.005, "direction_deg": 0.1, "omega_deg_s": 2.0}
_RANGE_RESOLUTION = {"v": 0.001, "direction_deg": 0.02, "omega_deg_s": 0.2}
_RANGE_CAP = {"v": 1.0, "direction_deg": 45.0, "omega_deg_s": 600.0}


def independent_ranges(
    seeds: Seeds,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    base: Sequence[float] = BASE_POINT,
    variables: Sequence[str] = VARIABLES,
    resolution: dict[str, float] | None = None,
    bounds: Bounds | None = None,
    tolerance: Tolerance | None = None,
    exact: ExactOptions | None = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    progress: ProgressCallback | None = None,
    family: Any = None,
    limits: Any = None,
) -> dict[str, RangeResult]:
    """For each variable, the widest symmetric change around ``base`` that the exact planner achieves.

    Parameters
    ----------
    seeds : Seeds
    params, plane, bounds, tolerance, exact, allow_recontact, allow_slip : as in :func:`pitchbot.plan.plan`
    base : (v m/s, d deg, omega deg/s)
    variables : names among "v", "direction_deg", "omega_deg_s"
    resolution : dict, optional
        Bisection resolution per variable (default 0.001 m/s, 0.02 deg, 0.2 deg/s).
    progress : callable(done, total, what), optional
        Called as each variable's search starts and with each plan tried (one step a variable).
    family, limits : optional
        Torque family and limits, as in :func:`pitchbot.plan.plan`.

    Returns
    -------
    dict of variable -> RangeResult
    """
    res = dict(_RANGE_RESOLUTION, **(resolution or {}))
    params = params or RobotParams()
    out: dict[str, RangeResult] = {}
    tell = progress or (lambda _d, _n, _w: None)
    for i_var, var in enumerate(variables):
        k = VARIABLES.index(var)
        tell(i_var, len(variables), f"range of {var}")
        extra: list[PlanResult] = []
        n_plans = 0

        def attempt(delta: float) -> tuple[bool, str, PlanResult, PlanResult]:
            nonlocal n_plans
            results = []
            for sign in (-1.0, 1.0):
                t = list(base)
                t[k] += sign * delta  # noqa: B023
                pool = seeds + Seeds.from_results(extra)  # noqa: B023
                r = plan(
                    Target(*t), pool, "exact", params, plane, bounds, tolerance, exact=exact,
                    allow_recontact=allow_recontact, allow_slip=allow_slip, family=family, limits=limits,
                )  # fmt: skip
                n_plans += 1
                tell(i_var, len(variables), f"range of {var}: {n_plans} plans, +-{delta:.4g}")  # noqa: B023
                results.append(r)
            ok = [r.ok and recheck(r) for r in results]
            side = "both" if not any(ok) else ("-" if not ok[0] else ("+" if not ok[1] else ""))
            return all(ok), side, results[0], results[1]

        good, good_plans = 0.0, (None, None)
        delta = _RANGE_START[var]
        bad, bad_side = math.inf, ""
        while delta <= _RANGE_CAP[var]:
            ok, side, lo_r, hi_r = attempt(delta)
            if ok:
                good, good_plans = delta, (lo_r, hi_r)
                extra = [lo_r, hi_r]
                delta *= 2
            else:
                bad, bad_side = delta, side
                break
        if not math.isfinite(bad):
            bad, bad_side = delta, "cap"
        while bad - good > res[var] and math.isfinite(bad):
            mid = 0.5 * (good + bad)
            ok, side, lo_r, hi_r = attempt(mid)
            if ok:
                good, good_plans = mid, (lo_r, hi_r)
                extra = [lo_r, hi_r]
            else:
                bad, bad_side = mid, side
        out[var] = RangeResult(
            variable=var,
            half_width=good,
            width=2 * good,
            paper_width=PAPER_CHANGES.get(var),
            failed_at=bad,
            failed_side=bad_side,
            n_plans=n_plans,
            low=good_plans[0],
            high=good_plans[1],
        )
    tell(len(variables), len(variables), "ranges done")
    return out


@dataclass
class IndependentStudy:
    """Result of :func:`study_independent`: the base point and throws 1-6 (Table 3, Fig. 9).

    Attributes
    ----------
    base : (v m/s, d_b deg, omega deg/s)
        The base point (clockwise spin).
    changes : dict
        Full widths of the changes of ``v`` (m/s), ``direction_deg`` (deg) and ``omega_deg_s``
        (deg/s) planned around the base point.
    throws : list of StudyThrow
        The base point and throws 1-6, each with its :class:`~pitchbot.plan.PlanResult`.
    method : str
        ``"exact"`` or ``"anneal"``.
    ranges : dict of RangeResult or None
        The widest symmetric change of each variable by doubling and bisection, when measured.
    reach : dict of pitchbot.reach.Reach or None
        The one-sided reaches and full width of each variable by continuation
        (:func:`pitchbot.reach.continuation_reach`), when measured; the plans at each end are
        also in ``throws`` (named ``v-``, ``v+``, ``direction_deg-``, ...).
    family : dict or None
        The torque family's settings (``TorqueFamily.to_dict``) when one was given.
    limits : dict or None
        The torque limits (``Limits.to_dict``) when given.
    """

    base: tuple[float, float, float]
    changes: dict[str, float]
    throws: list[StudyThrow]
    method: str
    ranges: dict[str, RangeResult] | None = None
    reach: dict[str, Any] | None = None
    family: dict[str, Any] | None = None
    limits: dict[str, Any] | None = None

    def table(self) -> str:
        """Target, achieved and error of each throw as a text table (Table 3)."""
        out = _table(self.throws) + ("" if self.ranges is None else "\n\n" + _range_table(self.ranges))
        if self.reach is not None:
            out += "\n\n" + _reach_table(self.reach)
        return out

    def plot(self, path: str | Path | None = None) -> Any:
        """Fig. 9: targets and planned throws in the (v m/s, d_b deg, omega deg/s) space and its
        three projections (``pitchbot study independent --plot-dir``).

        Parameters
        ----------
        path : str or Path, optional
            Also write the figure here (format from the extension: png, svg, pdf, ...).

        Returns
        -------
        matplotlib.figure.Figure
            A bare figure (not managed by pyplot); Jupyter shows it inline.
        """
        from pitchbot.plan.plots import independent_figure
        from pitchbot.plots import shown

        return shown(independent_figure(self), path)

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``pitchbot study independent --json``: every throw's plan and the ranges.

        ``ranges`` holds, for each of ``v``, ``direction_deg``, ``omega_deg_s``, the one-sided
        reaches ``minus``, ``plus`` and the full width ``full`` (units of the variable): by
        continuation when measured (``"method": "continuation"``), else from the bisection
        (``minus = plus = half_width``, ``"method": "bisection"``); None when not measured.
        """
        ranges: dict[str, Any] | None = None
        if self.reach is not None:
            ranges = {}
            for k, r in self.reach.items():
                ranges[k] = {**r.to_dict(), "paper_width": PAPER_CHANGES.get(k), "method": "continuation"}
                if self.ranges is not None and k in self.ranges:
                    ranges[k]["bisection"] = self.ranges[k].to_dict()
        elif self.ranges is not None:
            ranges = {
                k: {"minus": r.half_width, "plus": r.half_width, "full": r.width, **r.to_dict(),
                    "method": "bisection"}  # fmt: skip
                for k, r in self.ranges.items()
            }
        return {
            "study": "independent",
            "method": self.method,
            "base": list(self.base),
            "changes": self.changes,
            "family": self.family,
            "limits": self.limits,
            "throws": [t.to_dict() for t in self.throws],
            "ranges": ranges,
        }


def _plan_all(
    items: list[tuple[str, Target, str | None]],
    seeds: Seeds,
    method: str,
    params: RobotParams,
    plane: str,
    seed: int,
    kwargs: dict[str, Any],
    progress: ProgressCallback | None = None,
) -> list[StudyThrow]:
    out = []
    for i, (name, target, varied) in enumerate(items):
        if progress is not None:
            progress(i, len(items), f"planning {name}")
        if method == "exact" and kwargs.get("limits") is not None:
            from pitchbot.reach import plan_limited

            kw = {k: v for k, v in kwargs.items() if k != "schedule"}
            r, _good = plan_limited(target, seeds, params, plane, **kw)
        else:
            r = plan(target, seeds, method, params, plane, seed=seed + i, **kwargs)
        out.append(StudyThrow(name, target, r, varied, recheck(r)))
    if progress is not None:
        progress(len(items), len(items), "planned")
    return out


def study_independent(
    seeds: Seeds,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    method: str = "exact",
    base: Sequence[float] = BASE_POINT,
    dv: float = PAPER_CHANGES["v"],
    dd: float = PAPER_CHANGES["direction_deg"],
    domega: float = SPIN_CHANGE,
    ranges: bool = True,
    seed: int = 0,
    bounds: Bounds | None = None,
    tolerance: Tolerance | None = None,
    schedule: AnnealSchedule | None = None,
    exact: ExactOptions | None = None,
    range_resolution: dict[str, float] | None = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    at_range: float | None = None,
    progress: ProgressCallback | None = None,
    reach: bool = False,
    family: Any = None,
    limits: Any = None,
    reach_variables: Sequence[str] = VARIABLES,
) -> IndependentStudy:
    """Plan the base point and throws 1-6 (Table 3, Fig. 9) and, optionally, the ranges.

    Parameters
    ----------
    seeds : Seeds
        E.g. ``seeds_from_atlas(atlas)``.
    params, plane : robot and plane
    method : "exact" or "anneal"
    base : (v m/s, d deg, omega deg/s)
    dv, dd, domega : float
        Full widths of the changes: m/s, deg, deg/s.
    ranges : bool
        Also measure the widest symmetric change of each variable (exact planner).
    seed : int
        Annealing seed of the base point; throw i uses seed + i.
    bounds, tolerance, schedule, exact, allow_recontact, allow_slip : passed to :func:`pitchbot.plan.plan`
    range_resolution : dict, optional
        See :func:`independent_ranges`.
    at_range : float, optional
        Measure the ranges first and plan throws 1-6 at this fraction of them
        (e.g. 0.9: each change 90 % of the widest one found) instead of dv, dd, domega.
    progress : callable(done, total, what), optional
        Told of each step: one per variable of the ranges, then one per throw, then one per side
        of each variable of the continuation reach.
    reach : bool
        Also measure the one-sided reaches by continuation (:func:`pitchbot.reach.continuation_reach`,
        exact planner) and add the plan at each end to the throws (``v-``, ``v+``, ...).
    family : pitchbot.families.TorqueFamily, optional
        Torque family to plan over (default the robot's own; ``seeds`` must be of this family,
        e.g. from :func:`pitchbot.plan.family_seeds`).
    limits : pitchbot.families.Limits, optional
        Peak torque (N m) / rate (N m/s) limits of every planned command (a planner constraint).
    reach_variables : sequence of str
        The variables whose reach is walked (default all three).
    """
    if family is not None:
        params = family.robot0
    params = params or RobotParams()
    kw = dict(
        bounds=bounds, tolerance=tolerance, schedule=schedule, exact=exact,
        allow_recontact=allow_recontact, allow_slip=allow_slip,
    )  # fmt: skip
    if family is not None:
        kw["family"] = family
    if limits is not None:
        kw["limits"] = limits
    rng = None
    n_range = len(VARIABLES) if (ranges or at_range is not None) else 0
    n_reach = 2 * len(reach_variables) if reach else 0
    n_steps = n_range + 7 + n_reach

    def tell_ranges(done: int, _total: int, what: str) -> None:
        if progress is not None:
            progress(done, n_steps, what)

    def tell_throws(done: int, _total: int, what: str) -> None:
        if progress is not None:
            progress(n_range + done, n_steps, what)

    if ranges or at_range is not None:
        rng = independent_ranges(
            seeds, params, plane, base, resolution=range_resolution, bounds=bounds, tolerance=tolerance,
            exact=exact, allow_recontact=allow_recontact, allow_slip=allow_slip, progress=tell_ranges,
            family=family, limits=limits,
        )  # fmt: skip
    if at_range is not None:
        assert rng is not None
        if not 0 < at_range <= 1:
            raise ParameterError(f"at_range = {at_range!r}; allowed: a fraction in (0, 1]")
        dv, dd, domega = (at_range * rng[k].width for k in VARIABLES)
    targets = independent_targets(base, dv, dd, domega)
    throws = _plan_all(targets, seeds, method, params, plane, seed, kw, tell_throws)
    reached = None
    if reach:
        from pitchbot.reach import continuation_reach

        def tell_reach(done: int, _total: int, what: str) -> None:
            if progress is not None:
                progress(n_range + 7 + done, n_steps, what)

        base_plan = throws[0].result if method == "exact" else None
        reached = continuation_reach(
            seeds, params, plane, base, tuple(reach_variables), bounds=bounds, tolerance=tolerance,
            exact=exact, limits=limits,
            allow_recontact=allow_recontact, allow_slip=allow_slip, base_result=base_plan, family=family,
            progress=tell_reach,
        )  # fmt: skip
        for var, r in reached.items():
            for side, sign in ((r.minus, "-"), (r.plus, "+")):
                if side.result is not None and side.reach > 0:
                    throws.append(
                        StudyThrow(f"{var}{sign}", side.result.target, side.result, var, recheck(side.result))
                    )
    return IndependentStudy(
        base=tuple(float(x) for x in base),  # type: ignore[arg-type]
        changes={"v": dv, "direction_deg": dd, "omega_deg_s": domega},
        throws=throws,
        method=method,
        ranges=rng,
        reach=reached,
        family=None if family is None else family.to_dict(),
        limits=None if limits is None else limits.to_dict(),
    )


@dataclass
class TwoVariableStudy:
    """Result of :func:`study_two_variable` (throws A-E, spin free).

    Attributes
    ----------
    throws : list of StudyThrow
        Throws A-E, each with its :class:`~pitchbot.plan.PlanResult`.
    method : str
        ``"exact"`` or ``"anneal"``.
    chosen : dict
        Name -> (v m/s, d_b deg) of each target.
    """

    throws: list[StudyThrow]
    method: str
    chosen: dict[str, tuple[float, float]] = field(default_factory=dict)
    family: dict[str, Any] | None = None
    limits: dict[str, Any] | None = None

    def table(self) -> str:
        """Target, achieved and error of each throw as a text table (Table 2's simulation column)."""
        return _table(self.throws)

    def plot(self, path: str | Path | None = None, seeds: Seeds | None = None) -> Any:
        """Figs. 8, 15, 16: throws A-E in the v-d_b plane (m/s, deg; over the atlas when
        ``seeds`` is given) and the disk paths (m).

        Parameters
        ----------
        path : str or Path, optional
            Also write the figure here (format from the extension: png, svg, pdf, ...).
        seeds : Seeds, optional
            Draw these atlas throws behind (e.g. ``pitchbot.seeds()``).

        Returns
        -------
        matplotlib.figure.Figure
            A bare figure (not managed by pyplot); Jupyter shows it inline.
        """
        from pitchbot.plan.plots import two_variable_figure
        from pitchbot.plots import shown

        return shown(two_variable_figure(self, seeds), path)

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``pitchbot study two-variable --json``: every throw's plan."""
        return {
            "study": "two-variable",
            "method": self.method,
            "chosen": {k: list(v) for k, v in self.chosen.items()},
            "throws": [t.to_dict() for t in self.throws],
            "family": self.family,
            "limits": self.limits,
        }


def study_two_variable(
    seeds: Seeds,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    method: str = "exact",
    throws: dict[str, tuple[float, float]] | None = None,
    seed: int = 0,
    bounds: Bounds | None = None,
    tolerance: Tolerance | None = None,
    schedule: AnnealSchedule | None = None,
    exact: ExactOptions | None = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    progress: ProgressCallback | None = None,
    family: Any = None,
    limits: Any = None,
) -> TwoVariableStudy:
    """Plan throws A-E (v, d_b set; spin free): Figs. 8, 15, 16 and Table 2's simulation column.

    Parameters
    ----------
    seeds : Seeds
        Of the family when ``family`` is given (e.g. :func:`two_variable_seeds`).
    throws : dict name -> (v m/s, d_b deg), optional
        Default :data:`TWO_VARIABLE_THROWS`.
    family, limits : optional
        Torque family and peak torque (N m) / rate (N m/s) limits, as in :func:`study_independent`.
    other parameters : as in :func:`study_independent` (``progress``: one step per throw)
    """
    if family is not None:
        params = family.robot0
    params = params or RobotParams()
    chosen = dict(throws or TWO_VARIABLE_THROWS)
    items = [(name, Target(v, d, None), None) for name, (v, d) in chosen.items()]
    kw = dict(
        bounds=bounds, tolerance=tolerance, schedule=schedule, exact=exact,
        allow_recontact=allow_recontact, allow_slip=allow_slip,
    )  # fmt: skip
    if family is not None:
        kw["family"] = family
    if limits is not None:
        kw["limits"] = limits
    planned = _plan_all(items, seeds, method, params, plane, seed, kw, progress)
    return TwoVariableStudy(
        planned, method, chosen,
        family=None if family is None else family.to_dict(),
        limits=None if limits is None else limits.to_dict(),
    )  # fmt: skip


def two_variable_seeds(
    family: Any,
    base_seeds: Seeds | None,
    plane: str = "horizontal",
    throws: dict[str, tuple[float, float]] | None = None,
    n_project: int = 1000,
    n_random: int = 2000,
    seed: int = 0,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    limits: Any = None,
) -> Seeds:
    """Seeds of a torque family for throws A-E: for each throw the ``n_project`` base-atlas throws
    nearest its (v, d_b) projected into the family, plus ``n_random`` random vectors of the family's
    box (``seed``), simulated, valid ones kept (:func:`pitchbot.plan.family_seeds`)."""
    from pitchbot.plan import family_seeds

    chosen = dict(throws or TWO_VARIABLE_THROWS)
    common = dict(allow_recontact=allow_recontact, allow_slip=allow_slip, limits=limits)
    out = family_seeds(family, plane, None, None, n_random=n_random, n_project=0, seed=seed, **common)
    if base_seeds is not None:
        for v, d in chosen.values():
            out = out + family_seeds(
                family, plane, Target(v, d, None), base_seeds, n_random=0, n_project=n_project, **common
            )
    return out


# ----------------------------------------------------------------------------- text tables
def _f(x: float | None, digits: int) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.{digits}f}"


def _table(throws: Sequence[StudyThrow]) -> str:
    head = (
        f"{'throw':<6}{'target v':>9}{'d_b':>8}{'omega':>8} |{'achieved v':>11}{'d_b':>10}{'omega':>9} |"
        f"{'err v':>10}{'d_b':>9}{'omega':>8} | {'status':<12}{'mode':<13}{'verified':<8}"
    )
    units = (
        f"{'':<6}{'[m/s]':>9}{'[deg]':>8}{'[deg/s]':>8} |{'[m/s]':>11}{'[deg]':>10}{'[deg/s]':>9} |"
        f"{'[m/s]':>10}{'[deg]':>9}{'[deg/s]':>8} |"
    )
    lines = [head, units, "-" * len(head)]
    for t in throws:
        tv, td, tw = t.target.values()
        a = t.result.achieved
        e = t.result.errors
        mode = "-" if t.result.throw is None else t.result.throw.status.label.replace("released-", "")
        free = [x is None for x in (tv, td, tw)]
        sv = _f(tv, 4) if tv is not None else "free"
        sd = _f(td, 2) if td is not None else "free"
        sw = _f(tw, 1) if tw is not None else "free"
        lines.append(
            f"{t.name:<6}{sv:>9}{sd:>8}{sw:>8} |{_f(a[0], 5):>11}{_f(a[1], 3):>10}{_f(a[2], 2):>9} |"
            f"{'-' if free[0] else f'{e[0]:+.1e}':>10}{'-' if free[1] else f'{e[1]:+.1e}':>9}"
            f"{'-' if free[2] else f'{e[2]:+.2f}':>8} | {t.result.status:<12}{mode:<13}"
            f"{'yes' if t.verified else 'NO':<8}"
        )
    return "\n".join(lines)


_SIDE = {"both": "both sides", "-": "the - side", "+": "the + side", "cap": "the search cap", "": "-"}


def _reach_table(reach: dict[str, Any]) -> str:
    lines = [
        "reach by continuation (other two variables within tolerance):",
        f"{'variable':<18}{'minus':>10}{'plus':>10}{'full':>10}{'paper':>8}  {'unit':<6} stopped by",
    ]
    for var, r in reach.items():
        paper = "-" if PAPER_CHANGES.get(var) is None else f"{PAPER_CHANGES[var]:g}"
        why = []
        for side, sign in ((r.minus, "-"), (r.plus, "+")):
            at = "" if side.failed_at is None else f" at {side.failed_at:.4g}"
            why.append(f"{sign}: {side.stop}{at}")
        lines.append(
            f"{_LABEL[var]:<18}{r.minus.reach:>10.4g}{r.plus.reach:>10.4g}{r.full:>10.4g}{paper:>8}  "
            f"{_UNIT[var]:<6} {'; '.join(why)}"
        )
    return "\n".join(lines)


def _range_table(ranges: dict[str, RangeResult]) -> str:
    lines = [
        "widest symmetric change that can be planned (other two variables within tolerance):",
        f"{'variable':<18}{'+-delta':>10}{'width':>10}{'paper':>8}  {'unit':<6} next tried",
    ]
    for var, r in ranges.items():
        paper = "-" if r.paper_width is None else f"{r.paper_width:g}"
        lines.append(
            f"{_LABEL[var]:<18}{r.half_width:>10.4g}{r.width:>10.4g}{paper:>8}  {_UNIT[var]:<6} "
            f"+-{r.failed_at:.4g} fails ({_SIDE.get(r.failed_side, r.failed_side)})"
        )
    return "\n".join(lines)
