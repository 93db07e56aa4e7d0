"""Free flight: find where the disk leaves the link, and fit v, d_b and omega.

In free flight on the air table the disk's centre moves on a straight line at
constant speed and its marker turns at a constant rate:

    x(t) = x0 + vx t,   y(t) = y0 + vy t,   a(t) = a0 + w t   (a CCW, unwrapped)

Each is fitted by ordinary least squares over the free-flight frames; the
standard errors come from the residual variance, ``s^2 (X^T X)^-1`` (they
assume independent frame errors).  Then

    v = hypot(vx, vy),  d_b = atan2(vy, vx) in [0, 360) deg,  omega = -w (deg/s, clockwise positive)

with first-order error propagation (x and y errors independent).

Release detection (:func:`find_free_flight`): the free flight is the run of
frames that ends with the last frame in which the disk was found.  Starting
from its last ``min_frames`` frames, the fitted line is extended backwards for
as long as earlier frames agree with it; a frame disagrees when its position
is more than ``k_sigma`` noise levels off the line (or its marker angle off
the spin line), and the run stops at the first two disagreeing frames in a
row (one noisy frame does not end it).  The line is refitted after each
extension until nothing changes.  The noise levels are estimated from the
residuals of the last ``min_frames`` frames, floored at 0.05 px and 0.2 deg.
Before release the disk is carried round by the link and accelerates
(centripetal ~10 m/s^2), so its track bends away from the flight line
quadratically in time and the run stops within a frame or two of release.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["LineFit", "FlightFit", "fit_line", "find_free_flight", "fit_flight"]

POS_FLOOR_PX = 0.05
ANGLE_FLOOR_RAD = math.radians(0.2)


@dataclass(frozen=True)
class LineFit:
    """y = intercept + slope * t by least squares.

    Attributes
    ----------
    intercept, slope : float
    se_intercept, se_slope : float
        Standard errors from the residual variance.
    rms : float
        RMS residual.
    residuals : ndarray
    """

    intercept: float
    slope: float
    se_intercept: float
    se_slope: float
    rms: float
    residuals: np.ndarray


def fit_line(t: np.ndarray, y: np.ndarray, t_ref: float = 0.0) -> LineFit:
    """Least-squares straight line through ``(t, y)``, intercept at ``t_ref``.

    Parameters
    ----------
    t, y : (n,) arrays, n >= 2
    t_ref : float
        Time at which the intercept is given.
    """
    t = np.asarray(t, dtype=float) - t_ref
    y = np.asarray(y, dtype=float)
    n = len(t)
    X = np.column_stack([np.ones(n), t])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    res = y - X @ coef
    dof = max(n - 2, 1)
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(X.T @ X)
    return LineFit(
        float(coef[0]),
        float(coef[1]),
        float(math.sqrt(cov[0, 0])),
        float(math.sqrt(cov[1, 1])),
        float(math.sqrt(np.mean(res**2))),
        res,
    )


@dataclass(frozen=True)
class FlightFit:
    """Release values fitted over the free flight.

    Attributes
    ----------
    v, v_se : float, m/s
    direction_deg, direction_se_deg : float, deg (d_b in [0, 360))
    omega_deg_s, omega_se_deg_s : float, deg/s, positive clockwise
    vx, vy, vx_se, vy_se : float, m/s
    x0, y0 : float, m
        Position at ``t_ref``.
    angle0 : float, rad
        Marker angle (CCW) at ``t_ref``.
    t_ref : float, s
    rms_pos : float, m
        RMS distance of the centres from the fitted line (both coordinates).
    rms_angle_deg : float, deg
    n_pos, n_angle : int
        Frames in the position and angle fits.
    """

    v: float
    v_se: float
    direction_deg: float
    direction_se_deg: float
    omega_deg_s: float
    omega_se_deg_s: float
    vx: float
    vy: float
    vx_se: float
    vy_se: float
    x0: float
    y0: float
    angle0: float
    t_ref: float
    rms_pos: float
    rms_angle_deg: float
    n_pos: int
    n_angle: int


def unwrap_angles(a: np.ndarray) -> np.ndarray:
    """Unwrap marker angles (rad) over the finite entries; NaN stays NaN."""
    a = np.asarray(a, dtype=float).copy()
    ok = np.isfinite(a)
    if ok.sum() > 1:
        a[ok] = np.unwrap(a[ok])
    return a


def fit_flight(
    t: np.ndarray, x: np.ndarray, y: np.ndarray, angle: np.ndarray, t_ref: float | None = None
) -> FlightFit:
    """Fit constant velocity and spin to free-flight samples.

    Parameters
    ----------
    t : (n,) s
    x, y : (n,) m, world positions
    angle : (n,) rad, marker angle CCW (NaN where not seen; unwrapped here)
    t_ref : float, s, optional
        Time of the reported position (default: the first sample).
    """
    t = np.asarray(t, dtype=float)
    t_ref = float(t[0]) if t_ref is None else t_ref
    fx = fit_line(t, x, t_ref)
    fy = fit_line(t, y, t_ref)
    a = unwrap_angles(angle)
    ok = np.isfinite(a)
    if ok.sum() >= 3:
        fa = fit_line(t[ok], a[ok], t_ref)
        w, w_se, a0, rms_a = fa.slope, fa.se_slope, fa.intercept, fa.rms
    else:
        w = w_se = a0 = rms_a = math.nan
    vx, vy = fx.slope, fy.slope
    v = math.hypot(vx, vy)
    v_se = math.sqrt((vx * fx.se_slope) ** 2 + (vy * fy.se_slope) ** 2) / v if v > 0 else math.nan
    d_se = math.sqrt((vy * fx.se_slope) ** 2 + (vx * fy.se_slope) ** 2) / (v * v) if v > 0 else math.nan
    return FlightFit(
        v=v,
        v_se=v_se,
        direction_deg=math.degrees(math.atan2(vy, vx)) % 360.0,
        direction_se_deg=math.degrees(d_se),
        omega_deg_s=-math.degrees(w),
        omega_se_deg_s=math.degrees(w_se),
        vx=vx,
        vy=vy,
        vx_se=fx.se_slope,
        vy_se=fy.se_slope,
        x0=fx.intercept,
        y0=fy.intercept,
        angle0=a0,
        t_ref=t_ref,
        rms_pos=float(math.sqrt(np.mean(fx.residuals**2 + fy.residuals**2))),
        rms_angle_deg=math.degrees(rms_a),
        n_pos=len(t),
        n_angle=int(ok.sum()),
    )


def _deviation(t, u, v, a, idx, sig_p, sig_a):
    """Standardized deviation of every sample from the lines fitted on ``idx``."""
    fu = fit_line(t[idx], u[idx])
    fv = fit_line(t[idx], v[idx])
    dp = np.hypot(u - (fu.intercept + fu.slope * t), v - (fv.intercept + fv.slope * t)) / sig_p
    ok = idx[np.isfinite(a[idx])]
    if len(ok) >= 3:
        fa = fit_line(t[ok], a[ok])
        da = np.abs(a - (fa.intercept + fa.slope * t)) / sig_a
        da = np.where(np.isfinite(da), da, 0.0)
    else:
        da = np.zeros_like(dp)
    return np.maximum(dp, da)


def find_free_flight(
    t: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    angle: np.ndarray,
    found: np.ndarray,
    min_frames: int = 10,
    k_sigma: float = 4.0,
) -> tuple[int, int, str]:
    """First and last frame index of the free flight (see the module docs).

    Parameters
    ----------
    t : (n,) s, frame times
    u, v : (n,) px, disk centre (NaN where not found)
    angle : (n,) rad, marker angle CCW (NaN where not seen)
    found : (n,) bool
    min_frames : int
        Frames the flight must have at least.
    k_sigma : float
        Deviation, in noise levels, that ends the flight going backwards.

    Returns
    -------
    (first, last, why) : int, int, str
        ``why`` is "" when enough frames were found; otherwise the first/last of
        the longest trailing run and why it is short ("few").
    """
    idx_found = np.flatnonzero(found)
    last = int(idx_found[-1])
    # trailing run of consecutive detections
    first = last
    while first - 1 >= 0 and found[first - 1]:
        first -= 1
    if last - first + 1 < min_frames:
        return first, last, "few"
    a = unwrap_angles(np.where(found, angle, np.nan))
    a_run = a.copy()
    a_run[:first] = np.nan
    # unwrap again within the run only (a gap before the run must not shift it)
    a_run[first:] = unwrap_angles(a[first:])
    tail = np.arange(last - min_frames + 1, last + 1)
    fu = fit_line(t[tail], u[tail])
    fv = fit_line(t[tail], v[tail])
    dof = max(len(tail) - 2, 1)
    sig_p = max(math.sqrt((np.sum(fu.residuals**2) + np.sum(fv.residuals**2)) / (2 * dof)), POS_FLOOR_PX)
    okt = tail[np.isfinite(a_run[tail])]
    sig_a = ANGLE_FLOOR_RAD
    if len(okt) >= 3:
        fa = fit_line(t[okt], a_run[okt])
        sig_a = max(math.sqrt(np.sum(fa.residuals**2) / max(len(okt) - 2, 1)), ANGLE_FLOOR_RAD)
    start = int(tail[0])
    for _ in range(100):
        idx = np.arange(start, last + 1)
        z = _deviation(t, u, v, a_run, idx, sig_p, sig_a)
        new = start
        j = start - 1
        while j >= first:
            bad_j = z[j] > k_sigma
            bad_prev = j - 1 < first or z[j - 1] > k_sigma
            if bad_j and bad_prev:
                break
            j -= 1
        new = j + 1
        # the run may also shrink if refitting shows its first frames off the line
        while new < last - min_frames + 1 and z[new] > k_sigma and z[new + 1] > k_sigma:
            new += 1
        if new == start:
            break
        start = new
    return start, last, ""
