"""Tests of the planners (pitchbot.plan): criterion, exact solver, annealing, export.

Seeds come from a small grid simulated here (step 0.25, 3,645 throws), so the
tests do not depend on a stored atlas.  Every planned throw is checked by
simulating its weights again from scratch.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from pitchbot import ParameterError, RobotParams, simulate, simulate_batch
from pitchbot.plan import (
    AnnealSchedule,
    Bounds,
    Evaluator,
    ExactOptions,
    Seeds,
    Target,
    Tolerance,
    angle_diff,
    criterion,
    export_command,
    grid_seeds,
    plan,
    plan_anneal,
    plan_exact,
    seeds_from_atlas,
)

BASE = (1.23, 195.0, 868.4)


@pytest.fixture(scope="module")
def seeds() -> Seeds:
    return grid_seeds(step=0.25)


def _resimulate(result):
    """Fresh simulation of the planned weights: (v, d, omega)."""
    r = simulate(np.array(result.weights), result.params, result.plane)
    assert r.release is not None
    return np.array([r.release.v, r.release.direction_deg, r.release.omega_deg_s]), r


def _within(values, target, tol=None):
    tol = tol or Tolerance()
    t = target.as_array()
    err = np.array([values[0] - t[0], angle_diff(values[1], t[1]), values[2] - t[2]])
    return np.all(np.abs(err[target.mask]) <= tol.as_array()[target.mask])


# ----------------------------------------------------------------------------- criterion
def test_criterion_matches_eq9_and_wraps_direction():
    tg = Target(1.0, 1.0, 500.0)
    J = criterion(np.array([1.01, 359.0, 510.0]), tg)
    assert J == pytest.approx(100 * 0.01 + 10 * 2.0 + 0.1 * 10.0)
    assert criterion(np.array([math.nan, math.nan, math.nan]), tg) == math.inf
    # free variables are left out
    assert criterion(np.array([1.0, 1.0, 900.0]), Target(1.0, 1.0, None)) == pytest.approx(0.0)


def test_angle_diff_range():
    assert angle_diff(1.0, 359.0) == pytest.approx(2.0)
    assert angle_diff(359.0, 1.0) == pytest.approx(-2.0)
    assert angle_diff(195.0, 195.0) == 0.0


def test_bad_inputs_raise_parameter_error():
    with pytest.raises(ParameterError):
        Target()
    with pytest.raises(ParameterError):
        Target(v=-1.0)
    with pytest.raises(ParameterError):
        Tolerance(v=0.0)
    with pytest.raises(ParameterError):
        Bounds.parse("1:0", 4)
    with pytest.raises(ParameterError):
        ExactOptions(select="biggest")
    with pytest.raises(ParameterError):
        plan(Target(*BASE), Seeds(np.zeros((1, 4)), np.zeros((1, 3))), method="magic")


def test_evaluator_agrees_with_simulate_batch(seeds):
    W = seeds.weights[:40]
    ev = Evaluator(RobotParams(), "horizontal")
    values, valid, status = ev(W)
    b = simulate_batch(W)
    np.testing.assert_array_equal(values, np.column_stack([b.v, b.direction_deg, b.omega_deg_s]))
    np.testing.assert_array_equal(status, b.status)
    np.testing.assert_array_equal(valid, b.released & ~b.recontact & (b.v > 0))
    assert ev.n_throws == 40


def test_seeds_nearest_orders_by_J_and_spreads(seeds):
    tg = Target(*BASE)
    near = seeds.nearest(tg, 5)
    J = criterion(near.values, tg)
    assert np.all(np.diff(J) >= 0)
    assert J[0] == pytest.approx(np.min(criterion(seeds.values, tg)))
    spread = seeds.nearest(tg, 5, min_distance=0.3)
    d = np.linalg.norm(spread.weights[:, None] - spread.weights[None], axis=2)
    assert np.all(d[np.triu_indices(len(spread), 1)] >= 0.3)


# ----------------------------------------------------------------------------- exact
def test_exact_plans_the_base_point_within_tolerance(seeds):
    tg = Target(*BASE)
    r = plan_exact(tg, seeds)
    assert r.status == "ok" and r.ok
    assert np.all(np.abs(r.errors) <= Tolerance().as_array())
    assert r.n_solutions >= 2  # 4 weights, 3 targets: a family of solutions
    assert Bounds.paper().contains(r.weights)
    fresh, throw = _resimulate(r)
    assert _within(fresh, tg)
    np.testing.assert_allclose(fresh, r.achieved, rtol=0, atol=1e-12)
    assert not throw.recontact
    # the chosen solution has the smallest peak torque among the distinct ones
    from pitchbot.torque import peak_torque

    peaks = [peak_torque(w, RobotParams()) for w in r.solutions]
    assert r.peak_torque == pytest.approx(min(peaks))
    # distinct solutions are apart in weights, and each one is a solution too
    d = np.linalg.norm(r.solutions[:, None] - r.solutions[None], axis=2)
    assert np.all(d[np.triu_indices(len(r.solutions), 1)] >= 0.02)
    for w in r.solutions[:3]:
        t = simulate(w)
        assert _within(np.array([t.release.v, t.release.direction_deg, t.release.omega_deg_s]), tg)


def test_exact_random_reachable_targets(seeds):
    """Targets thrown by random weights are all reached."""
    rng = np.random.default_rng(3)
    W = np.column_stack([rng.uniform(0.2, 0.8, 12), rng.uniform(-0.6, 0.6, (12, 3))])
    b = simulate_batch(W)
    ok = np.flatnonzero(b.released & ~b.recontact & (b.v > 0.3))[:6]
    assert len(ok) >= 4
    for i in ok:
        tg = Target(float(b.v[i]), float(b.direction_deg[i]), float(b.omega_deg_s[i]))
        r = plan_exact(tg, seeds)
        assert r.ok, (tg, r.errors, r.message)
        fresh, _ = _resimulate(r)
        assert _within(fresh, tg)


def test_exact_two_variable_target_leaves_spin_free(seeds):
    tg = Target(1.0, 190.0, None)
    r = plan_exact(tg, seeds)
    assert r.ok
    assert r.errors[2] == 0.0
    fresh, _ = _resimulate(r)
    assert abs(fresh[0] - 1.0) <= 1e-4 and abs(angle_diff(fresh[1], 190.0)) <= 0.01


def test_unreachable_target_reports_nearest_throw(seeds):
    tg = Target(5.0, 195.0, 868.4)  # far faster than the robot can throw within the bounds
    r = plan_exact(tg, seeds)
    assert r.status == "unreachable" and not r.ok
    assert r.errors[0] < -1.0  # the nearest throw is much slower, and says so
    fresh, _ = _resimulate(r)
    np.testing.assert_allclose(fresh, r.achieved, atol=1e-12)
    assert r.to_dict()["status"] == "unreachable"


def test_bounds_are_respected(seeds):
    b = Bounds((0.0, -0.5, -0.5, -0.5), (1.0, 0.5, 0.5, 0.5))
    r = plan_exact(Target(*BASE), seeds, bounds=b)
    assert b.contains(r.weights)
    if r.ok:
        fresh, _ = _resimulate(r)
        assert _within(fresh, Target(*BASE))


# ----------------------------------------------------------------------------- anneal
def test_anneal_is_deterministic_and_records_J(seeds):
    tg = Target(*BASE)
    sched = AnnealSchedule(iterations=300)
    a = plan_anneal(tg, seeds, schedule=sched, seed=7)
    b = plan_anneal(tg, seeds, schedule=sched, seed=7)
    c = plan_anneal(tg, seeds, schedule=sched, seed=8)
    np.testing.assert_array_equal(a.weights, b.weights)
    np.testing.assert_array_equal(a.history, b.history)
    assert not np.array_equal(a.history, c.history)
    assert len(a.history) == 301 and a.iterations == 300
    assert np.all(np.diff(a.best_history) <= 0)
    start_J = float(criterion(seeds.nearest(tg, 1).values[0], tg))
    assert a.history[0] == pytest.approx(start_J)
    assert a.J < 0.5 * start_J  # annealing improves on the nearest grid throw
    fresh, _ = _resimulate(a)
    np.testing.assert_allclose(fresh, a.achieved, atol=1e-12)
    assert a.J == pytest.approx(float(criterion(fresh, tg)))


@pytest.mark.slow
def test_anneal_full_schedule_reaches_base_point(seeds):
    tg = Target(*BASE)
    a = plan_anneal(tg, seeds, seed=1)
    fresh, _ = _resimulate(a)
    assert a.J < 0.5
    assert a.ok == _within(fresh, tg)


# ----------------------------------------------------------------------------- export, atlas seeds
def test_export_writes_csv_at_rate_and_json(seeds, tmp_path):
    r = plan(Target(*BASE), seeds)
    files = export_command(r, tmp_path / "out", rate_hz=500)
    with open(files["csv"]) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time_s", "torque_Nm"]
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (501, 2)
    np.testing.assert_allclose(np.diff(data[:, 0]), 1 / 500, atol=1e-9)
    from pitchbot.torque import torque_profile

    np.testing.assert_allclose(
        data[:, 1], torque_profile(r.weights, r.params, data[:, 0]), rtol=1e-8, atol=1e-15
    )
    doc = json.loads(files["json"].read_text())
    assert doc["weights"] == pytest.approx(list(r.weights))
    assert doc["control_rate_hz"] == 500
    assert doc["predicted_release"]["v_m_s"] == pytest.approx(1.23, abs=1e-4)
    assert doc["params"]["L"] == RobotParams().L


def test_seeds_from_atlas_like_object():
    class FakeAtlas:
        weights = np.array([[0.1, 0, 0, 0], [0.2, 0, 0, 0], [0.3, 0, 0, 0]])
        v = np.array([1.0, np.nan, 0.5])
        direction_deg = np.array([190.0, np.nan, 180.0])
        omega_deg_s = np.array([800.0, np.nan, 300.0])
        status = np.array([2, 3, 1])
        recontact = np.array([False, False, True])

    s = seeds_from_atlas(FakeAtlas())
    assert len(s) == 1 and s.weights[0, 0] == 0.1
    assert len(seeds_from_atlas(FakeAtlas(), allow_recontact=True)) == 2
