"""The fast engine: a compiled hybrid integrator for one throw, and its batch driver.

Integration is the Dormand-Prince 8(5,3) method (the method of scipy's
``DOP853``) with its 7th-order dense output; every guard of the hybrid
machine (:mod:`pitchbot.hybrid`) is checked on entering a mode and located
to the root on the dense output by the Illinois method (bracket width below
``1e-14 s``).  At a candidate release (normal force zero) the link goes on
alone under the command and the gap between link and disk is sampled: a
penetration deeper than the re-contact tolerance before the gap has opened
means the disk does not separate, one after it is a re-contact; either ends
the throw (``flag``) or is continued through a plastic impact
(:func:`impact`) into contact again (``continue``); see :mod:`pitchbot.hybrid`.

The engine knows nothing of the robot beyond the packed vector ``P`` and
the model functions; nothing here imports matplotlib, scipy's integrators
or the CLI.

Outputs of one throw are written into a float64 row ``out`` (indices
``O_*``), the mode sequence into ``seq`` (mode ids, -1 = unused) and
``seq_t`` (entry times, s).  A trajectory of accepted steps can be recorded
into ``rec`` rows ``(t, mode, theta, q2, dtheta, dq2)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from pitchbot.engine.borrow import borrow, keep_alive
from pitchbot.engine.prefetch import prefetch
from pitchbot.engine.tableau import A_EXTRA, C_EXTRA, E3, E5, A, B, C, D
from pitchbot.models import (
    finger_link,
    finger_link_sliding,
    fingertip,
    fingertip_sliding,
    free_link,
    joint,
    stopper,
    stopper_sliding,
)
from pitchbot.models.common import (
    FINGER_LINK,
    FINGER_LINK_SLIDING,
    FINGERTIP,
    FINGERTIP_SLIDING,
    FREE_LINK,
    P_D,
    P_G,
    P_GAIN,
    P_HOLD,
    P_I1,
    P_I2,
    P_INV_H,
    P_JFRIC,
    P_L,
    P_L0,
    P_M1,
    P_M2,
    P_MU,
    P_MU_S,
    P_NPIECES,
    P_R,
    P_RG1,
    P_TEND,
    P_THETA0,
    STOPPER,
    STOPPER_SLIDING,
)
from pitchbot.torque import POLY_ROWS, combine_pieces, poly_eval, torque

# ---- outcome codes (mirror pitchbot.hybrid.Status) -------------------------
ST_REL_STOPPER = 0
ST_REL_FINGER_LINK = 1
ST_REL_FINGERTIP = 2
ST_NO_RELEASE = 3
ST_WRAPPED = 4
ST_ROLLED_BACK = 5
ST_CHATTER = 6
ST_STEP_FAILURE = 7
ST_NO_CLEAN_RELEASE = 8  # the normal force reached zero but the disk does not separate
ST_LEFT_AT_REST = 9  # the first torque swings the link away from the disk at t = 0
ST_PAINLEVE = 10  # a slide whose equations lose their solution (Painleve's paradox)

MAX_SEGMENTS = 32

# ---- output row layout ------------------------------------------------------
O_STATUS = 0
O_T_RELEASE = 1
O_X = 2
O_Y = 3
O_VX = 4
O_VY = 5
O_SPIN = 6  # CCW, rad/s
O_PEAK_RATIO = 7
O_RECONTACT = 8
O_N_SEG = 9
O_THETA_REL = 10
O_DTHETA_REL = 11
O_N_STEPS = 12
O_FN_MAX = 13
O_MIN_GAP = 14
O_T_RECONTACT = 15
O_T_CHECKED = 16  # time up to which re-contact was checked, s
O_N_IMPACTS = 17  # re-contacts continued through (plastic impact, contact resumed)
O_N_NONSEP = 18  # candidate releases where the disk did not separate
O_SEP_ACC = 19  # gap acceleration of the freed disk and link at the last candidate release, m/s^2
O_TH_HIT = 20  # link angle at the located re-contact, rad
O_DTH_HIT = 21  # link rate at the located re-contact, rad/s
O_HIT_EARLY = 22  # 1: the penetration came before the gap ever exceeded the tolerance
# energy account (MODEL.md "Sliding"): work = kinetic + potential_change + dissipated
O_WORK = 23  # motor's work integral tau dtheta up to the end, J
O_KINETIC = 24  # kinetic energy of link and disk at the end (release), J
O_POTENTIAL = 25  # potential energy change V(end) - V(0), J
O_DISSIPATED = 26  # dissipated by sliding friction plus O_IMPACT_LOSS, J
O_IMPACT_LOSS = 27  # lost in plastic impacts (stopper, re-contact), J; part of O_DISSIPATED
O_SLIDE_TIME = 28  # time spent in sliding modes, s
O_T_SLIDE = 29  # first entry into a sliding mode, s (-1: never slid)
N_OUT = 30

# ---- options vector -----------------------------------------------------------
OPT_RTOL = 0
OPT_ATOL = 1
OPT_HMAX = 2
OPT_FRICTION_FLOOR = 3  # ratio counted where f_n >= floor * running max f_n
OPT_RECONTACT_TOL = 4  # penetration, m, that counts as re-contact
OPT_RECONTACT = 5  # 1: run the post-release re-contact check
OPT_ON_RECONTACT = 6  # 1: continue through a re-contact (impact, contact resumes); 0: flag it
N_OPT = 7

# ---- hand-off state: a throw taken over mid-mode (pitchbot.engine.lockstep) ----
# simulate_from(..., start) goes on from this state exactly as simulate_one
# would have from its own; seq/seq_t then already hold the sequence so far.
R_MODE = 0  # the (rolling) mode the throw is in
R_T = 1  # time of the last accepted step, s
R_H = 2  # step size the integrator tries next, s
R_E_IN = 3  # T + V on entering the mode, J
R_T_IN = 4  # time of entering the mode, s
R_NSEG = 5  # entries of seq so far
R_STEPS = 6  # integrator steps so far (accepted and rejected)
R_FN_MAX = 7  # running peak normal force, N
R_PEAK = 8  # running peak friction ratio
R_REJECTED = 9  # 1: the last trial step from R_T was rejected (the next accepted one does not grow h)
R_Y = 10  # R_Y .. R_Y + N_STATE - 1: the state y at R_T

# State y = (theta, q2, dtheta, dq2, dpsi, work, dissipated).  Rolling modes (and
# the link alone) integrate the first N_ROLL entries only, exactly as before
# sliding existed; the sliding modes integrate all N_STATE (the disk's own spin
# dpsi, the motor's work and the friction loss, J).
N_STATE = 8
N_SLIDE = 7  # entries a sliding mode integrates
N_ROLL = 4
# y[J_STATE]: the joint's state (pitchbot.models.joint): +1 / -1 turning CCW / CW, 0 stuck;
# never integrated, kept across resets; used only when joint_friction > 0
J_STATE = 7
# g[4]: the joint's stick / break-away guard (1 without joint friction); g[5]: the
# Painleve guard of a sliding mode (1 when rolling)
N_GUARD = 6
# A hand-off may carry the trial step from R_T the other driver has already taken (the
# lockstep block's, accepted), so that the scalar path does not take it again: its error
# norm (R_ERR, < 0: none), its 13 stage derivatives (R_K + 13 x N_ROLL, stage-major) and
# its solution (R_YNEW, N_ROLL entries), for a rolling mode on the step grid.
R_ERR = R_Y + N_STATE
R_K = R_ERR + 1
R_YNEW = R_K + 13 * N_ROLL
# Or the other driver has located the event that ends the mode already, to the root, as
# _integrate_mode would have (R_EVENT: the guard that fired; < 0: none): the hand-off state
# is then the one _integrate_mode returns (R_T the event's time, R_Y the state there, R_H the
# step size it returns, R_FN_MAX/R_PEAK the force record with the event's state tracked,
# R_STEPS every step of the mode), and the throw goes on at the event.
R_EVENT = R_YNEW + N_ROLL
N_RESUME = R_EVENT + 1
MAX_JOINT_EVENTS = 10_000  # stick / break-away events in one throw before it counts as chatter
# A sliding mode's id plus SLIP_NEG is the same mode sliding with sign(s) = -1
# (internal only: sequences record the mode itself).
SLIP_NEG = 8
SLIP_TOL = 1e-13  # m/s: a slip this small counts as zero (rounding at the switch to sliding)
# A slide ends as ST_PAINLEVE when the determinant of its friction-coupled equations falls
# below this fraction of the rolling one (the accelerations grow as 1/det: the rigid
# Coulomb model has no solution at det = 0, Painleve's paradox).
PAINLEVE_MARGIN = 1e-3
N_WORK = 34  # rows of the work array of _integrate_mode (simulate_one allocates it)
GUARD_SAMPLES = 7  # interior dense-output points where the guards are checked in a screened step
GUARD_SCREEN = 0.25  # screened step: its normal force falls below this fraction of the running peak
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
# an accepted step's error norm at most this lets the step grow (SAFETY * ERR_GROWS**ERR_EXP = 1.009)
ERR_GROWS = 0.4
ERR_EXP = -1.0 / 8.0
HALF_PI = 0.5 * math.pi
ROOT_XTOL = 1e-14
SLICES = 256  # slices of a batch's rows simulate_many hands its threads (each allocates its work arrays once)
ROW_STRIDE = 1_000_003  # a prime: the batch driver's row order (see simulate_many)
RECONTACT_DS = 1e-3  # m of relative motion between re-contact samples
# The step sizes of the contact modes are h_max / 2**k (k < GRID_DEPTH), taken between the
# points of that step's grid (multiples of it): see grid_step.  GRID_TOL: a time this close
# (relative) to a grid point counts as on it.
GRID_DEPTH = 60
GRID_TOL = 1e-9


def default_options(
    rtol: float = 1e-10,
    atol: float = 1e-12,
    h_max: float = 0.02,
    friction_floor: float = 0.05,
    recontact_tol: float = 1e-6,
    recontact: bool = True,
    on_recontact: str = "continue",
) -> np.ndarray:
    """Options vector for the engine.

    Parameters
    ----------
    rtol, atol : float
        Local error tolerances of the integrator (atol in state units).
    h_max : float, s
        Largest step, so that no torque pulse is stepped over.
    friction_floor : float
        The peak friction ratio |f_t| / f_n is taken only where f_n is at
        least this fraction of the throw's running peak normal force (the ratio
        diverges as f_n falls to zero at release, so every real throw slips in
        its last instants).  It is sampled at accepted steps, at the interior
        points of near-release steps, and at the located crossing of the floor,
        where it is usually largest.
    recontact_tol : float, m
        Penetration of the link into the disk that counts as re-contact.
    recontact : bool
        Whether to run the post-release re-contact check.
    on_recontact : {"continue", "flag"}
        What a re-contact (or a candidate release where the disk does not
        separate) does: ``"continue"`` the throw through a plastic impact into
        contact again, ``"flag"`` only report it (a non-separating candidate
        then ends the throw as "no clean release").
    """
    if on_recontact not in ("continue", "flag"):
        raise ValueError(f"on_recontact = {on_recontact!r}; allowed: continue, flag")
    o = np.zeros(N_OPT)
    o[OPT_RTOL] = rtol
    o[OPT_ATOL] = atol
    o[OPT_HMAX] = h_max
    o[OPT_FRICTION_FLOOR] = friction_floor
    o[OPT_RECONTACT_TOL] = recontact_tol
    o[OPT_RECONTACT] = 1.0 if recontact else 0.0
    o[OPT_ON_RECONTACT] = 1.0 if on_recontact == "continue" else 0.0
    return o


@njit(cache=True, error_model="numpy", inline="always")
def grow_factor(err, after_rejection):
    """Factor on the step size after an accepted step of error norm err < 1 (at most 1 after a rejection).

    The one step-size rule of every driver (:func:`_integrate_mode`, the link alone in
    :func:`_recontact`, the lockstep block), which their bit-for-bit agreement rests on.
    """
    return step_factor(err, SAFETY * err**ERR_EXP if err != 0.0 else 0.0, after_rejection)


@njit(cache=True, error_model="numpy", inline="always")
def step_factor(err, scaled, after_rejection):
    """:func:`grow_factor` from ``scaled`` = SAFETY * err**ERR_EXP, however that power was taken
    (not read where err = 0); the lockstep block takes it from square roots."""
    factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, scaled)
    return min(1.0, factor) if after_rejection else factor


@njit(cache=True, error_model="numpy", inline="always")
def keeps_hmax(h, err, after_rejection, hmax):
    """Whether the step after an accepted step h (s) of error norm err is sure to be at least hmax (s):
    :func:`next_step` then asks for hmax itself, without the power."""
    return err <= ERR_GROWS and not after_rejection and h * 1.005 >= hmax


@njit(cache=True, error_model="numpy", inline="always")
def next_step(h, err, after_rejection, hmax):
    """The step size, s, the rule asks for after an accepted step h (s) of error norm err.

    ``h * grow_factor(err, after_rejection)``, except where that is sure to be at least
    hmax (an error norm of at most ``ERR_GROWS``, h within 0.5 % of hmax, no rejection
    before): then hmax itself, without the power.  Every driver caps the step at hmax
    before it uses it (:func:`grid_step`, ``min(h, hmax)``), so the steps are the same.
    """
    if keeps_hmax(h, err, after_rejection, hmax):
        return hmax
    return h * grow_factor(err, after_rejection)


@njit(cache=True, error_model="numpy", inline="always")
def shrunk_step(h, err):
    """The step to retry after a step of size h was rejected with error norm err >= 1, s."""
    return h * max(MIN_FACTOR, SAFETY * err**ERR_EXP)


@njit(cache=True, error_model="numpy", inline="always")
def step_underflow(h, t):
    """Whether a retried step h at time t (s) is too small to go on (a step-size failure)."""
    return h < 1e-14 * max(1.0, abs(t))


@njit(cache=True, error_model="numpy", inline="always")
def n_state(mode):
    """Entries of y a mode integrates: N_ROLL, or N_SLIDE in a sliding mode."""
    return N_SLIDE if mode >= FINGER_LINK_SLIDING else N_ROLL


@njit(cache=True, error_model="numpy", inline="always")
def public_mode(mode):
    """The mode id a sequence records (a sliding mode without its slip sign)."""
    return mode - SLIP_NEG if mode >= SLIP_NEG else mode


@njit(cache=True, error_model="numpy", inline="always")
def slip_sign(mode):
    """sign(s) of a sliding mode id: +1, or -1 for ids >= SLIP_NEG."""
    return -1.0 if mode >= SLIP_NEG else 1.0


@njit(cache=True, error_model="numpy")
def rolling_of(mode):
    """The rolling mode of a (public or internal) mode id."""
    pub = public_mode(mode)
    if pub == FINGER_LINK_SLIDING:
        return FINGER_LINK
    if pub == FINGERTIP_SLIDING:
        return FINGERTIP
    if pub == STOPPER_SLIDING:
        return STOPPER
    return pub


@njit(cache=True, error_model="numpy", inline="always")
def _rhs_sliding(mode, tau, y, dy, P):
    sigma = slip_sign(mode)
    pub = public_mode(mode)
    th = y[0]
    q = y[1]
    dth = y[2]
    dq = y[3]
    spin = y[4]
    if pub == FINGER_LINK_SLIDING:
        ddth, ddq, ddpsi, fn = finger_link_sliding.accelerations(th, q, dth, dq, tau, sigma, P)
        s = finger_link_sliding.slip(q, dth, dq, spin, P)
    elif pub == FINGERTIP_SLIDING:
        ddth, ddq, ddpsi, fn = fingertip_sliding.accelerations(th, q, dth, dq, tau, sigma, P)
        s = fingertip_sliding.slip(q, dth, dq, spin, P)
    else:
        ddth, ddpsi, fn = stopper_sliding.accelerations(th, dth, tau, sigma, P)
        dq = 0.0
        ddq = 0.0
        s = stopper_sliding.slip(dth, spin, P)
    dy[0] = dth
    dy[1] = dq
    dy[2] = ddth
    dy[3] = ddq
    dy[4] = ddpsi
    dy[5] = tau * dth
    dy[6] = P[P_MU] * sigma * fn * s  # -f_t s, with f_t = -mu sigma f_n


@njit(cache=True, error_model="numpy")
def mode_ddtheta(mode, y, tau, P):
    """ddtheta, rad/s^2, of a mode (engine id, FREE_LINK included) at joint torque tau, N m."""
    th = y[0]
    q = y[1]
    dth = y[2]
    dq = y[3]
    if mode >= FINGER_LINK_SLIDING:
        sigma = slip_sign(mode)
        pub = public_mode(mode)
        if pub == FINGER_LINK_SLIDING:
            return finger_link_sliding.accelerations(th, q, dth, dq, tau, sigma, P)[0]
        if pub == FINGERTIP_SLIDING:
            return fingertip_sliding.accelerations(th, q, dth, dq, tau, sigma, P)[0]
        return stopper_sliding.accelerations(th, dth, tau, sigma, P)[0]
    if mode == STOPPER:
        return stopper.acceleration(th, dth, tau, P)
    if mode == FINGER_LINK:
        return finger_link.accelerations(th, q, dth, dq, tau, P)[0]
    if mode == FINGERTIP:
        return fingertip.accelerations(th, q, dth, dq, tau, P)[0]
    return free_link.acceleration(th, dth, tau, P)


@njit(cache=True, error_model="numpy")
def hold_torque(mode, y, P):
    """Joint torque, N m, that keeps ddtheta = 0 in a mode (ddtheta is affine in it)."""
    a0 = mode_ddtheta(mode, y, 0.0, P)
    a1 = mode_ddtheta(mode, y, 1.0, P)
    return -a0 / (a1 - a0)


@njit(cache=True, error_model="numpy")
def joint_torque(mode, y, tau, P):
    """(joint torque on the link, excess) N m, from the command tau (:mod:`pitchbot.models.joint`).

    A stuck link (joint friction, y[J_STATE] = 0) gets the holding torque; excess is
    then tau - tau_hold (the stick guard compares it with joint_friction), else 0.
    """
    if P[P_JFRIC] != 0.0 and y[J_STATE] == 0.0:
        hold = hold_torque(mode, y, P)
        return hold, tau - hold
    return joint.moving_torque(tau, y[2], y[J_STATE], P), 0.0


@njit(cache=True, error_model="numpy")
def rhs(mode, t, y, dy, w, basis, P):
    """State derivative in a mode; y = (theta, q2, dtheta, dq2[, dpsi, work, dissipated]).

    With joint losses the joint torque (:func:`joint_torque`) replaces the command;
    a stuck link has dtheta = ddtheta = 0 and dy[J_STATE] holds the excess torque, N m.
    """
    rhs_at_torque(mode, torque(t, w, basis, P[P_GAIN], P[P_TEND], P[P_HOLD]), y, dy, P)


@njit(cache=True, error_model="numpy", inline="always")
def rhs_at_torque(mode, tau, y, dy, P):
    """State derivative in a mode at the commanded torque tau, N m (the body of :func:`rhs`).

    For an engine that evaluates the command once for many throws at one time
    (:mod:`pitchbot.engine.lockstep`); ``rhs`` is this at ``torque(t, ...)``.
    """
    if joint.has_losses(P):
        tau, excess = joint_torque(mode, y, tau, P)
        dy[J_STATE] = excess
        if P[P_JFRIC] != 0.0 and y[J_STATE] == 0.0:
            _rhs_losses(mode, tau, y, dy, P)
            dy[0] = 0.0
            dy[2] = 0.0
            return
    _rhs_losses(mode, tau, y, dy, P)


# The right-hand side once more, IR-inlined (numba inline="always") into the DOP853 step
# alone: its 13 evaluations a step are the engine's hot path.  Not cached (it never
# compiles on its own) and the same Python function as rhs, so the physics has one source.
_rhs_inline = njit(error_model="numpy", inline="always")(rhs.py_func)


@njit(cache=True, error_model="numpy", inline="always")
def _rhs_losses(mode, tau, y, dy, P):
    """State derivative in a mode at joint torque tau, N m."""
    if mode >= FINGER_LINK_SLIDING:
        _rhs_sliding(mode, tau, y, dy, P)
        return
    dq, ddth, ddq = rolling_rates(mode, tau, y[0], y[1], y[2], y[3], P)
    dy[0] = y[2]
    dy[1] = dq
    dy[2] = ddth
    dy[3] = ddq


@njit(cache=True, error_model="numpy", inline="always")
def rolling_rates(mode, tau, th, q, dth, dq, P):
    """(dq2, ddtheta, ddq2) of a rolling mode or the free link at joint torque tau, N m.

    The rolling part of :func:`_rhs_losses`, on scalars: the lockstep engine calls
    it lane by lane (a call with state arrays costs more than the physics).
    """
    if mode == STOPPER:
        return 0.0, stopper.acceleration(th, dth, tau, P), 0.0
    if mode == FINGER_LINK:
        ddth, ddq = finger_link.accelerations_hot(th, q, dth, dq, tau, P)
        return dq, ddth, ddq
    if mode == FINGERTIP:
        ddth, ddq = fingertip.accelerations(th, q, dth, dq, tau, P)
        return dq, ddth, ddq
    return 0.0, free_link.acceleration(th, dth, tau, P), 0.0


@njit(cache=True, error_model="numpy")
def forces(mode, y, dy, P):
    """(normal, friction, stopper reaction) on the disk in a contact mode, N.

    In a sliding mode the friction is -mu sign(s) f_n (and the normal force
    depends on ddtheta alone, read from dy).
    """
    if mode >= FINGER_LINK_SLIDING:
        sigma = slip_sign(mode)
        pub = public_mode(mode)
        if pub == STOPPER_SLIDING:
            fn, _, _ = stopper.contact_forces(y[0], y[2], dy[2], P)
            return fn, -P[P_MU] * sigma * fn, stopper_sliding.reaction(y[0], y[2], dy[2], fn, sigma, P)
        if pub == FINGER_LINK_SLIDING:
            fn, _ = finger_link.contact_forces(y[0], y[1], y[2], y[3], dy[2], dy[3], P)
        else:
            fn, _ = fingertip.contact_forces(y[0], y[1], y[2], y[3], dy[2], dy[3], P)
        return fn, -P[P_MU] * sigma * fn, 0.0
    if mode == STOPPER:
        return stopper.contact_forces(y[0], y[2], dy[2], P)
    if mode == FINGER_LINK:
        fn, ft = finger_link.contact_forces(y[0], y[1], y[2], y[3], dy[2], dy[3], P)
        return fn, ft, 0.0
    fn, ft = fingertip.contact_forces(y[0], y[1], y[2], y[3], dy[2], dy[3], P)
    return fn, ft, 0.0


@njit(cache=True, error_model="numpy")
def slip_velocity(mode, y, P):
    """Slip s of the disk's contact point relative to the link, m/s (0 in a rolling mode)."""
    pub = public_mode(mode)
    if pub == FINGER_LINK_SLIDING:
        return finger_link_sliding.slip(y[1], y[2], y[3], y[4], P)
    if pub == FINGERTIP_SLIDING:
        return fingertip_sliding.slip(y[1], y[2], y[3], y[4], P)
    if pub == STOPPER_SLIDING:
        return stopper_sliding.slip(y[2], y[4], P)
    return 0.0


