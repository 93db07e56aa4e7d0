"""calibrate --paper: candidate grids, bad input, and a one-candidate run end to end."""

from __future__ import annotations

import argparse
import json
import math
import tomllib

import pytest

from pitchbot.calibrate import paper
from pitchbot.cli.common import Parser, add_robot_options
from pitchbot.params import ParameterError, RobotParams, load_params


def parse(argv: list[str]) -> argparse.Namespace:
    """The options of ``calibrate --paper`` on a parser of their own (robot options as the command's)."""
    parser = Parser(prog="pitchbot calibrate")
    add_robot_options(parser, plane=False)
    paper.add_arguments(parser.add_argument_group("paper"))
    return parser.parse_args(argv)


def test_parse_vary_lists_ranges_and_expressions():
    g = paper.parse_vary(["L=0.155,0.165", "torque_gain=0.02:0.08:4", "I1_scale=1,3/2"])
    assert g["L"] == (0.155, 0.165)
    assert g["torque_gain"] == pytest.approx((0.02, 0.04, 0.06, 0.08))
    assert g["I1_scale"] == (1.0, 1.5)


@pytest.mark.parametrize(
    ("items", "words"),
    [
        (["L"], "NAME=VALUES"),
        (["nope=1"], "allowed: L, torque_gain"),
        (["L=0.15", "L=0.16"], "twice"),
        (["L=abc"], "--vary L value"),
        (["L=-1"], "out of range"),
        (["L=0.1:0.2:0"], "count"),
        (["L="], "no values"),
        (["I1_scale=0"], "out of range"),
    ],
)
def test_parse_vary_bad_input_names_the_value(items, words):
    with pytest.raises(ParameterError, match=words):
        paper.parse_vary(items)


def test_candidate_grid_combinations_and_I1_scale():
    base = RobotParams(mu=1.5)
    cands = paper.candidate_grid(base, {"L": (0.15, 0.2), "I1_scale": (1.0, 1.5)})
    assert len(cands) == 4
    values, p = cands[3]
    assert values == {"L": 0.2, "I1_scale": 1.5}
    assert p.L == 0.2 and p.mu == 1.5
    assert p.I1_value == pytest.approx(1.5 * p.m1 * (0.2**2 + p.d**2) / 12, rel=1e-12)
    # l0 = 0.06 m must stay below L: the candidate is named
    with pytest.raises(ParameterError, match="candidate L = 0.05"):
        paper.candidate_grid(base, {"L": (0.05,)})
    with pytest.raises(ParameterError, match="at most 400"):
        paper.candidate_grid(base, {"L": tuple(0.1 + 0.001 * i for i in range(21)), "m1": range(1, 21)})


def test_default_mu_is_rubber_unless_given():
    assert paper.robot_for_paper(parse([])).mu == paper.DEFAULT_MU
    assert paper.robot_for_paper(parse(["--mu", "0.8"])).mu == 0.8
    assert math.isinf(paper.robot_for_paper(parse(["--mu", "inf"])).mu)
    assert paper.robot_for_paper(parse(["--set", "mu=0.7"])).mu == 0.7
    assert paper.robot_for_paper(parse(["--robot", "paper-ranges"])).L == 0.155


def test_bad_output_paths_refused_before_work(tmp_path):
    with pytest.raises(ParameterError, match="--out"):
        paper.run(parse(["--out", str(tmp_path / "robot.txt")]))
    with pytest.raises(ParameterError, match="--plot"):
        paper.run(parse(["--plot", str(tmp_path / "fig.xyz")]))
    with pytest.raises(ParameterError, match="--robot 'x'"):
        paper.run(parse(["--robot", "x"]))


def _target(met: bool, value, note: str = "") -> paper.TargetResult:
    return paper.TargetResult(met, value, note)


def test_best_is_most_targets_then_closest_widths_and_table_shows_every_target():
    def cand(n_met: int, wv: float, wd: float) -> paper.CandidateResult:
        c = paper.CandidateResult({"L": wv}, RobotParams())
        for i, k in enumerate(paper.TARGETS):
            value = wv if k == "v_width" else (wd if k == "d_width" else "fingertip")
            c.targets[k] = _target(i < n_met, value)
        c.widths = {"v": wv, "direction_deg": wd}
        c.seconds = 1.0
        return c

    cal = paper.PaperCalibration([cand(3, 0.1, 3.0), cand(5, 0.5, 20.0), cand(5, 0.3, 10.0)], 1.5, True)
    assert cal.best is cal.candidates[2]
    text = cal.table()
    lines = text.splitlines()
    assert "5/6 *" in lines[4] and "*" not in lines[2] + lines[3]
    for short in ("base", "v width", "d width", "A-D tip", "E link", "v-omega r"):
        assert short in lines[0]
    d = json.loads(json.dumps(cal.to_dict()))
    assert d["best"] == 2 and "[robot]" not in d["config"] and "L = " in d["config"]
    assert d["candidates"][1]["miss"] == pytest.approx(math.hypot(math.log(0.5 / 0.26), math.log(20 / 9.8)))


