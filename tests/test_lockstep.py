"""The lockstep batch engine (pitchbot.engine.lockstep) against the scalar engine and the reference.

The lanes of a block share the time and the step size, but a lane stays only
while the scalar step-size rule would have taken that step, and the block's
step (torque basis once a stage, a dot product a lane) keeps the scalar
engine's order of arithmetic, so its rows must equal core.simulate_many's bit
for bit:
every output column (status, release values, energies, step counts, ...),
the mode sequence and the mode entry times.  The batches mix throws that
leave the block at every kind of hand-off (guards crossing inside a block,
screened steps near release, the end of the command, the stopper's entry
switch at t = 0, lanes that stay on the stopper) in both planes, at mu = inf
and at a finite mu (sliding taken over by the scalar path).
"""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pitchbot
from pitchbot import RobotParams
from pitchbot.engine import core, face_step, lockstep
from pitchbot.models.common import FINGER_LINK, FINGERTIP, P_GAIN, P_HOLD, P_TEND, pack_params
from pitchbot.params import ParameterError, default_params
from pitchbot.simulate import BatchSimulator, EngineOptions
from pitchbot.torque import make_basis, torque


def mixed_weights(n: int, seed: int) -> np.ndarray:
    """Paper-range weights, plus rows beyond it (w1 = 0 with a negative w2: the disk stays on the
    stopper for a while; large weights: fast throws that wrap round the tip or run to the end)."""
    rng = np.random.default_rng(seed)
    W = rng.uniform(-1.0, 1.0, (n, 4))
    W[:, 0] = rng.uniform(0.0, 1.0, n)
    k = n // 10
    W[:k, 0] = 0.0
    W[:k, 1] = -rng.uniform(0.0, 1.0, k)
    W[k : 2 * k] *= 3.0
    return W


def run(W: np.ndarray, params: RobotParams, plane: str, engine: str, **options):
    """(out, seq, seq_t, lockstep stats) of a batch on one batch engine."""
    sim = BatchSimulator(params, plane, EngineOptions(batch_engine=engine, **options))
    _, out, seq, seq_t = sim.run(W)
    return out, seq, seq_t, sim.last_stats


def assert_same(a, b) -> None:
    out_a, seq_a, t_a, _ = a
    out_b, seq_b, t_b, _ = b
    bad = np.nonzero(~np.all((out_a == out_b) | (np.isnan(out_a) & np.isnan(out_b)), axis=1))[0]
    assert bad.size == 0, f"rows {bad[:10]} differ in columns {np.nonzero(out_a[bad[0]] != out_b[bad[0]])[0]}"
    assert np.array_equal(seq_a, seq_b)
    assert np.array_equal(t_a, t_b)


ENGINES = ("scalar", "lockstep")
# shared steps against the scalar engine (both at rtol 1e-10): well inside the reference tests'
# tolerances (TOL_V 1e-7 m/s, TOL_T 1e-8 s in test_engine_reference)
SHARED_TOL_V = 1e-8  # m/s
SHARED_TOL_SPIN = 1e-6  # rad/s
SHARED_TOL_T = 1e-9  # s
SHARED_TOL_X = 1e-9  # m
SHARED_IN_BLOCK = {"horizontal": 0.5, "vertical": 0.3}  # least fraction of the steps inside blocks
CASES = [
    ("horizontal", math.inf),
    ("horizontal", 0.6),
    ("vertical", math.inf),
    ("vertical", 0.6),
]