@njit(cache=True, error_model="numpy")
def guards(mode, y, dy, P, g):
    """Guard values of a mode into g[0..5]; an event fires when one is < 0.

    g[0] is the normal force (release), g[1] and g[2] the mode's geometric or
    stopper guards, g[3] the friction guard: in a rolling mode
    mu_static f_n - |f_t| (1 when mu is inf: the old machine), in a sliding
    mode sign(s) s + SLIP_TOL (the slip reaching zero); g[4] the joint's stick /
    break-away guard (1 without joint friction); g[5] in a sliding mode the
    Painleve guard :func:`slide_margin` - PAINLEVE_MARGIN (1 when rolling).
    Returns the contact forces (f_n, f_t) it computed, N (for :func:`_track_forces`).
    """
    fn, ft, reaction = forces(mode, y, dy, P)
    g[0] = fn
    pub = public_mode(mode)
    if pub == STOPPER or pub == STOPPER_SLIDING:
        g[1] = reaction
        g[2] = 1.0
    elif pub == FINGER_LINK or pub == FINGER_LINK_SLIDING:
        g[1] = P[P_L] - y[1]
        g[2] = y[1] - P[P_L0]
    else:
        g[1] = y[1]
        g[2] = HALF_PI - y[1]
    if P[P_JFRIC] == 0.0:
        g[4] = 1.0
    elif y[J_STATE] != 0.0:
        g[4] = y[J_STATE] * y[2]  # the turning link stops
    else:
        g[4] = P[P_JFRIC] - abs(dy[J_STATE])  # the stuck link breaks away
    g[5] = 1.0
    if mode >= FINGER_LINK_SLIDING:
        g[3] = slip_sign(mode) * slip_velocity(mode, y, P) + SLIP_TOL
        g[5] = slide_margin(mode, y, P) - PAINLEVE_MARGIN
    elif P[P_MU] < math.inf and can_slide(mode, y, -1.0 if ft > 0.0 else 1.0, P):
        g[3] = P[P_MU_S] * fn - abs(ft)
    else:
        g[3] = 1.0  # mu = inf, or the sliding equations have no solution (Painleve): the contact jams
    return fn, ft


