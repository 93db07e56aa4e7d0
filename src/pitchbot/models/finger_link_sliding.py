"""Finger-link sliding model (our addition: the disk slides along the link face).

Generalised coordinates q = (theta, l, psi): link angle, the disk's
displacement along the link and its own rotation angle (CCW, absolute),
which rolling no longer ties to the contact's motion.  The disk centre is at
p = l e + (r + d/2) n as in rolling.  The slip velocity of the disk's
contact point relative to the face, along e, is

    s = dl + r (dpsi - dtheta)          (zero exactly when rolling),

and Coulomb friction on the disk is f_t = -mu f_n sign(s) along e, applied
at the contact point (-r n from the centre).  Its generalised force is
f_t ds/dqdot = f_t (-r, 1, r); the normal force f_n = m2 (p_ddot . n) +
m2 g n_y depends on ddtheta alone, so the equations of motion

    M qdd + h + G = (tau - r f_t, f_t),    I2 ddpsi = r f_t

are one linear 2 x 2 system in (ddtheta, ddl) once f_t = k f_n with
k = -mu sign(s) is substituted.  ``sigma`` = sign(s) (+1 or -1) is fixed
within a sliding phase.  Derived in :func:`pitchbot.symbolic.derive_finger_link_sliding`.
"""

from numba import njit

from pitchbot.models import coupled, finger_link
from pitchbot.models.common import P_D, P_G, P_I1, P_I2, P_M1, P_M2, P_MU, P_R, P_RG1
from pitchbot.models.trig import cos_sin


@njit(cache=True, error_model="numpy", inline="always")
def mass_matrix(l, P):
    """Entries (M11, M12, M22) of the (theta, l) block, kg m^2, kg m, kg; M33 = I2 alone."""
    m2 = P[P_M2]
    a = P[P_R] + 0.5 * P[P_D]
    return P[P_I1] + P[P_M1] * P[P_RG1] ** 2 + m2 * (a * a + l * l), -m2 * a, m2


@njit(cache=True, error_model="numpy", inline="always")
def accelerations(theta, l, dtheta, dl, tau, sigma, P):
    """(ddtheta rad/s^2, ddl m/s^2, ddpsi rad/s^2, f_n N) while sliding with sign(s) = sigma."""
    m2 = P[P_M2]
    r = P[P_R]
    a = r + 0.5 * P[P_D]
    k = -P[P_MU] * sigma
    m11, m12, m22 = mass_matrix(l, P)
    h1, h2 = finger_link.bias(l, dtheta, dl, P)
    g1, g2 = finger_link.gravity(theta, l, P)
    cn = m2 * (2.0 * dl * dtheta - a * dtheta * dtheta)
    if P[P_G] != 0.0:
        c, _ = cos_sin(theta)  # as finger_link's gravity terms
        cn += m2 * P[P_G] * c
    # f_n = m2 l ddtheta + cn; friction direction ds/d(dtheta, dl) = (-r, 1)
    ddth, ddl, fn = coupled.solve(m11, m12, m22, m2 * l, cn, -r, 1.0, k, tau - h1 - g1, -h2 - g2)
    return ddth, ddl, r * k * fn / P[P_I2], fn


@njit(cache=True, error_model="numpy", inline="always")
def slip(l, dtheta, dl, spin, P):
    """Slip velocity s of the disk's contact point relative to the face, along e, m/s."""
    return dl + P[P_R] * (spin - dtheta)


@njit(cache=True, error_model="numpy")
def energy(theta, l, dtheta, dl, spin, P):
    """(T, V), J: kinetic energy of link and disk, gravity potential."""
    m11, m12, m22 = mass_matrix(l, P)
    T = 0.5 * (m11 * dtheta * dtheta + 2.0 * m12 * dtheta * dl + m22 * dl * dl + P[P_I2] * spin * spin)
    _, V = finger_link.energy(theta, l, 0.0, 0.0, P)
    return T, V


@njit(cache=True, error_model="numpy")
def ball_state(theta, l, dtheta, dl, spin, P):
    """Disk centre (x, y) m, velocity (vx, vy) m/s and CCW spin (= dpsi) rad/s."""
    x, y, vx, vy, _ = finger_link.ball_state(theta, l, dtheta, dl, P)
    return x, y, vx, vy, spin


@njit(cache=True, error_model="numpy", inline="always")
def solvable(l, sigma, P):
    """Determinant of the friction-coupled 2 x 2 system of :func:`accelerations`, kg^2 m^2.

    Positive: sliding with sign(s) = sigma has one solution.  It falls to zero only
    for mu above (I1 + m1 r_g1^2 + m2 l^2) / (m2 l d / 2) (about 100 on the default
    robot, Painleve's paradox); then the contact jams and the disk rolls.
    """
    m2 = P[P_M2]
    k = -P[P_MU] * sigma
    m11, m12, m22 = mass_matrix(l, P)
    return coupled.determinant(m11, m12, m22, m2 * l, -P[P_R], 1.0, k)
