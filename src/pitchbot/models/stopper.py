"""Stopper mode (our addition): the disk rests on the stopper at l = l0.

The disk moves rigidly with the link: one degree of freedom theta, inertia
M11(l0) of the finger-link model.  The stopper contact is taken as
frictionless, so the face friction alone turns the disk:
I2 ddtheta = r f_t.  The stopper reaction (along +e, pushing outward) is
what keeps l = l0; when it would turn negative the disk starts to roll.
"""

import math

from numba import njit

from pitchbot.models import finger_link
from pitchbot.models.common import P_D, P_G, P_I2, P_L0, P_M2, P_R


@njit(cache=True, error_model="numpy", inline="always")
def acceleration(theta, dtheta, tau, P):
    """ddtheta, rad/s^2, with the disk held at l0."""
    l0 = P[P_L0]
    m11, _, _ = finger_link.mass_matrix(l0, P)
    g1, _ = finger_link.gravity(theta, l0, P)
    return (tau - g1) / m11


@njit(cache=True, error_model="numpy", inline="always")
def contact_forces(theta, dtheta, ddtheta, P):
    """(normal f_h along n, face friction along e, stopper reaction along +e), N."""
    m2 = P[P_M2]
    r = P[P_R]
    a = r + 0.5 * P[P_D]
    l0 = P[P_L0]
    g = P[P_G]
    fn = m2 * (l0 * ddtheta - a * dtheta * dtheta)
    ft = P[P_I2] * ddtheta / r
    along = m2 * (-l0 * dtheta * dtheta - a * ddtheta)
    if g != 0.0:
        fn += m2 * g * math.cos(theta)
        along += m2 * g * math.sin(theta)
    return fn, ft, along - ft


@njit(cache=True, error_model="numpy")
def ball_state(theta, dtheta, P):
    """Disk centre (x, y) m, velocity (vx, vy) m/s and CCW spin rad/s."""
    return finger_link.ball_state(theta, P[P_L0], dtheta, 0.0, P)


@njit(cache=True, error_model="numpy")
def energy(theta, dtheta, P):
    """(T, V), J, with the disk held at l0 and rolling with the link."""
    return finger_link.energy(theta, P[P_L0], dtheta, 0.0, P)