@njit(cache=True, error_model="numpy")
def slide_margin(mode, y, P):
    """Determinant of a sliding mode's friction-coupled equations over the rolling one's [-].

    1 without friction coupling; it falls to 0 where the slide loses its solution
    (Painleve's paradox: possible only for mu above about 8 at the tip, 47 on the
    stopper, 100 on the face for the default robot).
    """
    sigma = slip_sign(mode)
    pub = public_mode(mode)
    if pub == STOPPER_SLIDING:
        m11, _, _ = finger_link_sliding.mass_matrix(P[P_L0], P)
        return stopper_sliding.solvable(sigma, P) / m11
    if pub == FINGER_LINK_SLIDING:
        m11, m12, m22 = finger_link_sliding.mass_matrix(y[1], P)
        return finger_link_sliding.solvable(y[1], sigma, P) / (m11 * m22 - m12 * m12)
    m11, m12, m22 = fingertip_sliding.mass_matrix(y[1], P)
    return fingertip_sliding.solvable(y[1], sigma, P) / (m11 * m22 - m12 * m12)


@njit(cache=True, error_model="numpy")
def can_slide(mode, y, sigma, P):
    """True when the sliding variant of a rolling mode has a solution with sign(s) = sigma.

    The friction-coupled equations of a sliding mode lose their solution for a
    large enough mu (Painleve's paradox: about 8 at the tip, 47 on the stopper, 100
    on the face for the default robot); there the contact jams and the disk rolls.
    """
    if mode == STOPPER:
        return stopper_sliding.solvable(sigma, P) > 0.0
    if mode == FINGER_LINK:
        return finger_link_sliding.solvable(y[1], sigma, P) > 0.0
    return fingertip_sliding.solvable(y[1], sigma, P) > 0.0


@njit(cache=True, error_model="numpy")
def _step(mode, t, y, f, h, K, y_new, f_new, w, basis, P, rtol, atol, tmp):
    """One DOP853 step of size h from (t, y) with f = y'; returns the error norm.

    Only the first ``n_state(mode)`` entries are stepped (and measured).
    """
    n = n_state(mode)
    for j in range(n):
        K[0, j] = f[j]
    for j in range(n, N_STATE):
        tmp[j] = y[j]  # entries not integrated (the joint state) hold through the step
    # stages 1..11 at t + C[s] h, then (s = 12) the solution (weights B) and its y' at t + h: one
    # call site of the IR-inlined right-hand side, so the step's compile holds one copy of it
    for s in range(1, 13):
        row = A[s] if s < 12 else B
        for j in range(n):
            acc = 0.0
            for k in range(s):
                acc += row[k] * K[k, j]
            tmp[j] = y[j] + h * acc
        ts = t + C[s] * h if s < 12 else t + h
        _rhs_inline(mode, ts, tmp, K[s], w, basis, P)
    for j in range(N_STATE):
        y_new[j] = tmp[j]
        f_new[j] = K[12, j]
    err5 = 0.0
    err3 = 0.0
    for j in range(n):
        sc = atol + rtol * max(abs(y[j]), abs(y_new[j]))
        e5 = 0.0
        e3 = 0.0
        for k in range(13):
            e5 += E5[k] * K[k, j]
            e3 += E3[k] * K[k, j]
        e5 /= sc
        e3 /= sc
        err5 += e5 * e5
        err3 += e3 * e3
    if err5 == 0.0 and err3 == 0.0:
        return 0.0
    denom = err5 + 0.01 * err3
    return abs(h) * err5 / math.sqrt(denom * n)


@njit(cache=True, error_model="numpy", inline="always")
def grid_q(h, hmax):
    """The grid's step q, s, for an asked-for step h (s): the largest h_max / 2**k <= min(h, h_max).

    (k < GRID_DEPTH: below that, h_max / 2**GRID_DEPTH.)  Increasing in h: every h
    between two values with the same q has that q (the lockstep engine's
    ``_inexact_matters`` rests on it).
    """
    q = hmax
    hw = min(h, hmax)
    for _ in range(GRID_DEPTH):
        if q <= hw:
            break
        q *= 0.5
    return q


@njit(cache=True, error_model="numpy")
def grid_step(t, h, hmax, t_stop):
    """The step (h_eff, t_new), s, that the engine takes from t when its error rule asks for h.

    Steps are dyadic: q = h_max / 2**k, the largest such q <= min(h, h_max), and
    a step ends on the grid of q (a multiple of q, computed as one product, so
    every throw that reaches a grid point has the very same t there); from a time
    off that grid (after an event) the step goes to the next point of it (a
    shorter step; one that would be shorter than q / 1000 goes on to the point
    after).  The step ends at t_stop at the latest.  So throws that ask for the
    same q at the same time take the same steps: the lockstep engine
    (:mod:`pitchbot.engine.lockstep`) keeps them in one block and its results
    equal this engine's bit for bit.  The price: a step up to 2x shorter than the
    error allows where it is below h_max (most steps sit at h_max).
    """
    q = grid_q(h, hmax)
    r = t / q
    m = math.floor(r + 0.5)
    if abs(r - m) > GRID_TOL * max(1.0, m):
        m = math.floor(r)  # off the grid of q: to its next point
        if (m + 1.0) * q - t < 1e-3 * q:
            m += 1.0
    t_new = (m + 1.0) * q
    if t_new >= t_stop:
        t_new = t_stop
    return t_new - t, t_new


@njit(cache=True, error_model="numpy")
def _dense_setup(mode, t, y, f, h, y_new, f_new, K, F, w, basis, P, tmp):
    """Fill F (7 x n) with the DOP853 interpolant of the last step."""
    n = n_state(mode)
    for j in range(n, N_STATE):
        tmp[j] = y[j]
    for s in range(13, 16):
        row = s - 13
        for j in range(n):
            acc = 0.0
            for k in range(s):
                acc += A_EXTRA[row, k] * K[k, j]
            tmp[j] = y[j] + h * acc
        rhs(mode, t + C_EXTRA[row] * h, tmp, K[s], w, basis, P)
    for j in range(n):
        dlt = y_new[j] - y[j]
        F[0, j] = dlt
        F[1, j] = h * f[j] - dlt
        F[2, j] = 2.0 * dlt - h * (f_new[j] + f[j])
        for i in range(4):
            acc = 0.0
            for k in range(16):
                acc += D[i, k] * K[k, j]
            F[3 + i, j] = h * acc


@njit(cache=True, error_model="numpy")
def _dense_eval(t_old, h, y_old, F, t, out, n):
    """The interpolant's first n entries at t into out (the rest copied from y_old)."""
    x = (t - t_old) / h
    for j in range(n, N_STATE):
        out[j] = y_old[j]
    for j in range(n):
        acc = 0.0
        for i in range(7):
            acc += F[6 - i, j]
            if i % 2 == 0:
                acc *= x
            else:
                acc *= 1.0 - x
        out[j] = acc + y_old[j]


@njit(cache=True, error_model="numpy")
def _guard_at(mode, t_old, h, y_old, F, t, which, offset, w, basis, P, ys, dys, g):
    _dense_eval(t_old, h, y_old, F, t, ys, n_state(mode))
    rhs(mode, t, ys, dys, w, basis, P)
    guards(mode, ys, dys, P, g)
    return g[which] - offset


@njit(cache=True, error_model="numpy")
def _locate(mode, t_old, h, y_old, F, a, b, ga, gb, which, offset, w, basis, P, ys, dys, g):
    """Root of guard `which` minus `offset` on [a, b], ga >= 0 > gb (Illinois, bisection fallback).

    Returns the end of the final bracket on the negative side, so that the
    guard condition holds at the returned time.
    """
    side = 0
    width = b - a
    for it in range(200):
        if b - a <= ROOT_XTOL * max(1.0, abs(b)):
            break
        if it % 4 == 3 and (b - a) > 0.5 * width:
            c = 0.5 * (a + b)  # Illinois is not shrinking the bracket: bisect
        else:
            c = (a * gb - b * ga) / (gb - ga)
            if not (a < c < b):
                c = 0.5 * (a + b)
        if it % 4 == 3:
            width = b - a
        gc = _guard_at(mode, t_old, h, y_old, F, c, which, offset, w, basis, P, ys, dys, g)
        if gc < 0.0:
            b = c
            gb = gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a = c
            ga = gc
            if side == 1:
                gb *= 0.5
            side = 1
    return b


@njit(cache=True, error_model="numpy")
def _track_friction(mode, y, dy, P, floor, state):
    """Update running max normal force state[0] and peak ratio state[1]."""
    fn, ft, _ = forces(mode, y, dy, P)
    _track_forces(fn, ft, floor, state)


@njit(cache=True, error_model="numpy")
def _track_forces(fn, ft, floor, state):
    """:func:`_track_friction` from the contact forces (N) of the state, already computed."""
    _track_forces_at(fn, abs(ft) / fn, floor, state)


@njit(cache=True, error_model="numpy", inline="always")
def _track_forces_at(fn, ratio, floor, state):
    """:func:`_track_forces` with the friction ratio |f_t| / f_n (read only where f_n > 0) given.

    The lockstep engine computes the ratio for all lanes of a pass in one vector loop
    (:func:`pitchbot.engine.lockstep._force_ratios`), the same division, so the same numbers.
    """
    if fn > state[0]:
        state[0] = fn
    if fn > 0.0 and fn >= floor * state[0]:
        if ratio > state[1]:
            state[1] = ratio


@njit(cache=True, error_model="numpy")
def _record(rec, nrec, t, mode, y):
    """Row (t, mode, theta, q2, dtheta, dq2[, dpsi]) of the record (the engine's mode id,
    a sliding mode's slip sign included: see :func:`public_mode`, :func:`slip_sign`)."""
    if nrec < rec.shape[0]:
        rec[nrec, 0] = t
        rec[nrec, 1] = mode
        rec[nrec, 2] = y[0]
        rec[nrec, 3] = y[1]
        rec[nrec, 4] = y[2]
        rec[nrec, 5] = y[3]
        if rec.shape[1] > 6:
            rec[nrec, 6] = y[4]
        return nrec + 1
    return nrec


