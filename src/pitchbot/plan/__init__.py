"""Planning throws: find the torque command (RBF weights) for a wanted release state.

Two planners share one criterion (:mod:`pitchbot.plan.criterion`):

* :func:`plan_anneal`: the paper's simulated annealing on J (eq. 9), started
  from the nearest atlas throw (:mod:`pitchbot.plan.anneal`);
* :func:`plan_exact`: beyond the paper, a bounded damped least-squares solve of
  the three release equations from several atlas seeds (:mod:`pitchbot.plan.exact`).

:func:`plan` dispatches on ``method``; :func:`seeds_from_atlas` turns an atlas
into plain seed arrays; :func:`export_command` writes a plan for a motor controller.
"""

from pitchbot.plan.anneal import AnnealSchedule, plan_anneal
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
    family_seeds,
    grid_seeds,
    release_errors,
    seeds_from_batch,
    verify_plan,
)
from pitchbot.plan.exact import ExactOptions, plan_exact
from pitchbot.plan.export import export_command
from pitchbot.plan.planner import METHODS, plan, seeds_from_atlas

__all__ = [
    "METHODS",
    "AnnealSchedule",
    "Bounds",
    "Evaluator",
    "ExactOptions",
    "Gains",
    "PlanResult",
    "Seeds",
    "Target",
    "Tolerance",
    "angle_diff",
    "criterion",
    "export_command",
    "family_seeds",
    "grid_seeds",
    "plan",
    "plan_anneal",
    "plan_exact",
    "release_errors",
    "seeds_from_atlas",
    "seeds_from_batch",
    "verify_plan",
]

from pitchbot.api import callable_package  # noqa: E402

callable_package(__name__)  # pitchbot.plan(...) calls pitchbot.api.plan(...)