@pytest.mark.parametrize(("plane", "mu"), CASES)
def test_lockstep_equals_scalar_bit_for_bit(plane, mu):
    params = RobotParams(mu=mu)
    W = mixed_weights(2000, seed=13)
    fast = run(W, params, plane, "lockstep")
    slow = run(W, params, plane, "scalar")
    assert_same(fast, slow)
    out, seq, _, stats = fast
    status = out[:, core.O_STATUS].astype(int)
    # the batch really exercises the engine: several outcomes, mode changes, steps inside blocks
    assert len(np.unique(status)) >= 3, np.unique(status)
    assert (out[:, core.O_N_SEG] >= 3).sum() > 50
    in_block = stats[:, lockstep.S_BLOCK_STEPS]
    total = out[:, core.O_N_STEPS]
    # own steps: a lane stays only while its step sizes are the block's (measured 24 % of the steps
    # horizontal, 10 % vertical: the first steps' sizes already differ between throws)
    assert in_block.sum() > 0.05 * total.sum(), (in_block.sum(), total.sum())
    assert np.all(in_block <= total)
    # throws left the block at different times (not all at t = 0), some from the stopper mode
    left = stats[:, lockstep.S_HANDOFF_T]
    assert (left > 0.1).sum() > 20
    if mu < math.inf:
        assert (out[:, core.O_T_SLIDE] >= 0).sum() > 20  # sliding happened (on the scalar path)
    # a rejected step is retried inside the block (the scalar path's rule, and its "no growth
    # after a rejection" handed over with R_REJECTED): no lane leaves on a rejection
    why = stats[:, lockstep.S_LEAVE]
    assert not np.any(why == lockstep.LEAVE_REJECTED)
    assert (stats[:, lockstep.S_REJECTED] > 0).sum() > 20
    # lanes retrying a step, then leaving at a crossing or near release, are the scalar engine's too
    near_event = np.isin(why, [lockstep.LEAVE_CROSSING, lockstep.LEAVE_SCREENED, lockstep.LEAVE_LOCATED])
    retried = (stats[:, lockstep.S_REJECTED] > 0) & near_event
    assert retried.sum() > 5
    # (at mu = inf no lane leaves for a screened step: below)
    assert len(np.unique(why)) >= (2 if mu == math.inf else 3), np.unique(why)
    if mu == math.inf and plane == "horizontal":
        # the events the block located: releases from the face and its end (the switch to the fingertip)
        located = why == lockstep.LEAVE_LOCATED
        switch = np.any((seq[:, :-1] == FINGER_LINK) & (seq[:, 1:] == FINGERTIP), axis=1)
        assert (located & (status == core.ST_REL_FINGER_LINK)).sum() > 100
        assert (located & switch).sum() > 100
    _check_screened_steps(plane, mu, seq, fast[2], stats, 300 if plane == "horizontal" else 0)


def _check_screened_steps(plane, mu, seq, seq_t, stats, least):
    """Screened steps on the face at mu = inf are sampled inside the block (the interpolant, its guards
    and the friction floor's crossing located there: at least ``least`` throws); a lane leaves for
    one only from the stopper; at a finite mu the scalar path samples them (horizontal: many)."""
    why = stats[:, lockstep.S_LEAVE]
    sampled = stats[:, lockstep.S_SAMPLED]
    on_face = (seq[:, 1] == FINGER_LINK) & (seq_t[:, 1] <= stats[:, lockstep.S_HANDOFF_T])
    if mu == math.inf:
        assert (sampled > 0).sum() >= least and (stats[:, lockstep.S_FLOOR] > 0).sum() >= least // 6
        assert not np.any((why == lockstep.LEAVE_SCREENED) & on_face)
        # lanes whose screened steps the block sampled went on to their event crossing in the block,
        # which the block located (the event's sub-interval found by the samples)
        assert ((sampled > 0) & (why == lockstep.LEAVE_LOCATED)).sum() >= least // 3
        if plane == "horizontal":
            # most throws leave the block with their first event located there (the others leave the
            # stopper there, or had two guards crossing in one step; in the vertical plane the default
            # robot's disk leaves the stopper late)
            assert (why == lockstep.LEAVE_LOCATED).mean() > 0.5, np.mean(why == lockstep.LEAVE_LOCATED)
    else:
        assert not np.any(sampled)
        if plane == "horizontal":
            assert ((why == lockstep.LEAVE_SCREENED) & on_face).sum() > 20


def test_screened_steps_sampled_in_the_block_on_the_vertical_robot():
    """The vertical plane's own robot (theta0, gain of default_params): its screened steps on the face
    (the gravity terms' cos/sin in the samples) are the scalar engine's bit for bit."""
    params = default_params("vertical")
    W = mixed_weights(2000, seed=17)
    fast = run(W, params, "vertical", "lockstep")
    assert_same(fast, run(W, params, "vertical", "scalar"))
    _check_screened_steps("vertical", math.inf, fast[1], fast[2], fast[3], 100)