@njit(cache=True, error_model="numpy")
def _integrate_mode(mode, t, y, h, t_stop, w, basis, P, opts, work, fstate, rec, nrec, grid, rejected,
                    pre_err):  # fmt: skip
    """Integrate one contact mode until a guard fires or t_stop.

    ``grid``: take the steps of :func:`grid_step` (a mode entered at t = 0, where the
    lockstep engine runs throws side by side); else steps of the size the error
    rule asks for.  ``rejected``: the step before h (a hand-off's) was rejected, so
    the first accepted step does not grow it (as after a rejection here).
    ``pre_err`` >= 0: the first trial step (the one :func:`grid_step` gives from t
    and h) was taken already, its stages in K[0:13] and its solution in the
    first ``n_state(mode)`` entries of work[24], with this error norm: it is
    used as it is (its y' at the solution is evaluated again, one right-hand side).
    Returns (event, t, h, nrec, nsteps): event = index of the guard that
    fired (0..2), -1 when t_stop was reached, -2 on step-size underflow.
    On return y holds the state at t.
    """
    rtol = opts[OPT_RTOL]
    atol = opts[OPT_ATOL]
    hmax = opts[OPT_HMAX]
    floor = opts[OPT_FRICTION_FLOOR]
    K = work[0:16]
    F = work[16:23]
    f = work[23]
    y_new = work[24]
    f_new = work[25]
    tmp = work[26]
    ys = work[27]
    dys = work[28]
    g_old = work[29]
    g_new = work[30]
    gtmp = work[31]
    ga = work[32]
    gb = work[33]
    nsteps = 0
    n = n_state(mode)

    rhs(mode, t, y, f, w, basis, P)
    guards(mode, y, f, P, g_old)
    # entry check: a guard already negative fires at once
    for i in range(N_GUARD):
        if g_old[i] < 0.0:
            return i, t, h, nrec, nsteps
    _track_friction(mode, y, f, P, floor, fstate)

    step_rejected = rejected
    pre = pre_err >= 0.0
    while True:
        if t >= t_stop:
            return -1, t, h, nrec, nsteps
        if grid:
            h_eff, t_next = grid_step(t, h, hmax, t_stop)
        else:
            h_eff = min(h, hmax, t_stop - t)
            t_next = t_stop if h_eff == t_stop - t else t + h_eff
        last = t_next == t_stop
        if pre:
            # the step another driver took (the same arithmetic as _step's), completed
            pre = False
            err = pre_err
            for j in range(n):
                K[0, j] = f[j]
            for j in range(n, N_STATE):
                y_new[j] = y[j]
            rhs(mode, t + h_eff, y_new, f_new, w, basis, P)
            for j in range(n):
                K[12, j] = f_new[j]
        else:
            err = _step(mode, t, y, f, h_eff, K, y_new, f_new, w, basis, P, rtol, atol, tmp)
        nsteps += 1
        if err < 1.0:
            h_next = next_step(h_eff, err, step_rejected, hmax)
            step_rejected = False
            t_new = t_next
            fn_new, ft_new = guards(mode, y_new, f_new, P, g_new)
            fired = -1
            t_fire = t_new
            # A normal force can dip below zero and back inside one step (seen
            # in the vertical plane), unseen at the step ends.  In a step where
            # it comes near zero (below GUARD_SCREEN of its running peak) the
            # guards are also checked at GUARD_SAMPLES interior points of the
            # dense output; the first sub-interval with a crossing is searched.
            nsub = GUARD_SAMPLES if min(g_old[0], g_new[0]) < GUARD_SCREEN * fstate[0] else 0
            crossing = False
            for i in range(N_GUARD):
                if g_old[i] >= 0.0 and g_new[i] < 0.0:
                    crossing = True
            if nsub > 0 or crossing:
                _dense_setup(mode, t, y, f, h_eff, y_new, f_new, K, F, w, basis, P, tmp)
            ta = t
            for i in range(N_GUARD):
                ga[i] = g_old[i]
            for k in range(1, nsub + 2):
                if k <= nsub:
                    tb = t + h_eff * k / (nsub + 1)
                    _dense_eval(t, h_eff, y, F, tb, ys, n)
                    rhs(mode, tb, ys, dys, w, basis, P)
                    guards(mode, ys, dys, P, gb)
                else:
                    tb = t_new
                    for i in range(N_GUARD):
                        gb[i] = g_new[i]
                for i in range(N_GUARD):
                    if ga[i] >= 0.0 and gb[i] < 0.0:
                        root = _locate(
                            mode, t, h_eff, y, F, ta, tb, ga[i], gb[i], i, 0.0,
                            w, basis, P, ys, dys, gtmp,
                        )  # fmt: skip
                        if root < t_fire or fired < 0:
                            t_fire = root
                            fired = i
                if fired >= 0:
                    break
                # the friction ratio grows as the normal force falls: sample it
                # at the interior points and at the exact crossing of the floor
                if k <= nsub:
                    _track_friction(mode, ys, dys, P, floor, fstate)
                level = floor * fstate[0]
                if ga[0] >= level > gb[0] and level > 0.0:
                    tf = _locate(
                        mode, t, h_eff, y, F, ta, tb, ga[0] - level, gb[0] - level, np.int64(0), level,
                        w, basis, P, ys, dys, gtmp,
                    )  # fmt: skip
                    _dense_eval(t, h_eff, y, F, tf, ys, n)
                    rhs(mode, tf, ys, dys, w, basis, P)
                    fn, ft, _ = forces(mode, ys, dys, P)
                    if fn > 0.0 and abs(ft) / level > fstate[1]:
                        fstate[1] = abs(ft) / level
                ta = tb
                for i in range(N_GUARD):
                    ga[i] = gb[i]
            if fired >= 0:
                _dense_eval(t, h_eff, y, F, t_fire, ys, n)
                for j in range(n):
                    y[j] = ys[j]
                rhs(mode, t_fire, y, dys, w, basis, P)
                _track_friction(mode, y, dys, P, floor, fstate)
                nrec = _record(rec, nrec, t_fire, mode, y)
                return fired, t_fire, max(h_eff, 1e-6), nrec, nsteps
            t = t_new
            for j in range(n):
                y[j] = y_new[j]
                f[j] = f_new[j]
            for i in range(N_GUARD):
                g_old[i] = g_new[i]
            _track_forces(fn_new, ft_new, floor, fstate)  # the forces at (y, f) = (y_new, f_new)
            nrec = _record(rec, nrec, t, mode, y)
            h = h_next if not last else h
        else:
            h = shrunk_step(h_eff, err)
            step_rejected = True
            if step_underflow(h, t):
                return -2, t, h, nrec, nsteps


@njit(cache=True, error_model="numpy")
def ball_from_state(mode, y, P):
    """Disk centre, velocity and CCW spin in a contact mode (sliding: the spin is y[4])."""
    if mode >= FINGER_LINK_SLIDING:
        pub = public_mode(mode)
        if pub == FINGER_LINK_SLIDING:
            return finger_link_sliding.ball_state(y[0], y[1], y[2], y[3], y[4], P)
        if pub == FINGERTIP_SLIDING:
            return fingertip_sliding.ball_state(y[0], y[1], y[2], y[3], y[4], P)
        return stopper_sliding.ball_state(y[0], y[2], y[4], P)
    if mode == STOPPER:
        return stopper.ball_state(y[0], y[2], P)
    if mode == FINGER_LINK:
        return finger_link.ball_state(y[0], y[1], y[2], y[3], P)
    return fingertip.ball_state(y[0], y[1], y[2], y[3], P)


@njit(cache=True, error_model="numpy")
def mode_energy(mode, y, P):
    """(T, V), J, of link and disk in a contact mode."""
    if mode >= FINGER_LINK_SLIDING:
        pub = public_mode(mode)
        if pub == FINGER_LINK_SLIDING:
            return finger_link_sliding.energy(y[0], y[1], y[2], y[3], y[4], P)
        if pub == FINGERTIP_SLIDING:
            return fingertip_sliding.energy(y[0], y[1], y[2], y[3], y[4], P)
        return stopper_sliding.energy(y[0], y[2], y[4], P)
    if mode == STOPPER:
        return stopper.energy(y[0], y[2], P)
    if mode == FINGER_LINK:
        return finger_link.energy(y[0], y[1], y[2], y[3], P)
    return fingertip.energy(y[0], y[1], y[2], y[3], P)


@njit(cache=True, error_model="numpy")
def _rolling_spin(mode, y, P):
    """The disk's spin (CCW, rad/s) a rolling mode implies."""
    if mode == FINGER_LINK:
        return y[2] - y[3] / P[P_R]
    if mode == FINGERTIP:
        return y[2] + y[3]
    return y[2]


@njit(cache=True, error_model="numpy")
def _stopper_impact(mode, y, P):
    """Plastic impact of the disk on the stopper from the finger-link contact; returns the new mode.

    The stopper's impulse acts along the link through the disk's centre. When
    the disk rolls without limit (mu = inf) the joint momentum of the rolling
    model is kept and the disk goes on rolling on the stopper (the old
    machine).  With finite friction the face passes no impulse (its normal
    force stays finite), so the disk's spin is kept, with the joint momentum of
    link and disk's centre, and the disk spins against the face on the
    stopper unless the slip happens to be zero.
    """
    l0 = P[P_L0]
    if P[P_MU] == math.inf and mode == FINGER_LINK:
        m11, m12, _ = finger_link.mass_matrix(y[1], P)
        m11s, _, _ = finger_link.mass_matrix(l0, P)
        y[2] = (m11 * y[2] + m12 * y[3]) / m11s
        y[1] = l0
        y[3] = 0.0
        return STOPPER
    if mode == FINGER_LINK:
        y[4] = _rolling_spin(mode, y, P)
    m11, m12, _ = finger_link_sliding.mass_matrix(y[1], P)
    m11s, _, _ = finger_link_sliding.mass_matrix(l0, P)
    y[2] = (m11 * y[2] + m12 * y[3]) / m11s
    y[1] = l0
    y[3] = 0.0
    s = stopper_sliding.slip(y[2], y[4], P)
    if s != 0.0 and stopper_sliding.solvable(1.0 if s > 0.0 else -1.0, P) > 0.0:
        return STOPPER_SLIDING if s > 0.0 else STOPPER_SLIDING + SLIP_NEG
    # no slip, or a slip the sliding equations cannot hold (Painleve): the face's
    # friction impulse stops it, keeping the angular momentum about the joint
    pj = (m11s * y[2] + P[P_I2] * y[4])
    m11r, _, _ = finger_link.mass_matrix(l0, P)
    y[2] = pj / m11r
    return STOPPER


@njit(cache=True, error_model="numpy")
def _start_sliding(mode, t, y, w, basis, P, dy):
    """Rolling mode -> its sliding mode: the friction rolling needs pushes on; s grows against it."""
    rhs(mode, t, y, dy, w, basis, P)
    _, ft, _ = forces(mode, y, dy, P)
    y[4] = _rolling_spin(mode, y, P)
    if mode == STOPPER:
        new = STOPPER_SLIDING
    elif mode == FINGER_LINK:
        new = FINGER_LINK_SLIDING
    else:
        new = FINGERTIP_SLIDING
    # kinetic friction -mu sign(s) f_n keeps the sign of the rolling f_t
    return new + SLIP_NEG if ft > 0.0 else new


@njit(cache=True, error_model="numpy")
def point_values(mode, t, y, w, basis, P):
    """(x, y, vx, vy, spin, f_n, f_t, s) of the disk at state y in a contact mode (engine id)."""
    dy = np.zeros(N_STATE)
    rhs(mode, t, y, dy, w, basis, P)
    bx, by, bvx, bvy, spin = ball_from_state(mode, y, P)
    fn, ft, _ = forces(mode, y, dy, P)
    return bx, by, bvx, bvy, spin, fn, ft, slip_velocity(mode, y, P)


@njit(cache=True, error_model="numpy")
def link_gap(theta, bx, by, P):
    """Distance from the disk's rim to the link's rectangle, m (< 0: overlap).

    The link occupies 0 <= s <= L along e and -d/2 <= w <= d/2 across it.
    """
    c = math.cos(theta)
    s = math.sin(theta)
    sb = bx * c + by * s
    wb = -bx * s + by * c
    hd = 0.5 * P[P_D]
    L = P[P_L]
    dx = max(0.0, sb - L, -sb)
    dw = max(0.0, wb - hd, -hd - wb)
    if dx == 0.0 and dw == 0.0:
        # centre inside the bar: depth of the deepest point
        return -min(L - sb, sb, hd - wb, wb + hd) - P[P_R]
    return math.sqrt(dx * dx + dw * dw) - P[P_R]


@njit(cache=True, error_model="numpy")
def free_link_ddtheta(y, tau, P):
    """ddtheta, rad/s^2, of the link freed of the disk at state y under the command tau, N m.

    A stuck link (joint friction) stays stuck if its holding torque (gravity alone)
    is within joint_friction of the command, else breaks away (pitchbot.models.joint).
    """
    s_j = y[J_STATE]
    if P[P_JFRIC] != 0.0 and s_j == 0.0:
        s_j = joint.decide(tau - hold_torque(np.int64(FREE_LINK), y, P), P)
        if s_j == 0.0:
            return 0.0
    return free_link.acceleration(y[0], y[2], joint.moving_torque(tau, y[2], s_j, P), P)


