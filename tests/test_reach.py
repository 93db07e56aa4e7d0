"""Continuation reach (pitchbot.reach) and ``study independent`` with a torque family.

Seeds come from a small grid (step 0.25), as in test_studies.py.  Every end throw is
checked by a fresh simulation inside the continuation (``recheck``) and here against
its target and the planner tolerance.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from pitchbot.families import Limits, RBFFamily, SplineFamily, command_peaks
from pitchbot.params import RobotParams
from pitchbot.plan import Bounds, ExactOptions, Seeds, Target, Tolerance, family_seeds, grid_seeds, plan
from pitchbot.reach import continuation_reach, lowest_peak, plan_limited
from pitchbot.studies import BASE_POINT, independent_ranges, recheck


@pytest.fixture(scope="module")
def seeds() -> Seeds:
    return grid_seeds(step=0.25)


def _held(result, var):
    """Every variable (the changed one and the two held) is within tolerance of its target."""
    err = np.abs(result.errors)
    return bool(np.all(err <= Tolerance().as_array()))


# fewer seeds and no retry keep the failing trials cheap; coarser steps keep the walk short
FAST = ExactOptions(n_seeds=3, retry_seeds=0)
STEPS = {"direction_deg": (0.4, 0.05, 1.6, 45.0), "v": (0.01, 0.002, 0.04, 1.0)}


def test_continuation_never_smaller_than_bisection_and_bisection_under_reports(seeds):
    """On the default robot's direction, bisection (same seeds, same planner settings) reports the
    widest *symmetric* change and stops at its first failed trial; the walk goes on per side.

    Measured (grid seeds): bisection width about 2.3 deg; continuation about 1.2 deg on the - side
    and 3.9 deg on the + side, so the bisection's first failed change lies well inside the + reach.
    """
    var = "direction_deg"
    o = independent_ranges(seeds, variables=(var,), exact=FAST, resolution={var: 0.05})[var]
    n = continuation_reach(seeds, variables=(var,), exact=FAST, steps=STEPS)[var]
    # never smaller: each side at least the bisection's half width, so the full width too
    assert n.minus.reach >= o.half_width and n.plus.reach >= o.half_width
    assert n.full >= o.width
    # bisection under-reports: its first failure lies inside the reach of one side
    assert max(n.minus.reach, n.plus.reach) > o.failed_at
    assert n.full > 1.5 * o.width
    for side in (n.minus, n.plus):
        assert side.stop == "failure" and side.failed_at > side.reach
        r = side.result
        assert r.ok and recheck(r) and _held(r, var)
        assert r.target.direction_deg == pytest.approx(BASE_POINT[1] + side.sign * side.reach)
        assert side.reach == max(d for d, ok in side.path if ok)


def test_lowest_peak_lowers_the_peak_and_keeps_the_target(seeds):
    fam = RBFFamily(6)
    target = Target(*BASE_POINT)
    fs = family_seeds(fam, target=target, base_seeds=seeds, n_random=500, n_project=300)
    bounds = Bounds(tuple(fam.lower), tuple(fam.upper))
    r = plan(target, fs, "exact", fam.robot0, bounds=bounds)
    assert r.ok
    w = lowest_peak(r.weights, target, fam.robot0, bounds=bounds)
    # the exchange method's optimum is the whole grid's (every one of the 801 times a constraint)
    w_all = lowest_peak(r.weights, target, fam.robot0, bounds=bounds, exchange=False)
    assert command_peaks(fam.robot0, w)[0] == pytest.approx(command_peaks(fam.robot0, w_all)[0], abs=2e-6)
    one = Seeds(w[None], target.as_array()[None], np.zeros(1, int))
    q = plan(target, one, "exact", fam.robot0, bounds=bounds)
    assert q.ok and recheck(q)
    p0, p1 = command_peaks(fam.robot0, r.weights)[0], command_peaks(fam.robot0, q.weights)[0]
    assert p1 < p0 - 1e-4
    # a limit between the two: the planner alone may fail, plan_limited's corrector must not
    lim = Limits(tau_max=0.5 * (p0 + p1))
    res, good = plan_limited(target, Seeds(r.weights[None], target.as_array()[None], np.zeros(1, int)),
                             fam.robot0, bounds=bounds, limits=lim)  # fmt: skip
    assert good and command_peaks(fam.robot0, res.weights)[0] <= lim.tau_max


@pytest.mark.parametrize(
    "family",
    [pytest.param(RBFFamily(4, free_centers=True), marks=pytest.mark.slow), SplineFamily(6)],
    ids=["rbf4-free-centers", "spline6"],
)
def test_lowest_peak_with_free_centres_and_spline(seeds, family):
    """The corrector works on the family's whole parameter vector (free centres move too) and the
    limited planner reaches a target whose plain plan is over the limit."""
    target = Target(*BASE_POINT)
    fs = family_seeds(family, target=target, base_seeds=seeds, n_random=300, n_project=200)
    bounds = Bounds(tuple(family.lower), tuple(family.upper))
    r = plan(target, fs, "exact", family.robot0, bounds=bounds, family=family)
    assert r.ok
    x = lowest_peak(r.x, target, family.robot0, bounds=bounds, family=family)
    assert x.shape == (family.size,)
    one = Seeds(x[None], target.as_array()[None], np.zeros(1, int))
    q = plan(target, one, "exact", family.robot0, bounds=bounds, family=family)
    assert q.ok and recheck(q)
    p0, p1 = family.peaks(r.x)[0], family.peaks(q.x)[0]
    # spline 6 measured 0.0178858 -> 0.0178582 N m: its plan is nearly the lowest already
    assert p1 < p0 - (1e-4 if not family.fixed_basis else 1e-5)
    if not family.fixed_basis:
        assert not np.allclose(q.x[family.n_basis :], r.x[family.n_basis :])  # the centres moved
    lim = Limits(tau_max=0.5 * (p0 + p1))
    res, good = plan_limited(target, Seeds(r.x[None], target.as_array()[None], np.zeros(1, int)),
                             family.robot0, bounds=bounds, limits=lim, family=family)  # fmt: skip
    assert good and family.peaks(res.x)[0] <= lim.tau_max
    assert res.params == family.robot(res.x)


@pytest.mark.slow
def test_reach_under_a_torque_limit_keeps_every_end_within_it(seeds):
    robot = RobotParams()
    base, _ = plan_limited(Target(*BASE_POINT), seeds, robot)
    tau = command_peaks(base.params, base.weights)[0] * 1.02
    lim = Limits(tau_max=tau)
    rr = continuation_reach(seeds, robot, variables=("v",), limits=lim, base_result=base, exact=FAST,
                            steps=STEPS)["v"]  # fmt: skip
    for side in (rr.minus, rr.plus):
        assert side.result.ok and command_peaks(side.result.params, side.result.weights)[0] <= tau
    free = continuation_reach(seeds, robot, variables=("v",), base_result=base, exact=FAST, steps=STEPS)["v"]
    assert rr.full <= free.full + 1e-12


# ----------------------------------------------------------------------------- CLI
@pytest.fixture(scope="module")
def atlas_path(tmp_path_factory):
    from pitchbot.search.grids import make_search_spec
    from pitchbot.search.run import run_search

    out = tmp_path_factory.mktemp("atlas") / "coarse.parquet"
    spec = make_search_spec("0:1:0.25,-1:1:0.25*3", n_weights=4)
    return str(run_search(spec, out=out, progress=False))


def test_study_independent_family_json(atlas_path, capsys):
    from pitchbot.cli import main

    code = main(["study", "independent", "--atlas", atlas_path, "--family", "rbf", "--n-basis", "6",
                 "--no-ranges", "--seeds", "2", "--json"])  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert code in (0, 1)
    assert doc["family"]["family"] == "rbf" and doc["family"]["n_basis"] == 6
    assert [t["name"] for t in doc["throws"]] == ["base", "1", "2", "3", "4", "5", "6"]
    base = doc["throws"][0]
    assert base["status"] == "ok"
    tq = base["torque"]
    assert tq["family"] == "rbf" and len(tq["weights"]) == len(tq["centers_s"]) == len(tq["widths_s"]) == 6
    assert set(base["target"]) == {"v", "direction_deg", "omega_deg_s"}
    assert base["peak_torque_Nm"] > 0 and "achieved" in base


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--n-basis", "0"], "--n-basis"),
        (["--n-basis", "33"], "--n-basis"),
        (["--tau-max", "-1"], "--tau-max"),
        (["--tau-max", "nan"], "--tau-max"),
        (["--tau-rate-max", "0"], "--tau-rate-max"),
        (["--family", "spline", "--free-centers"], "--free-centers"),
        (["--family", "cosine"], "--family"),
        (["--reach-variables", "v,spin"], "--reach-variables"),
    ],
)
def test_study_independent_family_bad_input(atlas_path, capsys, extra, needle):
    from pitchbot.cli import main

    code = main(["study", "independent", "--atlas", atlas_path, "--no-ranges", *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert needle in err and "Traceback" not in err


@pytest.mark.slow
def test_study_independent_reach_json(atlas_path, capsys):
    from pitchbot.cli import main

    code = main(["study", "independent", "--atlas", atlas_path, "--seeds", "3", "--reach-variables",
                 "direction_deg", "--json"])  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert code == 0
    assert set(doc["ranges"]) == {"direction_deg"}
    for var in ("direction_deg",):
        r = doc["ranges"][var]
        assert r["method"] == "continuation"
        assert r["full"] == pytest.approx(r["minus"] + r["plus"]) and r["minus"] > 0 and r["plus"] > 0
    names = [t["name"] for t in doc["throws"]]
    assert names[:7] == ["base", "1", "2", "3", "4", "5", "6"]
    assert names[7:] == ["direction_deg-", "direction_deg+"]
    for t in doc["throws"][7:]:
        assert t["status"] == "ok" and t["verified"] and t["torque"]["family"] == "rbf"


def test_reachable_set_volume_slices_and_limit(seeds, tmp_path):
    from pitchbot.reach import reachable_figure, reachable_set

    robot = RobotParams()
    full = reachable_set(seeds, robot, label="paper")
    assert full.n_cells > 0 and full.volume == pytest.approx(full.n_cells * 0.01 * 0.25 * 5.0)
    # the cells are those of the points: no two points of one cell counted twice, every point in one
    cells = np.unique(np.floor(full.points / full.cell).astype(int), axis=0)
    assert len(cells) == full.n_cells and len(full.points) == len(seeds)
    # a peak-torque limit keeps a subset: never more volume
    pk = np.array([command_peaks(robot, w)[0] for w in seeds.weights[:400]])
    tau = float(np.median(pk))
    lim = reachable_set(seeds, robot, tau_max=tau, label="limited")
    assert 0 < len(lim.points) < len(full.points) and lim.n_cells <= full.n_cells
    sl = full.slice("omega_deg_s", half_width=30.0)
    assert sl.shape[1] == 2
    assert len(sl) == int(np.sum(np.abs(seeds.values[:, 2] - 868.4) <= 30.0))
    png = tmp_path / "slices.png"
    reachable_figure([full, lim], png)
    assert png.read_bytes()[:4] == b"\x89PNG"


# ----------------------------------------------------------------------------- issue 12's L = 0.14 m case
@pytest.fixture(scope="module")
def short_link():
    """The L = 0.14 m robot, its grid seeds and a base point it reaches: the release of the default
    robot's base-point weights thrown by the short link (the paper's base point itself is out of
    its reach: the nearest planned throw is 0.05 m/s, -6.9 deg and -67 deg/s off)."""
    from pitchbot.simulate import simulate

    base_w = np.array([0.5044443180728289, 0.34161866530651186, 0.6030145785526639, 0.3521227977554257])
    robot = RobotParams().replace(L=0.14)
    rel = simulate(base_w, robot).release
    return robot, grid_seeds(robot, step=0.25), (rel.v, rel.direction_deg, rel.omega_deg_s)


@pytest.mark.parametrize(
    "var, res", [("direction_deg", 0.05), pytest.param("v", 0.002, marks=pytest.mark.slow)]
)
def test_short_link_bisection_under_reports_and_continuation_does_not(short_link, var, res):
    """L = 0.14 m: bisection reports the widest *symmetric* change (measured 0.9 deg for d_b, its
    failure at -0.5 deg; 0.02 m/s for v), while one side plans much further (continuation: d_b
    -0.486 / +2.544 deg, v -0.054 / +0.0105 m/s), and such a change plans directly from the seeds too."""
    robot, seeds, base = short_link
    o = independent_ranges(seeds, robot, base=base, variables=(var,), exact=FAST, resolution={var: res})[var]
    n = continuation_reach(seeds, robot, base=base, variables=(var,), exact=FAST, steps=STEPS)[var]
    # never smaller than bisection on the same robot, side by side
    assert n.minus.reach >= o.half_width and n.plus.reach >= o.half_width and n.full >= o.width
    # bisection under-reports: the continuation's full width is more than twice it
    assert n.full > 2.0 * o.width
    far = max((n.minus, n.plus), key=lambda s: s.reach)
    assert far.reach > 2.0 * o.half_width
    for side in (n.minus, n.plus):
        r = side.result
        assert r.ok and recheck(r) and _held(r, var)
    # the far change, planned from the seeds alone (no path), lies well outside the reported width
    k = ("v", "direction_deg", "omega_deg_s").index(var)
    t = list(base)
    t[k] += far.sign * 0.9 * far.reach
    direct = plan(Target(*t), seeds, "exact", robot, exact=FAST)
    assert direct.ok and recheck(direct) and abs(t[k] - base[k]) > 2.0 * o.half_width


@pytest.mark.slow
def test_parallel_sides_give_the_same_reach(short_link):
    """workers=2 walks the sides in spawned processes: the same reaches, paths and end throws."""
    robot, seeds, base = short_link
    kw = dict(base=base, variables=("v",), exact=FAST, steps=STEPS)
    one = continuation_reach(seeds, robot, **kw)["v"]
    two = continuation_reach(seeds, robot, workers=2, **kw)["v"]
    for a, b in ((one.minus, two.minus), (one.plus, two.plus)):
        assert a.reach == b.reach and a.path == b.path and a.n_plans == b.n_plans
        np.testing.assert_array_equal(a.result.weights, b.result.weights)


def test_reach_figure_from_saved_rows(tmp_path):
    """reach_figure draws saved rows (JSON dicts, as scripts/beyond_paper.py --save writes them): bars at
    the tau_max most rows share, one line per family against tau_max, sorted by tau_max."""
    from pitchbot.reach import reach_figure

    def row(fam, tau, v, d):
        out = {"family": fam, "tau_max_Nm": tau, "v_minus": v / 4, "v_plus": 3 * v / 4, "v_full": v}
        out.update(direction_deg_minus=d / 2, direction_deg_plus=d / 2, direction_deg_full=d)
        return out

    rows = [
        row("rbf 4", 0.028, 0.10, 5.0),
        row("rbf 4", 0.0186, 0.046, 1.75),
        row("rbf 8", 0.0186, 0.06, 3.6),
    ]
    png = tmp_path / "reach.png"
    fig = reach_figure(rows, png)
    assert png.read_bytes()[:4] == b"\x89PNG"
    top_v, top_d = fig.axes[0], fig.axes[1]
    low_v = fig.axes[2]
    # bars at the common tau_max (0.0186): rbf 4 minus 0.0115 then plus stacked to 0.046
    heights = sorted(round(p.get_y() + p.get_height(), 6) for p in top_v.patches)
    assert heights == sorted([0.0115, 0.046, 0.015, 0.06])
    assert len(top_d.patches) == 4
    lines = {ln.get_label(): ln for ln in low_v.get_lines()}
    np.testing.assert_allclose(lines["rbf 4"].get_xdata(), [0.0186, 0.028])
    np.testing.assert_allclose(lines["rbf 4"].get_ydata(), [0.046, 0.10])
    assert len(lines["rbf 8"].get_xdata()) == 1
