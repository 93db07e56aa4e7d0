"""Robot parameters: defaults, validation, TOML loading, overrides."""

import math

import numpy as np
import pytest

from pitchbot.models.common import pack_params
from pitchbot.params import (
    CANONICAL_NAMES,
    PARAM_DOCS,
    ParameterError,
    RobotParams,
    inertia_warnings,
    load_params,
    params_to_toml,
)
from pitchbot.torque import RBFBasis, check_weights, torque_profile


def test_defaults_are_table_1():
    p = RobotParams()
    assert (p.m1, p.m2, p.d, p.r_g1, p.r, p.l0) == (0.096, 0.0075, 0.015, 0.0725, 0.0365, 0.060)
    assert p.theta0 == pytest.approx(math.pi / 4)
    assert p.I1_value == pytest.approx(0.096 * (0.165**2 + 0.015**2) / 12)
    assert p.I2_value == pytest.approx(0.5 * 0.0075 * 0.0365**2)
    assert p.n_weights == 4


def test_every_canonical_name_is_documented():
    assert set(PARAM_DOCS) == set(CANONICAL_NAMES)
    for name in ("m1 m2 L d r_g1 r I1 I2 theta0 l0 torque_gain g t_end hold_torque".split()):
        assert name in CANONICAL_NAMES


def test_derived_inertia_follows_length():
    p = RobotParams().replace(L=0.2)
    assert p.I1_value == pytest.approx(0.096 * (0.2**2 + 0.015**2) / 12)
    q = p.replace(I1=1e-3)
    assert q.I1_value == 1e-3


@pytest.mark.parametrize(
    "changes, word",
    [
        ({"m1": 0.0}, "m1"),
        ({"m2": -1.0}, "m2"),
        ({"L": 0.05}, "l0"),  # l0 = 0.06 >= L
        ({"l0": 0.2}, "l0"),
        ({"r": float("nan")}, "r"),
        ({"d": float("inf")}, "d"),
        ({"I2": -1.0}, "I2"),
        ({"rbf_widths": (0.08, 0.08)}, "rbf_widths"),
        ({"rbf_widths": (0.08, 0.0, 0.08, 0.08)}, "rbf_widths"),
        ({"g": -9.81}, "g"),
        ({"t_end": 0.0}, "t_end"),
    ],
)
def test_validation_names_the_value(changes, word):
    with pytest.raises(ParameterError, match=word):
        RobotParams().replace(**changes)


def test_nan_friction_names_what_is_allowed_inf_included():
    # mu and mu_static may be inf (rolling only): a NaN there is told the range with inf, not "finite"
    for name in ("mu", "mu_static"):
        with pytest.raises(ParameterError, match=rf"^{name} = nan .*allowed: a number from 0 .*, or inf$"):
            RobotParams().replace(**{name: float("nan")})
    with pytest.raises(ParameterError, match=r"^r = nan .*allowed: a finite number$"):
        RobotParams().replace(r=float("nan"))


def test_unknown_name():
    with pytest.raises(ParameterError, match="unknown parameter 'length'"):
        load_params(assignments=["length=0.2"])
    with pytest.raises(ParameterError, match="NAME=VALUE"):
        load_params(assignments=["L0.2"])


def test_set_overrides_and_expressions():
    p = load_params(assignments=["L=0.17", "theta0=pi/3", "hold_torque=false", "rbf_centers=0.2,0.4,0.6,0.8"])
    assert p.L == 0.17 and p.theta0 == pytest.approx(math.pi / 3) and p.hold_torque is False
    assert p.rbf_centers == (0.2, 0.4, 0.6, 0.8)
    assert {"L", "theta0", "hold_torque", "rbf_centers"} <= p.user_set
    with pytest.raises(ParameterError, match="not a number"):
        load_params(assignments=["L=abc"])


def test_toml_round_trip(tmp_path):
    p = load_params(assignments=["L=0.18", "mu=0.6", "rbf_widths=0.07,0.08,0.09,0.1"])
    path = tmp_path / "robot.toml"
    path.write_text(params_to_toml(p))
    q = load_params(path)
    assert q.to_dict() == p.to_dict()


