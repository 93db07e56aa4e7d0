"""Physical invariants of MODEL.md section 4, checked on the fast engine (relative 1e-9).

- horizontal plane, tau = 0: joint momentum dT/d(dtheta) and kinetic energy T constant
  in the finger-link and fingertip modes (and the stopper mode);
- horizontal plane, any tau: T(t) - T(0) = integral of tau dtheta dt along whole throws;
- vertical plane, tau = 0: T + V constant;
- the fingertip transition is continuous in the disk's position, velocity and spin;
- a plastic stopper impact keeps the joint momentum.

With tau = 0 in the horizontal plane the fingertip contact cannot hold (the tip can only
push the disk outward, so its normal force is negative at once); there the engine's DOP853
step (``core._step``) is driven directly, without guards.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import simpson

import pitchbot
from pitchbot import EngineOptions, Mode, RobotParams
from pitchbot.engine import core
from pitchbot.engine.reference import (
    joint_momentum,
    kinetic_energy,
    potential_energy,
    simulate_reference,
)
from pitchbot.models import finger_link, fingertip
from pitchbot.models.common import pack_params
from pitchbot.torque import RBFBasis, torque_profile

REL = 1e-9


def run_mode(mode, y0, t_stop, params, plane, w=None, options=None):
    """Integrate one mode with the engine's _integrate_mode; returns (event, t_end, record, P)."""
    basis = RBFBasis(params).table
    P = pack_params(params, plane)
    w = np.zeros(params.n_weights) if w is None else np.asarray(w, dtype=float)
    opts = (options or EngineOptions()).as_array()
    work = np.zeros((core.N_WORK, core.N_STATE))
    fstate = np.zeros(2)
    rec = np.zeros((200_000, 6))
    y = np.array(y0, dtype=float)
    rec[0] = [0.0, mode, *y]
    event, t, _, nrec, _ = core._integrate_mode(
        int(mode), 0.0, y, 1e-3, t_stop, w, basis, P, opts, work, fstate, rec, 1, True, False, -1.0
    )
    return event, t, rec[:nrec], P


def energies(rec, P):
    T = np.array([kinetic_energy(int(r[1]), r[3], r[4], r[5], P) for r in rec])
    V = np.array([potential_energy(int(r[1]), r[2], r[3], P) for r in rec])
    p = np.array([joint_momentum(int(r[1]), r[3], r[4], r[5], P) for r in rec])
    return T, V, p


# finger-link states (theta, l, dtheta, dl) where the contact holds with tau = 0:
# the link turns slowly clockwise while the disk rolls inward
FINGER_LINK_STATES = [
    (1.0219, 0.14253, -0.11340, -0.13337),
    (0.3235, 0.11579, -1.17510, -0.08601),
    (0.7912, 0.14198, -0.08052, -0.00842),
]


@pytest.mark.parametrize("y0", FINGER_LINK_STATES)
def test_finger_link_tau0_keeps_momentum_and_energy(y0):
    event, t, rec, P = run_mode(Mode.FINGER_LINK, y0, 0.5, RobotParams(), "horizontal")
    assert len(rec) > 10 and t > 0.1
    T, _, p = energies(rec, P)
    assert abs(p[0]) > 1e-6 and T[0] > 1e-7
    assert np.max(np.abs(T - T[0])) <= REL * T[0]
    assert np.max(np.abs(p - p[0])) <= REL * abs(p[0])
    assert np.ptp(rec[:, 3]) > 1e-3  # the disk did roll


def _drive_steps(mode, y0, n, h, params):
    """n fixed DOP853 steps of the engine (no guards); returns the states."""
    P = pack_params(params, "horizontal")
    basis = RBFBasis(params).table
    w = np.zeros(params.n_weights)
    n_s = core.N_STATE  # the engine's state rows (the joint state rides along, not integrated)
    K = np.zeros((16, n_s))
    f = np.zeros(n_s)
    y_new = np.zeros(n_s)
    f_new = np.zeros(n_s)
    tmp = np.zeros(n_s)
    y = np.zeros(n_s)
    y[: len(y0)] = y0
    out = [y[:4].copy()]
    t = 0.0
    core.rhs(mode, t, y, f, w, basis, P)
    for _ in range(n):
        core._step(mode, t, y, f, h, K, y_new, f_new, w, basis, P, 1e-10, 1e-12, tmp)
        t += h
        y[:] = y_new
        f[:] = f_new
        out.append(y[:4].copy())
    return np.array(out), P