@pytest.mark.parametrize(("plane", "mu"), CASES)
def test_shared_steps_agree_with_scalar(plane, mu):
    """Steps shared by a block: the same statuses and mode sequences as the scalar engine on 2,000
    mixed throws, release values within the integrator's local error (a lane never takes a larger
    step than its own rule), and most of a throw's steps inside blocks."""
    params = RobotParams(mu=mu)
    W = mixed_weights(2000, seed=13)
    fast = run(W, params, plane, "shared")
    slow = run(W, params, plane, "scalar")
    out, seq, seq_t, stats = fast
    ref, ref_seq, ref_t, _ = slow
    # a throw whose friction ratio just touches mu (peak ratio within 1e-9 of it) is on a knife
    # edge: the last digits decide whether it slips for a moment (seen: 1 of 2,000 at mu 0.6)
    graze = ~np.all(seq == ref_seq, axis=1) | (out[:, core.O_STATUS] != ref[:, core.O_STATUS])
    assert graze.sum() <= 3
    peak = np.maximum(out[graze, core.O_PEAK_RATIO], ref[graze, core.O_PEAK_RATIO])
    assert np.all(np.abs(peak - mu) < 1e-9)
    assert np.all((out[graze, core.O_T_SLIDE] < 0) != (ref[graze, core.O_T_SLIDE] < 0))  # one slid
    assert np.array_equal(out[~graze, core.O_STATUS], ref[~graze, core.O_STATUS])
    assert np.array_equal(seq[~graze], ref_seq[~graze])
    impacted = ref[:, core.O_N_IMPACTS] > 0  # hit times are ill-conditioned (see test_engine_reference)
    rel = (ref[:, core.O_STATUS] <= core.ST_REL_FINGERTIP) & ~impacted & ~graze
    tols = {core.O_VX: SHARED_TOL_V, core.O_VY: SHARED_TOL_V, core.O_SPIN: SHARED_TOL_SPIN,
            core.O_T_RELEASE: SHARED_TOL_T, core.O_X: SHARED_TOL_X, core.O_Y: SHARED_TOL_X}  # fmt: skip
    for col, tol in tols.items():
        err = np.abs(out[rel, col] - ref[rel, col]).max()
        assert err <= tol, (col, err)
    assert np.abs(seq_t - ref_t)[~impacted & ~graze].max() <= SHARED_TOL_T
    assert not np.array_equal(out, ref)  # the step grid really differs
    in_block = stats[:, lockstep.S_BLOCK_STEPS].sum() / out[:, core.O_N_STEPS].sum()
    assert in_block > SHARED_IN_BLOCK[plane], in_block
    assert (stats[:, lockstep.S_HANDOFF_T] > 0.1).mean() > 0.5


def test_lockstep_stays_on_stopper_in_block():
    """Vertical plane, w1 = 0: gravity holds the disk on the stopper for about half a second; the
    block (shared steps) steps the stopper mode until the reaction crosses zero, which the scalar
    path locates.
    (In the horizontal plane the disk always leaves the stopper at t = 0.)"""
    W = np.array([[0.0, -0.542, -0.712, 0.897], [0.0, -0.968, 0.655, -0.182], [0.0, -0.705, 0.507, 0.076]])
    slow = run(W, RobotParams(), "vertical", "scalar")
    assert_same(run(W, RobotParams(), "vertical", "lockstep"), slow)
    # own steps leave the block after a step or two (the throws' step sizes differ); shared ones stay
    fast = run(W, RobotParams(), "vertical", "shared")
    out, seq, seq_t, stats = fast
    assert np.array_equal(seq, slow[1]) and np.array_equal(out[:, core.O_STATUS], slow[0][:, core.O_STATUS])
    assert np.all(stats[:, lockstep.S_BLOCK_STEPS] > 3)
    assert np.all(seq[:, 1] == core.FINGER_LINK) and np.all(seq_t[:, 1] > 0.4)  # left the stopper later
    left = stats[:, lockstep.S_HANDOFF_T]
    assert np.all((left < seq_t[:, 1]) & (left > 0.3))  # at the accepted step before the crossing


@pytest.mark.parametrize(
    "options",
    [{"recontact": False}, {"on_recontact": "flag"}, {"h_max": 0.005, "rtol": 1e-8, "atol": 1e-10}],
)
def test_lockstep_honours_engine_options(options):
    W = mixed_weights(600, seed=5)
    for plane in ("horizontal", "vertical"):
        fast = run(W, RobotParams(), plane, "lockstep", **options)
        assert_same(fast, run(W, RobotParams(), plane, "scalar", **options))


def test_lockstep_other_robot_and_odd_block_sizes():
    """The vertical defaults (theta0 = 0, a larger gain, the holding torque); batches that do not fill
    the last block, and one throw alone."""
    params = default_params("vertical")
    W = mixed_weights(lockstep.LANES * 3 + 7, seed=3)
    assert_same(run(W, params, "vertical", "lockstep"), run(W, params, "vertical", "scalar"))
    assert_same(run(W[:1], params, "vertical", "lockstep"), run(W[:1], params, "vertical", "scalar"))


