"""Find the disk in one grayscale frame: its centre (sub-pixel) and marker angle.

The disk is a uniform disk of known radius with one contrasting marker (a
radial stripe or an off-centre dot) on a plain background.  Per frame:

1. *Levels.*  The background level is the median of the frame (the
   background covers most of it), the sensor noise the scaled median absolute
   difference of neighbouring pixels.
2. *Coarse centre.*  On a frame shrunk to about 12 px per disk radius, pixels
   that differ from the background in the disk's polarity by more than a
   threshold form a mask; the mask is correlated with a disk of the expected
   radius and the best overlap is the coarse centre.  The correlation ignores
   a notch cut by a marker and is not pulled by the link, which touches the
   disk only along a tangent; an overlap below 60 % means "no disk here".
3. *Edge and circle.*  Rays from the coarse centre are sampled (bilinear) and
   the disk edge located on each at the mid level between background and disk,
   to sub-pixel precision; a circle is fitted by least squares with outlying
   rays (the link, a marker reaching the rim) rejected; this is repeated once
   from the refined centre.  A blurred disk (motion blur is symmetric about the
   mid-exposure position) keeps its centre.
4. *Marker.*  Rings inside the disk (0.25 to 0.8 radii) are sampled at 256
   angles; the angular profile of the contrast against the disk level peaks at
   the marker, and its weighted circular mean is the marker angle.

All angles are measured counter-clockwise in image axes "x right, y up"
(``u = cu + rho cos(a)``, ``v = cv - rho sin(a)``), which is the world's CCW
sense for a camera looking down (see :mod:`pitchbot.measure.calibration`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Detection", "FrameLevels", "frame_levels", "detect_disk"]

N_RAYS = 120
N_MARKER_ANGLES = 256
MIN_OVERLAP = 0.6
COARSE_RADIUS_PX = 12.0


@dataclass(frozen=True)
class FrameLevels:
    """Background level and sensor noise of a frame, grey levels."""

    background: float
    noise: float


@dataclass(frozen=True)
class Detection:
    """The disk in one frame (pixel coordinates of the full frame).

    Attributes
    ----------
    found : bool
        A disk was found entirely inside the search region.
    reason : str
        Why not (empty when found): "none", "partial", "edge".
    u, v : float, px
        Centre.
    radius : float, px
        Fitted radius (at the mid level between background and disk).
    angle : float, rad
        Marker angle, CCW in "x right, y up" image axes (NaN if no marker was seen).
    edge_rms : float, px
        RMS distance of the kept edge points from the circle.
    n_edge : int
        Edge points kept.
    """

    found: bool
    reason: str = ""
    u: float = math.nan
    v: float = math.nan
    radius: float = math.nan
    angle: float = math.nan
    edge_rms: float = math.nan
    n_edge: int = 0


def _cv2():
    import cv2

    return cv2


def frame_levels(gray: np.ndarray) -> FrameLevels:
    """Background level (median) and noise (1.4826 MAD of pixel differences / sqrt 2) of a frame."""
    sub = gray[::3, ::3].astype(np.float32)
    bg = float(np.median(sub))
    diff = np.diff(gray[::2, :].astype(np.float32), axis=1)
    mad = float(np.median(np.abs(diff - np.median(diff))))
    return FrameLevels(bg, max(1.4826 * mad / math.sqrt(2.0), 0.5))


def _disk_kernel(radius: float) -> np.ndarray:
    n = int(math.ceil(radius))
    y, x = np.mgrid[-n : n + 1, -n : n + 1]
    k = np.clip(radius + 0.5 - np.hypot(x, y), 0.0, 1.0).astype(np.float32)
    return k / k.sum()


def _coarse(gray: np.ndarray, levels: FrameLevels, radius: float, sign: float):
    """Coarse centre (u, v) px and overlap fraction, on a shrunk frame."""
    cv2 = _cv2()
    f = max(1, int(radius // COARSE_RADIUS_PX))
    h, w = gray.shape
    small = cv2.resize(gray, (max(1, w // f), max(1, h // f)), interpolation=cv2.INTER_AREA).astype(
        np.float32
    )
    dev = (small - levels.background) * sign
    r_s = radius / f
    k = int(max(1, min(dev.size - 1, 0.5 * math.pi * r_s * r_s)))
    hi = float(np.partition(dev.ravel(), dev.size - k)[dev.size - k])
    thr = max(6.0 * levels.noise, 0.4 * hi)
    if hi <= 6.0 * levels.noise:
        return None
    mask = (dev > thr).astype(np.float32)
    score = cv2.filter2D(mask, -1, _disk_kernel(r_s), borderType=cv2.BORDER_CONSTANT)
    j = int(np.argmax(score))
    iy, ix = divmod(j, score.shape[1])
    best = float(score[iy, ix])
    # sub-cell peak by a parabola through the neighbours
    du = dv = 0.0
    if 0 < ix < score.shape[1] - 1:
        a, b, c = score[iy, ix - 1], score[iy, ix], score[iy, ix + 1]
        den = a - 2 * b + c
        du = 0.5 * (a - c) / den if den < 0 else 0.0
    if 0 < iy < score.shape[0] - 1:
        a, b, c = score[iy - 1, ix], score[iy, ix], score[iy + 1, ix]
        den = a - 2 * b + c
        dv = 0.5 * (a - c) / den if den < 0 else 0.0
    u = (ix + du + 0.5) * f - 0.5
    v = (iy + dv + 0.5) * f - 0.5
    return u, v, best


def _sample(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    from scipy.ndimage import map_coordinates

    return map_coordinates(img, [v.ravel(), u.ravel()], order=1, mode="nearest").reshape(u.shape)


def _fit_circle(x: np.ndarray, y: np.ndarray, cx: float, cy: float, r: float):
    """Geometric least-squares circle with outlier rejection -> (cx, cy, r, keep mask, rms)."""
    keep = np.isfinite(x) & np.isfinite(y)
    for _ in range(4):
        for _ in range(6):  # Gauss-Newton on (cx, cy, r)
            dx, dy = x[keep] - cx, y[keep] - cy
            d = np.hypot(dx, dy)
            d[d == 0] = 1e-9
            res = d - r
            jac = np.column_stack([-dx / d, -dy / d, -np.ones_like(d)])
            step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
            cx, cy, r = cx + step[0], cy + step[1], r + step[2]
            if np.max(np.abs(step)) < 1e-6:
                break
        res_all = np.hypot(x - cx, y - cy) - r
        ok = np.isfinite(res_all)
        med = np.median(res_all[keep])
        mad = 1.4826 * np.median(np.abs(res_all[keep] - med))
        new_keep = ok & (np.abs(res_all - med) < max(3.0 * mad, 0.3))
        if new_keep.sum() < 8 or np.array_equal(new_keep, keep):
            break
        keep = new_keep
    res = np.hypot(x[keep] - cx, y[keep] - cy) - r
    return cx, cy, r, keep, float(np.sqrt(np.mean(res**2))) if res.size else math.inf


def detect_disk(
    gray: np.ndarray,
    radius: float,
    sign: float = 1.0,
    levels: FrameLevels | None = None,
    roi: tuple[int, int, int, int] | None = None,
) -> Detection:
    """Find the disk in one frame.

    Parameters
    ----------
    gray : (H, W) uint8 array
    radius : float, px
        Expected disk radius.
    sign : {+1, -1}
        +1 for a disk brighter than the background, -1 for a darker one.
    levels : FrameLevels, optional
        Background and noise (computed from the frame when not given).
    roi : (u0, v0, width, height), px, optional
        Search only this rectangle.

    Returns
    -------
    Detection
    """
    ou = ov = 0
    if roi is not None:
        ou, ov, rw, rh = roi
        gray = gray[ov : ov + rh, ou : ou + rw]
    levels = levels or frame_levels(gray)
    coarse = _coarse(gray, levels, radius, sign)
    if coarse is None or coarse[2] < MIN_OVERLAP:
        return Detection(False, "none")
    cu, cv, _ = coarse
    h, w = gray.shape
    # patch around the coarse centre
    half = int(math.ceil(1.6 * radius)) + 3
    u_lo, v_lo = int(cu) - half, int(cv) - half
    u_hi, v_hi = int(cu) + half + 1, int(cv) + half + 1
    if u_lo < 0 or v_lo < 0 or u_hi > w or v_hi > h:
        return Detection(False, "partial")
    patch = gray[v_lo:v_hi, u_lo:u_hi].astype(np.float32)
    pu, pv = cu - u_lo, cv - v_lo
    bg = levels.background
    alpha = np.linspace(0.0, 2 * math.pi, N_RAYS, endpoint=False)
    ca, sa = np.cos(alpha), np.sin(alpha)
    r_fit = radius
    keep = np.zeros(N_RAYS, bool)
    rms = math.inf
    level_disk = None
    for _ in range(3):
        # disk level from the inside (median is robust to the marker)
        rr = np.linspace(0.2, 0.9, 12) * r_fit
        au = pu + rr[:, None] * ca[None, :]
        av = pv - rr[:, None] * sa[None, :]
        level_disk = float(np.median(_sample(patch, au, av)))
        contrast = (level_disk - bg) * sign
        if contrast <= 4.0 * levels.noise:
            return Detection(False, "edge")
        thr = 0.5 * (level_disk + bg)
        step = 0.25
        rho = np.arange(0.6 * r_fit, 1.45 * r_fit, step)
        su = pu + rho[None, :] * ca[:, None]
        sv = pv - rho[None, :] * sa[:, None]
        s = (_sample(patch, su, sv) - thr) * sign
        cross = (s[:, :-1] > 0) & (s[:, 1:] <= 0)
        j_r = (r_fit - rho[0]) / step
        idx = np.arange(s.shape[1] - 1)[None, :]
        dist = np.where(cross, np.abs(idx - j_r), np.inf)
        j = np.argmin(dist, axis=1)
        has = np.isfinite(dist[np.arange(N_RAYS), j])
        s0 = s[np.arange(N_RAYS), j]
        s1 = s[np.arange(N_RAYS), j + 1]
        frac = np.where(has, s0 / np.where(s0 - s1 == 0, 1.0, s0 - s1), np.nan)
        rho_e = np.where(has, rho[0] + (j + frac) * step, np.nan)
        ex = pu + rho_e * ca
        ey = pv - rho_e * sa
        if has.sum() < N_RAYS // 2:
            return Detection(False, "edge")
        pu_new, pv_new, r_new, keep, rms = _fit_circle(ex, ey, pu, pv, float(np.nanmedian(rho_e)))
        if (
            not (np.isfinite(pu_new) and np.isfinite(pv_new))
            or abs(pu_new - pu) > radius
            or abs(pv_new - pv) > radius
        ):
            return Detection(False, "edge")
        moved = math.hypot(pu_new - pu, pv_new - pv)
        pu, pv, r_fit = pu_new, pv_new, r_new
        if moved < 0.01:
            break
    if keep.sum() < N_RAYS // 2 or rms > max(1.0, 0.03 * radius) or not 0.75 * radius < r_fit < 1.25 * radius:
        return Detection(False, "edge", u=pu + u_lo + ou, v=pv + v_lo + ov, radius=r_fit)
    full_u, full_v = pu + u_lo, pv + v_lo
    if (
        full_u - 1.15 * r_fit < 0
        or full_v - 1.15 * r_fit < 0
        or full_u + 1.15 * r_fit > w - 1
        or full_v + 1.15 * r_fit > h - 1
    ):
        return Detection(False, "partial", u=full_u + ou, v=full_v + ov, radius=r_fit)
    angle = _marker_angle(patch, pu, pv, r_fit, float(level_disk), levels.noise)
    return Detection(True, "", full_u + ou, full_v + ov, r_fit, angle, rms, int(keep.sum()))


def _marker_angle(
    patch: np.ndarray, pu: float, pv: float, r: float, level_disk: float, noise: float
) -> float:
    """Marker angle, rad CCW (image x right, y up), or NaN when no marker stands out."""
    alpha = np.linspace(0.0, 2 * math.pi, N_MARKER_ANGLES, endpoint=False)
    rr = np.arange(0.25 * r, 0.8 * r, 1.0)
    au = pu + rr[:, None] * np.cos(alpha)[None, :]
    av = pv - rr[:, None] * np.sin(alpha)[None, :]
    ring = _sample(patch, au, av)
    ring = ring - np.median(ring, axis=1, keepdims=True)
    prof = ring.mean(axis=0)
    sigma = noise / math.sqrt(len(rr))
    k = int(np.argmax(np.abs(prof)))
    sgn = 1.0 if prof[k] > 0 else -1.0
    if sgn * prof[k] < 6.0 * sigma:
        return math.nan
    wgt = np.clip(sgn * prof - 0.25 * sgn * prof[k], 0.0, None)
    # keep only the connected bump around the peak (a second feature must not pull the mean)
    n = len(prof)
    sel = np.zeros(n, bool)
    sel[k] = True
    for direction in (1, -1):
        i = k + direction
        while wgt[i % n] > 0 and not sel[i % n]:
            sel[i % n] = True
            i += direction
    wgt = np.where(sel, wgt, 0.0)
    return float(math.atan2(np.sum(wgt * np.sin(alpha)), np.sum(wgt * np.cos(alpha))))