@pytest.mark.parametrize("y0", [(0.3, 1.2, 6.0, -3.0), (1.0, 0.6, -4.0, 5.0), (2.0, 1.5, 10.0, -8.0)])
def test_fingertip_tau0_keeps_momentum_and_energy(y0):
    ys, P = _drive_steps(int(Mode.FINGERTIP), y0, 200, 5e-4, RobotParams())
    T = np.array([kinetic_energy(Mode.FINGERTIP, y[1], y[2], y[3], P) for y in ys])
    p = np.array([joint_momentum(Mode.FINGERTIP, y[1], y[2], y[3], P) for y in ys])
    assert np.ptp(ys[:, 1]) > 0.05  # phi moved: the mass matrix changed
    assert np.max(np.abs(T - T[0])) <= REL * T[0]
    assert np.max(np.abs(p - p[0])) <= REL * abs(p[0])


def test_stopper_tau0_keeps_energy():
    event, t, rec, P = run_mode(Mode.STOPPER, (0.3, 0.06, -2.0, 0.0), 0.2, RobotParams(), "horizontal")
    T, _, p = energies(rec, P)
    assert np.max(np.abs(T - T[0])) <= REL * T[0]


@pytest.mark.parametrize(
    "mode, y0",
    [(Mode.FINGER_LINK, (0.3, 0.07, 8.0, 0.1)), (Mode.STOPPER, (0.3, 0.06, 8.0, 0.0))],
)
def test_vertical_tau0_keeps_total_energy(mode, y0):
    params = RobotParams(hold_torque=False)
    event, t, rec, P = run_mode(mode, y0, 0.3, params, "vertical")
    T, V, _ = energies(rec, P)
    assert t > 0.05 and np.ptp(T) > 0.1 * T[0]  # gravity did work
    E = T + V
    assert np.max(np.abs(E - E[0])) <= REL * T[0]


def _work_along(tr, w, params, plane):
    """Integral of tau dtheta dt along a trajectory, mode segment by segment (Simpson)."""
    t = tr.t
    contact = tr.mode != int(Mode.FLIGHT)
    total = 0.0
    cuts = np.nonzero(np.diff(tr.mode) != 0)[0] + 1
    for seg in np.split(np.arange(len(t)), cuts):
        seg = seg[contact[seg]]
        if len(seg) < 3:
            continue
        tau = torque_profile(w, params, t[seg], plane)
        total += simpson(tau * tr.dtheta[seg], x=t[seg])
    return total


@pytest.mark.parametrize(
    "w", [(0.451, 0.364, 0.628, 0.170), (0.8, -0.3, 0.5, 0.9), (0.2, 0.9, -0.4, 0.6), (1.0, 1.0, 1.0, 1.0)]
)
def test_energy_gain_equals_motor_work_on_throws(w):
    params = RobotParams()
    r = pitchbot.simulate(w, params=params, trajectory=True, options=EngineOptions(h_max=1e-4))
    assert r.released
    tr = r.trajectory
    P = pack_params(params, "horizontal")
    last = np.nonzero(tr.mode != int(Mode.FLIGHT))[0][-1]
    T0 = kinetic_energy(int(tr.mode[0]), tr.q2[0], tr.dtheta[0], tr.dq2[0], P)
    T1 = kinetic_energy(int(tr.mode[last]), tr.q2[last], tr.dtheta[last], tr.dq2[last], P)
    modes = [m for m, _ in r.modes]
    assert Mode.STOPPER not in modes[1:]  # no plastic impact on these throws
    work = _work_along(tr, w, params, "horizontal")
    assert T1 > 1e-4
    assert abs((T1 - T0) - work) <= REL * T1