def test_lockstep_batch_in_several_chunks_and_a_reused_buffer(monkeypatch):
    """run_lockstep's chunks (blocks, then core.simulate_many from the hand-off buffer): a batch of
    four equal chunks (197, 198, 198, 198 rows of at most 260), run three times on one simulator (the
    buffer of 260 rows reused, a batch of two chunks between), equals the scalar engine and the
    one-chunk run, and records the wall time of its two passes."""
    W = mixed_weights(3 * 260 + 11, seed=11)
    params = RobotParams()
    whole = run(W, params, "horizontal", "lockstep")
    monkeypatch.setattr(lockstep, "CHUNK", 260)
    sim = BatchSimulator(params, "horizontal", EngineOptions(batch_engine="lockstep"))
    previous = None
    for batch in (W, W[:400], W):
        _, out, seq, seq_t = sim.run(batch)
        assert sim._starts is not None and sim._starts.shape[0] == 260
        # the wall times of the run's two passes (blocks, second pass), s: each run's own, not summed
        times = sim.last_pass_times
        assert times is not None and times.shape == (2,)
        assert np.all(np.isfinite(times)) and np.all(times > 0.0)
        assert times is not previous
        previous = times
        scalar = run(batch, params, "horizontal", "scalar")
        assert_same((out, seq, seq_t, None), scalar)
    assert_same((out, seq, seq_t, None), whole)


def test_batch_engine_option_and_auto_threshold(monkeypatch):
    sim = BatchSimulator(RobotParams())
    assert lockstep.AUTO_USES_LOCKSTEP and sim.uses_lockstep(10**6)  # auto = lockstep for big batches
    assert not sim.uses_lockstep(lockstep.MIN_BATCH - 1)
    assert sim.uses_lockstep(lockstep.MIN_BATCH)
    forced = {e: BatchSimulator(RobotParams(), options=EngineOptions(batch_engine=e)) for e in ENGINES}
    assert not forced["scalar"].uses_lockstep(10**6)
    assert forced["lockstep"].uses_lockstep(1)
    allowed = "allowed: auto, lockstep, shared, scalar"
    with pytest.raises(ParameterError, match=f"batch_engine = 'simd'; {allowed}"):
        EngineOptions(batch_engine="simd")
    # simulate_batch goes through it, and a row equals the single-throw simulate()
    W = mixed_weights(lockstep.MIN_BATCH, seed=8)
    batch = pitchbot.simulate_batch(W)
    one = pitchbot.simulate(W[77])
    assert batch.status[77] == one.status.value
    if one.release is not None:
        assert batch.v[77] == one.release.v and batch.omega_deg_s[77] == one.release.omega_deg_s


