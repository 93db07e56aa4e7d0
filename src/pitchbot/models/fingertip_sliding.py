"""Fingertip sliding model (our addition: the disk slides round the tip edge).

Generalised coordinates q = (theta, phi, psi); the disk centre is
P + r u as in rolling (P = L e + (d/2) n the corner, u = (cos(theta + phi),
sin(theta + phi))) and psi is the disk's own rotation (CCW, absolute).  The
disk's material point at the edge moves, relative to the edge (a point of
the link), along u_perp = (-sin(theta + phi), cos(theta + phi)) with

    s = r (dtheta + dphi - dpsi)        (zero exactly when rolling),

and friction on the disk is f_t = -mu f_n sign(s) along u_perp at the edge
(-r u from the centre).  Generalised force f_t (r, r, -r); f_n = m2
(c_ddot . u) + m2 g u_y depends on ddtheta alone, so

    M qdd + h + G = (tau + r f_t, r f_t),    I2 ddpsi = -r f_t

is a linear 2 x 2 system in (ddtheta, ddphi) with f_t = -mu sigma f_n
substituted.  M, h, G are the fingertip model's without the disk's own
inertia I2 (which sits on psi alone).  Derived in
:func:`pitchbot.symbolic.derive_fingertip_sliding`.
"""

import math

from numba import njit

from pitchbot.models import coupled, fingertip
from pitchbot.models.common import P_D, P_G, P_I2, P_L, P_M2, P_MU, P_R


@njit(cache=True, error_model="numpy", inline="always")
def mass_matrix(phi, P):
    """Entries (M11, M12, M22) of the (theta, phi) block, kg m^2; M33 = I2 alone."""
    m11, m12, m22 = fingertip.mass_matrix(phi, P)
    I2 = P[P_I2]
    return m11 - I2, m12 - I2, m22 - I2


@njit(cache=True, error_model="numpy", inline="always")
def accelerations(theta, phi, dtheta, dphi, tau, sigma, P):
    """(ddtheta, ddphi, ddpsi rad/s^2, f_n N) while sliding with sign(s) = sigma."""
    m2 = P[P_M2]
    r = P[P_R]
    L = P[P_L]
    hd = 0.5 * P[P_D]
    k = -P[P_MU] * sigma
    c = math.cos(phi)
    s = math.sin(phi)
    w = dtheta + dphi
    m11, m12, m22 = mass_matrix(phi, P)
    h1, h2 = fingertip.bias(phi, dtheta, dphi, P)
    g1, g2 = fingertip.gravity(theta, phi, P)
    alpha = m2 * (L * s - hd * c)
    cn = -m2 * (dtheta * dtheta * (L * c + hd * s) + r * w * w)
    if P[P_G] != 0.0:
        cn += m2 * P[P_G] * math.sin(theta + phi)
    # f_n = alpha ddtheta + cn, f_t = k f_n; friction direction ds/d(dtheta, dphi) = (r, r)
    ddth, ddphi, fn = coupled.solve(m11, m12, m22, alpha, cn, r, r, k, tau - h1 - g1, -h2 - g2)
    return ddth, ddphi, -r * k * fn / P[P_I2], fn


@njit(cache=True, error_model="numpy", inline="always")
def slip(phi, dtheta, dphi, spin, P):
    """Slip velocity s of the disk's point at the edge relative to the edge, along u_perp, m/s."""
    return P[P_R] * (dtheta + dphi - spin)


@njit(cache=True, error_model="numpy")
def energy(theta, phi, dtheta, dphi, spin, P):
    """(T, V), J: kinetic energy of link and disk, gravity potential."""
    m11, m12, m22 = mass_matrix(phi, P)
    T = 0.5 * (m11 * dtheta * dtheta + 2.0 * m12 * dtheta * dphi + m22 * dphi * dphi + P[P_I2] * spin * spin)
    _, V = fingertip.energy(theta, phi, 0.0, 0.0, P)
    return T, V


@njit(cache=True, error_model="numpy")
def ball_state(theta, phi, dtheta, dphi, spin, P):
    """Disk centre (x, y) m, velocity (vx, vy) m/s and CCW spin (= dpsi) rad/s."""
    x, y, vx, vy, _ = fingertip.ball_state(theta, phi, dtheta, dphi, P)
    return x, y, vx, vy, spin


@njit(cache=True, error_model="numpy", inline="always")
def solvable(phi, sigma, P):
    """Determinant of the friction-coupled 2 x 2 system of :func:`accelerations`, kg^2 m^4.

    Positive: sliding with sign(s) = sigma has one solution; it can reach zero only for
    mu above about 8 on the default robot (Painleve's paradox), where the contact jams.
    """
    m2 = P[P_M2]
    r = P[P_R]
    k = -P[P_MU] * sigma
    alpha = m2 * (P[P_L] * math.sin(phi) - 0.5 * P[P_D] * math.cos(phi))
    m11, m12, m22 = mass_matrix(phi, P)
    return coupled.determinant(m11, m12, m22, alpha, r, r, k)
