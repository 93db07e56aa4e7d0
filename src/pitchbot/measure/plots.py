"""Figures of the measurement (the only module of :mod:`pitchbot.measure` that imports matplotlib)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.outputs import save_figure

__all__ = ["PLOT_FORMATS", "measurement_figure", "plot_measurement"]

PLOT_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg")


def measurement_figure(m: Any) -> Any:
    """The track and the fit over a frame of the flight (px), and the fit residuals (mm, deg)
    against time (s), on a bare :class:`matplotlib.figure.Figure` (no pyplot).

    Parameters
    ----------
    m : Measurement
        From :func:`pitchbot.measure.measure_video`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    tr = m.track
    f = m.fit
    cal = m.options.calibration
    idx = np.arange(m.first, m.last + 1)
    fig = Figure(figsize=(10, 8.5))
    gs = fig.add_gridspec(3, 1, height_ratios=[3.2, 1, 1], hspace=0.35)
    ax = fig.add_subplot(gs[0])
    if m.frame is not None:
        ax.imshow(m.frame, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
    other = tr.found.copy()
    other[idx] = False
    ax.plot(tr.u[other], tr.v[other], ".", ms=3, color="tab:orange", label="disk centre (contact / excluded)")
    ax.plot(tr.u[idx], tr.v[idx], ".", ms=3, color="tab:cyan", label="disk centre (free flight)")
    tt = np.array([tr.t[m.first], tr.t[m.last]])
    xl = f.x0 + f.vx * (tt - f.t_ref)
    yl = f.y0 + f.vy * (tt - f.t_ref)
    ul, vl = cal.to_pixel(xl, yl)
    ax.plot(ul, vl, "-", lw=1, color="tab:red", label="fitted line")
    # marker direction every few frames (world angle -> pixel direction)
    r = float(np.nanmedian(tr.radius[idx]))
    for k in idx[:: max(1, len(idx) // 12)]:
        a = tr.angle[k]
        if not math.isfinite(a):
            continue
        x, y = cal.to_world(tr.u[k], tr.v[k])
        du, dv = cal.to_pixel(x + math.cos(a) * r / cal.scale, y + math.sin(a) * r / cal.scale)
        ax.plot([tr.u[k], du], [tr.v[k], dv], "-", lw=1, color="yellow")
    ax.set_xlim(0, m.frame.shape[1] if m.frame is not None else np.nanmax(tr.u) + 2 * r)
    ax.set_ylim(m.frame.shape[0] if m.frame is not None else np.nanmax(tr.v) + 2 * r, 0)
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(
        f"v = {f.v:.4f} ± {f.v_se:.1g} m/s,  d_b = {f.direction_deg:.2f} ± {f.direction_se_deg:.1g} deg,  "
        f"ω = {f.omega_deg_s:.1f} ± {f.omega_se_deg_s:.1g} deg/s (cw)\n"
        f"free flight: frames {m.first}-{m.last} ({'detected' if m.release_detected else 'given window'}), "
        f"{m.options.fps:g} fps, {cal.scale:g} px/m",
        fontsize=9,
    )
    ax.legend(loc="best", fontsize=8)
    # residuals
    t = tr.t[idx]
    x, y = cal.to_world(tr.u[idx], tr.v[idx])
    ax2 = fig.add_subplot(gs[1])
    ax2.plot(t, (x - f.x0 - f.vx * (t - f.t_ref)) * 1e3, ".-", ms=3, label="x")
    ax2.plot(t, (y - f.y0 - f.vy * (t - f.t_ref)) * 1e3, ".-", ms=3, label="y")
    ax2.set_ylabel("position residual [mm]")
    ax2.legend(fontsize=8)
    ax3 = fig.add_subplot(gs[2], sharex=ax2)
    a = tr.angle[idx]
    w = -math.radians(f.omega_deg_s)
    ax3.plot(t, np.degrees(a - f.angle0 - w * (t - f.t_ref)), ".-", ms=3, color="tab:green")
    ax3.set_ylabel("angle residual [deg]")
    ax3.set_xlabel("t [s] from frame 0")
    return fig


def plot_measurement(m: Any, path: str | Path) -> None:
    """Draw :func:`measurement_figure` into ``path`` (format from the extension: png, pdf, svg, jpg).

    Parameters
    ----------
    m : Measurement
        From :func:`pitchbot.measure.measure_video`.
    path : str or Path
        Output file.
    """
    save_figure(measurement_figure(m), path, dpi=110, bbox_inches="tight")
