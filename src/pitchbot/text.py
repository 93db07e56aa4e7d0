"""Small text formatting shared by the CLI and the report (no heavy imports)."""

from __future__ import annotations

import math

__all__ = ["format_arc"]


def format_arc(lo: float, hi: float, digits: int = 1) -> str:
    """A range of directions on the circle, deg: ``"190.0 .. 200.0 deg"``, or, when it wraps past 360,
    ``"358.9 .. 360/0 .. 358.6 deg (359.7 deg wide, through 0)"``.

    Parameters
    ----------
    lo, hi : float, deg
        The arc's ends in [0, 360), counter-clockwise from ``lo`` to ``hi``.
    digits : int
        Decimals shown.
    """
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "- (none)"
    if lo <= hi:
        return f"{lo:.{digits}f} .. {hi:.{digits}f} deg"
    width = (hi - lo) % 360.0
    return f"{lo:.{digits}f} .. 360/0 .. {hi:.{digits}f} deg ({width:.{digits}f} deg wide, through 0)"
