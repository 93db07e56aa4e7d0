"""Figures of the report (matplotlib is imported only here, inside the functions).

* :func:`render_equations`: derived equations drawn with matplotlib's mathtext
  (no TeX installation, no internet), one line per equation.  The report shows
  these images and, beside them, the LaTeX source.
* :func:`animate_throw`: a GIF of one throw: the link, the disk with its spin
  marker, the contact mode, the release and the flight.
* :func:`plot_variable_pairs`: Figs. 17-19 (the simulated counterparts): the
  base throw and the two throws that change one variable, disk paths and
  torque commands.

Every function draws on a bare :class:`matplotlib.figure.Figure` with the Agg
canvas (no pyplot, no GUI) and writes the format given by the file extension.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["animate_throw", "plot_variable_pairs", "render_equations"]

_LINK = "#37474f"
_DISK = "#c62828"


def _figure(w: float, h: float, layout: str | None = "constrained"):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout=layout)
    FigureCanvasAgg(fig)
    return fig


def render_equations(
    lines: Sequence[tuple[str, str]],
    paths: Sequence[str | Path],
    title: str | None = None,
    fontsize: float = 15.0,
    dpi: int = 100,
) -> list[Path]:
    """Draw equations ``lhs = rhs`` (mathtext, one per line) into each of ``paths``.

    Parameters
    ----------
    lines : sequence of (latex, label)
        A mathtext-compatible LaTeX equation (without ``$``) and a plain-text label
        drawn to its right (may be empty).
    paths : sequence of path
        Output files (e.g. a .png and a .svg).
    title : str, optional
    fontsize : float, pt
    dpi : int

    Returns
    -------
    list of Path

    Raises
    ------
    ValueError
        A line mathtext cannot parse.
    """
    import re

    from matplotlib.mathtext import MathTextParser

    # mathtext puts the exponent of an accented symbol above the accent ("theta-dot squared" reads
    # as a dot under a 2); an empty group before the exponent puts it at the usual height
    accent = re.compile(r"(\\d?dot\{\\?\w+\})\^")
    lines = [(accent.sub(r"\1{}^", tex), label) for tex, label in lines]
    parser = MathTextParser("agg")
    for tex, _ in lines:
        parser.parse(f"${tex}$", dpi=72)  # raises ValueError on what mathtext cannot draw
    step = fontsize / 72 * 2.3
    n = len(lines) + (1 if title else 0)
    fig = _figure(11, 0.3 + step * n, layout=None)
    y = 1.0 - 0.15 / fig.get_figheight()
    dy = step / fig.get_figheight()
    if title:
        fig.text(0.01, y, title, fontsize=fontsize, weight="bold", va="top")
        y -= dy
    for tex, label in lines:
        fig.text(0.02, y, f"${tex}$", fontsize=fontsize, va="top")
        if label:
            fig.text(0.99, y, label, fontsize=fontsize - 2, va="top", ha="right", color="0.35")
        y -= dy
    out = []
    for p in paths:
        p = Path(p)
        fig.savefig(p, dpi=dpi, bbox_inches="tight", pad_inches=0.3, facecolor="white")
        out.append(p)
    return out


def _grab_once(fig: Any, dpi: float, writers: list[Any]) -> None:
    """Give every writer the current frame, rendered once.

    Both matplotlib writers grab a frame as ``fig.savefig(sink, format="rgba", dpi=dpi)``;
    the frame is rendered once into RGBA bytes and each writer's own ``grab_frame`` gets
    those bytes (the same pixels it would have rendered itself, so the same files),
    instead of the figure being drawn again for the GIF and for the MP4.
    """
    import io

    if len(writers) == 1:
        writers[0].grab_frame()
        return
    buf = io.BytesIO()
    fig.savefig(buf, format="rgba", dpi=dpi)
    data = buf.getbuffer()

    def cached(sink: Any, **kwargs: Any) -> None:
        if kwargs.get("format") != "rgba" or kwargs.get("dpi", dpi) != dpi:
            raise ValueError(f"a writer asked for a frame as {kwargs!r}; only rgba at dpi {dpi} is cached")
        sink.write(data)

    fig.savefig = cached  # an instance attribute: the method comes back when it is deleted
    try:
        for w in writers:
            w.grab_frame()
    finally:
        del fig.savefig


def animate_throw(
    result: Any,
    path: str | Path,
    frame_dt: float = 0.005,
    flight_time: float = 0.15,
    fps: int = 20,
    dpi: int = 100,
    hold_frames: int = 12,
    title: str | None = None,
    mp4: str | Path | None = None,
) -> dict[str, Any]:
    """Animate one throw into a GIF (matplotlib.animation + PillowWriter), and optionally an MP4.

    The link is a bar of width ``d``; the disk a circle with a radial line (the
    spin marker) that turns with the disk, edged in the colour of the contact
    mode (stopper, finger-link, fingertip, flight); the disk centre leaves a
    trail; after release a star marks the release point and the caption gives
    the release state.  The joint is the black dot at the origin.

    Parameters
    ----------
    result : ThrowResult
        Simulated with ``trajectory=True``.
    path : path
        The .gif file.
    frame_dt : float, s
        Simulated time between frames (the animation runs slower than real time
        when ``frame_dt * fps < 1``).
    flight_time : float, s
        Flight shown after release.
    fps : int
        Frames per second of the GIF.
    dpi : int
    hold_frames : int
        The last frame is held this many frame times (a pause before the loop restarts;
        the GIF stores it as one frame of longer duration).
    title : str, optional
    mp4 : path, optional
        Also write this H.264 MP4 (yuv420p, plays in browsers) with the ffmpeg that the
        ``imageio-ffmpeg`` package ships.

    Returns
    -------
    dict
        ``frames`` (distinct frames), ``hold_s`` (the last frame's pause, s), ``fps``,
        ``frame_dt_s``, ``slow_motion`` (real time per animation time), ``t_start_s``,
        ``t_stop_s``, ``modes_shown`` (labels in order), ``size_px`` (width, height).
    """
    from matplotlib.animation import PillowWriter
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Polygon

    from pitchbot.hybrid import Mode
    from pitchbot.plots import MODE_COLORS, _link_outline
    from pitchbot.report.frames import throw_frames

    fr = throw_frames(result, frame_dt=frame_dt, flight_time=flight_time)
    p = result.params
    tips_x = p.L * np.cos(fr.theta)
    tips_y = p.L * np.sin(fr.theta)
    xs = np.concatenate([fr.ball_x, tips_x, [0.0]])
    ys = np.concatenate([fr.ball_y, tips_y, [0.0]])
    pad = p.r + 0.02
    x0, x1, y0, y1 = xs.min() - pad, xs.max() + pad, ys.min() - pad, ys.max() + pad
    # the frame follows the scene's shape (equal axes without empty bands); even pixel sizes for H.264
    width_in = 7.2
    left, right, bottom, top = 0.75, 0.15, 0.55, 0.45  # inches around the axes
    height_in = (width_in - left - right) * (y1 - y0) / (x1 - x0) + bottom + top
    height_in = min(max(height_in, 3.6), 7.2)
    w_px, h_px = 2 * round(width_in * dpi / 2), 2 * round(height_in * dpi / 2)
    fig = _figure(w_px / dpi, h_px / dpi, layout=None)
    fig.set_dpi(dpi)
    fig.subplots_adjust(
        left=left / fig.get_figwidth(),
        right=1 - right / fig.get_figwidth(),
        bottom=bottom / fig.get_figheight(),
        top=1 - top / fig.get_figheight(),
    )
    ax = fig.add_subplot(1, 1, 1)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.25)
    ax.plot([0], [0], "ko", ms=4, zorder=5)
    ax.add_patch(
        Polygon(
            _link_outline(fr.theta[0], p.L, p.d),
            closed=True,
            facecolor="none",
            edgecolor="0.7",
            ls=":",
            lw=0.8,
        )
    )
    link = Polygon(
        _link_outline(fr.theta[0], p.L, p.d), closed=True, facecolor=_LINK, edgecolor=_LINK, zorder=2
    )
    ax.add_patch(link)
    disk = Circle((fr.ball_x[0], fr.ball_y[0]), p.r, facecolor="#ffffff", edgecolor=_DISK, lw=2.0, zorder=3)
    ax.add_patch(disk)
    (marker,) = ax.plot([], [], color=_DISK, lw=2.0, zorder=4)
    (trail,) = ax.plot([], [], color=_DISK, lw=0.8, alpha=0.6, zorder=1)
    (star,) = ax.plot([], [], marker="*", color="k", ms=12, ls="", zorder=6)
    caption = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=9, family="monospace")
    handles = [
        Line2D([], [], color=MODE_COLORS[m.label], lw=3, label=m.label)
        for m in (Mode.STOPPER, Mode.FINGER_LINK, Mode.FINGERTIP, Mode.FLIGHT)
    ]
    ax.legend(
        handles=handles, loc="lower right", fontsize=8, title="contact mode (disk edge)", title_fontsize=8
    )
    rel = result.release
    ax.set_title(title or "throw", fontsize=10)
    n = len(fr)

    def draw(i: int):
        i = min(i, n - 1)
        link.set_xy(_link_outline(fr.theta[i], p.L, p.d))
        bx, by, a = fr.ball_x[i], fr.ball_y[i], fr.ball_angle[i]
        disk.center = (bx, by)
        mode = Mode(int(fr.mode[i]))
        disk.set_edgecolor(MODE_COLORS.get(mode.label, _DISK))
        marker.set_data([bx, bx + p.r * math.cos(a)], [by, by + p.r * math.sin(a)])
        trail.set_data(fr.ball_x[: i + 1], fr.ball_y[: i + 1])
        text = f"t = {fr.t[i]:.3f} s\nmode: {mode.label}"
        if rel is not None and fr.t[i] >= rel.t:
            star.set_data([rel.position[0]], [rel.position[1]])
            text += (
                f"\nreleased from the {rel.mode.label} at {rel.t:.3f} s\n"
                f"v = {rel.v:.3f} m/s, d_b = {rel.direction_deg:.1f} deg\n"
                f"omega = {rel.omega_deg_s:.1f} deg/s (clockwise)"
            )
        else:
            star.set_data([], [])
        caption.set_text(text)
        return link, disk, marker, trail, star, caption

    path = Path(path)
    writers: list[tuple[Any, Path]] = [(PillowWriter(fps=fps), path)]
    if mp4 is not None:
        import matplotlib
        from imageio_ffmpeg import get_ffmpeg_exe
        from matplotlib.animation import FFMpegWriter

        matplotlib.rcParams["animation.ffmpeg_path"] = get_ffmpeg_exe()
        h264 = ["-vcodec", "libx264", "-pix_fmt", "yuv420p", "-preset", "medium", "-crf", "23"]
        writers.append((FFMpegWriter(fps=fps, extra_args=h264), Path(mp4)))
    with contextlib.ExitStack() as stack:  # one draw per frame (no FuncAnimation redraws)
        for w, out in writers:
            stack.enter_context(w.saving(fig, str(out), dpi))
        for i in range(n + hold_frames):
            draw(i)
            _grab_once(fig, dpi, [w for w, _ in writers])
    modes = []
    for m in fr.mode:
        label = Mode(int(m)).label
        if not modes or modes[-1] != label:
            modes.append(label)
    return {
        "frames": n,
        "hold_s": hold_frames / fps,
        "size_px": [w_px, h_px],
        "fps": fps,
        "frame_dt_s": frame_dt,
        "slow_motion": 1.0 / (frame_dt * fps),
        "t_start_s": float(fr.t[0]),
        "t_stop_s": float(fr.t[-1]),
        "modes_shown": modes,
    }


def plot_variable_pairs(study: Any, paths: Sequence[str | Path], dpi: int = 120) -> list[Path]:
    """Figs. 17-19 (simulated): per variable, the base throw and its two changed throws.

    Top row: disk paths up to release (solid) and 0.15 s of flight (dashed) with a
    dot every 25 ms after release (their spacing shows the speed), the link at
    release, axes fitted to the paths at equal scale; the release values of each
    throw are in the legend below.  Bottom row: the torque commands, release times
    dotted.  Columns: velocity (throws 1, 2), direction (3, 4), angular velocity (5, 6).

    Parameters
    ----------
    study : pitchbot.studies.IndependentStudy
    paths : sequence of path
        Output files (format by extension).

    Returns
    -------
    list of Path
    """
    from pitchbot.simulate import simulate
    from pitchbot.torque import torque_profile

    by_name = {t.name: t for t in study.throws}
    groups = [
        ("Fig. 17: velocity", ("base", "1", "2")),
        ("Fig. 18: direction", ("base", "3", "4")),
        ("Fig. 19: angular velocity", ("base", "5", "6")),
    ]
    fig = _figure(15, 7.4)
    axs = fig.subplots(2, 3, height_ratios=[1.0, 1])
    colors = {"base": "k"}
    for col, (label, names) in enumerate(groups):
        ax, axt = axs[0, col], axs[1, col]
        xs: list[np.ndarray] = [np.zeros(1)]
        ys: list[np.ndarray] = [np.zeros(1)]
        for k, name in enumerate(names):
            if name not in by_name:
                continue
            res = by_name[name].result
            c = colors.get(name, f"C{k}")
            throw = simulate(res.weights, res.params, res.plane, trajectory=True)
            tr = throw.trajectory
            rel = throw.release
            t_stop = rel.t if rel is not None else throw.end_time
            m = tr.t <= t_stop
            ax.plot(tr.ball_x[m], tr.ball_y[m], color=c, lw=1.0)
            xs.append(tr.ball_x[m])
            ys.append(tr.ball_y[m])
            a = res.achieved
            legend = f"{name}: {a[0]:.4f} m/s, {a[1]:.2f} deg, {a[2]:.1f} deg/s ({res.status})"
            if rel is not None:
                s = np.linspace(0, 0.15, 31)
                g = res.params.gravity(res.plane)
                fx = rel.position[0] + rel.velocity[0] * s
                fy = rel.position[1] + rel.velocity[1] * s - 0.5 * g * s * s
                ax.plot(fx, fy, "--", color=c, lw=1.0, label=legend)
                ax.plot(fx[::5], fy[::5], "o", color=c, ms=3)
                xs.append(fx)
                ys.append(fy)
                th = rel.link_angle
                L = res.params.L
                ax.plot([0, L * math.cos(th)], [0, L * math.sin(th)], color=c, lw=3, alpha=0.45)
                xs.append(np.array([L * math.cos(th)]))
                ys.append(np.array([L * math.sin(th)]))
            t = np.linspace(0, res.params.t_end, 600)
            axt.plot(t, torque_profile(res.weights, res.params, t, res.plane), color=c, lw=1.0, label=name)
            if rel is not None:
                axt.axvline(rel.t, color=c, ls=":", lw=0.8)
        ax.plot([0], [0], "ko", ms=3)
        x_all, y_all = np.concatenate(xs), np.concatenate(ys)
        pad = 0.06 * max(np.ptp(x_all), np.ptp(y_all))
        ax.set_xlim(x_all.min() - pad, x_all.max() + pad)
        ax.set_ylim(y_all.min() - pad, y_all.max() + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{label} (throws {names[1]}, {names[2]} and the base)", fontsize=11)
        ax.legend(fontsize=8.5, loc="upper center", bbox_to_anchor=(0.5, -0.24), frameon=False)
        ax.grid(alpha=0.25)
        axt.set_xlabel("time [s]")
        axt.set_ylabel("joint torque [N m]")
        axt.legend(fontsize=9)
        axt.grid(alpha=0.25)
    fig.suptitle(
        "Figs. 17-19 (simulation): one variable changed at a time; dots every 25 ms of flight, "
        "dotted lines: release",
        fontsize=12,
    )
    out = []
    for p in paths:
        p = Path(p)
        fig.savefig(p, dpi=dpi)
        out.append(p)
    return out
