"""Named robots (``--robot NAME``): calibrations of the paper's unknowns shipped with pitchbot.

Each preset is a TOML file in this package (read with :mod:`importlib.resources`, so it works from
a wheel as well as from a source tree).  The ``[robot]`` table holds the parameters the preset sets
(canonical names, SI units) over the built-in robot of the plane, a ``[vertical]`` table what it
sets on top in the vertical plane (the presets are calibrated in the horizontal plane, where the
paper's numbers are; the vertical torque_gain is ten times the horizontal one, as for the built-in
robot, so that the link lifts against gravity); a ``[preset]`` table says what
the robot is, what it reaches and the friction it needs, as measured by
``pitchbot calibrate --paper`` (the command that measured it is in ``measured_by``).  A preset file
is itself a valid ``--config`` file.

Order on the command line: ``--robot NAME`` first, then ``--config FILE``, then ``--set NAME=VALUE``,
then ``--mu`` / ``--mu-static``: later wins.
"""

from __future__ import annotations

import dataclasses
import functools
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from typing import TYPE_CHECKING, Any

from pitchbot.validate import ParameterError

if TYPE_CHECKING:
    from pitchbot.params import RobotParams

__all__ = ["Preset", "load_preset", "preset_names", "preset_params"]


@dataclass(frozen=True)
class Preset:
    """One named robot.

    Attributes
    ----------
    name : str
    description : str, what the robot is and why it is shipped
    reaches : str, what it reaches (the paper's targets it meets, measured)
    friction : str, the friction it needs (the largest ``|f_t| / f_n`` its planned throws need)
    measured_by : str, the command that measured ``reaches`` and ``friction``
    values : dict, canonical parameter name -> value (SI units) set by the preset
    vertical : dict, values applied on top in the vertical plane (e.g. the stronger torque_gain that
        lifts the link against gravity, as :data:`pitchbot.params.VERTICAL_DEFAULTS` does)
    targets_met : list of str, the ``calibrate --paper`` targets it meets
    """

    name: str
    description: str
    reaches: str
    friction: str
    measured_by: str
    values: dict[str, Any] = field(default_factory=dict)
    vertical: dict[str, Any] = field(default_factory=dict)
    targets_met: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "description": self.description,
            "values": dict(self.values),
            "vertical": dict(self.vertical),
            "reaches": self.reaches,
            "targets_met": list(self.targets_met),
            "friction": self.friction,
            "measured_by": self.measured_by,
        }


@functools.cache
def preset_names() -> tuple[str, ...]:
    """The names of the shipped presets, sorted ("default" first)."""
    names = [p.name[: -len(".toml")] for p in resources.files(__name__).iterdir() if p.name.endswith(".toml")]
    return tuple(sorted(names, key=lambda n: (n != "default", n)))


@functools.cache
def load_preset(name: str) -> Preset:
    """The preset called ``name``.

    Raises
    ------
    ParameterError
        An unknown name (the message lists the known ones) or a damaged preset file.
    """
    names = preset_names()
    if name not in names:
        raise ParameterError(f"--robot {name!r} is not a known robot; allowed: {', '.join(names)}")
    text = resources.files(__name__).joinpath(f"{name}.toml").read_text(encoding="utf-8")
    data = tomllib.loads(text)
    meta = data.get("preset", {})
    return Preset(
        name=name,
        description=str(meta.get("description", "")),
        reaches=str(meta.get("reaches", "")),
        friction=str(meta.get("friction", "")),
        measured_by=str(meta.get("measured_by", "")),
        values=dict(data.get("robot", {})),
        vertical=dict(data.get("vertical", {})),
        targets_met=tuple(meta.get("targets_met", ())),
    )


def preset_params(name: str, base: RobotParams | None = None, plane: str = "horizontal") -> RobotParams:
    """The robot of preset ``name``: its ``[robot]`` values over ``base`` (default: the built-in robot
    of ``plane``), and in the vertical plane its ``[vertical]`` values too.

    Raises
    ------
    ParameterError
        Unknown name or a value the robot does not accept.
    """
    from pitchbot.params import RobotParams, default_params

    preset = load_preset(name)
    try:
        params = RobotParams.from_mapping(preset.values, base=base or default_params(plane))
        if plane == "vertical" and preset.vertical:
            params = RobotParams.from_mapping(preset.vertical, base=params)
    except ParameterError as exc:
        raise ParameterError(f"--robot {name!r}: {exc}") from None
    # the preset's values are the preset's, not the user's (provenance in `pitchbot params`)
    applied = frozenset(params.user_set) - (base.user_set if base is not None else frozenset())
    return dataclasses.replace(
        params, user_set=params.user_set - applied, preset=name, preset_set=params.preset_set | applied
    )
