"""Stopper sliding model (our addition: the disk spins against the face on the stopper).

On the stopper the disk is held at l = l0 (the stopper contact is taken as
frictionless, as in :mod:`pitchbot.models.stopper`), so only the face
friction turns it; when that friction runs out the disk keeps its place but
turns at its own rate.  Coordinates q = (theta, psi); slip velocity of the
disk's contact point relative to the face, along e, s = r (dpsi - dtheta)
(the finger-link slip with dl = 0).  With f_t = -mu sign(s) f_n and
f_n = m2 (l0 ddtheta - (r + d/2) dtheta^2) + m2 g cos(theta):

    (I1 + m1 r_g1^2 + m2 ((r + d/2)^2 + l0^2)) ddtheta + G1 = tau - r f_t,
    I2 ddpsi = r f_t.

The stopper reaction (along +e) is the rest of the force along the link, as
in the rolling stopper mode.  Rolling needs the face friction
I2 ddtheta / r at a normal force that is small while the arm is slow, so a
throw at mu below about r / (2 l0) starts by sliding here.
"""

import math

from numba import njit

from pitchbot.models import finger_link, finger_link_sliding
from pitchbot.models.common import P_D, P_G, P_I2, P_L0, P_M2, P_MU, P_R


@njit(cache=True, error_model="numpy", inline="always")
def accelerations(theta, dtheta, tau, sigma, P):
    """(ddtheta, ddpsi rad/s^2, f_n N) with the disk on the stopper, sliding with sign(s) = sigma."""
    m2 = P[P_M2]
    r = P[P_R]
    a = r + 0.5 * P[P_D]
    l0 = P[P_L0]
    k = -P[P_MU] * sigma
    m11, _, _ = finger_link_sliding.mass_matrix(l0, P)
    g1, _ = finger_link.gravity(theta, l0, P)
    cn = -m2 * a * dtheta * dtheta
    if P[P_G] != 0.0:
        cn += m2 * P[P_G] * math.cos(theta)
    ddth = (tau - g1 - r * k * cn) / (m11 + r * k * m2 * l0)
    fn = m2 * l0 * ddth + cn
    return ddth, r * k * fn / P[P_I2], fn


@njit(cache=True, error_model="numpy", inline="always")
def reaction(theta, dtheta, ddtheta, fn, sigma, P):
    """Stopper reaction on the disk along +e, N (the force along the link less the face friction)."""
    m2 = P[P_M2]
    a = P[P_R] + 0.5 * P[P_D]
    l0 = P[P_L0]
    along = m2 * (-l0 * dtheta * dtheta - a * ddtheta)
    if P[P_G] != 0.0:
        along += m2 * P[P_G] * math.sin(theta)
    return along + P[P_MU] * sigma * fn


@njit(cache=True, error_model="numpy", inline="always")
def slip(dtheta, spin, P):
    """Slip velocity s = r (dpsi - dtheta), m/s."""
    return P[P_R] * (spin - dtheta)


@njit(cache=True, error_model="numpy")
def energy(theta, dtheta, spin, P):
    """(T, V), J."""
    return finger_link_sliding.energy(theta, P[P_L0], dtheta, 0.0, spin, P)


@njit(cache=True, error_model="numpy")
def ball_state(theta, dtheta, spin, P):
    """Disk centre (x, y) m, velocity (vx, vy) m/s and CCW spin (= dpsi) rad/s."""
    x, y, vx, vy, _ = finger_link.ball_state(theta, P[P_L0], dtheta, 0.0, P)
    return x, y, vx, vy, spin


@njit(cache=True, error_model="numpy", inline="always")
def solvable(sigma, P):
    """The friction-coupled inertia of :func:`accelerations`, kg m^2.

    Positive: sliding with sign(s) = sigma has one solution; it reaches zero only for
    mu above about 47 on the default robot (Painleve's paradox), where the contact jams.
    """
    m11, _, _ = finger_link_sliding.mass_matrix(P[P_L0], P)
    return m11 - P[P_MU] * sigma * P[P_R] * P[P_M2] * P[P_L0]