@njit(cache=True, error_model="numpy")
def separation_acceleration(mode, t, y, w, basis, P):
    """Gap acceleration, m/s^2, of the disk and the link freed from each other at a contact state.

    At a candidate release the gap and its rate are zero, so its second
    derivative decides: > 0 the disk separates, <= 0 the free link moves into
    the free disk (the jump of the link's acceleration when the contact's
    tangential force vanishes can do that) and the release is not clean.
    With the contact's forces (f_n, f_t) removed the disk's acceleration changes
    by -(f_n n + f_t t) / m2 and the link's by dd = ddtheta_free - ddtheta_contact;
    along the contact normal that gives -f_n / m2 - arm * dd, with arm the
    normal component of z x (contact point): l on the face (l0 on the stopper),
    L sin(phi) - (d/2) cos(phi) at the tip corner.  The velocity terms are the
    same in both and cancel.  With joint losses each side has its own joint
    torque (a link stuck in contact may break away once freed of the disk).
    """
    tau = torque(t, w, basis, P[P_GAIN], P[P_TEND], P[P_HOLD])
    th = y[0]
    q = y[1]
    dth = y[2]
    dq = y[3]
    free = free_link.acceleration(th, dth, tau, P)
    if joint.has_losses(P):
        free = free_link_ddtheta(y, tau, P)
        tau, _ = joint_torque(mode, y, tau, P)  # the joint torque with the contact
    if mode >= FINGER_LINK_SLIDING:
        sigma = slip_sign(mode)
        pub = public_mode(mode)
        if pub == STOPPER_SLIDING:
            contact, _, fn = stopper_sliding.accelerations(th, dth, tau, sigma, P)
            arm = P[P_L0]
        elif pub == FINGER_LINK_SLIDING:
            contact, _, _, fn = finger_link_sliding.accelerations(th, q, dth, dq, tau, sigma, P)
            arm = q
        else:
            contact, _, _, fn = fingertip_sliding.accelerations(th, q, dth, dq, tau, sigma, P)
            arm = P[P_L] * math.sin(q) - 0.5 * P[P_D] * math.cos(q)
        return -fn / P[P_M2] - arm * (free - contact)
    if mode == STOPPER:
        contact = stopper.acceleration(th, dth, tau, P)
        fn, _, _ = stopper.contact_forces(th, dth, contact, P)
        arm = P[P_L0]
    elif mode == FINGER_LINK:
        contact, ddq = finger_link.accelerations(th, q, dth, dq, tau, P)
        fn, _ = finger_link.contact_forces(th, q, dth, dq, contact, ddq, P)
        arm = q
    else:
        contact, ddq = fingertip.accelerations(th, q, dth, dq, tau, P)
        fn, _ = fingertip.contact_forces(th, q, dth, dq, contact, ddq, P)
        arm = P[P_L] * math.sin(q) - 0.5 * P[P_D] * math.cos(q)
    return -fn / P[P_M2] - arm * (free - contact)


@njit(cache=True, error_model="numpy")
def _free_energy(th, dth, by, bvx, bvy, spin, P):
    """T + V, J, of the link alone (angle th, rate dth) and the free disk (height by,
    velocity (bvx, bvy), CCW spin)."""
    ink = P[P_I1] + P[P_M1] * P[P_RG1] ** 2
    t_kin = 0.5 * ink * dth * dth + 0.5 * P[P_M2] * (bvx * bvx + bvy * bvy) + 0.5 * P[P_I2] * spin * spin
    g = P[P_G]
    return t_kin + g * (P[P_M1] * P[P_RG1] * math.sin(th) + P[P_M2] * by)


@njit(cache=True, error_model="numpy")
def impact(th, dth, bx, by, bvx, bvy, spin, P, y):
    """Plastic re-contact of the free disk with the link; the contact mode it resumes, or -1.

    The disk centre (bx, by) is within the link by the re-contact tolerance.
    Where it meets the +n face (l0 <= l <= L) the finger-link contact resumes
    with l = the centre's coordinate along the link; beyond the tip, at the
    corner with 0 <= phi <= pi/2, the fingertip contact; anywhere else (the
    back or end face, inside the stopper) -1: the model cannot continue.
    The impulse acts at the contact point only: plastic along the normal
    (no rebound) and sticking along the tangent (the contact rolls at once,
    the rolling model's unbounded friction), so the mode's generalised
    momentum G^T M V (G the mode's velocity map into the link angle, disk
    centre and disk angle, M their masses) is kept; the disk is moved along
    the normal onto the surface (by at most the tolerance).  Writes the new
    state (theta, q2, dtheta, dq2) into y.
    """
    c = math.cos(th)
    s = math.sin(th)
    L = P[P_L]
    r = P[P_R]
    hd = 0.5 * P[P_D]
    a = r + hd
    m2 = P[P_M2]
    I2 = P[P_I2]
    IL = P[P_I1] + P[P_M1] * P[P_RG1] ** 2
    sb = bx * c + by * s  # along e
    wb = -bx * s + by * c  # along n
    ve = bvx * c + bvy * s
    vn = -bvx * s + bvy * c
    if P[P_L0] <= sb <= L and wb > 0.0:
        # p = l e + a n: dp/dtheta = l n - a e, dp/dl = e, disk angle: (1, -1/r)
        m11, m12, m22 = finger_link.mass_matrix(sb, P)
        b1 = IL * dth + m2 * (sb * vn - a * ve) + I2 * spin
        b2 = m2 * ve - I2 * spin / r
        mode = FINGER_LINK
        q = sb
    elif sb > L:
        phi = math.atan2(wb - hd, sb - L)
        if phi < 0.0 or phi > HALF_PI:
            return -1
        # p = P + r u: dp/dtheta = (L n - (d/2) e) + r u_perp, dp/dphi = r u_perp; disk angle (1, 1)
        cp = math.cos(phi)
        sp = math.sin(phi)
        up_e = -sp  # u_perp in the link frame
        up_n = cp
        v_up = ve * up_e + vn * up_n
        m11, m12, m22 = fingertip.mass_matrix(phi, P)
        b1 = IL * dth + m2 * (L * vn - hd * ve + r * v_up) + I2 * spin
        b2 = m2 * r * v_up + I2 * spin
        mode = FINGERTIP
        q = phi
    else:
        return -1
    det = m11 * m22 - m12 * m12
    y[0] = th
    y[1] = q
    y[2] = (m22 * b1 - m12 * b2) / det
    y[3] = (m11 * b2 - m12 * b1) / det
    if P[P_MU] < math.inf:
        return _coulomb_impact(mode, th, dth, bx, by, bvx, bvy, spin, P, y)
    return mode


@njit(cache=True, error_model="numpy")
def _coulomb_impact(mode, th, dth, bx, by, bvx, bvy, spin, P, y):
    """Bound the sticking impact of :func:`impact` (in y) by Coulomb's law; returns the mode.

    The impulse on the disk, m2 (v+ - v-), has a normal part J_n and a tangential
    part J_t at the contact point.  While |J_t| <= mu_static J_n the tangent sticks
    (y is kept).  Otherwise the tangential impulse is mu J_n sign(J_t) (the slip does
    not stop within the impact), J_n follows from the plastic normal condition alone,
    and the disk slides on in the sliding variant of the mode with its own spin y[4].
    Where that slide has no solution (Painleve) the contact jams: sticking is kept.
    """
    c = math.cos(th)
    s = math.sin(th)
    L = P[P_L]
    r = P[P_R]
    hd = 0.5 * P[P_D]
    m2 = P[P_M2]
    I2 = P[P_I2]
    IL = P[P_I1] + P[P_M1] * P[P_RG1] ** 2
    if mode == FINGER_LINK:
        nx = -s
        ny = c
        cx = y[1] * c - hd * s  # the contact point on the face
        cy = y[1] * s + hd * c
    else:
        nx = math.cos(th + y[1])
        ny = math.sin(th + y[1])
        cx = L * c - hd * s  # the tip corner
        cy = L * s + hd * c
    tx = -ny
    ty = nx
    _, _, vx1, vy1, _ = finger_link.ball_state(th, y[1], y[2], y[3], P) if mode == FINGER_LINK else \
        fingertip.ball_state(th, y[1], y[2], y[3], P)
    jn = m2 * ((vx1 - bvx) * nx + (vy1 - bvy) * ny)
    jt = m2 * ((vx1 - bvx) * tx + (vy1 - bvy) * ty)
    if jn <= 0.0 or abs(jt) <= P[P_MU_S] * jn:
        return mode  # inside the friction cone (or no compression to bound: the disk leaves)
    k = P[P_MU] if jt > 0.0 else -P[P_MU]
    fx = nx + k * tx  # the impulse's direction on the disk, per unit J_n
    fy = ny + k * ty
    # per unit J_n: link rate -(c x f)/IL, disk velocity f/m2; the normal velocity of the
    # disk's centre relative to the link's contact point, (v - dth z x c) . n, goes to zero
    cxf = cx * fy - cy * fx
    zcn = -cy * nx + cx * ny  # (z x c) . n
    v0 = bvx * nx + bvy * ny - dth * zcn
    v1 = (fx * nx + fy * ny) / m2 + cxf / IL * zcn
    jn_s = -v0 / v1
    dth_new = dth - jn_s * cxf / IL
    vx = bvx + jn_s * fx / m2
    vy = bvy + jn_s * fy / m2
    # the disk's spin: the tangential impulse at -r n from the centre, (-r n) x (k t) = -r k
    spin_new = spin - r * k * jn_s / I2
    if mode == FINGER_LINK:
        dq = vx * c + vy * s + (r + hd) * dth_new  # p = l e + (r + d/2) n
        new = FINGER_LINK_SLIDING
    else:
        ux = -math.sin(th + y[1])
        uy = math.cos(th + y[1])
        vcx = dth_new * (-L * s - hd * c)  # the corner's velocity
        vcy = dth_new * (L * c - hd * s)
        dq = ((vx - vcx) * ux + (vy - vcy) * uy) / r - dth_new
        new = FINGERTIP_SLIDING
    slip = finger_link_sliding.slip(y[1], dth_new, dq, spin_new, P) if mode == FINGER_LINK else \
        fingertip_sliding.slip(y[1], dth_new, dq, spin_new, P)
    if slip == 0.0 or not can_slide(mode, y, 1.0 if slip > 0.0 else -1.0, P):
        return mode  # the slide has no solution (Painleve): the contact jams and sticks
    y[2] = dth_new
    y[3] = dq
    y[4] = spin_new
    return new if slip > 0.0 else new + SLIP_NEG


@njit(cache=True, error_model="numpy")
def _ball_flight(t, t_rel, x, y, vx, vy, g):
    tau = t - t_rel
    return x + vx * tau, y + vy * tau - 0.5 * g * tau * tau


@njit(cache=True, error_model="numpy")
def _free_link_closed_form(t, t_rel, th, dth, P, c1, c2, f1r, f2r):
    """Link angle and rate at t after release in the horizontal plane, exactly.

    Without gravity the link alone obeys I theta'' = tau(t); integrating the
    command twice gives theta(t) = theta_r + dtheta_r (t - t_r)
    + (gain / I) [F2(t) - F2(t_r) - (t - t_r) F1(t_r)], with F1, F2 the first
    and second antiderivatives of sum_i w_i psi_i (erf terms), read from the
    combined piecewise Taylor tables c1, c2 (:func:`pitchbot.torque.combine_poly`).
    f1r, f2r hold F1, F2 at the release time.
    """
    k = P[P_GAIN] / (P[P_I1] + P[P_M1] * P[P_RG1] ** 2)
    n_p = int(P[P_NPIECES])
    inv_h = P[P_INV_H]
    f1 = poly_eval(t, c1, n_p, inv_h)
    f2 = poly_eval(t, c2, n_p, inv_h)
    tau_ = t - t_rel
    return th + dth * tau_ + k * (f2 - f2r - tau_ * f1r), dth + k * (f1 - f1r)


@njit(cache=True, error_model="numpy")
def _fill_pieces(w, basis, c1, c2, first, upto, t, n_p, inv_h):
    """Fill the combined F1, F2 tables (:func:`pitchbot.torque.combine_poly`) up to the piece of t.

    Pieces ``first..upto-1`` are filled; returns the new ``upto`` (pieces up to and
    including the one :func:`pitchbot.torque.poly_eval` reads at t).  Each piece is
    combined once, with the arithmetic of ``combine_poly``.
    """
    need = min(max(int(t * inv_h), first), n_p - 1) + 1
    if need > upto:
        combine_pieces(w, basis, np.int64(1), n_p, upto, need, c1)
        combine_pieces(w, basis, np.int64(2), n_p, upto, need, c2)
        return need
    return upto


