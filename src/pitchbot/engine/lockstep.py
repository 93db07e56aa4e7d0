"""The lockstep batch engine: throws advance together in blocks of lanes.

A block holds up to ``LANES`` throws; each pass is one DOP853 step of the
group of its lanes at one time t, each with the step size h its own rule asks
for (on the face with no joint losses, the usual step; else the lanes asking for
one h), laid
out as a struct of arrays (rows state entries, columns lanes) so the stage sums
run as plain loops over the lanes (on the face with no joint losses, one vector
loop a step: :func:`_face_block_step` and the generated
:mod:`pitchbot.engine.face_step`; else :func:`_block_step`), and the torque command of each stage is
evaluated once for each class of lanes with the same h: its basis terms (:func:`basis_values`, the
exponentials of the RBF family) at the shared stage time, then one dot
product with each lane's weights (:func:`weighted_torque`).  The right-hand
side is :func:`core.rhs_at_torque`, the body of :func:`core.rhs`, so the
physics has one source; the guards, the friction record and the energies are
:mod:`pitchbot.engine.core`'s, so new parameters in ``P``, new torque
families in ``w``/``basis`` (a family :func:`basis_values` does not know is
evaluated per lane with :func:`pitchbot.torque.torque`) and changes to the
modes reach this engine unchanged.

What the block does itself is only the plain part of a throw: accepted steps
inside a rolling mode entered at t = 0 whose guards stay positive, and the
stopper -> finger-link switch at t = 0 (the stopper's entry check, where the
first torque lifts the disk off the stopper at once).  A step whose normal
force comes near zero (below the screening level of :func:`core._integrate_mode`)
has its guards checked at interior points of the step as there: on the face
with mu = inf and no joint friction the block does that itself, for all such
lanes of a pass at once, whatever mode the pass's other lanes are in
(:func:`_block_samples`: the interpolant, the samples' guards and forces, the
friction ratio at the floor's crossing), and a lane leaves only where a guard
crosses inside the step.  A lane on the face there (mu = inf, no joint friction)
whose step one guard crosses (at the step's end, or in the sub-interval between
two samples) leaves with its event located by the block: its step waits in the
block's pending lanes, whose events :func:`_locate_pending` locates at the end of
the block, all at once (the interpolant, :func:`core._locate`'s Illinois
iteration lane by lane in step, the state and the force record at the root), and
its hand-off state is the one :func:`core._integrate_mode` returns at the event
(``core.R_EVENT``: the scalar path goes on from the event, the switch to the
fingertip or the release).

Every lane takes the steps its own error rule asks for, on the engine's dyadic
step grid (:func:`core.grid_step`: steps h_max / 2**k from multiples of
themselves), so throws meet: each pass steps the lanes at the earliest lane
time, each with its own step, in classes by step size (where the pass takes one
step size: off the face or with joint losses, the lanes that ask for the step
most of them ask for, the others in later passes); a lane that took a smaller
step catches up with the others at a grid point (the block's lanes keep their
own times).  One pass for all the classes at t, not one a class (stop 33; 20,000
throws): 149 passes a vertical block became 106 (55 lanes a pass on average, now 79),
86 horizontal 73 (90 lanes, now 107).  With the scalar engine on the
same grid and the same arithmetic in the same order (the basis terms are
``torque``'s own recurrence, summed in its order), every throw is the scalar
engine's bit for bit (tested) on every status, mode sequence, release value,
step count and energy.  A lane whose error rejects a step retries from the same
time with the smaller step the scalar rule takes (and, as there, does not grow
the step after the retry; a lane that leaves before that hands the flag over in
``R_REJECTED``).  Otherwise a lane leaves the block at its last accepted state, to be
finished by the scalar path, when a guard crosses (off the face or with friction,
or two guards in one step) or the step is screened near release off the face or with friction
(the scalar path takes over the step the block has just taken: its
stages, solution and error norm travel in its hand-off state,
``core.R_ERR``/``R_K``/``R_YNEW``), the step would end the command at t_end, or
the step size underflows (those two the scalar path takes again; ``stats``
records which: ``S_LEAVE``).  A batch runs in two passes (:func:`run_lockstep`):
the blocks write every throw's hand-off state into a buffer, then
:func:`core.simulate_many` finishes every throw from it in parallel, exactly as
:func:`core.simulate_one` would go on (event location to the root, the release
look-ahead, the re-contact check, impacts, every option in ``opts``).  The second
pass is the scalar batch engine's own compiled entry point, so this module does
not link a copy of the scalar path into its own compile.

``share_floor`` (``batch_engine="shared"``: ``SHARE_FLOOR``) lets a lane whose
own step is at most 1/share_floor larger than a group's join it and take the
group's shorter step; the grid's steps differ by 2x, so at ``SHARE_FLOOR`` = 0.7
no lane does and "shared" is "lockstep" (it used to share steps off the grid at
the cost of the last digits).  A robot with joint friction runs scalar (its
stick state starts there: :class:`pitchbot.simulate.BatchSimulator`).

Measured (``benchmarks/engine.py``, 100,000 paper-range throws on each plane's
default robot; figures and load in the closing notes of issue 13): the lane loops
(the face step, cos/sin (:func:`pitchbot.models.trig.cos_sin_inline`), guards,
the screened steps' samples, the pending lanes' interpolants and root iterations)
compile to the CPU's vector code (AVX-512 where it has it; the machine of stops 28-29,
an AMD EPYC of family 25, has AVX2: 4 doubles); the fingertip phase, the release
look-ahead and the re-contact check stay on the scalar path.  What the second pass does
(stop 35, 20,000 paper-range throws, mu = inf, check off): most throws need no step there.
87 % of a vertical batch leave the block at the face's end and are released at the
fingertip's entry check (the switch, the entry's right-hand side and guards, the
separation test, the ball state, the energies: about 1.0 us a throw on one thread since
stop 35, 1.45-1.6 before); the 7 % that roll back onto the stopper (an impact, then steps
from a time off the grid) take most of the rest.  A horizontal batch: 51 % released at the
hand-off on the face, 48 % at the fingertip's entry check, almost no steps.  So the second
pass is a throw's fixed cost, not its integration.  A batch runs 3.7-4.1x
the scalar engine's throughput horizontal and 3.35-3.4x vertical without the re-contact
check (stop 31, ``benchmarks/engine.py``, two threads, two runs: 206,000-214,000 and
145,000-146,000 throws/s; stop 30: 3.2-3.4x and 2.9-3.3x, before :func:`run_lockstep`'s
chunks of equal size; stop 32, three runs on a busier host: 3.6-3.8x and 2.8-3.7x; stop 33,
with a pass for all the classes at t, three runs at load 0.5-1.9: 2.9-3.3x and 2.9-3.7x), bit for bit.
``AUTO_USES_LOCKSTEP`` is on.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit, prange
from numba.np.unsafe.ndarray import to_fixed_tuple

from pitchbot.engine import core, face_step
from pitchbot.engine.borrow import borrow, keep_alive
from pitchbot.engine.core import (
    GUARD_SAMPLES,
    GUARD_SCREEN,
    J_STATE,
    N_GUARD,
    N_RESUME,
    N_ROLL,
    N_STATE,
    OPT_ATOL,
    OPT_FRICTION_FLOOR,
    OPT_HMAX,
    OPT_RTOL,
    R_E_IN,
    R_ERR,
    R_EVENT,
    R_FN_MAX,
    R_H,
    R_K,
    R_MODE,
    R_NSEG,
    R_PEAK,
    R_REJECTED,
    R_STEPS,
    R_T,
    R_T_IN,
    R_Y,
    R_YNEW,
    ROOT_XTOL,
    ROW_STRIDE,
    mode_energy,
    rhs,
    rhs_at_torque,
    rolling_rates,
)
from pitchbot.engine.face_step import face_step_horizontal, face_step_vertical
from pitchbot.engine.tableau import A_EXTRA, C_EXTRA, E3, E5, A, B, C, D
from pitchbot.models import finger_link, joint
from pitchbot.models.common import (
    FINGER_LINK,
    P_G,
    P_GAIN,
    P_HOLD,
    P_JFRIC,
    P_L,
    P_L0,
    P_MU,
    P_SIZE,
    P_TEND,
    P_THETA0,
    STOPPER,
)
from pitchbot.models.trig import cos_sin_inline
from pitchbot.torque import torque

__all__ = [
    "AUTO_SHARES_STEPS",
    "AUTO_USES_LOCKSTEP",
    "CHUNK",
    "LANES",
    "MIN_BATCH",
    "SHARE_FLOOR",
    "run_lockstep",
    "simulate_many_lockstep",
]

LANES = 256  # throws a block (256 ran 2-16 % faster than 128 on 2 cores, both planes: stop 26)
PAD = 8  # a group of more lanes than this is padded to a multiple of it (AVX-512's doubles; 2 AVX2 vectors)
MIN_BATCH = 512  # batches smaller than this run on the scalar path (pitchbot.simulate.BatchSimulator)
# Whether batch_engine="auto" takes this engine for batches of MIN_BATCH or more, and then
# with share_floor SHARE_FLOOR (the same numbers on the step grid) or 1.
AUTO_USES_LOCKSTEP = True
AUTO_SHARES_STEPS = False
H_START = 1e-3  # first step of a throw, s (as core.simulate_one)
# share_floor of batch_engine="shared" (passed at run time: no recompile): a lane whose own
# step-size rule asks for less than this fraction of the block's largest step leaves the
# block; the others take the smallest step they ask for ("lockstep": 1, bit for bit).
SHARE_FLOOR = 0.7

# per-lane statistics (stats rows of simulate_many_lockstep)
S_BLOCK_STEPS = 0  # trial steps taken in the block
S_HANDOFF_T = 1  # time the lane left the block, s (-1: finished from t = 0 by the scalar path)
S_LEAVE = 2  # why it left: one of the LEAVE_* codes
S_REJECTED = 3  # rejected trial steps retried inside the block
S_SAMPLED = 4  # screened steps whose interior guards the block sampled (_block_samples)
S_FLOOR = 5  # crossings of the friction floor located inside the block (in those steps)
N_STATS = 6
# reasons a lane leaves the block for the scalar path (stats column S_LEAVE)
LEAVE_REJECTED = 0  # its rejected steps shrank the step size below core.step_underflow (a step failure)
LEAVE_SCREENED = 1  # the step's normal force came near zero off the face or with friction (sampled there)
LEAVE_CROSSING = 2  # a guard crossed in the step (an event to locate)
LEAVE_END = 3  # the step would end the command at t_end
LEAVE_ENTRY = 4  # a mode's entry check at t = 0 fired (the lane never entered the block)
LEAVE_LOCATED = 5  # a guard crossed on the face and the block located the event (_locate_pending)
LEAVE_NAMES = ("rejected", "screened", "crossing", "end", "entry", "located")
# relative: how far from a step of the grid a lane's step size from _quick_next_step must be for the
# block to keep it as it is (the square roots' power is within ~3 ulp, 7e-16, of libm's pow)
GRID_MARGIN = 1e-12


@njit(cache=True, error_model="numpy")
def _hand_off(mode, t, h, rejected, pre_err, y, e_in, nseg, steps, fst, start):
    """Write the hand-off state of a throw leaving the block into its row ``start`` (``core.R_*`` layout).

    (t, y): its last accepted state in ``mode``; h the step its rule asks for next;
    ``rejected``: the last trial from t was rejected; ``pre_err`` >= 0: that trial step
    was taken in the block, accepted with this error norm, its stages and solution
    already in ``start`` (core.R_K, core.R_YNEW); < 0: none.  :func:`core.simulate_many`
    finishes the throw from it.
    """
    start[R_MODE] = mode
    start[R_ERR] = pre_err
    start[R_REJECTED] = 1.0 if rejected else 0.0
    start[R_T] = t
    start[R_H] = h
    start[R_E_IN] = e_in
    start[R_T_IN] = 0.0
    start[R_NSEG] = nseg
    start[R_STEPS] = steps
    start[R_FN_MAX] = fst[0]
    start[R_PEAK] = fst[1]
    start[R_EVENT] = -1.0
    for j in range(N_STATE):
        start[R_Y + j] = y[j]


@njit(cache=True, error_model="numpy")
def _entry(mode, t, y, f, g, w, basis, P):
    """Entry check of a mode (as core._integrate_mode): f, g at y; the first guard < 0, or -1."""
    rhs(mode, t, y, f, w, basis, P)
    core.guards(mode, y, f, P, g)
    for i in range(N_GUARD):
        if g[i] < 0.0:
            return i
    return -1


@njit(cache=True, error_model="numpy")
def basis_values(t, basis, t_end, vals):
    """The terms psi_i(t) that :func:`pitchbot.torque.torque` sums, into ``vals``.

    The same arithmetic as ``torque`` (the uniform basis's two exponentials and
    its recurrence, or one exponential a centre), so that
    :func:`weighted_torque` of a lane's weights equals ``torque`` bit for bit.
    Returns False for a family it does not cover (the spline: its pieces sum the
    weights inside the Horner scheme), where the caller evaluates ``torque`` per
    throw.  Outside [0, t_end] every term is 0.
    """
    n = vals.shape[0]
    kind = basis[2, 0]
    if kind == 2.0:
        return False
    if not (0.0 <= t <= t_end):
        for i in range(n):
            vals[i] = 0.0
        return True
    if kind == 1.0:
        k = basis[1, 0]
        u = t - basis[0, 0]
        e = math.exp(-k * u * u)
        vals[0] = e
        if n > 1:
            ratio = math.exp(2.0 * k * (basis[0, 1] - basis[0, 0]) * u)
            for i in range(1, n):
                e *= ratio * basis[2, i]
                vals[i] = e
    else:
        for i in range(n):
            dt = t - basis[0, i]
            vals[i] = math.exp(-dt * dt * basis[1, i])
    return True


@njit(cache=True, error_model="numpy")
def weighted_torque(WT, vals, basis, gain, hold, tau, lo, hi):
    """tau[i] = gain * sum_k WT[k, i] vals[k] + hold for the lanes lo <= i < hi (``torque``'s order).

    The lanes' indices unsigned (np.uint64): an index from lo, not provably >= 0, would
    carry numba's wraparound code for negative indices, which keeps the loops scalar (a
    block ran 16-20 % slower so).
    """
    nw = vals.shape[0]
    v0 = vals[0]
    base = np.uint64(lo)
    n = hi - lo
    if basis[2, 0] == 1.0:
        for q in range(n):
            i = base + np.uint64(q)
            tau[i] = WT[0, i] * v0
    else:
        for q in range(n):
            i = base + np.uint64(q)
            tau[i] = 0.0 + WT[0, i] * v0
    for k in range(1, nw):
        vk = vals[k]
        for q in range(n):
            i = base + np.uint64(q)
            tau[i] += WT[k, i] * vk
    for q in range(n):
        i = base + np.uint64(q)
        tau[i] = tau[i] * gain + hold


@njit(cache=True, error_model="numpy")
def _block_torque(ts, rows, W, basis, P, WT, vals, tau, lo, hi):
    """Command torque of lanes lo..hi-1 at the shared time ts, N m: the basis once, a dot product a lane."""
    if basis_values(ts, basis, P[P_TEND], vals):
        weighted_torque(WT, vals, basis, P[P_GAIN], P[P_HOLD], tau, lo, hi)
    else:
        for i in range(lo, hi):
            tau[i] = torque(ts, W[rows[i]], basis, P[P_GAIN], P[P_TEND], P[P_HOLD])


@njit(cache=True, error_model="numpy", inline="always")
def _group_torque(ts, rows, W, basis, P, WT, vals, tau, nl):
    """:func:`_block_torque` of the lanes 0..nl-1 (a whole group), N m."""
    _block_torque(ts, rows, W, basis, P, WT, vals, tau, np.int64(0), nl)  # np.int64: not a literal


@njit(cache=True, error_model="numpy", inline="always")
def _lincomb(KS, row, m, j, acc, nl):
    """acc[i] = sum of row[k] KS[k, j, i] over k < m for the lanes i < nl, summed from 0.0 in k's order.

    :func:`core._step`'s sums term by term (the same roundings), four terms a pass over
    the lanes so that each pass keeps its partial sums in registers.
    """
    k = 0
    while k + 4 <= m:
        a0 = row[k]
        a1 = row[k + 1]
        a2 = row[k + 2]
        a3 = row[k + 3]
        if k == 0:
            for i in range(nl):
                acc[i] = 0.0 + a0 * KS[0, j, i] + a1 * KS[1, j, i] + a2 * KS[2, j, i] + a3 * KS[3, j, i]
        else:
            for i in range(nl):
                acc[i] = (acc[i] + a0 * KS[k, j, i] + a1 * KS[k + 1, j, i] + a2 * KS[k + 2, j, i]
                          + a3 * KS[k + 3, j, i])  # fmt: skip
        k += 4
    if k == 0:
        for i in range(nl):
            acc[i] = 0.0
    while k < m:
        a = row[k]
        for i in range(nl):
            acc[i] += a * KS[k, j, i]
        k += 1


@njit(cache=True, error_model="numpy")
def _block_rates(s, nl, face, mode, tau, TS, KS, CS, Pt):
    """Stage s's y' of lanes 0..nl-1 into KS[s] from the stage states TS at the torques tau (no joint losses).

    ``core.rolling_rates`` lane by lane, on the parameters as a tuple ``Pt`` (values,
    which the compiler keeps in registers).  When every lane is on the link's face
    (``face``) the lanes run as one loop of :func:`pitchbot.models.finger_link.solve`
    that the compiler vectorizes, the gravity terms' cos/sin (vertical,
    :func:`pitchbot.models.trig.cos_sin_inline`: arithmetic, a vector loop too) taken first into
    ``CS``: the same operations as ``rolling_rates``, bit for bit.
    """
    if face:
        if Pt[P_G] == 0.0:
            for i in range(nl):
                ddth, ddq = finger_link.solve(TS[1, i], TS[2, i], TS[3, i], tau[i], 0.0, 0.0, Pt)
                KS[s, 0, i] = TS[2, i]
                KS[s, 1, i] = TS[3, i]
                KS[s, 2, i] = ddth
                KS[s, 3, i] = ddq
        else:
            for i in range(nl):
                c, sn = cos_sin_inline(TS[0, i])
                CS[0, i] = c
                CS[1, i] = sn
            for i in range(nl):
                g1, g2 = finger_link.gravity_cs(CS[0, i], CS[1, i], TS[1, i], Pt)
                ddth, ddq = finger_link.solve(TS[1, i], TS[2, i], TS[3, i], tau[i], g1, g2, Pt)
                KS[s, 0, i] = TS[2, i]
                KS[s, 1, i] = TS[3, i]
                KS[s, 2, i] = ddth
                KS[s, 3, i] = ddq
        return
    for i in range(nl):
        dq, ddth, ddq = rolling_rates(mode[i], tau[i], TS[0, i], TS[1, i], TS[2, i], TS[3, i], Pt)
        KS[s, 0, i] = TS[2, i]
        KS[s, 1, i] = dq
        KS[s, 2, i] = ddth
        KS[s, 3, i] = ddq


@njit(cache=True, error_model="numpy")
def _block_guards(nl, YN, KS, s, CS, Pt, GB, FB):
    """:func:`core.guards` of lanes 0..nl-1 on the link's face at the states YN, as one loop.

    For a block whose lanes all roll on the face with mu = inf and no joint friction (the
    guards are then the normal force, the face's two ends and 1): YN holds the states,
    KS[s] their y', CS the cos/sin of their link angles (vertical; from the stage that
    evaluated KS[s], :func:`_block_rates`).  Guard values into GB (N_GUARD x nl), the contact forces
    (f_n, f_t), N, into FB; the same operations as ``core.guards``, bit for bit.
    """
    L = Pt[P_L]
    L0 = Pt[P_L0]
    for i in range(nl):
        fn, ft = finger_link.contact_forces_cs(CS[0, i], CS[1, i], YN[1, i], YN[2, i], YN[3, i], KS[s, 2, i],
                                               KS[s, 3, i], Pt)  # fmt: skip
        GB[0, i] = fn
        GB[1, i] = L - YN[1, i]
        GB[2, i] = YN[1, i] - L0
        GB[3, i] = 1.0
        GB[4, i] = 1.0
        GB[5, i] = 1.0
        FB[0, i] = fn
        FB[1, i] = ft


@njit(cache=True, error_model="numpy")
def _block_step(t, h, nl, face, mode, rows, W, basis, P, rtol, atol, YS, KS, ACC, TS, YN, FN, ERR, WT, vals,
                tau, yl, dyl, CS):  # fmt: skip
    """One DOP853 step of size h from the shared time t for lanes 0..nl-1 (struct of arrays).

    The arithmetic of :func:`core._step` lane by lane (the same sums in the same
    order: rows of ``YS``/``KS`` are state entries, columns lanes), with the
    torque of each stage evaluated once for the block; the right-hand side is
    :func:`core.rhs_at_torque` (with joint damping) or, without joint losses, its
    rolling part :func:`core.rolling_rates` on the lanes' scalars
    (:func:`_block_rates`: one vector loop when every lane is on the face,
    ``face``; the same numbers).  The stage sums run four terms a pass over the
    lanes (:func:`_lincomb`).  KS[0] holds each lane's y' at (t, y) on entry; on
    return YN (4 x nl) holds y_new, FN (nl x N_STATE) y' at (t + h, y_new), ERR
    the error norms and, vertical and on the face, CS the cos/sin of y_new's link
    angles.  Only the N_ROLL rolling entries are stepped (the block holds rolling
    modes only).
    """
    n = N_ROLL
    losses = joint.has_losses(P)
    Pt = to_fixed_tuple(P, P_SIZE)  # the parameters as values: the loops over the lanes vectorize
    for s in range(1, 13):
        # stage s from the s stages before it; the 13th evaluation is at the solution (weights B)
        row = A[s] if s < 12 else B
        for j in range(n):
            _lincomb(KS, row, s, j, ACC[j], nl)
            for i in range(nl):
                TS[j, i] = YS[j, i] + h * ACC[j, i]
        if s < 12:
            ts = t + C[s] * h
        else:
            ts = t + h
            for j in range(n):
                for i in range(nl):
                    YN[j, i] = TS[j, i]
        _group_torque(ts, rows, W, basis, P, WT, vals, tau, nl)
        if losses:
            # joint damping: the whole right-hand side, a lane at a time
            for i in range(nl):
                for j in range(n):
                    yl[j] = TS[j, i]
                for j in range(n, N_STATE):
                    yl[j] = YS[j, i]
                rhs_at_torque(mode[i], tau[i], yl, dyl, P)
                for j in range(n):
                    KS[s, j, i] = dyl[j]
                if s == 12:
                    for j in range(N_STATE):
                        FN[i, j] = dyl[j]
        else:
            # rhs_at_torque without joint losses: core.rolling_rates on the lanes' scalars
            _block_rates(s, nl, face, mode, tau, TS, KS, CS, Pt)
            if s == 12:
                for i in range(nl):
                    for j in range(n):
                        FN[i, j] = KS[s, j, i]
    # the error norm (core._step's)
    for i in range(nl):
        ERR[0, i] = 0.0
        ERR[1, i] = 0.0
    for j in range(n):
        _lincomb(KS, E5, np.int64(13), j, ACC[0], nl)
        _lincomb(KS, E3, np.int64(13), j, ACC[1], nl)
        for i in range(nl):
            sc = atol + rtol * max(abs(YS[j, i]), abs(YN[j, i]))
            e5 = ACC[0, i] / sc
            e3 = ACC[1, i] / sc
            ERR[0, i] += e5 * e5
            ERR[1, i] += e3 * e3
    for i in range(nl):
        err5 = ERR[0, i]
        err3 = ERR[1, i]
        if err5 == 0.0 and err3 == 0.0:
            ERR[2, i] = 0.0
        else:
            denom = err5 + 0.01 * err3
            ERR[2, i] = abs(h) * err5 / math.sqrt(denom * n)


@njit(cache=True, error_model="numpy")
def _face_block_step(t, nc, CLO, CH, nl, rows, W, basis, P, Pt, rtol, atol, WB, KS, FN, WT, vals, TAU, HL):
    """:func:`_block_step` for lanes that all roll on the face with no joint losses: the same numbers.

    The lanes come in ``nc`` classes by step size: the lanes CLO[c] <= i < CLO[c + 1] (the
    last class up to nl) take the step CH[c], s, from t (one pass steps every lane at t,
    whatever step it asks for).  The torques of the 12 stages first (TAU, 13 x lanes:
    :func:`_block_torque` at each stage's time, the basis once a class), each lane's step
    size into HL (WB's row ``face_step.O_H``), then the step as one loop over the lanes
    (:mod:`pitchbot.engine.face_step`, generated: straight-line code a lane, which the
    compiler turns into vector code, without the fixed cost of ``_block_step``'s ~260 loops a
    step).  Measured for one step (stop 29, one thread): 73 ns a lane horizontal and 136 ns
    vertical, against 85 and 144 ns a lane plus ~4 us for ``_block_step``.  WB: the block's
    flat work buffer, whose regions the arrays of ``_block_step``'s arguments (the states,
    KS, TAU, the solution YN, ERR, CS) are views of; KS, TAU, HL: those views; FN receives
    the solution's y' (KS[12]) as ``_block_step`` gives it.
    """
    for c in range(nc):
        lo = CLO[c]
        hi = CLO[c + 1] if c + 1 < nc else nl
        h = CH[c]
        for i in range(lo, hi):
            HL[i] = h
        for s in range(1, 13):
            ts = t + C[s] * h if s < 12 else t + h
            _block_torque(ts, rows, W, basis, P, WT, vals, TAU[s], lo, hi)
    if Pt[P_G] == 0.0:
        face_step_horizontal(nl, WB, Pt, rtol, atol)
    else:
        face_step_vertical(nl, WB, Pt, rtol, atol)
    for i in range(nl):
        for j in range(N_ROLL):
            FN[i, j] = KS[12, j, i]


@njit(cache=True, error_model="numpy")
def _block_samples(t, h, nl, mode, rows, W, basis, P, Pt, SY, SYN, SKS, SF, STS, ACC, CS, SGB, SFB, WT, vals,
                   tau):  # fmt: skip
    """The guards at the GUARD_SAMPLES interior points of a screened step, for lanes 0..nl-1 on the face.

    :func:`core._integrate_mode`'s sampling of a step whose normal force comes near zero,
    lane by lane in the same arithmetic: the DOP853 interpolant (:func:`core._dense_setup`:
    its three extra stages into SKS[13:16], its coefficients into SF, 7 x N_ROLL x lanes), then
    at each point k = 1..GUARD_SAMPLES (time t + h k / (GUARD_SAMPLES + 1), s) the state
    (:func:`core._dense_eval`, into STS), its y' (into SKS[16]) and the guards and contact
    forces there (into SGB[k], SFB[k]; :func:`_block_guards`).  SY, SYN: the lanes' rolling
    states at t and t + h; SKS[0:13] the step's stages (SKS[0] the y' at t, SKS[12] at t + h).
    For lanes on the face (the screened lanes of a pass, gathered) with mu = inf and no joint
    friction.
    """
    n = N_ROLL
    face = np.bool_(True)
    for s in range(13, 16):
        row = A_EXTRA[s - 13]
        for j in range(n):
            _lincomb(SKS, row, s, j, ACC[j], nl)
            for i in range(nl):
                STS[j, i] = SY[j, i] + h * ACC[j, i]
        _group_torque(t + C_EXTRA[s - 13] * h, rows, W, basis, P, WT, vals, tau, nl)
        _block_rates(s, nl, face, mode, tau, STS, SKS, CS, Pt)
    n_d = np.int64(16)
    for j in range(n):
        for i in range(nl):
            dlt = SYN[j, i] - SY[j, i]
            SF[0, j, i] = dlt
            SF[1, j, i] = h * SKS[0, j, i] - dlt
            SF[2, j, i] = 2.0 * dlt - h * (SKS[12, j, i] + SKS[0, j, i])
        for r in range(4):
            _lincomb(SKS, D[r], n_d, j, ACC[0], nl)
            for i in range(nl):
                SF[3 + r, j, i] = h * ACC[0, i]
    s_d = np.int64(16)
    for k in range(1, GUARD_SAMPLES + 1):
        tb = t + h * k / (GUARD_SAMPLES + 1)
        x = (tb - t) / h
        for j in range(n):
            for i in range(nl):
                acc = 0.0
                for r in range(7):
                    acc += SF[6 - r, j, i]
                    if r % 2 == 0:
                        acc *= x
                    else:
                        acc *= 1.0 - x
                STS[j, i] = acc + SY[j, i]
        _group_torque(tb, rows, W, basis, P, WT, vals, tau, nl)
        _block_rates(s_d, nl, face, mode, tau, STS, SKS, CS, Pt)
        _block_guards(nl, STS, SKS, s_d, CS, Pt, SGB[k], SFB[k])


@njit(cache=True, error_model="numpy")
def _lane_torque(T, rows, W, basis, P, tau, nl, skip):
    """Command torque of lanes 0..nl-1, each at its own time T[i] (s), N m: :func:`pitchbot.torque.torque`.

    Lanes with skip[i] keep tau[i] (their values are not used: a libm exp or two a lane saved).
    """
    gain = P[P_GAIN]
    t_end = P[P_TEND]
    hold = P[P_HOLD]
    for i in range(nl):
        if not skip[i]:
            tau[i] = torque(T[i], W[rows[i]], basis, gain, t_end, hold)


@njit(cache=True, error_model="numpy")
def _lane_dense(T0, H, Y, F, T, out, nl):
    """:func:`core._dense_eval` lane by lane: the interpolant F (7 x N_ROLL x lanes) of each lane's step
    from T0[i] of size H[i] (s), at its time T[i], plus Y[:, i], into out (N_ROLL x lanes)."""
    for j in range(N_ROLL):
        for i in range(nl):
            x = (T[i] - T0[i]) / H[i]
            acc = 0.0
            for r in range(7):
                acc += F[6 - r, j, i]
                if r % 2 == 0:
                    acc *= x
                else:
                    acc *= 1.0 - x
            out[j, i] = acc + Y[j, i]


@njit(cache=True, error_model="numpy")
def _lane_guards_at(T, T0, H, Y, F, rows, W, basis, P, Pt, mode, skip, STS, KS, CS, GB, FB, tau, nl):
    """core._guard_at lane by lane: each lane's state at its time T[i] (s) from its interpolant F
    (:func:`_lane_dense`, into STS), the torque there (:func:`_lane_torque`, lanes with skip[i]
    left out), y' (into KS[16]) and the face's guards and contact forces (into GB, FB)."""
    n_d = np.int64(16)
    face = np.bool_(True)
    _lane_dense(T0, H, Y, F, T, STS, nl)
    _lane_torque(T, rows, W, basis, P, tau, nl, skip)
    _block_rates(n_d, nl, face, mode, tau, STS, KS, CS, Pt)
    _block_guards(nl, STS, KS, n_d, CS, Pt, GB, FB)


@njit(cache=True, error_model="numpy")
def _lane_illinois(n, rows, W, basis, P, Pt, PT, PH, PY, PF, PA, PB, PGA, PGB, PWH, POFF, PSIDE, PWID, PDONE,
                   PC, STS, PK, CS, GB, FB, tau):  # fmt: skip
    """:func:`core._locate` for n lanes on the face in step: the root of guard PWH[i] - POFF[i] in [PA, PB].

    Each lane with its own interpolant (PF, 7 x N_ROLL x lanes, of its step from PT[i] of size PH[i]
    from the state PY), bracket and guard values PGA >= 0 > PGB, and its own count of iterations;
    the guard at each lane's point from the interpolant, the torque at that time (only while the
    lane's iteration runs), the face's accelerations and guards (:func:`_block_rates`,
    :func:`_block_guards`; PK[16] holds the y', STS the state).  On return PB holds the roots, s.
    """
    mode = np.full(n, FINGER_LINK, dtype=np.int64)
    for i in range(n):
        PSIDE[i] = 0
        PWID[i] = PB[i] - PA[i]
        PC[i] = PB[i]
        PDONE[i] = False
    for it in range(200):
        active = 0
        for i in range(n):
            if PDONE[i]:
                continue
            a = PA[i]
            b = PB[i]
            if b - a <= ROOT_XTOL * max(1.0, abs(b)):
                PDONE[i] = True
                continue
            active += 1
            if it % 4 == 3 and (b - a) > 0.5 * PWID[i]:
                c = 0.5 * (a + b)  # Illinois is not shrinking the bracket: bisect
            else:
                c = (a * PGB[i] - b * PGA[i]) / (PGB[i] - PGA[i])
                if not (a < c < b):
                    c = 0.5 * (a + b)
            if it % 4 == 3:
                PWID[i] = b - a
            PC[i] = c
        if active == 0:
            break
        # the guards at each lane's point (the finished lanes' values are not used)
        _lane_guards_at(PC, PT, PH, PY, PF, rows, W, basis, P, Pt, mode, PDONE, STS, PK, CS, GB, FB, tau, n)
        for i in range(n):
            if PDONE[i]:
                continue
            gc = GB[PWH[i], i] - POFF[i]
            if gc < 0.0:
                PB[i] = PC[i]
                PGB[i] = gc
                if PSIDE[i] == -1:
                    PGA[i] *= 0.5
                PSIDE[i] = -1
            else:
                PA[i] = PC[i]
                PGA[i] = gc
                if PSIDE[i] == 1:
                    PGB[i] *= 0.5
                PSIDE[i] = 1


@njit(cache=True, error_model="numpy")
def _floor_ratios(n, rows, W, basis, P, Pt, JT, JH, JY, JF, JA, JB, JGA, JGB, JWH, JOFF, PSIDE, PWID, PDONE,
                  PC, STS, PK, CS, GB, FB, tau, starts):  # fmt: skip
    """The friction ratio at n crossings of the friction floor in screened steps on the face, all at once.

    core._integrate_mode locates, in a screened step, where the normal force crosses the floor
    (level JOFF[k] = friction_floor x the running peak normal force, N) and takes |f_t| / level
    there into the force record's peak ratio.  The block defers those roots to its end: the
    peak ratio is a maximum and only an output (no decision of the integrator reads it), so
    the order it is taken in does not change it.  Crossing k: the interpolant JF of its step
    from JT[k] of size JH[k] (s) from the state JY, the bracket [JA, JB] (s) with the values
    JGA >= 0 > JGB of f_n - level, in throw JR = rows[k]; the ratio goes into
    starts[rows[k], core.R_PEAK] (every lane of the block has its hand-off state by then).
    """
    _lane_illinois(n, rows, W, basis, P, Pt, JT, JH, JY, JF, JA, JB, JGA, JGB, JWH, JOFF, PSIDE, PWID, PDONE,
                   PC, STS, PK, CS, GB, FB, tau)  # fmt: skip
    mode = np.full(n, FINGER_LINK, dtype=np.int64)
    for i in range(n):
        PDONE[i] = False
    _lane_guards_at(JB, JT, JH, JY, JF, rows, W, basis, P, Pt, mode, PDONE, STS, PK, CS, GB, FB, tau, n)
    for i in range(n):
        fn = FB[0, i]
        level = JOFF[i]
        start = starts[rows[i]]
        if fn > 0.0 and abs(FB[1, i]) / level > start[R_PEAK]:
            start[R_PEAK] = abs(FB[1, i]) / level


@njit(cache=True, error_model="numpy")
def _locate_pending(n, rows, W, basis, P, Pt, opts, PT, PH, PY, PK, PYN, PA, PB, PGA, PGB, PWH, POFF, PFS,
                    PSIDE, PWID, PDONE, PC, STS, ACC, CS, GB, FB, PF, tau, TT):  # fmt: skip
    """Locate the events of n lanes that left the block at a guard crossing on the face, to the root.

    Lane i's step from PT[i] of size PH[i] (s), its states PY (N_STATE x lanes) at PT and PYN at the
    step's end, its 13 stages PK[0:13]; the bracket [PA, PB] (s) of its crossing with the guard
    values PGA >= 0 > PGB of guard PWH there (the sub-interval of core._integrate_mode's walk).
    Lane by lane the arithmetic of core._integrate_mode, so the same numbers bit for bit: the
    interpolant (core._dense_setup: 3 more stages into PK[13:16], the coefficients into PF),
    the Illinois iteration of core._locate (all lanes in step, each with its own bracket and
    iteration count; the guard at each lane's point: the interpolant, the torque at that time,
    the face's accelerations and its guards, :func:`_block_rates`, :func:`_block_guards`),
    then the state at the root and its y', whose contact forces go into the lane's force
    record PFS (core._track_friction).  On return PB holds the roots (s), PY[0:N_ROLL] the
    states there.  For lanes on the face with mu = inf and no joint friction, with rows,
    weights W, the torque family ``basis`` and ``P``/``Pt`` as :func:`run_block`'s.
    """
    nr = N_ROLL
    face = np.bool_(True)
    mode = np.full(n, FINGER_LINK, dtype=np.int64)
    for i in range(n):
        PDONE[i] = False  # (every lane's torque until its iteration ends)
    # the interpolant: three more stages, each lane at its own time
    for s in range(13, 16):
        row = A_EXTRA[s - 13]
        for j in range(nr):
            _lincomb(PK, row, s, j, ACC[j], n)
            for i in range(n):
                STS[j, i] = PY[j, i] + PH[i] * ACC[j, i]
        for i in range(n):
            TT[i] = PT[i] + C_EXTRA[s - 13] * PH[i]
        _lane_torque(TT, rows, W, basis, P, tau, n, PDONE)
        _block_rates(s, n, face, mode, tau, STS, PK, CS, Pt)
    n_d = np.int64(16)
    for j in range(nr):
        for i in range(n):
            dlt = PYN[j, i] - PY[j, i]
            PF[0, j, i] = dlt
            PF[1, j, i] = PH[i] * PK[0, j, i] - dlt
            PF[2, j, i] = 2.0 * dlt - PH[i] * (PK[12, j, i] + PK[0, j, i])
        for r in range(4):
            _lincomb(PK, D[r], n_d, j, ACC[0], n)
            for i in range(n):
                PF[3 + r, j, i] = PH[i] * ACC[0, i]
    # core._locate, every lane in step
    _lane_illinois(n, rows, W, basis, P, Pt, PT, PH, PY, PF, PA, PB, PGA, PGB, PWH, POFF, PSIDE, PWID, PDONE,
                   PC, STS, PK, CS, GB, FB, tau)  # fmt: skip
    # the state at the root, its y' and contact forces (core._integrate_mode after _locate)
    floor = opts[OPT_FRICTION_FLOOR]
    for i in range(n):
        PDONE[i] = False
    _lane_guards_at(PB, PT, PH, PY, PF, rows, W, basis, P, Pt, mode, PDONE, STS, PK, CS, GB, FB, tau, n)
    fs = np.zeros(2)
    for i in range(n):
        for j in range(nr):
            PY[j, i] = STS[j, i]
        fs[0] = PFS[0, i]
        fs[1] = PFS[1, i]
        core._track_forces(FB[0, i], FB[1, i], floor, fs)
        PFS[0, i] = fs[0]
        PFS[1, i] = fs[1]


@njit(cache=True, error_model="numpy", inline="always")
def _error_power(err):
    """SAFETY * err**(-1/8), the step-size rule's power of an error norm err > 0, from three square roots."""
    return core.SAFETY / math.sqrt(math.sqrt(math.sqrt(err)))


@njit(cache=True, error_model="numpy")
def _error_powers(nl, ERR, SCL):
    """SCL[ii] = :func:`_error_power` of the error norms ERR[2, ii] of lanes 0..nl-1, in one vector loop.

    Lane by lane in :func:`_accept_lane` the three square roots and the division, one chain of
    latencies, were a sixth of :func:`run_block`'s own time (stop 32's profile, vertical); the
    numbers are the same (correctly rounded operations), inf where err = 0 (not read there).
    """
    for ii in range(nl):
        SCL[ii] = _error_power(ERR[2, ii])


@njit(cache=True, error_model="numpy", inline="always")
def _quick_next_step(h, err, scaled, after_rejection, hmax):
    """:func:`core.next_step`, the power err**(-1/8) from three square roots: (h_next, exact), s.

    ``scaled``: :func:`_error_power` of err (:func:`_error_powers` takes it for a pass's lanes at once).

    libm's pow was 4-7 % of a block's time (stop 29's profile: the call, its wrapper's
    checks and branches), where the square roots are three instructions.  Their power is
    within a few ulp of pow's, so h_next may differ from ``core.next_step``'s in its last
    bits (``exact`` False), which changes no step the block takes unless h_next lies that
    close to a step of the grid (:func:`_inexact_matters`); there, and where the lane
    hands its step size over, the block takes ``core.next_step`` itself.
    """
    if core.keeps_hmax(h, err, after_rejection, hmax):
        return hmax, True
    return h * core.step_factor(err, scaled, after_rejection), err == 0.0  # scaled not read at err = 0


@njit(cache=True, error_model="numpy", inline="always")
def _exact_h(HQ, i, hmax):
    """:func:`core.next_step` of lane i's last accepted step: its size HQ[0, i] (s), error norm HQ[1, i]
    and whether a rejection came before it (HQ[2, i] != 0)."""
    return core.next_step(HQ[0, i], HQ[1, i], HQ[2, i] != 0.0, hmax)


@njit(cache=True, error_model="numpy", inline="always")
def _inexact_matters(h_next, hmax):
    """Whether a step size within GRID_MARGIN (relative) of h_next (s) could get another grid step.

    ``core.grid_step`` reads the asked-for step only through ``core.grid_q``, which
    increases with it: if both ends of the margin get the same q, so does every step
    size between them, :func:`core.next_step`'s among them.
    """
    return core.grid_q(h_next * (1.0 - GRID_MARGIN), hmax) != core.grid_q(h_next * (1.0 + GRID_MARGIN), hmax)


@njit(cache=True, error_model="numpy")
def _pend_lane(i, ii, t, h, ta, tb, ga, gb, which, fs0, fs1, n_pend, rows, YS, KS, YN, e_in, steps, stats,
               stay, PR, PT, PH, PY, PK, PYN, PA, PB, PGA, PGB, PWH, PFS, PE, PSTEPS):  # fmt: skip
    """Lane i (column ii of the pass's group) leaves the block at a crossing of guard ``which`` on the face
    in [ta, tb] (guard values ga >= 0 > gb there) of its step from t of size h (s), accepted: its step
    goes into slot n_pend of the pending lanes, whose events :func:`_locate_pending` locates at the
    end of the block (all at once); (fs0, fs1) its force record at ta.  Returns n_pend + 1."""
    row = rows[i]
    stats[row, S_BLOCK_STEPS] = steps[i] + 1
    stats[row, S_HANDOFF_T] = t
    stats[row, S_LEAVE] = LEAVE_LOCATED
    k = n_pend
    PR[k] = row
    PT[k] = t
    PH[k] = h
    for j in range(N_STATE):
        PY[j, k] = YS[j, i]  # the lane's state at t (it does not take the step)
    for s in range(13):
        for j in range(N_ROLL):
            PK[s, j, k] = KS[s, j, ii]
    for j in range(N_ROLL):
        PYN[j, k] = YN[j, ii]
    PA[k] = ta
    PB[k] = tb
    PGA[k] = ga
    PGB[k] = gb
    PWH[k] = which
    PFS[0, k] = fs0
    PFS[1, k] = fs1
    PE[k] = e_in[i]
    PSTEPS[k] = steps[i] + 1
    stay[i] = False
    return n_pend + 1


@njit(cache=True, error_model="numpy", inline="always")
def _leave_lane(i, ii, why, t, h, e, rows, mode, YS, H, REJ, OWN, e_in, steps, fst, KS, YN, stats, seq,
                starts, y, fs, stay, HQ, HP, hmax):  # fmt: skip
    """Lane i (column ii of the pass's group) leaves the block at its last accepted state (t, YS[:, i]).

    Its hand-off state goes into its row of ``starts`` (:func:`_hand_off`); a step of size
    h accepted here with error norm e (a screened step or a guard crossing) travels along
    (KS[:, :, ii], YN[:, ii]), so that the scalar path goes on from it instead of taking it again.
    """
    row = rows[i]
    stats[row, S_BLOCK_STEPS] = steps[i]
    stats[row, S_HANDOFF_T] = t
    stats[row, S_LEAVE] = why
    for j in range(N_STATE):
        y[j] = YS[j, i]
    fs[0] = fst[i, 0]
    fs[1] = fst[i, 1]
    nseg = _nseg(seq, row)
    pre_err = -1.0
    start = starts[row]
    if (why == LEAVE_SCREENED or why == LEAVE_CROSSING) and h == OWN[i]:
        pre_err = e
        for k in range(13):
            for j in range(N_ROLL):
                start[R_K + k * N_ROLL + j] = KS[k, j, ii]
        for j in range(N_ROLL):
            start[R_YNEW + j] = YN[j, ii]
    if HP[i]:
        H[i] = _exact_h(HQ, i, hmax)  # the step size the scalar path goes on with: core.next_step's
        HP[i] = False
    _hand_off(mode[i], t, H[i], REJ[i], pre_err, y, e_in[i], nseg, steps[i], fs, start)
    stay[i] = False


@njit(cache=True, error_model="numpy")
def _force_ratios(nl, FB, RB):
    """RB[i] = |f_t| / f_n of the contact forces FB (2 x lanes, N) for the lanes i < nl: one vector loop.

    :func:`core._track_forces`'s division (the same numbers), taken out of the lanes' chains of
    dependent operations in :func:`_accept_lane` (where f_n <= 0 the value is not read).
    """
    for i in range(nl):
        RB[i] = abs(FB[1, i]) / FB[0, i]


# core.grid_step inlined (the same function, so the same numbers): a call a lane and step
_grid_step = njit(error_model="numpy", inline="always")(core.grid_step.py_func)


@njit(cache=True, error_model="numpy", inline="always")
def _accept_lane(i, ii, h, e, sc, t_new, hmax, floor, fn_new, ratio, gnew, YS, YN, F, FN, G, fst, fs, H,
                 REJ, steps, LT, DIRTY, HQ, HP):  # fmt: skip
    """Lane i takes the step (column ii of the group) it was accepted for, as core._integrate_mode.

    gnew: its guards at the new state, fn_new the normal force there, N, and ratio the
    friction ratio |f_t| / f_n there (:func:`_force_ratios`); after
    a rejection the step does not grow (``REJ``).  The next step size H[i] is
    :func:`_quick_next_step`'s; where that may be off in its last bits (HP[i]), HQ[:, i]
    keeps what :func:`core.next_step` takes (:func:`_exact_h`).
    """
    h_next, exact = _quick_next_step(h, e, sc, REJ[i], hmax)
    HP[i] = not exact  # H[i] may be off in its last bits: HQ has what core.next_step takes
    if not exact:
        HQ[0, i] = h
        HQ[1, i] = e
        HQ[2, i] = 1.0 if REJ[i] else 0.0
    REJ[i] = False
    steps[i] += 1
    for j in range(N_ROLL):
        YS[j, i] = YN[j, ii]
        F[j, i] = FN[ii, j]
    for k in range(N_GUARD):
        G[i, k] = gnew[k]
    for k in range(2):
        fs[k] = fst[i, k]
    core._track_forces_at(fn_new, ratio, floor, fs)  # the forces at the new state, from core.guards
    fst[i, 0] = fs[0]
    fst[i, 1] = fs[1]
    H[i] = h_next
    LT[i] = t_new
    DIRTY[i] = True


@njit(cache=True, error_model="numpy")
def run_block(rows_in, W, basis, P, opts, seq, seq_t, stats, starts, share_floor):
    """Integrate the throws ``rows_in`` (indices into W/seq/seq_t/stats/starts) as one lockstep block.

    Each lane keeps its own time and takes the steps of its own step-size rule
    (core._integrate_mode's, on the grid of :func:`core.grid_step`); each pass is
    one DOP853 step (:func:`_face_block_step`, :func:`_block_step`) of the lanes at the
    earliest lane time, gathered into contiguous columns class by class of the step
    they ask for, each class with its step (on the face without joint losses, with
    share_floor = 1; else only the lanes asking for the step most of them ask for,
    one class).  ``share_floor`` = 1: only lanes asking for exactly that step join,
    so every throw is the scalar engine's bit for bit; below 1 a lane asking for
    a step at most 1/share_floor larger joins too and takes the shorter one (on
    the grid that needs share_floor <= 0.5).  A rejected step is retried in the
    block; a lane leaves at its last accepted state at a guard crossing, a screened
    step, the end of the command or a step-size underflow, its hand-off state written
    to its row of ``starts`` (``core.R_*``; R_MODE -1: the throw starts from t = 0
    on the scalar path), from which :func:`core.simulate_many` finishes it.
    """
    nl = rows_in.shape[0]
    rows_in = borrow(rows_in)
    W = borrow(W)
    basis = borrow(basis)
    P = borrow(P)
    opts = borrow(opts)
    starts = borrow(starts)
    seq = borrow(seq)
    seq_t = borrow(seq_t)
    stats = borrow(stats)
    rtol = opts[OPT_RTOL]
    atol = opts[OPT_ATOL]
    hmax = opts[OPT_HMAX]
    floor = opts[OPT_FRICTION_FLOOR]
    t_end = P[P_TEND]
    nw = W.shape[1]
    Pt = to_fixed_tuple(P, P_SIZE)
    # the guards of a block on the face are the normal force, the face's ends and 1 (_block_guards)
    losses = joint.has_losses(P)
    plain = P[P_MU] == math.inf and P[P_JFRIC] == 0.0 and not losses
    # per-lane state; lanes 0..n_live-1 are live (compacted after every pass)
    rows_o = np.zeros(nl, dtype=np.int64)
    YS_o = np.zeros((N_STATE, nl))  # state, entries x lanes
    F_o = np.zeros((N_ROLL, nl))  # the rolling entries of y' at the accepted state, entries x lanes
    G_o = np.zeros((nl, N_GUARD))
    fst_o = np.zeros((nl, 2))
    mode_o = np.zeros(nl, dtype=np.int64)
    H_o = np.zeros(nl)  # the step size each lane's own rule asks for next
    HP_o = np.zeros(nl, dtype=np.bool_)  # H may be off in its last bits (_quick_next_step) ...
    HQ_o = np.zeros((3, nl))  # ... and core.next_step's arguments (_exact_h): step, s, error norm, rejected
    REJ_o = np.zeros(nl, dtype=np.bool_)  # the lane's last trial step was rejected
    OWN_o = np.zeros(nl)  # the step that rule takes from the lane's time (core.grid_step), s
    OWN_T_o = np.zeros(nl)  # and the grid point it ends on, s
    DIRTY_o = np.ones(nl, dtype=np.bool_)  # the lane's time or step changed: OWN, OWN_T to compute again
    UV_o = np.zeros(nl)  # the distinct steps asked for at a pass's time, s
    UT_o = np.zeros(nl)  # the grid points they end on, s
    UC_o = np.zeros(nl, dtype=np.int64)  # and how many lanes ask for each
    HOLE_o = np.zeros(nl, dtype=np.int64)  # the lanes that left in a pass, descending
    ACL_o = np.zeros(nl, dtype=np.int64)  # the step each lane at the pass's time asks for (its index in UV)
    CLO_o = np.zeros(nl, dtype=np.int64)  # the group's classes by step size: the first lane of each ...
    CPOS_o = np.zeros(nl, dtype=np.int64)  # ... (and the next free column of each, while gathering)
    CH_o = np.zeros(nl)  # ... their step, s ...
    CT_o = np.zeros(nl)  # ... and the grid point it ends on, s
    LT_o = np.zeros(nl)  # the lane's time, s
    # the group a pass steps (lanes gidx[0..ng-1]), gathered; a group of more than PAD lanes is padded
    # to a multiple of PAD with copies of its first lane, so the loops over the lanes run as vector code
    # to the end (padding the small groups too cost 35 %: their fixed cost a pass dominates)
    nlp = (nl + PAD - 1) // PAD * PAD
    # the group's states, stages, stage torques, solutions, error norms and cos/sin: regions of one flat
    # work buffer with rows of face_step.STRIDE entries (the layout pitchbot.engine.face_step takes)
    flat = nlp <= face_step.STRIDE
    # one pass steps every lane at its time, each with its own step (_face_block_step's classes): on the
    # face without joint losses and with the lanes' own steps (share_floor = 1)
    several = not losses and flat and share_floor == 1.0
    S = face_step.STRIDE if flat else nlp
    WB_o = np.zeros(face_step.ROWS * S)
    gidx_o = np.zeros(nl, dtype=np.int64)
    AT_o = np.zeros(nl, dtype=np.int64)  # the lanes at the pass's time
    grows_o = np.zeros(nlp, dtype=np.int64)
    gmode_o = np.zeros(nlp, dtype=np.int64)
    gcl_o = np.zeros(nlp, dtype=np.int64)  # each group lane's class (its step and end time: CH, CT)
    gYS_o = WB_o[face_step.O_YS * S : (face_step.O_YS + N_STATE) * S].reshape((N_STATE, S))
    gWT_o = np.zeros((max(nw, 1), nlp))
    e_in_o = np.zeros(nl)
    steps_o = np.zeros(nl, dtype=np.int64)
    WT_o = np.zeros((max(nw, 1), nl))
    # work arrays of the block step
    KS_o = WB_o[face_step.O_KS * S : (face_step.O_KS + 13 * N_ROLL) * S].reshape((13, N_ROLL, S))
    ACC_o = np.zeros((N_ROLL, nlp))
    TS_o = np.zeros((N_ROLL, nlp))
    CS_o = WB_o[face_step.O_CS * S : (face_step.O_CS + 2) * S].reshape((2, S))  # cos, sin of the link angles
    GB_o = np.zeros((N_GUARD, nlp))  # guards at the new states (_block_guards)
    FB_o = np.zeros((2, nlp))  # and the contact forces there, N
    YN_o = WB_o[face_step.O_YN * S : (face_step.O_YN + N_ROLL) * S].reshape((N_ROLL, S))
    FN_o = np.zeros((nlp, N_STATE))
    ERR_o = WB_o[face_step.O_ERR * S : (face_step.O_ERR + 3) * S].reshape((3, S))
    SCL_o = np.zeros(nlp)  # SAFETY * err**(-1/8) of each lane's step (_quick_next_step), from ERR[2]
    RB_o = np.zeros(nlp)  # |f_t| / f_n at each lane's new state (_force_ratios)
    vals_o = np.zeros(max(nw, 1))
    tau_o = np.zeros(nlp)
    TAU_o = WB_o[face_step.O_TAU * S : (face_step.O_TAU + 13) * S].reshape((13, S))  # stage torques, N m
    HL_o = WB_o[face_step.O_H * S : (face_step.O_H + 1) * S]  # each lane's step size, s (the face step's)
    yl_o = np.zeros(N_STATE)
    dyl_o = np.zeros(N_STATE)
    ynew_o = np.zeros(N_STATE)
    gnew_o = np.zeros(N_GUARD)
    y_o = np.zeros(N_STATE)
    f_o = np.zeros(N_STATE)
    g_o = np.zeros(N_GUARD)
    fs_o = np.zeros(2)
    stay_o = np.zeros(nl, dtype=np.bool_)
    # the screened steps of a pass (_block_samples), gathered: their columns in the group, rows, weights,
    # states at t and t + h, stages (13 of the step, 3 of the interpolant, 1 a sample's y'), the
    # interpolant's coefficients, a sample's state, and the guards and forces at the samples
    SIDX_o = np.zeros(nl, dtype=np.int64)
    SGE_o = np.zeros((N_GUARD, nl))  # their guards at the step's end, and the contact forces there, N
    SFE_o = np.zeros((2, nl))
    srows_o = np.zeros(nlp, dtype=np.int64)
    sWT_o = np.zeros((max(nw, 1), nlp))
    SY_o = np.zeros((N_ROLL, nlp))
    SYN_o = np.zeros((N_ROLL, nlp))
    SKS_o = np.zeros((17, N_ROLL, nlp))
    SF_o = np.zeros((7, N_ROLL, nlp))
    STS_o = np.zeros((N_ROLL, nlp))
    SGB_o = np.zeros((GUARD_SAMPLES + 1, N_GUARD, nlp))
    SFB_o = np.zeros((GUARD_SAMPLES + 1, 2, nlp))
    ga_o = np.zeros(N_GUARD)
    gb_o = np.zeros(N_GUARD)
    gtmp_o = np.zeros(N_GUARD)
    FL_o = np.zeros((7, N_STATE))  # a lane's interpolant, core._integrate_mode's layout (core._locate)
    # the lanes that left at a crossing on the face, whose events _locate_pending locates at the end
    PR_o = np.zeros(nl, dtype=np.int64)  # their rows
    PT_o = np.zeros(nl)  # their step's time and size, s
    PH_o = np.zeros(nl)
    PY_o = np.zeros((N_STATE, nlp))  # their state at PT (the state at the event on return)
    PK_o = np.zeros((17, N_ROLL, nlp))  # their step's stages, the interpolant's and a point's y'
    PYN_o = np.zeros((N_ROLL, nlp))  # their step's solution
    PA_o = np.zeros(nl)  # the crossing's bracket, s, and the guard's values there
    PB_o = np.zeros(nl)
    PGA_o = np.zeros(nl)
    PGB_o = np.zeros(nl)
    PWH_o = np.zeros(nl, dtype=np.int64)  # the guard
    PFS_o = np.zeros((2, nl))  # the force record
    PE_o = np.zeros(nl)  # T + V on entering the mode, J
    PSTEPS_o = np.zeros(nl, dtype=np.int64)  # steps so far, the crossing's included
    PSIDE_o = np.zeros(nl, dtype=np.int64)  # the Illinois iteration's state (_locate_pending)
    PWID_o = np.zeros(nl)
    PDONE_o = np.zeros(nl, dtype=np.bool_)
    PC_o = np.zeros(nl)
    PF_o = np.zeros((7, N_ROLL, nlp))  # their interpolants
    TT_o = np.zeros(nlp)  # a time a lane
    # the crossings of the friction floor in screened steps on the face, located at the end (_floor_ratios)
    JR_o = np.zeros(nl, dtype=np.int64)  # their throws' rows
    JT_o = np.zeros(nl)  # their step's time and size, s
    JH_o = np.zeros(nl)
    JY_o = np.zeros((N_ROLL, nlp))  # the state at JT
    JF_o = np.zeros((7, N_ROLL, nlp))  # the step's interpolant
    JA_o = np.zeros(nl)  # the bracket, s, and f_n - level there, N
    JB_o = np.zeros(nl)
    JGA_o = np.zeros(nl)
    JGB_o = np.zeros(nl)
    JWH_o = np.zeros(nl, dtype=np.int64)  # the guard: the normal force
    JOFF_o = np.zeros(nl)  # the level, N
    POFF_o = np.zeros(nl)  # the pending events' guard offsets: 0
    s_sol = np.int64(12)  # the stage of the step's solution (KS[12]: y' at t + h)
    g_fn = np.int64(0)  # the guard of the normal force
    n_roll = np.int64(N_ROLL)
    cross_why = np.int64(LEAVE_CROSSING)
    # ownerless views: no reference counting in the block's calls (pitchbot.engine.borrow)
    rows = borrow(rows_o)
    YS = borrow(YS_o)
    F = borrow(F_o)
    G = borrow(G_o)
    fst = borrow(fst_o)
    mode = borrow(mode_o)
    H = borrow(H_o)
    HP = borrow(HP_o)
    HQ = borrow(HQ_o)
    REJ = borrow(REJ_o)
    OWN = borrow(OWN_o)
    OWN_T = borrow(OWN_T_o)
    DIRTY = borrow(DIRTY_o)
    UV = borrow(UV_o)
    UT = borrow(UT_o)
    UC = borrow(UC_o)
    HOLE = borrow(HOLE_o)
    ACL = borrow(ACL_o)
    CLO = borrow(CLO_o)
    CPOS = borrow(CPOS_o)
    CH = borrow(CH_o)
    CT = borrow(CT_o)
    LT = borrow(LT_o)
    gidx = borrow(gidx_o)
    AT = borrow(AT_o)
    grows = borrow(grows_o)
    gmode = borrow(gmode_o)
    gcl = borrow(gcl_o)
    gYS = borrow(gYS_o)
    gWT = borrow(gWT_o)
    e_in = borrow(e_in_o)
    steps = borrow(steps_o)
    WT = borrow(WT_o)
    KS = borrow(KS_o)
    ACC = borrow(ACC_o)
    TS = borrow(TS_o)
    CS = borrow(CS_o)
    GB = borrow(GB_o)
    FB = borrow(FB_o)
    YN = borrow(YN_o)
    FN = borrow(FN_o)
    ERR = borrow(ERR_o)
    SCL = borrow(SCL_o)
    RB = borrow(RB_o)
    vals = borrow(vals_o)
    tau = borrow(tau_o)
    TAU = borrow(TAU_o)
    HL = borrow(HL_o)
    WB = borrow(WB_o)
    yl = borrow(yl_o)
    dyl = borrow(dyl_o)
    ynew = borrow(ynew_o)
    gnew = borrow(gnew_o)
    y = borrow(y_o)
    f = borrow(f_o)
    g = borrow(g_o)
    fs = borrow(fs_o)
    stay = borrow(stay_o)
    SIDX = borrow(SIDX_o)
    SGE = borrow(SGE_o)
    SFE = borrow(SFE_o)
    srows = borrow(srows_o)
    sWT = borrow(sWT_o)
    SY = borrow(SY_o)
    SYN = borrow(SYN_o)
    SKS = borrow(SKS_o)
    SF = borrow(SF_o)
    STS = borrow(STS_o)
    SGB = borrow(SGB_o)
    SFB = borrow(SFB_o)
    ga = borrow(ga_o)
    gb = borrow(gb_o)
    gtmp = borrow(gtmp_o)
    FL = borrow(FL_o)
    PR = borrow(PR_o)
    PT = borrow(PT_o)
    PH = borrow(PH_o)
    PY = borrow(PY_o)
    PK = borrow(PK_o)
    PYN = borrow(PYN_o)
    PA = borrow(PA_o)
    PB = borrow(PB_o)
    PGA = borrow(PGA_o)
    PGB = borrow(PGB_o)
    PWH = borrow(PWH_o)
    PFS = borrow(PFS_o)
    PE = borrow(PE_o)
    PSTEPS = borrow(PSTEPS_o)
    PSIDE = borrow(PSIDE_o)
    PWID = borrow(PWID_o)
    PDONE = borrow(PDONE_o)
    PC = borrow(PC_o)
    PF = borrow(PF_o)
    TT = borrow(TT_o)
    n_pend = np.int64(0)  # np.int64, not a literal (test_compile_signatures)
    JR = borrow(JR_o)
    JT = borrow(JT_o)
    JH = borrow(JH_o)
    JY = borrow(JY_o)
    JF = borrow(JF_o)
    JA = borrow(JA_o)
    JB = borrow(JB_o)
    JGA = borrow(JGA_o)
    JGB = borrow(JGB_o)
    JWH = borrow(JWH_o)
    JOFF = borrow(JOFF_o)
    POFF = borrow(POFF_o)
    n_jobs = 0
    n_live = 0
    for r in range(nl):
        row = rows_in[r]
        for k in range(seq.shape[1]):
            seq[row, k] = -1
            seq_t[row, k] = 0.0
        for j in range(N_STATE):
            y[j] = 0.0
            f[j] = 0.0
        y[0] = P[P_THETA0]
        y[1] = P[P_L0]
        y[J_STATE] = 1.0  # as core.simulate_from (joint friction never runs here: BatchSimulator)
        seq[row, 0] = STOPPER
        stats[row, S_BLOCK_STEPS] = 0.0
        stats[row, S_HANDOFF_T] = 0.0
        stats[row, S_LEAVE] = LEAVE_ENTRY
        stats[row, S_REJECTED] = 0.0
        stats[row, S_SAMPLED] = 0.0
        stats[row, S_FLOOR] = 0.0
        fs[0] = 0.0
        fs[1] = 0.0
        # np.int64/np.bool_, not literals: numba would compile the callees for Literal[int](0) and
        # Literal[int](1) (and _block_step for Literal[bool](True)) besides int64 (a minute of compiling)
        m = np.int64(STOPPER)
        tk, vk = mode_energy(m, y, P)
        e0 = tk + vk
        ev = _entry(m, 0.0, y, f, g, W[row], basis, P)
        if ev == 1:
            # the stopper's entry check at t = 0: the disk leaves the stopper at
            # once (the reset of core.simulate_one: l = l0, dl = 0) and rolls
            tk, vk = mode_energy(m, y, P)
            y[5] += tk + vk - e0
            m = np.int64(FINGER_LINK)
            y[1] = P[P_L0]
            y[3] = 0.0
            seq[row, 1] = FINGER_LINK
            tk, vk = mode_energy(m, y, P)
            e0 = tk + vk
            ev = _entry(m, 0.0, y, f, g, W[row], basis, P)
            if ev >= 0:
                # released or switched on entering the finger-link mode: the scalar path
                n2, n0 = np.int64(2), np.int64(0)
                no = np.bool_(False)
                _hand_off(m, 0.0, H_START, no, -1.0, y, e0, n2, n0, fs, starts[row])
                continue
        elif ev >= 0:
            stats[row, S_HANDOFF_T] = -1.0
            starts[row, R_MODE] = -1.0  # from t = 0 (core.simulate_many)
            continue
        core._track_friction(m, y, f, P, floor, fs)
        i = n_live
        n_live += 1
        rows[i] = row
        mode[i] = m
        e_in[i] = e0
        H[i] = H_START
        HP[i] = False
        DIRTY[i] = True
        REJ[i] = False
        for j in range(N_STATE):
            YS[j, i] = y[j]
        for j in range(N_ROLL):
            F[j, i] = f[j]
        for k in range(N_GUARD):
            G[i, k] = g[k]
        fst[i, 0] = fs[0]
        fst[i, 1] = fs[1]
        for k in range(nw):
            WT[k, i] = W[row, k]

    while n_live > 0:
        # The group this pass steps: the lanes at the earliest lane time t (laggards catch up
        # with the others at the points of the step grid, core.grid_step), each with the step its
        # own rule asks for, in classes by that step (the stage torques' basis once a class); the
        # lanes ahead wait for a later pass.  Where the pass cannot take several steps (a lane at t
        # off the face, joint losses, share_floor < 1), only the lanes asking for the step most of
        # them ask for (share_floor < 1: also those asking for a step at most 1/share_floor larger;
        # they take the group's step); the rest wait for a later pass.
        t = LT[0]
        for i in range(1, n_live):
            t = min(t, LT[i])
        # the steps asked for at t, and how many lanes ask for each (a few distinct values)
        nu = 0
        nat = 0
        allface = np.bool_(True)
        for i in range(n_live):
            if LT[i] != t:
                continue
            AT[nat] = i
            if mode[i] != FINGER_LINK:
                allface = np.bool_(False)
            if DIRTY[i]:
                if HP[i] and _inexact_matters(H[i], hmax):
                    H[i] = _exact_h(HQ, i, hmax)  # near a step of the grid: core.next_step's own
                    HP[i] = False
                OWN[i], OWN_T[i] = _grid_step(t, H[i], hmax, t_end)
                DIRTY[i] = False
            found = False
            for u in range(nu):
                if UV[u] == OWN[i]:
                    UC[u] += 1
                    ACL[nat] = u
                    found = True
                    break
            if not found:
                UV[nu] = OWN[i]
                UT[nu] = OWN_T[i]
                UC[nu] = 1
                ACL[nat] = nu
                nu += 1
            nat += 1
        ng = 0
        face = np.bool_(True)  # every lane of the group on the face (the usual case: the loops vectorize)
        if allface and several:
            # every lane at t, gathered class by class (a class's lanes in contiguous columns)
            nc = nu
            pos = 0
            for u in range(nu):
                CLO[u] = pos
                CPOS[u] = pos
                CH[u] = UV[u]
                CT[u] = UT[u]
                pos += UC[u]
            for a in range(nat):
                i = AT[a]
                u = ACL[a]
                ii = CPOS[u]
                CPOS[u] += 1
                stay[i] = True
                gidx[ii] = i
                grows[ii] = rows[i]
                gmode[ii] = mode[i]
                gcl[ii] = u
                for j in range(N_ROLL):  # the face step's entries (the others: YS, where they are read)
                    gYS[j, ii] = YS[j, i]
                for j in range(N_ROLL):
                    KS[0, j, ii] = F[j, i]
                for k in range(nw):
                    gWT[k, ii] = WT[k, i]
            ng = nat
        else:
            h = -1.0
            t_new = t
            best = 0
            for u in range(nu):
                if UC[u] > best or (UC[u] == best and UV[u] > h):
                    best = UC[u]
                    h = UV[u]
                    t_new = UT[u]
            nc = 1
            CLO[0] = 0
            CH[0] = h
            CT[0] = t_new
            for a in range(nat):
                i = AT[a]
                if h <= OWN[i] and share_floor * OWN[i] <= h:
                    stay[i] = True
                    gidx[ng] = i
                    grows[ng] = rows[i]
                    gmode[ng] = mode[i]
                    gcl[ng] = 0
                    if mode[i] != FINGER_LINK:
                        face = np.bool_(False)
                    for j in range(N_STATE):
                        gYS[j, ng] = YS[j, i]
                    for j in range(N_ROLL):
                        KS[0, j, ng] = F[j, i]
                    for k in range(nw):
                        gWT[k, ng] = WT[k, i]
                    ng += 1
        ngp = (ng + PAD - 1) // PAD * PAD if ng > PAD else ng
        for p in range(ng, ngp):
            grows[p] = grows[0]
            gmode[p] = gmode[0]
            for j in range(N_STATE):
                gYS[j, p] = gYS[j, 0]
            for j in range(N_ROLL):
                KS[0, j, p] = KS[0, j, 0]
            for k in range(nw):
                gWT[k, p] = gWT[k, 0]
        if face and not losses and flat:
            # the usual step: on the face, one vector loop over the lanes (pitchbot.engine.face_step);
            # the padding lanes take the last class's step
            _face_block_step(t, nc, CLO, CH, ngp, grows, W, basis, P, Pt, rtol, atol, WB, KS, FN, gWT, vals,
                             TAU, HL)  # fmt: skip
        else:
            _block_step(t, CH[0], ngp, face, gmode, grows, W, basis, P, rtol, atol, gYS, KS, ACC, TS, YN, FN,
                        ERR, gWT, vals, tau, yl, dyl, CS)  # fmt: skip
        fast_guards = face and plain
        if fast_guards:
            _block_guards(ngp, YN, KS, s_sol, CS, Pt, GB, FB)
            _force_ratios(ngp, FB, RB)
        _error_powers(ngp, ERR, SCL)
        nscr = 0
        for ii in range(ng):
            i = gidx[ii]
            row = rows[i]
            m = mode[i]
            e = ERR[2, ii]
            c = gcl[ii]
            h = CH[c]  # the lane's step and the time it ends at (its class's)
            t_new = CT[c]
            leave = t_new == t_end
            why = np.int64(LEAVE_END)
            if not leave and not e < 1.0:
                # rejected: the lane retries from t with a smaller step, as core._integrate_mode
                # (it leaves only on the step-size underflow, which the scalar path reports); its test,
                # err < 1 accepts, so that a NaN error norm is rejected here too
                hn = core.shrunk_step(h, e)
                if core.step_underflow(hn, t):
                    leave = True
                    why = np.int64(LEAVE_REJECTED)
                else:
                    steps[i] += 1
                    H[i] = hn
                    HP[i] = False
                    DIRTY[i] = True
                    REJ[i] = True
                    stats[row, S_REJECTED] += 1.0
                    continue
            fn_new = ft_new = 0.0
            screened = False
            n_cross = 0
            k_cross = np.int64(0)
            if not leave:
                if fast_guards:
                    for k in range(N_GUARD):
                        gnew[k] = GB[k, ii]
                    fn_new = FB[0, ii]
                    ft_new = FB[1, ii]
                else:
                    # the new state and its y' as core.guards takes them (_accept_lane reads YN, FN)
                    for j in range(N_ROLL):
                        ynew[j] = YN[j, ii]
                    for j in range(N_ROLL, N_STATE):
                        ynew[j] = YS[j, i]
                    for j in range(N_STATE):
                        f[j] = FN[ii, j]
                    fn_new, ft_new = core.guards(m, ynew, f, P, gnew)
                if min(G[i, 0], gnew[0]) < GUARD_SCREEN * fst[i, 0]:
                    leave = True  # screened step near release: the scalar path takes it over
                    why = np.int64(LEAVE_SCREENED)
                    screened = True
                for k in range(N_GUARD):
                    if G[i, k] >= 0.0 and gnew[k] < 0.0:
                        leave = True  # a guard crossing to locate
                        why = np.int64(LEAVE_CROSSING)
                        n_cross += 1
                        k_cross = k
            on_face = plain and m == FINGER_LINK and h == OWN[i]
            if screened and on_face:
                # a screened step on the face: its interior guards are sampled below, for all such lanes
                # of the pass at once (it stays, or leaves at a crossing found there, at its end included)
                SIDX[nscr] = ii
                for k in range(N_GUARD):
                    SGE[k, nscr] = gnew[k]
                SFE[0, nscr] = fn_new
                SFE[1, nscr] = ft_new
                nscr += 1
                continue
            if why == LEAVE_CROSSING and n_cross == 1 and on_face:
                # one guard crossed on the face: its event is located at the end of the block
                n_pend = _pend_lane(i, ii, t, h, t, t_new, G[i, k_cross], gnew[k_cross], k_cross, fst[i, 0],
                                    fst[i, 1], n_pend, rows, YS, KS, YN, e_in, steps, stats, stay, PR, PT,
                                    PH, PY, PK, PYN, PA, PB, PGA, PGB, PWH, PFS, PE, PSTEPS)  # fmt: skip
                continue
            if leave:
                _leave_lane(i, ii, why, t, h, e, rows, mode, YS, H, REJ, OWN, e_in, steps, fst, KS, YN, stats,
                            seq, starts, y, fs, stay, HQ, HP, hmax)  # fmt: skip
                continue
            ratio = RB[ii] if fast_guards else abs(ft_new) / fn_new
            _accept_lane(i, ii, h, e, SCL[ii], t_new, hmax, floor, fn_new, ratio, gnew, YS, YN, F, FN, G,
                         fst, fs, H, REJ, steps, LT, DIRTY, HQ, HP)  # fmt: skip
        q0 = 0
        while q0 < nscr:
            # The screened steps: core._integrate_mode's guard samples at interior points of the step,
            # the lanes of a class (one step size: SIDX ascends, so its lanes are in a run q0..q1-1)
            # gathered into contiguous columns (one vector loop a sample, _block_samples)
            c = gcl[SIDX[q0]]
            q1 = q0 + 1
            while q1 < nscr and gcl[SIDX[q1]] == c:
                q1 += 1
            h = CH[c]
            t_new = CT[c]
            nrun = q1 - q0
            nsp = (nrun + PAD - 1) // PAD * PAD if nrun > PAD else nrun
            for p in range(nsp):
                ii = SIDX[q0 + p] if p < nrun else SIDX[q0]
                srows[p] = grows[ii]
                for j in range(N_ROLL):
                    SY[j, p] = gYS[j, ii]
                    SYN[j, p] = YN[j, ii]
                for k in range(13):
                    for j in range(N_ROLL):
                        SKS[k, j, p] = KS[k, j, ii]
                for k in range(nw):
                    sWT[k, p] = gWT[k, ii]
            _block_samples(t, h, nsp, gmode, srows, W, basis, P, Pt, SY, SYN, SKS, SF, STS, ACC, CS, SGB, SFB,
                           sWT, vals, tau)  # fmt: skip
            for p in range(nrun):
                q = q0 + p  # the lane's entries of SIDX, SGE, SFE (p: of the gathered columns)
                ii = SIDX[q]
                i = gidx[ii]
                # core._integrate_mode's walk over the sub-intervals, on a copy of the lane's force record
                # (a crossing hands the step over as it was: the scalar path samples it again)
                row = rows[i]
                stats[row, S_SAMPLED] += 1.0
                fs[0] = fst[i, 0]
                fs[1] = fst[i, 1]
                for k in range(N_GUARD):
                    ga[k] = G[i, k]
                crossed = False
                ta = t
                jobs0 = n_jobs  # this walk's deferred floor crossings start here
                for k in range(1, GUARD_SAMPLES + 2):
                    if k <= GUARD_SAMPLES:
                        tb = t + h * k / (GUARD_SAMPLES + 1)
                        for kk in range(N_GUARD):
                            gb[kk] = SGB[k, kk, p]
                    else:
                        tb = t_new
                        for kk in range(N_GUARD):
                            gb[kk] = SGE[kk, q]
                    n_cross = 0
                    for kk in range(N_GUARD):
                        if ga[kk] >= 0.0 and gb[kk] < 0.0:
                            crossed = True
                            n_cross += 1
                            k_cross = kk
                    if crossed:
                        break
                    if k <= GUARD_SAMPLES:
                        core._track_forces(SFB[k, 0, p], SFB[k, 1, p], floor, fs)
                    level = floor * fs[0]
                    if ga[0] >= level > gb[0] and level > 0.0:
                        # the friction ratio at the exact crossing of the floor (core._integrate_mode's)
                        stats[row, S_FLOOR] += 1.0
                        if n_jobs < nl:
                            # located at the end of the block with the others (_floor_ratios)
                            JR[n_jobs] = row
                            JT[n_jobs] = t
                            JH[n_jobs] = h
                            for j in range(N_ROLL):
                                JY[j, n_jobs] = YS[j, i]
                                for r in range(7):
                                    JF[r, j, n_jobs] = SF[r, j, p]
                            JA[n_jobs] = ta
                            JB[n_jobs] = tb
                            JGA[n_jobs] = ga[0] - level
                            JGB[n_jobs] = gb[0] - level
                            JOFF[n_jobs] = level
                            n_jobs += 1
                        else:
                            # (the deferred crossings are full: here and now)
                            for j in range(N_STATE):
                                y[j] = YS[j, i]
                            for r in range(7):
                                for j in range(N_ROLL):
                                    FL[r, j] = SF[r, j, p]
                            tf = core._locate(mode[i], t, h, y, FL, ta, tb, ga[0] - level, gb[0] - level,
                                              g_fn, level, W[row], basis, P, yl, dyl, gtmp)  # fmt: skip
                            core._dense_eval(t, h, y, FL, tf, yl, n_roll)
                            rhs(mode[i], tf, yl, dyl, W[row], basis, P)
                            fn, ft, _ = core.forces(mode[i], yl, dyl, P)
                            if fn > 0.0 and abs(ft) / level > fs[1]:
                                fs[1] = abs(ft) / level
                    ta = tb
                    for kk in range(N_GUARD):
                        ga[kk] = gb[kk]
                if crossed:
                    if n_cross == 1:
                        # the event is located at the end of the block, from this sub-interval and the
                        # force record of the walk up to it (core._integrate_mode's)
                        n_pend = _pend_lane(i, ii, t, h, ta, tb, ga[k_cross], gb[k_cross], k_cross, fs[0],
                                            fs[1], n_pend, rows, YS, KS, YN, e_in, steps, stats, stay, PR,
                                            PT, PH, PY, PK, PYN, PA, PB, PGA, PGB, PWH, PFS, PE,
                                            PSTEPS)  # fmt: skip
                        continue
                    # the scalar path walks this step again: its floor crossings are its
                    n_jobs = jobs0
                    _leave_lane(i, ii, cross_why, t, h, ERR[2, ii], rows, mode, YS, H, REJ, OWN, e_in,
                                steps, fst, KS, YN, stats, seq, starts, y, fs, stay, HQ, HP,
                                hmax)  # fmt: skip
                    continue
                fst[i, 0] = fs[0]
                fst[i, 1] = fs[1]
                for k in range(N_GUARD):
                    gnew[k] = SGE[k, q]
                _accept_lane(i, ii, h, ERR[2, ii], SCL[ii], t_new, hmax, floor, SFE[0, q],
                             abs(SFE[1, q]) / SFE[0, q], gnew, YS, YN, F, FN, G, fst, fs, H, REJ, steps, LT,
                             DIRTY, HQ, HP)  # fmt: skip
            q0 = q1
        # remove the lanes that left: the last live lane fills each hole (the lanes' order is free: each
        # lane's numbers are its own, and the group's step does not depend on the order), the holes from
        # the highest, so that the lane moved in is always live (gidx is in class order: the holes, a few
        # a pass, sorted here)
        nh = 0
        for a in range(ng):
            i = gidx[a]
            if stay[i]:
                continue
            k = nh
            while k > 0 and HOLE[k - 1] < i:
                HOLE[k] = HOLE[k - 1]
                k -= 1
            HOLE[k] = i
            nh += 1
        for a in range(nh):
            i = HOLE[a]
            n_live -= 1
            src = n_live
            if src != i:
                rows[i] = rows[src]
                mode[i] = mode[src]
                e_in[i] = e_in[src]
                H[i] = H[src]
                HP[i] = HP[src]
                for k in range(3):
                    HQ[k, i] = HQ[k, src]
                REJ[i] = REJ[src]
                LT[i] = LT[src]
                OWN[i] = OWN[src]
                OWN_T[i] = OWN_T[src]
                DIRTY[i] = DIRTY[src]
                steps[i] = steps[src]
                for j in range(N_STATE):
                    YS[j, i] = YS[j, src]
                for j in range(N_ROLL):
                    F[j, i] = F[j, src]
                for k in range(N_GUARD):
                    G[i, k] = G[src, k]
                fst[i, 0] = fst[src, 0]
                fst[i, 1] = fst[src, 1]
                for k in range(nw):
                    WT[k, i] = WT[k, src]
    if n_pend > 0:
        # the events of the lanes that left at a crossing on the face, located all at once; their
        # hand-off states are at the event (core.R_EVENT), where core.simulate_from goes on
        _locate_pending(n_pend, PR, W, basis, P, Pt, opts, PT, PH, PY, PK, PYN, PA, PB, PGA, PGB, PWH, POFF,
                        PFS, PSIDE, PWID, PDONE, PC, STS, ACC, CS, GB, FB, PF, tau, TT)  # fmt: skip
        m = np.int64(FINGER_LINK)
        no = np.bool_(False)
        for k in range(n_pend):
            row = PR[k]
            for j in range(N_STATE):
                y[j] = PY[j, k]
            fs[0] = PFS[0, k]
            fs[1] = PFS[1, k]
            # the step size _integrate_mode returns at an event
            _hand_off(m, PB[k], max(PH[k], 1e-6), no, -1.0, y, PE[k], _nseg(seq, row), PSTEPS[k], fs,
                      starts[row])  # fmt: skip
            starts[row, R_EVENT] = PWH[k]
    if n_jobs > 0:
        # the deferred floor crossings' friction ratios, into the hand-off states' peak ratio
        _floor_ratios(np.int64(n_jobs), JR, W, basis, P, Pt, JT, JH, JY, JF, JA, JB, JGA, JGB, JWH, JOFF,
                      PSIDE, PWID, PDONE, PC, STS, PK, CS, GB, FB, tau, starts)  # fmt: skip
    # the owners of the borrowed views live to here (numba frees an array after its last use)
    keep_alive((
        rows_o, YS_o, F_o, G_o, fst_o, mode_o, H_o, HP_o, HQ_o, REJ_o, OWN_o, e_in_o, steps_o,
        WT_o, KS_o, OWN_T_o, LT_o, gidx_o, grows_o, gmode_o, gYS_o, gWT_o, ACC_o, TS_o, CS_o, GB_o, FB_o,
        DIRTY_o, UV_o, UT_o, UC_o, YN_o, FN_o, ERR_o, SCL_o, vals_o, tau_o, yl_o, dyl_o, ynew_o, gnew_o, y_o,
        f_o, g_o, fs_o, stay_o, SIDX_o, srows_o, sWT_o, SY_o, SYN_o, SKS_o, SF_o, STS_o, SGB_o, SFB_o, ga_o,
        gb_o, gtmp_o, FL_o, SGE_o, SFE_o, AT_o, TAU_o, WB_o, PR_o, PT_o, PH_o, PY_o, PK_o, PYN_o, PA_o, PB_o,
        PGA_o, PGB_o, PWH_o, PFS_o, PE_o, PSTEPS_o, PSIDE_o, PWID_o, PDONE_o, PC_o, PF_o, TT_o, JR_o, JT_o,
        JH_o, JY_o, JF_o, JA_o, JB_o, JGA_o, JGB_o, JWH_o, JOFF_o, POFF_o, ACL_o, CLO_o, CPOS_o, CH_o, CT_o,
        gcl_o, HL_o, HOLE_o, RB_o,
    ))
    return 0


@njit(cache=True, error_model="numpy")
def _nseg(seq, row):
    """Entries of the mode sequence of throw ``row`` so far (written in order: up to the first -1)."""
    for k in range(seq.shape[1]):
        if seq[row, k] < 0:
            return k
    return seq.shape[1]


@njit(parallel=True, cache=True, error_model="numpy")
def simulate_many_lockstep(W, basis, P, opts, seq, seq_t, stats, starts, lanes, share_floor):
    """Integrate every row of W (N x n_weights) in blocks of ``lanes`` throws up to its hand-off.

    The first of a batch's two passes (:func:`run_lockstep` runs both, as
    :class:`pitchbot.simulate.BatchSimulator` does):
    writes each row's mode sequence so far into seq/seq_t and its hand-off state
    into ``starts`` (N x core.N_RESUME), from which ``core.simulate_many(..., starts)``
    finishes every throw; with ``share_floor`` = 1 the results are the scalar engine's
    bit for bit (below 1 steps shared by the block, see :func:`run_block` and the
    module).  The second pass is a separate compiled entry point so that this module
    does not carry its own compiled copy of ``core.simulate_from`` (a minute of
    first-run compiling).  ``stats`` (N x N_STATS) receives each throw's steps in the
    block, the time it left the block and why (``S_*`` columns, ``LEAVE_*`` codes)
    and its rejected steps retried in the block.  Blocks run in parallel; a block's
    rows are scattered over the batch (k -> k * ROW_STRIDE mod N) so that blocks of
    an ordered grid cost alike.
    """
    n = W.shape[0]
    stride = ROW_STRIDE if n % ROW_STRIDE != 0 else 1
    nb = (n + lanes - 1) // lanes
    for b in prange(nb):
        lo = b * lanes
        hi = min(n, lo + lanes)
        rows = np.empty(hi - lo, dtype=np.int64)
        for k in range(lo, hi):
            rows[k - lo] = (k * stride) % n
        run_block(rows, W, basis, P, opts, seq, seq_t, stats, starts, share_floor)


CHUNK = 32_768  # rows a pass of run_lockstep (its hand-off buffer: CHUNK x core.N_RESUME doubles, 19 MB)


def run_lockstep(
    W: np.ndarray,
    basis: np.ndarray,
    P: np.ndarray,
    opts: np.ndarray,
    out: np.ndarray,
    seq: np.ndarray,
    seq_t: np.ndarray,
    stats: np.ndarray,
    lanes: int = LANES,
    share_floor: float = 1.0,
    starts: np.ndarray | None = None,
    pass_times: np.ndarray | None = None,
) -> np.ndarray:
    """Simulate every row of W (N x n_weights) into out/seq/seq_t on the lockstep engine.

    The same contract as :func:`core.simulate_many` (and with ``share_floor`` = 1 the
    same results bit for bit).  At most ``CHUNK`` rows at a time, in chunks of equal
    size (100,000 rows: four of 25,000, not three of 32,768 and one of 1,696: the
    second pass ran 0.63-0.65 us a row after chunks of 25,000 and 0.80-0.89 after chunks
    of 32,768, whose hand-off states, sequences and outputs, 45 MB, outgrow this
    machine's 32 MB cache; stop 31): the blocks (:func:`simulate_many_lockstep`) take each
    throw as far as they can and leave its hand-off state in ``starts``, then
    :func:`core.simulate_many` finishes every throw from there in parallel.
    ``starts``: a work buffer of at least min(N, CHUNK) x core.N_RESUME float64 to
    reuse between calls (allocated when None or smaller);
    returns the buffer it used, for the next call.  ``stats`` (N x N_STATS) receives
    the per-throw statistics of :func:`simulate_many_lockstep`.  ``pass_times`` (2 float64,
    or None): the wall time of the blocks and of the second pass, s, added to its entries.
    """
    n = W.shape[0]
    rows = min(n, CHUNK)
    if starts is None or starts.shape[0] < rows or starts.shape[1] != N_RESUME:
        starts = np.empty((rows, N_RESUME))
    lanes = np.int64(lanes)
    share_floor = float(share_floor)
    chunks = -(-n // CHUNK)  # ceil(n / CHUNK), 0 for no rows; their bounds as core.simulate_many's slices
    for c in range(chunks):
        lo, hi = c * n // chunks, (c + 1) * n // chunks
        w, sq, sq_t, st = W[lo:hi], seq[lo:hi], seq_t[lo:hi], starts[: hi - lo]
        t0 = time.perf_counter()
        simulate_many_lockstep(w, basis, P, opts, sq, sq_t, stats[lo:hi], st, lanes, share_floor)
        t1 = time.perf_counter()
        core.simulate_many(w, basis, P, opts, out[lo:hi], sq, sq_t, st)
        if pass_times is not None:
            pass_times[0] += t1 - t0
            pass_times[1] += time.perf_counter() - t1
    return starts
