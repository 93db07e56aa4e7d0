"""Torque families (issue 12 item 1): tables, engine vs reference, planners, limits, plan files.

* each family's compiled torque and its antiderivative tables against plain numpy/scipy;
* the engine against the scipy reference on a few throws per family;
* the default family bit for bit the stored behaviour, also through the family route;
* limits honoured by planned commands (peak |tau| <= tau_max, peak rate <= tau_rate_max),
  checked on a dense grid by scipy independently of the planners' own peaks;
* a spline plan file, loaded by ``pitchbot simulate --plan FILE``, reproduces the planned
  release to 1e-9.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import BSpline
from scipy.special import erf

from pitchbot import RobotParams, simulate
from pitchbot.cli import main
from pitchbot.families import (
    Limits,
    RBFFamily,
    SplineFamily,
    command_peaks,
    family_from_options,
    family_of,
)
from pitchbot.params import ParameterError, default_params
from pitchbot.plan import AnnealSchedule, Target, family_seeds, plan, seeds_from_batch
from pitchbot.simulate import simulate_batch
from pitchbot.torque import RBFBasis, make_basis, rbf_poly_sum, torque, torque_profile
from test_engine_reference import compare

DATA = Path(__file__).parent / "data" / "rolling_mu_inf.json"
BASE = Target(1.23, 195.0, 868.4)


def scipy_spline(n: int, t_end: float, coef: np.ndarray) -> BSpline:
    knots = np.concatenate([[0.0] * 3, np.linspace(0.0, t_end, n - 2), [t_end] * 3])
    return BSpline(knots, coef, 3)


def compiled(kind: int, t: np.ndarray, w: np.ndarray, params: RobotParams) -> np.ndarray:
    b = make_basis(params)
    if kind == 0:
        return np.array([torque(x, w, b.table, params.torque_gain, params.t_end, 0.0) for x in t])
    return np.array([rbf_poly_sum(x, w, b.table, kind, b.n_pieces, b.inv_h) for x in t])


# ----------------------------------------------------------------------------- tables
@pytest.mark.parametrize("n", [4, 5, 8, 13])
def test_spline_torque_and_antiderivative_tables_against_scipy(n):
    rng = np.random.default_rng(n)
    t_end = 0.9
    p = RobotParams(torque_family="spline", spline_n=n, t_end=t_end)
    w = rng.uniform(-2.0, 2.0, n)
    t = np.linspace(0.0, t_end, 1201)
    spl = scipy_spline(n, t_end, w)
    tau = p.torque_gain * spl(t)
    np.testing.assert_allclose(compiled(0, t, w, p), tau, rtol=0, atol=1e-15)
    np.testing.assert_allclose(torque_profile(w, p, t), tau, rtol=0, atol=1e-15)
    F1, F2 = spl.antiderivative(1), spl.antiderivative(2)
    f1 = F1(t) - F1(0.0)
    f2 = F2(t) - F2(0.0) - t * F1(0.0)
    np.testing.assert_allclose(compiled(1, t, w, p), f1, rtol=0, atol=1e-14)
    np.testing.assert_allclose(compiled(2, t, w, p), f2, rtol=0, atol=1e-14)
    # outside the window the command is zero
    assert torque(t_end + 1e-9, w, make_basis(p).table, p.torque_gain, t_end, 0.0) == 0.0


def test_free_rbf_tables_against_numpy_and_erf():
    rng = np.random.default_rng(3)
    fam = RBFFamily(5, free_centers=True, free_widths=True)
    for _ in range(3):
        x = fam.sample(rng, 1)[0]
        p, w = fam.split(x)
        c, s = np.array(p.rbf_centers), np.array(p.rbf_widths)
        assert not RBFBasis(p).uniform
        t = np.linspace(0.0, p.t_end, 801)
        u = (t[:, None] - c) / s
        tau = p.torque_gain * np.exp(-0.5 * u * u) @ w
        np.testing.assert_allclose(compiled(0, t, w, p), tau, rtol=0, atol=1e-15)
        # antiderivatives: sigma sqrt(pi/2) erf(z), and its integral, z = (t - c) / (sigma sqrt 2)
        z = u / math.sqrt(2.0)
        F1 = s * math.sqrt(math.pi / 2) * erf(z)
        F2 = s * math.sqrt(math.pi / 2) * (t[:, None] - c) * erf(z) + s**2 * np.exp(-z * z)
        scale = float(np.sum(np.abs(w)))
        np.testing.assert_allclose(compiled(1, t, w, p), F1 @ w, rtol=0, atol=1e-15 * scale)
        np.testing.assert_allclose(compiled(2, t, w, p), F2 @ w, rtol=0, atol=1e-15 * scale)


def test_default_family_tables_and_params_unchanged():
    p = RobotParams()
    assert p.torque_family == "rbf" and p.n_weights == 4
    fam = family_of(p)
    assert isinstance(fam, RBFFamily) and fam.fixed_basis and fam.robot0 == p
    assert fam.centers == (2 / 7, 3 / 7, 4 / 7, 5 / 7) and fam.widths == (0.08,) * 4
    assert np.array_equal(make_basis(p).table, RBFBasis(p).table)
    assert RBFBasis(p).uniform
    # the same robot through family_from_options
    assert family_from_options("rbf", 4).robot0 == p


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_default_family_bit_for_bit_through_the_family_route(plane):
    """The stored behaviour (tests/data, from before the families) through the planners' evaluator."""
    from pitchbot.plan import Evaluator

    data = json.loads(DATA.read_text())
    W = np.array([[float.fromhex(x) for x in w] for w in data["weights"]])
    stored = data[plane]
    params = default_params(plane)
    ev = Evaluator(params, plane, family=family_of(params), allow_recontact=True, allow_slip=True)
    values, _, status = ev(W)
    assert [int(s) for s in status] == stored["status"]
    rel = np.array([s <= 2 for s in stored["status"]])
    for k, key in enumerate(("v", "direction_deg", "omega_deg_s")):
        want = np.array([float.fromhex(x) for x in stored[key]])
        if key == "direction_deg":  # numpy's arctan2, to 1 ulp (test_sliding.py's stored-data test says why)
            np.testing.assert_allclose(values[rel, k], want[rel], rtol=4e-16, atol=0.0, err_msg=key)
        else:
            np.testing.assert_array_equal(values[rel, k], want[rel], err_msg=key)


