"""One entry point for both planners, and seeds from an atlas."""

from __future__ import annotations

from typing import Any

import numpy as np

from pitchbot.families import Limits, TorqueFamily
from pitchbot.params import ParameterError, RobotParams
from pitchbot.plan.anneal import AnnealSchedule, plan_anneal
from pitchbot.plan.criterion import Bounds, Gains, PlanResult, Seeds, Target, Tolerance
from pitchbot.plan.exact import ExactOptions, plan_exact
from pitchbot.simulate import EngineOptions

__all__ = ["METHODS", "completed_atlas", "plan", "seeds_from_atlas"]

METHODS = ("exact", "anneal")


def completed_atlas(atlas: Any) -> Any:
    """``atlas`` with its unchecked rows checked for re-contact (itself when none is unchecked)."""
    checked = getattr(atlas, "recontact_checked", None)
    if checked is None or bool(np.all(checked)) or not hasattr(atlas, "check_recontact"):
        return atlas
    return atlas.check_recontact()


def seeds_from_atlas(atlas: Any, allow_recontact: bool = False, allow_slip: bool = True) -> Seeds:
    """All usable throws of an atlas as :class:`Seeds`.

    Parameters
    ----------
    atlas : pitchbot.search.atlas.Atlas, or any object with ``weights`` (N, n_w),
        ``v``, ``direction_deg``, ``omega_deg_s``, ``status`` and optionally
        ``recontact``, ``slip`` arrays.
    allow_recontact, allow_slip : bool
        Keep throws with re-contact / slip.
        allow_slip (default true, as the CLI without ``--no-slip``): accept throws that slide
        (with a finite ``mu``) earlier than 1 ms before release; false asks for throws that
        never slide before their last millisecond.

    An atlas searched without the re-contact check (``pitchbot search`` without
    ``--recontact``) is checked first, from its stored release states
    (:meth:`~pitchbot.search.atlas.Atlas.check_recontact`), so no seed is a throw
    the link meets again; unless ``allow_recontact``, where unchecked rows are kept
    as they are.
    """
    atlas = completed_atlas(atlas) if not allow_recontact else atlas
    v = np.asarray(atlas.v, dtype=float)
    status = np.asarray(atlas.status).astype(int)
    ok = (status >= 0) & (status <= 2) & np.isfinite(v) & (v > 0)
    recontact = getattr(atlas, "recontact", None)
    slip = getattr(atlas, "slip", None)
    if recontact is not None and not allow_recontact:
        ok &= ~np.asarray(recontact, dtype=bool)
    if slip is not None and not allow_slip:
        ok &= ~np.asarray(slip, dtype=bool)
    values = np.column_stack(
        [v, np.asarray(atlas.direction_deg, float), np.asarray(atlas.omega_deg_s, float)]
    )
    return Seeds(np.asarray(atlas.weights, dtype=float)[ok], values[ok], status[ok])


def plan(
    target: Target,
    seeds: Seeds,
    method: str = "exact",
    params: RobotParams | None = None,
    plane: str = "horizontal",
    bounds: Bounds | None = None,
    tolerance: Tolerance | None = None,
    gains: Gains | None = None,
    seed: int | np.random.Generator | None = 0,
    schedule: AnnealSchedule | None = None,
    exact: ExactOptions | None = None,
    engine: EngineOptions | None = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    family: TorqueFamily | None = None,
    limits: Limits | None = None,
) -> PlanResult:
    """Plan a throw with ``method`` "exact" (default) or "anneal".

    See :func:`~pitchbot.plan.plan_exact` and :func:`~pitchbot.plan.plan_anneal` for the parameters;
    ``family`` (:mod:`pitchbot.families`) and ``limits`` (peak torque, rate) go to either.
    """
    common = dict(
        params=params, plane=plane, bounds=bounds, tolerance=tolerance, gains=gains, engine=engine,
        allow_recontact=allow_recontact, allow_slip=allow_slip, family=family, limits=limits,
    )  # fmt: skip
    if method == "exact":
        return plan_exact(target, seeds, options=exact, **common)
    if method == "anneal":
        return plan_anneal(target, seeds, schedule=schedule, seed=seed, **common)
    raise ParameterError(f"method {method!r} is not allowed; allowed: {', '.join(METHODS)}")
