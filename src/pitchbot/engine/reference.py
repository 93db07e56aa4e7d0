"""A slow, independent reference simulator built on :func:`scipy.integrate.solve_ivp`.

It walks the hybrid machine of MODEL.md section 4 (:mod:`pitchbot.hybrid`)
with scipy's ``DOP853`` (or ``Radau``) at tight tolerances, using only the
contact models of :mod:`pitchbot.models` and the torque command of
:mod:`pitchbot.torque`; none of the fast engine's integrator, dense output,
root finder or re-contact code (:mod:`pitchbot.engine.core`) is used.  Its
purpose is to check the fast engine, not to be fast (a throw takes about
0.1-0.3 s).

Per mode it integrates with ``dense_output=True`` and one terminal event per
guard (``direction=-1``), located by scipy's own bracketing root finder
(Brent's method on the dense output, to about 1e-15 s).  Every guard is
checked on entering a mode, as in the table:

=========== ================================ ============ ==================================
mode        guard (event when < 0)           next         reset
=========== ================================ ============ ==================================
stopper     normal force f_h                 released     none
stopper     stopper reaction                 finger-link  l = l0, dl = 0
finger-link normal force f_h                 released     none
finger-link L - l                            fingertip    phi = pi/2, dphi = -dl / r
finger-link l - l0                           stopper      plastic impact: dl = 0,
                                                          M11 dth + M12 dl kept
fingertip   normal force f_f                 released     none
fingertip   phi                              wrapped      -
fingertip   pi/2 - phi                       rolled back  -
any         t reaches t_end                  no release   -
=========== ================================ ============ ==================================

With a finite ``mu`` it walks the sliding rows of the table as well (the
table in :mod:`pitchbot.hybrid`): a fourth event per rolling mode,
``mu_static f_n - |f_t|`` (left out where the sliding equations have no
solution, Painleve's paradox, as in the engine), and in a sliding mode the
slip guard ``sign(s) s + 1e-13 m/s`` (not checked on entry, where the slip is zero by
construction).  A sliding mode integrates seven states: (theta, q2, dtheta,
dq2) and the disk's spin dpsi, the motor's work and the friction loss; with
``work=True`` the rolling modes integrate the work too, so that every term of
the energy account is the reference's own.

Differences from the fast engine, all inside the engine's tolerances: the
reference's event time is scipy's root (either side of the zero, within
~1e-15 s), where the engine returns the end of its bracket on the negative
side; the peak friction ratio is sampled on the dense output (2,000 points a
mode segment plus the segment ends) instead of at the accepted steps; as in
the engine, a mode left on entry does not count.

Candidate releases and re-contact (issue 17), written apart from the engine:
a candidate release (the normal force reaches zero) is a release only if the
freed disk and link separate, which the re-contact look-ahead below decides
(a penetration deeper than ``recontact_tol`` before the gap ever exceeded it:
no separation); the gap's second derivative there is reported from finite
differences of the real gap under the free motion
(:func:`separation_acceleration_fd`, not the engine's closed form).  With
``on_recontact="continue"`` a hit is a plastic, sticking impact
(:func:`reference_impact`, from the models' velocity maps, not the engine's
formulas) and the machine goes on in the contact mode hit; with ``"flag"``
a disk that never got free ends the throw as ``NO_CLEAN_RELEASE``.

Re-contact after release: the link alone (:func:`pitchbot.models.free_link.acceleration`)
is integrated with ``solve_ivp`` from the release to ``t_end`` or to the
last instant the disk's path (a straight line, or a parabola under gravity)
is within the link's reach (the largest root of a polynomial), and the gap
between the disk and the link rectangle ``0 <= s <= L, |w| <= d/2`` is
sampled no further apart than ``RECONTACT_DS`` of relative motion (far finer
than the engine's 1 mm); the first penetration deeper than
``recontact_tol`` counts (also one before the gap first exceeded it) and is
refined by Brent's method.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from pitchbot.hybrid import MAX_SEGMENTS, RELEASE_STATUS_OF_MODE, Mode, Status
from pitchbot.models import (
    finger_link,
    finger_link_sliding,
    fingertip,
    fingertip_sliding,
    free_link,
    stopper,
    stopper_sliding,
)
from pitchbot.models.common import (
    FINGER_LINK,
    FINGER_LINK_SLIDING,
    FINGERTIP_SLIDING,
    P_G,
    P_I2,
    P_JDAMP,
    P_JFRIC,
    P_L,
    P_L0,
    P_M1,
    P_M2,
    P_MU,
    P_MU_S,
    P_RG1,
    STOPPER,
    STOPPER_SLIDING,
    pack_params,
)  # fmt: skip
from pitchbot.params import ParameterError, RobotParams, check_plane
from pitchbot.simulate import EnergyAccount, Release, ThrowResult, release_values, slipped
from pitchbot.torque import check_weights, torque_profile

__all__ = [
    "ReferenceResult",
    "ReferenceSegment",
    "integrate_mode_reference",
    "kinetic_energy",
    "joint_momentum",
    "potential_energy",
    "reference_batch",
    "reference_impact",
    "reference_torque",
    "separation_acceleration_fd",
    "simulate_reference",
]

HALF_PI = 0.5 * math.pi
SLIDING_OF_MODE = {
    Mode.STOPPER: Mode.STOPPER_SLIDING,
    Mode.FINGER_LINK: Mode.FINGER_LINK_SLIDING,
    Mode.FINGERTIP: Mode.FINGERTIP_SLIDING,
}
BRENT_RTOL = 4 * np.finfo(float).eps
GUARD_DT = 1e-4  # s between guard samples on the dense output (dips inside a step)
RECONTACT_DS = 2e-5  # m of relative link-disk motion between gap samples
FRICTION_SAMPLES = 2000  # dense-output samples per segment for the peak friction ratio
FRICTION_FLOOR = 0.05  # as the engine's default: ratio counted where f_n >= floor * running max
METHODS = ("DOP853", "Radau")
SLIP_TOL = 1e-13  # m/s: a slip this small counts as zero (the engine's rule)
PAINLEVE_MARGIN = 1e-3  # as the engine: a slide whose det(friction-coupled) / det(M) falls below ends


# ---------------------------------------------------------------------------
# torque, energy
# ---------------------------------------------------------------------------
def reference_torque(
    weights: Sequence[float] | np.ndarray, params: RobotParams, plane: str = "horizontal"
) -> Callable[[float], float]:
    """Scalar torque command tau(t), N m, as a plain-Python closure.

    The direct sum of paper eq. 7 (no recurrence), plus the holding torque;
    checked on creation against :func:`pitchbot.torque.torque_profile` at a
    few times (relative 1e-12), so it is that function, only fast for
    scalar ``t`` in the integrator's loop.

    Parameters
    ----------
    weights : (n_weights,) float
    params : RobotParams
    plane : {"horizontal", "vertical"}
    """
    if params.torque_family == "spline":
        return _reference_spline_torque(weights, params, plane)
    w = [float(x) for x in check_weights(weights, params.n_weights)]
    cs = [float(c) for c in params.rbf_centers]
    ks = [1.0 / (2.0 * float(s) ** 2) for s in params.rbf_widths]
    gain = float(params.torque_gain)
    t_end = float(params.t_end)
    hold = float(params.hold_torque_value(plane))
    terms = list(zip(w, cs, ks, strict=True))
    exp = math.exp

    def tau(t: float) -> float:
        if 0.0 <= t <= t_end:
            acc = 0.0
            for wi, ci, ki in terms:
                u = t - ci
                acc += wi * exp(-ki * u * u)
            return gain * acc + hold
        return hold

    wck = np.array([w, cs, ks], dtype=float)
    tau.many = lambda ts: _rbf_torque_many(np.asarray(ts, dtype=float), wck, gain, hold, t_end)

    ts = np.linspace(0.0, t_end, 9)
    expect = torque_profile(w, params, ts, plane)
    got = np.array([tau(float(x)) for x in ts])
    scale = max(1.0, float(np.max(np.abs(expect))))
    if not np.allclose(got, expect, rtol=1e-12, atol=1e-15 * scale):  # pragma: no cover
        raise AssertionError("reference torque disagrees with torque_profile")
    return tau


def _reference_spline_torque(
    weights: Sequence[float] | np.ndarray, params: RobotParams, plane: str
) -> Callable[[float], float]:
    """The spline family's tau(t) by scipy's BSpline (independent of pitchbot's tables)."""
    from scipy.interpolate import BSpline

    n = params.spline_n
    w = np.asarray(check_weights(weights, n), dtype=float)
    t_end = float(params.t_end)
    knots = np.concatenate([[0.0] * 3, np.linspace(0.0, t_end, n - 2), [t_end] * 3])
    spl = BSpline(knots, w, 3, extrapolate=False)
    gain = float(params.torque_gain)
    hold = float(params.hold_torque_value(plane))

    def tau(t: float) -> float:
        if 0.0 <= t <= t_end:
            return gain * float(spl(t)) + hold
        return hold

    tau.many = lambda ts: np.array([tau(float(t)) for t in ts])
    return tau


@njit(cache=True, error_model="numpy")
def _rbf_torque_many(ts, wck, gain, hold, t_end):
    """:func:`reference_torque`'s RBF closure at every time of ts (s), N m: the same sum in the
    same order with the same libm exp, so each value is the closure's own bits."""
    out = np.empty(ts.size)
    for j in range(ts.size):
        t = ts[j]
        if 0.0 <= t <= t_end:
            acc = 0.0
            for i in range(wck.shape[1]):
                u = t - wck[1, i]
                acc += wck[0, i] * math.exp(-wck[2, i] * u * u)
            out[j] = gain * acc + hold
        else:
            out[j] = hold
    return out


def _mass(mode: int, q2: float, P: np.ndarray) -> tuple[float, float, float]:
    if mode == Mode.STOPPER_SLIDING:
        m11, _, _ = finger_link_sliding.mass_matrix(P[P_L0], P)
        return m11, 0.0, 0.0
    if mode == Mode.FINGER_LINK_SLIDING:
        return finger_link_sliding.mass_matrix(q2, P)
    if mode == Mode.FINGERTIP_SLIDING:
        return fingertip_sliding.mass_matrix(q2, P)
    if mode == Mode.STOPPER:
        m11, _, _ = finger_link.mass_matrix(P[P_L0], P)
        return m11, 0.0, 0.0
    if mode == Mode.FINGER_LINK:
        return finger_link.mass_matrix(q2, P)
    if mode == Mode.FINGERTIP:
        return fingertip.mass_matrix(q2, P)
    raise ParameterError(f"mode {mode!r} has no disk; allowed: stopper, finger-link, fingertip")


def kinetic_energy(
    mode: int, q2: float, dtheta: float, dq2: float, P: np.ndarray, spin: float = 0.0
) -> float:
    """Kinetic energy T = 1/2 qd^T M qd of link and disk in a contact mode, J.

    Parameters
    ----------
    mode : Mode
    q2 : float, m or rad
        l (finger-link) or phi (fingertip); ignored in the stopper mode.
    dtheta : float, rad/s
    dq2 : float, m/s or rad/s (ignored in the stopper modes)
    P : packed parameters (:func:`pitchbot.models.common.pack_params`)
    spin : float, rad/s
        The disk's own spin dpsi in a sliding mode (ignored when rolling).
    """
    m11, m12, m22 = _mass(mode, q2, P)
    extra = 0.5 * float(P[P_I2]) * spin * spin if Mode(mode).sliding else 0.0
    if mode in (Mode.STOPPER, Mode.STOPPER_SLIDING):
        return 0.5 * m11 * dtheta * dtheta + extra
    return 0.5 * (m11 * dtheta * dtheta + 2.0 * m12 * dtheta * dq2 + m22 * dq2 * dq2) + extra


def joint_momentum(
    mode: int, q2: float, dtheta: float, dq2: float, P: np.ndarray, spin: float = 0.0
) -> float:
    """Angular momentum of link and disk about the joint, kg m^2/s.

    dT/d(dtheta) = M11 dtheta + M12 dq2 when rolling; in a sliding mode plus
    dT/d(dpsi) = I2 dpsi (rotating link and disk together leaves T unchanged).
    """
    m11, m12, _ = _mass(mode, q2, P)
    extra = float(P[P_I2]) * spin if Mode(mode).sliding else 0.0
    if mode in (Mode.STOPPER, Mode.STOPPER_SLIDING):
        return m11 * dtheta + extra
    return m11 * dtheta + m12 * dq2 + extra


def potential_energy(mode: int, theta: float, q2: float, P: np.ndarray) -> float:
    """Gravity potential V = g (m1 r_g1 sin theta + m2 p_y), J (0 in the horizontal plane)."""
    g = P[P_G]
    mode = Mode(int(mode)).rolling
    if mode == Mode.STOPPER:
        _, by, _, _, _ = stopper.ball_state(theta, 0.0, P)
    elif mode == Mode.FINGER_LINK:
        _, by, _, _, _ = finger_link.ball_state(theta, q2, 0.0, 0.0, P)
    elif mode == Mode.FINGERTIP:
        _, by, _, _, _ = fingertip.ball_state(theta, q2, 0.0, 0.0, P)
    else:
        by = 0.0
    return g * (P[P_M1] * P[P_RG1] * math.sin(theta) + P[P_M2] * by)


# ---------------------------------------------------------------------------
# joint friction (pitchbot.models.joint)
# ---------------------------------------------------------------------------
def _ddtheta(mode: int, y, tq: float, P: np.ndarray, sigma: float = 1.0) -> float:
    """ddtheta, rad/s^2, of a mode (FLIGHT: the link alone) at joint torque tq, N m."""
    mode = Mode(int(mode))
    if mode == Mode.STOPPER_SLIDING:
        return stopper_sliding.accelerations(y[0], y[2], tq, sigma, P)[0]
    if mode == Mode.FINGER_LINK_SLIDING:
        return finger_link_sliding.accelerations(y[0], y[1], y[2], y[3], tq, sigma, P)[0]
    if mode == Mode.FINGERTIP_SLIDING:
        return fingertip_sliding.accelerations(y[0], y[1], y[2], y[3], tq, sigma, P)[0]
    if mode == Mode.STOPPER:
        return stopper.acceleration(y[0], y[2], tq, P)
    if mode == Mode.FINGER_LINK:
        return finger_link.accelerations(y[0], y[1], y[2], y[3], tq, P)[0]
    if mode == Mode.FINGERTIP:
        return fingertip.accelerations(y[0], y[1], y[2], y[3], tq, P)[0]
    return free_link.acceleration(y[0], y[2], tq, P)


def _hold(mode: int, y, P: np.ndarray, sigma: float = 1.0) -> float:
    """Joint torque, N m, that keeps ddtheta = 0 (found by Brent's method, not the engine's formula)."""
    scale = 1.0 + abs(_ddtheta(mode, y, 0.0, P, sigma))
    lo, hi = -1.0, 1.0
    f = lambda x: _ddtheta(mode, y, x, P, sigma)  # noqa: E731
    for _ in range(60):
        if f(lo) * f(hi) <= 0.0:
            break
        lo, hi = 2.0 * lo, 2.0 * hi
    return brentq(f, lo, hi, xtol=1e-15 * scale, rtol=BRENT_RTOL)


def _joint_fn(mode: int, tau: Callable[[float], float], P: np.ndarray, jdir: float, sigma: float = 1.0):
    """Joint torque on the link tq(t, y), N m: the command less damping and Coulomb friction
    (jdir = +1 / -1 turning, 0 stuck: the holding torque)."""
    b = float(P[P_JDAMP])
    fc = float(P[P_JFRIC])
    if b == 0.0 and fc == 0.0:
        return lambda t, y: tau(t)
    if fc != 0.0 and jdir == 0.0:
        return lambda t, y: _hold(mode, y, P, sigma)
    return lambda t, y: tau(t) - b * y[2] - fc * jdir


def _joint_decide(
    mode: int, t: float, y, tau: Callable[[float], float], P: np.ndarray, sigma: float = 1.0
) -> float:
    """Joint state at dtheta = 0: 0 stuck, or the break-away direction +-1."""
    excess = tau(t) - _hold(mode, y, P, sigma)
    if abs(excess) <= float(P[P_JFRIC]):
        return 0.0
    return 1.0 if excess > 0.0 else -1.0


def _joint_state(mode: int, t: float, y, tau, P: np.ndarray, sigma: float = 1.0) -> float:
    """Joint state from the sign of dtheta, or the stick rule at dtheta = 0 (1 without friction)."""
    if float(P[P_JFRIC]) == 0.0:
        return 1.0
    if y[2] != 0.0:
        return 1.0 if y[2] > 0.0 else -1.0
    return _joint_decide(mode, t, y, tau, P, sigma)


def _past_breakaway(mode: int, t: float, y, tau, P: np.ndarray, sigma: float = 1.0) -> float:
    """The first time from t (a located break-away, either side of its root) where the stuck
    link's excess torque exceeds joint_friction: the state does not move while stuck."""
    hold = _hold(mode, y, P, sigma)
    fc = float(P[P_JFRIC])
    for _ in range(100_000):
        if abs(tau(t) - hold) > fc:
            break
        t = float(np.nextafter(t, math.inf))
    return t


def _stuck(f):
    def g(t, y):
        out = f(t, y)
        out[0] = 0.0
        out[2] = 0.0
        return out

    return g


# ---------------------------------------------------------------------------
# one mode
# ---------------------------------------------------------------------------
def _sliding_rhs(mode: int, tau: Callable[[float], float], P: np.ndarray, sigma: float, jdir: float = 1.0):
    """State derivative of y = (theta, q2, dtheta, dq2, dpsi, work, dissipated) while sliding."""
    mu_k = float(P[P_MU])
    jt = _joint_fn(mode, tau, P, jdir, sigma)
    if mode == Mode.FINGER_LINK_SLIDING:

        def f(t, y):
            tq = jt(t, y)
            a1, a2, a3, fn = finger_link_sliding.accelerations(y[0], y[1], y[2], y[3], tq, sigma, P)
            s = finger_link_sliding.slip(y[1], y[2], y[3], y[4], P)
            return [y[2], y[3], a1, a2, a3, tq * y[2], mu_k * sigma * fn * s]

    elif mode == Mode.FINGERTIP_SLIDING:

        def f(t, y):
            tq = jt(t, y)
            a1, a2, a3, fn = fingertip_sliding.accelerations(y[0], y[1], y[2], y[3], tq, sigma, P)
            s = fingertip_sliding.slip(y[1], y[2], y[3], y[4], P)
            return [y[2], y[3], a1, a2, a3, tq * y[2], mu_k * sigma * fn * s]

    else:

        def f(t, y):
            tq = jt(t, y)
            a1, a3, fn = stopper_sliding.accelerations(y[0], y[2], tq, sigma, P)
            s = stopper_sliding.slip(y[2], y[4], P)
            return [y[2], 0.0, a1, 0.0, a3, tq * y[2], mu_k * sigma * fn * s]

    return f


def _rhs(mode: int, tau: Callable[[float], float], P: np.ndarray, work: bool, sigma: float = 1.0,
         jdir: float = 1.0):
    """State derivative of y = (theta, q2, dtheta, dq2[, work]) in a mode (sliding: 7 entries).

    With joint friction and jdir = 0 the link is stuck: dtheta = ddtheta = 0.
    """
    f = _rhs_free(mode, tau, P, work, sigma, jdir)
    if float(P[P_JFRIC]) != 0.0 and jdir == 0.0:
        return _stuck(f)
    return f


def _rhs_free(mode: int, tau: Callable[[float], float], P: np.ndarray, work: bool, sigma: float, jdir: float):
    jt = _joint_fn(mode, tau, P, jdir, sigma)
    if Mode(mode).sliding:
        return _sliding_rhs(mode, tau, P, sigma, jdir)
    if mode == Mode.STOPPER:

        def f(t, y):
            tq = jt(t, y)
            dd = stopper.acceleration(y[0], y[2], tq, P)
            return [y[2], 0.0, dd, 0.0, tq * y[2]] if work else [y[2], 0.0, dd, 0.0]

    elif mode == Mode.FINGER_LINK or mode == Mode.FINGERTIP:
        acc = finger_link.accelerations if mode == Mode.FINGER_LINK else fingertip.accelerations

        def f(t, y):
            tq = jt(t, y)
            a1, a2 = acc(y[0], y[1], y[2], y[3], tq, P)
            return [y[2], y[3], a1, a2, tq * y[2]] if work else [y[2], y[3], a1, a2]

    else:

        def f(t, y):
            tq = jt(t, y)
            dd = free_link.acceleration(y[0], y[2], tq, P)
            return [y[2], 0.0, dd, 0.0, tq * y[2]] if work else [y[2], 0.0, dd, 0.0]

    return f


def _forces(mode: int, t: float, y, tau: Callable[[float], float], P: np.ndarray, sigma: float = 1.0,
            jdir: float = 1.0):
    """(normal, friction, stopper reaction) on the disk, N (sliding: friction -mu sigma f_n)."""
    tq = _joint_fn(mode, tau, P, jdir, sigma)(t, y)
    k = -float(P[P_MU]) * sigma
    stuck = float(P[P_JFRIC]) != 0.0 and jdir == 0.0  # ddtheta = 0 exactly (not the root's 1e-16)
    if mode == Mode.STOPPER_SLIDING:
        a1, _, fn = stopper_sliding.accelerations(y[0], y[2], tq, sigma, P)
        return fn, k * fn, stopper_sliding.reaction(y[0], y[2], a1, fn, sigma, P)
    if mode == Mode.FINGER_LINK_SLIDING:
        fn = finger_link_sliding.accelerations(y[0], y[1], y[2], y[3], tq, sigma, P)[3]
        return fn, k * fn, 0.0
    if mode == Mode.FINGERTIP_SLIDING:
        fn = fingertip_sliding.accelerations(y[0], y[1], y[2], y[3], tq, sigma, P)[3]
        return fn, k * fn, 0.0
    if mode == Mode.STOPPER:
        dd = 0.0 if stuck else stopper.acceleration(y[0], y[2], tq, P)
        return stopper.contact_forces(y[0], y[2], dd, P)
    if mode == Mode.FINGER_LINK:
        a1, a2 = finger_link.accelerations(y[0], y[1], y[2], y[3], tq, P)
        fn, ft = finger_link.contact_forces(y[0], y[1], y[2], y[3], 0.0 if stuck else a1, a2, P)
        return fn, ft, 0.0
    a1, a2 = fingertip.accelerations(y[0], y[1], y[2], y[3], tq, P)
    fn, ft = fingertip.contact_forces(y[0], y[1], y[2], y[3], 0.0 if stuck else a1, a2, P)
    return fn, ft, 0.0


def _forces_many(mode: int, ts: np.ndarray, ys: np.ndarray, tau: Callable[[float], float], P: np.ndarray,
                 sigma: float = 1.0, jdir: float = 1.0) -> np.ndarray:  # fmt: skip
    """:func:`_forces` at every sample (ts[j], ys[:, j]): (3, m) rows normal, friction, stopper reaction, N.

    The same model functions in the same order as :func:`_forces` (bit for bit), only one
    compiled loop over the samples instead of a Python call each: the dense guard samples
    (:func:`_interior_crossing`) and the peak friction ratio's (:func:`_peak_friction`) were
    most of a reference throw's time.
    """
    ts = np.asarray(ts, dtype=float)
    b = float(P[P_JDAMP])
    fc = float(P[P_JFRIC])
    many = getattr(tau, "many", None)
    if fc != 0.0 and jdir == 0.0:
        tq = np.array([_hold(mode, ys[:, j], P, sigma) for j in range(ts.size)])  # Brent's method a sample
    else:
        tq = many(ts) if many is not None else np.array([tau(float(t)) for t in ts])
        if b != 0.0 or fc != 0.0:
            tq = tq - b * ys[2] - fc * jdir
    stuck = fc != 0.0 and jdir == 0.0
    out = np.empty((3, ts.size))
    _forces_kernel(int(mode), np.ascontiguousarray(ys[:4]), tq, P, float(sigma), stuck, out)
    return out


@njit(cache=True, error_model="numpy")
def _forces_kernel(mode, ys, tq, P, sigma, stuck, out):
    """The body of :func:`_forces` for each column of ys (the state's first 4 rows) at joint torque tq[j]."""
    k = -P[P_MU] * sigma
    for j in range(ys.shape[1]):
        th = ys[0, j]
        q = ys[1, j]
        dth = ys[2, j]
        dq = ys[3, j]
        t_ = tq[j]
        fs = 0.0
        if mode == STOPPER_SLIDING:
            a1, _, fn = stopper_sliding.accelerations(th, dth, t_, sigma, P)
            ft = k * fn
            fs = stopper_sliding.reaction(th, dth, a1, fn, sigma, P)
        elif mode == FINGER_LINK_SLIDING:
            fn = finger_link_sliding.accelerations(th, q, dth, dq, t_, sigma, P)[3]
            ft = k * fn
        elif mode == FINGERTIP_SLIDING:
            fn = fingertip_sliding.accelerations(th, q, dth, dq, t_, sigma, P)[3]
            ft = k * fn
        elif mode == STOPPER:
            dd = 0.0 if stuck else stopper.acceleration(th, dth, t_, P)
            fn, ft, fs = stopper.contact_forces(th, dth, dd, P)
        elif mode == FINGER_LINK:
            a1, a2 = finger_link.accelerations(th, q, dth, dq, t_, P)
            fn, ft = finger_link.contact_forces(th, q, dth, dq, 0.0 if stuck else a1, a2, P)
        else:
            a1, a2 = fingertip.accelerations(th, q, dth, dq, t_, P)
            fn, ft = fingertip.contact_forces(th, q, dth, dq, 0.0 if stuck else a1, a2, P)
        out[0, j] = fn
        out[1, j] = ft
        out[2, j] = fs


def _solvable(mode: int, y, sigma: float, P: np.ndarray) -> bool:
    """Whether the sliding variant of a rolling mode has a solution with sign(s) = sigma."""
    if mode == Mode.STOPPER:
        return stopper_sliding.solvable(sigma, P) > 0.0
    if mode == Mode.FINGER_LINK:
        return finger_link_sliding.solvable(y[1], sigma, P) > 0.0
    return fingertip_sliding.solvable(y[1], sigma, P) > 0.0


@njit(cache=True, error_model="numpy")
def _solvable_many(mode, ys, ft, P):
    """:func:`_solvable` at each column of ys with sigma = -sign(ft[j]) (the slide friction would take)."""
    out = np.empty(ys.shape[1], dtype=np.bool_)
    for j in range(ys.shape[1]):
        sigma = -1.0 if ft[j] > 0.0 else 1.0
        if mode == STOPPER:
            out[j] = stopper_sliding.solvable(sigma, P) > 0.0
        elif mode == FINGER_LINK:
            out[j] = finger_link_sliding.solvable(ys[1, j], sigma, P) > 0.0
        else:
            out[j] = fingertip_sliding.solvable(ys[1, j], sigma, P) > 0.0
    return out


def slide_margin(mode: int, y, sigma: float, P: np.ndarray) -> float:
    """det of a sliding mode's friction-coupled equations over the rolling det [-] (0: Painleve)."""
    if mode == Mode.STOPPER_SLIDING:
        return stopper_sliding.solvable(sigma, P) / finger_link_sliding.mass_matrix(P[P_L0], P)[0]
    if mode == Mode.FINGER_LINK_SLIDING:
        m11, m12, m22 = finger_link_sliding.mass_matrix(y[1], P)
        return finger_link_sliding.solvable(y[1], sigma, P) / (m11 * m22 - m12 * m12)
    m11, m12, m22 = fingertip_sliding.mass_matrix(y[1], P)
    return fingertip_sliding.solvable(y[1], sigma, P) / (m11 * m22 - m12 * m12)


def slip_velocity(mode: int, y, P: np.ndarray) -> float:
    """Slip velocity s of the disk's contact point relative to the link in a sliding mode, m/s."""
    if mode == Mode.FINGER_LINK_SLIDING:
        return finger_link_sliding.slip(y[1], y[2], y[3], y[4], P)
    if mode == Mode.FINGERTIP_SLIDING:
        return fingertip_sliding.slip(y[1], y[2], y[3], y[4], P)
    if mode == Mode.STOPPER_SLIDING:
        return stopper_sliding.slip(y[2], y[4], P)
    return 0.0


def _guards(
    mode: int, tau: Callable[[float], float], P: np.ndarray, sigma: float = 1.0, jdir: float = 1.0
) -> list[Callable]:
    """Guard functions g(t, y) of a mode in the engine's order (event when < 0).

    With finite mu a fourth guard: in a rolling mode mu_static f_n - |f_t| (rolling
    needs more friction than it has), in a sliding one sigma s (the slip reaches zero).
    """
    L = float(P[P_L])
    l0 = float(P[P_L0])
    mu_s = float(P[P_MU_S])

    held = float(P[P_JFRIC]) != 0.0 and jdir == 0.0

    def force_guard(k: int):
        def g(t, y):
            value = _forces(mode, t, y, tau, P, sigma, jdir)[k]
            # a link held at rest (joint friction) can leave a force at exactly 0 (the unloaded disk
            # of the horizontal plane): scipy would take 0 -> 0 for a crossing; the engine's guard is < 0
            return 1e-300 if held and value == 0.0 else value

        def many(ts, ys):
            values = _forces_many(mode, ts, ys, tau, P, sigma, jdir)[k]
            if held:
                values[values == 0.0] = 1e-300
            return values

        g.many = many
        return g

    def friction_guard():
        def g(t, y):
            fn, ft, _ = _forces(mode, t, y, tau, P, 1.0, jdir)
            if not _solvable(mode, y, -1.0 if ft > 0.0 else 1.0, P):
                return 1.0  # Painleve: no sliding solution, the contact jams and rolls
            return mu_s * fn - abs(ft)

        def many(ts, ys):
            fn, ft, _ = _forces_many(mode, ts, ys, tau, P, 1.0, jdir)
            values = mu_s * fn - np.abs(ft)
            values[~_solvable_many(int(mode), np.ascontiguousarray(ys[:4]), ft, P)] = 1.0
            return values

        g.many = many
        return g

    def slip_guard():
        def g(t, y):
            # the slip counts as zero within SLIP_TOL (as the engine): a slide that starts
            # where rolling needs only just more than mu_static f_n grows from rounding
            # level, and a bare sign test would send it straight back to rolling (chatter)
            return sigma * slip_velocity(mode, y, P) + SLIP_TOL

        g.many = lambda ts, ys: np.array([g(float(ts[j]), ys[:, j]) for j in range(len(ts))])
        return g

    def painleve_guard():
        def g(t, y):
            return slide_margin(mode, y, sigma, P) - PAINLEVE_MARGIN

        g.many = lambda ts, ys: np.array([g(float(ts[j]), ys[:, j]) for j in range(len(ts))])
        return g

    def coord_guard(sign: float, offset: float):
        def g(t, y):
            return sign * y[1] + offset

        g.many = lambda ts, ys: sign * ys[1] + offset
        return g

    base = Mode(mode).rolling
    never = coord_guard(0.0, 1.0)
    if base == Mode.STOPPER:
        gs = [force_guard(0), force_guard(2), never]
    elif base == Mode.FINGER_LINK:
        gs = [force_guard(0), coord_guard(-1.0, L), coord_guard(1.0, -l0)]
    else:
        gs = [force_guard(0), coord_guard(1.0, 0.0), coord_guard(-1.0, HALF_PI)]
    if Mode(mode).sliding:
        gs.append(slip_guard())
    elif math.isfinite(float(P[P_MU])):
        gs.append(friction_guard())
    # the engine's numbering: event 4 the joint's stick / break-away, 5 the Painleve guard
    # (constant placeholders that never cross keep the indices where a guard is absent)
    if float(P[P_JFRIC]) != 0.0 or Mode(mode).sliding:
        if len(gs) == 3:
            gs.append(coord_guard(0.0, 1.0))
        joint = float(P[P_JFRIC]) != 0.0
        gs.append(joint_guard(mode, tau, P, sigma, jdir) if joint else coord_guard(0.0, 1.0))
    if Mode(mode).sliding:
        gs.append(painleve_guard())
    for g in gs:
        g.terminal = True
        g.direction = -1
    return gs


def joint_guard(mode: int, tau: Callable[[float], float], P: np.ndarray, sigma: float, jdir: float):
    """The joint's guard (index 4): jdir dtheta while turning (the link stops), else
    joint_friction - |tau - tau_hold| (the stuck link breaks away)."""
    fc = float(P[P_JFRIC])
    if jdir != 0.0:

        def g(t, y):
            return jdir * y[2]

        g.many = lambda ts, ys: jdir * ys[2]
    else:

        def g(t, y):
            return fc - abs(tau(t) - _hold(mode, y, P, sigma))

        g.many = lambda ts, ys: np.array([g(float(ts[j]), ys[:, j]) for j in range(len(ts))])
    g.terminal = True
    g.direction = -1
    return g


@dataclass
class ReferenceSegment:
    """One mode of a reference throw.

    Attributes
    ----------
    mode : Mode
    t0, t1 : float, s
        Entry and exit times.
    y0, y1 : (4,) or (5,) array
        State (theta, q2, dtheta, dq2[, work J]) at entry and exit.
    event : int
        Guard index that ended the segment (-1: t_end reached).
    solution : scipy OdeSolution or None
        Dense output over [t0, t1] (None for a zero-length segment).
    """

    mode: Mode
    t0: float
    t1: float
    y0: np.ndarray
    y1: np.ndarray
    event: int
    solution: object | None = field(default=None, repr=False)
    sigma: float = 1.0
    jdir: float = 1.0  # joint state in the segment: +-1 turning, 0 stuck (joint friction)

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """State at time(s) t in [t0, t1] from the dense output."""
        if self.solution is None:
            return self.y0.copy() if np.ndim(t) == 0 else np.repeat(self.y0[:, None], np.size(t), axis=1)
        return self.solution(t)


def integrate_mode_reference(
    mode: int,
    t0: float,
    y0: Sequence[float] | np.ndarray,
    t_stop: float,
    tau: Callable[[float], float],
    P: np.ndarray,
    rtol: float = 1e-11,
    atol: float = 1e-13,
    method: str = "DOP853",
    max_step: float = 0.02,
    work: bool = False,
    guard_dt: float = GUARD_DT,
    sigma: float = 1.0,
    jdir: float = 1.0,
) -> ReferenceSegment:
    """Integrate one contact mode from (t0, y0) until a guard fires or t_stop.

    Parameters
    ----------
    mode : Mode
        A contact mode (FLIGHT integrates the link alone, no guards).
    t0 : float, s
    y0 : (4,) float, or (7,) in a sliding mode
        (theta rad, q2 m or rad, dtheta rad/s, dq2 m/s or rad/s); a fifth entry (work, J)
        is added when ``work`` is true and y0 has four.  A sliding mode integrates
        (theta, q2, dtheta, dq2, dpsi rad/s, work J, dissipated J).
    t_stop : float, s
    tau : callable
        Scalar torque command tau(t), N m (:func:`reference_torque`).
    P : packed parameters (:func:`pitchbot.models.common.pack_params`)
    rtol, atol : float
        Tolerances of ``solve_ivp``.
    method : {"DOP853", "Radau"}
    max_step : float, s
        Largest step (so that no torque pulse is stepped over).
    work : bool
        Also integrate the work of the motor, integral of tau dtheta dt, J.
    guard_dt : float, s
        Guards are also sampled on the dense output this far apart, so that one
        dipping below zero and back inside a step is not missed (0: off).
    sigma : {1.0, -1.0}
        Sign of the slip velocity in a sliding mode.
    jdir : {1.0, -1.0, 0.0}
        Joint state with joint friction (:mod:`pitchbot.models.joint`): turning CCW, CW, or
        stuck; its guard is index 4 (FLIGHT too: the link alone stops or breaks away).

    Returns
    -------
    ReferenceSegment
        Its ``event`` is the index of the guard that fired (0 normal force,
        1 and 2 the mode's others, as :mod:`pitchbot.hybrid`), -1 at t_stop.
    """
    if method not in METHODS:
        raise ParameterError(f"method {method!r}; allowed: {', '.join(METHODS)}")
    y0 = np.array(y0, dtype=float)
    if work and y0.size == 4:
        y0 = np.append(y0, 0.0)
    mode = Mode(int(mode))
    fun = _rhs(mode, tau, P, work, sigma, jdir)
    if mode == Mode.FLIGHT:
        guards: list[Callable] = []
        if float(P[P_JFRIC]) != 0.0:
            never = _guards(Mode.STOPPER, tau, P)[2]
            guards = [never, never, never, never, joint_guard(mode, tau, P, sigma, jdir)]
    else:
        guards = _guards(mode, tau, P, sigma, jdir)
        # entry check: a guard already negative fires at once (not the slip of a
        # sliding mode, zero on entry by construction)
        for i, g in enumerate(guards):
            if mode.sliding and i == 3:
                continue
            if g(t0, y0) < 0.0:
                return ReferenceSegment(mode, t0, t0, y0, y0.copy(), i, None, sigma, jdir)
    if t0 >= t_stop:
        return ReferenceSegment(mode, t0, t0, y0, y0.copy(), -1, None)
    sol = solve_ivp(
        fun, (t0, t_stop), y0, method=method, rtol=rtol, atol=atol,
        dense_output=True, events=guards or None, max_step=max_step,
    )  # fmt: skip
    if sol.status < 0:
        raise RuntimeError(f"solve_ivp failed in mode {mode.label} at t={sol.t[-1]}: {sol.message}")
    if sol.status == 1:
        hits = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        t1, event = min(hits)
        y1 = np.asarray(sol.y_events[event][0], dtype=float)
    else:
        t1, event = float(sol.t[-1]), -1
        y1 = sol.y[:, -1].copy()
    if guards and guard_dt > 0.0:
        # solve_ivp sees a sign change only between step ends: look for a guard
        # that dips below zero and back inside a step on the dense output
        early = _interior_crossing(sol.sol, guards, t0, float(t1), guard_dt)
        if early is not None:
            t1, event = early
            y1 = sol.sol(t1)
    if event >= 0:
        t1, y1 = _past_root(sol.sol, guards[event], float(t1), y1, float(sol.t[-1]))
    return ReferenceSegment(mode, t0, float(t1), y0, y1, event, sol.sol)


def _past_root(dense, guard: Callable, t: float, y, t_max: float):
    """The first time at or after a located root where the guard is negative (and the state there).

    Scipy's and Brent's roots lie on either side of the zero (within ~1e-15 s); the
    next mode must start where the guard condition holds, as in the engine (which
    returns its bracket's negative end): a switch to sliding taken where rolling
    still needed less than mu_static f_n would slide against its own friction and
    come straight back (a stick-slip chatter of the root's side, not of the model).
    The time moves forward by at most ~1e-12 s.
    """
    if guard(t, y) < 0.0:
        return t, y
    dt = 4.0 * np.finfo(float).eps * max(1.0, abs(t))
    for _ in range(12):
        tn = min(t + dt, t_max)
        yn = dense(tn)
        if guard(tn, yn) < 0.0:
            return tn, yn
        if tn >= t_max:
            break
        dt *= 2.0
    return t, y  # a root the dense output cannot pass (a touching zero): keep scipy's


def _interior_crossing(dense, guards: list[Callable], t0: float, t1: float, dt: float):
    """Earliest (root, guard index) of a guard crossing below zero strictly inside (t0, t1).

    Samples every guard on the dense output no further apart than ``dt`` (s)
    and locates the first negative sample's crossing with Brent's method; None
    when no sample is negative.
    """
    n = max(2, math.ceil((t1 - t0) / dt))
    ts = np.linspace(t0, t1, n + 1)[1:-1]
    if ts.size == 0:
        return None
    ys = dense(ts)
    best = None
    for i, g in enumerate(guards):
        vals = g.many(ts, ys)
        neg = np.nonzero(vals < 0.0)[0]
        if neg.size == 0:
            continue
        j = int(neg[0])
        if best is not None and ts[j] >= best[0]:
            continue
        a = t0 if j == 0 else float(ts[j - 1])
        root = brentq(lambda t, g=g: g(t, dense(t)), a, float(ts[j]), xtol=1e-15, rtol=BRENT_RTOL)
        if best is None or root < best[0]:
            best = (root, i)
    return best


# ---------------------------------------------------------------------------
# re-contact
# ---------------------------------------------------------------------------
def _gap(theta: np.ndarray, bx: np.ndarray, by: np.ndarray, L: float, d: float, r: float) -> np.ndarray:
    """Disk-rim to link-rectangle distance, m (< 0: overlap depth), vectorised."""
    c = np.cos(theta)
    s = np.sin(theta)
    sb = bx * c + by * s
    wb = -bx * s + by * c
    hd = 0.5 * d
    dx = np.maximum.reduce([np.zeros_like(sb), sb - L, -sb])
    dw = np.maximum.reduce([np.zeros_like(wb), wb - hd, -hd - wb])
    outside = np.hypot(dx, dw) - r
    inside = -np.minimum.reduce([L - sb, sb, hd - wb, wb + hd]) - r
    return np.where((dx == 0.0) & (dw == 0.0), inside, outside)


def _last_in_reach(x0: float, y0: float, vx: float, vy: float, g: float, reach: float) -> float:
    """Largest s >= 0 with |p(s)| = reach, p(s) = p0 + v s - g s^2 / 2 y-hat.

    0 if none, inf if p stays within the reach (a disk at rest inside it).
    """
    h = 0.5 * g
    coeffs = [h * h, -2.0 * vy * h, vx * vx + vy * vy - 2.0 * y0 * h, 2.0 * (x0 * vx + y0 * vy)]
    coeffs.append(x0 * x0 + y0 * y0 - reach * reach)
    roots = np.roots(np.trim_zeros(np.array(coeffs), "f"))
    real = [z.real for z in roots if abs(z.imag) <= 1e-9 * max(1.0, abs(z))]
    pos = [s for s in real if s > 0.0]
    if not pos and x0 * x0 + y0 * y0 < reach * reach:
        return math.inf  # never leaves the reach (a disk left at rest)
    return max(pos) if pos else 0.0


def _free_link_motion(t_rel, theta, dtheta, jdir, t_stop, tau, P, rtol, atol, method):
    """The link alone from the release to t_stop as a callable sol(t) -> (theta, 0, dtheta, 0).

    With joint friction the motion is pieced together from segments between the joint's
    stick and break-away events (:func:`joint_guard`), each located by scipy.
    """
    y = np.array([theta, 0.0, dtheta, 0.0])
    if float(P[P_JFRIC]) == 0.0:
        return integrate_mode_reference(
            Mode.FLIGHT, t_rel, y, t_stop, tau, P, rtol=rtol, atol=atol, method=method
        ).solution
    if jdir == 0.0:
        jdir = _joint_decide(Mode.FLIGHT, t_rel, y, tau, P)
    pieces = []
    t = t_rel
    for _ in range(10_000):
        seg = integrate_mode_reference(
            Mode.FLIGHT, t, y, t_stop, tau, P, rtol=rtol, atol=atol, method=method, jdir=jdir
        )
        if seg.solution is not None and seg.t1 > t:
            pieces.append((t, seg.t1, seg.solution))
        y = np.array(seg.y1[:4], dtype=float)
        t = seg.t1
        if seg.event != 4 or t >= t_stop:
            break
        if jdir != 0.0:
            y[2] = 0.0
            jdir = _joint_decide(Mode.FLIGHT, t, y, tau, P)
        else:
            t = _past_breakaway(Mode.FLIGHT, t, y, tau, P)
            jdir = 1.0 if tau(t) - _hold(Mode.FLIGHT, y, P) > 0.0 else -1.0
    y_last = y.copy()
    starts = np.array([a for a, _, _ in pieces])

    def sol(ts):
        ts_arr = np.atleast_1d(np.asarray(ts, dtype=float))
        out = np.repeat(y_last[:, None], ts_arr.size, axis=1)
        if pieces:
            k = np.clip(np.searchsorted(starts, ts_arr, side="right") - 1, 0, len(pieces) - 1)
            for i in np.unique(k):
                a, b, f = pieces[i]
                m = (k == i) & (ts_arr <= b)
                if np.any(m):
                    out[:, m] = f(ts_arr[m])
        return out[:, 0] if np.ndim(ts) == 0 else out

    return sol


def _recontact(
    t_rel: float,
    theta: float,
    dtheta: float,
    ball: tuple[float, float, float, float],
    tau: Callable[[float], float],
    P: np.ndarray,
    params: RobotParams,
    plane: str,
    tol: float,
    rtol: float,
    atol: float,
    method: str,
    jdir: float = 1.0,
) -> tuple[bool, float | None, float, np.ndarray | None, bool]:
    """(hit?, its time s or None, smallest gap m after separation, link state there, early?).

    Any penetration deeper than ``tol`` counts, also one that begins at the
    release; ``early`` is true when it comes before the gap ever exceeded
    ``tol`` (the disk never separated).  The link state (theta, -, dtheta, -)
    is that of the dense output at the located hit (None without one).
    """
    bx, by, bvx, bvy = ball
    g = params.gravity(plane)
    L, d, r = params.L, params.d, params.r
    reach = math.hypot(L, 0.5 * d) + r
    s_last = _last_in_reach(bx, by, bvx, bvy, g, reach)
    t_stop = min(params.t_end, t_rel + s_last * (1.0 + 1e-9) + 1e-12)
    if t_stop <= t_rel:
        return False, None, math.inf, None, False
    sol = _free_link_motion(t_rel, theta, dtheta, jdir, t_stop, tau, P, max(rtol, 1e-12), atol, method)
    # sample spacing from the fastest relative motion over the solver's points
    ts_solver = np.linspace(t_rel, t_stop, 64)
    w_max = float(np.max(np.abs(sol(ts_solver)[2])))
    v_max = math.hypot(bvx, bvy) + g * (t_stop - t_rel)
    speed = 1.5 * (w_max * reach + v_max) + 1e-9
    n = int(min(2_000_000, max(16, math.ceil((t_stop - t_rel) * speed / RECONTACT_DS))))
    ts = np.linspace(t_rel, t_stop, n + 1)

    def gap_at(t):
        s = t - t_rel
        th = sol(t)[0]
        return _gap(th, bx + bvx * s, by + bvy * s - 0.5 * g * s * s, L, d, r)

    gaps = gap_at(ts)

    def gap1(t):
        return float(gap_at(np.array([t]))[0])

    # any penetration counts, also one that starts at the release (a disk that
    # never separates): the first sample deeper than tol, refined by Brent
    deep = np.nonzero(gaps < -tol)[0]
    t_first = None
    if deep.size:
        j = int(deep[0])
        t_first = brentq(lambda t: gap1(t) + tol, ts[j - 1], ts[j], xtol=1e-15)
    sep = np.nonzero(gaps > tol)[0]
    if sep.size == 0 or (t_first is not None and ts[sep[0]] > t_first):
        if t_first is not None:  # the disk never got free: no separation
            return True, float(t_first), math.inf, sol(t_first), True
        return False, None, math.inf, None, False
    k0 = int(sep[0])
    after = gaps[k0:]
    first = np.nonzero(after < -tol)[0]
    if first.size:
        # the disk flies on through the link after a hit: look only at the first
        # penetration, up to where the gap comes back above -tol
        back = np.nonzero(after[first[0] :] >= -tol)[0]
        after = after[: first[0] + (int(back[0]) if back.size else after.size - first[0])]

    # deepest approach after separation, refined between the neighbouring samples
    k = k0 + int(np.argmin(after))
    lo, hi = ts[max(k - 1, k0)], ts[min(k + 1, n)]
    gmin, t_min = float(after.min()), float(ts[k])
    if hi > lo:
        res = minimize_scalar(gap1, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
        if res.fun < gmin:
            gmin, t_min = float(res.fun), float(res.x)
    if t_first is not None:
        return True, float(t_first), gmin, sol(t_first), False
    if gmin < -tol:  # the refined minimum dips below -tol between two samples
        t_hit = brentq(lambda t: gap1(t) + tol, float(ts[max(k - 1, k0)]), t_min, xtol=1e-15)
        return True, float(t_hit), gmin, sol(t_hit), False
    return False, None, gmin, None, False


# ---------------------------------------------------------------------------
# separation and impact
# ---------------------------------------------------------------------------
def separation_acceleration_fd(
    mode: int,
    t: float,
    y,
    tau: Callable[[float], float],
    P: np.ndarray,
    params: RobotParams,
    plane: str,
    dt: float = 1e-4,
    jdir: float = 1.0,
) -> float:
    """Second derivative of the link-disk gap, m/s^2, once the disk and the link move freely.

    Independent of the engine's closed form: both bodies are moved on by their
    free second-order Taylor motion (the disk by gravity alone, the link by
    :func:`pitchbot.models.free_link.acceleration`) and the gap to the link
    rectangle is measured (:func:`_gap`); gap(s) = a s^2 + b s^3 + c s^4 + ...,
    and Richardson's (8 G(dt) - 6 G(2 dt) + G(4 dt)) / 3 with G(s) = gap(s) / s^2
    gives a = gap''/2.
    A value <= 0 means the freed link moves into the disk: no separation.
    """
    bx, by, bvx, bvy, _ = _ball(mode, y, P)
    g = params.gravity(plane)
    th, dth = float(y[0]), float(y[2])
    tq = tau(t)
    if float(P[P_JDAMP]) != 0.0 or float(P[P_JFRIC]) != 0.0:
        # the freed link's own joint torque (a link stuck in contact may break away)
        if float(P[P_JFRIC]) != 0.0 and jdir == 0.0:
            jdir = _joint_decide(Mode.FLIGHT, t, y, tau, P)
        tq = tq - float(P[P_JDAMP]) * dth - float(P[P_JFRIC]) * jdir
        acc = 0.0 if (float(P[P_JFRIC]) != 0.0 and jdir == 0.0) else free_link.acceleration(th, dth, tq, P)
    else:
        acc = free_link.acceleration(th, dth, tq, P)

    def gap(s: float) -> float:
        ths = th + dth * s + 0.5 * acc * s * s
        px = bx + bvx * s
        py = by + bvy * s - 0.5 * g * s * s
        return float(_gap(np.array([ths]), np.array([px]), np.array([py]), params.L, params.d, params.r)[0])

    g0 = gap(0.0)  # ~0: the contact touches

    def G(s: float) -> float:
        return (gap(s) - g0) / (s * s)

    return 2.0 * (8.0 * G(dt) - 6.0 * G(2.0 * dt) + G(4.0 * dt)) / 3.0


def reference_impact(theta: float, dtheta: float, disk, P: np.ndarray, params: RobotParams):
    """Plastic re-contact of the free disk with the link, Coulomb friction: (mode, state) or None.

    Written apart from the engine's :func:`pitchbot.engine.core.impact`: the
    contact point is the nearest point of the link rectangle to the disk
    centre (the +n face with l0 <= l <= L: finger-link; the tip corner with
    0 <= phi <= pi/2: fingertip; anything else: None); the velocity map G of
    the mode (link rate, disk velocity, disk spin per unit generalised
    velocity) is read from the models' ``ball_state`` (linear in the rates),
    and the sticking rates solve (G^T M G) qd = G^T M V with M = diag(link
    inertia about the joint, m2, m2, I2) and V the velocities before the impact.

    With a finite ``mu`` the impulse the sticking impact needs, M (V+ - V), is
    split by least squares into its normal and tangential parts at the contact
    point (J_n, J_t); if |J_t| > mu_static J_n the tangent cannot stick: the
    impulse is J_n (n + mu sign(J_t) t) with J_n from the plastic normal
    condition alone (the contact point's normal relative velocity zero after),
    and the disk goes on sliding, in the sliding variant of the mode with its
    own spin.  The state returned is (theta, q2, dtheta, dq2), plus the disk's
    spin dpsi rad/s (CCW) in a sliding mode.
    """
    bx, by, bvx, bvy, spin = disk
    L, d = params.L, params.d
    e = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-math.sin(theta), math.cos(theta)])
    p = np.array([bx, by])
    sb, wb = float(p @ e), float(p @ n)
    if params.l0 <= sb <= L and wb > 0.0:
        mode, q = Mode.FINGER_LINK, sb
        state = finger_link.ball_state
        normal = n
        contact = sb * e + 0.5 * d * n
    elif sb > L:
        q = math.atan2(wb - 0.5 * d, sb - L)
        if not 0.0 <= q <= HALF_PI:
            return None
        mode = Mode.FINGERTIP
        state = fingertip.ball_state
        normal = math.cos(q) * e + math.sin(q) * n
        contact = L * e + 0.5 * d * n
    else:
        return None
    cols = []
    for rates in ((1.0, 0.0), (0.0, 1.0)):
        _, _, vx, vy, om = state(theta, q, rates[0], rates[1], P)
        cols.append([rates[0], vx, vy, om])
    G = np.array(cols).T
    inertia = params.I1_value + params.m1 * params.r_g1**2
    M = np.diag([inertia, params.m2, params.m2, params.I2_value])
    V = np.array([dtheta, bvx, bvy, spin])
    qd = np.linalg.solve(G.T @ M @ G, G.T @ M @ V)
    if math.isinf(params.mu):
        return mode, np.array([theta, q, qd[0], qd[1]])
    # generalised impulse of a unit force f on the disk at the contact point (and -f on
    # the link there): (link: -(c x f), disk centre: f, disk spin: (c - p) x f)
    tangent = np.array([-normal[1], normal[0]])

    def cross(a, b) -> float:
        return float(a[0] * b[1] - a[1] * b[0])

    lever = -params.r * normal  # the contact point from the disk's centre, once on the surface

    def impulse(f):
        return np.array([-cross(contact, f), f[0], f[1], cross(lever, f)])

    Qn, Qt = impulse(normal), impulse(tangent)
    need = M @ (G @ qd - V)
    (jn, jt), *_ = np.linalg.lstsq(np.column_stack([Qn, Qt]), need, rcond=None)
    if jn <= 0.0 or abs(jt) <= params.mu_static_value * jn:
        return mode, np.array([theta, q, qd[0], qd[1]])
    # Coulomb bound: the normal relative velocity of the contact point is zero after
    Q = Qn + params.mu * math.copysign(1.0, jt) * Qt
    row = np.array([-cross(contact, normal), normal[0], normal[1], 0.0])  # normal rel. velocity . V
    Minv = 1.0 / np.diag(M)
    jn_s = -float(row @ V) / float(row @ (Minv * Q))
    Vp = V + jn_s * Minv * Q
    dth, vd = float(Vp[0]), Vp[1:3]
    if mode == Mode.FINGER_LINK:
        dq = float(vd @ e) + (params.r + 0.5 * d) * dth  # p = l e + (r + d/2) n
    else:
        u_perp = np.array([-math.sin(theta + q), math.cos(theta + q)])
        v_corner = dth * (L * n - 0.5 * d * e)
        dq = float((vd - v_corner) @ u_perp) / params.r - dth
    smode = SLIDING_OF_MODE[mode]
    y = np.array([theta, q, dth, dq, float(Vp[3])])
    s = slip_velocity(smode, y, P)
    sig = 1.0 if s >= 0.0 else -1.0
    if s == 0.0 or not _solvable(mode, y, sig, P):
        return mode, np.array([theta, q, qd[0], qd[1]])  # Painleve: the contact jams, it sticks
    return smode, y


