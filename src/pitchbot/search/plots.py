"""The atlas figure: the paper's Fig. 7 (horizontal plane) and Fig. 20 (vertical plane).

A 3-D scatter of (v, d_b, omega) over the released throws of an atlas and its
three 2-D projections: (b) velocity-direction, (c) angular velocity-direction,
(d) angular velocity-velocity, laid out as in the paper.  Points are coloured
by the contact the disk left from.  Drawn on a bare
:class:`matplotlib.figure.Figure` (no pyplot, no GUI backend).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pitchbot.outputs import save_figure
from pitchbot.plots import MODE_COLORS, PLOT_FORMATS

__all__ = ["ATLAS_DPI", "atlas_figure", "plot_atlas"]

_LABELS = {
    "v": "velocity v [m/s]",
    "d": "direction $d_b$ [deg]",
    "w": "angular velocity $\\omega$ [deg/s, clockwise]",
}


def plot_atlas(
    atlas,
    out: str | Path,
    max_points: int = 200_000,
    seed: int = 0,
    mark: tuple[float, float, float] | None = (1.23, 195.0, 868.4),
    title: str | None = None,
) -> Path:
    """Draw Fig. 7 (or Fig. 20 for a vertical-plane atlas) into a file.

    Parameters
    ----------
    atlas : pitchbot.search.atlas.Atlas
    out : str or Path
        Output file; the format comes from the extension (png, svg, pdf, ...).
    max_points : int
        At most this many released throws are drawn (a seeded random subset
        beyond that, so large atlases stay readable and quick to draw).
    seed : int
        Seed of that subset.
    mark : (v m/s, d_b deg, omega deg/s) or None
        A point to mark (default: the paper's base point, horizontal plane
        only; None for none).
    title : str, optional
        Figure title (default names the figure, plane and counts).

    Returns
    -------
    Path
    """
    out = Path(out)
    ext = out.suffix.lower().lstrip(".")
    if ext not in PLOT_FORMATS:
        raise ValueError(
            f"plot file {str(out)!r}: unknown format {ext!r}; allowed: {', '.join(PLOT_FORMATS)}"
        )
    fig = atlas_figure(atlas, max_points=max_points, seed=seed, mark=mark, title=title)
    save_figure(fig, out, dpi=ATLAS_DPI, bbox_inches="tight")
    return out


#: Resolution of :func:`plot_atlas`'s raster output, dots per inch.
ATLAS_DPI = 110


def atlas_figure(
    atlas,
    max_points: int = 200_000,
    seed: int = 0,
    mark: tuple[float, float, float] | None = (1.23, 195.0, 868.4),
    title: str | None = None,
):
    """Fig. 7 (or Fig. 20) on a bare :class:`matplotlib.figure.Figure`, to save in any number of
    formats (``save_figure(fig, path, dpi=ATLAS_DPI, bbox_inches="tight")``, as :func:`plot_atlas`).

    Parameters are those of :func:`plot_atlas` (v in m/s, d_b in deg, omega in deg/s).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    if atlas.meta.get("plane") == "vertical" and mark == (1.23, 195.0, 868.4):
        mark = None  # the base point is a horizontal-plane throw
    from pitchbot.search.atlas import V_MOVING

    released = atlas.released & np.isfinite(atlas.v)
    n_rest = int((released & (atlas.v < V_MOVING)).sum())
    rel = np.flatnonzero(released & (atlas.v >= V_MOVING))  # at rest: no direction to draw
    n_rel = rel.size
    if n_rel > max_points:
        rel = np.sort(np.random.default_rng(seed).choice(rel, size=max_points, replace=False))
    v = atlas.v[rel]
    d = atlas.direction_deg[rel]
    d_label = _LABELS["d"]
    w = atlas.omega_deg_s[rel]
    modes = atlas.final_mode[rel]
    from pitchbot.hybrid import Mode

    colors = np.empty(rel.size, dtype=object)
    for m in Mode:
        colors[modes == int(m)] = MODE_COLORS.get(m.label, "#444444")
    plane = atlas.meta.get("plane", "horizontal")
    # the vertical atlas spreads its throws thinly over the whole circle: bigger, darker dots
    size = (3.5 if plane == "vertical" else 2.0) if rel.size > 20_000 else 6.0
    alpha = (0.6 if plane == "vertical" else 0.35) if rel.size > 20_000 else 0.7

    fig = Figure(figsize=(12, 10), constrained_layout=True)
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    ax3.scatter(d, v, w, c=list(colors), s=size, alpha=alpha, depthshade=False, rasterized=True, linewidths=0)
    ax3.set_xlabel(d_label, labelpad=8)
    ax3.set_ylabel(_LABELS["v"], labelpad=8)
    ax3.set_zlabel("$\\omega$ [deg/s]", labelpad=10)
    ax3.view_init(elev=22, azim=-58)
    if d.size and np.ptp(d) > 180:
        ax3.set_xticks(np.arange(0, 361, 90))
    ax3.set_title("(a) search result")
    panels = [
        (fig.add_subplot(2, 2, 2), d, v, "d", "v", "(b) velocity-direction"),
        (fig.add_subplot(2, 2, 3), d, w, "d", "w", "(c) angular velocity-direction"),
        (fig.add_subplot(2, 2, 4), v, w, "v", "w", "(d) angular velocity-velocity"),
    ]
    for ax, x, y, xl, yl, name in panels:
        ax.scatter(x, y, c=list(colors), s=size, alpha=alpha, rasterized=True, linewidths=0)
        ax.set_xlabel(d_label if xl == "d" else _LABELS[xl])
        ax.set_ylabel(_LABELS[yl])
        if xl == "d" and d.size and np.ptp(d) > 180:
            ax.set_xticks(np.arange(0, 361, 45))
        ax.set_title(name)
        ax.grid(True, alpha=0.3)
        if mark is not None:
            order = {"v": 0, "d": 1, "w": 2}
            ax.plot(mark[order[xl]], mark[order[yl]], marker="x", color="k", ms=9, mew=2, zorder=5)
    if mark is not None:
        ax3.scatter([mark[1]], [mark[0]], [mark[2]], marker="x", color="k", s=60)
    handles = [
        Line2D([], [], ls="", marker="o", color=MODE_COLORS[m.label], label=f"released from {m.label}")
        for m in (Mode.STOPPER, Mode.FINGER_LINK, Mode.FINGERTIP)
        if np.any(modes == int(m))
    ]
    if mark is not None:
        handles.append(Line2D([], [], ls="", marker="x", color="k", mew=2, label="paper's base point"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), bbox_to_anchor=(0.5, -0.035))
    figname = "Fig. 20" if plane == "vertical" else "Fig. 7"
    if title is None:
        shown = f", {rel.size:,} drawn" if rel.size < n_rel else ""
        rest = f" ({n_rest:,} released at rest not drawn)" if n_rest else ""
        title = (
            f"Global search ({figname} of the paper), {plane} plane: {n_rel:,} released of "
            f"{len(atlas):,} throws{shown}{rest}"
        )
    fig.suptitle(title)
    return fig
