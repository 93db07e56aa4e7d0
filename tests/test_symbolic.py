"""The compiled contact models against the sympy derivation, and the paper's equations.

(a) pitchbot.models.{finger_link, fingertip, stopper} agree with the lambdified derivation of
    pitchbot.symbolic at random states, in both planes, for the default and for random robot
    parameters (relative tolerance 1e-12, absolute floor 1e-12 of the largest value seen);
(b) the paper's Appendix A and eqs. 2, 3, 5, 6 against the derivation;
(c) invariants of the derivation itself: the energy identity, the ball's rotation balance,
    continuity of the ball state at the fingertip transition.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
import sympy as sp

from pitchbot import symbolic as S
from pitchbot.models import finger_link, fingertip, free_link, stopper
from pitchbot.models.common import pack_params
from pitchbot.params import RobotParams

N_STATES = 200
RTOL = 1e-12


def _random_params(seed: int) -> RobotParams:
    rng = np.random.default_rng(seed)
    L = rng.uniform(0.10, 0.30)
    return RobotParams(
        m1=rng.uniform(0.05, 0.2),
        m2=rng.uniform(0.003, 0.02),
        L=L,
        d=rng.uniform(0.005, 0.03),
        r_g1=rng.uniform(0.03, 0.1),
        r=rng.uniform(0.02, 0.05),
        I1=rng.uniform(1e-5, 1e-3),
        I2=rng.uniform(1e-6, 1e-5),
        theta0=rng.uniform(0, math.pi),
        l0=rng.uniform(0.2, 0.8) * L,
        g=rng.uniform(5.0, 15.0),
    )


PARAM_SETS = {"default": RobotParams(), "random1": _random_params(11), "random2": _random_params(12)}
CASES = [(name, plane) for name in PARAM_SETS for plane in ("horizontal", "vertical")]


def _states(seed: int, params: RobotParams, model: str) -> dict[str, np.ndarray]:
    """Random states: angles in rad, l in m, rates in rad/s and m/s, accelerations, torque in N m."""
    rng = np.random.default_rng(seed)
    n = N_STATES
    s = {
        "th": rng.uniform(-math.pi, math.pi, n),
        "dth": rng.uniform(-40.0, 40.0, n),
        "ddth": rng.uniform(-800.0, 800.0, n),
        "tau": rng.uniform(-0.1, 0.1, n),
    }
    if model == "finger_link":
        s["q2"] = rng.uniform(0.0, params.L, n)
        s["dq2"] = rng.uniform(-2.0, 2.0, n)
        s["ddq2"] = rng.uniform(-100.0, 100.0, n)
    else:
        s["q2"] = rng.uniform(-0.3, math.pi / 2 + 0.3, n)
        s["dq2"] = rng.uniform(-60.0, 60.0, n)
        s["ddq2"] = rng.uniform(-2000.0, 2000.0, n)
    return s


def _compiled(func, *arrays) -> np.ndarray:
    """Call a scalar numba function over arrays; rows = outputs, columns = states."""
    rows = [
        np.atleast_1d(np.asarray(func(*(float(a[i]) for a in arrays[:-1]), arrays[-1]), dtype=float))
        for i in range(len(arrays[0]))
    ]
    return np.array(rows).T


def _assert_close(compiled: np.ndarray, derived, what: str) -> None:
    derived = np.atleast_2d(np.array(derived, dtype=float))
    compiled = np.atleast_2d(compiled)
    assert compiled.shape == derived.shape, what
    for k, (a, b) in enumerate(zip(compiled, derived, strict=True)):
        assert np.all(np.isfinite(a)) and np.all(np.isfinite(b)), f"{what}[{k}] not finite"
        floor = RTOL * max(np.max(np.abs(b)), 1e-300)
        err = np.abs(a - b)
        tol = RTOL * np.maximum(np.abs(a), np.abs(b)) + floor
        worst = int(np.argmax(err / tol))
        assert np.all(err <= tol), (
            f"{what}[{k}]: compiled {a[worst]!r} vs derived {b[worst]!r} at state {worst} "
            f"(error {err[worst]:.3e}, allowed {tol[worst]:.3e})"
        )


# ------------------------------------------------------------------ (a) compiled vs derived
FUNCTIONS = {
    "finger_link": S.finger_link_functions,
    "fingertip": S.fingertip_functions,
    "stopper": S.stopper_functions,
}
TWO_DOF = [
    pytest.param("finger_link", finger_link, S.finger_link_functions, id="finger_link"),
    pytest.param("fingertip", fingertip, S.fingertip_functions, id="fingertip"),
]


@pytest.mark.parametrize(("pname", "plane"), CASES)
@pytest.mark.parametrize(("model", "mod", "fns"), TWO_DOF)
def test_two_dof_models_match_derivation(model, mod, fns, pname, plane):
    params = PARAM_SETS[pname]
    P = pack_params(params, plane)
    p = S.param_values(params, plane)
    f = fns()
    s = _states(zlib.crc32(f"{model}/{pname}/{plane}".encode()), params, model)
    th, q2, dth, dq2, ddth, ddq2, tau = (s[k] for k in ("th", "q2", "dth", "dq2", "ddth", "ddq2", "tau"))

    _assert_close(_compiled(mod.mass_matrix, q2, P), f.mass_matrix(th, q2, p=p), f"{model} mass_matrix")
    _assert_close(_compiled(mod.bias, q2, dth, dq2, P), f.bias(th, q2, dth, dq2, p=p), f"{model} bias")
    grav = f.gravity(th, q2, p=p)
    _assert_close(_compiled(mod.gravity, th, q2, P), grav, f"{model} gravity")
    if plane == "horizontal":
        assert np.all(np.array(grav) == 0.0)
    else:
        assert np.max(np.abs(grav[1])) > 0.0
    _assert_close(
        _compiled(mod.accelerations, th, q2, dth, dq2, tau, P),
        f.accelerations(th, q2, dth, dq2, tau, p=p),
        f"{model} accelerations",
    )
    _assert_close(
        _compiled(mod.contact_forces, th, q2, dth, dq2, ddth, ddq2, P),
        f.contact_forces(th, q2, dth, dq2, ddth, ddq2, p=p),
        f"{model} contact_forces",
    )
    _assert_close(
        _compiled(mod.ball_state, th, q2, dth, dq2, P),
        f.ball_state(th, q2, dth, dq2, p=p),
        f"{model} ball_state",
    )


@pytest.mark.parametrize(("pname", "plane"), CASES)
def test_stopper_matches_derivation(pname, plane):
    params = PARAM_SETS[pname]
    P = pack_params(params, plane)
    p = S.param_values(params, plane)
    f = S.stopper_functions()
    s = _states(zlib.crc32(f"stopper/{pname}/{plane}".encode()), params, "stopper")
    th, dth, ddth, tau = s["th"], s["dth"], s["ddth"], s["tau"]
    l0 = np.full(N_STATES, params.l0)

    # the compiled stopper uses the finger-link M11 and G1 at l0; the derivation is its own
    (m11,) = f.mass_matrix(th, p=p)
    _assert_close(_compiled(finger_link.mass_matrix, l0, P)[:1], [m11], "stopper inertia")
    _assert_close(_compiled(finger_link.gravity, th, l0, P)[:1], f.gravity(th, p=p), "stopper gravity")
    assert np.all(np.array(f.bias(th, dth, p=p)) == 0.0)
    _assert_close(
        _compiled(stopper.acceleration, th, dth, tau, P),
        f.accelerations(th, dth, tau, p=p),
        "stopper acceleration",
    )
    _assert_close(
        _compiled(stopper.contact_forces, th, dth, ddth, P),
        f.contact_forces(th, dth, ddth, p=p),
        "stopper contact_forces",
    )
    _assert_close(_compiled(stopper.ball_state, th, dth, P), f.ball_state(th, dth, p=p), "stopper ball_state")


@pytest.mark.parametrize("pname", list(PARAM_SETS))
def test_hold_torque_and_free_link_match_derivation(pname):
    """The vertical holding torque is the derived stopper G1 at theta0; the free link is the
    stopper model without the ball (m2 = I2 = 0)."""
    params = PARAM_SETS[pname]
    p = S.param_values(params, "vertical")
    f = S.stopper_functions()
    (g1,) = f.gravity(params.theta0, p)
    assert params.hold_torque_value("vertical") == pytest.approx(g1, rel=1e-13, abs=1e-15)
    s = _states(3, params, "stopper")
    no_ball = {**p, "m2": 0.0, "I2": 0.0}
    for plane in ("horizontal", "vertical"):
        P = pack_params(params, plane)
        q = {**no_ball, "g": params.gravity(plane)}
        _assert_close(
            _compiled(free_link.acceleration, s["th"], s["dth"], s["tau"], P),
            f.accelerations(s["th"], s["dth"], s["tau"], q),
            f"free_link acceleration ({plane})",
        )


def test_param_values_follow_plane():
    params = RobotParams()
    assert S.param_values(params, "horizontal")["g"] == 0.0
    assert S.param_values(params, "vertical")["g"] == params.g
    assert S.param_values(params)["I2"] == pytest.approx(0.5 * 0.0075 * 0.0365**2, rel=1e-15)
    assert tuple(S.param_values(params)) == S.PARAM_NAMES


def test_numeric_callables_scalar_and_cached():
    f = S.finger_link_functions()
    assert f is S.finger_link_functions()
    assert S.derive_fingertip() is S.derive_fingertip()
    p = S.param_values()
    m11, m12, m22 = f.mass_matrix(0.3, 0.1, p=p)
    assert isinstance(m11, float)
    a = 0.0365 + 0.0075
    m2, r, I2 = 0.0075, 0.0365, 0.5 * 0.0075 * 0.0365**2
    I1 = 0.096 * (0.165**2 + 0.015**2) / 12
    assert m11 == pytest.approx(I1 + I2 + 0.096 * 0.0725**2 + m2 * (a * a + 0.01), rel=1e-14)
    assert m12 == pytest.approx(-(m2 * a + I2 / r), rel=1e-14)
    assert m22 == pytest.approx(m2 + I2 / r**2, rel=1e-14)
    assert f.mass_matrix(0.3, 0.1, p) == (m11, m12, m22)  # p may be given positionally too
    x, y, vx, vy, spin = f.ball_state(np.zeros(3), 0.1, 1.0, np.array([0.0, 0.5, 1.0]), p)
    assert x.shape == (3,) and np.allclose(x, 0.1) and np.allclose(spin, 1.0 - np.array([0.0, 0.5, 1.0]) / r)
    with pytest.raises(TypeError):
        f.mass_matrix(0.3, p=p)
    with pytest.raises(TypeError):
        f.mass_matrix(0.3, 0.1)


# ----------------------------------------------------------------------- (b) paper checks
def test_appendix_a_nonzero_and_expected_forms():
    fl, ft = S.appendix_a()
    assert fl.model == "finger_link" and ft.model == "fingertip"
    assert fl.nonzero and ft.nonzero
    assert fl.matches_expected and ft.matches_expected
    assert sp.expand(fl.expression - 2 * S.m2 * S.dtheta**2 * S.l) == 0
    expected_ft = S.m2 * S.r * S.d * S.dtheta * (S.dtheta + S.dphi) * sp.cos(
        S.phi
    ) - 2 * S.m2 * S.r * S.L * S.dtheta * (S.dtheta + S.dphi) * sp.sin(S.phi)
    assert sp.expand(ft.expression - expected_ft) == 0
    # non-zero at a concrete state (not only "not identically zero")
    values = {S.m2: 0.0075, S.r: 0.0365, S.d: 0.015, S.L: 0.165, S.l: 0.1}
    values.update({S.dtheta: 10.0, S.dphi: -5.0, S.phi: 0.7})
    assert float(fl.expression.subs(values)) == pytest.approx(2 * 0.0075 * 100 * 0.1, rel=1e-14)
    assert abs(float(ft.expression.subs(values))) > 1e-3


def _checks() -> dict[str, S.Check]:
    return {c.name: c for c in S.paper_equation_checks()}


def test_eq2_confirmed():
    checks = _checks()
    for key in ("2a M11", "2b M12", "2c M21", "2d M22", "2e h1", "2f h2"):
        assert checks[f"eq. {key}"].holds, key


def test_eq5a_printed_is_a_typo_for_cos_phi():
    checks = _checks()
    printed = checks["eq. 5a M11 (as printed)"]
    assert not printed.holds
    assert "typo" in printed.note
    assert checks["eq. 5a M11 with cos(theta) -> cos(phi)"].holds
    # independent of the module's comparison helper: the difference is 2 m2 L r (cos phi - cos theta)
    derived = S.derive_fingertip().M[0, 0]
    diff = sp.expand(derived - printed.printed)
    assert diff != 0
    assert sp.expand(diff - 2 * S.m2 * S.L * S.r * (sp.cos(S.phi) - sp.cos(S.theta))) == 0


def test_eq5_rest_confirmed():
    checks = _checks()
    for key in ("5c M12", "5d M21", "5e M22", "5f h1", "5g h2"):
        assert checks[f"eq. {key}"].holds, key


def test_release_equations():
    checks = _checks()
    assert checks["eq. 3a v"].holds
    assert not checks["eq. 3a v (extracted text, offset r)"].holds
    assert checks["eq. 3b d_b"].holds
    assert checks["eq. 3c omega"].holds
    assert checks["eq. 6c omega"].holds
    assert not checks["eq. 6a-6b X, Y (as printed)"].holds
    assert "(d/2) theta_dot e" in checks["eq. 6a-6b X, Y (as printed)"].note
    assert checks["eq. 6a-6b X, Y with d = 0"].holds
    # the missing term, computed here directly
    c = checks["eq. 6a-6b X, Y (as printed)"]
    missing = (c.derived - c.printed).applyfunc(sp.expand)
    e = sp.Matrix([sp.cos(S.theta), sp.sin(S.theta)])
    assert (missing + (S.d / 2) * S.dtheta * e).applyfunc(sp.expand) == sp.zeros(2, 1)


def test_appendix_quadratic_forms_and_no_unexpected_failures():
    checks = _checks()
    assert checks["eq. 11 q_dot^T M q_dot"].holds
    assert checks["eq. 12 q_dot^T M q_dot"].holds
    expected_to_differ = {
        "eq. 3a v (extracted text, offset r)",
        "eq. 5a M11 (as printed)",
        "eq. 6a-6b X, Y (as printed)",
    }
    assert {name for name, c in checks.items() if not c.holds} == expected_to_differ


def test_reports():
    tex = S.latex_report()
    assert set(tex) == {
        "finger_link", "fingertip", "stopper", "finger_link_sliding", "fingertip_sliding", "stopper_sliding",
        "appendix_a", "paper_checks",
    }  # fmt: skip
    assert r"\begin{align*}" in tex["finger_link"] and r"\dot{\theta}" in tex["fingertip"]
    # the sliding modes: the derived slip velocities and the friction law are printed
    assert r"\dot{\psi}" in tex["finger_link_sliding"]
    assert r"f_{t} &= - f_{n} \mu \sigma" in tex["stopper_sliding"]
    assert r"\neq 0" in tex["appendix_a"]
    assert "eq. 5a" in tex["paper_checks"]
    text = S.text_report()
    assert "M11 = I1 + I2 + m1*r_g1**2" in text
    assert "[differs] eq. 5a M11 (as printed)" in text
    assert "s = dl + dpsi*r - dtheta*r" in text  # finger-link sliding (MODEL.md: s = dl + r (dpsi - dtheta))
    assert "s = dphi*r - dpsi*r + dtheta*r" in text  # fingertip sliding: r (dtheta + dphi - dpsi)
    assert "Stopper sliding" in text and "f_friction = -f_n*mu*sigma" in text


# ------------------------------------------------------------------- (c) invariants
@pytest.mark.parametrize("derive", [S.derive_finger_link, S.derive_fingertip, S.derive_stopper])
def test_energy_identity_symbolic(derive):
    """d(T + V)/dt = tau * dtheta along the derived equations of motion, identically."""
    der = derive()
    on_motion = der.energy_rate.subs(dict(zip(der.ddq, der.accelerations, strict=True)))
    assert sp.simplify(sp.cancel(sp.together(on_motion - S.tau * S.dtheta))) == 0


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
@pytest.mark.parametrize("which", ["finger_link", "fingertip", "stopper"])
def test_energy_identity_numeric(which, plane):
    """Same identity numerically with the compiled accelerations (ties them to the energy)."""
    params = PARAM_SETS["random1"]
    P = pack_params(params, plane)
    p = S.param_values(params, plane)
    s = _states(7, params, which)
    f = FUNCTIONS[which]()
    if which == "stopper":
        (dd,) = _compiled(stopper.acceleration, s["th"], s["dth"], s["tau"], P)
        (rate,) = f.energy_rate(s["th"], s["dth"], dd, p=p)
        scale = np.abs(s["tau"] * s["dth"]) + np.abs(f.mass_matrix(s["th"], p=p)[0] * s["dth"] * dd)
    else:
        mod = finger_link if which == "finger_link" else fingertip
        ddth, ddq2 = _compiled(mod.accelerations, s["th"], s["q2"], s["dth"], s["dq2"], s["tau"], P)
        (rate,) = f.energy_rate(s["th"], s["q2"], s["dth"], s["dq2"], ddth, ddq2, p=p)
        m11, _, _ = f.mass_matrix(s["th"], s["q2"], p=p)
        scale = np.abs(s["tau"] * s["dth"]) + np.abs(m11 * s["dth"] * ddth)
    assert np.all(np.abs(rate - s["tau"] * s["dth"]) <= 1e-11 * scale + 1e-300)


def test_ball_rotation_balances_friction():
    """On the equations of motion, I2 spin_dot equals the torque of the tangential force.

    Finger-link: the face touches the ball at -r n, so I2 spin_dot = r f_t.  Fingertip: the
    corner touches it at -r u, so I2 spin_dot = -r f_t.  Stopper: f_t is defined that way.
    """
    # (model, torque sign, factor k with I2 spin_dot - sign r f_t = k * (2nd Euler-Lagrange row))
    for der, sign, k in ((S.derive_finger_link(), 1, -S.r), (S.derive_fingertip(), -1, 1)):
        spin_dot = sum(sp.diff(der.spin, v) * a for v, a in zip(der.dq, der.ddq, strict=True))
        residual = S.I2 * spin_dot - sign * S.r * der.contact_forces[1]
        el2 = sum(der.M[1, j] * der.ddq[j] for j in range(2)) + der.h[1] + der.G[1]
        assert sp.simplify(sp.expand(residual - k * el2)) == 0, der.name
    st = S.derive_stopper()
    assert sp.simplify(st.contact_forces[1] * S.r - S.I2 * S.ddtheta) == 0


def test_fingertip_transition_is_continuous():
    """At l = L with phi = pi/2, dphi = -dl/r the ball's position, velocity and spin agree."""
    fl, ft = S.derive_finger_link(), S.derive_fingertip()
    a = sp.Matrix([*fl.ball_position, *fl.ball_velocity, fl.spin]).subs(S.l, S.L)
    b = sp.Matrix([*ft.ball_position, *ft.ball_velocity, ft.spin]).subs(
        {S.phi: sp.pi / 2, S.dphi: -S.dl / S.r}
    )
    assert (a - b).applyfunc(lambda e: sp.simplify(sp.expand_trig(e))) == sp.zeros(5, 1)


def test_horizontal_free_motion_keeps_momentum():
    """Horizontal plane, tau = 0: the joint momentum dT/d(dtheta) has zero time derivative."""
    for der in (S.derive_finger_link(), S.derive_fingertip()):
        momentum = sp.diff(der.T, S.dtheta)
        rate = sum(sp.diff(momentum, q) * dq for q, dq in zip(der.q, der.dq, strict=True)) + sum(
            sp.diff(momentum, dq) * ddq for dq, ddq in zip(der.dq, der.ddq, strict=True)
        )
        free = der.accelerations.subs({S.tau: 0, S.g: 0})
        on_motion = rate.subs(dict(zip(der.ddq, free, strict=True)))
        assert sp.simplify(sp.cancel(sp.together(on_motion))) == 0