# ---------------------------------------------------------------------------
# a throw
# ---------------------------------------------------------------------------
@dataclass
class ReferenceResult(ThrowResult):
    """A :class:`~pitchbot.simulate.ThrowResult` with the reference's extra detail.

    Attributes
    ----------
    segments : list of ReferenceSegment
        One per entry of ``modes`` (dense output of each).
    separation_acc : float, m/s^2
        Gap acceleration of the freed disk and link at the last candidate release
        (:func:`separation_acceleration_fd`; NaN without one).
    min_gap : float, m
        Smallest link-disk gap after the disk first separated by more than
        ``recontact_tol``: over the whole checked window, or, after a re-contact, the
        depth of its first penetration (inf if never separated or not checked).
    """

    segments: list[ReferenceSegment] = field(default_factory=list, repr=False)
    min_gap: float = math.inf
    separation_acc: float = math.nan


def _peak_friction(segments: list[ReferenceSegment], tau, P, floor: float = FRICTION_FLOOR) -> float:
    fmax = 0.0
    peak = 0.0
    for seg in segments:
        if seg.solution is None:
            continue  # left at once on entry: no contact to hold (as the engine)
        else:
            ts = np.linspace(seg.t0, seg.t1, FRICTION_SAMPLES + 1)
            ys = seg.solution(ts)
            ys[:, 0] = seg.y0
            ys[:, -1] = seg.y1
        fn, ft, _ = _forces_many(seg.mode, ts, ys, tau, P, seg.sigma)
        fmax, peak = _peak_scan(fn, ft, floor, fmax, peak)
    return peak