# ----------------------------------------------------------------------------- peaks
def test_peaks_exact_for_the_spline_and_a_bound_for_gaussians():
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 1.0, 400_001)
    for n in (4, 6, 9):
        fam = SplineFamily(n)
        for x in fam.sample(rng, 4):
            spl = scipy_spline(n, 1.0, x)
            pk, rt = command_peaks(fam.robot0, x)
            dense = 0.025 * np.max(np.abs(spl(t)))
            dense_rate = 0.025 * np.max(np.abs(spl.derivative()(t)))
            assert dense <= pk + 1e-15 and pk - dense < 1e-9 * max(pk, 1e-3)
            assert dense_rate <= rt + 1e-14 and rt - dense_rate < 1e-7 * max(rt, 1e-3)
    fam = RBFFamily(4, free_centers=True, free_widths=True)
    for x in fam.sample(rng, 4):
        p, w = fam.split(x)
        c, s = np.array(p.rbf_centers), np.array(p.rbf_widths)
        u = (t[:, None] - c) / s
        psi = np.exp(-0.5 * u * u)
        dense = 0.025 * np.max(np.abs(psi @ w))
        dense_rate = 0.025 * np.max(np.abs((-u / s * psi) @ w))
        pk, rt = command_peaks(p, w)
        assert dense <= pk <= dense * (1 + 2e-3)
        assert dense_rate <= rt <= dense_rate * (1 + 2e-3)


def test_family_interface_and_bad_options():
    fam = RBFFamily(3, free_centers=True, free_widths=True)
    assert fam.size == 9 and fam.names[:4] == ("w1", "w2", "w3", "c1") and fam.units[-1] == "s"
    x = fam.initial()
    robot, w = fam.split(x)
    assert robot.n_weights == 3 and np.array_equal(fam.vector(robot, w), x)
    assert SplineFamily(6).describe(np.ones(6))["family"] == "spline"
    d = RBFFamily(4).describe(np.array([0.4, 0.3, 0.6, 0.2]))
    assert set(d) >= {"family", "gain_Nm", "centers_s", "widths_s", "weights"}
    for bad in (
        lambda: family_from_options("spline", 3),
        lambda: family_from_options("spline", 33),
        lambda: family_from_options("rbf", 0),
        lambda: family_from_options("spline", 8, free_centers=True),
        lambda: family_from_options("bezier", 4),
        lambda: RBFFamily(2, free_centers=True, centers=(0.2, 1.5)),
        lambda: RBFFamily(2, free_widths=True, widths=(0.0, 0.1)),
        lambda: Limits(tau_max=-1.0),
        lambda: Limits(tau_rate_max=math.inf),
        lambda: fam.split(np.zeros(4)),
        lambda: RobotParams(torque_family="spline", spline_n=3),
    ):
        with pytest.raises(ParameterError):
            bad()


