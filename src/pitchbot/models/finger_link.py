"""Finger-link contact model (paper eqs. 1-3, Fig. 4).

Generalised coordinates q = (theta, l): link angle and the disk's
displacement along the link.  The disk rolls without slip on the +n face,
its centre at p = l e + (r + d/2) n, spin (CCW) = dtheta - dl / r.

The gravity terms (the vertical plane) take cos(theta), sin(theta) from
:func:`pitchbot.models.trig.cos_sin`, arithmetic that the lockstep engine's loops
over its lanes run as vector code (and the scalar engine calls alike).
"""

import math

from numba import njit

from pitchbot.models.common import P_D, P_G, P_I1, P_I2, P_M1, P_M2, P_R, P_RG1
from pitchbot.models.trig import cos_sin, cos_sin_inline


@njit(cache=True, error_model="numpy", inline="always")
def mass_matrix(l, P):
    """Mass matrix entries (M11, M12, M22), kg m^2, kg m, kg."""
    m2 = P[P_M2]
    r = P[P_R]
    a = r + 0.5 * P[P_D]
    I2 = P[P_I2]
    m11 = P[P_I1] + I2 + P[P_M1] * P[P_RG1] ** 2 + m2 * (a * a + l * l)
    m12 = -(m2 * a + I2 / r)
    m22 = m2 + I2 / (r * r)
    return m11, m12, m22


@njit(cache=True, error_model="numpy", inline="always")
def bias(l, dtheta, dl, P):
    """Coriolis/centrifugal terms (h1, h2), N m and N."""
    m2 = P[P_M2]
    return 2.0 * m2 * l * dl * dtheta, -m2 * l * dtheta * dtheta


@njit(cache=True, error_model="numpy", inline="always")
def gravity(theta, l, P):
    """Gravity terms dV/dq (G1, G2), N m and N; V = g (m1 r_g1 sin th + m2 p_y)."""
    if P[P_G] == 0.0:
        return 0.0, 0.0
    c, s = cos_sin(theta)
    return gravity_cs(c, s, l, P)


@njit(cache=True, error_model="numpy", inline="always")
def gravity_cs(c, s, l, P):
    """:func:`gravity` from c = cos(theta), s = sin(theta) (the lockstep engine takes them lane by lane)."""
    g = P[P_G]
    m2 = P[P_M2]
    a = P[P_R] + 0.5 * P[P_D]
    return g * (P[P_M1] * P[P_RG1] * c + m2 * (l * c - a * s)), g * m2 * s


@njit(cache=True, error_model="numpy", inline="always")
def accelerations(theta, l, dtheta, dl, tau, P):
    """Solve M qdd + h + G = (tau, 0) for (ddtheta, ddl), rad/s^2 and m/s^2."""
    g1, g2 = gravity(theta, l, P)
    return solve(l, dtheta, dl, tau, g1, g2, P)


@njit(cache=True, error_model="numpy", inline="always")
def accelerations_hot(theta, l, dtheta, dl, tau, P):
    """:func:`accelerations` with cos/sin inlined (`trig.cos_sin_inline`): the same numbers.

    For the engine's right-hand side (core.rolling_rates), where a call of cos_sin costs the
    scalar engine ~10 % in the vertical plane; the other users call cos_sin, because numba's
    inlining of it into each of them cost ~60 s of the first compile (stop 28).
    """
    g1 = g2 = 0.0
    if P[P_G] != 0.0:
        c, s = cos_sin_inline(theta)
        g1, g2 = gravity_cs(c, s, l, P)
    return solve(l, dtheta, dl, tau, g1, g2, P)


@njit(cache=True, error_model="numpy", inline="always")
def solve(l, dtheta, dl, tau, g1, g2, P):
    """(ddtheta, ddl), rad/s^2 and m/s^2, of M qdd + h + G = (tau, 0) given the gravity terms (g1, g2)."""
    m11, m12, m22 = mass_matrix(l, P)
    h1, h2 = bias(l, dtheta, dl, P)
    b1 = tau - h1 - g1
    b2 = -h2 - g2
    det = m11 * m22 - m12 * m12
    return (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det


@njit(cache=True, error_model="numpy", inline="always")
def contact_forces(theta, l, dtheta, dl, ddtheta, ddl, P):
    """Force of the link face on the disk: (normal f_h along n, friction along e), N."""
    c = s = 0.0  # unused without gravity
    if P[P_G] != 0.0:
        c, s = cos_sin(theta)
    return contact_forces_cs(c, s, l, dtheta, dl, ddtheta, ddl, P)


@njit(cache=True, error_model="numpy", inline="always")
def contact_forces_cs(c, s, l, dtheta, dl, ddtheta, ddl, P):
    """:func:`contact_forces` from c = cos(theta), s = sin(theta), N."""
    m2 = P[P_M2]
    a = P[P_R] + 0.5 * P[P_D]
    g = P[P_G]
    acc_n = l * ddtheta + 2.0 * dl * dtheta - a * dtheta * dtheta
    acc_e = ddl - l * dtheta * dtheta - a * ddtheta
    fn = m2 * acc_n
    ft = m2 * acc_e
    if g != 0.0:
        fn += m2 * g * c
        ft += m2 * g * s
    return fn, ft


@njit(cache=True, error_model="numpy")
def ball_state(theta, l, dtheta, dl, P):
    """Disk centre (x, y) m, velocity (vx, vy) m/s and CCW spin rad/s."""
    a = P[P_R] + 0.5 * P[P_D]
    c = math.cos(theta)
    s = math.sin(theta)
    x = l * c - a * s
    y = l * s + a * c
    # p_dot = dl e + l dth n - a dth e
    ve = dl - a * dtheta
    vn = l * dtheta
    vx = ve * c - vn * s
    vy = ve * s + vn * c
    return x, y, vx, vy, dtheta - dl / P[P_R]


@njit(cache=True, error_model="numpy")
def energy(theta, l, dtheta, dl, P):
    """(T, V), J: kinetic energy 1/2 qd^T M qd and gravity potential g (m1 r_g1 sin th + m2 p_y)."""
    m11, m12, m22 = mass_matrix(l, P)
    T = 0.5 * (m11 * dtheta * dtheta + 2.0 * m12 * dtheta * dl + m22 * dl * dl)
    g = P[P_G]
    if g == 0.0:
        return T, 0.0
    a = P[P_R] + 0.5 * P[P_D]
    c, s = cos_sin(theta)
    py = l * s + a * c
    return T, g * (P[P_M1] * P[P_RG1] * s + P[P_M2] * py)
