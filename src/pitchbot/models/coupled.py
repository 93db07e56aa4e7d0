"""The friction-coupled solve shared by the sliding contact models.

While the disk slides, Coulomb friction f_t = k f_n (k = -mu sign(s)) acts
along the slip direction, and the normal force is linear in the link's
acceleration alone, f_n = alpha ddtheta + c_n.  With the friction's
generalised direction ds/dqdot = (j1, j2) on (theta, q2) the equations of
motion of the (theta, q2) block,

    M (ddtheta, ddq2) + h + G = (tau, 0) + (j1, j2) k (alpha ddtheta + c_n),

are one linear 2 x 2 system.  :func:`solve` returns its solution and the
normal force, :func:`determinant` its determinant (Painleve's paradox where
it reaches zero).  The models (:mod:`pitchbot.models.finger_link_sliding`,
:mod:`pitchbot.models.fingertip_sliding`) supply M, h, G, alpha, c_n and j.
"""

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def determinant(m11, m12, m22, alpha, j1, j2, k):
    """Determinant of the friction-coupled system (units of m11 m22)."""
    return (m11 - j1 * k * alpha) * m22 - m12 * (m12 - j2 * k * alpha)


@njit(cache=True, error_model="numpy", inline="always")
def solve(m11, m12, m22, alpha, cn, j1, j2, k, r1, r2):
    """(ddtheta, ddq2, f_n) of the friction-coupled system; r1, r2 = (tau, 0) - h - G."""
    a11 = m11 - j1 * k * alpha
    a21 = m12 - j2 * k * alpha
    b1 = r1 + j1 * k * cn
    b2 = r2 + j2 * k * cn
    det = a11 * m22 - m12 * a21
    ddth = (m22 * b1 - m12 * b2) / det
    ddq = (a11 * b2 - a21 * b1) / det
    return ddth, ddq, alpha * ddth + cn
