"""`pitchbot calibrate --throws` (issue 11 item 2): identifiability, a non-identifiable case, the CLI."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

import pitchbot
from pitchbot import RobotParams
from pitchbot.calibrate.throws import Throws, calibrate_throws, read_throws_csv
from pitchbot.cli import main
from pitchbot.params import ParameterError, load_params

#: The hidden robot: not the default in any fitted value.
HIDDEN = RobotParams(
    L=0.170, torque_gain=0.030, I1=1.3 * 0.096 * (0.170**2 + 0.015**2) / 12, joint_damping=2e-3
)
#: Noise of the size `pitchbot measure` reports (tests/test_measure.py: v_se < 1e-3, omega_se < 5).
SE = {"v": 5e-4, "direction_deg": 0.05, "omega_deg_s": 1.0}
FIT = ("L", "torque_gain", "I1", "joint_damping")


def _weights(n: int, seed: int, robot: RobotParams) -> np.ndarray:
    """n weight vectors of the paper's ranges that the robot releases cleanly."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        w = np.array([rng.uniform(0.3, 1.0), *rng.uniform(-0.6, 0.8, 3)])
        r = pitchbot.simulate(w, robot)
        if r.release is not None and not r.recontact:
            out.append(w)
    return np.array(out)


def _measure(W: np.ndarray, robot: RobotParams, seed: int, noise: bool = True) -> Throws:
    b = pitchbot.simulate_batch(W, robot)
    rng = np.random.default_rng(seed)
    k = 1.0 if noise else 0.0
    return Throws.from_arrays(
        W,
        b.v + k * rng.normal(0, SE["v"], len(W)),
        b.direction_deg + k * rng.normal(0, SE["direction_deg"], len(W)),
        b.omega_deg_s + k * rng.normal(0, SE["omega_deg_s"], len(W)),
        SE["v"], SE["direction_deg"], SE["omega_deg_s"],
    )  # fmt: skip


@pytest.fixture(scope="module")
def hidden_throws():
    W = _weights(10, 4, HIDDEN)
    return _measure(W, HIDDEN, seed=9)


def test_identifiability_calibrates_the_hidden_robot_back(hidden_throws):
    res = calibrate_throws(hidden_throws, FIT, base=RobotParams(), starts=2, seed=1)
    true = {"L": HIDDEN.L, "torque_gain": HIDDEN.torque_gain, "I1": HIDDEN.I1_value, "joint_damping": 2e-3}
    print("fitted", res.fitted, "se", res.standard_errors, res.message)
    assert res.identifiable, res.message
    assert abs(res.fitted["L"] - true["L"]) < 0.5e-3
    assert abs(res.fitted["torque_gain"] / true["torque_gain"] - 1) < 0.01
    assert abs(res.fitted["I1"] / true["I1"] - 1) < 0.05
    assert abs(res.fitted["joint_damping"] / true["joint_damping"] - 1) < 0.10
    for name, value in true.items():
        assert abs(res.fitted[name] - value) < 2 * res.standard_errors[name], name
    # the normalised residuals look like the noise put in
    assert res.chi2_per_dof is not None and res.chi2_per_dof < 3.0
    # the config is a valid --config holding the fitted values
    data = tomllib.loads(res.config)
    assert data["L"] == pytest.approx(res.fitted["L"])
    assert data["I1"] == pytest.approx(res.fitted["I1"])


def test_one_throw_does_not_identify_I1_and_torque_gain(hidden_throws):
    one = Throws.from_arrays(
        hidden_throws.weights[:1], hidden_throws.v[:1], hidden_throws.direction_deg[:1],
        hidden_throws.omega_deg_s[:1], SE["v"], SE["direction_deg"], SE["omega_deg_s"],
    )  # fmt: skip
    res = calibrate_throws(one, ("I1", "torque_gain"), base=RobotParams(), starts=2, seed=0)
    assert res.identifiable is False
    assert res.message.startswith("not identifiable")
    assert "I1" in res.message and "torque_gain" in res.message


def test_too_few_numbers_is_not_identifiable(hidden_throws):
    one = Throws.from_arrays(hidden_throws.weights[:1], hidden_throws.v[:1], hidden_throws.direction_deg[:1],
                             hidden_throws.omega_deg_s[:1])  # fmt: skip
    res = calibrate_throws(one, FIT, base=RobotParams(), starts=1)
    assert not res.identifiable
    assert "3 numbers for 4 parameters" in res.message


