"""Figures of the vertical throws: the paper's Figs. 22-23 (matplotlib only here).

:func:`plot_goal_plan` draws, on a bare :class:`matplotlib.figure.Figure`:

* left, the x-y plane (m): snapshots of the link and the disk during the throw
  (every ``dt`` s, darker towards the release), the planned flight with the disk
  drawn every ``dt`` s up to the box, the other solutions' flights in grey, the
  box (walls and floor) and the robot's swing circle;
* right, the torque command (N m, hold torque included) against time (s), with
  the release and the entry into the box marked.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.flight import ballistic, swing_radius
from pitchbot.hybrid import Mode
from pitchbot.outputs import save_figure

__all__ = ["goal_plan_figure", "plot_goal_plan"]


def goal_plan_figure(plan: Any, title: str | None = None, dt: float = 0.03) -> Any:
    """A :class:`~pitchbot.goal.GoalPlan` (Figs. 22-23) on a bare Figure.

    Parameters
    ----------
    plan : GoalPlan
    title : str, optional
    dt : float, s
        Time between snapshots.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon, Rectangle

    from pitchbot.plots import _link_outline
    from pitchbot.simulate import simulate
    from pitchbot.torque import torque_profile

    p, plane, box = plan.params, plan.plane, plan.goal
    g = p.gravity(plane)
    fig = Figure(figsize=(12, 5.2), layout="constrained")
    ax, axt = fig.subplots(1, 2, width_ratios=[2.6, 1])
    for name, (x0, x1, y0, y1) in box.rectangles().items():
        ax.add_patch(
            Rectangle(
                (x0, y0),
                x1 - x0,
                y1 - y0,
                facecolor="#8d6e63",
                edgecolor="#4e342e",
                label="box" if name == "left" else None,
            )
        )
    R = swing_radius(p)
    ax.add_patch(Circle((0, 0), R, facecolor="none", edgecolor="#bbbbbb", ls=":", lw=0.8, label="swing"))
    ax.plot([0], [0], "ko", ms=4)
    # other solutions that enter the box: their flights, in grey, inside the axes
    xs, ys = [box.x, 0.0], [box.y, 0.0]
    others = [
        c for c in plan.candidates if c is not plan.chosen and c.throw.release is not None and c.entered
    ]
    for k, c in enumerate(others):
        rel = c.throw.release
        s = np.linspace(0, c.landing.t_flight, 100)
        bx, by = ballistic(rel.position, rel.velocity, s, g)
        label = f"other solutions that enter ({len(others)})" if k == 0 else None
        ax.plot(bx, by, color="#9e9e9e", lw=0.7, alpha=0.7, label=label)
        xs += [float(np.min(bx)), float(np.max(bx))]
        ys += [float(np.min(by)), float(np.max(by))]
    ch = plan.chosen
    if ch is not None:
        res = simulate(ch.weights, p, plane, trajectory=True)
        tr = res.trajectory
        rel = res.release
        contact = tr.mode != int(Mode.FLIGHT)
        tc = tr.t[contact]
        snaps = []
        t_next = 0.0
        for i in np.flatnonzero(contact):
            if tr.t[i] >= t_next:
                snaps.append(i)
                t_next = tr.t[i] + dt
        last = int(np.flatnonzero(contact)[-1])
        if last not in snaps:
            snaps.append(last)
        t_rel = rel.t if rel is not None else float(tc[-1])
        for i in snaps:
            a = 0.15 + 0.75 * (tr.t[i] / max(t_rel, 1e-9))
            ax.add_patch(
                Polygon(_link_outline(tr.theta[i], p.L, p.d), closed=True, facecolor="#37474f", alpha=a, lw=0)
            )
            ax.add_patch(
                Circle(
                    (tr.ball_x[i], tr.ball_y[i]), p.r, facecolor="none", edgecolor="#c62828", alpha=a, lw=1.0
                )
            )
        if rel is not None:
            t_fl = ch.landing.t_flight if math.isfinite(ch.landing.t_flight) else 1.0
            s_end = t_fl
            if g > 0 and math.isfinite(ch.landing.t_flight):  # on into the box, down to its floor
                vy_c = rel.velocity[1] - g * t_fl
                disc = vy_c**2 + 2 * g * (box.wall_height - p.r)
                s_end = t_fl + max((vy_c + math.sqrt(max(disc, 0.0))) / g, 0.0)
            s = np.linspace(0, s_end, 300)
            bx, by = ballistic(rel.position, rel.velocity, s, g)
            inside = (s <= t_fl) | ((bx - p.r >= box.left_inner) & (bx + p.r <= box.right_inner))
            stop = int(np.argmin(inside)) if not inside.all() else len(s)
            s, bx, by = s[:stop], bx[:stop], by[:stop]
            s_end = float(s[-1]) if len(s) else 0.0
            ax.plot(bx, by, color="#c62828", lw=1.2, label="planned flight")
            xs += list(bx)
            ys += list(by)
            for sk in np.arange(dt, s_end, dt):
                cx, cy = ballistic(rel.position, rel.velocity, sk, g)
                ax.add_patch(
                    Circle(
                        (float(cx), float(cy)),
                        p.r,
                        facecolor="none",
                        edgecolor="#c62828",
                        lw=0.6,
                        alpha=0.5,
                        ls="--",
                    )
                )
            # link after release (grey), up to the entry
            after = np.flatnonzero(~contact & (tr.t <= rel.t + t_fl))
            for i in after[:: max(1, len(after) // 6)]:
                ax.add_patch(
                    Polygon(
                        _link_outline(tr.theta[i], p.L, p.d),
                        closed=True,
                        facecolor="#b0bec5",
                        alpha=0.35,
                        lw=0,
                    )
                )
        lm = ch.landing
        info = (
            f"W = ({', '.join(f'{w:.3f}' for w in ch.weights)})\n"
            + (
                f"release t = {rel.t:.3f} s, v = {rel.v:.2f} m/s, d = {rel.direction_deg:.1f} deg\n"
                if rel is not None
                else ""
            )
            + f"{lm.reason}: t_flight = {lm.t_flight:.3f} s, enters at {lm.t_enter:.3f} s\n"
            f"margins left {lm.margins['left'] * 1e3:.1f} mm, right {lm.margins['right'] * 1e3:.1f} mm\n"
            f"{len(plan.solutions)} solution(s), pick: {plan.pick}"
        )
        ax.text(0.01, 0.99, info, transform=ax.transAxes, va="top", fontsize=8, family="monospace")
        t = np.linspace(0, p.t_end, 600)
        axt.plot(t, torque_profile(ch.weights, p, t, plane), color="#37474f")
        if rel is not None:
            axt.axvline(rel.t, color="#e8923a", ls="--", lw=1, label=f"release {rel.t:.3f} s")
        if math.isfinite(lm.t_enter) and lm.t_enter <= p.t_end * 1.5:
            axt.axvline(lm.t_enter, color="#6dbb6d", ls="--", lw=1, label=f"enters {lm.t_enter:.3f} s")
        axt.legend(fontsize=8)
    x0, x1, y0, y1 = box.bounds()
    xs += [x0, x1, -R, R]
    ys += [y0, y1, -R, R]
    pad = 0.08
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_aspect("equal")
    # the figure's height follows the scene's shape, so that equal axes fill it
    xr, yr = max(xs) - min(xs) + 2 * pad, max(ys) - min(ys) + 2 * pad
    fig.set_size_inches(12, min(9.0, max(4.5, 8.0 * yr / xr + 1.3)))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m] (gravity along -y)" if g > 0 else "y [m]")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    axt.set_xlabel("time [s]")
    axt.set_ylabel("joint torque [N m]")
    axt.grid(alpha=0.3)
    fig.suptitle(title or f"Throw into the box at ({box.x:g}, {box.y:g}) m: {plan.status}")
    return fig


def plot_goal_plan(plan: Any, out: str | Path, title: str | None = None, dt: float = 0.03) -> Path:
    """Draw :func:`goal_plan_figure` into ``out`` (format by extension); returns the Path."""
    out = Path(out)
    save_figure(goal_plan_figure(plan, title, dt), out, dpi=110)
    return out
