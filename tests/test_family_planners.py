"""Every torque family through the goal planner, the search, the annealing, the studies and plan files.

* ``plan_goal`` (box throws, vertical plane) with a spline and a free-centre family, the picked
  command re-checked by the independent path (scipy reference + numerical flight), and under a
  peak-torque limit, checked on a dense grid;
* a plan file of each family (fixed rbf of another N, free widths, free centres and widths,
  spline), loaded by ``pitchbot simulate --plan FILE``, reproduces the planned release to 1e-9;
* ``pitchbot search`` over a free-centre family: a grid is refused with its cell count, a
  seeded sample is written with its basis columns and limit marks, and ``plan`` seeds from it;
* the annealing's schedule for other families (per-parameter steps, restarts, stop at
  tolerance), the paper family's schedule left as it was;
* ``study two-variable`` over a spline family.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from pitchbot import simulate, simulate_batch
from pitchbot.cli import main
from pitchbot.families import Limits, RBFFamily, SplineFamily, command_values
from pitchbot.flight import GoalBox
from pitchbot.goal import (
    VERTICAL_GOALS,
    GoalOptions,
    family_flight_table,
    plan_goal,
    vertical_defaults,
)
from pitchbot.plan import AnnealSchedule, Target, export_command, family_seeds, plan, seeds_from_batch
from pitchbot.plan.anneal import is_paper_family

FAST = GoalOptions(n_seeds=4, anneal_iterations=15, max_nfev=25)
BASE = Target(1.23, 195.0, 868.4)


def _grid(step: float) -> np.ndarray:
    axes = [np.arange(0.0, 1.0001, step)] + [np.arange(-1.0, 1.0001, step)] * 3
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 4)


@pytest.fixture(scope="module")
def vparams():
    return vertical_defaults()


@pytest.fixture(scope="module")
def vatlas(vparams):
    return simulate_batch(_grid(0.25), vparams, "vertical")


@pytest.fixture(scope="module")
def hseeds():
    return seeds_from_batch(simulate_batch(_grid(0.25)))


# ----------------------------------------------------------------------------- goal planner
@pytest.mark.parametrize(
    "make", [lambda p: SplineFamily(6, p), lambda p: RBFFamily(4, p, free_centers=True)],
    ids=["spline6", "rbf4-free-centers"],
)  # fmt: skip
def test_goal_planner_plans_a_family(vparams, vatlas, make, tmp_path):
    fam = make(vparams)
    table = family_flight_table(fam, "vertical", vatlas, n_project=1500, n_random=150, cache=tmp_path)
    assert table.weights.shape[1] == fam.size and table.valid.sum() > 100
    # cached: the same table again from the file, keyed by the family
    again = family_flight_table(fam, "vertical", vatlas, n_project=1500, n_random=150, cache=tmp_path)
    assert np.array_equal(again.weights, table.weights) and np.array_equal(again.valid, table.valid)
    assert len(list(tmp_path.glob("goal-family-vertical-*.npz"))) == 1
    box = GoalBox(*VERTICAL_GOALS["V1"])
    res = plan_goal(box, vparams, "vertical", table, "fastest", FAST, family=fam)
    assert res.status == "ok", res.message
    ch = res.chosen
    assert ch.robot is not None and ch.x is not None and ch.robot == fam.robot(ch.x)
    assert res.params == ch.robot
    assert ch.check is not None and ch.check.entered  # the reference simulator + numerical flight
    # the command re-simulated alone, with its own basis, is the candidate's throw
    th = simulate(ch.weights, ch.robot, "vertical")
    assert th.release.v == ch.throw.release.v
    d = res.to_dict()
    assert d["family"] == fam.to_dict() and d["torque"]["family"] == fam.name
    if not fam.fixed_basis:
        assert d["torque"]["centers_s"] == list(ch.robot.rbf_centers)


def test_goal_planner_keeps_a_torque_limit(vparams, vatlas, tmp_path):
    fam = SplineFamily(6, vparams)
    table = family_flight_table(fam, "vertical", vatlas, n_project=1500, n_random=150, cache=False)
    box = GoalBox(*VERTICAL_GOALS["V1"])
    free = plan_goal(box, vparams, "vertical", table, "fastest", FAST, family=fam)
    assert free.ok
    t = np.linspace(0.0, vparams.t_end, 100_001)
    peak0 = float(np.max(np.abs(command_values(free.chosen.robot, free.chosen.weights, t))))
    cap = 0.9 * peak0
    lim = Limits(tau_max=cap)
    table_l = family_flight_table(
        fam, "vertical", vatlas, n_project=1500, n_random=150, limits=lim, cache=False
    )
    res = plan_goal(box, vparams, "vertical", table_l, "fastest", FAST, family=fam, limits=lim)
    assert res.ok, res.message
    for c in res.candidates:  # every refined command is inside the limit, checked densely
        assert float(np.max(np.abs(command_values(c.robot, c.weights, t)))) <= cap
    assert res.to_dict()["limits"]["tau_max_Nm"] == cap


def test_goal_planner_rejects_a_table_of_another_family(vparams, vatlas):
    from pitchbot.params import ParameterError

    box = GoalBox(*VERTICAL_GOALS["V1"])
    with pytest.raises(ParameterError, match="parameters"):
        plan_goal(box, vparams, "vertical", vatlas, "fastest", FAST, family=RBFFamily(4, vparams, True))


@pytest.mark.slow
def test_cli_plan_goal_family_json_and_export(vparams, tmp_path, capsys, monkeypatch):
    from pitchbot.search import make_search_spec, run_search

    monkeypatch.setenv("PITCHBOT_CACHE", str(tmp_path / "cache"))
    atlas = run_search(make_search_spec("0:1:0.25,-1:1:0.25*3", n_weights=4), vparams, "vertical",
                       out=tmp_path / "v.parquet", progress=False)  # fmt: skip
    argv = ["plan-goal", "--goal", "-0.7", "-0.1", "--atlas", str(atlas), "--seeds", "4",
            "--iterations", "10", "--family", "spline", "--n-basis", "6", "--json",
            "--export", str(tmp_path / "exp")]  # fmt: skip
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "ok" and d["family"]["family"] == "spline" and len(d["weights"]) == 6
    assert d["torque"]["family"] == "spline" and d["params"]["torque_family"] == "spline"
    doc = json.loads((tmp_path / "exp" / "plan.json").read_text())
    assert doc["basis"]["family"] == "spline" and doc["basis"]["n_coefficients"] == 6
    assert len(list((tmp_path / "cache").glob("goal-family-vertical-*.npz"))) == 1
    assert main(["plan-goal", "--goal", "-0.7", "-0.1", "--family", "spline", "--free-centers"]) == 2


# ----------------------------------------------------------------------------- plan files
@pytest.mark.parametrize(
    "fam",
    [RBFFamily(6), RBFFamily(4, free_widths=True), RBFFamily(3, free_centers=True, free_widths=True),
     SplineFamily(5)],
    ids=["rbf6", "rbf4-free-widths", "rbf3-free", "spline5"],
)  # fmt: skip
def test_plan_file_of_each_family_reproduces(hseeds, fam, tmp_path, capsys):
    target = Target(1.2, 195.0, None)  # spin free: every family reaches it
    res = plan(target, family_seeds(fam, target=target, base_seeds=hseeds, n_random=300), family=fam)
    assert res.ok, res.message
    export_command(res, tmp_path)
    doc = json.loads((tmp_path / "plan.json").read_text())
    assert doc["torque"]["family"] == fam.name
    assert main(["simulate", "--plan", str(tmp_path / "plan.json"), "--json"]) == 0
    sim = json.loads(capsys.readouterr().out)
    rel, pred = sim["release"], doc["predicted_release"]
    assert abs(rel["v"] - pred["v_m_s"]) <= 1e-9
    assert abs(rel["direction_deg"] - pred["direction_deg"]) <= 1e-9
    assert abs(rel["omega_deg_s"] - pred["omega_deg_s"]) <= 1e-9
    assert all(abs(x) <= 1e-9 for x in sim["difference"].values())


# ----------------------------------------------------------------------------- search
def test_search_free_centers_sample_limits_and_plan_from_it(tmp_path, capsys):
    import pyarrow.parquet as pq

    from pitchbot.search.atlas import read_meta
    from pitchbot.search.family import family_vectors

    # a grid of 8 parameters is refused with its cell count
    assert main(["search", "--free-centers", "--out", str(tmp_path / "g.parquet")]) == 2
    err = capsys.readouterr().err
    assert "cells" in err and "--samples" in err and len(err.strip().splitlines()) == 1
    # a small one runs: 2 gaussians, free widths, weights 0:1:0.5 and -1:1:1 -> 3 x 3 x 11^2 cells
    small = tmp_path / "small.parquet"
    assert main(["search", "--n-basis", "2", "--free-widths", "--grid", "0:1:0.5,-1:1:1", "--out",
                 str(small), "--quiet"]) == 0  # fmt: skip
    capsys.readouterr()
    assert len(pq.read_table(small)) == 9 * 121
    out = tmp_path / "free.parquet"
    argv = ["search", "--free-centers", "--samples", "300", "--seed", "3", "--tau-max", "0.02",
            "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    capsys.readouterr()
    meta = read_meta(out)
    assert meta["family"]["free_centers"] and meta["family"]["parameters"][4:] == ["c1", "c2", "c3", "c4"]
    assert meta["limits"] == {"tau_max_Nm": 0.02, "tau_rate_max_Nm_s": None}
    t = pq.read_table(out).to_pandas()
    assert len(t) == 300 and {"c1", "c4", "peak_torque_Nm", "within_limits"} <= set(t.columns)
    # marked, not clipped: throws over the limit are kept, flagged
    assert (t["peak_torque_Nm"] > 0.02).any()
    assert (t["within_limits"] == (t["peak_torque_Nm"] <= 0.02)).all()
    X, fam = family_vectors(out, t[["w1", "w2", "w3", "w4"]].to_numpy())
    assert X.shape == (300, 8) and np.all((X[:, 4:] >= 0) & (X[:, 4:] <= 1.0))
    # each row is its own robot: row 0 re-simulated with its centres is the stored throw
    f = RBFFamily(4, free_centers=True)
    robot, w = f.split(X[0])
    assert simulate(w, robot).status.value == int(t["status"][0])
    # atlas info tells the family and the limits
    assert main(["atlas", "info", str(out)]) == 0
    info = capsys.readouterr().out
    assert "family       rbf (w1, w2, w3, w4, c1, c2, c3, c4)" in info and "tau_max_Nm" in info
    # the same seeded sample again is the same atlas
    assert main([*argv[:-3], "--out", str(tmp_path / "again.parquet"), "--quiet"]) == 0
    capsys.readouterr()
    assert pq.read_table(tmp_path / "again.parquet").to_pandas()["v"].equals(t["v"])
    # plan seeds from it (the family's atlas): spin free target
    assert main(["plan", "--v", "1.0", "--direction", "190", "--free-centers", "--atlas", str(out),
                 "--json"]) == 0  # fmt: skip
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "ok" and d["atlas"] == str(out)


def test_search_fixed_basis_limits_are_marked(tmp_path, capsys):
    import pyarrow.parquet as pq

    from pitchbot.search.atlas import load_atlas, read_meta

    out = tmp_path / "lim.parquet"
    argv = ["search", "--grid", "0:1:0.5,-1:1:1*3", "--tau-max", "0.02", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    assert "limits" in capsys.readouterr().out
    meta = read_meta(out)
    assert meta["limits"]["tau_max_Nm"] == 0.02 and meta["family"]["family"] == "rbf"
    t = pq.read_table(out).to_pandas()
    assert len(t) == 3 * 27 and (t["within_limits"] == (t["peak_torque_Nm"] <= 0.02)).all()
    assert not t["within_limits"].all() and t["within_limits"].any()
    assert len(load_atlas(out)) == 81  # still an atlas


# ----------------------------------------------------------------------------- annealing
def test_anneal_schedule_is_the_papers_for_rbf4_and_richer_otherwise():
    paper = AnnealSchedule().resolved(RBFFamily(4))
    assert (paper.step_scale, paper.restarts, paper.stop_at_tolerance) == ("weights", 1, False)
    assert is_paper_family(RBFFamily(4)) and not is_paper_family(RBFFamily(4, free_centers=True))
    other = AnnealSchedule(iterations=100).resolved(SplineFamily(8))
    assert (other.step_scale, other.restarts, other.stop_at_tolerance) == ("bounds", 4, True)
    assert AnnealSchedule(iterations=2).resolved(SplineFamily(8)).restarts == 2
    free = AnnealSchedule().resolved(RBFFamily(4, free_centers=True))
    assert (free.step_scale, free.restarts, free.stop_at_tolerance) == ("bounds", 1, True)
    from pitchbot.params import ParameterError

    with pytest.raises(ParameterError):
        AnnealSchedule(iterations=3, restarts=4)
    with pytest.raises(ParameterError):
        AnnealSchedule(step_scale="wide")


def test_anneal_paper_family_runs_the_whole_schedule(hseeds):
    """The paper family keeps its schedule: every iteration runs (no stop at tolerance), one chain."""
    r = plan(BASE, hseeds, "anneal", schedule=AnnealSchedule(iterations=120), seed=4)
    assert len(r.history) == 121 and r.iterations == 120
    explicit = AnnealSchedule(iterations=120, step_scale="weights", restarts=1, stop_at_tolerance=False)
    same = plan(BASE, hseeds, "anneal", seed=4, schedule=explicit)
    assert np.array_equal(r.history, same.history)


def test_anneal_restarts_and_stop_at_tolerance_for_a_spline(hseeds):
    fam = SplineFamily(6)
    target = Target(1.2, 195.0, None)
    seeds = family_seeds(fam, target=target, base_seeds=hseeds, n_random=300)
    r = plan(target, seeds, "anneal", family=fam, schedule=AnnealSchedule(iterations=1200), seed=1)
    # best J never rises, the history has one entry per iteration run
    assert np.all(np.diff(r.best_history) <= 0) and len(r.history) == r.iterations + 1
    if r.ok:  # it stopped at the first throw within tolerance
        assert r.iterations < 1200
    else:
        assert r.iterations == 1200


# ----------------------------------------------------------------------------- studies
def test_two_variable_study_over_a_spline(hseeds):
    from pitchbot.studies import study_two_variable, two_variable_seeds

    fam = SplineFamily(6)
    throws = {"A": (1.23, 190.0), "C": (1.23, 195.0)}
    seeds = two_variable_seeds(fam, hseeds, throws=throws, n_project=300, n_random=200)
    st = study_two_variable(seeds, throws=throws, family=fam)
    assert st.family == fam.to_dict() and [t.name for t in st.throws] == ["A", "C"]
    for t in st.throws:
        assert t.result.ok and t.result.params.torque_family == "spline" and t.verified
    assert st.to_dict()["family"]["family"] == "spline"


# ----------------------------------------------------------------------------- spline bound
def test_a_slow_throw_needs_spline_coefficients_beyond_two(hseeds, capsys):
    """Why spline8 misses some paper-family targets: its knots are 0.2 s apart, so the paper's 0.08 s
    pulses need coefficients beyond the default box of +-2; with --spline-bound 4 the target plans."""
    target = Target(0.163509873277934, 145.3529891131592, 49.23137909741945)
    narrow, wide = SplineFamily(8), SplineFamily(8, bound=4.0)
    r2 = plan(target, family_seeds(narrow, target=target, base_seeds=hseeds, n_random=300), family=narrow)
    assert not r2.ok and np.isclose(np.max(np.abs(r2.x)), 2.0)  # stopped at the box
    r4 = plan(target, family_seeds(wide, target=target, base_seeds=hseeds, n_random=300), family=wide)
    assert r4.ok and np.max(np.abs(r4.x)) > 2.0
    assert wide.to_dict()["bound"] == 4.0 and "bound" not in narrow.to_dict()
    assert main(["plan", "--v", "1", "--family", "rbf", "--spline-bound", "3"]) == 2
    assert main(["plan", "--v", "1", "--family", "spline", "--spline-bound", "0"]) == 2
    capsys.readouterr()
