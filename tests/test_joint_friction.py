"""Joint damping and Coulomb joint friction (issue 11 item 1, pitchbot.models.joint).

Checked against the sympy derivation (the Rayleigh function's generalised force), the
scipy reference engine (both planes, rolling and sliding contact), and the stick rule:
a link at rest stays at rest until the command exceeds the friction, and a link that
stops mid-throw is held while the command stays within it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import pitchbot
from pitchbot import RobotParams
from pitchbot.engine import core
from pitchbot.engine.reference import reference_batch, simulate_reference
from pitchbot.models.common import pack_params
from pitchbot.params import ParameterError, default_params
from pitchbot.torque import RBFBasis, torque_profile

TOL_V = 1e-6  # m/s
TOL_DIR = 1e-5  # deg
TOL_OMEGA = 1e-4  # deg/s


def paper_weights(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    W = rng.uniform(-1.0, 1.0, (n, 4))
    W[:, 0] = rng.uniform(0.2, 1.0, n)
    return W


def test_parameters_ranges_and_packing():
    p = RobotParams(joint_damping=2e-3, joint_friction=1e-3)
    P = pack_params(p, "horizontal")
    from pitchbot.models.common import P_JDAMP, P_JFRIC

    assert P[P_JDAMP] == 2e-3 and P[P_JFRIC] == 1e-3
    assert RobotParams().joint_damping == 0.0 and RobotParams().joint_friction == 0.0
    with pytest.raises(ParameterError, match="joint_damping"):
        RobotParams(joint_damping=-1.0)
    with pytest.raises(ParameterError, match="joint_friction"):
        RobotParams().replace(joint_friction=math.nan)
    assert "joint_damping" in p.describe() and "N m s/rad" in p.describe()


def test_zero_losses_are_the_old_engine_bit_for_bit():
    """joint_damping = joint_friction = 0 set explicitly gives the same bits as the default robot."""
    W = paper_weights(40, 3)
    for plane in ("horizontal", "vertical"):
        a = pitchbot.simulate_batch(W, default_params(plane), plane)
        b = pitchbot.simulate_batch(
            W, default_params(plane).replace(joint_damping=0.0, joint_friction=0.0), plane
        )
        assert np.array_equal(a.v, b.v, equal_nan=True)
        assert np.array_equal(a.omega_deg_s, b.omega_deg_s, equal_nan=True)


@pytest.mark.parametrize("which", ["finger_link", "fingertip", "stopper"])
def test_engine_rhs_matches_symbolic_derivation(which):
    """The engine's state derivative with joint damping and friction against the Euler-Lagrange
    equations with the Rayleigh function (pitchbot.symbolic), at random turning states."""
    import pitchbot.symbolic as S

    der = {"finger_link": S.derive_finger_link, "fingertip": S.derive_fingertip, "stopper": S.derive_stopper}[
        which
    ]()
    f = S.joint_accelerations_function(der)
    params = RobotParams(joint_damping=3e-3, joint_friction=2e-3)
    rng = np.random.default_rng(1)
    mode = {"finger_link": core.FINGER_LINK, "fingertip": core.FINGERTIP, "stopper": core.STOPPER}[which]
    for plane in ("horizontal", "vertical"):
        P = pack_params(params, plane)
        p = S.param_values(params, plane)
        basis = RBFBasis(params)
        w = np.array([0.5, -0.3, 0.2, 0.1])
        for _ in range(20):
            t = rng.uniform(0.0, 1.0)
            th = rng.uniform(-1, 2)
            q2 = rng.uniform(0.07, 0.16) if which == "finger_link" else rng.uniform(0.1, 1.4)
            dth = rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 20.0)
            dq2 = rng.uniform(-1, 1)
            s_j = 1.0 if dth > 0 else -1.0
            y = np.zeros(core.N_STATE)
            y[:4] = th, q2, dth, dq2
            y[core.J_STATE] = s_j
            dy = np.zeros(core.N_STATE)
            core.rhs(mode, t, y, dy, w, basis.table, P)
            tau = float(torque_profile(w, params, np.array([t]), plane)[0])
            if which == "stopper":
                (dd,) = f(th, dth, tau, params.joint_damping, params.joint_friction, s_j, p)
                assert dy[2] == pytest.approx(dd, rel=1e-9, abs=1e-9)
            else:
                dd1, dd2 = f(th, q2, dth, dq2, tau, params.joint_damping, params.joint_friction, s_j, p)
                assert dy[2] == pytest.approx(dd1, rel=1e-9, abs=1e-9)
                assert dy[3] == pytest.approx(dd2, rel=1e-9, abs=1e-9)


def test_symbolic_power_balance_with_rayleigh():
    """Along the equations with the joint's friction, d(T+V)/dt = (tau - b dtheta - f s_j) dtheta."""
    import sympy as sp

    import pitchbot.symbolic as S

    der = S.derive_stopper()
    acc = S.accelerations_with_joint(der)
    rate = der.energy_rate.subs(dict(zip(der.ddq, acc, strict=True)))
    assert sp.simplify(rate - S.joint_torque() * S.dtheta) == 0