@njit(cache=True, error_model="numpy")
def _peak_scan(fn, ft, floor, fmax, peak):
    """Running peak normal force (N) and friction ratio over samples of (f_n, f_t), N, in order."""
    for j in range(fn.size):
        if fn[j] > fmax:
            fmax = fn[j]
        if fn[j] > 0.0 and fn[j] >= floor * fmax:
            peak = max(peak, abs(ft[j]) / fn[j])
    return fmax, peak


def simulate_reference(
    weights: Sequence[float] | np.ndarray,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    rtol: float = 1e-11,
    atol: float = 1e-13,
    *,
    method: str = "DOP853",
    max_step: float = 0.02,
    recontact: bool = True,
    recontact_tol: float = 1e-6,
    work: bool = False,
    on_recontact: str = "continue",
) -> ReferenceResult:
    """Simulate one throw with scipy's ``solve_ivp`` (slow, for checking the fast engine).

    Parameters
    ----------
    weights : (n_weights,) float
        RBF weights W.
    params : RobotParams, optional
        Robot (default: the built-in robot).
    plane : {"horizontal", "vertical"}
    rtol, atol : float
        ``solve_ivp`` tolerances (atol in state units: rad, m, rad/s, m/s).
    method : {"DOP853", "Radau"}
    max_step : float, s
        Largest step.
    recontact : bool
        Run the post-release re-contact check.
    recontact_tol : float, m
        Penetration that counts as re-contact.
    work : bool
        Integrate the motor's work as a fifth state (segments' y[4], J).
    on_recontact : {"continue", "flag"}
        As :class:`pitchbot.simulate.EngineOptions`: go on through a re-contact
        (and a candidate release where the disk does not separate) by a plastic
        impact, or only flag it (a disk that does not separate then ends the
        throw as ``NO_CLEAN_RELEASE``).  Continuing runs the re-contact check
        whatever ``recontact`` says.

    Returns
    -------
    ReferenceResult
        Same fields as :func:`pitchbot.simulate` (no trajectory), plus the
        dense output of every mode segment.
    """
    params = params or RobotParams()
    check_plane(plane)
    w = check_weights(weights, params.n_weights)
    if w.ndim != 1:
        raise ParameterError(f"simulate_reference takes one weight vector, got shape {w.shape}; allowed: 1-D")
    if on_recontact not in ("continue", "flag"):
        raise ParameterError(f"on_recontact = {on_recontact!r}; allowed: continue, flag")
    P = pack_params(params, plane)
    tau = reference_torque(w, params, plane)
    t_end = params.t_end
    # the full state (theta, q2, dtheta, dq2, dpsi, work, dissipated); a rolling mode
    # integrates the first four (and the work when asked), a sliding one all seven
    full = np.array([params.theta0, params.l0, 0.0, 0.0, 0.0, 0.0, 0.0])
    t = 0.0
    mode = Mode.STOPPER
    sigma = 1.0
    modes: list[tuple[Mode, float]] = [(mode, 0.0)]
    segments: list[ReferenceSegment] = []
    status = Status.NO_RELEASE
    released = False
    lost = 0.0
    slide_time = 0.0
    slide_start = None
    v0 = potential_energy(mode, full[0], full[1], P)

    def kinetic(m: Mode, z) -> float:
        return kinetic_energy(m, z[1], z[2], z[3], P, z[4])

    impacts = 0
    not_separated = 0
    go_on = on_recontact == "continue"
    hit, t_hit, min_gap = False, None, math.inf
    t_first_hit = None
    ball = None
    sep_acc = math.nan
    joint_friction = float(P[P_JFRIC]) != 0.0
    jdir = _joint_state(mode, 0.0, full, tau, P)  # at rest: stuck until the command beats the friction
    n_joint = 0
    while True:
        if mode.sliding:
            y_in = full.copy()
        else:
            y_in = np.append(full[:4], full[5]) if work else full[:4].copy()
        seg = integrate_mode_reference(
            mode, t, y_in, t_end, tau, P, rtol, atol, method, max_step, work and not mode.sliding,
            sigma=sigma, jdir=jdir,
        )  # fmt: skip
        seg.sigma = sigma
        seg.jdir = jdir
        segments.append(seg)
        if mode.sliding:
            slide_time += seg.t1 - t
        t = seg.t1
        if mode.sliding:
            full[:] = seg.y1
        else:
            full[:4] = seg.y1[:4]
            if work:
                full[5] = seg.y1[4]
        if seg.event == -1:
            status = Status.NO_RELEASE
            break
        if seg.event == 4:
            # joint friction: the link stopped (dtheta = 0), or the stuck link breaks away
            n_joint += 1
            if n_joint > 10_000:
                status = Status.CHATTER
                break
            if jdir != 0.0:
                full[2] = 0.0
                jdir = _joint_decide(mode, t, full, tau, P, sigma)
            else:
                t = _past_breakaway(mode, t, full, tau, P, sigma)
                jdir = 1.0 if tau(t) - _hold(mode, full, P, sigma) > 0.0 else -1.0
            continue
        if seg.event == 5:
            status = Status.PAINLEVE  # the slide's equations are losing their solution
            break
        if seg.event == 0:
            # candidate release: a release only if the freed disk and link separate
            ball = _ball(mode, full, P)
            t_rel, y_rel, mode_rel = t, full.copy(), mode
            sep_acc = separation_acceleration_fd(mode, t, full, tau, P, params, plane, jdir=jdir)
            at_rest = mode.rolling == Mode.STOPPER and (
                t == 0.0 or (joint_friction and full[2] == 0.0 and ball[2] == 0.0 and ball[3] == 0.0)
            )
            hit, t_hit, min_gap, link, early = False, None, math.inf, None, False
            if recontact or sep_acc <= 0.0:
                # the look-ahead: a penetration before the gap opens = no separation
                hit, t_hit, min_gap, link, early = _recontact(
                    t, float(full[0]), float(full[2]), ball[:4], tau, P, params, plane,
                    recontact_tol, rtol, atol, method, jdir,
                )  # fmt: skip
            if early:
                not_separated += 1
            elif hit and not recontact:
                hit, t_hit = False, None
            if hit and t_first_hit is None:
                t_first_hit = t_hit
            if not hit or (not go_on and not early):
                released = True
                status = Status.LEFT_AT_REST if at_rest else RELEASE_STATUS_OF_MODE[mode]
                break
            if not go_on:
                status = Status.NO_CLEAN_RELEASE  # the disk never got free
                break
            g = params.gravity(plane)
            sh = t_hit - t
            bx, by, bvx, bvy, spin = ball
            disk = (bx + bvx * sh, by + bvy * sh - 0.5 * g * sh * sh, bvx, bvy - g * sh, spin)
            new = reference_impact(float(link[0]), float(link[2]), disk, P, params)
            # energy: the link alone under the motor up to the hit (no loss), then the impact's
            e_rel = kinetic(mode, full) + potential_energy(mode, full[0], full[1], P)
            inertia = params.I1_value + params.m1 * params.r_g1**2
            e_hit = (
                0.5 * inertia * float(link[2]) ** 2 + 0.5 * params.m2 * (disk[2] ** 2 + disk[3] ** 2)
                + 0.5 * params.I2_value * spin**2
                + g * (params.m1 * params.r_g1 * math.sin(float(link[0])) + params.m2 * disk[1])
            )  # fmt: skip
            t = float(t_hit)
            if new is None:
                status = Status.NO_CLEAN_RELEASE
                break
            if len(modes) + 2 > MAX_SEGMENTS:
                status = Status.CHATTER
                break
            impacts += 1
            hit, t_hit, min_gap = False, None, math.inf
            modes.append((Mode.FLIGHT, t_rel))
            full[5] += e_hit - e_rel
            mode = new[0]
            full[:4] = new[1][:4]
            if mode.sliding:
                # Coulomb impact: the tangent could not stick, the disk slides on
                full[4] = new[1][4]
                sigma = 1.0 if slip_velocity(mode, full, P) > 0.0 else -1.0
                if slide_start is None:
                    slide_start = float(t)
            lost += e_hit - kinetic(mode, full) - potential_energy(mode, full[0], full[1], P)
            modes.append((mode, t))
            jdir = _joint_state(mode, t, full, tau, P, sigma)
            continue
        base = mode.rolling
        t_before = kinetic(mode, full)
        if seg.event == 3 and not mode.sliding:
            # rolling needs more friction than mu_static f_n: slide, the kinetic
            # friction pushing the way the rolling friction did
            _, ft, _ = _forces(mode, t, full, tau, P)
            full[4] = _rolling_spin(mode, full, P)
            sigma = -1.0 if ft > 0.0 else 1.0
            new_mode = SLIDING_OF_MODE[mode]
        elif seg.event == 3:
            new_mode = base  # the slip reached zero: roll (the entry check may send it back)
        elif base == Mode.STOPPER:
            new_mode = Mode.FINGER_LINK_SLIDING if mode.sliding else Mode.FINGER_LINK
            full[1] = params.l0
            full[3] = 0.0
        elif base == Mode.FINGER_LINK:
            if seg.event == 1:
                dl = full[3]
                full[1] = HALF_PI
                full[3] = -dl / params.r
                if mode.sliding:
                    new_mode = Mode.FINGERTIP_SLIDING
                    sigma = -sigma  # the tip's tangent u_perp is -e at the corner
                    if slide_margin(new_mode, full, sigma, P) < PAINLEVE_MARGIN:
                        status = Status.PAINLEVE  # the slip cannot go on round the tip
                        break
                else:
                    new_mode = Mode.FINGERTIP
            elif params.sliding:
                # plastic stopper impact, finite friction: no face impulse, spin kept
                if not mode.sliding:
                    full[4] = _rolling_spin(mode, full, P)
                p_link = joint_momentum(Mode.FINGER_LINK_SLIDING, full[1], full[2], full[3], P, 0.0)
                m11s, _, _ = finger_link_sliding.mass_matrix(params.l0, P)
                full[2] = p_link / m11s
                full[1] = params.l0
                full[3] = 0.0
                s_new = stopper_sliding.slip(full[2], full[4], P)
                sigma = 1.0 if s_new >= 0.0 else -1.0
                if s_new != 0.0 and _solvable(Mode.STOPPER, full, sigma, P):
                    new_mode = Mode.STOPPER_SLIDING
                else:
                    # the face's friction impulse stops the slip (Painleve, or none to stop):
                    # angular momentum about the joint kept, the disk rolls with the link
                    total = joint_momentum(Mode.STOPPER_SLIDING, full[1], full[2], full[3], P, full[4])
                    full[2] = total / finger_link.mass_matrix(params.l0, P)[0]
                    new_mode = Mode.STOPPER
            else:
                new_mode = Mode.STOPPER
                p = joint_momentum(Mode.FINGER_LINK, full[1], full[2], full[3], P)
                m11s, _, _ = finger_link.mass_matrix(params.l0, P)
                full[2] = p / m11s
                full[1] = params.l0
                full[3] = 0.0
        else:
            status = Status.WRAPPED if seg.event == 1 else Status.ROLLED_BACK
            break
        if base == Mode.FINGER_LINK and seg.event == 2:
            lost += t_before - kinetic(new_mode, full)  # plastic impact on the stopper
        if len(modes) >= MAX_SEGMENTS:
            status = Status.CHATTER
            break
        if new_mode.sliding and slide_start is None:
            slide_start = float(t)
        mode = new_mode
        modes.append((mode, t))
        if joint_friction:
            jdir = _joint_state(mode, t, full, tau, P, sigma)
    release = None
    if released and status != Status.LEFT_AT_REST:
        bx, by, bvx, bvy, spin = ball
        v, d, om = release_values(np.float64(bvx), np.float64(bvy), np.float64(spin))
        release = Release(
            t=float(t_rel), v=float(v), direction_deg=float(d), omega_deg_s=float(om),
            position=(float(bx), float(by)), velocity=(float(bvx), float(bvy)), mode=mode_rel,
            link_angle=float(y_rel[0]), link_rate=float(y_rel[2]),
        )  # fmt: skip
    if impacts or not_separated:
        # the throw's re-contact flag: the link met the disk after some candidate release
        hit, t_hit = True, t_first_hit
    energy = None
    if work:
        energy = EnergyAccount(
            work=float(full[5]), kinetic_release=float(kinetic(mode, full)),
            potential_change=float(potential_energy(mode, full[0], full[1], P) - v0),
            dissipated=float(full[6] + lost), impact_loss=float(lost),
        )  # fmt: skip
    peak = _peak_friction(segments, tau, P)
    return ReferenceResult(
        weights=np.array(w, dtype=float),
        plane=plane,
        status=status,
        modes=modes,
        release=release,
        peak_friction_ratio=float(peak),
        slip=slipped(-1.0 if slide_start is None else slide_start, t, int(status), params),
        recontact=bool(hit),
        recontact_time=t_hit,
        end_time=float(t_rel if release is not None else t),
        params=params,
        segments=segments,
        min_gap=float(min_gap),
        impacts=impacts,
        not_separated=not_separated,
        separation_acc=float(sep_acc),
        energy=energy,
        slide_time=float(slide_time),
        slide_start=slide_start,
    )