def test_a_throw_that_flips_release_mode_or_is_not_released_is_handled():
    """Throws whose release mode changes across the bounds, and one the robot never releases:
    the fit runs to the end, the unreleased throw counts as a miss."""
    robot = RobotParams()
    W = np.array([[0.451, 0.364, 0.628, 0.170], [0.6, 0.2, 0.3, 0.1], [0.05, 0.0, 0.0, 0.0]])
    b = pitchbot.simulate_batch(W, robot)
    v = np.where(np.isfinite(b.v), b.v, 1.0)
    d = np.where(np.isfinite(b.direction_deg), b.direction_deg, 180.0)
    om = np.where(np.isfinite(b.omega_deg_s), b.omega_deg_s, 500.0)
    t = Throws.from_arrays(W, v, d, om)
    res = calibrate_throws(t, ("L",), base=robot, bounds={"L": (0.12, 0.2)}, starts=3, seed=2)
    assert len(res.residuals) == 3
    assert math.isfinite(res.cost)
    assert all(np.isfinite(list(res.standard_errors.values())))


def test_bad_fit_names_and_bounds():
    t = Throws.from_arrays([[0.5, 0.1, 0.1, 0.1]], [1.0], [190.0], [800.0])
    with pytest.raises(ParameterError, match="allowed"):
        calibrate_throws(t, ("L", "nonsense"))
    with pytest.raises(ParameterError, match="twice"):
        calibrate_throws(t, ("L", "L"))
    with pytest.raises(ParameterError, match="outside the range"):
        calibrate_throws(t, ("L",), bounds={"L": (0.0, 0.2)})


# ------------------------------------------------------------------------------- CLI
def _write_csv(path, throws: Throws, se: bool = True, names=("v_se", "direction_se_deg", "omega_se_deg_s")):
    cols = ["w1", "w2", "w3", "w4", "v", "direction_deg", "omega_deg_s"] + (list(names) if se else [])
    lines = [",".join(cols)]
    for i in range(throws.n):
        vals = [*throws.weights[i], throws.v[i], throws.direction_deg[i], throws.omega_deg_s[i]]
        if se:
            vals += [throws.v_se[i], throws.direction_se[i], throws.omega_se[i]]
        lines.append(",".join(repr(float(x)) for x in vals))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_cli_json_out_and_plot(tmp_path, capsys):
    robot = RobotParams(L=0.172)
    W = _weights(3, 5, robot)
    throws = _measure(W, robot, seed=1, noise=False)
    csv_path = _write_csv(tmp_path / "t.csv", throws, names=("v_se", "direction_se", "omega_se"))
    code = main([
        "calibrate", "--throws", str(csv_path), "--fit", "L", "--starts", "2", "--json",
        "--out", str(tmp_path / "robot.toml"), "--plot", str(tmp_path / "fit.png"),
    ])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    out = json.loads(captured.out)
    for key in (
        "fitted",
        "standard_errors",
        "correlations",
        "residuals",
        "identifiable",
        "message",
        "config",
    ):
        assert key in out
    assert out["fitted"]["L"] == pytest.approx(0.172, abs=1e-6)
    assert out["identifiable"] is True
    assert len(out["residuals"]) == 3 and "v_residual" in out["residuals"][0]
    loaded = load_params(tmp_path / "robot.toml")
    assert loaded.L == pytest.approx(out["fitted"]["L"])
    assert (tmp_path / "fit.png").stat().st_size > 1000
    # text output
    code = main(["calibrate", "--throws", str(csv_path), "--fit", "L", "--starts", "1"])
    text = capsys.readouterr().out
    assert code == 0 and "identifiable" in text and "residuals" in text


