"""Tests of the paper's planning studies (pitchbot.studies) and their figures.

Seeds come from a small grid (step 0.25).  Every planned throw is checked by
simulating its weights again from scratch (``recheck`` inside the studies, and
here once more).
"""

from __future__ import annotations

import numpy as np
import pytest

from pitchbot import simulate
from pitchbot.plan import ExactOptions, Seeds, Target, Tolerance, grid_seeds
from pitchbot.studies import (
    BASE_POINT,
    SPIN_CHANGE,
    TWO_VARIABLE_THROWS,
    independent_ranges,
    independent_targets,
    recheck,
    study_independent,
    study_two_variable,
)


@pytest.fixture(scope="module")
def seeds() -> Seeds:
    return grid_seeds(step=0.25)


# fewer seeds and no retry keep the unreachable throws cheap (the defaults are tested in test_plan.py)
FAST = ExactOptions(n_seeds=4, retry_seeds=0)


@pytest.fixture(scope="module")
def independent(seeds):
    return study_independent(seeds, ranges=False, exact=FAST)


def _fresh(weights):
    r = simulate(np.asarray(weights))
    return np.array([r.release.v, r.release.direction_deg, r.release.omega_deg_s])


def test_targets_change_one_variable_each():
    items = independent_targets()
    assert [n for n, _, _ in items] == ["base", "1", "2", "3", "4", "5", "6"]
    base = np.array(BASE_POINT)
    for _, tg, varied in items[1:]:
        diff = tg.as_array() - base
        k = ["v", "direction_deg", "omega_deg_s"].index(varied)
        assert np.count_nonzero(diff) == 1 and diff[k] != 0
    assert items[2][1].v - items[1][1].v == pytest.approx(0.26)
    assert items[4][1].direction_deg - items[3][1].direction_deg == pytest.approx(9.8)
    assert items[6][1].omega_deg_s - items[5][1].omega_deg_s == pytest.approx(SPIN_CHANGE)


def test_independent_study_base_and_spin_throws_planned(independent):
    by = {t.name: t for t in independent.throws}
    tol = Tolerance().as_array()
    for name in ("base", "5", "6"):
        t = by[name]
        assert t.result.ok and t.verified, (name, t.result.errors)
        fresh = _fresh(t.result.weights)
        err = fresh - t.target.as_array()
        assert np.all(np.abs(err) <= tol)
    # every throw (reached or not) is verified against a fresh simulation
    assert all(t.verified for t in independent.throws)
    for t in independent.throws:
        np.testing.assert_allclose(_fresh(t.result.weights), t.result.achieved, atol=1e-12)


def test_paper_velocity_change_is_out_of_reach_for_default_robot(independent):
    """With the paper's bounds the default robot cannot change v by +-0.13 m/s alone."""
    by = {t.name: t for t in independent.throws}
    for name in ("1", "2"):
        r = by[name].result
        assert r.status == "unreachable"
        assert np.max(np.abs(r.errors) / Tolerance().as_array()) > 1
    table = independent.table()
    assert "unreachable" in table and "base" in table


def test_ranges_spin_and_velocity(seeds):
    res = independent_ranges(
        seeds, variables=("v", "omega_deg_s"), resolution={"v": 0.004, "omega_deg_s": 2.0}, exact=FAST
    )
    v, w = res["v"], res["omega_deg_s"]
    assert 0.01 < v.half_width < 0.13  # far below the paper's 0.26 m/s full width
    assert v.paper_width == 0.26 and v.width == pytest.approx(2 * v.half_width)
    assert 10.0 < w.half_width < 40.0
    assert w.failed_at - w.half_width <= 2.0 + 1e-9
    for r in (v.low, v.high, w.low, w.high):
        assert r is not None and r.ok and recheck(r)


def test_two_variable_study(seeds):
    s = study_two_variable(seeds)
    assert [t.name for t in s.throws] == list(TWO_VARIABLE_THROWS)
    for t in s.throws:
        assert t.result.ok and t.verified, (t.name, t.result.errors)
        v, d = TWO_VARIABLE_THROWS[t.name]
        fresh = _fresh(t.result.weights)
        assert abs(fresh[0] - v) <= 1e-4 and abs(fresh[1] - d) <= 0.01
    by = {t.name: t.result.achieved for t in s.throws}
    assert by["A"][0] == pytest.approx(by["C"][0], abs=2e-4)  # A-C: same velocity
    assert by["E"][1] == pytest.approx(by["C"][1], abs=0.02)  # C-E: same direction
    assert "free" in s.table()


def test_recheck_catches_a_wrong_claim(independent):
    r = independent.throws[0].result
    from dataclasses import replace

    bad = replace(r, achieved=r.achieved + np.array([1e-3, 0, 0]))
    assert recheck(r) and not recheck(bad)


def test_figures(independent, seeds, tmp_path):
    from pitchbot.plan.plots import plot_independent, plot_plan, plot_two_variable

    p = plot_independent(independent, tmp_path / "fig9.png")
    assert p.stat().st_size > 10_000
    p = plot_plan(independent.throws[0].result, tmp_path / "base.png")
    assert p.stat().st_size > 10_000
    two = study_two_variable(seeds, throws={"A": (1.23, 190.0), "C": (1.23, 195.0), "E": (0.8, 195.0)})
    p = plot_two_variable(two, tmp_path / "fig8.png", seeds)
    assert p.stat().st_size > 10_000


def test_anneal_study_reports(seeds):
    from pitchbot.plan import AnnealSchedule

    s = study_two_variable(
        seeds, method="anneal", throws={"C": (1.23, 195.0)}, schedule=AnnealSchedule(iterations=400)
    )
    t = s.throws[0]
    assert t.verified and t.result.method == "anneal" and len(t.result.history) == 401
    assert t.result.target == Target(1.23, 195.0, None)
