"""Throws V1 and V2: the paper's two vertical throws (Figs. 22-23), with goals we chose.

The paper does not give the goal positions of V1 and V2.  Ours lie inside the
reachable region of the vertical defaults (:func:`pitchbot.goal.vertical_defaults`;
the robot throws up and to the left, towards -x):

* **V1**: opening centre (-0.70, -0.10) m: a near box, rim 0.10 m below the joint;
* **V2**: opening centre (-1.30, -0.30) m: a far box, rim 0.30 m below the joint,

both 0.15 m wide inside, with 0.10 m walls 0.01 m thick
(:data:`pitchbot.flight.DEFAULT_BOX`).  Each is planned with the paper's pick,
the fastest throw, and drawn as Figs. 22-23.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pitchbot.flight import DEFAULT_BOX, GoalBox
from pitchbot.goal.planner import GoalOptions, GoalPlan, export_goal_plan, plan_goal
from pitchbot.params import RobotParams
from pitchbot.progress import ProgressCallback

__all__ = ["VERTICAL_GOALS", "VerticalStudy", "run_vertical_study"]

VERTICAL_GOALS: dict[str, tuple[float, float]] = {"V1": (-0.70, -0.10), "V2": (-1.30, -0.30)}


@dataclass
class VerticalStudy:
    """Plans of V1 and V2 and the files written."""

    plans: dict[str, GoalPlan]
    files: dict[str, list[Path]]
    region: list[dict[str, Any]]

    def plot(self) -> dict[str, Any]:
        """The figures of the throws (Figs. 22-23), by name: ``{"V1": Figure, "V2": Figure}``.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            One bare figure a throw: the throw and its flight into the box (x-y plane, m) and
            the torque command (N m) against time (s).
        """
        return {name: p.plot(title=f"Throw {name}") for name, p in self.plans.items()}

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``pitchbot study vertical --json``: the plans, the files, the reachable region."""
        return {
            "throws": {name: p.to_dict() for name, p in self.plans.items()},
            "files": {k: [str(p) for p in v] for k, v in self.files.items()},
            "reachable_region": self.region,
        }


def run_vertical_study(
    params: RobotParams,
    atlas: Any,
    out_dir: str | Path | None = None,
    plane: str = "vertical",
    pick: str = "fastest",
    options: GoalOptions | None = None,
    fmt: str = "png",
    goals: dict[str, tuple[float, float]] | None = None,
    progress: ProgressCallback | None = None,
    family: Any = None,
    limits: Any = None,
) -> VerticalStudy:
    """Plan (and, with ``out_dir``, draw and export) throws V1 and V2.

    Parameters
    ----------
    params : RobotParams
    atlas : Atlas, BatchResult or FlightTable
    out_dir : path, optional
        Writes ``v1.FMT``, ``v2.FMT`` (Figs. 22-23), ``fig20.FMT`` (the atlas, when it is an
        Atlas) and ``v1/``, ``v2/`` (torque.csv, plan.json).
    plane, pick, options : as in :func:`pitchbot.goal.plan_goal`
    fmt : str
        Figure format (png, svg, pdf, ...).
    goals : dict, optional
        Other goals by name, (x, y) m.
    progress : callable(done, total, what), optional
        Told of each step: one per goal planned, the reachable region, and the figures.
    family, limits : optional
        Torque family and peak torque / rate limits, as in :func:`pitchbot.goal.plan_goal`
        (``atlas`` is then the family's table, :func:`pitchbot.goal.family_flight_table`).
    """
    from pitchbot.goal.flights import FlightTable, flight_table
    from pitchbot.goal.region import reachable_region

    table = atlas if isinstance(atlas, FlightTable) else flight_table(atlas)
    plans: dict[str, GoalPlan] = {}
    files: dict[str, list[Path]] = {}
    goals = goals or VERTICAL_GOALS
    n_steps = len(goals) + 1 + (out_dir is not None)
    tell = progress or (lambda _d, _n, _w: None)
    for k, (name, (x, y)) in enumerate(goals.items()):
        tell(k, n_steps, f"planning {name}")
        box = GoalBox(x, y, **DEFAULT_BOX)
        plans[name] = plan_goal(box, params, plane, table, pick, options, family=family, limits=limits)
    tell(len(goals), n_steps, "reachable region")
    region = reachable_region(table, params, plane)
    if out_dir is not None:
        tell(len(goals) + 1, n_steps, "figures")
        from pitchbot.goal import plots

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        for name, plan in plans.items():
            f = [plots.plot_goal_plan(plan, out / f"{name.lower()}.{fmt}", title=f"Throw {name}")]
            if plan.chosen is not None:
                f += list(export_goal_plan(plan, out / name.lower()).values())
            files[name] = f
        if hasattr(atlas, "meta"):
            from pitchbot.search.plots import plot_atlas

            files["fig20"] = [
                plot_atlas(
                    atlas, out / f"fig20.{fmt}", mark=None, title="Fig. 20: global search, vertical plane"
                )
            ]
    tell(n_steps, n_steps, "done")
    return VerticalStudy(plans, files, region)
