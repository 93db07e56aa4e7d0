"""pitchbot: simulate, search and plan throws of a one-joint pitching robot.

The robot is the one of Mori, Ueda and Ogasawara, "1-DOF Dynamic Pitching
Robot that Independently Controls Velocity, Angular Velocity, and Direction
of a Ball".  Conventions (frames, signs, units, parameter names) follow
MODEL.md.  The public API is re-exported here.
"""

from pitchbot.hybrid import Mode, Status
from pitchbot.params import ParameterError, RobotParams, load_params
from pitchbot.simulate import (
    BatchResult,
    EngineOptions,
    Release,
    ThrowResult,
    simulate,
    simulate_batch,
)

__version__ = "0.1.0"

__all__ = [
    "BatchResult",
    "EngineOptions",
    "Mode",
    "ParameterError",
    "Release",
    "RobotParams",
    "Status",
    "ThrowResult",
    "__version__",
    "load_params",
    "simulate",
    "simulate_batch",
]
