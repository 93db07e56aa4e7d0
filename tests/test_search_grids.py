"""Grids, SPEC strings, samplers and the refinement box (no simulation)."""

from __future__ import annotations

import numpy as np
import pytest

from pitchbot.params import ParameterError
from pitchbot.search.grids import (
    BASE_POINT,
    Axis,
    GridSpec,
    RefineSpec,
    SampleSpec,
    make_search_spec,
    paper_grid,
    parse_spec,
)


def test_paper_grid_size_order_and_exact_values():
    g = paper_grid()
    assert g.shape == (11, 21, 21, 21)
    assert g.n_points == 101_871
    pts = g.points(0, g.n_points)
    assert pts.shape == (101_871, 4)
    assert np.array_equal(pts[0], [0.0, -1.0, -1.0, -1.0])
    assert np.array_equal(pts[1], [0.0, -1.0, -1.0, -0.9])
    assert np.array_equal(pts[-1], [1.0, 1.0, 1.0, 1.0])
    # values are the decimal grid values, not accumulated float noise
    assert set(np.unique(pts[:, 1])) == {round(-1 + 0.1 * i, 12) for i in range(21)}
    assert 0.3 in set(pts[:, 2]) and 0.30000000000000004 not in set(pts[:, 2])
    # no duplicates, and the order is itertools.product order (last weight fastest)
    assert np.unique(pts, axis=0).shape[0] == g.n_points
    assert np.array_equal(pts[21 * 21 * 21], [0.1, -1.0, -1.0, -1.0])


def test_grid_chunks_do_not_depend_on_chunking():
    g = GridSpec(parse_spec("0:1:0.25,-1:1:0.5*2,0.3"))
    whole = g.points(0, g.n_points)
    parts = np.concatenate([g.points(a, min(a + 7, g.n_points)) for a in range(0, g.n_points, 7)])
    assert np.array_equal(whole, parts)
    assert g.shape == (5, 5, 5, 1)
    assert np.all(whole[:, 3] == 0.3)


def test_parse_spec_forms():
    axes = parse_spec("0:1:0.1,-1:1:0.1*3")
    assert axes == paper_grid().axes
    assert parse_spec("0:1, -2:2*2", sampling=True) == (Axis(0, 1), Axis(-2, 2), Axis(-2, 2))
    # steps are dropped when sampling
    assert parse_spec("0:1:0.1", sampling=True) == (Axis(0, 1),)
    assert Axis(0, 1, 0.3).n == 4  # 0, 0.3, 0.6, 0.9 (HI not on the grid)
    assert Axis(0, 1, 0.1).n == 11  # HI on the grid despite float error


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("0:1:0.1,-1:1", "no step"),
        ("0:1:0.1,a:1:0.1", "not a number"),
        ("0:1:0", "zero step"),
        ("1:0:0.1", "empty range"),
        ("0:1:-0.1", "step > 0"),
        ("0:1:0.1:5", "malformed"),
        ("0:1:0.1,,0:1:0.1", "malformed"),
        ("", "empty SPEC"),
        ("0:1:0.1*x", "repeat"),
        ("0:1:0.1*0", "K from 1"),
        ("0:inf:0.1", "finite"),
    ],
)
def test_bad_specs_raise_one_line_errors(spec, words):
    with pytest.raises(ParameterError) as exc:
        parse_spec(spec)
    assert words in str(exc.value)
    assert "\n" not in str(exc.value)


def test_spec_must_match_the_torque_family():
    with pytest.raises(ParameterError, match="torque family has 4"):
        make_search_spec("0:1:0.5*3", n_weights=4)
    s = make_search_spec("0:1:0.5*6", n_weights=6)
    assert s.first.n_points == 3**6
    with pytest.raises(ParameterError, match="points"):
        GridSpec((Axis(0, 1, 1e-6),) * 4)  # 1e24 points


