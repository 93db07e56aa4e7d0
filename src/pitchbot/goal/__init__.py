"""Throwing into a box in the vertical plane (paper section 6).

- :mod:`pitchbot.goal.defaults`: the vertical-plane robot defaults (:func:`vertical_defaults`).
- :mod:`pitchbot.goal.flights`: release states of many throws, the cached atlas.
- :mod:`pitchbot.goal.planner`: :func:`plan_goal` (seeds, annealing and least squares on the
  landing error, re-simulation, independent check, picks).
- :mod:`pitchbot.goal.region`: the reachable region and random reachable goals.
- :mod:`pitchbot.goal.study`: throws V1 and V2.
- :mod:`pitchbot.goal.plots`: Figs. 22-23 (matplotlib; imported on demand).

The flight and the box test themselves are in :mod:`pitchbot.flight`.
"""

from pitchbot.goal.defaults import VERTICAL_CHANGES, base_params, vertical_defaults
from pitchbot.goal.flights import FlightTable, cache_dir, cached_atlas, family_flight_table, flight_table
from pitchbot.goal.planner import (
    PICKS,
    VERIFY,
    GoalCandidate,
    GoalOptions,
    GoalPlan,
    export_goal_plan,
    plan_goal,
    verify_throw,
)
from pitchbot.goal.region import random_goals, reachable_region
from pitchbot.goal.study import VERTICAL_GOALS, VerticalStudy, run_vertical_study

__all__ = [
    "PICKS",
    "VERIFY",
    "VERTICAL_CHANGES",
    "VERTICAL_GOALS",
    "FlightTable",
    "GoalCandidate",
    "GoalOptions",
    "GoalPlan",
    "VerticalStudy",
    "base_params",
    "cache_dir",
    "cached_atlas",
    "export_goal_plan",
    "family_flight_table",
    "flight_table",
    "plan_goal",
    "random_goals",
    "reachable_region",
    "run_vertical_study",
    "verify_throw",
    "vertical_defaults",
]
