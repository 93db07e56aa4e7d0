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

The names are loaded on first use (``pitchbot.simulate`` imports numpy, numba
and the engine), so that ``import pitchbot`` and ``import pitchbot.cli`` are
quick and a Ctrl-C during the command's start-up reaches
:func:`pitchbot.cli.main`, which exits with one line and code 130.

``pitchbot.simulate`` is the function (the module of that name is imported
with ``from pitchbot.simulate import ThrowResult``).  ``pitchbot.search``,
``pitchbot.plan`` and ``pitchbot.measure`` are the subpackages of those names,
made callable: ``pitchbot.search("paper")`` calls :func:`pitchbot.api.search`,
and ``pitchbot.search.Atlas`` or ``import pitchbot.search.run`` work as usual.
"""

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "Mode": "pitchbot.hybrid",
    "Status": "pitchbot.hybrid",
    "ParameterError": "pitchbot.params",
    "RobotParams": "pitchbot.params",
    "load_params": "pitchbot.params",
    "BatchResult": "pitchbot.simulate",
    "EnergyAccount": "pitchbot.simulate",
    "EngineOptions": "pitchbot.simulate",
    "Release": "pitchbot.simulate",
    "ThrowResult": "pitchbot.simulate",
    "Trajectory": "pitchbot.simulate",
    "simulate": "pitchbot.simulate",
    "simulate_batch": "pitchbot.simulate",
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

# modules that load the engine: numba is imported first without scipy (pitchbot.startup)
_ENGINE_MODULES = frozenset({"pitchbot.simulate", "pitchbot.api", "pitchbot.search", "pitchbot.plan"})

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

if TYPE_CHECKING:  # for type checkers and IDEs; at run time these come from _Package.__getattr__
    from pitchbot.api import measure, plan, plan_goal, search, seeds, study_independent  # callables
    from pitchbot.flight import GoalBox
    from pitchbot.goal.planner import GoalPlan
    from pitchbot.hybrid import Mode, Status
    from pitchbot.measure.pipeline import Measurement
    from pitchbot.measure.render import render_throw
    from pitchbot.params import ParameterError, RobotParams, load_params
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


class _Package(types.ModuleType):
    """The ``pitchbot`` package: exports are imported when first read."""

    def __getattr__(self, name: str) -> Any:
        module = _EXPORTS.get(name)
        if module is None:
            raise AttributeError(f"module 'pitchbot' has no attribute {name!r}")
        if module in _ENGINE_MODULES:
            from pitchbot.startup import load_numba_without_scipy

            load_numba_without_scipy()
        imported = importlib.import_module(module)
        value = imported if name in _PACKAGES else getattr(imported, name)
        types.ModuleType.__setattr__(self, name, value)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        # Importing the submodule pitchbot.simulate sets the package's attribute "simulate" to
        # the module; the package's `simulate` stays the function, as with eager re-exports.
        if name in _EXPORTS and name not in _PACKAGES and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(_EXPORTS))


sys.modules[__name__].__class__ = _Package