@njit(cache=True, error_model="numpy")
def _recontact_horizontal(t_rel, th, dth, bx, by, bvx, bvy, w, basis, P, opts, out, rec, nrec, until_sep):
    """Re-contact check in the horizontal plane on the closed-form link motion.

    ``until_sep``: stop once the gap exceeds the tolerance (the separation test's
    look-ahead, which only asks whether the disk penetrates before it separates).

    The gap is sampled with strides of max(gap, RECONTACT_DS) of the disk's
    motion relative to the link (in the link's rotating frame), so samples
    crowd where the link is near the disk and thin out where it is far or
    moves with it.
    """
    t_end = P[P_TEND]
    tol = opts[OPT_RECONTACT_TOL]
    reach = math.sqrt(P[P_L] ** 2 + 0.25 * P[P_D] ** 2) + P[P_R]
    n = w.shape[0]
    n_p = int(P[P_NPIECES])
    inv_h = P[P_INV_H]
    first = min(max(int(t_rel * inv_h), 0), n_p - 1)
    c1_o = np.empty((n_p, POLY_ROWS))
    c2_o = np.empty((n_p, POLY_ROWS))
    ys_o = np.zeros(N_STATE)
    # ownerless views (pitchbot.engine.borrow): _fill_pieces and the closed form are
    # called at every sample, and counting the owned tables there cost 10 % of a batch
    c1 = borrow(c1_o)
    c2 = borrow(c2_o)
    ys = borrow(ys_o)
    # the combined tables are filled piece by piece as the check moves on (it seldom
    # runs long: the disk leaves the link's reach): pieces first..upto-1 are filled
    upto = _fill_pieces(w, basis, c1, c2, first, first, t_rel, n_p, inv_h)
    f1r = poly_eval(t_rel, c1, n_p, inv_h)
    f2r = poly_eval(t_rel, c2, n_p, inv_h)
    v_ball = math.sqrt(bvx * bvx + bvy * bvy)
    acc_max = 0.0
    for i in range(n):
        acc_max += abs(w[i])
    acc_max *= P[P_GAIN] / (P[P_I1] + P[P_M1] * P[P_RG1] ** 2)
    min_gap = 1e300
    t_hit = -1.0
    separated = False
    t = t_rel
    t_prev = t_rel
    while True:
        px = bx + bvx * (t - t_rel)
        py = by + bvy * (t - t_rel)
        rho2 = px * px + py * py
        if rho2 > reach * reach:
            if px * bvx + py * bvy > 0.0:
                break  # outside the reach and receding: never back
            gap = math.sqrt(rho2) - reach
            stride = max(gap, RECONTACT_DS) / (v_ball + 1e-9)
            separated = True
            if gap < min_gap:
                min_gap = gap
            if until_sep:
                break
        else:
            upto = _fill_pieces(w, basis, c1, c2, first, upto, t, n_p, inv_h)
            thk, dthk = _free_link_closed_form(t, t_rel, th, dth, P, c1, c2, f1r, f2r)
            gap = link_gap(thk, px, py, P)
            if gap > tol:
                separated = True
            if separated and gap < min_gap:
                min_gap = gap
            if separated and until_sep:
                break
            if gap < -tol:
                # any penetration counts, also one that starts at the release
                # (a disk that never separates); bisect to the crossing of -tol
                a = t_prev
                b = t
                for _ in range(200):
                    if b - a <= ROOT_XTOL * max(1.0, b):
                        break
                    m = 0.5 * (a + b)
                    thm, _ = _free_link_closed_form(m, t_rel, th, dth, P, c1, c2, f1r, f2r)
                    gm = link_gap(thm, bx + bvx * (m - t_rel), by + bvy * (m - t_rel), P)
                    if gm < -tol:
                        b = m
                    else:
                        a = m
                t = b
                t_hit = b
                out[O_TH_HIT], out[O_DTH_HIT] = _free_link_closed_form(b, t_rel, th, dth, P, c1, c2, f1r, f2r)
                out[O_HIT_EARLY] = 0.0 if separated else 1.0
                break
            # The stride may move the disk by at most max(gap, RECONTACT_DS) as seen from
            # the link: in the link's frame the bar stands still, so the gap (a distance to
            # it) changes no faster than the disk moves there.  That speed is |v_b - w x b|
            # now (w = dtheta, b the disk centre from the joint) and grows within the stride
            # by at most |w| v_b tau + acc_max tau (rho + v_b tau) (|dw/dt| <= acc_max): the
            # travel is below v0 s + a s^2 / 2 + acc_max v_b s^3 / 3, solved for s with the
            # cubic term bounded at the quadratic's root s1 >= s.
            rho = math.sqrt(rho2)
            vfx = bvx + dthk * py
            vfy = bvy - dthk * px
            v0 = math.sqrt(vfx * vfx + vfy * vfy) + 1e-9
            dist = max(gap, RECONTACT_DS)
            a = abs(dthk) * v_ball + acc_max * rho
            s1 = 2.0 * dist / (v0 + math.sqrt(v0 * v0 + 2.0 * a * dist))
            a += (2.0 / 3.0) * acc_max * v_ball * s1
            stride = 2.0 * dist / (v0 + math.sqrt(v0 * v0 + 2.0 * a * dist))
        if t >= t_end:
            break
        t_prev = t
        t = min(t_end, t + stride)
    if rec.shape[0] > 0:
        # a coarse record of the link after release, for plots
        m = 50
        upto = _fill_pieces(w, basis, c1, c2, first, upto, t, n_p, inv_h)
        for k in range(1, m + 1):
            tk = t_rel + (t - t_rel) * k / m
            ys[0], ys[2] = _free_link_closed_form(tk, t_rel, th, dth, P, c1, c2, f1r, f2r)
            nrec = _record(rec, nrec, tk, np.int64(FREE_LINK), ys)
    out[O_MIN_GAP] = min_gap
    out[O_T_RECONTACT] = t_hit
    out[O_T_CHECKED] = t
    out[O_RECONTACT] = 1.0 if t_hit >= 0.0 else 0.0
    keep_alive((c1_o, c2_o, ys_o))
    return nrec


@njit(cache=True, error_model="numpy")
def _gap_dense(s, t, h, t_rel, y, F, buf, bx, by, bvx, bvy, g, reach, P):
    """Link-disk gap at t + s h, the link angle from the step's DOP853 dense output F.

    (A cubic Hermite interpolant was used before: over the long steps of a free link
    its angle error reached ~5e-6 rad, a bracket of a penetration the exact link did
    not have, and hit times up to 1e-6 s off the reference's.)
    """
    px, py = _ball_flight(t + s * h, t_rel, bx, by, bvx, bvy, g)
    rho2 = px * px + py * py
    if rho2 > reach * reach:
        return math.sqrt(rho2) - reach  # out of reach: a lower bound is enough
    _dense_eval(t, h, y, F, t + s * h, buf, np.int64(N_ROLL))
    return link_gap(buf[0], px, py, P)


@njit(cache=True, error_model="numpy")
def _free_joint_event(t, y, f, h, K, y_new, f_new, w, basis, P, rtol, atol, tmp):
    """Stick / break-away of the link alone within an accepted step [t, t + h] (joint friction).

    Returns (h', s_j): the step shortened to the event located to the root (bisection
    to ROOT_XTOL, with y_new, f_new the state there) and the joint state after it;
    (h, y[J_STATE]) when there is none.  The stuck link's state does not move, so its
    break-away is where |tau(t) - tau_hold| first exceeds joint_friction.
    """
    s_j = y[J_STATE]
    if s_j != 0.0:
        if s_j * y_new[2] >= 0.0:
            return h, s_j
        a = 0.0
        b = h
        for _ in range(200):
            if b - a <= ROOT_XTOL * max(1.0, t + b):
                break
            m = 0.5 * (a + b)
            _step(np.int64(FREE_LINK), t, y, f, m, K, y_new, f_new, w, basis, P, rtol, atol, tmp)
            if s_j * y_new[2] < 0.0:
                b = m
            else:
                a = m
        _step(np.int64(FREE_LINK), t, y, f, b, K, y_new, f_new, w, basis, P, rtol, atol, tmp)
        y_new[2] = 0.0
        y_new[J_STATE] = 0.0
        tau = torque(t + b, w, basis, P[P_GAIN], P[P_TEND], P[P_HOLD])
        return b, joint.decide(tau - hold_torque(np.int64(FREE_LINK), y_new, P), P)
    hold = hold_torque(np.int64(FREE_LINK), y, P)
    tau = torque(t + h, w, basis, P[P_GAIN], P[P_TEND], P[P_HOLD])
    if abs(tau - hold) <= P[P_JFRIC]:
        return h, 0.0
    a = 0.0
    b = h
    for _ in range(200):
        if b - a <= ROOT_XTOL * max(1.0, t + b):
            break
        m = 0.5 * (a + b)
        tau = torque(t + m, w, basis, P[P_GAIN], P[P_TEND], P[P_HOLD])
        if abs(tau - hold) > P[P_JFRIC]:
            b = m
        else:
            a = m
    tau = torque(t + b, w, basis, P[P_GAIN], P[P_TEND], P[P_HOLD])
    for j in range(N_ROLL):
        y_new[j] = y[j]
    return b, joint.decide(tau - hold, P)