@pytest.mark.parametrize(
    "content, args, needle",
    [
        ("w1,w2,w3,w4,v,direction_deg\n0.5,0,0,0,1,190\n", [], "omega_deg_s"),
        ("w1,w2,w3,w4,v,direction_deg,omega_deg_s\n0.5,0,0,0,nan,190,800\n", [], "finite"),
        ("w1,w2,w3,w4,v,direction_deg,omega_deg_s\n0.5,0,0,0,abc,190,800\n", [], "finite"),
        ("w1,w2,w3,w4,v,direction_deg,omega_deg_s,v_se\n0.5,0,0,0,1,190,800,0\n", [], "v_se"),
        ("w1,w2,w3,w4,v,direction_deg,omega_deg_s\n", [], "no throws"),
        ("w1,w2,w3,w4,v,direction_deg,omega_deg_s\n0.5,0,0,0,1,190,800\n", ["--fit", "bogus"], "bogus"),
        ("w1,w2,w3,w4,v,direction_deg,omega_deg_s\n0.5,0,0,0,1,190,800\n", ["--bounds", "L=0:20"], "range"),
        ("w1,w2,w3,w4,v,direction_deg,omega_deg_s\n0.5,0,0,0,1,190,800\n", ["--bounds", "L=x"], "NAME=LO:HI"),
        ("w1,w2,w3,w4,v,direction_deg,omega_deg_s\n0.5,0,0,0,1,190,800\n", ["--starts", "0"], "--starts"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys, content, args, needle):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    code = main(["calibrate", "--throws", str(path), *args])
    err = capsys.readouterr().err
    assert code == 2
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) in (1, 2) and needle in err  # argparse usage errors print usage + one line
    assert "Traceback" not in err


def test_cli_throws_and_paper_are_mutually_exclusive(tmp_path, capsys):
    path = tmp_path / "t.csv"
    path.write_text("w1,w2,w3,w4,v,direction_deg,omega_deg_s\n0.5,0,0,0,1,190,800\n")
    assert main(["calibrate", "--throws", str(path), "--paper"]) == 2
    assert "not allowed with" in capsys.readouterr().err
    assert main(["calibrate"]) == 2
    capsys.readouterr()


def test_cli_help_lists_options(capsys):
    assert main(["calibrate", "--help"]) == 0
    text = capsys.readouterr().out
    for opt in (
        "--throws",
        "--paper",
        "--fit",
        "--bounds",
        "--starts",
        "--seed",
        "--out",
        "--json",
        "--plot",
    ):
        assert opt in text


def test_read_throws_csv_names_of_measure(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text(
        "w1,w2,w3,w4,v,direction_deg,omega_deg_s,v_se,direction_se_deg,omega_se_deg_s,extra\n"
        "0.5,0,0,0,1.0,190,800,0.001,0.1,2,x\n"
    )
    t = read_throws_csv(path, 4)
    assert t.v_se[0] == 0.001 and t.direction_se[0] == 0.1 and t.omega_se[0] == 2.0


# ------------------------------------------------------------------ measure -> calibrate -> plan
@pytest.mark.slow
def test_measure_calibrate_replan_loop(tmp_path):
    """Render throws of a hidden robot, measure them from the video, calibrate L and torque_gain,
    re-plan a target on the calibrated robot and hit it on the hidden robot (within 1e-3 m/s,
    0.1 deg, 1 deg/s).  The target is one the calibrated robot can throw (its release for a
    mid-range command, rounded), as a user would pick one from its own atlas."""
    from pitchbot.measure import (
        MeasureOptions,
        RenderOptions,
        measure_video,
        render_throw,
        simulate_for_render,
    )
    from pitchbot.plan import Target, grid_seeds, plan

    hidden = RobotParams(L=0.160, torque_gain=0.028)
    W = _weights(6, 21, hidden)
    rows = []
    for i, w in enumerate(W):
        result = simulate_for_render(w, hidden)
        opt = RenderOptions(
            fps=240.0, scale=1000.0, noise=2.0, blur=0.5, size=(480, 320), flight=0.15, pre=0.03, seed=i
        )  # fmt: skip
        info = render_throw(result, tmp_path / f"t{i}", opt)
        m = measure_video(info.path, MeasureOptions(fps=240.0, calibration=info.calibration)).to_dict()
        rows.append([*w, m["v"], m["direction_deg"], m["omega_deg_s"], m["v_se"], m["direction_se_deg"],
                     m["omega_se_deg_s"]])  # fmt: skip
    header = "w1,w2,w3,w4,v,direction_deg,omega_deg_s,v_se,direction_se_deg,omega_se_deg_s"
    csv_path = tmp_path / "day.csv"
    csv_path.write_text(header + "\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in rows) + "\n")
    assert main(["calibrate", "--throws", str(csv_path), "--fit", "L", "torque_gain", "--starts", "2",
                 "--out", str(tmp_path / "robot.toml"), "--json"]) == 0  # fmt: skip
    robot = load_params(tmp_path / "robot.toml")
    assert abs(robot.L - hidden.L) < 5e-4 and abs(robot.torque_gain / hidden.torque_gain - 1) < 0.01
    probe = pitchbot.simulate(np.array([0.8, 0.3, 0.2, -0.2]), robot).release
    target = Target(round(probe.v, 2), round(probe.direction_deg, 1), round(probe.omega_deg_s))
    seeds = grid_seeds(robot, step=0.25)
    res = plan(target, seeds, params=robot)
    assert res.within_tolerance, res.status
    hit = pitchbot.simulate(res.weights, hidden).release
    assert abs(hit.v - target.v) < 1e-3
    assert abs((hit.direction_deg - target.direction_deg + 180) % 360 - 180) < 0.1
    assert abs(hit.omega_deg_s - target.omega_deg_s) < 1.0