def _compare(W, params, plane, **kw):
    ref = reference_batch(W, params=params, plane=plane, processes=1, **kw)
    fast = pitchbot.simulate_batch(W, params=params, plane=plane)
    assert np.array_equal(ref["status"], fast.status), (ref["status"], fast.status)
    assert np.array_equal(ref["modes"], fast.modes.astype(np.int64))
    rel = fast.released
    assert np.array_equal(rel, np.isfinite(ref["v"]))
    ddir = (ref["direction_deg"] - fast.direction_deg + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(ref["v"] - fast.v)[rel], initial=0.0) < TOL_V
    assert np.max(np.abs(ddir)[rel], initial=0.0) < TOL_DIR
    assert np.max(np.abs(ref["omega_deg_s"] - fast.omega_deg_s)[rel], initial=0.0) < TOL_OMEGA
    assert np.max(np.abs(ref["t_release"] - fast.t_release)) < 1e-7
    return fast


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_engine_matches_reference_with_damping(plane):
    W = paper_weights(6, 11)
    params = default_params(plane).replace(joint_damping=2e-3)
    fast = _compare(W, params, plane)
    assert fast.released.sum() >= 3


def test_engine_matches_reference_with_damping_and_sliding():
    W = paper_weights(5, 12)
    params = RobotParams(mu=0.6, joint_damping=1.5e-3)
    _compare(W, params, "horizontal")


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_engine_matches_reference_with_coulomb_friction(plane):
    W = paper_weights(5, 13)
    gain = default_params(plane).torque_gain
    params = default_params(plane).replace(joint_friction=0.05 * gain, joint_damping=1e-3)
    _compare(W, params, plane)


def test_damping_slows_the_throw():
    w = [0.451, 0.364, 0.628, 0.170]
    base = pitchbot.simulate(w)
    damped = pitchbot.simulate(w, RobotParams(joint_damping=2e-3))
    assert damped.release is not None and base.release is not None
    assert damped.release.v < base.release.v - 0.01


def test_stick_at_start_until_the_command_exceeds_the_friction():
    """Horizontal plane, disk on the stopper, link at rest: no holding torque, so the link starts to
    turn exactly where the command first reaches joint_friction (located to the root)."""
    w = np.array([0.6, 0.2, 0.3, 0.1])
    friction = 0.004  # N m: the command (gain 0.025) reaches it near t = 0.19 s
    params = RobotParams(joint_friction=friction)
    res = pitchbot.simulate(w, params, trajectory=True)
    tr = res.trajectory
    t_break = brentq(lambda t: float(torque_profile(w, params, np.array([t]))[0]) - friction, 0.0, 2 / 7)
    at_rest = tr.t[(tr.dtheta == 0.0)]
    moving = tr.t[tr.dtheta > 0.0]
    assert at_rest.max() == pytest.approx(t_break, abs=1e-9)
    assert moving.min() > t_break
    assert np.all(tr.theta[tr.t <= t_break] == params.theta0)
    # the reference agrees on the throw
    ref = simulate_reference(w, params)
    assert ref.release.v == pytest.approx(res.release.v, abs=TOL_V)


def test_friction_above_the_command_leaves_the_link_at_rest():
    w = np.array([0.3, 0.2, 0.1, 0.1])
    params = RobotParams(joint_friction=0.05)  # more than gain * sum |w| = 0.0175 N m
    res = pitchbot.simulate(w, params, trajectory=True)
    assert res.release is None
    assert np.all(res.trajectory.theta == params.theta0)


def test_link_stops_after_release_and_sticks():
    """After release the link alone coasts against damping and Coulomb friction: it stops (dtheta = 0
    located to the root) and sticks while |tau| <= friction; checked against scipy's own integration
    of I theta'' = tau - b dtheta - f sign(dtheta) from the release state."""
    from scipy.integrate import solve_ivp

    w = np.array([0.3, 0.0, 0.0, 0.0])
    params = RobotParams(joint_friction=0.003, joint_damping=1e-3)
    res = pitchbot.simulate(w, params, trajectory=True)
    rel = res.release
    assert rel is not None and rel.link_rate > 0
    inertia = params.I1_value + params.m1 * params.r_g1**2

    def rhs(t, y):
        tau = float(torque_profile(w, params, np.array([t]))[0])
        return [y[1], (tau - params.joint_damping * y[1] - params.joint_friction) / inertia]

    def stop(t, y):
        return y[1]

    stop.terminal = True
    sol = solve_ivp(rhs, (rel.t, 1.0), [rel.link_angle, rel.link_rate], events=stop, rtol=1e-11, atol=1e-13)
    t_stop = float(sol.t_events[0][0])
    theta_stop = float(sol.y_events[0][0][0])
    tr = res.trajectory
    held = (tr.dtheta == 0.0) & (tr.t > rel.t)
    assert held.any()
    assert tr.t[held].min() == pytest.approx(t_stop, abs=0.02)  # the record is coarse after release
    assert np.all(tr.theta[held] == pytest.approx(theta_stop, abs=1e-7))
    assert abs(float(torque_profile(w, params, np.array([t_stop]))[0])) <= params.joint_friction