def test_toml_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("L = = 3\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_params(bad)
    with pytest.raises(ParameterError, match="cannot read"):
        load_params(tmp_path / "missing.toml")
    table = tmp_path / "robot.toml"
    table.write_text("[robot]\nL = 0.2\n")
    assert load_params(table).L == 0.2


def test_hold_torque_balances_gravity():
    from pitchbot.models import stopper

    p = RobotParams()
    P = pack_params(p, "vertical")
    tau = p.hold_torque_value("vertical")
    assert tau > 0
    assert stopper.acceleration(p.theta0, 0.0, tau, P) == pytest.approx(0.0, abs=1e-12)
    assert p.hold_torque_value("horizontal") == 0.0
    assert p.replace(hold_torque=False).hold_torque_value("vertical") == 0.0


def test_uniform_basis_fast_path_matches_direct_sum():
    """The two-exponential recurrence equals the direct sum of Gaussians."""
    from pitchbot.torque import torque

    p = RobotParams()
    basis = RBFBasis(p)
    assert basis.uniform
    direct = basis.table.copy()
    direct[2, 0] = 0.0
    w = np.array([0.3, -0.7, 0.9, 0.2])
    for t in np.linspace(0, 1, 101):
        a = torque(t, w, basis.table, 0.025, 1.0, 0.0)
        b = torque(t, w, direct, 0.025, 1.0, 0.0)
        assert a == pytest.approx(b, rel=1e-13, abs=1e-18)
    profile = torque_profile(w, p, np.array([0.5, 1.5]))
    assert profile[1] == 0.0
    assert profile[0] == pytest.approx(torque(0.5, w, basis.table, 0.025, 1.0, 0.0), rel=1e-13)


def test_check_weights():
    assert check_weights([1, 2, 3, 4], 4).shape == (4,)
    with pytest.raises(ParameterError, match="exactly 4"):
        check_weights([1, 2, 3], 4)
    with pytest.raises(ParameterError, match="w2 = nan"):
        check_weights([1, float("nan"), 3, 4], 4)
    with pytest.raises(ParameterError, match="row 2, w1"):
        check_weights([[1, 2, 3, 4], [float("inf"), 0, 0, 0]], 4)


@pytest.mark.parametrize(
    "changes",
    [{}, {"rbf_widths": (0.02, 0.05, 0.1, 0.3), "rbf_centers": (0.1, 0.3, 0.35, 0.9), "t_end": 1.3}],
)
def test_piecewise_taylor_tables_match_the_gaussians_and_their_integrals(changes):
    """The tables behind the closed-form link motion: psi, F1 = s sqrt(pi/2) erf(z),
    F2 = s sqrt(pi/2) (t - c) erf(z) + s^2 exp(-z^2), to 1e-15 absolute."""
    from pitchbot.torque import POLY_ROWS, combine_poly, poly_eval, rbf_poly_sum

    p = RobotParams().replace(**changes)
    basis = RBFBasis(p)
    t = np.linspace(0.0, p.t_end, 4001)
    for i, (c, s) in enumerate(zip(p.rbf_centers, p.rbf_widths, strict=True)):
        wi = np.zeros(4)
        wi[i] = 1.0
        z = (t - c) / (s * math.sqrt(2))
        erf = np.array([math.erf(x) for x in z])
        exact = [
            np.exp(-z * z),
            s * math.sqrt(math.pi / 2) * erf,
            s * math.sqrt(math.pi / 2) * (t - c) * erf + s * s * np.exp(-z * z),
        ]
        for kind in range(3):
            got = np.array([rbf_poly_sum(x, wi, basis.table, kind, basis.n_pieces, basis.inv_h) for x in t])
            assert np.max(np.abs(got - exact[kind])) < 1e-15
    # combined tables equal the weighted sum
    w = np.array([0.3, -0.7, 0.9, 0.2])
    coef = np.zeros((basis.n_pieces, POLY_ROWS))
    combine_poly(w, basis.table, 2, basis.n_pieces, 0, coef)
    for x in t[::97]:
        direct = rbf_poly_sum(x, w, basis.table, 2, basis.n_pieces, basis.inv_h)
        assert poly_eval(x, coef, basis.n_pieces, basis.inv_h) == pytest.approx(direct, rel=1e-14, abs=1e-17)


def test_vertical_plane_defaults_follow_the_plane():
    from pitchbot.params import VERTICAL_DEFAULTS, default_params

    v = default_params("vertical")
    assert v.theta0 == 0.0 and v.torque_gain == 0.25 and v.hold_torque is True
    assert not v.user_set
    assert default_params("horizontal") == RobotParams()
    assert load_params(plane="vertical") == v
    assert load_params(plane="vertical", assignments=["torque_gain=0.3"]).torque_gain == 0.3
    text = params_to_toml(v, "vertical")
    assert "our choice for the vertical plane" in text
    assert set(VERTICAL_DEFAULTS) == {"theta0", "torque_gain", "hold_torque"}
    with pytest.raises(ParameterError, match="plane 'sideways'"):
        default_params("sideways")


def test_printed_params_edited_give_a_consistent_robot(tmp_path):
    # `pitchbot params > robot.toml`, then change L and m1: the inertias follow the new link
    import re


    text = params_to_toml(load_params())
    assert re.search(r"^# I1 = ", text, re.M) and not re.search(r"^I1 = ", text, re.M)
    text = re.sub(r"^L = .*$", "L = 0.2", text, flags=re.M)
    text = re.sub(r"^m1 = .*$", "m1 = 0.12", text, flags=re.M)
    path = tmp_path / "robot.toml"
    path.write_text(text)
    p = load_params(path)
    assert p.L == 0.2 and p.m1 == 0.12
    assert p.I1 is None and p.I1_value == pytest.approx(0.12 * (0.2**2 + 0.015**2) / 12, rel=1e-12)
    assert p.I2_value == pytest.approx(0.5 * 0.0075 * 0.0365**2, rel=1e-12)
    assert p == load_params(assignments=["L=0.2", "m1=0.12"])
    # an older file with I1 written out: loading it after editing L keeps I1, and `params` warns
    stale = tmp_path / "stale.toml"
    stale.write_text("L = 0.2\nI1 = 0.0002196\n")
    assert inertia_warnings(load_params(stale))[0].startswith("I1 = 0.0002196 kg m^2 is set")
    assert inertia_warnings(load_params(assignments=["I1=0.0002196"])) == []  # matches the body


def test_params_command_warns_about_a_stale_inertia(tmp_path, capsys):
    from pitchbot.cli import main

    stale = tmp_path / "stale.toml"
    stale.write_text("L = 0.2\nI1 = 0.0002196\n")
    assert main(["params", "--config", str(stale)]) == 0
    cap = capsys.readouterr()
    assert "warning: I1 = 0.0002196" in cap.err and "remove I1" in cap.err
    assert "# warning: I1 = 0.0002196" in cap.out
    import tomllib

    assert tomllib.loads(cap.out)["I1"] == 0.0002196  # still a valid config file
