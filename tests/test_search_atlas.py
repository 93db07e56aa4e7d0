"""The runner, the Parquet atlas, its query and summary."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pitchbot import RobotParams, Status, simulate, simulate_batch
from pitchbot.params import ParameterError
from pitchbot.search.atlas import J_WEIGHTS, Atlas, atlas_info, criterion, load_atlas
from pitchbot.search.grids import GridSpec, RefineSpec, SearchSpec, make_search_spec, parse_spec
from pitchbot.search.run import parts_dir_for, run_search

SMALL = "0:1:0.25,-1:1:0.5*3"  # 625 throws


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")


def same_tables(p1, p2) -> bool:
    """Identical atlas rows (NaN equal to NaN), metadata aside."""
    t1, t2 = pq.read_table(p1), pq.read_table(p2)
    if t1.schema.remove_metadata() != t2.schema.remove_metadata():
        return False
    return all(_same(t1.column(n).to_numpy(), t2.column(n).to_numpy()) for n in t1.column_names)


@pytest.fixture(scope="module")
def small_atlas(tmp_path_factory):
    out = tmp_path_factory.mktemp("atlas") / "small.parquet"
    run_search(make_search_spec(SMALL), out=out, progress=False, chunk_size=100)
    return out


def test_atlas_rows_equal_the_simulator(small_atlas):
    atlas = load_atlas(small_atlas)
    W = GridSpec(parse_spec(SMALL)).points(0, 625)
    assert len(atlas) == 625
    assert np.array_equal(atlas.weights, W)
    b = simulate_batch(W)
    for name in ("status", "t_release", "x", "y", "vx", "vy", "final_mode", "slip", "recontact"):
        assert _same(getattr(atlas, name), getattr(b, name)), name
    for name in ("v", "direction_deg", "omega_deg_s", "n_modes", "peak_friction_ratio"):
        assert _same(getattr(atlas, name), getattr(b, name)), name
    # and a few rows against simulating the throw alone
    for i in (0, 17, 312, 449, 624):
        r = simulate(W[i])
        assert int(atlas.status[i]) == int(r.status)
        if r.release is not None:
            assert atlas.v[i] == r.release.v
            assert atlas.direction_deg[i] == r.release.direction_deg
            assert atlas.omega_deg_s[i] == r.release.omega_deg_s
            assert (atlas.x[i], atlas.y[i]) == r.release.position
            assert int(atlas.final_mode[i]) == int(r.release.mode)
        assert bool(atlas.recontact[i]) == r.recontact


def test_atlas_file_is_plain_parquet_with_metadata(small_atlas):
    df = pd.read_parquet(small_atlas)
    assert list(df.columns[:6]) == ["w1", "w2", "w3", "w4", "status", "t_release"]
    assert {
        "v",
        "direction_deg",
        "omega_deg_s",
        "x",
        "y",
        "vx",
        "vy",
        "final_mode",
        "slip",
        "recontact",
    } <= set(df.columns)
    meta = json.loads(pq.read_schema(small_atlas).metadata[b"pitchbot.atlas"])
    assert meta["plane"] == "horizontal"
    assert meta["params"]["L"] == 0.165
    assert meta["torque_family"]["n_weights"] == 4
    assert meta["spec"]["first"]["spec"] == "0:1:0.25,-1:1:0.5,-1:1:0.5,-1:1:0.5"
    assert meta["version"] and meta["date"]
    assert meta["n_throws"] == 625
    assert not parts_dir_for(small_atlas).exists()


def test_load_atlas_checks_params_and_plane(small_atlas, tmp_path):
    load_atlas(small_atlas, params=RobotParams(), plane="horizontal")
    with pytest.raises(ParameterError, match="L = 0.165, not 0.17"):
        load_atlas(small_atlas, params=RobotParams().replace(L=0.17))
    with pytest.raises(ParameterError, match="horizontal plane, not the vertical"):
        load_atlas(small_atlas, plane="vertical")
    bad = tmp_path / "bad.parquet"
    bad.write_text("hello")
    with pytest.raises(ParameterError, match="not a Parquet file"):
        load_atlas(bad)
    plain = tmp_path / "plain.parquet"
    pd.DataFrame({"a": [1, 2]}).to_parquet(plain)
    with pytest.raises(ParameterError, match="without pitchbot metadata"):
        load_atlas(plain)
    with pytest.raises(ParameterError, match="does not exist"):
        load_atlas(tmp_path / "none.parquet")


def test_resume_after_an_exception_gives_the_same_atlas(small_atlas, tmp_path):
    out = tmp_path / "r.parquet"
    calls = []

    def boom(stage, a, b):
        calls.append((a, b))
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_search(make_search_spec(SMALL), out=out, progress=False, chunk_size=64, on_chunk=boom)
    assert not out.exists()
    assert len(list(parts_dir_for(out).glob("s0-*.parquet"))) == 3
    seen = []
    run_search(
        make_search_spec(SMALL),
        out=out,
        progress=False,
        chunk_size=50,
        on_chunk=lambda s, a, b: seen.append(a),
    )
    assert seen[0] == 3 * 64 and 0 not in seen  # only the missing rows were simulated
    assert same_tables(out, small_atlas)
    assert not parts_dir_for(out).exists()


def test_a_run_killed_while_writing_its_manifest_resumes(small_atlas, tmp_path):
    """A run killed between creating its parts folder and moving the manifest into place leaves only
    the manifest's temporary file (seen in a killed `reproduce`): that folder is ours, so the next run
    goes on (and cleans it) instead of refusing it as a foreign folder; a foreign file still refuses."""
    out = tmp_path / "k.parquet"
    parts = parts_dir_for(out)
    parts.mkdir()
    (parts / ".manifest.json.tmp-12345-7f00").write_text('{"hash": "trunc')
    run_search(make_search_spec(SMALL), out=out, progress=False, chunk_size=300)
    assert same_tables(out, small_atlas) and not parts.exists()
    out2 = tmp_path / "f.parquet"
    parts2 = parts_dir_for(out2)
    parts2.mkdir()
    (parts2 / "notes.txt").write_text("mine")
    with pytest.raises(ParameterError, match="is not a parts folder of a search"):
        run_search(make_search_spec(SMALL), out=out2, progress=False, chunk_size=300)
    assert (parts2 / "notes.txt").read_text() == "mine"


def test_parts_of_another_search_are_refused(tmp_path):
    out = tmp_path / "x.parquet"

    def stop(stage, a, b):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_search(make_search_spec(SMALL), out=out, progress=False, chunk_size=100, on_chunk=stop)
    other = make_search_spec("0:1:0.5,-1:1:1*3")
    with pytest.raises(ParameterError, match="different search"):
        run_search(other, out=out, progress=False)
    run_search(other, out=out, progress=False, fresh=True)
    assert len(load_atlas(out)) == 81


def test_refinement_stage(tmp_path):
    out = tmp_path / "fine.parquet"
    coarse = GridSpec(parse_spec("0:1:0.5,-1:1:0.5*3"))
    spec = SearchSpec(
        coarse, RefineSpec((1.23, 195.0, 868.4), k=1, step=0.025, half_width=0.05, default=False)
    )
    run_search(spec, out=out, progress=False, chunk_size=200)
    atlas = load_atlas(out)
    n0 = coarse.n_points
    assert np.all(atlas.stage[:n0] == 0) and np.all(atlas.stage[n0:] == 1)
    # the refinement surrounds the coarse throw nearest the target
    target = (1.23, 195.0, 868.4)
    J0 = np.where(
        atlas.released[:n0],
        criterion(atlas.v[:n0], atlas.direction_deg[:n0], atlas.omega_deg_s[:n0], target),
        np.inf,
    )
    best = int(np.argmin(J0))
    centre = atlas.weights[best]
    res = atlas.meta["spec"]["refine"]["result"]
    assert np.allclose(res["centres"][0], centre)
    fine = atlas.weights[n0:]
    assert np.all(np.abs(fine - centre) <= 0.1 + 1e-12)
    # a 0.1-wide box in steps of 0.025: 5 values per weight (shifted inward at the edge of the range),
    # less the one coarse point in it
    assert fine.shape[0] == 5**4 - 1
    assert np.allclose(np.ptp(fine, axis=0), 0.1)
    assert len(np.unique(atlas.weights, axis=0)) == len(atlas)  # the centre is not repeated
    assert res["n_points"] == len(atlas) - n0
    # the refinement gets at least as close as the coarse grid
    assert atlas.nearest(target, k=1)[1][0] <= J0[best]


def _synthetic(v, d, w, status=None, recontact=None):
    n = len(v)
    z = np.zeros(n)
    return Atlas(
        weights=np.zeros((n, 4)),
        status=np.full(n, 2, dtype=np.int8) if status is None else np.asarray(status, dtype=np.int8),
        t_release=z, v=np.asarray(v, float), direction_deg=np.asarray(d, float),
        omega_deg_s=np.asarray(w, float), x=z, y=z, vx=z, vy=z,
        final_mode=np.full(n, 2, dtype=np.int8), n_modes=np.full(n, 3, dtype=np.int8),
        peak_friction_ratio=z, slip=np.zeros(n, bool),
        recontact=np.zeros(n, bool) if recontact is None else np.asarray(recontact, bool),
        stage=np.zeros(n, dtype=np.int8), meta={"plane": "horizontal"},
    )  # fmt: skip


def test_nearest_matches_brute_force_J():
    rng = np.random.default_rng(3)
    n = 5000
    v = rng.uniform(0, 2, n)
    d = rng.uniform(150, 210, n)
    w = rng.uniform(0, 1300, n)
    status = np.where(rng.random(n) < 0.1, int(Status.NO_RELEASE), 2)
    rec = rng.random(n) < 0.2
    v[status == 3] = np.nan
    atlas = _synthetic(v, d, w, status, rec)
    for target in [(1.23, 195.0, 868.4), (0.5, 160.0, 300.0), (1.9, 209.0, 1250.0)]:
        for excl in (False, True):
            idx, J = atlas.nearest(target, k=7, exclude_recontact=excl)
            Jall = criterion(v, d, w, target)
            ok = (status <= 2) & (~rec if excl else True)
            Jall = np.where(ok, Jall, np.inf)
            expect = np.argsort(Jall, kind="stable")[:7]
            assert np.array_equal(idx, expect)
            assert np.allclose(J, Jall[expect], rtol=0, atol=1e-9)
            assert np.all(np.diff(J) >= 0)
            assert np.all(ok[idx])
    assert J_WEIGHTS == (100.0, 10.0, 0.1)


def test_nearest_wraps_the_direction_on_the_circle():
    atlas = _synthetic([1.0, 1.0, 1.0], [1.0, 350.0, 180.0], [500.0, 500.0, 500.0])
    idx, J = atlas.nearest((1.0, 359.0, 500.0), k=3)
    assert list(idx) == [0, 1, 2]  # 1 deg is 2 deg away, 350 deg is 9 deg away
    assert np.allclose(J, [20.0, 90.0, 1790.0])
    idx, J = atlas.nearest((1.0, -1.0, 500.0), k=1)  # a target given below 0 deg
    assert idx[0] == 0 and math.isclose(J[0], 20.0)
    assert list(atlas.within((1.0, 359.0, 500.0), 100.0)) == [0, 1]


def test_nearest_edge_cases():
    atlas = _synthetic([1.0, np.nan], [190.0, 0.0], [800.0, 0.0], status=[2, 3])
    idx, J = atlas.nearest((1.0, 190.0, 800.0), k=5)
    assert list(idx) == [0] and J[0] == 0.0
    with pytest.raises(ParameterError):
        atlas.nearest((1.0, 190.0, 800.0), k=0)
    empty = _synthetic([np.nan], [0.0], [0.0], status=[3])
    idx, J = empty.nearest((1.0, 190.0, 800.0))
    assert idx.size == 0 and J.size == 0


def test_atlas_info_counts_ranges_and_correlations():
    rng = np.random.default_rng(0)
    n = 2000
    v = rng.uniform(0.5, 1.5, n)
    w = 700 * v + rng.normal(0, 5, n)  # omega tied to v
    d = 190 + rng.uniform(-5, 5, n)  # direction free
    d[:10] = 359.5  # a few across the seam must not break the statistics
    d[10:20] = 0.5
    status = np.full(n, 2)
    status[-5:] = 3
    v[-5:] = np.nan
    info = atlas_info(_synthetic(v, d, w, status))
    assert info["n_throws"] == n and info["n_released"] == n - 5
    assert info["status_counts"] == {"released-fingertip": n - 5, "no-release": 5}
    c = info["correlations"]
    assert c["v-w"] > 0.99
    assert abs(c["v-d"]) < 0.15 and abs(c["w-d"]) < 0.15
    assert info["ranges"]["v"][0] >= 0.5 and info["ranges"]["v"][1] <= 1.5
    assert info["correlations_by_release_mode"]["fingertip"]["n"] == n - 5


def test_default_atlas_reaches_the_base_point(small_atlas):
    # even the coarse 625-throw grid has a throw within J < 10 of the paper's base point
    atlas = load_atlas(small_atlas)
    idx, J = atlas.nearest((1.23, 195.0, 868.4), k=3)
    assert J[0] < 10.0
    assert atlas.status[idx[0]] == int(Status.RELEASED_FINGERTIP)


def test_unwritable_output_is_refused_before_any_work(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        run_search(make_search_spec(SMALL), out=tmp_path / "no" / "a.parquet", progress=False)
    with pytest.raises(ParameterError, match="is a directory"):
        run_search(make_search_spec(SMALL), out=tmp_path, progress=False)


def test_atlas_names_status_and_mode_for_pandas(small_atlas):
    # readable without pitchbot: the *_name columns are categoricals whose codes are the integer columns
    from pitchbot import Mode

    df = pd.read_parquet(small_atlas)
    assert str(df["status_name"].dtype) == "category" and str(df["final_mode_name"].dtype) == "category"
    for i in (0, 17, 312, 449, 624):
        assert df["status_name"].iloc[i] == Status(int(df["status"].iloc[i])).label
        assert df["final_mode_name"].iloc[i] == Mode(int(df["final_mode"].iloc[i])).label
    assert (df["status_name"].cat.codes == df["status"]).all()
    assert (df["final_mode_name"].cat.codes == df["final_mode"]).all()
    counts = df.groupby("status_name", observed=True).size()
    assert counts.sum() == 625 and counts["released-fingertip"] == int((df["status"] == 2).sum())
    meta = json.loads(pq.read_schema(small_atlas).metadata[b"pitchbot.atlas"])
    assert meta["columns"]["status_name"] == "name of status"


def test_search_leaves_no_lock_file(small_atlas, tmp_path):
    out = tmp_path / "a.parquet"
    run_search(make_search_spec(SMALL), out=out, progress=False, chunk_size=300)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.parquet"]


def test_parts_written_before_the_name_columns_still_merge(small_atlas, tmp_path):
    # an interrupted search of an older pitchbot left parts without status_name/final_mode_name
    out = tmp_path / "old.parquet"

    def stop(stage, a, b):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_search(make_search_spec(SMALL), out=out, progress=False, chunk_size=200, on_chunk=stop)
    (part,) = parts_dir_for(out).glob("s0-*.parquet")
    t = pq.read_table(part)
    pq.write_table(t.drop_columns(["status_name", "final_mode_name"]), part)
    run_search(make_search_spec(SMALL), out=out, progress=False, chunk_size=200)
    assert same_tables(out, small_atlas)