def test_reference_work_variable_matches_energy():
    w = (0.8, -0.3, 0.5, 0.9)
    r = simulate_reference(w, work=True, recontact=False)
    P = pack_params(r.params, "horizontal")
    seg = r.segments[-1]
    T1 = kinetic_energy(seg.mode, seg.y1[1], seg.y1[2], seg.y1[3], P)
    assert abs(T1 - seg.y1[4]) <= REL * T1


def test_fingertip_transition_continuous_at_random_states():
    params = RobotParams()
    P = pack_params(params, "vertical")
    rng = np.random.default_rng(3)
    for _ in range(200):
        th, dth, dl = rng.uniform(-4, 4), rng.uniform(-30, 30), rng.uniform(-3, 3)
        a = np.array(finger_link.ball_state(th, params.L, dth, dl, P))
        b = np.array(fingertip.ball_state(th, np.pi / 2, dth, -dl / params.r, P))
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_fingertip_transition_continuous_on_throws(plane):
    rng = np.random.default_rng(8)
    W = rng.uniform(-1, 1, (40, 4))
    W[:, 0] = rng.uniform(0, 1, 40)
    b = pitchbot.simulate_batch(W, plane=plane)
    rows = np.nonzero((b.modes == int(Mode.FINGERTIP)).any(axis=1))[0][:6]
    assert len(rows) >= 3
    for i in rows:
        tr = pitchbot.simulate(W[i], plane=plane, trajectory=True).trajectory
        k = np.nonzero((tr.mode[:-1] == int(Mode.FINGER_LINK)) & (tr.mode[1:] == int(Mode.FINGERTIP)))[0][0]
        assert tr.t[k] == tr.t[k + 1]
        for name in ("ball_x", "ball_y", "ball_vx", "ball_vy", "spin"):
            a, c = getattr(tr, name)[k], getattr(tr, name)[k + 1]
            assert abs(a - c) <= 1e-12 * max(1.0, abs(a)), name


def _impact_throw(params, plane, n=20_000, seed=0):
    """Weights of a throw with a finger-link -> stopper impact (searched in a seeded random set)."""
    rng = np.random.default_rng(seed)
    W = rng.uniform(-1, 1, (n, 4))
    W[:, 0] = rng.uniform(0, 1, n)
    b = pitchbot.simulate_batch(W, params=params, plane=plane)
    m = b.modes
    hit = np.nonzero(((m[:, :-1] == int(Mode.FINGER_LINK)) & (m[:, 1:] == int(Mode.STOPPER))).any(axis=1))[0]
    assert len(hit) > 0, "no throw with a stopper impact found"
    return W[hit[0]]


def test_plastic_impact_keeps_joint_momentum():
    # a strong robot in the vertical plane: gravity rolls the disk back onto the stopper
    params = RobotParams(torque_gain=1.0)
    w = _impact_throw(params, "vertical")
    r = pitchbot.simulate(w, params=params, plane="vertical", trajectory=True)
    tr = r.trajectory
    P = pack_params(params, "vertical")
    hits = np.nonzero((tr.mode[:-1] == int(Mode.FINGER_LINK)) & (tr.mode[1:] == int(Mode.STOPPER)))[0]
    assert len(hits) >= 1
    for k in hits:
        assert tr.t[k] == tr.t[k + 1]
        assert tr.dq2[k] < 0.0 and tr.dq2[k + 1] == 0.0
        assert tr.q2[k] == pytest.approx(params.l0, abs=1e-12)
        p_before = joint_momentum(Mode.FINGER_LINK, tr.q2[k], tr.dtheta[k], tr.dq2[k], P)
        p_after = joint_momentum(Mode.STOPPER, params.l0, tr.dtheta[k + 1], 0.0, P)
        assert abs(p_after - p_before) <= 1e-12 * abs(p_before)
        # plastic: kinetic energy is lost
        T_before = kinetic_energy(Mode.FINGER_LINK, tr.q2[k], tr.dtheta[k], tr.dq2[k], P)
        T_after = kinetic_energy(Mode.STOPPER, params.l0, tr.dtheta[k + 1], 0.0, P)
        assert T_after < T_before
