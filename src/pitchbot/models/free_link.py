"""The link alone after release (for the re-contact check)."""

import math

from numba import njit

from pitchbot.models.common import P_G, P_I1, P_M1, P_RG1


@njit(cache=True, error_model="numpy", inline="always")
def acceleration(theta, dtheta, tau, P):
    """ddtheta, rad/s^2, of the link without the disk."""
    inertia = P[P_I1] + P[P_M1] * P[P_RG1] ** 2
    g = P[P_G]
    grav = g * P[P_M1] * P[P_RG1] * math.cos(theta) if g != 0.0 else 0.0
    return (tau - grav) / inertia
