"""Issue 17: a release is a release only if the disk separates; re-contact counts any
penetration and may be continued through a plastic impact; issue 19's "left at rest".

Checked three ways: the fast engine against the scipy reference (written apart:
finite-difference gap acceleration, impact from the models' velocity maps), both
against an independent penalty-contact simulator (``tests/penalty.py``), and every
clean release of 2,000 random throws against the link driven alone (scipy, not the
engines' re-contact code).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pitchbot
from penalty import simulate_penalty
from pitchbot import Mode, RobotParams, Status
from pitchbot.engine import core
from pitchbot.engine.reference import (
    reference_impact,
    reference_torque,
    separation_acceleration_fd,
    simulate_reference,
)
from pitchbot.models.common import pack_params
from pitchbot.params import ParameterError
from pitchbot.simulate import ENDINGS, EngineOptions
from pitchbot.torque import RBFBasis

# The throws: reported as clean finger-link releases before (t, s), the link
# driven alone after them moves into the disk.
LISTED = {
    (0.80029174, -0.43918248, -0.02961805, 0.9614744): 0.4642,
    (0.830432, -0.671851, 0.883148, 0.544939): 0.4229,
    (0.893867, -0.33446, -0.346278, 0.662569): 0.5291,
}
ORDINARY = [(0.451, 0.364, 0.628, 0.170), (0.6, 0.2, 0.3, 0.1), (0.9, 0.1, -0.2, 0.4), (0.3, 0.5, 0.5, 0.5)]
FLAG = EngineOptions(on_recontact="flag")


def random_weights(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    W = rng.uniform(-1.0, 1.0, (n, 4))
    W[:, 0] = rng.uniform(0.0, 1.0, n)
    return W


@pytest.mark.parametrize("w", list(LISTED))
def test_listed_throws_have_no_clean_release_at_their_old_time(w):
    t_old = LISTED[w]
    r = pitchbot.simulate(w, options=FLAG)
    assert r.status == Status.NO_CLEAN_RELEASE and r.release is None and not r.status.released
    assert r.not_separated == 1 and r.ending == "no-clean-release"
    assert r.end_time == pytest.approx(t_old, abs=1e-4)
    ref = simulate_reference(w, on_recontact="flag")
    assert ref.status == Status.NO_CLEAN_RELEASE and ref.not_separated == 1
    assert ref.end_time == pytest.approx(r.end_time, abs=1e-9)
    # the freed link moves into the disk: the gap's second derivative is negative (engine's
    # closed form and the reference's finite differences of the real gap agree)
    assert ref.separation_acc < 0.0
    # in a batch too, and never counted as a release
    b = pitchbot.simulate_batch(np.array([w, ORDINARY[0]]), options=FLAG)
    assert list(b.released) == [False, True]
    assert [ENDINGS[e] for e in b.ending] == ["no-clean-release", "clean"]


@pytest.mark.parametrize("w", list(LISTED))
def test_listed_throws_continue_to_a_later_release(w):
    r = pitchbot.simulate(w)  # default: continue
    assert r.status.released and r.impacts >= 1 and r.ending == "after-recontact"
    modes = [m for m, _ in r.modes]
    k = modes.index(Mode.FLIGHT)
    assert modes[:k] == [Mode.STOPPER, Mode.FINGER_LINK] and modes[k + 1] == Mode.FINGER_LINK
    assert r.modes[k][1] == pytest.approx(LISTED[w], abs=1e-4)  # the flight starts at the old time
    assert r.release.t > r.modes[k + 1][1] > r.modes[k][1]
    ref = simulate_reference(w)
    assert [m for m, _ in ref.modes] == modes
    assert ref.status == r.status and ref.impacts == r.impacts
    assert ref.release.t == pytest.approx(r.release.t, abs=1e-7)
    assert ref.release.v == pytest.approx(r.release.v, abs=1e-6)
    assert ref.release.direction_deg == pytest.approx(r.release.direction_deg, abs=1e-5)
    assert ref.release.omega_deg_s == pytest.approx(r.release.omega_deg_s, abs=1e-3)


def test_separation_acceleration_closed_form_against_finite_differences():
    """The engine's gap acceleration at candidate releases against the reference's
    finite differences of the real link-disk gap under free motion."""
    W = np.array([*LISTED, *ORDINARY])
    params = RobotParams()
    for plane in ("horizontal", "vertical"):
        P = pack_params(params, plane)
        basis = RBFBasis(params)
        for w in W:
            ref = simulate_reference(w, plane=plane, recontact=False, on_recontact="flag")
            seg = ref.segments[-1]
            if seg.event != 0:
                continue
            y = np.asarray(seg.y1[:4], dtype=float)
            fast = core.separation_acceleration(int(seg.mode), seg.t1, y, np.asarray(w), basis.table, P)
            tau = reference_torque(w, params, plane)
            fd = separation_acceleration_fd(seg.mode, seg.t1, y, tau, P, params, plane)
            assert fast == pytest.approx(fd, rel=1e-6, abs=1e-6), (plane, w)


def _momenta(theta, dtheta, disk, contact, params):
    """(angular momentum of link + disk about the joint, disk's about the contact point), kg m^2/s."""
    bx, by, vx, vy, spin = disk
    IL = params.I1_value + params.m1 * params.r_g1**2
    joint = IL * dtheta + params.m2 * (bx * vy - by * vx) + params.I2_value * spin
    cx, cy = contact
    about_c = params.m2 * ((bx - cx) * vy - (by - cy) * vx) + params.I2_value * spin
    return joint, about_c


def _energy(dtheta, disk, params):
    """Kinetic energy of the free link and disk, J."""
    IL = params.I1_value + params.m1 * params.r_g1**2
    return 0.5 * (IL * dtheta**2 + params.m2 * (disk[2] ** 2 + disk[3] ** 2) + params.I2_value * disk[4] ** 2)


def test_impact_engine_against_reference_and_conservation():
    params = RobotParams()
    P = pack_params(params, "horizontal")
    rng = np.random.default_rng(5)
    L, d, r = params.L, params.d, params.r
    seen = set()
    for _ in range(200):
        th = rng.uniform(0.0, 2.0 * math.pi)
        e = np.array([math.cos(th), math.sin(th)])
        n = np.array([-math.sin(th), math.cos(th)])
        if rng.uniform() < 0.5:  # on the face
            lpos = rng.uniform(params.l0, L)
            centre = lpos * e + (r + d / 2 - 1e-6) * n
            contact = lpos * e + (d / 2) * n
        else:  # round the tip corner
            phi = rng.uniform(0.0, math.pi / 2)
            corner = L * e + (d / 2) * n
            u = math.cos(phi) * e + math.sin(phi) * n
            centre = corner + (r - 1e-6) * u
            contact = corner
        disk = (centre[0], centre[1], *rng.normal(0.0, 0.5, 2), rng.normal(0.0, 10.0))
        dth = rng.normal(0.0, 5.0)
        y = np.zeros(4)
        mode = core.impact(th, dth, *disk, P, y)
        got = reference_impact(th, dth, disk, P, params)
        assert got is not None and mode == int(got[0])
        np.testing.assert_allclose(y, got[1], rtol=1e-9, atol=1e-12)
        seen.add(mode)
        # after the impact: rolling contact; momenta kept (the impulse acts at the contact point
        # and the joint); kinetic energy not gained
        post = core.ball_from_state(mode, y, P)
        # (both at the disk's place after the impact, which moves it onto the surface, by 1e-6 m)
        assert math.hypot(post[0] - disk[0], post[1] - disk[1]) == pytest.approx(1e-6, rel=1e-3)
        before = _momenta(th, dth, (post[0], post[1], *disk[2:]), contact, params)
        after = _momenta(y[0], y[2], post, contact, params)
        np.testing.assert_allclose(after, before, rtol=1e-6, atol=1e-12)
        assert _energy(y[2], post, params) <= _energy(dth, disk, params) * (1 + 1e-12)
    assert seen == {int(Mode.FINGER_LINK), int(Mode.FINGERTIP)}
    # behind the link or on its end face: the model cannot continue
    y = np.zeros(4)
    assert core.impact(0.0, 1.0, 0.1, -(r + d / 2 - 1e-6), 0.0, 0.0, 0.0, P, y) == -1
    assert reference_impact(0.0, 1.0, (0.1, -(r + d / 2 - 1e-6), 0.0, 0.0, 0.0), P, params) is None


@pytest.mark.slow
def test_penalty_model_agrees_on_ordinary_throws_and_shows_the_same_continuation():
    """An independent stiff penalty model (tests/penalty.py, friction 20) against the
    engine: ordinary throws and the three listed ones, the latter continued through
    their re-contact by the engine."""
    W = np.array([*ORDINARY, *LISTED])
    pen = simulate_penalty(W)
    b = pitchbot.simulate_batch(W)
    assert [ENDINGS[e] for e in b.ending] == ["clean"] * len(ORDINARY) + ["after-recontact"] * len(LISTED)
    np.testing.assert_allclose(pen.v, b.v, atol=1e-3)
    np.testing.assert_allclose(pen.direction_deg, b.direction_deg, atol=0.05)
    np.testing.assert_allclose(pen.omega_deg_s, b.omega_deg_s, atol=2.0)
    np.testing.assert_allclose(pen.t_release, b.t_release, atol=2e-3)
    # the penalty model's disk is pushed on past the flagged time, as the engine's continuation
    flagged = pitchbot.simulate_batch(W[len(ORDINARY) :], options=FLAG)
    assert np.all(pen.t_release[len(ORDINARY) :] > flagged.t_release + 0.05)


def _drive_link_alone(W, plane: str, window: float = 0.05, n_samples: int = 4001):
    """Smallest gap, m, between the disk in free flight and the link driven alone by its command
    for `window` s after each clean release (scipy DOP853 on all links at once; the gap to the
    link rectangle written here)."""
    p = RobotParams()
    b = pitchbot.simulate_batch(W, plane=plane)
    idx = np.nonzero(b.clean)[0]
    # the batch's release rows (bit for bit simulate()'s: test_engine_reference), not 1,500 simulate()
    # calls, a quarter of this check's time
    t0 = b.t_release[idx]
    th0 = b.link_angle[idx]
    w0 = b.link_rate[idx]
    IL = p.I1_value + p.m1 * p.r_g1**2
    g = p.gravity(plane)
    Wc = W[idx]
    cs = np.asarray(p.rbf_centers)
    ks = 1.0 / (2.0 * np.asarray(p.rbf_widths) ** 2)
    hold = p.hold_torque_value(plane)
    n = len(idx)

    def f(s, y):
        t = t0 + s
        tau = p.torque_gain * np.sum(Wc * np.exp(-ks * (t[:, None] - cs) ** 2), axis=1)
        tau = np.where(t <= p.t_end, tau, 0.0) + hold
        return np.concatenate([y[n:], (tau - g * p.m1 * p.r_g1 * np.cos(y[:n])) / IL])

    ss = np.linspace(0.0, window, n_samples)
    y0 = np.concatenate([th0, w0])
    sol = solve_ivp(f, (0.0, window), y0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=ss)
    th = sol.y[:n]
    pos = np.column_stack([b.x, b.y])[idx]
    vel = np.column_stack([b.vx, b.vy])[idx]
    px = pos[:, :1] + vel[:, :1] * ss
    py = pos[:, 1:] + vel[:, 1:] * ss - 0.5 * g * ss**2
    c, s = np.cos(th), np.sin(th)
    sb = px * c + py * s
    wb = -px * s + py * c
    hd = p.d / 2
    dx = np.maximum(np.maximum(0.0, sb - p.L), -sb)
    dw = np.maximum(np.maximum(0.0, wb - hd), -hd - wb)
    inside = (dx == 0.0) & (dw == 0.0)
    depth = -np.minimum(np.minimum(p.L - sb, sb), np.minimum(hd - wb, wb + hd)) - p.r
    gap = np.where(inside, depth, np.hypot(dx, dw) - p.r)
    gap = np.where(t0[:, None] + ss[None, :] <= p.t_end, gap, np.inf)
    return idx, gap.min(axis=1)


@pytest.mark.slow
def test_no_clean_release_whose_link_driven_alone_enters_the_disk():
    W = random_weights(2000, seed=17)
    idx, gmin = _drive_link_alone(W, "horizontal")
    assert len(idx) > 1500
    bad = idx[gmin < -1e-6]
    assert bad.size == 0, f"link enters disk:: {W[bad][:5]}, gaps {gmin[gmin < -1e-6]}"


def test_left_at_rest_is_not_a_release():
    w = [0.0, -1.0, 0.0, 0.0]  # the command starts negative: the link swings away at t = 0
    r = pitchbot.simulate(w, options=FLAG)
    assert r.status == Status.LEFT_AT_REST and r.release is None and not r.released
    assert [m for m, _ in r.modes] == [Mode.STOPPER] and r.end_time == 0.0
    assert r.ending == "left-at-rest"
    ref = simulate_reference(w, on_recontact="flag")
    assert ref.status == Status.LEFT_AT_REST and ref.release is None
    b = pitchbot.simulate_batch(np.array([w, ORDINARY[0]]))
    assert list(b.released) == [False, True] and math.isnan(b.v[0])
    # with continue, a link that swings back into the resting disk picks it up again
    w2 = [0.0, -0.5, 0.5, 0.5]
    r2 = pitchbot.simulate(w2)
    modes = [m for m, _ in r2.modes]
    assert modes[:3] == [Mode.STOPPER, Mode.FLIGHT, Mode.FINGER_LINK] and r2.impacts == 1
    assert r2.modes[1][1] == 0.0 and r2.modes[2][1] > 0.5
    ref2 = simulate_reference(w2)
    assert [m for m, _ in ref2.modes] == modes and ref2.modes[2][1] == pytest.approx(r2.modes[2][1], abs=1e-8)


def test_on_recontact_is_checked():
    with pytest.raises(ParameterError, match="on_recontact"):
        EngineOptions(on_recontact="bounce")
    with pytest.raises(ParameterError, match="on_recontact"):
        simulate_reference(ORDINARY[0], on_recontact="bounce")


def test_flag_and_continue_agree_on_clean_throws():
    W = random_weights(400, seed=3)
    a = pitchbot.simulate_batch(W, options=FLAG)
    b = pitchbot.simulate_batch(W)
    clean = a.clean
    assert clean.sum() > 300
    np.testing.assert_array_equal(b.clean, clean)
    np.testing.assert_array_equal(a.v[clean], b.v[clean])
    # a flagged re-contact is a release in flag mode, an impact (or more) in continue mode
    # (or ends where the model cannot go on: a hit on the back or end face, too many switches)
    stopped = np.isin(b.status, [int(Status.NO_CLEAN_RELEASE), int(Status.CHATTER)])
    flagged = a.ending == ENDINGS.index("recontact")
    assert flagged.sum() > 10 and np.all((b.impacts[flagged] >= 1) | stopped[flagged])
    nc = a.status == int(Status.NO_CLEAN_RELEASE)
    assert np.all((b.impacts[nc] >= 1) | stopped[nc]) and np.all(a.not_separated[nc] == 1)
    assert np.all(a.recontact[nc]) and np.all(b.recontact[b.impacts > 0])