@njit(cache=True, error_model="numpy")
def _recontact(t_rel, th, dth, bx, by, bvx, bvy, w, basis, P, opts, work, out, rec, nrec, until_sep):
    """Integrate the link alone after release and sample the link-disk gap.

    ``until_sep``: stop at the first sample where the gap exceeds the tolerance
    (the separation test's look-ahead).
    """
    t_end = P[P_TEND]
    g = P[P_G]
    tol = opts[OPT_RECONTACT_TOL]
    rtol = opts[OPT_RTOL]  # the hit time of a grazing re-contact needs the link angle as exact as the modes
    atol = opts[OPT_ATOL]
    hmax = opts[OPT_HMAX]
    reach = math.sqrt(P[P_L] ** 2 + 0.25 * P[P_D] ** 2) + P[P_R]
    K = work[0:16]
    F = work[16:23]
    f = work[23]
    y_new = work[24]
    f_new = work[25]
    tmp = work[26]
    y = work[27]
    buf = work[30]
    y[0] = th
    y[1] = 0.0
    y[2] = dth
    y[3] = 0.0
    # y[J_STATE] is the joint state at the release (simulate_one sets it); a link
    # stuck in contact may break away once the disk is gone
    if P[P_JFRIC] != 0.0 and y[J_STATE] == 0.0:
        tau0 = torque(t_rel, w, basis, P[P_GAIN], P[P_TEND], P[P_HOLD])
        y[J_STATE] = joint.decide(tau0 - hold_torque(np.int64(FREE_LINK), y, P), P)
    t = t_rel
    h = 1e-3
    min_gap = 1e300
    t_hit = -1.0
    rhs(np.int64(FREE_LINK), t, y, f, w, basis, P)
    separated = False
    stop = False
    gap_prev = 0.0  # the gap at the last sample, m (0 at the release)
    while t < t_end:
        # can the disk still be reached?
        px, py = _ball_flight(t, t_rel, bx, by, bvx, bvy, g)
        qx = bvx
        qy = bvy - g * (t - t_rel)
        if g == 0.0:
            # straight line: once outside the reach and receding, never back
            if px * px + py * py > reach * reach and px * qx + py * qy > 0.0:
                break
        else:
            # parabola: below the reach and falling, or beyond it sideways and receding
            if py < -reach and qy < 0.0:
                break
            if abs(px) > reach and px * qx > 0.0:
                break
        h_eff = min(h, hmax, t_end - t)
        err = _step(np.int64(FREE_LINK), t, y, f, h_eff, K, y_new, f_new, w, basis, P, rtol, atol, tmp)
        if err >= 1.0:
            h = shrunk_step(h_eff, err)
            if h < 1e-14:
                break
            continue
        factor = grow_factor(err, np.bool_(False))  # (this loop never caps the growth)
        s_j_next = y[J_STATE]
        if P[P_JFRIC] != 0.0:
            h_eff, s_j_next = _free_joint_event(t, y, f, h_eff, K, y_new, f_new, w, basis, P, rtol, atol, tmp)
        # Sample the gap along the step, no further apart than RECONTACT_DS of
        # relative motion (the disk's travel plus the link's sweep at its reach);
        # theta comes from the step's dense output.
        _dense_setup(np.int64(FREE_LINK), t, y, f, h_eff, y_new, f_new, K, F, w, basis, P, tmp)
        v_ball = math.sqrt(bvx * bvx + bvy * bvy) + g * (t + h_eff - t_rel)
        sweep = abs(y_new[0] - y[0]) * reach + v_ball * h_eff
        nsub = min(1 + int(sweep / RECONTACT_DS), 1000)
        s_prev = 0.0
        s = 0.0
        while s < 1.0:
            # the next sample no further than max(gap, RECONTACT_DS) of relative motion on
            # (the gap cannot close faster): samples crowd near the link, thin out away from it
            s = min(1.0, s + max(1.0, gap_prev / RECONTACT_DS) / nsub)
            gap = _gap_dense(s, t, h_eff, t_rel, y, F, buf, bx, by, bvx, bvy, g, reach, P)
            gap_prev = gap
            if gap > tol:
                separated = True
            if separated and gap < min_gap:
                min_gap = gap
            if separated and until_sep:
                stop = True
                break
            if gap < -tol:
                # any penetration counts, also one that starts at the release;
                # bisect with the link state from an exact DOP853 step to each
                # trial time (the interpolant only found the bracket)
                a = s_prev
                b = s
                for _ in range(200):
                    if (b - a) * h_eff <= ROOT_XTOL * max(1.0, t + h_eff):
                        break
                    m = 0.5 * (a + b)
                    tm = t + m * h_eff
                    _step(np.int64(FREE_LINK), t, y, f, tm - t, K, y_new, f_new, w, basis, P, rtol, atol, tmp)
                    px, py = _ball_flight(tm, t_rel, bx, by, bvx, bvy, g)
                    if link_gap(y_new[0], px, py, P) < -tol:
                        b = m
                    else:
                        a = m
                t_hit = t + b * h_eff
                _step(np.int64(FREE_LINK), t, y, f, t_hit - t, K, y_new, f_new, w, basis, P, rtol, atol, tmp)
                out[O_TH_HIT] = y_new[0]
                out[O_DTH_HIT] = y_new[2]
                out[O_HIT_EARLY] = 0.0 if separated else 1.0
                h_eff = t_hit - t
                break
            s_prev = s
        nrec = _record(rec, nrec, t + h_eff, np.int64(FREE_LINK), y_new)
        t = t + h_eff
        for j in range(N_ROLL):
            y[j] = y_new[j]
            f[j] = f_new[j]
        if s_j_next != y[J_STATE] and t_hit < 0.0:
            y[J_STATE] = s_j_next
            if s_j_next == 0.0:
                y[2] = 0.0
            rhs(np.int64(FREE_LINK), t, y, f, w, basis, P)
        h = h_eff * factor
        if t_hit >= 0.0 or stop:
            break
    out[O_MIN_GAP] = min_gap
    out[O_T_RECONTACT] = t_hit
    out[O_T_CHECKED] = t
    out[O_RECONTACT] = 1.0 if t_hit >= 0.0 else 0.0
    return nrec


@njit(cache=True, error_model="numpy")
def _check_recontact(t_rel, th, dth, bx, by, bvx, bvy, w, basis, P, opts, work, out, rec, nrec, until_sep):
    """Run the re-contact check of the plane after a (candidate) release.

    ``until_sep`` True: only the separation test's look-ahead (stop once the gap
    exceeds the tolerance: a later re-contact is not asked for, the row stays
    unchecked); False: the whole check, to the end of the command or until the
    disk is out of the link's reach.
    """
    out[O_MIN_GAP] = 1e300
    out[O_T_RECONTACT] = -1.0
    out[O_RECONTACT] = 0.0
    if P[P_G] == 0.0 and P[P_HOLD] == 0.0 and not joint.has_losses(P):
        # the closed form assumes an undamped, frictionless joint; otherwise integrate
        return _recontact_horizontal(
            t_rel, th, dth, bx, by, bvx, bvy, w, basis, P, opts, out, rec, nrec, until_sep
        )
    return _recontact(t_rel, th, dth, bx, by, bvx, bvy, w, basis, P, opts, work, out, rec, nrec, until_sep)


@njit(cache=True, error_model="numpy")
def joint_reset(mode, t, y, w, basis, P, dy):
    """Set the joint state y[J_STATE] after a reset or at rest (joint friction only).

    A turning link keeps (or takes) the sign of dtheta; at dtheta = 0 the stick rule of
    :mod:`pitchbot.models.joint` decides: stuck (0), or breaking away (+-1).
    """
    if P[P_JFRIC] == 0.0:
        return
    if y[2] > 0.0:
        y[J_STATE] = 1.0
    elif y[2] < 0.0:
        y[J_STATE] = -1.0
    else:
        y[J_STATE] = 0.0
        rhs(mode, t, y, dy, w, basis, P)
        y[J_STATE] = joint.decide(dy[J_STATE], P)


@njit(cache=True, error_model="numpy")
def simulate_one(w, basis, P, opts, out, seq, seq_t, rec):
    """Simulate one throw through the hybrid machine from t = 0; returns recorded rows
    (see :func:`simulate_from`).

    pitchbot's own callers use ``simulate_from(..., np.zeros(0))``, the same throw: each
    compiled wrapper level re-optimizes the whole engine it links in (about 10 s of the
    first compile), so the wrapper is compiled only when something calls it.
    """
    return simulate_from(w, basis, P, opts, out, seq, seq_t, rec, np.zeros(0))


@njit(cache=True, error_model="numpy")
def simulate_from(w, basis, P, opts, out, seq, seq_t, rec, start):
    """Simulate one throw through the hybrid machine; returns recorded rows.

    :func:`simulate_in` on work arrays of its own (see there; it sets them to zero).
    """
    work = np.empty((N_WORK, N_STATE))
    fstate = np.empty(2)
    y = np.empty(N_STATE)
    return simulate_in(w, basis, P, opts, out, seq, seq_t, rec, start, work, fstate, y)


