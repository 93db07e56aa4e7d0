"""The lockstep batch engine: throws advance together in blocks of lanes.

A block holds up to ``LANES`` throws; each sweep gives every live lane one
DOP853 trial step, then the lanes that need more than a plain step leave.
The physics is not copied: the step (:func:`core._step`, the tableau of
:mod:`pitchbot.engine.tableau`), the right-hand side, the guards, the
friction record and the energies are :mod:`pitchbot.engine.core`'s, so new
parameters in ``P``, new torque families in ``w``/``basis`` and changes to
the modes reach this engine unchanged.

What the block does itself is only the plain part of a throw: accepted steps
inside a rolling mode whose guards stay positive and whose normal force stays
above the screening level of :func:`core._integrate_mode`, rejected steps,
and the stopper -> finger-link switch at t = 0 (the stopper's entry check,
where the first torque lifts the disk off the stopper at once).  A lane whose
next step needs anything else (a guard crossing to locate, a screened step
near release, the last step to the end of the command, a step-size
underflow; sliding and fingertip modes are only entered at a located event)
leaves the block at its last accepted state and is finished by the scalar
path, :func:`core.simulate_from`, which redoes that step and goes on exactly
as :func:`core.simulate_one` would: event location to the root, the release
look-ahead, the re-contact check, impacts, and every option in ``opts``.

Each lane keeps its own step size and time and the scalar engine's
arithmetic, so the results are the scalar engine's bit for bit (tested):
every status, mode sequence, release value, step count and energy.

Measured (``benchmarks/engine.py``; the module's history in the closing note
of issue 13): about 89 % (horizontal) and 69 % (vertical) of a paper-range
throw's steps run inside blocks, but a block gains little over the scalar
engine, because a step's cost is its 13 right-hand sides (about 70 ns each,
two ``exp`` calls of the torque among them), which a lane with its own time
cannot share and which numba does not vectorise; a stage-by-stage variant
over struct-of-arrays blocks measured the same.  A block sharing one step
size (and so one torque evaluation a stage) would be faster but would change
the last digits of every throw; this engine is the exact frame (blocks, the
hand-off to the scalar path, tests) such a variant can be built on.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from pitchbot.engine import core
from pitchbot.engine.core import (
    ERR_EXP,
    GUARD_SCREEN,
    J_STATE,
    MAX_FACTOR,
    MIN_FACTOR,
    N_GUARD,
    N_RESUME,
    N_ROLL,
    N_STATE,
    OPT_ATOL,
    OPT_FRICTION_FLOOR,
    OPT_HMAX,
    OPT_RTOL,
    R_E_IN,
    R_FN_MAX,
    R_H,
    R_MODE,
    R_NSEG,
    R_PEAK,
    R_STEPS,
    R_T,
    R_T_IN,
    R_Y,
    ROW_STRIDE,
    SAFETY,
    mode_energy,
    rhs,
)
from pitchbot.models.common import FINGER_LINK, P_L0, P_TEND, P_THETA0, STOPPER

__all__ = ["AUTO_USES_LOCKSTEP", "LANES", "MIN_BATCH", "simulate_many_lockstep"]

LANES = 128  # throws a block
MIN_BATCH = 512  # batches smaller than this run on the scalar path (pitchbot.simulate.BatchSimulator)
# Whether batch_engine="auto" takes this engine for batches of MIN_BATCH or more.  Off: measured
# (benchmarks/engine.py, 100,000 throws) at 0.96-1.11x the scalar engine per CPU-second, so it
# gains nothing yet and costs a second numba compile; "lockstep" still forces it.
AUTO_USES_LOCKSTEP = False
H_START = 1e-3  # first step of a throw, s (as core.simulate_one)

# per-lane statistics (stats rows of simulate_many_lockstep)
S_BLOCK_STEPS = 0  # trial steps taken in the block
S_HANDOFF_T = 1  # time the lane left the block, s (-1: finished from t = 0 by the scalar path)


@njit(cache=True, error_model="numpy")
def _hand_off(lane, row, mode, t, h, Y, e_in, t_in, nseg, steps, fst, W, basis, P, opts, out, seq, seq_t,
              start, rec):  # fmt: skip
    """Finish lane ``lane`` (throw ``row``) on the scalar path from its last accepted state."""
    start[R_MODE] = mode
    start[R_T] = t
    start[R_H] = h
    start[R_E_IN] = e_in
    start[R_T_IN] = t_in
    start[R_NSEG] = nseg
    start[R_STEPS] = steps
    start[R_FN_MAX] = fst[lane, 0]
    start[R_PEAK] = fst[lane, 1]
    for j in range(N_STATE):
        start[R_Y + j] = Y[lane, j]
    core.simulate_from(W[row], basis, P, opts, out[row], seq[row], seq_t[row], rec, start)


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
def run_block(rows, W, basis, P, opts, out, seq, seq_t, stats):
    """Simulate the throws ``rows`` (indices into W/out/seq/seq_t) as one lockstep block."""
    nl = rows.shape[0]
    rtol = opts[OPT_RTOL]
    atol = opts[OPT_ATOL]
    hmax = opts[OPT_HMAX]
    floor = opts[OPT_FRICTION_FLOOR]
    t_end = P[P_TEND]
    rec = np.zeros((0, 7))
    start = np.zeros(N_RESUME)
    fresh = np.zeros(0)
    Y = np.zeros((nl, N_STATE))
    F = np.zeros((nl, N_STATE))
    K = np.zeros((nl, 13, N_STATE))
    Fnew = np.zeros((nl, N_STATE))
    Ynew = np.zeros((nl, N_STATE))
    tmp = np.zeros(N_STATE)
    G = np.zeros((nl, N_GUARD))
    gnew = np.zeros(N_GUARD)
    fst = np.zeros((nl, 2))
    mode = np.zeros(nl, dtype=np.int64)
    T = np.zeros(nl)
    H = np.zeros(nl)
    e_in = np.zeros(nl)
    t_in = np.zeros(nl)
    nseg = np.zeros(nl, dtype=np.int64)
    steps = np.zeros(nl, dtype=np.int64)
    h_acc = np.zeros(nl)  # step size at the last accepted state
    s_acc = np.zeros(nl, dtype=np.int64)  # steps counted at the last accepted state
    rejected = np.zeros(nl, dtype=np.bool_)
    live = np.zeros(nl, dtype=np.int64)
    n_live = 0
    for i in range(nl):
        row = rows[i]
        o = out[row]
        for k in range(o.shape[0]):
            o[k] = 0.0
        for k in range(seq.shape[1]):
            seq[row, k] = -1
            seq_t[row, k] = 0.0
        Y[i, 0] = P[P_THETA0]
        Y[i, 1] = P[P_L0]
        Y[i, J_STATE] = 1.0  # as core.simulate_from (joint friction never runs here: BatchSimulator)
        seq[row, 0] = STOPPER
        nseg[i] = 1
        H[i] = H_START
        stats[row, S_BLOCK_STEPS] = 0.0
        stats[row, S_HANDOFF_T] = 0.0
        y = Y[i]
        m = STOPPER
        tk, vk = mode_energy(m, y, P)
        e0 = tk + vk
        ev = _entry(m, 0.0, y, F[i], G[i], W[row], basis, P)
        if ev == 1:
            # the stopper's entry check at t = 0: the disk leaves the stopper at
            # once (the reset of core.simulate_one: l = l0, dl = 0) and rolls
            tk, vk = mode_energy(m, y, P)
            y[5] += tk + vk - e0
            m = FINGER_LINK
            y[1] = P[P_L0]
            y[3] = 0.0
            seq[row, 1] = FINGER_LINK
            nseg[i] = 2
            tk, vk = mode_energy(m, y, P)
            e0 = tk + vk
            ev = _entry(m, 0.0, y, F[i], G[i], W[row], basis, P)
            if ev >= 0:
                # released or switched on entering the finger-link mode: the scalar path
                fst[i, 0] = 0.0
                fst[i, 1] = 0.0
                _hand_off(i, row, m, 0.0, H[i], Y, e0, 0.0, np.int64(2), np.int64(0), fst, W, basis, P, opts,
                          out, seq, seq_t, start, rec)  # fmt: skip
                continue
        elif ev >= 0:
            stats[row, S_HANDOFF_T] = -1.0
            core.simulate_from(W[row], basis, P, opts, out[row], seq[row], seq_t[row], rec, fresh)
            continue
        core._track_friction(m, y, F[i], P, floor, fst[i])
        mode[i] = m
        e_in[i] = e0
        h_acc[i] = H[i]
        live[n_live] = i
        n_live += 1

    while n_live > 0:
        kept = 0
        for a in range(n_live):
            i = live[a]
            row = rows[i]
            # the trial step (core's DOP853 step), then its verdict as core._integrate_mode gives it
            h = min(H[i], hmax, t_end - T[i])
            e = core._step(mode[i], T[i], Y[i], F[i], h, K[i], Ynew[i], Fnew[i], W[row], basis, P, rtol, atol,
                           tmp)  # fmt: skip
            steps[i] += 1
            leave = False
            if e < 1.0:
                factor = MAX_FACTOR if e == 0.0 else min(MAX_FACTOR, SAFETY * e**ERR_EXP)
                if rejected[i]:
                    factor = min(1.0, factor)
                last = h == t_end - T[i]
                core.guards(mode[i], Ynew[i], Fnew[i], P, gnew)
                screened = min(G[i, 0], gnew[0]) < GUARD_SCREEN * fst[i, 0]
                crossing = False
                for k in range(N_GUARD):
                    if G[i, k] >= 0.0 and gnew[k] < 0.0:
                        crossing = True
                if screened or crossing or last:
                    leave = True  # the scalar path redoes this step from the accepted state
                else:
                    rejected[i] = False
                    T[i] = T[i] + h
                    for j in range(N_ROLL):
                        Y[i, j] = Ynew[i, j]
                        F[i, j] = Fnew[i, j]
                    for k in range(N_GUARD):
                        G[i, k] = gnew[k]
                    core._track_friction(mode[i], Y[i], F[i], P, floor, fst[i])
                    H[i] = h * factor
                    h_acc[i] = H[i]
                    s_acc[i] = steps[i]
            else:
                H[i] = h * max(MIN_FACTOR, SAFETY * e**ERR_EXP)
                rejected[i] = True
                if H[i] < 1e-14 * max(1.0, abs(T[i])):
                    leave = True
            if leave:
                stats[row, S_BLOCK_STEPS] = s_acc[i]
                stats[row, S_HANDOFF_T] = T[i]
                _hand_off(i, row, mode[i], T[i], h_acc[i], Y, e_in[i], t_in[i], nseg[i], s_acc[i], fst, W,
                          basis, P, opts, out, seq, seq_t, start, rec)  # fmt: skip
            else:
                live[kept] = i
                kept += 1
        n_live = kept
    return 0


@njit(parallel=True, cache=True, error_model="numpy")
def simulate_many_lockstep(W, basis, P, opts, out, seq, seq_t, stats, lanes):
    """Simulate every row of W (N x n_weights) into out/seq/seq_t, ``lanes`` throws a block.

    The same contract as :func:`core.simulate_many` (and the same results, bit for
    bit); ``stats`` (N x 2) receives each throw's steps in the block and the time
    it left the block (``S_*`` columns).  Blocks run in parallel; a block's rows
    are scattered over the batch (k -> k * ROW_STRIDE mod N) so that blocks of an
    ordered grid cost alike.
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
        run_block(rows, W, basis, P, opts, out, seq, seq_t, stats)

