"""Fingertip contact model (paper eqs. 4-6, Fig. 5).

Generalised coordinates q = (theta, phi).  The disk rolls without slip on
the tip corner P = L e + (d/2) n; its centre is P + r u with
u = (cos(theta + phi), sin(theta + phi)); phi = pi/2 when the disk arrives
from the face and falls as it rolls over the tip.  Spin (CCW) = dtheta + dphi.
The paper's eq. 5a prints "2 L r cos(theta)"; the derivation gives cos(phi).
"""

import math

from numba import njit

from pitchbot.models.common import P_D, P_G, P_I1, P_I2, P_L, P_M1, P_M2, P_R, P_RG1


@njit(cache=True, error_model="numpy", inline="always")
def mass_matrix(phi, P):
    """Mass matrix entries (M11, M12, M22), kg m^2."""
    m2 = P[P_M2]
    r = P[P_R]
    L = P[P_L]
    d = P[P_D]
    I2 = P[P_I2]
    c = math.cos(phi)
    s = math.sin(phi)
    m11 = (
        P[P_I1]
        + I2
        + P[P_M1] * P[P_RG1] ** 2
        + m2 * (L * L + 0.25 * d * d + r * r + 2.0 * L * r * c + d * r * s)
    )
    m12 = I2 + m2 * r * (L * c + 0.5 * d * s + r)
    m22 = I2 + m2 * r * r
    return m11, m12, m22


@njit(cache=True, error_model="numpy", inline="always")
def bias(phi, dtheta, dphi, P):
    """Coriolis/centrifugal terms (h1, h2), N m."""
    m2 = P[P_M2]
    r = P[P_R]
    L = P[P_L]
    d = P[P_D]
    c = math.cos(phi)
    s = math.sin(phi)
    h1 = m2 * (d * r * c - 2.0 * L * r * s) * dtheta * dphi + m2 * (0.5 * d * r * c - L * r * s) * dphi * dphi
    h2 = m2 * r * (L * s - 0.5 * d * c) * dtheta * dtheta
    return h1, h2


@njit(cache=True, error_model="numpy", inline="always")
def gravity(theta, phi, P):
    """Gravity terms dV/dq (G1, G2), N m."""
    g = P[P_G]
    if g == 0.0:
        return 0.0, 0.0
    m2 = P[P_M2]
    L = P[P_L]
    d = P[P_D]
    r = P[P_R]
    cu = math.cos(theta + phi)
    g1 = g * (
        P[P_M1] * P[P_RG1] * math.cos(theta) + m2 * (L * math.cos(theta) - 0.5 * d * math.sin(theta) + r * cu)
    )
    return g1, g * m2 * r * cu


@njit(cache=True, error_model="numpy", inline="always")
def accelerations(theta, phi, dtheta, dphi, tau, P):
    """Solve M qdd + h + G = (tau, 0) for (ddtheta, ddphi), rad/s^2."""
    m11, m12, m22 = mass_matrix(phi, P)
    h1, h2 = bias(phi, dtheta, dphi, P)
    g1, g2 = gravity(theta, phi, P)
    b1 = tau - h1 - g1
    b2 = -h2 - g2
    det = m11 * m22 - m12 * m12
    return (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det


@njit(cache=True, error_model="numpy", inline="always")
def contact_forces(theta, phi, dtheta, dphi, ddtheta, ddphi, P):
    """Force of the tip corner on the disk: (normal f_f along u, friction along u_perp), N."""
    m2 = P[P_M2]
    r = P[P_R]
    L = P[P_L]
    d = P[P_D]
    c = math.cos(phi)
    s = math.sin(phi)
    w = dtheta + dphi
    acc_u = ddtheta * (L * s - 0.5 * d * c) - dtheta * dtheta * (L * c + 0.5 * d * s) - r * w * w
    acc_p = ddtheta * (L * c + 0.5 * d * s) - dtheta * dtheta * (0.5 * d * c - L * s) + r * (ddtheta + ddphi)
    fn = m2 * acc_u
    ft = m2 * acc_p
    g = P[P_G]
    if g != 0.0:
        fn += m2 * g * math.sin(theta + phi)
        ft += m2 * g * math.cos(theta + phi)
    return fn, ft


@njit(cache=True, error_model="numpy")
def ball_state(theta, phi, dtheta, dphi, P):
    """Disk centre (x, y) m, velocity (vx, vy) m/s and CCW spin rad/s.

    Velocity = dtheta (L n - (d/2) e) + r (dtheta + dphi) u_perp (the paper's
    eq. 6 leaves out the -(d/2) dtheta e term).
    """
    r = P[P_R]
    L = P[P_L]
    hd = 0.5 * P[P_D]
    c = math.cos(theta)
    s = math.sin(theta)
    cu = math.cos(theta + phi)
    su = math.sin(theta + phi)
    x = L * c - hd * s + r * cu
    y = L * s + hd * c + r * su
    w = dtheta + dphi
    vx = dtheta * (-L * s - hd * c) - r * w * su
    vy = dtheta * (L * c - hd * s) + r * w * cu
    return x, y, vx, vy, w


@njit(cache=True, error_model="numpy")
def energy(theta, phi, dtheta, dphi, P):
    """(T, V), J: kinetic energy 1/2 qd^T M qd and gravity potential g (m1 r_g1 sin th + m2 p_y)."""
    m11, m12, m22 = mass_matrix(phi, P)
    T = 0.5 * (m11 * dtheta * dtheta + 2.0 * m12 * dtheta * dphi + m22 * dphi * dphi)
    g = P[P_G]
    if g == 0.0:
        return T, 0.0
    py = P[P_L] * math.sin(theta) + 0.5 * P[P_D] * math.cos(theta) + P[P_R] * math.sin(theta + phi)
    return T, g * (P[P_M1] * P[P_RG1] * math.sin(theta) + P[P_M2] * py)