@pytest.mark.slow
def test_calibrate_paper_one_candidate_end_to_end(tmp_path, capsys):
    """The default robot at mu = inf (the atlas the other tests share): targets measured, the
    TOML of the best candidate loads as --config, the figure is written, stdout is JSON only."""
    out, fig = tmp_path / "best.toml", tmp_path / "calib.png"
    args = parse(
        ["--vary", "L=0.165", "--vary", "torque_gain=0.025", "--mu", "inf", "--quick", "--json",
         "--out", str(out), "--plot", str(fig)]
    )  # fmt: skip
    assert paper.run(args) == 0
    stdout, _ = capsys.readouterr()
    data = json.loads(stdout)
    assert data["mu"] == "inf" and len(data["candidates"]) == 1 and data["best"] == 0
    c = data["candidates"][0]
    t = c["targets"]
    assert list(t) == list(paper.TARGETS)
    # the default robot: base point reachable, ranges far narrower than the paper's (0.055 m/s, 2.3 deg)
    assert t["base"]["met"] is True
    assert 0.02 < t["v_width"]["value"] < 0.26 and t["v_width"]["met"] is False
    assert 1.0 < t["d_width"]["value"] < 9.8 and t["d_width"]["met"] is False
    assert t["A-D_tip"]["met"] is True  # A-D are our choice from this robot's atlas
    assert -1 <= t["v_omega"]["value"] <= 1
    assert c["peak_friction_ratio"] > 0
    robot = load_params(out)
    assert robot == RobotParams()
    assert tomllib.loads(data["config"])["L"] == 0.165
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_stored_run_is_a_complete_table_and_the_report_stage_draws_it(tmp_path):
    """The run shipped with pitchbot (the report's "Calibrating the unknowns"): every candidate
    has every target, the best is the one with most targets met, the stage writes CSV and figures."""
    import csv
    import types

    from pitchbot.report.stages import stage_calibration

    data = paper.stored_run()
    assert data["command"].startswith("python benchmarks/calibration.py --paper")
    assert data["date"] and data["load"] and data["seconds"] > 0
    cands = data["candidates"]
    assert len(cands) >= 2
    for c in cands:
        assert list(c["targets"]) == list(paper.TARGETS)
        assert c["n_met"] == sum(t["met"] for t in c["targets"].values())
    best = cands[data["best"]]
    assert best["n_met"] == max(c["n_met"] for c in cands)
    res = stage_calibration(types.SimpleNamespace(params=RobotParams()), tmp_path, {})
    rows = list(csv.reader((tmp_path / res["table"]).open()))
    assert len(rows) == len(cands) + 1 and rows[0][:2] == ["L", "torque_gain"]
    assert (tmp_path / res["figure"]["png"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the built-in robot is one of the candidates, and the report says which row
    assert res["report_robot_row"] is not None
    row = cands[res["report_robot_row"]]["robot"]
    assert (row["L"], row["torque_gain"]) == (RobotParams().L, RobotParams().torque_gain)


def _has_calibrate_command() -> bool:
    from pitchbot.cli import build_parser

    parser = build_parser()
    return any("calibrate" in a.choices for a in parser._subparsers._group_actions)


@pytest.mark.skipif(not _has_calibrate_command(), reason="the calibrate command comes from branch j11")
@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--vary", "nope=1"], "allowed: L, torque_gain"),
        (["--robot", "nope"], "allowed: default, paper-ranges"),
        (["--vary", "L=0.05"], "candidate L = 0.05"),
        (["--out", "x.txt"], "allowed: .toml"),
        (["--mu", "-1"], "mu = -1"),
    ],
)
def test_calibrate_paper_bad_input_through_the_command(capsys, argv, words):
    from pitchbot.cli import main

    code = main(["calibrate", "--paper", *argv])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and words in err, err