def _rolling_spin(mode: Mode, y, P: np.ndarray) -> float:
    """The spin (CCW, rad/s) of the disk rolling in ``mode``."""
    return _ball(mode, y, P)[4]


def _ball(mode: Mode, y, P: np.ndarray) -> tuple[float, float, float, float, float]:
    """Disk centre, velocity and CCW spin in a contact mode (sliding: the spin is y[4])."""
    return tuple(float(x) for x in _ball_raw(mode, y, P))


def _ball_raw(mode: Mode, y, P: np.ndarray):
    if mode == Mode.STOPPER:
        return stopper.ball_state(y[0], y[2], P)
    if mode == Mode.FINGER_LINK:
        return finger_link.ball_state(y[0], y[1], y[2], y[3], P)
    if mode == Mode.FINGERTIP:
        return fingertip.ball_state(y[0], y[1], y[2], y[3], P)
    if mode == Mode.STOPPER_SLIDING:
        return stopper_sliding.ball_state(y[0], y[2], y[4], P)
    if mode == Mode.FINGER_LINK_SLIDING:
        return finger_link_sliding.ball_state(y[0], y[1], y[2], y[3], y[4], P)
    return fingertip_sliding.ball_state(y[0], y[1], y[2], y[3], y[4], P)


# ---------------------------------------------------------------------------
# many throws
# ---------------------------------------------------------------------------
def _summary_row(args) -> dict:
    w, params, plane, kw = args
    res = simulate_reference(w, params, plane, **kw)
    rel = res.release
    nan = math.nan
    return {
        "status": int(res.status),
        "modes": [int(m) for m, _ in res.modes],
        "mode_times": [t for _, t in res.modes],
        "t_release": res.end_time,
        "v": rel.v if rel else nan,
        "direction_deg": rel.direction_deg if rel else nan,
        "omega_deg_s": rel.omega_deg_s if rel else nan,
        "x": rel.position[0] if rel else nan,
        "y": rel.position[1] if rel else nan,
        "recontact": res.recontact,
        "impacts": res.impacts,
        "not_separated": res.not_separated,
        "min_gap": res.min_gap,
        "peak_friction_ratio": res.peak_friction_ratio,
        "slide_time": res.slide_time,
        "slide_start": -1.0 if res.slide_start is None else res.slide_start,
        "work": res.energy.work if res.energy else nan,
        "kinetic_release": res.energy.kinetic_release if res.energy else nan,
        "potential_change": res.energy.potential_change if res.energy else nan,
        "dissipated": res.energy.dissipated if res.energy else nan,
    }