@pytest.mark.parametrize("sampler", ["sobol", "random"])
def test_samplers_are_seeded_bounded_and_chunk_independent(sampler):
    s = SampleSpec(parse_spec("0:1,-1:1*3", sampling=True), n=1000, sampler=sampler, seed=7)
    whole = s.points(0, 1000)
    parts = np.concatenate([s.points(a, min(a + 333, 1000)) for a in range(0, 1000, 333)])
    assert np.array_equal(whole, parts)
    assert np.array_equal(whole, SampleSpec(s.axes, 1000, sampler, 7).points(0, 1000))
    assert not np.array_equal(whole, SampleSpec(s.axes, 1000, sampler, 8).points(0, 1000))
    assert whole[:, 0].min() >= 0 and whole[:, 0].max() <= 1
    assert whole[:, 1:].min() >= -1 and whole[:, 1:].max() <= 1
    # they fill the box: each axis's mean is near the middle
    assert abs(whole[:, 0].mean() - 0.5) < 0.05
    assert np.all(np.abs(whole[:, 1:].mean(axis=0)) < 0.1)


def test_bad_sampling_input():
    axes = parse_spec("0:1", sampling=True)
    with pytest.raises(ParameterError, match="samples"):
        SampleSpec(axes, n=0)
    with pytest.raises(ParameterError, match="sampler"):
        SampleSpec(axes, n=5, sampler="halton")
    with pytest.raises(ParameterError, match="seed"):
        SampleSpec(axes, n=5, seed=-1)
    with pytest.raises(ParameterError, match="cannot be combined"):
        make_search_spec("paper-fine", samples=10)


def test_refine_box_interior_and_clipped():
    r = RefineSpec()
    lows, highs = np.array([0.0, -1, -1, -1]), np.array([1.0, 1, 1, 1])
    c = np.array([[0.5, 0.3, 0.8, 0.0]])
    coarse = paper_grid().points(0, 101_871)
    pts = r.box_points(c, lows, highs, coarse)
    assert pts.shape == (11**4 - 1, 4)  # the centre itself is a coarse point
    assert np.allclose(pts.min(axis=0), c[0] - 0.05) and np.allclose(pts.max(axis=0), c[0] + 0.05)
    assert np.unique(pts, axis=0).shape[0] == pts.shape[0]
    # at the edge of the range the box is shifted inward and keeps its width:
    # w1 in [0, 0.1], w4 in [-1, -0.9]; 4 coarse points lie in it
    pts = r.box_points(np.array([[0.0, 0.3, 0.8, -1.0]]), lows, highs, coarse)
    assert pts.shape == (11**4 - 4, 4)
    assert pts[:, 0].min() == 0.0 and pts[:, 0].max() == 0.1
    assert pts[:, 3].min() == -1.0 and pts[:, 3].max() == -0.9
    bounds = r.box_bounds(np.array([1.0, 0.3, 0.8, 1.0]), lows, highs)
    assert bounds == [(0.9, 1.0), (0.25, 0.35), (0.75, 0.85), (0.9, 1.0)]
    # two neighbouring centres share one face: the union has no duplicates
    two = r.box_points(np.array([[0.5, 0.3, 0.8, 0.0], [0.5, 0.3, 0.8, 0.1]]), lows, highs, coarse)
    assert two.shape[0] == 2 * 11**4 - 11**3 - 2


def test_paper_fine_spec_says_what_it_refines():
    s = make_search_spec("paper-fine")
    d = s.to_dict()
    assert d["first"]["n_points"] == 101_871
    assert d["refine"]["target"] == list(BASE_POINT)
    assert d["refine"]["default"] is True
    assert "lost" in d["refine"]["rule"] and "0.1-wide box" in d["refine"]["rule"]
    s2 = make_search_spec("paper", refine_near=(1.0, 190.0, 700.0), refine_k=3)
    assert s2.refine.target == (1.0, 190.0, 700.0) and s2.refine.k == 3 and not s2.refine.default
