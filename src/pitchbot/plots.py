"""Figures.  The only module of pitchbot that imports matplotlib.

matplotlib is imported inside the functions, so importing this module is
cheap (the CLI reads :data:`PLOT_FORMATS` before it decides to plot).
Figures are drawn on a bare :class:`matplotlib.figure.Figure`, without
pyplot, so no GUI backend is touched and the caller's backend is left alone.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pitchbot.outputs import save_figure

if TYPE_CHECKING:
    from pitchbot.params import RobotParams
    from pitchbot.simulate import ThrowResult, Trajectory

__all__ = [
    "MODE_COLORS",
    "PLOT_FORMATS",
    "draw_forces",
    "draw_snapshots",
    "draw_torque",
    "plot_throw",
    "snapshot_indices",
    "throw_figure",
]

# File extensions plot functions can write (matplotlib picks the writer by extension).
PLOT_FORMATS: tuple[str, ...] = ("png", "svg", "pdf", "eps", "ps", "jpg", "jpeg", "tif", "tiff")

# Shading of the contact modes in time plots, by mode label.
MODE_COLORS: dict[str, str] = {
    "stopper": "#9e9e9e",
    "finger-link": "#4c8bd6",
    "fingertip": "#e8923a",
    "flight": "#6dbb6d",
}

_LINK_COLOR = "#37474f"
_DISK_COLOR = "#c62828"


def snapshot_indices(t: np.ndarray, t_stop: float, dt: float) -> np.ndarray:
    """Indices of recorded points nearest to 0, dt, 2 dt, ... up to and including ``t_stop``.

    Parameters
    ----------
    t : (n,) array, s
        Recorded times (non-decreasing; a time may repeat at a mode switch).
    t_stop : float, s
        Last snapshot time (e.g. the release); always included.
    dt : float, s
        Snapshot spacing.

    Returns
    -------
    (k,) int array, increasing, without repeats.
    """
    t = np.asarray(t, dtype=float)
    wanted = np.append(np.arange(0.0, t_stop - 0.4 * dt, dt), t_stop)
    idx = np.clip(np.searchsorted(t, wanted), 0, len(t) - 1)
    prev = np.clip(idx - 1, 0, len(t) - 1)
    nearer_prev = np.abs(t[prev] - wanted) < np.abs(t[idx] - wanted)
    idx = np.where(nearer_prev, prev, idx)
    # the release snapshot is the last point *before* the flight starts
    return np.unique(idx)


def _declutter(snaps: np.ndarray, tr: Trajectory, r: float) -> np.ndarray:
    """Drop snapshots that nearly repeat the last one kept (the slow start of a throw).

    A pose is kept when the link turned by 2 deg or more, or the disk moved by
    a fifth of its radius or more, since the last kept pose; the last pose
    (the release) is always kept.
    """
    keep = [snaps[0]]
    for i in snaps[1:-1]:
        j = keep[-1]
        turned = abs(tr.theta[i] - tr.theta[j]) >= math.radians(2.0)
        moved = math.hypot(tr.ball_x[i] - tr.ball_x[j], tr.ball_y[i] - tr.ball_y[j]) >= 0.2 * r
        if turned or moved:
            keep.append(i)
    if len(snaps) > 1:
        keep.append(snaps[-1])
    return np.array(keep, dtype=np.int64)


def _link_outline(theta: float, L: float, d: float) -> np.ndarray:
    e = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-math.sin(theta), math.cos(theta)])
    half = 0.5 * d * n
    return np.array([-half, L * e - half, L * e + half, half])


def _draw_pose(ax, theta, bx, by, angle, params, alpha, *, dashed=False, link=True) -> None:
    from matplotlib.patches import Circle, Polygon

    if link:
        ax.add_patch(
            Polygon(
                _link_outline(theta, params.L, params.d),
                closed=True,
                facecolor=_LINK_COLOR,
                edgecolor=_LINK_COLOR,
                alpha=alpha,
                lw=0.8,
                zorder=2,
            )
        )
    ax.add_patch(
        Circle(
            (bx, by),
            params.r,
            facecolor="none",
            edgecolor=_DISK_COLOR,
            alpha=alpha,
            lw=1.2,
            ls="--" if dashed else "-",
            zorder=3,
        )
    )
    ax.plot(
        [bx, bx + params.r * math.cos(angle)],
        [by, by + params.r * math.sin(angle)],
        color=_DISK_COLOR,
        alpha=alpha,
        lw=1.2,
        zorder=3,
    )


def _mode_intervals(result: ThrowResult, t_last: float) -> list[tuple[str, float, float]]:
    spans = []
    modes = result.modes
    t_end = result.release.t if result.release is not None else result.end_time
    for i, (mode, t0) in enumerate(modes):
        t1 = modes[i + 1][1] if i + 1 < len(modes) else t_end
        spans.append((mode.label, t0, t1))
    if result.release is not None and t_last > t_end:
        spans.append(("flight", t_end, t_last))
    return spans


def _check_throw(result: ThrowResult, snapshot_dt: float = 0.025, flight_time: float = 0.15) -> None:
    if result.trajectory is None:
        raise ValueError("plotting a throw needs its trajectory: use simulate(..., trajectory=True)")
    if not (snapshot_dt > 0 and flight_time >= 0):
        raise ValueError("snapshot_dt must be > 0 s and flight_time >= 0 s")


def draw_snapshots(ax, result: ThrowResult, snapshot_dt: float = 0.025, flight_time: float = 0.15) -> None:
    """Link and disk snapshots of a throw in the x-y plane (metres, equal axes) on ``ax``.

    Older poses are faded; the link is a bar of width ``d`` from the joint, the
    disk a circle with a line showing its spin; the disk centre's path before
    release is a thin line, its flight after release a dashed line with dashed
    disks, the link swinging on in grey.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : ThrowResult
        With a trajectory (``simulate(..., trajectory=True)``).
    snapshot_dt : float, s
        Time between snapshots.
    flight_time : float, s
        How long the flight after release is drawn.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    _check_throw(result, snapshot_dt, flight_time)
    tr = result.trajectory
    assert tr is not None
    params = result.params
    rel = result.release
    flight_id = 3  # Mode.FLIGHT
    contact = tr.mode != flight_id
    t_stop = rel.t if rel is not None else float(tr.t[contact][-1])

    ic = np.flatnonzero(contact)
    snaps = _declutter(ic[snapshot_indices(tr.t[ic], t_stop, snapshot_dt)], tr, params.r)
    k = len(snaps)
    for j, i in enumerate(snaps):
        alpha = 0.12 + 0.88 * (j / (k - 1)) ** 1.3 if k > 1 else 1.0
        _draw_pose(ax, tr.theta[i], tr.ball_x[i], tr.ball_y[i], tr.ball_angle[i], params, alpha)
    ax.plot(tr.ball_x[ic], tr.ball_y[ic], color=_DISK_COLOR, lw=0.8, alpha=0.6, zorder=1)
    ax.plot([0.0], [0.0], "o", color="black", ms=5, zorder=4)
    xs = [tr.ball_x[ic], np.array([0.0])]
    ys = [tr.ball_y[ic], np.array([0.0])]
    for i in snaps:
        outline = _link_outline(tr.theta[i], params.L, params.d)
        xs.append(outline[:, 0])
        ys.append(outline[:, 1])

    if rel is not None:
        g = params.gravity(result.plane)
        s = np.linspace(0.0, flight_time, 100)
        fx = rel.position[0] + rel.velocity[0] * s
        fy = rel.position[1] + rel.velocity[1] * s - 0.5 * g * s * s
        ax.plot(fx, fy, "--", color=_DISK_COLOR, lw=1.3, zorder=1)
        ax.plot([rel.position[0]], [rel.position[1]], "*", color="black", ms=10, zorder=5)
        xs.append(fx)
        ys.append(fy)
        # disks along the flight, spinning at the release rate
        i_rel = snaps[-1]
        spin_ccw = -math.radians(rel.omega_deg_s)
        n_flight = int(flight_time / (2 * snapshot_dt) + 1e-9)
        ifl = np.flatnonzero(~contact)
        for m in range(1, n_flight + 1):
            sm = 2 * snapshot_dt * m
            bx = rel.position[0] + rel.velocity[0] * sm
            by = rel.position[1] + rel.velocity[1] * sm - 0.5 * g * sm * sm
            angle = tr.ball_angle[i_rel] + spin_ccw * sm
            _draw_pose(ax, 0.0, bx, by, angle, params, 0.55, dashed=True, link=False)
            if ifl.size and tr.t[ifl[-1]] >= rel.t + sm:
                # the link swinging on after release, in grey
                j = ifl[np.searchsorted(tr.t[ifl], rel.t + sm)]
                ax.add_patch(_grey_link(tr.theta[j], params))
                outline = _link_outline(tr.theta[j], params.L, params.d)
                xs.append(outline[:, 0])
                ys.append(outline[:, 1])
            xs.append(np.array([bx - params.r, bx + params.r]))
            ys.append(np.array([by - params.r, by + params.r]))

    allx = np.concatenate(xs)
    ally = np.concatenate(ys)
    pad = params.r * 1.3
    ax.set_xlim(allx.min() - pad, allx.max() + pad)
    ax.set_ylim(ally.min() - pad, ally.max() + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.4, alpha=0.5)
    handles = [
        Patch(facecolor=_LINK_COLOR, label=f"link (every {snapshot_dt * 1e3:.0f} ms, older fainter)"),
        Line2D([], [], color=_DISK_COLOR, marker="o", mfc="none", ls="none", label="disk, line = spin"),
        Line2D([], [], color=_DISK_COLOR, lw=0.8, label="disk centre in contact"),
    ]
    if rel is not None:
        handles += [
            Line2D([], [], color=_DISK_COLOR, ls="--", label=f"flight, {flight_time:.2f} s"),
            Line2D([], [], color="black", marker="*", ls="none", ms=9, label="release"),
        ]
    ax.legend(handles=handles, loc="best", fontsize=8, framealpha=0.85)
    if rel is not None:
        title = (
            f"{result.status.label}: v = {rel.v:.3f} m/s, direction = {rel.direction_deg:.1f} deg, "
            f"omega = {rel.omega_deg_s:.1f} deg/s (cw)"
        )
    else:
        title = f"{result.status.label} ({result.plane} plane)"
    ax.set_title(title, fontsize=10)


