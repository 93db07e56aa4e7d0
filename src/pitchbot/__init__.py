"""pitchbot: simulate, search and plan throws of a one-joint pitching robot.

The robot is the one of Mori, Ueda and Ogasawara, "1-DOF Dynamic Pitching
Robot that Independently Controls Velocity, Angular Velocity, and Direction
of a Ball".  Conventions (frames, signs, units, parameter names) follow
MODEL.md.  The public API is re-exported here.

The re-exports are loaded on first use (``pitchbot.simulate`` imports numpy,
numba and the engine), so that ``import pitchbot.cli`` is quick and a Ctrl-C
during the command's start-up reaches :func:`pitchbot.cli.main`, which exits
with one line and code 130.  ``from pitchbot import simulate`` works as before.
"""

import importlib
import sys
import types

__version__ = "0.1.0"

_EXPORTS = {
    "Mode": "pitchbot.hybrid",
    "Status": "pitchbot.hybrid",
    "ParameterError": "pitchbot.params",
    "RobotParams": "pitchbot.params",
    "load_params": "pitchbot.params",
    "BatchResult": "pitchbot.simulate",
    "EngineOptions": "pitchbot.simulate",
    "Release": "pitchbot.simulate",
    "ThrowResult": "pitchbot.simulate",
    "simulate": "pitchbot.simulate",
    "simulate_batch": "pitchbot.simulate",
}

__all__ = sorted([*_EXPORTS, "__version__"])


class _Package(types.ModuleType):
    """The ``pitchbot`` package: exports are imported when first read."""

    def __getattr__(self, name: str):
        module = _EXPORTS.get(name)
        if module is None:
            raise AttributeError(f"module 'pitchbot' has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        types.ModuleType.__setattr__(self, name, value)
        return value

    def __setattr__(self, name: str, value) -> None:
        # Importing the submodule pitchbot.simulate sets the package's attribute "simulate" to
        # the module; the package's `simulate` stays the function, as with eager re-exports.
        if name in _EXPORTS and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(_EXPORTS))


sys.modules[__name__].__class__ = _Package
