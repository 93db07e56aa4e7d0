"""pitchbot: simulate, search and plan throws of a one-joint pitching robot.

The robot is the one of Mori, Ueda and Ogasawara, "1-DOF Dynamic Pitching
Robot that Independently Controls Velocity, Angular Velocity, and Direction
of a Ball".  Conventions (frames, signs, units, parameter names) follow
MODEL.md: SI units inside; release speed ``v`` in m/s, direction
``direction_deg`` = atan2(vy, vx) in [0, 360) deg, spin ``omega_deg_s`` in
deg/s, positive clockwise.

The public API is this namespace::

    import pitchbot
    r = pitchbot.simulate([0.451, 0.364, 0.628, 0.170])   # ThrowResult; r.plot()
    df = pitchbot.simulate_batch(W).to_pandas()            # one row a throw
    atlas = pitchbot.search("paper")                       # the paper's grid, cached
    p = pitchbot.plan(1.23, 195.0, 868.4)                  # PlanResult; p.plot()

Names are loaded on first use (PEP 562), so ``import pitchbot`` does not
import numba, scipy or pyarrow until a name that needs them is touched.
``pitchbot.simulate`` is the function (the module of that name is imported
with ``from pitchbot.simulate import ThrowResult``).  ``pitchbot.search``,
``pitchbot.plan`` and ``pitchbot.measure`` are the subpackages of those names,
made callable: ``pitchbot.search("paper")`` calls :func:`pitchbot.api.search`,
and ``pitchbot.search.Atlas`` or ``import pitchbot.search.run`` work as usual.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

from pitchbot.params import ParameterError, RobotParams, load_params

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY: dict[str, str] = {
    "simulate": "pitchbot.simulate",
    "simulate_batch": "pitchbot.simulate",
    "BatchResult": "pitchbot.simulate",
    "EngineOptions": "pitchbot.simulate",
    "Release": "pitchbot.simulate",
    "ThrowResult": "pitchbot.simulate",
    "Trajectory": "pitchbot.simulate",
    "Mode": "pitchbot.hybrid",
    "Status": "pitchbot.hybrid",
    "search": "pitchbot.search",  # the callable subpackage (pitchbot.api.callable_package)
    "plan": "pitchbot.plan",
    "measure": "pitchbot.measure",
    "seeds": "pitchbot.api",
    "plan_goal": "pitchbot.api",
    "study_independent": "pitchbot.api",
    "Atlas": "pitchbot.search.atlas",
    "load_atlas": "pitchbot.search.atlas",
    "Target": "pitchbot.plan.criterion",
    "PlanResult": "pitchbot.plan.criterion",
    "export_command": "pitchbot.plan.export",
    "GoalBox": "pitchbot.flight",
    "GoalPlan": "pitchbot.goal.planner",
    "IndependentStudy": "pitchbot.studies",
    "Measurement": "pitchbot.measure.pipeline",
    "render_throw": "pitchbot.measure.render",
}

# the callable subpackages: the name is the package itself
_PACKAGES = frozenset({"search", "plan", "measure"})
# a function named like its module: the import system must not rebind the name to the
# module when ``pitchbot.simulate`` is first imported
_SHADOWED = frozenset({"simulate"})

__all__ = [
    "Atlas",
    "BatchResult",
    "EngineOptions",
    "GoalBox",
    "GoalPlan",
    "IndependentStudy",
    "Measurement",
    "Mode",
    "ParameterError",
    "PlanResult",
    "Release",
    "RobotParams",
    "Status",
    "Target",
    "ThrowResult",
    "Trajectory",
    "__version__",
    "export_command",
    "load_atlas",
    "load_params",
    "measure",
    "plan",
    "plan_goal",
    "render_throw",
    "search",
    "seeds",
    "simulate",
    "simulate_batch",
    "study_independent",
]

if TYPE_CHECKING:  # for type checkers and IDEs; at run time these come from __getattr__
    from pitchbot.api import measure, plan, plan_goal, search, seeds, study_independent  # callables
    from pitchbot.flight import GoalBox
    from pitchbot.goal.planner import GoalPlan
    from pitchbot.hybrid import Mode, Status
    from pitchbot.measure.pipeline import Measurement
    from pitchbot.measure.render import render_throw
    from pitchbot.plan.criterion import PlanResult, Target
    from pitchbot.plan.export import export_command
    from pitchbot.search.atlas import Atlas, load_atlas
    from pitchbot.simulate import (
        BatchResult,
        EngineOptions,
        Release,
        ThrowResult,
        Trajectory,
        simulate,
        simulate_batch,
    )
    from pitchbot.studies import IndependentStudy


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'pitchbot' has no attribute {name!r}")
    imported = importlib.import_module(module)
    value = imported if name in _PACKAGES else getattr(imported, name)
    globals()[name] = value  # the module dict, not setattr: cached for the next lookup
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Namespace(types.ModuleType):
    """The ``pitchbot`` module: keeps the public functions named like submodules."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _SHADOWED and isinstance(value, types.ModuleType):
            return  # `import pitchbot.search` binds the subpackage here; the function stays
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Namespace