def _time_axes(ax, result: ThrowResult, flight_time: float) -> tuple[float, list[tuple[str, float, float]]]:
    """Shade the contact modes and mark the release on a time axis; returns (t_last, spans)."""
    tr = result.trajectory
    assert tr is not None
    rel = result.release
    t_last = float(tr.t[-1])
    if rel is not None:
        t_last = max(t_last, min(rel.t + flight_time, t_last))
    spans = _mode_intervals(result, t_last)
    for label, t0, t1 in spans:
        if t1 > t0:
            ax.axvspan(t0, t1, color=MODE_COLORS.get(label, "#cccccc"), alpha=0.16, lw=0)
    for _, t0, _ in spans[1:]:
        ax.axvline(t0, color="#777777", lw=0.6, ls=":")
    if rel is not None:
        ax.axvline(rel.t, color="black", lw=1.0, ls="--")
    ax.axhline(0.0, color="black", lw=0.5)
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.set_xlabel("t [s]")
    ax.set_xlim(0.0, t_last)
    return t_last, spans


def draw_torque(ax, result: ThrowResult, flight_time: float = 0.15) -> None:
    """The joint torque [N m] against time [s] on ``ax``, contact modes shaded, release marked.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : ThrowResult
        With a trajectory.
    flight_time : float, s
        How long after release the time axis runs (at most to the recorded end).
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    _check_throw(result, flight_time=flight_time)
    tr = result.trajectory
    assert tr is not None
    rel = result.release
    _, spans = _time_axes(ax, result, flight_time)
    ax.plot(tr.t, tr.torque, color="black", lw=1.3)
    ax.set_ylabel("joint torque [N m]")
    mode_handles = [
        Patch(facecolor=MODE_COLORS.get(label, "#cccccc"), alpha=0.4, label=label)
        for label in dict.fromkeys(label for label, t0, t1 in spans)
    ]
    if rel is not None:
        mode_handles.append(Line2D([], [], color="black", ls="--", label=f"release, t = {rel.t:.3f} s"))
    ax.legend(handles=mode_handles, fontsize=8, loc="best", framealpha=0.85)
    ax.set_title("joint torque (modes shaded)", fontsize=10)


def draw_forces(ax, result: ThrowResult, flight_time: float = 0.15) -> None:
    """The normal and friction forces on the disk [N] against time [s] on ``ax``, while in contact.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : ThrowResult
        With a trajectory.
    flight_time : float, s
        How long after release the time axis runs (at most to the recorded end).
    """
    _check_throw(result, flight_time=flight_time)
    tr = result.trajectory
    assert tr is not None
    _time_axes(ax, result, flight_time)
    ic = np.flatnonzero(tr.mode != 3)  # Mode.FLIGHT
    ax.plot(tr.t[ic], tr.normal_force[ic], color="#1565c0", lw=1.3, label="normal force")
    ax.plot(tr.t[ic], tr.friction_force[ic], color="#ef6c00", lw=1.3, label="friction force")
    ax.set_title("contact forces on the disk", fontsize=10)
    ax.set_ylabel("force [N]")
    ax.legend(fontsize=8, loc="best", framealpha=0.85)


def throw_figure(
    result: ThrowResult,
    fig=None,
    *,
    snapshot_dt: float = 0.025,
    flight_time: float = 0.15,
):
    """The figure of one throw as in the paper's Figs. 10-14 (a), on a new or given figure.

    Top: :func:`draw_snapshots`; below: :func:`draw_torque` and :func:`draw_forces`.

    Parameters
    ----------
    result : ThrowResult
        With a trajectory.
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (default: a new bare :class:`~matplotlib.figure.Figure`, 11 x 9 in,
        without pyplot).
    snapshot_dt, flight_time : float, s
        As in :func:`draw_snapshots`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (its axes in ``fig.axes``: snapshots, torque, forces).
    """
    from matplotlib.figure import Figure

    _check_throw(result, snapshot_dt, flight_time)
    if fig is None:
        fig = Figure(figsize=(11.0, 9.0), layout="constrained")
    gs = fig.add_gridspec(2, 2, height_ratios=(1.35, 1.0))
    ax = fig.add_subplot(gs[0, :])
    ax_tau = fig.add_subplot(gs[1, 0])
    ax_f = fig.add_subplot(gs[1, 1], sharex=ax_tau)
    draw_snapshots(ax, result, snapshot_dt, flight_time)
    draw_torque(ax_tau, result, flight_time)
    draw_forces(ax_f, result, flight_time)
    return fig


def plot_throw(
    result: ThrowResult,
    path: str | Path,
    *,
    snapshot_dt: float = 0.025,
    flight_time: float = 0.15,
    dpi: int = 150,
) -> Path:
    """Draw one throw (:func:`throw_figure`) and write it to ``path``: the figure of
    ``pitchbot simulate --plot``.

    Parameters
    ----------
    result : ThrowResult
        From ``simulate(..., trajectory=True)``.
    path : str or Path
        Output file; the format comes from the extension (see :data:`PLOT_FORMATS`).
    snapshot_dt : float, s
        Time between snapshots (default 0.025 s).
    flight_time : float, s
        How long the flight after release is drawn (default 0.15 s).
    dpi : int
        Resolution of raster formats, dots per inch.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        The result has no trajectory, or the extension is not a known format.
    OSError
        The file cannot be written.
    """
    if result.trajectory is None:
        raise ValueError("plot_throw needs a trajectory: use simulate(..., trajectory=True)")
    path = Path(path)
    ext = path.suffix.lower().lstrip(".")
    if ext not in PLOT_FORMATS:
        raise ValueError(
            f"plot file {str(path)!r}: unknown format {ext!r}; allowed: {', '.join(PLOT_FORMATS)}"
        )
    fig = throw_figure(result, snapshot_dt=snapshot_dt, flight_time=flight_time)
    save_figure(fig, path, dpi=dpi)
    return path


def _grey_link(theta: float, params: RobotParams):
    from matplotlib.patches import Polygon

    return Polygon(
        _link_outline(theta, params.L, params.d),
        closed=True,
        facecolor="#b0bec5",
        edgecolor="#90a4ae",
        alpha=0.35,
        lw=0.6,
        zorder=1,
    )


def shown(fig: Any, path: str | Path | None = None, dpi: int = 150) -> Any:
    """Return a bare figure from a result's ``.plot()``, saved to ``path`` first if given.

    The figure is not registered with pyplot (no window, no duplicate in a
    notebook); pyplot is imported only so that IPython's display of figures is
    set up, so Jupyter shows the returned figure inline.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path, optional
        Also write the figure here (format from the extension).
    dpi : int
        Dots per inch of raster formats.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    try:  # loading the backend module sets up Jupyter's inline display (matplotlib_inline)
        plt._get_backend_mod()
    except AttributeError:  # pragma: no cover - a matplotlib without it
        pass

    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig
