"""The goal planner, vertical defaults, region, V1/V2 study and the plan-goal CLI (pitchbot.goal)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pitchbot import RobotParams, simulate_batch
from pitchbot.flight import GoalBox
from pitchbot.goal import (
    VERTICAL_GOALS,
    GoalOptions,
    base_params,
    export_goal_plan,
    flight_table,
    plan_goal,
    random_goals,
    reachable_region,
    verify_throw,
    vertical_defaults,
)
from pitchbot.params import ParameterError

FAST = GoalOptions(n_seeds=5, anneal_iterations=20, max_nfev=25)


def _grid(step: float) -> np.ndarray:
    a0 = np.arange(0.0, 1.0 + 1e-9, step)
    a = np.arange(-1.0, 1.0 + 1e-9, step)
    return np.stack(np.meshgrid(a0, a, a, a, indexing="ij"), axis=-1).reshape(-1, 4)


@pytest.fixture(scope="module")
def params() -> RobotParams:
    return vertical_defaults()


@pytest.fixture(scope="module")
def small_atlas(params):
    return simulate_batch(_grid(0.25), params, "vertical")


@pytest.fixture(scope="module")
def v1_plan(params, small_atlas):
    return plan_goal(GoalBox(*VERTICAL_GOALS["V1"]), params, "vertical", small_atlas, "fastest", FAST)


def test_vertical_defaults_leave_the_horizontal_defaults_alone():
    v = vertical_defaults()
    h = RobotParams()
    assert (v.theta0, v.torque_gain, v.hold_torque) == (0.0, 0.25, True)
    assert (h.theta0, h.torque_gain) == (math.pi / 4, 0.025)
    assert v.replace(theta0=0.0, torque_gain=0.025) != h  # only these three differ
    assert v.replace(theta0=math.pi / 4, torque_gain=0.025) == h
    assert vertical_defaults(torque_gain=0.3).torque_gain == 0.3
    assert base_params("horizontal") == h
    with pytest.raises(ParameterError):
        base_params("sideways")


def test_vertical_defaults_throw_up_and_away(params, small_atlas):
    b = small_atlas
    ok = b.released & ~b.recontact
    assert ok.mean() > 0.9
    up = (b.vy[ok] > 0).mean()
    assert up > 0.5  # most throws leave upward
    region = reachable_region(flight_table(b), params)
    at0 = next(r for r in region if abs(r["y"]) < 1e-9)
    assert at0["x_p5"] < -1.0 and at0["x_p95"] < -0.3  # lands 0.3 m .. >1 m to the left at joint height


def test_plan_v1_enters_and_passes_the_independent_check(v1_plan):
    plan = v1_plan
    assert plan.status == "ok" and plan.chosen is not None
    ch = plan.chosen
    assert ch.landing.entered and ch.check is not None and ch.check.entered
    assert ch.check.x == pytest.approx(ch.landing.x, abs=1e-5)
    assert min(ch.landing.margins.values()) > 0.005
    assert len(plan.solutions) >= 2
    # fastest is the smallest time to enter among the solutions
    assert ch.landing.t_enter == pytest.approx(min(c.landing.t_enter for c in plan.solutions))
    d = plan.to_dict()
    for key in ("weights", "release", "landing", "pick", "candidates"):
        assert key in d
    assert set(d["landing"]["margins"]) == {"left", "right"}
    assert d["landing"]["t_flight"] > 0 and d["release"]["v"] > 1.0
    json.dumps(d)  # plain JSON types


def test_picks_order_the_solutions(params, small_atlas):
    box = GoalBox(*VERTICAL_GOALS["V1"])
    slow = plan_goal(box, params, "vertical", small_atlas, "slowest", FAST)
    safe = plan_goal(box, params, "vertical", small_atlas, "safest", FAST)
    assert slow.ok and safe.ok
    assert slow.chosen.landing.t_enter == pytest.approx(max(c.landing.t_enter for c in slow.solutions))
    assert safe.chosen.landing.min_margin == pytest.approx(max(c.landing.min_margin for c in safe.solutions))


def test_planner_is_deterministic(params, small_atlas, v1_plan):
    again = plan_goal(GoalBox(*VERTICAL_GOALS["V1"]), params, "vertical", small_atlas, "fastest", FAST)
    np.testing.assert_array_equal(again.chosen.weights, v1_plan.chosen.weights)


def test_unreachable_goal_returns_the_nearest_miss(params, small_atlas):
    plan = plan_goal(
        GoalBox(-3.5, 0.3),
        params,
        "vertical",
        small_atlas,
        "fastest",
        GoalOptions(n_seeds=3, anneal_iterations=5, max_nfev=10),
    )
    assert plan.status == "unreachable" and not plan.ok
    assert plan.chosen is not None and not plan.chosen.entered
    assert plan.chosen.landing.min_margin < 0
    assert plan.solutions == []


def test_planner_runs_with_the_horizontal_defaults(small_atlas):
    p = RobotParams()
    atlas = simulate_batch(_grid(0.5), p, "vertical")
    plan = plan_goal(
        GoalBox(-0.5, -0.4),
        p,
        "vertical",
        atlas,
        "fastest",
        GoalOptions(n_seeds=2, anneal_iterations=3, max_nfev=5),
    )
    assert plan.status in ("ok", "unreachable", "unverified")
    assert plan.chosen is not None


def test_bad_goals_raise(params, small_atlas):
    with pytest.raises(ParameterError, match="swing"):
        plan_goal(GoalBox(0.0, 0.1), params, "vertical", small_atlas)
    with pytest.raises(ParameterError, match="wider than the disk"):
        plan_goal(GoalBox(-0.7, -0.1, width=0.06), params, "vertical", small_atlas)
    with pytest.raises(ParameterError, match="pick"):
        plan_goal(GoalBox(-0.7, -0.1), params, "vertical", small_atlas, pick="best")


def test_random_goals_are_reachable_and_deterministic(params, small_atlas):
    table = flight_table(small_atlas)
    a = random_goals(table, params, 4, np.random.default_rng(5))
    b = random_goals(table, params, 4, np.random.default_rng(5))
    assert [(g.x, g.y) for g in a] == [(g.x, g.y) for g in b] and len(a) == 4
    for g in a:
        g.check_for(params)
        assert -0.4 <= g.y <= 0.15


@pytest.mark.slow
def test_random_goals_land_by_the_independent_path(params, small_atlas):
    table = flight_table(small_atlas)
    goals = random_goals(table, params, 4, np.random.default_rng(11))
    entered = 0
    for k, box in enumerate(goals):
        plan = plan_goal(
            box,
            params,
            "vertical",
            table,
            "fastest",
            GoalOptions(n_seeds=4, anneal_iterations=10, max_nfev=20, verify="none", seed=k),
        )
        if plan.ok:
            entered += verify_throw(plan.chosen.weights, box, params, "vertical").entered
    assert entered >= 3


def test_export(v1_plan, tmp_path):
    files = export_goal_plan(v1_plan, tmp_path / "out")
    lines = files["csv"].read_text().splitlines()
    assert lines[0] == "time_s,torque_Nm" and len(lines) == 1002
    doc = json.loads(files["json"].read_text())
    assert doc["weights"] == [float(w) for w in v1_plan.chosen.weights]
    assert doc["basis"]["hold_torque_Nm"] > 0


def test_plot(v1_plan, tmp_path):
    from pitchbot.goal.plots import plot_goal_plan

    out = plot_goal_plan(v1_plan, tmp_path / "v1.png")
    assert out.stat().st_size > 10_000


# ----------------------------------------------------------------------------- CLI
@pytest.mark.parametrize(
    "argv, needle",
    [
        (["plan-goal", "--goal", "0.05", "0.1"], "swing"),
        (["plan-goal", "--goal", "-0.7", "-0.1", "--width", "0.05"], "wider than the disk"),
        (["plan-goal", "--goal", "nan", "0"], "finite"),
        (["plan-goal", "--goal", "-0.7", "inf"], "finite"),
        (["plan-goal", "--goal", "-0.7", "-0.1", "--wall-height", "-1"], "> 0"),
        (["plan-goal", "--goal", "-0.7", "-0.1", "--set", "L=-1"], "L"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(argv, needle, capsys):
    from pitchbot.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "Traceback" not in err


@pytest.fixture(scope="module")
def atlas_file(params, tmp_path_factory):
    from pitchbot.search import make_search_spec, run_search

    out = tmp_path_factory.mktemp("atlas") / "vertical.parquet"
    spec = make_search_spec("0:1:0.25,-1:1:0.25*3", n_weights=4)
    return run_search(spec, params, "vertical", out=out, progress=False)


@pytest.mark.slow
def test_cli_plan_goal_json_plot_export(atlas_file, tmp_path, capsys):
    from pitchbot.cli import main

    argv = [
        "plan-goal",
        "--goal",
        "-0.7",
        "-0.1",
        "--atlas",
        str(atlas_file),
        "--json",
        "--seeds",
        "4",
        "--iterations",
        "10",
        "--plot",
        str(tmp_path / "p.png"),
        "--export",
        str(tmp_path / "exp"),
    ]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "ok" and d["landing"]["entered"] and d["check"]["entered"]
    assert len(d["weights"]) == 4 and d["pick"] == "fastest" and len(d["candidates"]) >= 1
    assert (tmp_path / "p.png").stat().st_size > 10_000
    assert (tmp_path / "exp" / "torque.csv").is_file()
    # an unreachable goal: nearest miss, exit code 1
    assert (
        main(
            [
                "plan-goal",
                "--goal",
                "-3.5",
                "0.3",
                "--atlas",
                str(atlas_file),
                "--seeds",
                "2",
                "--iterations",
                "2",
            ]
        )
        == 1
    )
    assert "unreachable" in capsys.readouterr().out


@pytest.mark.slow
def test_cli_study_vertical(atlas_file, tmp_path, capsys):
    from pitchbot.cli import main

    argv = [
        "study",
        "vertical",
        "--atlas",
        str(atlas_file),
        "--out",
        str(tmp_path),
        "--seeds",
        "4",
        "--iterations",
        "10",
    ]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "Throw V1" in out and "Throw V2" in out and "reachable region" in out
    for name in ("v1.png", "v2.png", "fig20.png", "v1/torque.csv", "v2/plan.json"):
        assert (tmp_path / name).is_file()