# ----------------------------------------------------------------------------- engine
@pytest.mark.parametrize("n", [5, 8])
def test_engine_matches_reference_spline(n):
    rng = np.random.default_rng(40 + n)
    p = RobotParams(torque_family="spline", spline_n=n)
    W = rng.uniform(-1.0, 2.0, (6, n))
    errs = compare(W, "horizontal", processes=1, params=p)
    assert errs["v"] <= 1e-7


def test_engine_matches_reference_spline_vertical():
    rng = np.random.default_rng(5)
    p = default_params("vertical").replace(torque_family="spline", spline_n=6)
    compare(rng.uniform(-0.5, 1.5, (4, 6)), "vertical", processes=1, params=p)


def test_engine_matches_reference_free_rbf():
    rng = np.random.default_rng(9)
    fam = RBFFamily(6, free_centers=True, free_widths=True)
    for x in fam.sample(rng, 2):
        robot, _ = fam.split(x)
        W = rng.uniform(-0.5, 1.0, (4, 6))
        compare(W, "horizontal", processes=1, params=robot)


# ----------------------------------------------------------------------------- planners
@pytest.fixture(scope="module")
def base_seeds():
    """The nearest throws of a coarse paper-grid atlas (step 0.25), as planner seeds."""
    axes = [np.arange(0.0, 1.0001, 0.25)] + [np.arange(-1.0, 1.0001, 0.25)] * 3
    W = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 4)
    return seeds_from_batch(simulate_batch(W))


def _dense_peaks(robot: RobotParams, w: np.ndarray) -> tuple[float, float]:
    t = np.linspace(0.0, robot.t_end, 200_001)
    if robot.torque_family == "spline":
        spl = scipy_spline(robot.spline_n, robot.t_end, w)
        return float(np.max(np.abs(robot.torque_gain * spl(t)))), float(
            np.max(np.abs(robot.torque_gain * spl.derivative()(t)))
        )
    c, s = np.array(robot.rbf_centers), np.array(robot.rbf_widths)
    u = (t[:, None] - c) / s
    psi = np.exp(-0.5 * u * u)
    return float(np.max(np.abs(robot.torque_gain * psi @ w))), float(
        np.max(np.abs(robot.torque_gain * (-u / s * psi) @ w))
    )


@pytest.mark.parametrize(
    ("fam", "peak_factor", "rate_factor"),
    [(SplineFamily(5), 1.05, 0.85), (RBFFamily(4, free_centers=True), 0.99, None)],
    ids=["spline5", "rbf4-free-centers"],
)
def test_planned_commands_honour_the_limits(base_seeds, fam, peak_factor, rate_factor):
    """Limits a little below the unconstrained answer's peaks: the planners meet them."""
    free = plan(BASE, family_seeds(fam, target=BASE, base_seeds=base_seeds, n_random=300), family=fam)
    assert free.ok
    pk0, rt0 = _dense_peaks(free.params, free.weights)
    limits = Limits(peak_factor * pk0, None if rate_factor is None else rate_factor * rt0)
    seeds = family_seeds(fam, target=BASE, base_seeds=base_seeds, n_random=300, limits=limits)
    res = plan(BASE, seeds, "exact", family=fam, limits=limits)
    assert res.ok, res.message
    assert res.family is fam and res.x is not None and res.params == fam.robot(res.x)
    pk, rt = _dense_peaks(res.params, res.weights)
    assert pk <= limits.tau_max
    assert limits.tau_rate_max is None or rt <= limits.tau_rate_max
    assert res.peaks[0] <= limits.tau_max
    # the limit changed the answer: without it the planner picks a command above the rate or peak limit
    assert pk0 > limits.tau_max or (limits.tau_rate_max is not None and rt0 > limits.tau_rate_max)
    # the annealing keeps to the limits too (every visited command is inside them)
    ann = plan(BASE, seeds, "anneal", family=fam, limits=limits, schedule=AnnealSchedule(iterations=300))
    pk, rt = _dense_peaks(ann.params, ann.weights)
    assert pk <= limits.tau_max and (limits.tau_rate_max is None or rt <= limits.tau_rate_max)
    # re-simulated from scratch: the answer's release is the planned one
    again = simulate(res.weights, res.params)
    assert again.release.v == res.achieved[0]


def test_limits_on_the_default_family(base_seeds):
    """Limits without a family: the robot's own command, constrained."""
    cap = 0.0195
    res = plan(BASE, base_seeds, "exact", limits=Limits(tau_max=cap))
    assert _dense_peaks(res.params, res.weights)[0] <= cap
    with pytest.raises(ParameterError, match="within the torque limits"):
        plan(BASE, base_seeds, "anneal", limits=Limits(tau_max=1e-4))