def test_cli_batch_engine_option(tmp_path, capsys):
    """simulate --weights-file --batch-engine lockstep|scalar|auto: the same bytes; --help names it;
    a bad value is one line and exit 2."""
    from pitchbot.cli import main

    W = mixed_weights(lockstep.MIN_BATCH + 3, seed=4)
    path = tmp_path / "w.csv"
    path.write_text("w1,w2,w3,w4\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in W) + "\n")
    outputs = {}
    for engine in ("lockstep", "scalar", "auto"):
        code = main(["simulate", "--weights-file", str(path), "--json", "--batch-engine", engine])
        outputs[engine] = capsys.readouterr().out
        assert code == 0
    assert outputs["lockstep"] == outputs["scalar"] == outputs["auto"]
    assert outputs["scalar"].count("\n") == len(W)
    # shared steps: the same statuses and mode sequences, the last digits of the values differ
    assert main(["simulate", "--weights-file", str(path), "--json", "--batch-engine", "shared"]) == 0
    shared = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    scalar = [json.loads(line) for line in outputs["scalar"].splitlines()]
    assert [(r["status"], r["modes"]) for r in shared] == [(r["status"], r["modes"]) for r in scalar]
    assert len({r["status"] for r in scalar}) >= 2
    assert main(["simulate", "--weights-file", str(path), "--batch-engine", "fast"]) == 2
    err = capsys.readouterr().err
    assert "--batch-engine" in err and "lockstep" in err and "Traceback" not in err and err.count("\n") == 1
    for command in ("simulate", "search"):
        assert main([command, "--help"]) == 0
        assert "--batch-engine" in capsys.readouterr().out


TORQUE_ROBOTS = {
    "uniform rbf": RobotParams(),
    "one rbf": RobotParams(rbf_centers=(0.3,), rbf_widths=(0.1,)),
    "rbf of own widths": RobotParams(rbf_centers=(0.2, 0.5, 0.55), rbf_widths=(0.05, 0.1, 0.07)),
    "spline": RobotParams(torque_family="spline", spline_n=6),
}


@pytest.mark.parametrize("name", list(TORQUE_ROBOTS))
def test_block_torque_is_torque_bit_for_bit(name):
    """The basis terms once for the block and a dot product a lane give torque()'s value exactly,
    inside [0, t_end], at its ends and outside (the command is 0 there, plus the holding torque)."""
    params = TORQUE_ROBOTS[name]
    table = make_basis(params).table
    rng = np.random.default_rng(1)
    nw = table.shape[1]
    W = rng.uniform(-1.0, 1.0, (37, nw))
    rows = np.arange(len(W))
    WT = np.ascontiguousarray(W.T)
    for plane in ("horizontal", "vertical"):
        P = pack_params(params, plane)
        t_end = P[P_TEND]
        times = np.concatenate([rng.uniform(0.0, t_end, 200), [0.0, t_end, -1e-3, t_end + 1e-9, 2 * t_end]])
        vals = np.zeros(nw)
        tau = np.zeros(len(W))
        for t in times:
            lockstep._block_torque(t, rows, W, table, P, WT, vals, tau, 0, len(W))
            expect = [torque(t, w, table, P[P_GAIN], P[P_TEND], P[P_HOLD]) for w in W]
            assert np.array_equal(tau, expect), (name, plane, t)
        shared = lockstep.basis_values(0.1, table, t_end, vals)
        assert shared == (name != "spline")  # the spline runs torque() a lane


def test_block_step_is_core_step_bit_for_bit():
    """One DOP853 step of a block (struct of arrays, shared t and h, torque once a stage) against
    core._step lane by lane: the same stages, new state, derivative and error norm, exactly; lanes
    in the stopper and the finger-link mode side by side (each lane's own right-hand side), and a
    block all on the face (the vectorized loops of _block_rates, and _block_guards against
    core.guards), both planes."""
    params = RobotParams()
    table = make_basis(params).table
    rng = np.random.default_rng(7)
    nl = 19
    W = rng.uniform(-1.0, 1.0, (nl, table.shape[1]))
    rows = np.arange(nl)
    mixed = np.where(rng.uniform(size=nl) < 0.3, core.STOPPER, core.FINGER_LINK).astype(np.int64)
    assert 0 < (mixed == core.STOPPER).sum() < nl
    for plane, face in itertools.product(("horizontal", "vertical"), (False, True)):
        mode = np.full(nl, core.FINGER_LINK, dtype=np.int64) if face else mixed
        P = pack_params(params, plane)
        Pt = tuple(float(x) for x in P)
        Y = np.zeros((nl, core.N_STATE))
        Y[:, 0] = rng.uniform(-1.0, 1.0, nl)
        Y[:, 1] = rng.uniform(0.03, 0.15, nl)
        Y[:, 2] = rng.uniform(-5.0, 5.0, nl)
        Y[:, 3] = rng.uniform(-1.0, 1.0, nl) * (mode == core.FINGER_LINK)
        Y[:, 4] = rng.uniform(-3.0, 3.0, nl)
        Y[:, core.J_STATE] = 1.0
        for t, h in ((0.0, 1e-3), (0.137, 0.02), (0.29, 0.013)):
            F = np.zeros((nl, core.N_STATE))
            for i in range(nl):
                core.rhs(mode[i], t, Y[i], F[i], W[i], table, P)
            KS = np.zeros((13, core.N_ROLL, nl))
            KS[0] = F[:, : core.N_ROLL].T
            YS = np.ascontiguousarray(Y.T)
            YN = np.zeros((core.N_ROLL, nl))
            FN = np.zeros((nl, core.N_STATE))
            ERR = np.zeros((3, nl))
            CS = np.zeros((2, nl))
            acc, ts = np.zeros((core.N_ROLL, nl)), np.zeros((core.N_ROLL, nl))
            WT = np.ascontiguousarray(W.T)
            N = core.N_STATE
            lockstep._block_step(t, h, nl, np.bool_(face), mode, rows, W, table, P, 1e-10, 1e-12, YS, KS, acc,
                                 ts, YN, FN, ERR, WT, np.zeros(W.shape[1]), np.zeros(nl), np.zeros(N),
                                 np.zeros(N), CS)  # fmt: skip
            GB, FB = np.zeros((core.N_GUARD, nl)), np.zeros((2, nl))
            if face:
                lockstep._block_guards(nl, YN, KS, np.int64(12), CS, Pt, GB, FB)
            for i in range(nl):
                K = np.zeros((16, core.N_STATE))
                y_new = np.zeros(core.N_STATE)
                f_new = np.zeros(core.N_STATE)
                e = core._step(mode[i], t, Y[i], F[i], h, K, y_new, f_new, W[i], table, P, 1e-10, 1e-12,
                               np.zeros(core.N_STATE))  # fmt: skip
                assert ERR[2, i] == e, (plane, face, t, i)
                assert np.array_equal(YN[:, i], y_new[: core.N_ROLL])
                assert np.array_equal(FN[i, : core.N_ROLL], f_new[: core.N_ROLL])
                assert np.array_equal(KS[:, :, i], K[:13, : core.N_ROLL])
                if face:
                    g = np.zeros(core.N_GUARD)
                    fn, ft = core.guards(mode[i], y_new, f_new, P, g)
                    assert np.array_equal(GB[:, i], g), (plane, t, i)
                    assert (FB[0, i], FB[1, i]) == (fn, ft)
            assert np.all(ERR[2] > 0.0) and np.all(np.isfinite(ERR[2]))


def _both_face_steps(P, table, W, Y, K0, t, h, bounds=None):
    """(KS, YN, FN, ERR, CS) of one step of lanes on the face by _block_step and by _face_block_step.

    ``h``: the step, s, or one step a class of lanes, the lanes bounds[c]..bounds[c + 1] - 1
    (_face_block_step takes them in one call, _block_step one call a class).
    """
    nl = W.shape[0]
    hs = np.atleast_1d(np.asarray(h, dtype=float))
    bounds = np.array([0, nl] if bounds is None else bounds, dtype=np.int64)
    rows = np.arange(nl)
    WT = np.ascontiguousarray(W.T)
    mode = np.full(nl, core.FINGER_LINK, dtype=np.int64)
    N, R = core.N_STATE, core.N_ROLL
    KS = np.zeros((13, R, nl))
    KS[0] = K0[:R]
    YN, FN, ERR, CS = np.zeros((R, nl)), np.zeros((nl, N)), np.zeros((3, nl)), np.zeros((2, nl))
    for c, hc in enumerate(hs):
        lo, hi = bounds[c], bounds[c + 1]
        m = hi - lo
        ks = np.ascontiguousarray(KS[:, :, lo:hi])
        yn, fn, err, cs = np.zeros((R, m)), np.zeros((m, N)), np.zeros((3, m)), np.zeros((2, m))
        work = [np.zeros((R, m)), np.zeros((R, m))]
        wt = np.ascontiguousarray(WT[:, lo:hi])
        lockstep._block_step(t, hc, m, np.bool_(True), mode[lo:hi], np.arange(m), W[lo:hi], table, P, 1e-10,
                             1e-12, Y[:, lo:hi].copy(), ks, *work, yn, fn, err, wt, np.zeros(W.shape[1]),
                             np.zeros(m), np.zeros(N), np.zeros(N), cs)  # fmt: skip
        KS[:, :, lo:hi], YN[:, lo:hi], FN[lo:hi], ERR[:, lo:hi], CS[:, lo:hi] = ks, yn, fn, err, cs
    S = face_step.STRIDE
    WB = np.full(face_step.ROWS * S, np.nan)  # nothing is read that the step does not write first

    def region(first: int, rows_: int) -> np.ndarray:
        return WB[first * S : (first + rows_) * S].reshape(rows_, S)

    region(face_step.O_YS, N)[:, :nl] = Y
    KS2 = region(face_step.O_KS, 13 * R).reshape(13, R, S)
    KS2[0, :, :nl] = K0[:R]
    FN2 = np.zeros((nl, N))
    Pt = tuple(float(x) for x in P)
    lockstep._face_block_step(t, np.int64(len(hs)), bounds[:-1].copy(), hs, nl, rows, W, table, P, Pt, 1e-10,
                              1e-12, WB, KS2, FN2, WT, np.zeros(W.shape[1]), region(face_step.O_TAU, 13),
                              region(face_step.O_H, 1)[0])  # fmt: skip
    two = (KS2[:, :, :nl], region(face_step.O_YN, R)[:, :nl], FN2, region(face_step.O_ERR, 3)[:, :nl],
           region(face_step.O_CS, 2)[:, :nl])  # fmt: skip
    return (KS, YN, FN, ERR, CS), two


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_face_loop_step_is_block_step_bit_for_bit(plane):
    """The face step as one loop over the lanes (lockstep._face_block_step, the generated
    pitchbot.engine.face_step) gives _block_step's stages, solution, y', error norms and cos/sin
    exactly, for groups of 1 to 37 lanes (the small groups it takes; horizontal: 16 and more run
    two lanes a pass, and the rest one a pass) and a full block, at times
    inside the command, across its end and past it; for the RBF and the spline families; and
    with the lanes in three classes taking steps h, h/2 and h/4 in one call (a pass's lanes at t
    take the steps they ask for: lockstep.run_block)."""
    rng = np.random.default_rng(29)
    for params in (RobotParams(), RobotParams(torque_family="spline", spline_n=6)):
        table = make_basis(params).table
        P = pack_params(params, plane)
        steps = ((0.0, 1e-3), (0.137, 0.02), (P[P_TEND] - 0.004, 0.008))
        for nl, (t, h) in itertools.product((1, 3, 8, 16, 24, 37, lockstep.LANES), steps):
            W = rng.uniform(-1.0, 1.0, (nl, table.shape[1]))
            Y = np.zeros((core.N_STATE, nl))
            Y[0] = rng.uniform(-1.0, 1.0, nl)
            Y[1] = rng.uniform(0.03, 0.15, nl)
            Y[2] = rng.uniform(-5.0, 5.0, nl)
            Y[3] = rng.uniform(-1.0, 1.0, nl)
            Y[core.J_STATE] = 1.0
            K0 = np.zeros((core.N_STATE, nl))
            for i in range(nl):
                core.rhs(core.FINGER_LINK, t, Y[:, i].copy(), K0[:, i], W[i], table, P)
            splits = [None] if nl < 3 else [None, [0, nl // 3, 2 * nl // 3, nl]]
            for bounds in splits:
                hs = h if bounds is None else [h, h / 2, h / 4]
                one, two = _both_face_steps(P, table, W, Y, K0, t, hs, bounds)
                what = (plane, params.torque_family, nl, t, bounds)
                assert np.array_equal(one[0], two[0]), what  # every stage
                assert np.array_equal(one[1], two[1]), what  # the solution
                assert np.array_equal(one[2][:, : core.N_ROLL], two[2][:, : core.N_ROLL]), what
                assert np.array_equal(one[3], two[3]), what  # the error norms
                if plane == "vertical":
                    assert np.array_equal(one[4], two[4]), what
                assert np.all(np.isfinite(one[3][2])) and np.all(one[3][2] > 0.0)
                if bounds is None:
                    single = two[1]
                else:  # the first class took the single step's h, the others their own
                    assert np.array_equal(two[1][:, : nl // 3], single[:, : nl // 3]), what
                    assert not np.any(two[1][0, nl // 3 :] == single[0, nl // 3 :]), what


def test_generated_face_step_is_up_to_date():
    """src/pitchbot/engine/face_step.py is what scripts/gen_face_step.py writes (it is generated)."""
    script = Path(__file__).resolve().parents[1] / "scripts" / "gen_face_step.py"
    done = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert face_step.STRIDE >= lockstep.LANES  # a block's lanes fit a row of the work buffer


def test_quick_step_rule_takes_the_grid_steps_of_core_next_step():
    """The block's step sizes from square roots (lockstep._quick_next_step) give core.grid_step's steps.

    Within a few ulp of core.next_step's; where the grid step of either end of the margin
    differs, lockstep._inexact_matters says so (and the block takes core.next_step itself).
    """
    rng = np.random.default_rng(7)
    hmax = 1e-3
    n = 20000
    hs = hmax * 2.0 ** -rng.integers(0, 12, n) * rng.uniform(0.5, 1.0, n)
    errs = np.concatenate([rng.uniform(0.0, 1.0, n // 2), 10.0 ** rng.uniform(-12, 0, n - n // 2)])
    errs[:10] = 0.0
    # step sizes whose next step lands a hair's breadth from a grid step (h_max / 2**k exactly)
    errs[10:200] = (core.SAFETY * hs[10:200] / (hmax * 2.0 ** -rng.integers(0, 6, 190))) ** 8
    inexact = 0
    matters = 0
    for h, e in zip(hs, errs, strict=True):
        for rej in (False, True):
            exact = core.next_step(h, e, rej, hmax)
            quick, is_exact = lockstep._quick_next_step(h, e, lockstep._error_power(e), rej, hmax)
            assert abs(quick - exact) <= 8e-16 * exact, (h, e, rej)  # ~4 ulp
            if is_exact:
                assert quick == exact
                continue
            inexact += 1
            if lockstep._inexact_matters(quick, hmax):
                matters += 1
                continue
            assert core.grid_q(quick, hmax) == core.grid_q(exact, hmax), (h, e, rej)
            assert core.grid_step(0.0123, quick, hmax, 1.0) == core.grid_step(0.0123, exact, hmax, 1.0)
    assert inexact > n and 0 < matters < inexact // 10


REFERENCE_N = 2000  # throws a plane: the "at least 2,000 throws per plane"
REFERENCE_SEED = 1313


def _cores() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def _kinds(out: np.ndarray, seq: np.ndarray, seq_t: np.ndarray, stats: np.ndarray, h_max: float) -> dict:
    """How many throws of a batch show each kind of event the engines must agree on."""
    status = out[:, core.O_STATUS].astype(int)
    # a lane that left the block mid-throw at most one step before a mode change or release the scalar
    # path then located to the root (the block's step crossed that guard, or was screened next to it)
    left = stats[:, lockstep.S_HANDOFF_T]
    later = np.where((seq >= 0) & (seq_t > left[:, None]), seq_t, np.inf).min(axis=1)
    release = np.where(status <= core.ST_REL_FINGERTIP, out[:, core.O_T_RELEASE], np.inf)
    switch = (seq[:, :-1] == FINGER_LINK) & (seq[:, 1:] == FINGERTIP)
    near = (left > 0.0) & (np.minimum(later, release) - left <= h_max)
    return {
        "released from the finger link": int((status == core.ST_REL_FINGER_LINK).sum()),
        "released from the fingertip": int((status == core.ST_REL_FINGERTIP).sum()),
        "not released": int((status >= core.ST_NO_RELEASE).sum()),
        "finger link -> fingertip": int(np.any(switch, axis=1).sum()),
        "stopper phase > 0 s": int(((seq[:, 0] == core.STOPPER) & (seq_t[:, 1] > 0.0)).sum()),
        "re-contact impacts": int((out[:, core.O_N_IMPACTS] > 0).sum()),
        "hand-off a step before an event": int(near.sum()),
        "hand-off a step before a release": int((near & (release <= later)).sum()),
    }


@pytest.mark.slow
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_engines_match_reference_2000(plane):
    """2,000 paper-range throws a plane, ONE reference run (scipy, tight tolerance, on all cores)
    shared by three comparisons: the scalar engine, the lockstep engine with each throw's own steps
    (also equal to the scalar engine bit for bit, every output column) and the lockstep engine with
    shared steps, each against the reference at the reference tests' tolerances (statuses, mode
    sequences, release values, mode times, re-contact flags; test_engine_reference.compare).

    One test a plane rather than a module fixture used by several tests: pytest-xdist's load
    distribution may send the users of a module fixture to both workers, which would run the
    reference (the whole cost) twice.  The set must keep the events the engines can disagree on:
    releases from both modes (guards located to the root), non-releases, finger link -> fingertip
    switches, stopper phases (vertical: gravity holds the disk there; horizontal: the block's
    entry switch at t = 0), re-contact impacts, and lanes that left a block one step before an event."""
    from pitchbot.engine.reference import reference_batch
    from test_engine_reference import check_against_reference, paper_weights

    W = paper_weights(REFERENCE_N, seed=REFERENCE_SEED)
    params = RobotParams()
    ref = reference_batch(W, params=params, plane=plane, processes=_cores())
    raw = {engine: run(W, params, plane, engine) for engine in ("scalar", "lockstep", "shared")}
    assert_same(raw["lockstep"], raw["scalar"])
    for engine in raw:
        options = EngineOptions(batch_engine=engine)
        check_against_reference(ref, pitchbot.simulate_batch(W, params, plane, options), plane, params)
    h_max = EngineOptions().h_max
    out, seq, seq_t, _ = raw["scalar"]
    assert np.all(seq[:, 0] == core.STOPPER)
    for engine in ("lockstep", "shared"):
        kinds = _kinds(out, seq, seq_t, raw[engine][3], h_max)
        print(f"\n{plane}, {engine}: {kinds}")
        if plane == "horizontal":  # the disk leaves the stopper at t = 0 (the block's entry switch)
            assert kinds.pop("stopper phase > 0 s") == 0 and np.all(seq_t[:, 1] == 0.0)
        else:  # vertical releases follow steps screened near release: on the scalar path
            kinds.pop("hand-off a step before a release")
        assert all(n > 0 for n in kinds.values()), kinds
    # shared steps keep most steps inside blocks (own steps: few; test_lockstep_equals_scalar_bit_for_bit)
    in_block = raw["shared"][3][:, lockstep.S_BLOCK_STEPS].sum() / raw["shared"][0][:, core.O_N_STEPS].sum()
    assert in_block > SHARED_IN_BLOCK[plane], in_block
