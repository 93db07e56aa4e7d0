"""The reachable region of goals, and random goals inside it.

A goal (an opening centre at rim level y) is *reachable* when some valid throw of
the atlas comes down through the level y inside the opening.
:func:`reachable_region` tabulates, per rim level, the x-range of the valid
throws' downward crossings whose box would stand outside the robot's swing;
:func:`random_goals` draws goals from the flights themselves (a random valid
throw, a random rim level it comes down through, the opening centred near its
crossing), keeping only boxes that this very atlas throw enters by the
closed-form test, so every goal drawn is reachable.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pitchbot.flight import DEFAULT_BOX, GoalBox, landing_batch
from pitchbot.goal.flights import FlightTable
from pitchbot.params import ParameterError, RobotParams

__all__ = ["random_goals", "reachable_region"]


def _crossing_x(table: FlightTable, level: float, g: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        if g > 0:
            disc = table.vy**2 + 2.0 * g * (table.y - level)
            s = (table.vy + np.sqrt(np.where(disc > 0, disc, np.nan))) / g
        else:
            s = np.where(table.vy < 0, (level - table.y) / table.vy, np.nan)
        s = np.where((s > 0) & table.valid, s, np.nan)
    return table.x + table.vx * s


def _outside_swing(x: float, y: float, params: RobotParams, **box: float) -> bool:
    try:
        GoalBox(x, y, **box).check_for(params)
    except ParameterError:
        return False
    return True


def _outside_swing_many(X: np.ndarray, Y: float, params: RobotParams, width: float) -> np.ndarray:
    """Vectorised :meth:`GoalBox.check_for` swing test for boxes of the default height/thickness."""
    from pitchbot.flight import swing_radius

    T, H = DEFAULT_BOX["wall_thickness"], DEFAULT_BOX["wall_height"]
    x0, x1 = X - 0.5 * width - T, X + 0.5 * width + T
    y0, y1 = Y - H - T, Y
    dx = np.where((x0 <= 0) & (x1 >= 0), 0.0, np.minimum(np.abs(x0), np.abs(x1)))
    dy = 0.0 if y0 <= 0 <= y1 else min(abs(y0), abs(y1))
    return np.hypot(dx, dy) >= swing_radius(params)


def reachable_region(
    table: FlightTable,
    params: RobotParams,
    plane: str = "vertical",
    levels: np.ndarray | None = None,
    width: float = DEFAULT_BOX["width"],
) -> list[dict[str, Any]]:
    """Per rim level: how many valid throws come down through it, and their x-range.

    Parameters
    ----------
    table : FlightTable
    params : RobotParams
    plane : str
    levels : array of float, m
        Rim levels (default -0.5 .. 0.4 m in 0.1 m steps).
    width : float, m
        Box width used for the swing test.

    Returns
    -------
    list of dict
        ``{"y": m, "n": count, "x_min": m, "x_max": m, "x_p5": m, "x_p95": m}`` (NaN when none).
    """
    g = params.gravity(plane)
    levels = np.round(np.arange(-0.5, 0.41, 0.1), 10) if levels is None else np.asarray(levels, float)
    out = []
    for Y in levels:
        xc = _crossing_x(table, float(Y), g)
        xc = xc[np.isfinite(xc)]
        xc = xc[_outside_swing_many(xc, float(Y), params, width)]
        row: dict[str, Any] = {"y": float(Y) + 0.0, "n": int(xc.size)}  # + 0.0: no -0 rim level
        for k, f in (("x_min", np.min), ("x_max", np.max)):
            row[k] = float(f(xc)) if xc.size else math.nan
        row["x_p5"] = float(np.percentile(xc, 5)) if xc.size else math.nan
        row["x_p95"] = float(np.percentile(xc, 95)) if xc.size else math.nan
        out.append(row)
    return out


def random_goals(
    table: FlightTable,
    params: RobotParams,
    n: int,
    rng: np.random.Generator | int = 0,
    plane: str = "vertical",
    y_range: tuple[float, float] = (-0.4, 0.15),
    jitter: float = 0.25,
    max_tries: int = 100_000,
    **box: float,
) -> list[GoalBox]:
    """``n`` random reachable goals (module docstring), deterministic for a seed.

    Parameters
    ----------
    table : FlightTable
    params : RobotParams
    n : int
    rng : numpy.random.Generator or int
    plane : str
    y_range : (float, float), m
        Rim levels drawn uniformly from this range.
    jitter : float
        The opening centre is drawn within +-jitter (W/2 - r) of the throw's crossing.
    max_tries : int
    **box
        ``width``, ``wall_height``, ``wall_thickness`` of the boxes (m).
    """
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    g = params.gravity(plane)
    rows = np.flatnonzero(table.valid)
    if rows.size == 0:
        raise ParameterError("no valid throws to draw goals from; allowed: an atlas with released throws")
    width = box.get("width", DEFAULT_BOX["width"])
    half = 0.5 * width - params.r
    goals: list[GoalBox] = []
    for _ in range(max_tries):
        if len(goals) >= n:
            break
        i = int(rng.choice(rows))
        Y = float(rng.uniform(*y_range))
        u = float(rng.uniform(-1.0, 1.0))
        one = FlightTable(
            table.weights[i : i + 1],
            table.t_release[i : i + 1],
            table.x[i : i + 1],
            table.y[i : i + 1],
            table.vx[i : i + 1],
            table.vy[i : i + 1],
            table.valid[i : i + 1],
        )
        xc = float(_crossing_x(one, Y, g)[0])
        if not math.isfinite(xc):
            continue
        X = xc + jitter * half * u
        if not _outside_swing(X, Y, params, **box):
            continue
        goal = GoalBox(X, Y, **box)
        lb = landing_batch(one.x, one.y, one.vx, one.vy, goal, params.r, g, n_samples=200)
        if bool(lb["entered"][0]):
            goals.append(goal)
    return goals
