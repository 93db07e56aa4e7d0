"""An independent penalty-contact simulator of the pitching robot, in plain numpy (tests only).

It shares nothing with pitchbot's engines but the robot's parameters: no
contact modes, no guards, no rolling constraint.  Three bodies' worth of
state per throw, integrated with a fixed-step classical Runge-Kutta over
many throws at once (one numpy array row per throw):

- the link: angle theta and rate about the joint, inertia
  ``I1 + m1 r_g1^2``, the motor torque (paper eq. 7, written out here as the
  direct sum) plus the holding torque and the link's gravity in the vertical
  plane;
- the disk: centre (x, y), velocity, its own angle's rate (CCW), mass m2,
  inertia I2, gravity along -y in the vertical plane;
- contacts, each a stiff spring-damper along the normal, force
  ``k delta + c d(delta)/dt`` (clipped at 0), delta the overlap:
  the disk against the link's rectangle ``0 <= s <= L, |w| <= d/2`` (the
  nearest point of the rectangle to the disk's centre: the face, the tip
  corner or the end face alike), with friction from an elastic-plastic
  tangential spring (a bristle: ``-k_t xi - c_t v_t``, capped at ``mu f_n``,
  the spring stretch ``xi`` a state that slips back onto the cap), and the
  disk against the stopper (a frictionless wall across the link at
  ``s = l0 - r`` on the face side).

The throw starts with the disk touching the face and the stopper at rest.
Where the disk leaves the link for the last time (the link contact's
normal force returns to zero and stays there) its velocity and spin give
the release values, in the units pitchbot reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pitchbot.params import RobotParams


@dataclass
class PenaltyResult:
    """Release values per throw (NaN where the disk never left)."""

    t_release: np.ndarray  # s, the last instant the link contact carried force
    v: np.ndarray  # m/s
    direction_deg: np.ndarray  # deg in [0, 360)
    omega_deg_s: np.ndarray  # deg/s, positive clockwise
    contact_time: np.ndarray  # s the link contact carried force in all
    max_overlap: np.ndarray  # m, deepest link-disk overlap


def simulate_penalty(
    W: np.ndarray,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    dt: float = 2e-5,
    stiffness: float = 2e5,
    damping_ratio: float = 0.7,
    mu: float = 20.0,
    t_after: float = 0.03,
) -> PenaltyResult:
    """Simulate throws W (N, 4) with the penalty model.

    Parameters
    ----------
    W : (N, n_weights) float
    params : RobotParams, optional
    plane : {"horizontal", "vertical"}
    dt : float, s
        Fixed step of the Runge-Kutta integrator.
    stiffness : float, N/m
        Normal and tangential spring constant.
    damping_ratio : float
        Of the springs, against the disk's mass.
    mu : float
        Friction coefficient of the link contact (the rolling model's is unbounded).
    t_after : float, s
        A throw is finished when its disk has been free this long (or at t_end).
    """
    p = params or RobotParams()
    W = np.atleast_2d(np.asarray(W, dtype=float))
    n = W.shape[0]
    m1, m2, L, d, r = p.m1, p.m2, p.L, p.d, p.r
    hd = 0.5 * d
    a = r + hd
    IL = p.I1_value + m1 * p.r_g1**2
    I2 = p.I2_value
    g = p.gravity(plane)
    hold = p.hold_torque_value(plane)
    gain = p.torque_gain
    cs = np.asarray(p.rbf_centers, dtype=float)
    ks = 1.0 / (2.0 * np.asarray(p.rbf_widths, dtype=float) ** 2)
    k = stiffness
    c = 2.0 * damping_ratio * math.sqrt(k * m2)
    s_stop = p.l0 - r  # the stopper's wall, along the link

    # state: theta, omega, x, y, vx, vy, spin, xi (bristle stretch)
    th0 = p.theta0
    e0 = np.array([math.cos(th0), math.sin(th0)])
    n0 = np.array([-math.sin(th0), math.cos(th0)])
    p0 = p.l0 * e0 + a * n0
    S = np.zeros((8, n))
    S[0] = th0
    S[2] = p0[0]
    S[3] = p0[1]

    def forces(t: float, S: np.ndarray):
        th, om, x, y, vx, vy, spin, xi = S
        ce, se = np.cos(th), np.sin(th)
        # disk centre in the link frame
        sb = x * ce + y * se
        wb = -x * se + y * ce
        # nearest point of the rectangle
        qs = np.clip(sb, 0.0, L)
        qw = np.clip(wb, -hd, hd)
        ds, dw = sb - qs, wb - qw
        dist = np.hypot(ds, dw)
        inside = dist == 0.0
        dist_safe = np.where(inside, 1.0, dist)
        ns = np.where(inside, 0.0, ds / dist_safe)  # outward normal in the link frame
        nw = np.where(inside, 1.0, dw / dist_safe)
        overlap = r - dist
        # world frame normal and the contact point (on the rectangle)
        nx = ns * ce - nw * se
        ny = ns * se + nw * ce
        cx = qs * ce - qw * se
        cy = qs * se + qw * ce
        # velocities at the contact: the disk's material point and the link's
        vdx = vx + spin * r * ny  # spin z x (-r n)
        vdy = vy - spin * r * nx
        vlx = -om * cy
        vly = om * cx
        rvx, rvy = vdx - vlx, vdy - vly
        vn = rvx * nx + rvy * ny
        tx, ty = -ny, nx
        vt = rvx * tx + rvy * ty
        fn = np.where(overlap > 0.0, np.maximum(k * overlap - c * vn, 0.0), 0.0)
        ft_trial = -k * xi - c * vt
        cap = mu * fn
        ft = np.clip(ft_trial, -cap, cap)
        Fx = fn * nx + ft * tx
        Fy = fn * ny + ft * ty
        torque_disk = -r * ft  # (-r n) x (ft t) = -r ft z
        torque_link = -(cx * Fy - cy * Fx)
        # the stopper: a frictionless wall across the face at s = s_stop
        pen = s_stop - (sb - r)
        near = (wb > hd) & (wb < hd + 2.0 * r) & (sb < p.l0 + r)
        vs = vx * ce + vy * se + om * wb  # the centre's velocity along e, relative to the link
        fs = np.where(near & (pen > 0.0), np.maximum(k * pen - c * vs, 0.0), 0.0)
        Fx = Fx + fs * ce
        Fy = Fy + fs * se
        # reaction on the link at the wall point (s_stop, wb) in the link frame
        wx = s_stop * ce - wb * se
        wy = s_stop * se + wb * ce
        torque_link = torque_link - (wx * fs * se - wy * fs * ce)
        # motor
        tau = gain * np.sum(W * np.exp(-ks * (t - cs) ** 2), axis=1) if t <= p.t_end else np.zeros(n)
        tau = tau + hold
        grav_link = g * m1 * p.r_g1 * ce
        dS = np.empty_like(S)
        dS[0] = om
        dS[1] = (tau - grav_link + torque_link) / IL
        dS[2] = vx
        dS[3] = vy
        dS[4] = Fx / m2
        dS[5] = Fy / m2 - g
        dS[6] = torque_disk / I2
        # the bristle stretches with the slip while it holds, and does not while it slides
        holds = np.abs(ft_trial) <= cap
        dS[7] = np.where((overlap > 0.0) & holds, vt, 0.0)
        return dS, fn, ft_trial, cap, overlap

    t = 0.0
    steps = int(round(p.t_end / dt))
    in_contact_before = np.zeros(n, dtype=bool)
    t_release = np.full(n, np.nan)
    rel_state = np.full((3, n), np.nan)
    contact_time = np.zeros(n)
    max_overlap = np.zeros(n)
    free_since = np.full(n, np.nan)
    for _ in range(steps):
        k1, fn, ftt, cap, ov = forces(t, S)
        # the bristle slips back onto the friction cap (keeping this step's
        # friction force), and relaxes out of contact
        over = np.abs(ftt) > cap
        vt = (-ftt - k * S[7]) / c
        S[7] = np.where(ov <= 0.0, 0.0, np.where(over, -(np.sign(ftt) * cap + c * vt) / k, S[7]))
        touching = fn > 0.0
        contact_time += np.where(touching, dt, 0.0)
        max_overlap = np.maximum(max_overlap, ov)
        left = in_contact_before & ~touching
        t_release = np.where(left, t, t_release)
        rel_state = np.where(left, S[[4, 5, 6]], rel_state)
        free_since = np.where(left, t, np.where(touching, np.nan, free_since))
        in_contact_before = touching
        done = np.isfinite(free_since) & (t - free_since > t_after)
        if np.all(done):
            break
        k2 = forces(t + 0.5 * dt, S + 0.5 * dt * k1)[0]
        k3 = forces(t + 0.5 * dt, S + 0.5 * dt * k2)[0]
        k4 = forces(t + dt, S + dt * k3)[0]
        S = S + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        t += dt
    never = np.isnan(t_release) | in_contact_before
    vx, vy, spin = rel_state
    if g == 0.0:
        vx, vy, spin = S[4], S[5], S[6]  # free flight: the same at the end, away from the contact's tail
    v = np.hypot(vx, vy)
    direction = np.degrees(np.arctan2(vy, vx)) % 360.0
    omega = -np.degrees(spin)
    nan = np.where(never, np.nan, 1.0)
    return PenaltyResult(
        t_release=t_release * nan, v=v * nan, direction_deg=direction * nan, omega_deg_s=omega * nan,
        contact_time=contact_time, max_overlap=max_overlap,
    )  # fmt: skip
