"""Figures of the planners and studies (matplotlib is imported only here, inside the functions).

* :func:`plot_plan`: the paper's per-throw figure (Figs. 10-14): (a) link and
  disk snapshots of the planned throw in the x-y plane, (c) J against
  iteration (annealing; for the exact planner the Gauss-Newton iterations of
  the chosen seed), the minimum circled in red, (d) the torque command.
* :func:`plot_independent`: Fig. 9, the base point and throws 1-6 in the
  (v, d_b, omega) space, targets and achieved throws.
* :func:`plot_two_variable`: Fig. 8 (throws A-E in the v-d_b plane over the
  atlas), with Figs. 15 and 16 (the disk paths of A-C and C-E).
* :func:`plot_study_throws`: one :func:`plot_plan` figure per throw of a study.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pitchbot.outputs import save_figure

if TYPE_CHECKING:
    from pitchbot.plan.criterion import PlanResult, Seeds

__all__ = [
    "independent_figure",
    "plan_figure",
    "plot_independent",
    "plot_plan",
    "plot_study_throws",
    "plot_two_variable",
    "two_variable_figure",
]

_LINK = "#555555"
_DISK = "#1f5fbf"


def _figure(w: float, h: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), layout="constrained")


def _trajectory(result: PlanResult):
    from pitchbot.simulate import simulate

    return simulate(result.weights, result.params, result.plane, trajectory=True)


def _draw_snapshots(ax: Any, throw: Any, n_snap: int = 10, flight_time: float = 0.12) -> None:
    """Link and disk poses up to release (older ones fainter), then the flight (dashed)."""
    from matplotlib.patches import Circle, Polygon

    tr = throw.trajectory
    p = throw.params
    rel = throw.release
    t_stop = rel.t if rel is not None else throw.end_time
    contact = np.flatnonzero(tr.t <= t_stop + 1e-12)
    contact = contact[tr.mode[contact] != 3] if contact.size else contact
    if contact.size == 0:
        return
    # start the snapshots when the link has begun to move
    moving = contact[np.abs(tr.theta[contact] - tr.theta[contact[0]]) > math.radians(0.5)]
    first = moving[0] if moving.size else contact[0]
    times = np.linspace(tr.t[first], t_stop, n_snap)
    idx = np.unique(np.clip(np.searchsorted(tr.t[contact], times), 0, contact.size - 1))
    idx = contact[idx]
    for k, i in enumerate(idx):
        alpha = 0.2 + 0.8 * (k + 1) / len(idx)
        th = tr.theta[i]
        e = np.array([math.cos(th), math.sin(th)])
        n = np.array([-math.sin(th), math.cos(th)])
        half = 0.5 * p.d * n
        ax.add_patch(Polygon(np.array([-half, p.L * e - half, p.L * e + half, half]), closed=True,
                             facecolor=_LINK, edgecolor=_LINK, alpha=alpha, lw=0.6))  # fmt: skip
        bx, by, ang = tr.ball_x[i], tr.ball_y[i], tr.ball_angle[i]
        ax.add_patch(Circle((bx, by), p.r, fill=False, edgecolor=_DISK, alpha=alpha, lw=1.0))
        ax.plot(
            [bx, bx + p.r * math.cos(ang)], [by, by + p.r * math.sin(ang)], color=_DISK, alpha=alpha, lw=1
        )
    ax.plot(tr.ball_x[contact], tr.ball_y[contact], color=_DISK, lw=0.7)
    if rel is not None:
        s = np.linspace(0.0, flight_time, 30)
        x = rel.position[0] + rel.velocity[0] * s
        y = rel.position[1] + rel.velocity[1] * s - 0.5 * p.gravity(throw.plane) * s * s
        ax.plot(x, y, "--", color=_DISK, lw=1)
        for sk in (flight_time / 2, flight_time):
            j = int(np.argmin(np.abs(s - sk)))
            ax.add_patch(Circle((x[j], y[j]), p.r, fill=False, edgecolor=_DISK, ls="--", lw=0.8, alpha=0.7))
    ax.plot([0], [0], "ko", ms=3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _log_axis(ax: Any, lo: float, hi: float) -> None:
    """A log y axis with plain tick labels: decades as 10^k, and, when the data span less than
    about a decade and a half, the in-between ticks as plain numbers (0.4, 2, 6) instead of
    matplotlib's "4x10^0"."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    if hi / lo < 30:
        ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _pos: f"{y:.3g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def plan_figure(result: PlanResult, title: str | None = None) -> Any:
    """The per-throw figure of a plan (paper Figs. 10-14 (a), (c), (d)) on a bare Figure.

    (a) link and disk snapshots in the x-y plane, m; (c) J against iteration;
    (d) the torque command, N m, against time, s.

    Parameters
    ----------
    result : PlanResult
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from pitchbot.torque import torque_profile

    throw = _trajectory(result)
    fig = _figure(13, 4.2)
    axs = fig.subplots(1, 3, width_ratios=[1.2, 1, 1])
    _draw_snapshots(axs[0], throw)
    axs[0].set_title("(a) simulation")
    ax = axs[1]
    hist = result.history
    if hist is not None and len(hist) > 0:
        it = np.arange(len(hist))
        ax.plot(it, hist, lw=0.8, label="J (current)")
        if result.best_history is not None:
            ax.plot(it, result.best_history, lw=1.2, color="k", label="best J")
        k = int(np.nanargmin(hist))
        ax.plot([k], [hist[k]], "o", mfc="none", mec="r", ms=9, mew=1.5, label=f"min J = {hist[k]:.3g}")
        finite = np.asarray(hist)[np.isfinite(hist)]
        if finite.size and np.all(finite > 0):
            _log_axis(ax, float(finite.min()), float(finite.max()))
        ax.legend(fontsize=8)
    ax.set_xlabel(
        "number of iteration" if result.method == "anneal" else "Gauss-Newton iteration (chosen seed)"
    )
    ax.set_ylabel("criterion function J")
    ax.set_title("(c) simulated annealing" if result.method == "anneal" else "(c) exact solver")
    t = np.linspace(0, result.params.t_end, 1001)
    tau = torque_profile(result.weights, result.params, t, result.plane)
    ax = axs[2]
    ax.plot(t, tau, color="k")
    if throw.release is not None:
        ax.axvline(throw.release.t, color="r", ls=":", lw=1, label=f"release {throw.release.t:.3f} s")
        ax.legend(fontsize=8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("joint torque [N m]")
    ax.set_title("(d) obtained joint torque")
    a = result.achieved
    head = title or "planned throw"
    fig.suptitle(
        f"{head}: v = {a[0]:.4f} m/s, d_b = {a[1]:.3f} deg, omega = {a[2]:.1f} deg/s "
        f"({result.method}, {result.status}); no panel (b): the paper's (b) is the experiment's video",
        fontsize=10,
    )
    return fig


def plot_plan(result: PlanResult, path: str | Path, title: str | None = None, dpi: int = 150) -> Path:
    """Draw :func:`plan_figure` into ``path`` (format from the extension: png, svg, pdf, ...).

    Parameters
    ----------
    result : PlanResult
    path : str or Path
    title : str, optional
    dpi : int
        Dots per inch of raster formats.

    Returns
    -------
    Path
    """
    path = Path(path)
    save_figure(plan_figure(result, title), path, dpi=dpi)
    return path


_Label = tuple[str, float, float]


def _label_groups(points: list[_Label], span: tuple[float, float]) -> list[_Label]:
    """Merge the labels of points closer than 3 % of the axis spans into one ("base, 5, 6")."""
    groups: list[list[tuple[str, float, float]]] = []
    for name, x, y in points:
        for g in groups:
            if abs(g[0][1] - x) <= 0.03 * span[0] and abs(g[0][2] - y) <= 0.03 * span[1]:
                g.append((name, x, y))
                break
        else:
            groups.append([(name, x, y)])
    return [(", ".join(n for n, _, _ in g), g[0][1], g[0][2]) for g in groups]


def independent_figure(study: Any) -> Any:
    """Fig. 9 on a bare Figure: base point and throws 1-6 in the (v m/s, d_b deg, omega deg/s)
    space, with the three 2-D projections.

    Squares are the targets, filled dots the planned throws that reach them, crosses the
    nearest throws of unreachable targets; the colour says which variable a throw changes
    (legend).  Labels of throws that fall on one point of a projection are merged.
    """
    from matplotlib.lines import Line2D

    fig = _figure(12, 8.6)
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    proj = [fig.add_subplot(2, 2, k) for k in (2, 3, 4)]
    colors = {"base": "k", "v": "tab:blue", "direction_deg": "tab:green", "omega_deg_s": "tab:red"}
    base = next(t for t in study.throws if t.name == "base")
    b = base.result.achieved
    pairs = [(0, 1), (0, 2), (1, 2)]
    names = ["velocity [m/s]", "direction [deg]", "angular velocity [deg/s]"]
    every = np.array([np.r_[t.target.as_array(), t.result.achieved] for t in study.throws])
    allpts = np.vstack([every[:, :3], every[:, 3:]])
    span = np.ptp(allpts, axis=0) + 1e-12
    labels: list[list[tuple[str, float, float]]] = [[], [], []]
    for t in study.throws:
        c = colors["base" if t.varied is None else t.varied]
        tg = t.target.as_array()
        a = t.result.achieved
        reached = t.result.ok
        mark = "o" if reached else "x"
        ax3.scatter(*tg, marker="s", facecolors="none", edgecolors=c, s=40)
        ax3.scatter(*a, marker=mark, color=c, s=30, depthshade=False)
        ax3.plot(*np.column_stack([b, a]), color=c, lw=0.8)
        ax3.text(*a, f" {t.name}", fontsize=8)
        for k, (ax, (i, j)) in enumerate(zip(proj, pairs, strict=True)):
            ax.scatter(tg[i], tg[j], marker="s", facecolors="none", edgecolors=c, s=44, zorder=2)
            ax.scatter(a[i], a[j], marker=mark, color=c, s=30, zorder=3)
            ax.plot([b[i], a[i]], [b[j], a[j]], color=c, lw=0.8, zorder=1)
            labels[k].append((t.name, a[i], a[j]))
    for k, (ax, (i, j)) in enumerate(zip(proj, pairs, strict=True)):
        for text, x, y in _label_groups(labels[k], (span[i], span[j])):
            box = {"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8}
            ax.annotate(text, (x, y), fontsize=8, xytext=(5, 4), textcoords="offset points", bbox=box)
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[j])
        ax.grid(alpha=0.3)
        ax.margins(0.08)
    ax3.set_xlabel(names[0])
    ax3.set_ylabel(names[1])
    ax3.set_zlabel(names[2])
    handles = [
        Line2D([], [], color="k", marker="o", ls="", label="base point"),
        Line2D([], [], color="tab:blue", lw=2, label="throws 1, 2: change v"),
        Line2D([], [], color="tab:green", lw=2, label="throws 3, 4: change d_b"),
        Line2D([], [], color="tab:red", lw=2, label="throws 5, 6: change omega"),
        Line2D([], [], color="0.3", marker="s", mfc="none", ls="", label="target"),
        Line2D([], [], color="0.3", marker="o", ls="", label="planned throw (reached)"),
        Line2D([], [], color="0.3", marker="x", ls="", label="nearest throw (target unreachable)"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=9, frameon=False)
    fig.suptitle("Fig. 9: independent control of three kinematic variables (base point and throws 1-6)")
    return fig


def plot_independent(study: Any, path: str | Path, dpi: int = 150) -> Path:
    """Draw :func:`independent_figure` (Fig. 9) into ``path``; returns the Path."""
    path = Path(path)
    save_figure(independent_figure(study), path, dpi=dpi)
    return path


def two_variable_figure(study: Any, seeds: Seeds | None = None) -> Any:
    """Fig. 8 on a bare Figure (A-E in the v-d_b plane, m/s and deg, over the atlas if ``seeds``
    is given) with Figs. 15, 16 (the disk paths, m).

    The paths panels show the disk up to release (solid), 0.15 s of flight (dashed) with a dot
    every 25 ms (their spacing shows the speed) and the link at release, at equal scale with the
    axes fitted to the paths; the release values are in the legends below.
    """
    fig = _figure(15, 4.6)
    axs = fig.subplots(1, 3, width_ratios=[1, 1.3, 1.3])
    ax = axs[0]
    if seeds is not None and len(seeds):
        ax.scatter(seeds.values[:, 1], seeds.values[:, 0], s=0.3, color="0.8", rasterized=True, label="atlas")
    for k, t in enumerate(study.throws):
        a = t.result.achieved
        tv, td, _ = t.target.values()
        ax.scatter([td], [tv], marker="s", facecolors="none", edgecolors="k", s=50,
                   label="target" if k == 0 else None)  # fmt: skip
        ax.scatter([a[1]], [a[0]], color="tab:red" if t.result.ok else "tab:gray", s=25,
                   label="planned throw" if k == 0 else None)  # fmt: skip
        ax.annotate(t.name, (a[1], a[0]), xytext=(4, 4), textcoords="offset points")
    ax.legend(fontsize=8.5, loc="lower right", markerscale=1.5)
    ax.set_xlabel("direction [deg]")
    ax.set_ylabel("velocity [m/s]")
    ax.set_title("Fig. 8: independent control of velocity and direction", fontsize=11)
    if seeds is not None and len(seeds):
        ds = [t.target.direction_deg for t in study.throws]
        vs = [t.target.v for t in study.throws]
        ax.set_xlim(min(ds) - 8, max(ds) + 8)
        ax.set_ylim(min(vs) - 0.3, max(vs) + 0.3)
    groups = [("Fig. 15: same velocity, ", ("A", "B", "C")), ("Fig. 16: same direction, ", ("C", "D", "E"))]
    by_name = {t.name: t for t in study.throws}
    for ax, (label, names) in zip(axs[1:], groups, strict=True):
        xs: list[np.ndarray] = [np.zeros(1)]
        ys: list[np.ndarray] = [np.zeros(1)]
        for k, name in enumerate(names):
            if name not in by_name:
                continue
            r = by_name[name].result
            throw = _trajectory(r)
            tr = throw.trajectory
            c = f"C{k}"
            rel = throw.release
            t_stop = rel.t if rel is not None else throw.end_time
            m = tr.t <= t_stop
            ax.plot(tr.ball_x[m], tr.ball_y[m], color=c, lw=1.0)
            xs.append(tr.ball_x[m])
            ys.append(tr.ball_y[m])
            if rel is not None:
                s = np.linspace(0, 0.15, 31)
                legend = (
                    f"{name}: {rel.v:.3f} m/s, {rel.direction_deg:.1f} deg, {rel.omega_deg_s:.0f} deg/s "
                    f"(released from the {rel.mode.label})"
                )
                x = rel.position[0] + rel.velocity[0] * s
                y = rel.position[1] + rel.velocity[1] * s
                ax.plot(x, y, "--", color=c, lw=1.0, label=legend)
                ax.plot(x[::5], y[::5], "o", color=c, ms=3)
                xs.append(x)
                ys.append(y)
                th = rel.link_angle
                ax.plot(
                    [0, r.params.L * math.cos(th)], [0, r.params.L * math.sin(th)], color=c, lw=3, alpha=0.5
                )
                xs.append(np.array([r.params.L * math.cos(th)]))
                ys.append(np.array([r.params.L * math.sin(th)]))
        ax.plot([0], [0], "ko", ms=3)
        x_all, y_all = np.concatenate(xs), np.concatenate(ys)
        pad = 0.06 * max(np.ptp(x_all), np.ptp(y_all))
        ax.set_xlim(x_all.min() - pad, x_all.max() + pad)
        ax.set_ylim(y_all.min() - pad, y_all.max() + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(label + "throws " + "-".join(names[::2]), fontsize=11)
        ax.grid(alpha=0.25)
        ax.legend(fontsize=8.5, loc="upper center", bbox_to_anchor=(0.5, -0.2), frameon=False)
    return fig


def plot_two_variable(study: Any, path: str | Path, seeds: Seeds | None = None, dpi: int = 150) -> Path:
    """Draw :func:`two_variable_figure` (Figs. 8, 15, 16) into ``path``; returns the Path."""
    path = Path(path)
    save_figure(two_variable_figure(study, seeds), path, dpi=dpi)
    return path


def plot_study_throws(study: Any, out_dir: str | Path, prefix: str = "throw", ext: str = "png") -> list[Path]:
    """One :func:`plot_plan` figure per throw of a study, ``out_dir/<prefix>-<name>.<ext>``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for t in study.throws:
        paths.append(plot_plan(t.result, out / f"{prefix}-{t.name}.{ext}", title=f"throw {t.name}"))
    return paths
