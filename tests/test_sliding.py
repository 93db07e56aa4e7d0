"""Sliding contact modes (finite Coulomb friction) and the energy account.

The physics of MODEL.md "Sliding": the numba models against the sympy derivation,
mu = inf against the stored rolling behaviour bit for bit, mu = 1e6 against rolling,
the invariants (energy account, non-negative dissipation, friction against slip,
angular momentum about the joint with tau = 0 in every sliding mode), and a throw
that needs a friction ratio of about 5 sliding at mu = 1.  The engine against the
scipy reference at mu = 0.3 and 1 is in tests/test_engine_reference.py.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pitchbot import symbolic as S
from pitchbot.engine import core
from pitchbot.engine.reference import joint_momentum, kinetic_energy
from pitchbot.hybrid import Mode, Status
from pitchbot.models import finger_link_sliding, fingertip_sliding, stopper_sliding
from pitchbot.models.common import pack_params
from pitchbot.params import ParameterError, RobotParams, default_params
from pitchbot.simulate import NO_SLIP_WINDOW, simulate, simulate_batch

DATA = Path(__file__).parent / "data" / "rolling_mu_inf.json"


def paper_random(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 1, n), rng.uniform(-1, 1, (n, 3))])


def closure_scale(b) -> np.ndarray:
    """The largest term of the energy account of each throw, J."""
    return np.maximum.reduce(
        [np.abs(b.work), np.abs(b.kinetic_release), np.abs(b.potential_change), np.abs(b.dissipated)]
    )


# ------------------------------------------------------------------ parameters
def test_mu_static_defaults_to_mu_and_must_not_be_below_it():
    p = RobotParams(mu=0.4)
    assert p.mu_static_value == 0.4 and p.sliding
    assert RobotParams(mu=0.4, mu_static=0.6).mu_static_value == 0.6
    with pytest.raises(ParameterError, match="mu_static"):
        RobotParams(mu=0.5, mu_static=0.3)
    assert not RobotParams().sliding
    P = pack_params(RobotParams(mu=0.4, mu_static=0.6), "horizontal")
    assert P[14] == 0.4 and P[17] == 0.6


# ------------------------------------------------------------- against sympy
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
@pytest.mark.parametrize("sigma", [1.0, -1.0])
def test_sliding_models_match_the_sympy_derivation(plane, sigma):
    params = default_params(plane).replace(mu=0.7)
    P = pack_params(params, plane)
    p = S.param_values(params, plane)
    rng = np.random.default_rng(5)
    mu_k = params.mu
    fl, ft, st = (
        S.finger_link_sliding_functions(),
        S.fingertip_sliding_functions(),
        S.stopper_sliding_functions(),
    )
    for _ in range(20):
        th, dth, dq, spin, tau = rng.uniform(-3, 3, 5)
        l = rng.uniform(params.l0, params.L)
        phi = rng.uniform(0, math.pi / 2)
        # finger-link sliding
        got = finger_link_sliding.accelerations(th, l, dth, dq, tau, sigma, P)
        want = fl.accelerations(th, l, dth, dq, spin, tau, mu_k, sigma, p)
        np.testing.assert_allclose(got[:3], want, rtol=1e-9, atol=1e-9)
        (fn,) = fl.normal_force(th, l, dth, dq, got[0], got[1], p)
        assert got[3] == pytest.approx(fn, rel=1e-9, abs=1e-12)
        (s,) = fl.slip(th, l, dth, dq, spin, p)
        assert finger_link_sliding.slip(l, dth, dq, spin, P) == pytest.approx(s, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(
            finger_link_sliding.energy(th, l, dth, dq, spin, P), fl.energy(th, l, dth, dq, spin, p),
            rtol=1e-12, atol=1e-15,
        )  # fmt: skip
        # fingertip sliding
        got = fingertip_sliding.accelerations(th, phi, dth, dq, tau, sigma, P)
        want = ft.accelerations(th, phi, dth, dq, spin, tau, mu_k, sigma, p)
        np.testing.assert_allclose(got[:3], want, rtol=1e-9, atol=1e-9)
        (fn,) = ft.normal_force(th, phi, dth, dq, got[0], got[1], p)
        assert got[3] == pytest.approx(fn, rel=1e-9, abs=1e-12)
        (s,) = ft.slip(th, phi, dth, dq, spin, p)
        assert fingertip_sliding.slip(phi, dth, dq, spin, P) == pytest.approx(s, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(
            fingertip_sliding.energy(th, phi, dth, dq, spin, P), ft.energy(th, phi, dth, dq, spin, p),
            rtol=1e-12, atol=1e-15,
        )  # fmt: skip
        # stopper sliding
        got = stopper_sliding.accelerations(th, dth, tau, sigma, P)
        want = st.accelerations(th, dth, spin, tau, mu_k, sigma, p)
        np.testing.assert_allclose(got[:2], want, rtol=1e-9, atol=1e-9)
        (s,) = st.slip(th, dth, spin, p)
        assert stopper_sliding.slip(dth, spin, P) == pytest.approx(s, rel=1e-12, abs=1e-15)


def test_derived_slip_velocities_and_friction_directions():
    """The slips MODEL.md states, derived from the contact kinematics (not assumed)."""
    import sympy as sp

    fl = S.derive_finger_link_sliding()
    assert sp.simplify(fl.slip - (S.dl + S.r * (S.dpsi - S.dtheta))) == 0
    assert list(fl.friction_jacobian) == [-S.r, 1, S.r]
    ft = S.derive_fingertip_sliding()
    assert sp.simplify(ft.slip - S.r * (S.dtheta + S.dphi - S.dpsi)) == 0
    assert list(ft.friction_jacobian) == [S.r, S.r, -S.r]
    # rolling is the zero of the slip: dpsi = the rolling spin
    assert sp.simplify(fl.slip.subs(S.dpsi, S.derive_finger_link().spin)) == 0
    assert sp.simplify(ft.slip.subs(S.dpsi, S.derive_fingertip().spin)) == 0


# ------------------------------------------------------ mu = inf and mu = 1e6
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_mu_inf_is_the_stored_rolling_behaviour_bit_for_bit(plane):
    data = json.loads(DATA.read_text())
    W = np.array([[float.fromhex(x) for x in w] for w in data["weights"]])
    stored = data[plane]
    b = simulate_batch(W, default_params(plane), plane)
    assert [int(s) for s in b.status] == stored["status"]
    assert [[int(m) for m in row if m >= 0] for row in b.modes] == stored["modes"]
    for key in ("t_release", "v", "direction_deg", "omega_deg_s", "x", "y", "peak_friction_ratio"):
        want = np.array([float.fromhex(x) for x in stored[key]])
        if key == "direction_deg":
            # numpy's arctan2 (its SIMD loops) differs in the last bit between numpy versions and
            # CPUs (numpy 2.4.6: one throw of 64 by 2e-16 relative): the engine's vx, vy are pinned
            # bit for bit through v and the rest, the direction to 1 ulp
            np.testing.assert_allclose(getattr(b, key), want, rtol=4e-16, atol=0.0, err_msg=key)
        else:
            np.testing.assert_array_equal(getattr(b, key), want, err_msg=key)
    assert not b.slip.any() and np.all(b.slide_time == 0.0) and np.all(b.slide_start == -1.0)


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_mu_1e6_agrees_with_rolling(plane):
    """mu = 1e6 is the rolling machine up to the release's last instant.

    A throw that never slides at mu = 1e6 is the rolling throw to 1e-9 (the friction
    guard only watches).  Where rolling would release from the face, f_n falls to zero
    with the friction it needs finite, so the friction guard fires just before; from
    there the Coulomb model keeps the disk on the face with f_n of order 1/mu and a
    finite friction force, a little longer than rolling (the limit mu -> inf of the
    Coulomb model is not the rolling release).  Such a throw starts sliding within
    1e-6 s of the rolling release, agrees with mu = 1e8 to 1e-6 (the limit is reached)
    and differs from rolling in v by less than 3e-3 relative (up to 1e-4 m/s in the
    horizontal plane, 1.2e-3 m/s in the vertical one).
    """
    W = paper_random(300, 11)
    roll = simulate_batch(W, default_params(plane), plane)
    huge = simulate_batch(W, default_params(plane).replace(mu=1e6), plane)
    limit = simulate_batch(W, default_params(plane).replace(mu=1e8), plane)
    # throws whose first candidate release is clean in both (a re-contact continued
    # through, issue 17, makes the two throws different throws after it)
    plain = (roll.impacts == 0) & (roll.not_separated == 0) & (huge.impacts == 0) & (huge.not_separated == 0)
    np.testing.assert_array_equal(roll.status[plain], huge.status[plain])
    rel = roll.released & plain
    assert rel.sum() > 150
    never = rel & (huge.slide_start < 0)
    slid = rel & ~never
    assert never.sum() >= 20 and slid.sum() >= 1
    # Which throws never slide, and why: a release on entering the last mode (the tip's normal
    # force jumps below zero at the finger-link -> fingertip switch: f_n never passes through the
    # small values where any finite mu runs out) never slides; every throw that slid released
    # where f_n fell continuously to zero (not on entry).  (Measured, 300 throws: horizontal 143
    # never slide, 138 of them released on entry; vertical 290, 267 on entry.)
    last = roll.n_modes - 1
    on_entry = roll.mode_times[np.arange(len(W)), last] == roll.t_release
    assert np.all(never[rel & on_entry])
    assert not np.any(on_entry[slid])
    for key in ("v", "direction_deg", "omega_deg_s", "t_release"):
        a, b = getattr(huge, key)[never], getattr(roll, key)[never]
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12, err_msg=key)
    assert np.all(huge.slide_start[slid] >= roll.t_release[slid] - 1e-6)
    np.testing.assert_allclose(huge.v[slid], roll.v[slid], rtol=3e-3, atol=1e-9)
    for key in ("v", "direction_deg", "omega_deg_s", "t_release"):
        np.testing.assert_allclose(getattr(huge, key)[slid], getattr(limit, key)[slid], rtol=1e-6, atol=1e-8)
    # before the slide the mode sequence is the rolling one
    for i in np.nonzero(slid)[0]:
        n = int(roll.n_modes[i])
        assert list(huge.modes[i, :n]) == list(roll.modes[i, :n])
        assert Mode(int(huge.modes[i, int(huge.n_modes[i]) - 1])).sliding


# ---------------------------------------------------------------- invariants
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
@pytest.mark.parametrize("mu", [0.3, 1.0, math.inf])
def test_energy_account_closes_and_dissipation_is_never_negative(plane, mu):
    params = default_params(plane)
    if math.isfinite(mu):
        params = params.replace(mu=mu)
    b = simulate_batch(paper_random(400, 3), params, plane)
    scale = closure_scale(b)
    residual = b.work - b.kinetic_release - b.potential_change - b.dissipated
    assert np.all(np.abs(residual) <= 1e-9 * scale + 1e-15)
    assert np.all(b.dissipated >= -1e-15) and np.all(b.impact_loss >= -1e-15)
    assert np.all(b.dissipated >= b.impact_loss - 1e-15)
    if math.isfinite(mu):
        assert (b.slide_time > 0).sum() > 20
        assert np.all(b.dissipated[b.slide_time > 1e-3] > 0.0)
    else:
        assert np.all(b.dissipated == b.impact_loss)


def test_friction_opposes_slip_while_sliding():
    params = default_params("horizontal").replace(mu=0.3)
    W = paper_random(200, 3)
    b = simulate_batch(W, params)
    picked = np.nonzero(b.slide_time > 5e-3)[0][:6]
    assert picked.size >= 3
    for i in picked:
        tr = simulate(W[i], params, trajectory=True).trajectory
        sliding = np.isin(tr.mode, [int(m) for m in (Mode.FINGER_LINK_SLIDING, Mode.FINGERTIP_SLIDING,
                                                       Mode.STOPPER_SLIDING)])  # fmt: skip
        s = tr.slip_velocity[sliding]
        f = tr.friction_force[sliding]
        fn = tr.normal_force[sliding]
        moving = (np.abs(s) > 1e-9) & (fn > 0.0)  # (a mode left at once on entry has f_n < 0)
        assert moving.sum() >= 3
        assert np.all(f[moving] * s[moving] <= 1e-15)  # (f_n is zero to rounding at release)
        np.testing.assert_allclose(np.abs(f[moving]), params.mu * fn[moving], rtol=1e-12, atol=1e-15)


def _moving_state(mode: Mode, params: RobotParams, rng) -> np.ndarray:
    th = rng.uniform(0, 2 * math.pi)
    if mode == Mode.FINGER_LINK_SLIDING:
        q2, dq2 = 0.5 * (params.l0 + params.L), rng.uniform(0.05, 0.2)
    elif mode == Mode.FINGERTIP_SLIDING:
        q2, dq2 = 1.0, -rng.uniform(0.5, 1.0)
    else:
        q2, dq2 = params.l0, 0.0
    dth = rng.uniform(2.0, 5.0)
    return np.array([th, q2, dth, dq2, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("mode", [Mode.FINGER_LINK_SLIDING, Mode.FINGERTIP_SLIDING, Mode.STOPPER_SLIDING])
@pytest.mark.parametrize("sigma", [1.0, -1.0])
def test_tau_zero_keeps_angular_momentum_and_energy_plus_loss_in_sliding_modes(mode, sigma):
    """Horizontal plane, tau = 0: the engine's equations of a sliding mode keep the angular
    momentum of link and disk about the joint, and T + dissipated stays T(0).

    The equations are integrated as they are (no guards: a state of tau = 0 may well have a
    negative normal force, which the algebra does not mind), for 20 ms of slip of one sign.
    """
    from scipy.integrate import solve_ivp

    from pitchbot.torque import RBFBasis

    params = RobotParams(mu=0.4)
    P = pack_params(params, "horizontal")
    table = RBFBasis(params).table
    w = np.zeros(params.n_weights)
    rng = np.random.default_rng(int(mode) * 10 + int(sigma > 0))
    y0 = _moving_state(mode, params, rng)
    if mode == Mode.FINGERTIP_SLIDING:
        y0[4] = y0[2] + y0[3] - sigma * 20.0
    else:
        y0[4] = y0[2] - y0[3] / params.r + sigma * 20.0
    engine_mode = int(mode) + (core.SLIP_NEG if sigma < 0 else 0)

    def f(t, y):
        dy = np.zeros(core.N_STATE)
        core.rhs(engine_mode, t, y, dy, w, table, P)
        return dy[: len(y)]  # the joint state (not integrated) is not in this y

    sol = solve_ivp(f, (0.0, 0.02), y0, rtol=1e-12, atol=1e-14, dense_output=True)
    ys = sol.sol(np.linspace(0.0, 0.02, 50))
    slip = np.array([core.slip_velocity(engine_mode, y, P) for y in ys.T])
    assert np.all(sigma * slip > 0.0)
    lmom = [joint_momentum(mode, y[1], y[2], y[3], P, y[4]) for y in ys.T]
    np.testing.assert_allclose(lmom, lmom[0], rtol=1e-9)
    energy = np.array([kinetic_energy(mode, y[1], y[2], y[3], P, y[4]) + y[6] for y in ys.T])
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    assert abs(ys[6, -1]) > 1e-9  # friction did work
    assert np.all(ys[5] == 0.0)  # tau = 0: no motor work


def test_rolling_to_sliding_keeps_the_state_and_slip_grows_away_from_zero():
    params = default_params("horizontal").replace(mu=0.3)
    W = paper_random(300, 4)
    b = simulate_batch(W, params)
    # a slip that went the wrong way would switch back at once, again and again
    assert not np.any(b.status == int(Status.CHATTER))
    for i in np.nonzero(b.slide_time > 1e-3)[0][:20]:
        times = b.mode_times[i, : b.n_modes[i]]
        modes = b.modes[i, : b.n_modes[i]]
        for k in range(1, len(modes) - 1):
            if Mode(int(modes[k])).sliding:
                assert times[k + 1] > times[k] or k + 1 == len(modes) - 1


# -------------------------------------------------------- the ratio-5 throw
# The calibrated robot of the issue: L = 0.155 m, torque_gain = 0.08 N m; these
# weights were picked from 2,000 seeded random throws (paper ranges, numpy seed 55)
# as the released one (v > 0.8 m/s) whose rolling needs the friction ratio closest
# to 5: it needs 4.99 at the tip, 8 ms before release.
RATIO5_ROBOT = {"L": 0.155, "torque_gain": 0.08}
RATIO5_WEIGHTS = (0.2483, -0.0659, 0.7832, 0.4645)


def test_a_throw_that_needs_friction_ratio_5_slides_at_mu_1_and_loses_energy():
    robot = RobotParams().replace(**RATIO5_ROBOT)
    roll = simulate(RATIO5_WEIGHTS, robot)
    assert roll.status.released
    assert 4.5 <= roll.peak_friction_ratio <= 5.5
    slid = simulate(RATIO5_WEIGHTS, robot.replace(mu=1.0))
    assert slid.status.released
    assert slid.slide_start is not None and slid.slide_start < slid.release.t - NO_SLIP_WINDOW
    assert slid.slip and slid.slide_time > 1e-3
    assert any(m.sliding for m, _ in slid.modes)
    assert Mode.FINGERTIP_SLIDING in [m for m, _ in slid.modes]
    e = slid.energy
    assert e.dissipated > 1e-7 and e.impact_loss == 0.0  # about 1 uJ of 34 mJ
    assert abs(e.residual) <= 1e-9 * e.work
    assert roll.energy.dissipated == 0.0
    # what it did to the throw: the spin most (about -61 deg/s), the direction by about -0.8 deg
    assert slid.release.omega_deg_s - roll.release.omega_deg_s < -30.0
    assert abs(slid.release.direction_deg - roll.release.direction_deg) > 0.3


# ------------------------------------------------------------------------ CLI
def test_simulate_json_has_the_energy_account_and_slide_time(capsys):
    from pitchbot.cli import main

    base = ["simulate", "--weights", "0.451", "0.364", "0.628", "0.170"]
    assert main([*base, "--mu", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    e = out["energy"]
    assert set(e) == {"work_J", "kinetic_release_J", "potential_change_J", "dissipated_J", "impact_loss_J"}
    assert out["params"]["mu"] == 0.3 and out["params"]["mu_static"] == 0.3
    assert out["slide_time_s"] >= 0.0
    residual = e["work_J"] - e["kinetic_release_J"] - e["potential_change_J"] - e["dissipated_J"]
    assert abs(residual) <= 1e-9 * e["work_J"]
    assert main(base) == 0
    text = capsys.readouterr().out
    assert "energy      work" in text and "sliding" not in text


def test_bad_mu_static_is_one_line_exit_2(capsys):
    from pitchbot.cli import main

    base = ["simulate", "--weights", "0.451", "0.364", "0.628", "0.170"]
    code = main([*base, "--mu", "0.5", "--mu-static", "0.2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "mu_static" in err[0] and "allowed" in err[0]


def test_plan_help_explains_friction_options(capsys):
    from pitchbot.cli import main

    assert main(["plan", "--help"]) == 0
    text = capsys.readouterr().out
    for opt in ("--mu MU", "--mu-static MU_S", "--no-slip"):
        assert opt in text


# ------------------------------------------------------------ Coulomb impact
@pytest.mark.parametrize("mu", [0.1, 0.5, 2.0])
def test_coulomb_impact_bounds_the_tangential_impulse_and_slides_when_it_binds(mu):
    """Issue 17's plastic re-contact impact at a finite mu: the tangential impulse is at
    most mu times the normal one; where sticking would need more, the disk slides on
    after the impact.  Engine = reference; with tau = 0 in the horizontal plane the
    angular momentum about the joint is kept; kinetic energy is never gained."""
    from pitchbot.engine.reference import reference_impact

    params = RobotParams(mu=mu)
    P = pack_params(params, "horizontal")
    rng = np.random.default_rng(int(10 * mu))
    L, d, r, m2 = params.L, params.d, params.r, params.m2
    IL = params.I1_value + params.m1 * params.r_g1**2
    kinds = set()
    for _ in range(300):
        th = rng.uniform(0.0, 2.0 * math.pi)
        e = np.array([math.cos(th), math.sin(th)])
        n = np.array([-math.sin(th), math.cos(th)])
        if rng.uniform() < 0.5:  # on the face
            centre = rng.uniform(params.l0, L) * e + (r + d / 2 - 1e-6) * n
            normal = n
        else:  # round the tip corner
            phi = rng.uniform(0.0, math.pi / 2)
            normal = math.cos(phi) * e + math.sin(phi) * n
            centre = L * e + (d / 2) * n + (r - 1e-6) * normal
        vel = rng.normal(0.0, 0.5, 2)
        dth = rng.normal(0.0, 5.0)
        # the disk approaches the link's contact point (a re-contact)
        spin = rng.normal(0.0, 30.0)
        disk = (centre[0], centre[1], *vel, spin)
        y = np.zeros(7)
        mode = core.impact(th, dth, *disk, P, y)
        got = reference_impact(th, dth, disk, P, params)
        assert got is not None and mode % core.SLIP_NEG == int(got[0])
        mode_pub = Mode(int(core.public_mode(mode)))
        n_state = 5 if mode_pub.sliding else 4
        np.testing.assert_allclose(y[:n_state], got[1][:n_state], rtol=1e-9, atol=1e-11)
        post = core.ball_from_state(mode, y, P)
        jx, jy = m2 * (post[2] - vel[0]), m2 * (post[3] - vel[1])
        jn = jx * normal[0] + jy * normal[1]
        jt = -jx * normal[1] + jy * normal[0]
        if jn <= 0.0:
            continue  # the disk was leaving: no impulse to bound (the impact only keeps momentum)
        kinds.add(mode_pub.sliding)
        assert abs(jt) <= mu * jn * (1 + 1e-9) + 1e-15
        if mode_pub.sliding:
            assert abs(jt) == pytest.approx(mu * jn, rel=1e-9)  # the bound binds
            s = core.slip_velocity(mode, y, P)
            assert s != 0.0 and math.copysign(1.0, s) == (-1.0 if mode >= core.SLIP_NEG else 1.0)
        # angular momentum of link + disk about the joint (the impulses are internal)
        # (both at the disk's place after the impact, which moves it onto the surface by 1e-6 m)
        before = IL * dth + m2 * (post[0] * vel[1] - post[1] * vel[0]) + params.I2_value * spin
        after = IL * y[2] + m2 * (post[0] * post[3] - post[1] * post[2]) + params.I2_value * post[4]
        assert after == pytest.approx(before, rel=1e-9, abs=1e-14)
        e_before = 0.5 * (IL * dth**2 + m2 * (vel @ vel) + params.I2_value * spin**2)
        e_after = 0.5 * (IL * y[2] ** 2 + m2 * (post[2] ** 2 + post[3] ** 2) + params.I2_value * post[4] ** 2)
        assert e_after <= e_before * (1 + 1e-12)
    assert kinds == {True, False}


# ------------------------------------------------------- defaults that agree
def test_library_planners_accept_sliding_by_default_as_the_cli_does():
    """allow_slip defaults to True everywhere in the library, as the CLI without --no-slip."""
    import importlib
    import inspect

    from pitchbot import api, studies
    from pitchbot.cli import build_parser

    anneal, criterion, exact, planner = (
        importlib.import_module(f"pitchbot.plan.{m}") for m in ("anneal", "criterion", "exact", "planner")
    )

    funcs = [
        anneal.plan_anneal, exact.plan_exact, planner.plan, planner.seeds_from_atlas,
        criterion.seeds_from_batch, criterion.Evaluator, studies.study_independent, api.plan,
    ]  # fmt: skip
    for f in funcs:
        default = inspect.signature(f).parameters["allow_slip"].default
        assert default is True, f
    parser = build_parser()
    for argv in (["plan", "--v", "1.2"], ["study", "independent"]):
        try:
            args = parser.parse_args(argv)
        except SystemExit:  # pragma: no cover - an option renamed: say which
            pytest.fail(f"cannot parse {argv}")
        assert args.no_slip is False  # sliding accepted unless --no-slip


def test_report_sliding_robot_is_the_paper_ranges_config():
    import tomllib

    from pitchbot.report.stages import PAPER_RANGES_ROBOT

    cfg = tomllib.loads((Path(__file__).parents[1] / "configs" / "paper-ranges.toml").read_text())
    assert cfg["robot"] == PAPER_RANGES_ROBOT


# ------------------------------------------------------------------ Painleve
def test_painleve_margin_is_the_same_in_both_engines_and_vanishes_at_the_paradox():
    """The Painleve guard of a slide, det(friction-coupled) / det(M), in the engine and the
    reference: equal, 1 at mu = 0, and through zero at the tip for mu above about 8 with the
    slip sign whose friction pushes the disk into the corner (the engine ends such a slide
    with status painleve; entering one is refused: the contact jams)."""
    from pitchbot.engine.reference import slide_margin

    phis = np.linspace(0.0, math.pi / 2, 41)
    for mu, expect_zero in ((0.0, False), (1.0, False), (30.0, True)):
        P = pack_params(RobotParams(mu=mu), "horizontal")
        crossed = False
        tip = int(Mode.FINGERTIP_SLIDING)
        for sigma, internal in ((1.0, tip), (-1.0, tip + core.SLIP_NEG)):
            vals = []
            for phi in phis:
                y = np.array([0.3, phi, 1.0, -2.0, 0.0, 0.0, 0.0, 0.0])
                a = core.slide_margin(internal, y, P)
                b = slide_margin(Mode.FINGERTIP_SLIDING, y, sigma, P)
                assert a == pytest.approx(b, rel=1e-12, abs=1e-15)
                vals.append(a)
            vals = np.array(vals)
            if mu == 0.0:
                np.testing.assert_allclose(vals, 1.0, rtol=1e-12)
            crossed |= bool(np.any(vals < core.PAINLEVE_MARGIN))
        assert crossed == expect_zero, mu
    assert Status.PAINLEVE.label == "painleve" and "Painleve" in Status.PAINLEVE.message
    assert not Status.PAINLEVE.released