@njit(cache=True, error_model="numpy")
def simulate_in(w, basis, P, opts, out, seq, seq_t, rec, start, work_owner, fstate_owner, y_owner):
    """Simulate one throw through the hybrid machine; returns recorded rows.

    ``work_owner`` (N_WORK x N_STATE), ``fstate_owner`` (2), ``y_owner`` (N_STATE):
    work arrays, set to zero here first (a batch driver reuses them from throw to throw).

    ``start`` empty: from t = 0.  Otherwise a hand-off state (``R_*`` layout,
    ``N_RESUME`` entries) of a throw another driver (the lockstep engine) has
    integrated so far, at an accepted step inside a rolling mode, with
    ``seq``/``seq_t`` holding its sequence: the throw goes on from there
    exactly as it would have here (the same steps, bit for bit).

    The energy account: a rolling segment dissipates nothing, so the motor's
    work over it is the change of T + V across it; a sliding segment
    integrates the work and the friction loss as states y[5], y[6]; the
    kinetic energy lost in a plastic stopper impact is counted in
    ``O_IMPACT_LOSS`` and in ``O_DISSIPATED`` (the other resets keep the
    state, up to the root finder's tolerance at a sliding-to-rolling switch).
    """
    resumed = start.shape[0] >= N_RESUME
    # ownerless views below this call: no reference counting in the hot path (pitchbot.engine.borrow)
    w = borrow(w)
    basis = borrow(basis)
    P = borrow(P)
    opts = borrow(opts)
    out = borrow(out)
    seq = borrow(seq)
    seq_t = borrow(seq_t)
    rec = borrow(rec)
    for i in range(out.shape[0]):
        out[i] = 0.0
    if not resumed:
        for i in range(seq.shape[0]):
            seq[i] = -1
            seq_t[i] = 0.0
    out[O_MIN_GAP] = 1e300
    out[O_T_RECONTACT] = -1.0
    out[O_T_SLIDE] = -1.0
    work = borrow(work_owner)
    fstate = borrow(fstate_owner)
    y = borrow(y_owner)
    for i in range(N_WORK):
        for j in range(N_STATE):
            work[i, j] = 0.0
    fstate[0] = 0.0
    fstate[1] = 0.0
    for j in range(N_STATE):
        y[j] = 0.0
    t = 0.0
    y[0] = P[P_THETA0]
    y[1] = P[P_L0]
    t_end = P[P_TEND]
    mode = np.int64(STOPPER)
    nseg = 0
    seq[0] = mode
    seq_t[0] = 0.0
    nseg = 1
    h = 1e-3
    nrec = _record(rec, np.int64(0), t, mode, y)
    status = ST_NO_RELEASE
    total_steps = 0
    released = False
    _, v_start = mode_energy(mode, y, P)
    lost = 0.0
    slide_time = 0.0
    dys = work[28]
    check = opts[OPT_RECONTACT] != 0.0
    go_on = opts[OPT_ON_RECONTACT] != 0.0
    n_impacts = 0
    n_nonsep = 0
    t_first_hit = -1.0
    bx = by = bvx = bvy = spin = math.nan
    th_rel = dth_rel = math.nan
    n_joint = 0
    rejected = np.bool_(False)  # not a literal (test_compile_signatures)
    pre_err = -1.0
    located = resumed and start[R_EVENT] >= 0.0  # the hand-off is at the mode's event (R_EVENT)
    if resumed:
        mode = int(start[R_MODE])
        t = start[R_T]
        h = start[R_H]
        for j in range(N_STATE):
            y[j] = start[R_Y + j]
        nseg = int(start[R_NSEG])
        total_steps = int(start[R_STEPS])
        rejected = start[R_REJECTED] != 0.0
        pre_err = start[R_ERR]
        if pre_err >= 0.0:
            for k in range(13):
                for j in range(N_ROLL):
                    work[k, j] = start[R_K + k * N_ROLL + j]
            for j in range(N_ROLL):
                work[24, j] = start[R_YNEW + j]
        fstate[0] = start[R_FN_MAX]
        fstate[1] = start[R_PEAK]
    else:
        y[J_STATE] = 1.0
        joint_reset(mode, t, y, w, basis, P, dys)  # at rest: stuck until the command beats the friction
    # (tk, vk) = mode_energy(mode, y, P) of the current mode and state while energy_at_y holds (a rolling
    # segment's end, until the state or the mode changes): the energies of a state are computed once
    tk = vk = 0.0
    energy_at_y = False
    while True:
        t_in = t
        entered = False  # (tk, vk) are the energies of the entry state
        if resumed:
            t_in = start[R_T_IN]  # the mode was entered before the hand-off
            e_in = start[R_E_IN]
            resumed = False
        elif mode < FINGER_LINK_SLIDING:
            tk, vk = mode_energy(mode, y, P)
            e_in = tk + vk
            entered = True
        if located:
            # the other driver's _integrate_mode ended at this event (t, y, h, fstate: the hand-off's)
            located = False
            event = int(start[R_EVENT])
            nsteps = 0
            nrec = _record(rec, nrec, t, mode, y)
        else:
            event, t, h, nrec, nsteps = _integrate_mode(
                mode, t, y, h, t_end, w, basis, P, opts, work, fstate, rec, nrec, t_in == 0.0, rejected,
                pre_err,
            )  # fmt: skip
        rejected = np.bool_(False)
        pre_err = -1.0
        total_steps += nsteps
        if mode < FINGER_LINK_SLIDING:
            if not (entered and nsteps == 0):
                # (with no step _integrate_mode left y as it was: its energies are the entry's, and the
                # release at the fingertip's entry check, most of a vertical batch's, needs them once)
                tk, vk = mode_energy(mode, y, P)
            y[5] += tk + vk - e_in  # rolling: no loss, work = change of T + V
            energy_at_y = True
        else:
            slide_time += t - t_in
            energy_at_y = False
        if event == -1:
            status = ST_NO_RELEASE
            break
        if event == -2:
            status = ST_STEP_FAILURE
            break
        if event == 4:
            # joint friction: the turning link stopped (dtheta = 0 at the root), or the
            # stuck one breaks away; the contact mode goes on
            n_joint += 1
            if n_joint > MAX_JOINT_EVENTS:
                status = ST_CHATTER
                break
            if y[J_STATE] != 0.0:
                y[2] = 0.0
            else:
                rhs(mode, t, y, dys, w, basis, P)
                y[J_STATE] = 1.0 if dys[J_STATE] > 0.0 else -1.0
                continue
            joint_reset(mode, t, y, w, basis, P, dys)
            continue
        if event == 5:
            status = ST_PAINLEVE  # the slide's equations are losing their solution
            break
        if event == 0:
            # A candidate release.  It is a release only if the freed disk and
            # link separate: the look-ahead of the re-contact check decides
            # (a penetration deeper than the tolerance before the gap ever
            # opened beyond it: not separated); the gap's second derivative
            # screens (> 0: the gap opens at once, the look-ahead is needed
            # only for the re-contact check).
            sep = separation_acceleration(mode, t, y, w, basis, P)
            out[O_SEP_ACC] = sep
            bx, by, bvx, bvy, spin = ball_from_state(mode, y, P)
            th_rel = y[0]
            dth_rel = y[2]
            t_rel = t
            # the disk never moved: released at t = 0, or from a link stuck (joint friction) since then
            at_rest = rolling_of(mode) == STOPPER and (t == 0.0 or (P[P_JFRIC] != 0.0 and y[2] == 0.0
                                                                    and bvx == 0.0 and bvy == 0.0))
            t_hit = -1.0
            out[O_HIT_EARLY] = 0.0
            if check or sep <= 0.0:
                work[27, J_STATE] = y[J_STATE]  # the link alone starts in the joint state of the release
                # without the check only the look-ahead: up to the separation
                nrec = _check_recontact(
                    t, y[0], y[2], bx, by, bvx, bvy, w, basis, P, opts, work, out, rec, nrec, not check
                )
                t_hit = out[O_T_RECONTACT]
            stuck = t_hit >= 0.0 and out[O_HIT_EARLY] != 0.0
            if t_hit >= 0.0 and t_first_hit < 0.0 and (stuck or check):
                t_first_hit = t_hit
            if stuck:
                n_nonsep += 1
            elif t_hit >= 0.0 and not check:
                t_hit = -1.0  # a re-contact after separation, not asked for
                out[O_RECONTACT] = 0.0
                out[O_T_RECONTACT] = -1.0
            if t_hit < 0.0 or (not go_on and not stuck):
                # free for good (or a re-contact only flagged): a release, or the
                # disk left where it lay at t = 0
                released = True
                status = ST_LEFT_AT_REST if at_rest else rolling_of(mode)  # ST_REL_* = rolling ids
                break
            if not go_on:
                status = ST_NO_CLEAN_RELEASE
                break
            energy_at_y = False  # the impact below changes the state
            # the link meets the disk again: plastic impact, contact resumes
            sh = t_hit - t_rel
            g = P[P_G]
            # energy: the link alone under the motor from the release to the hit
            # (no loss), then the impact's loss
            tk, vk = mode_energy(mode, y, P)
            e_hit = _free_energy(out[O_TH_HIT], out[O_DTH_HIT], by + bvy * sh - 0.5 * g * sh * sh,
                                 bvx, bvy - g * sh, spin, P)  # fmt: skip
            e_rel = tk + vk
            for j in range(N_ROLL + 1):
                dys[j] = y[j]  # the release state, kept should the model stop here
            new_mode = impact(
                out[O_TH_HIT], out[O_DTH_HIT], bx + bvx * sh, by + bvy * sh - 0.5 * g * sh * sh,
                bvx, bvy - g * sh, spin, P, y,
            )  # fmt: skip
            if new_mode >= 0:
                y[5] += e_hit - e_rel
                tk, vk = mode_energy(new_mode, y, P)
                lost += e_hit - tk - vk
            else:
                for j in range(N_ROLL + 1):
                    y[j] = dys[j]  # the account closes at the candidate release
            t = t_hit
            if new_mode < 0:
                status = ST_NO_CLEAN_RELEASE
                break
            if nseg + 2 > MAX_SEGMENTS:
                status = ST_CHATTER
                break
            joint_reset(new_mode, t, y, w, basis, P, work[29])
            n_impacts += 1
            seq[nseg] = FREE_LINK
            seq_t[nseg] = t_rel
            nseg += 1
            mode = new_mode
            seq[nseg] = public_mode(mode)
            seq_t[nseg] = t
            nseg += 1
            if mode >= FINGER_LINK_SLIDING and out[O_T_SLIDE] < 0.0:
                out[O_T_SLIDE] = t  # a Coulomb impact that could not stick
            out[O_RECONTACT] = 0.0
            out[O_T_RECONTACT] = -1.0
            out[O_MIN_GAP] = 1e300
            h = 1e-4
            nrec = _record(rec, nrec, t, mode, y)
            continue
        pub = public_mode(mode)
        t_before = 0.0
        if event == 2:
            # the kinetic energy an impact on the stopper takes
            t_before = tk if energy_at_y else mode_energy(mode, y, P)[0]
        energy_at_y = False  # the switch below changes the state
        new_mode = -1
        if event == 3:
            if mode < FINGER_LINK_SLIDING:
                new_mode = _start_sliding(mode, t, y, w, basis, P, dys)
            else:
                new_mode = rolling_of(mode)  # the slip reached zero
        elif pub == STOPPER or pub == STOPPER_SLIDING:
            # the stopper reaction reached zero: the disk leaves the stopper
            new_mode = FINGER_LINK if pub == STOPPER else mode - STOPPER_SLIDING + FINGER_LINK_SLIDING
            y[1] = P[P_L0]
            y[3] = 0.0
        elif pub == FINGER_LINK or pub == FINGER_LINK_SLIDING:
            if event == 1:
                dl = y[3]
                y[1] = HALF_PI
                y[3] = -dl / P[P_R]
                if pub == FINGER_LINK:
                    new_mode = FINGERTIP
                else:
                    # s_tip = -s_face at the corner: the slip keeps its direction in space
                    new_mode = FINGERTIP_SLIDING + (0 if mode >= SLIP_NEG else SLIP_NEG)
                    if slide_margin(new_mode, y, P) < PAINLEVE_MARGIN:
                        # the slide cannot go on round the tip (Painleve, mu > ~8)
                        status = ST_PAINLEVE
                        break
            else:
                new_mode = _stopper_impact(pub, y, P)
        else:
            status = ST_WRAPPED if event == 1 else ST_ROLLED_BACK
            break
        if event == 2 and (pub == FINGER_LINK or pub == FINGER_LINK_SLIDING):
            t_after, _ = mode_energy(new_mode, y, P)
            lost += t_before - t_after  # plastic impact on the stopper
        if nseg >= MAX_SEGMENTS:
            status = ST_CHATTER
            break
        if new_mode >= FINGER_LINK_SLIDING and out[O_T_SLIDE] < 0.0:
            out[O_T_SLIDE] = t
        mode = new_mode
        if P[P_JFRIC] != 0.0 and (event == 2 or y[J_STATE] == 0.0):
            # the impact changed dtheta, or the new mode holds the stuck link
            joint_reset(mode, t, y, w, basis, P, dys)
        seq[nseg] = public_mode(mode)
        seq_t[nseg] = t
        nseg += 1
        nrec = _record(rec, nrec, t, mode, y)
    out[O_STATUS] = status
    out[O_N_SEG] = nseg
    out[O_N_STEPS] = total_steps
    out[O_PEAK_RATIO] = fstate[1]
    out[O_FN_MAX] = fstate[0]
    out[O_T_RELEASE] = t
    t_fin, v_fin = (tk, vk) if energy_at_y else mode_energy(mode, y, P)
    out[O_WORK] = y[5]
    out[O_KINETIC] = t_fin
    out[O_POTENTIAL] = v_fin - v_start
    out[O_IMPACT_LOSS] = lost
    out[O_DISSIPATED] = y[6] + lost
    out[O_SLIDE_TIME] = slide_time
    out[O_N_IMPACTS] = n_impacts
    out[O_N_NONSEP] = n_nonsep
    if n_impacts > 0 or n_nonsep > 0:
        # the throw's re-contact flag: the link met the disk after some candidate
        # release (flagged, continued through, or where the disk never got free)
        out[O_RECONTACT] = 1.0
        out[O_T_RECONTACT] = t_first_hit
    if released and status != ST_LEFT_AT_REST:
        out[O_T_RELEASE] = t_rel
        out[O_X] = bx
        out[O_Y] = by
        out[O_VX] = bvx
        out[O_VY] = bvy
        out[O_SPIN] = spin
        out[O_THETA_REL] = th_rel
        out[O_DTHETA_REL] = dth_rel
    else:
        out[O_X] = math.nan
        out[O_Y] = math.nan
        out[O_VX] = math.nan
        out[O_VY] = math.nan
        out[O_SPIN] = math.nan
    # the owners of the borrowed work arrays live to here (numba frees an array after its last use)
    keep_alive((work_owner, fstate_owner, y_owner))
    return nrec


@njit(parallel=True, cache=True, error_model="numpy")
def simulate_many(W, basis, P, opts, out, seq, seq_t, starts):
    """Simulate every row of W (N x n_weights) in parallel into out/seq/seq_t.

    ``starts``: (0, N_RESUME), every throw from t = 0; or (N, N_RESUME), the
    hand-off states of the lockstep engine's blocks (:func:`simulate_from`'s
    ``start``, ``R_*`` layout, with seq/seq_t holding the sequence so far): row i
    goes on from starts[i], or from t = 0 where starts[i, R_MODE] < 0.
    """
    n = W.shape[0]
    # Rows are visited in a scattered order (k -> k * ROW_STRIDE mod n, a
    # permutation when the two are coprime) so that the threads' static shares
    # of an ordered grid cost the same; each row's result does not depend on it.
    stride = ROW_STRIDE if n % ROW_STRIDE != 0 else 1
    # SLICES slices of rows, each with its work arrays (simulate_in zeroes them for each throw); not
    # numba.get_num_threads(): a ctypes global in a jitted function stops numba caching it
    nslices = min(n, SLICES)
    # ownerless views (pitchbot.engine.borrow): the rows handed to simulate_in are then views without a
    # reference count, not atomic increments and decrements a throw.  With the next row's prefetch below
    # and simulate_in's energies computed once a state, the lockstep engine's second pass ran 14-18 %
    # faster vertical and 19-20 % horizontal, the same numbers (stop 35, 20,000 throws, one thread)
    Wb = borrow(W)
    bb = borrow(basis)
    Pb = borrow(P)
    ob = borrow(opts)
    outb = borrow(out)
    sqb = borrow(seq)
    stb = borrow(seq_t)
    stsb = borrow(starts)
    resuming = stsb.shape[0] > 0  # hand-off states given (the lockstep engine's second pass)
    for c in prange(nslices):
        rec = np.zeros((0, 7))
        fresh = np.zeros(0)
        work = np.empty((N_WORK, N_STATE))
        fstate = np.empty(2)
        y = np.empty(N_STATE)
        recb = borrow(rec)
        freshb = borrow(fresh)
        workb = borrow(work)
        fsb = borrow(fstate)
        yb = borrow(y)
        for k in range(c * n // nslices, (c + 1) * n // nslices):
            i = (k * stride) % n
            # the next row's cache lines, asked for now (pitchbot.engine.prefetch): a throw released at
            # the hand-off does little more than read and write its row
            i_next = ((k + 1) * stride) % n
            if resuming:
                prefetch(stsb, i_next, R_MODE)
                prefetch(stsb, i_next, R_MODE + 8)
                prefetch(stsb, i_next, R_MODE + 16)
                prefetch(stsb, i_next, R_EVENT)
            for j in range(0, N_OUT, 8):
                prefetch(outb, i_next, j)
            prefetch(outb, i_next, N_OUT - 1)
            prefetch(sqb, i_next, 0)
            prefetch(stb, i_next, 0)
            prefetch(Wb, i_next, 0)
            if resuming and stsb[i, R_MODE] >= 0.0:
                simulate_in(Wb[i], bb, Pb, ob, outb[i], sqb[i], stb[i], recb, stsb[i], workb, fsb, yb)
            else:
                simulate_in(Wb[i], bb, Pb, ob, outb[i], sqb[i], stb[i], recb, freshb, workb, fsb, yb)
        keep_alive((rec, fresh, work, fstate, y))
    keep_alive((W, basis, P, opts, out, seq, seq_t, starts))