# ----------------------------------------------------------------------------- CLI
@pytest.mark.slow
def test_spline_plan_file_reproduces_the_release(tmp_path, capsys):
    out = tmp_path / "cmd"
    code = main(["plan", "--v", "1.23", "--direction", "195.0", "--omega", "868.4", "--family", "spline",
                 "--n-basis", "6", "--tau-max", "0.022", "--json", "--export", str(out)])  # fmt: skip
    planned = json.loads(capsys.readouterr().out)
    assert code == 0 and planned["status"] == "ok"
    assert planned["torque"]["family"] == "spline" and len(planned["torque"]["coefficients"]) == 6
    assert planned["peak_torque_Nm"] <= 0.022
    doc = json.loads((out / "plan.json").read_text())
    assert doc["params"]["torque_family"] == "spline" and doc["params"]["spline_n"] == 6
    assert doc["torque"]["limits"]["tau_max_Nm"] == 0.022
    code = main(["simulate", "--plan", str(out / "plan.json"), "--json"])
    sim = json.loads(capsys.readouterr().out)
    assert code == 0
    pred = doc["predicted_release"]
    rel = sim["release"]
    assert abs(rel["v"] - pred["v_m_s"]) <= 1e-9
    assert abs(rel["direction_deg"] - pred["direction_deg"]) <= 1e-9
    assert abs(rel["omega_deg_s"] - pred["omega_deg_s"]) <= 1e-9
    assert abs(rel["t"] - pred["t_s"]) <= 1e-9
    assert abs(rel["v"] - planned["achieved"]["v"]) <= 1e-9
    assert all(abs(x) <= 1e-9 for x in sim["difference"].values())
    # the text form says so too
    assert main(["simulate", "--plan", str(out / "plan.json")]) == 0
    assert "difference" in capsys.readouterr().out


def test_free_centers_plan_cli_and_export(tmp_path, capsys):
    axes = "0:1:0.25,-1:1:0.25*3"
    from pitchbot.search.grids import make_search_spec
    from pitchbot.search.run import run_search

    atlas = str(run_search(make_search_spec(axes, n_weights=4), out=tmp_path / "a.parquet", progress=False))
    out = tmp_path / "cmd"
    code = main(["plan", "--v", "1.23", "--direction", "195.0", "--omega", "868.4", "--atlas", atlas,
                 "--free-centers", "--json", "--export", str(out)])  # fmt: skip
    planned = json.loads(capsys.readouterr().out)
    assert code == 0, planned["message"]
    assert planned["family"] == {"family": "rbf", "n_basis": 4, "free_centers": True, "free_widths": False}
    doc = json.loads((out / "plan.json").read_text())
    assert doc["torque"]["centers_s"] == doc["params"]["rbf_centers"] == planned["torque"]["centers_s"]
    assert main(["simulate", "--plan", str(out / "plan.json"), "--json"]) == 0
    sim = json.loads(capsys.readouterr().out)
    assert all(abs(x) <= 1e-9 for x in sim["difference"].values())


@pytest.mark.parametrize(
    "argv",
    [
        ["plan", "--v", "1.2", "--n-basis", "0"],
        ["plan", "--v", "1.2", "--n-basis", "33"],
        ["plan", "--v", "1.2", "--family", "spline", "--n-basis", "3"],
        ["plan", "--v", "1.2", "--family", "spline", "--free-widths"],
        ["plan", "--v", "1.2", "--family", "bezier"],
        ["plan", "--v", "1.2", "--tau-max", "0"],
        ["plan", "--v", "1.2", "--tau-rate-max", "-3"],
        ["plan", "--v", "1.2", "--tau-max", "nan"],
        ["simulate", "--plan", "/nonexistent/plan.json"],
    ],
)
def test_family_options_bad_input(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]


def test_simulate_plan_file_bad_files(tmp_path, capsys):
    bad = tmp_path / "plan.json"
    bad.write_text("not json")
    assert main(["simulate", "--plan", str(bad)]) == 2
    bad.write_text(json.dumps({"params": {}, "plane": "horizontal", "weights": [0.1, "x"]}))
    assert main(["simulate", "--plan", str(bad)]) == 2
    bad.write_text(json.dumps({"params": {"torque_family": "spline", "spline_n": 5}, "plane": "horizontal",
                               "weights": [0.1, 0.2]}))  # fmt: skip
    assert main(["simulate", "--plan", str(bad)]) == 2
    good = {"params": {"torque_family": "spline", "spline_n": 4}, "plane": "horizontal",
            "weights": [1, 1, 1, 0]}  # fmt: skip
    bad.write_text(json.dumps(good))
    assert main(["simulate", "--plan", str(bad), "--set", "L=0.17"]) == 2
    capsys.readouterr()
    assert main(["simulate", "--plan", str(bad), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["predicted_release"] is None and d["params"]["spline_n"] == 4
