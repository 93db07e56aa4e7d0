"""Evenly timed frames of one throw, for the report's animation.

:func:`throw_frames` samples a simulated throw (``simulate(..., trajectory=True)``)
at fixed time steps: the link angle, the disk centre and its marker angle, and the
contact mode.  While the disk is in contact the values are interpolated linearly
between the engine's recorded steps; after release the disk follows its free
flight in closed form (straight line, or parabola under gravity; constant spin),
and the link, once the recorded trajectory ends, is integrated on alone under
the torque command (:func:`pitchbot.models.free_link.acceleration`, RK4 with
0.5 ms steps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pitchbot.hybrid import Mode

__all__ = ["ThrowFrames", "throw_frames"]


@dataclass
class ThrowFrames:
    """A throw sampled at fixed times.

    Attributes
    ----------
    t : (k,) s
    theta : (k,) rad, link angle
    ball_x, ball_y : (k,) m, disk centre
    ball_angle : (k,) rad, counter-clockwise orientation of the disk's spin marker
    mode : (k,) int, :class:`~pitchbot.hybrid.Mode` id (FLIGHT after release)
    t_release : float or None, s
    release_xy : (x, y) m or None
    """

    t: np.ndarray
    theta: np.ndarray
    ball_x: np.ndarray
    ball_y: np.ndarray
    ball_angle: np.ndarray
    mode: np.ndarray
    t_release: float | None
    release_xy: tuple[float, float] | None

    def __len__(self) -> int:
        return int(self.t.size)


def _link_after(result, t0: float, th0: float, dth0: float, times: np.ndarray) -> np.ndarray:
    """Link angle (rad) at ``times`` > t0 with the disk gone: RK4 on the free link."""
    from pitchbot.models.common import pack_params
    from pitchbot.models.free_link import acceleration
    from pitchbot.torque import torque_profile

    P = pack_params(result.params, result.plane)
    w = result.weights

    def tau(t: float) -> float:
        return float(torque_profile(w, result.params, np.array([t]), result.plane)[0])

    out = np.empty(times.size)
    t, th, dth = t0, th0, dth0
    h = 5e-4
    for i, target in enumerate(times):
        while t < target - 1e-12:
            s = min(h, target - t)
            k1 = (dth, acceleration(th, dth, tau(t), P))
            k2 = (
                dth + 0.5 * s * k1[1],
                acceleration(th + 0.5 * s * k1[0], dth + 0.5 * s * k1[1], tau(t + s / 2), P),
            )
            k3 = (
                dth + 0.5 * s * k2[1],
                acceleration(th + 0.5 * s * k2[0], dth + 0.5 * s * k2[1], tau(t + s / 2), P),
            )
            k4 = (dth + s * k3[1], acceleration(th + s * k3[0], dth + s * k3[1], tau(t + s), P))
            th += s / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            dth += s / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            t += s
        out[i] = th
    return out


def throw_frames(
    result, frame_dt: float = 0.005, flight_time: float = 0.15, lead: float = 0.03
) -> ThrowFrames:
    """Sample a throw every ``frame_dt`` from just before the link moves to ``flight_time`` after release.

    Parameters
    ----------
    result : ThrowResult
        Simulated with ``trajectory=True``.
    frame_dt : float, s
        Simulated time between frames.
    flight_time : float, s
        How long the free flight is followed after release.
    lead : float, s
        Frames start this long before the link has turned by 0.5 deg.

    Returns
    -------
    ThrowFrames
    """
    tr = result.trajectory
    if tr is None:
        raise ValueError("throw_frames needs a throw simulated with trajectory=True")
    if not (frame_dt > 0 and flight_time >= 0):
        raise ValueError("frame_dt must be > 0 and flight_time >= 0")
    rel = result.release
    moving = np.flatnonzero(np.abs(tr.theta - tr.theta[0]) > math.radians(0.5))
    t_start = max(0.0, (tr.t[moving[0]] if moving.size else 0.0) - lead)
    t_stop = (rel.t + flight_time) if rel is not None else float(tr.t[-1])
    t = np.arange(t_start, t_stop + 0.5 * frame_dt, frame_dt)
    rec_end = float(tr.t[-1])
    inside = t <= rec_end
    theta = np.empty(t.size)
    theta[inside] = np.interp(t[inside], tr.t, tr.theta)
    if (~inside).any():
        theta[~inside] = _link_after(result, rec_end, float(tr.theta[-1]), float(tr.dtheta[-1]), t[~inside])
    bx = np.interp(t, tr.t, tr.ball_x)
    by = np.interp(t, tr.t, tr.ball_y)
    ang = np.interp(t, tr.t, tr.ball_angle)
    idx = np.clip(np.searchsorted(tr.t, t, side="right") - 1, 0, tr.t.size - 1)
    mode = tr.mode[idx].astype(int)
    release_xy = None
    if rel is not None:
        after = t >= rel.t
        s = t[after] - rel.t
        g = result.params.gravity(result.plane)
        bx[after] = rel.position[0] + rel.velocity[0] * s
        by[after] = rel.position[1] + rel.velocity[1] * s - 0.5 * g * s * s
        contact = np.flatnonzero(tr.t <= rel.t)
        ang_rel = float(np.interp(rel.t, tr.t[contact], tr.ball_angle[contact])) if contact.size else 0.0
        ang[after] = ang_rel - math.radians(rel.omega_deg_s) * s  # omega is clockwise-positive
        mode[after] = int(Mode.FLIGHT)
        mode[~after & (mode == int(Mode.FLIGHT))] = int(rel.mode)
        release_xy = (float(rel.position[0]), float(rel.position[1]))
    return ThrowFrames(t, theta, bx, by, ang, mode, None if rel is None else float(rel.t), release_xy)