def reference_batch(
    weights: np.ndarray,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    processes: int = 1,
    **kwargs,
) -> dict[str, np.ndarray]:
    """Run :func:`simulate_reference` over the rows of ``weights``, in worker processes.

    Parameters
    ----------
    weights : (N, n_weights) float
    params, plane : as in :func:`simulate_reference`
    processes : int
        Worker processes (1: run in this process).
    **kwargs
        Passed to :func:`simulate_reference`.

    Returns
    -------
    dict of arrays
        ``status`` (N,) int, ``modes`` (N, MAX_SEGMENTS) int (-1 unused),
        ``mode_times`` (N, MAX_SEGMENTS) s, ``t_release`` s, ``v`` m/s,
        ``direction_deg`` deg, ``omega_deg_s`` deg/s clockwise, ``x``, ``y`` m,
        ``recontact`` bool, ``impacts``, ``not_separated`` int, ``min_gap`` m,
        ``peak_friction_ratio``, ``slide_time`` s, ``slide_start`` s (-1: never slid), and
        with ``work=True`` the energy account ``work``, ``kinetic_release``,
        ``potential_change``, ``dissipated`` J (else NaN).
    """
    params = params or RobotParams()
    check_plane(plane)
    W = np.atleast_2d(check_weights(np.atleast_2d(weights), params.n_weights))
    if int(processes) < 1:
        raise ParameterError(f"processes = {processes!r}; allowed: an integer >= 1")
    jobs = [(W[i], params, plane, kwargs) for i in range(W.shape[0])]
    if processes == 1 or len(jobs) <= 1:
        rows = [_summary_row(j) for j in jobs]
    else:
        import multiprocessing as mp

        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
        with ctx.Pool(int(processes)) as pool:
            rows = pool.map(_summary_row, jobs, chunksize=max(1, len(jobs) // (8 * int(processes))))
    n = len(rows)
    out: dict[str, np.ndarray] = {}
    for key in ("status",):
        out[key] = np.array([r[key] for r in rows], dtype=np.int64)
    for key in (
        "t_release", "v", "direction_deg", "omega_deg_s", "x", "y", "min_gap", "peak_friction_ratio",
        "slide_time", "slide_start", "work", "kinetic_release", "potential_change", "dissipated",
    ):  # fmt: skip
        out[key] = np.array([r[key] for r in rows], dtype=float)
    out["recontact"] = np.array([r["recontact"] for r in rows], dtype=bool)
    out["impacts"] = np.array([r["impacts"] for r in rows], dtype=np.int64)
    out["not_separated"] = np.array([r["not_separated"] for r in rows], dtype=np.int64)
    modes = np.full((n, MAX_SEGMENTS), -1, dtype=np.int64)
    times = np.zeros((n, MAX_SEGMENTS))
    for i, r in enumerate(rows):
        modes[i, : len(r["modes"])] = r["modes"]
        times[i, : len(r["mode_times"])] = r["mode_times"]
    out["modes"] = modes
    out["mode_times"] = times
    return out
