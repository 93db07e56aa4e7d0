"""Vertical-plane defaults: a robot set up to throw usefully into a box (paper section 6).

The horizontal defaults (:class:`pitchbot.RobotParams`, theta0 = pi/4,
torque_gain = 0.025 N m) do not throw in the vertical plane: gravity keeps the
disk pinned to the stopper or drops it down and to the side below 1 m/s.  The
paper does not give the vertical set-up (its Fig. 21 only shows an open-top box
some way off on the floor), so these are our choices, measured with the
engine over random and gridded weights in the paper's bounds:

``theta0 = 0`` rad
    The link starts horizontal along +x with the disk on top (the +n face),
    against the stopper.  Gravity then neither rolls the disk in nor out, so the
    start is a rest state (with the hold torque), and a counter-clockwise
    stroke works like a catapult: the disk rolls out to the tip and leaves it
    up and to the left.  A downward-tilted link (theta0 < 0) lets the disk roll
    off before the command starts; theta0 >= 0.1 rad releases almost
    horizontally with little height.
``torque_gain = 0.25`` N m per unit weight
    Ten times the horizontal gain: throwing upward must lift the link against
    gravity.  With it the paper's grid releases at about 0.2-6.6 m/s, 94 %
    of throws leave without re-contact, and the flights come down through
    rim levels from about -0.5 m to +0.2 m (joint height 0) between x = -2.2 m
    and x = -0.3 m (see :func:`pitchbot.goal.reachable_region`).
``hold_torque = True``
    The motor holds the initial pose against gravity (MODEL.md section 3) and
    keeps that constant torque on during and after the command.  Without it
    the link falls before the first basis function (c_1 = 2/7 s) acts and
    the disk drops off at about 0.7 m/s.

Every other value is the horizontal default, and every value stays
overridable: :func:`vertical_defaults` takes changes as keywords, and the
CLI's vertical commands start from these values, then apply ``--config FILE``,
then ``--set NAME=VALUE`` (a config file written by ``pitchbot params`` holds
every name, so it replaces these defaults entirely; ``--base horizontal``
starts from the horizontal defaults instead).
"""

from __future__ import annotations

from typing import Any

from pitchbot.params import VERTICAL_DEFAULTS, RobotParams, default_params

__all__ = ["VERTICAL_CHANGES", "vertical_defaults", "base_params"]

# the values live in pitchbot.params (default_params("vertical")), so that every
# command in the vertical plane starts from them
VERTICAL_CHANGES: dict[str, Any] = dict(VERTICAL_DEFAULTS)

BASES = ("vertical", "horizontal")


def vertical_defaults(**changes: Any) -> RobotParams:
    """The robot's vertical-plane defaults (module docstring), with optional changes.

    Parameters
    ----------
    **changes
        Canonical parameter names and values applied on top (validated).

    Returns
    -------
    RobotParams
        ``user_set`` holds only the names in ``changes``.
    """
    base = default_params("vertical")
    return base.replace(**changes) if changes else base


def base_params(name: str = "vertical") -> RobotParams:
    """Defaults by name: ``"vertical"`` (:func:`vertical_defaults`) or ``"horizontal"`` (RobotParams())."""
    from pitchbot.params import ParameterError

    if name == "vertical":
        return vertical_defaults()
    if name == "horizontal":
        return RobotParams()
    raise ParameterError(f"base {name!r} is not allowed; allowed: {', '.join(BASES)}")
