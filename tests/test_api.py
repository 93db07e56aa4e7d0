"""The Python API of a notebook user: the namespace, results that convert and draw, RobotParams."""

from __future__ import annotations

import dataclasses
import inspect
import json
import subprocess
import sys

import matplotlib
import numpy as np
import pytest

import pitchbot
from pitchbot import RobotParams, Status
from pitchbot.hybrid import Mode

matplotlib.use("Agg")

BASE = [0.451, 0.364, 0.628, 0.170]


@pytest.fixture(scope="module")
def batch():
    """Throws that end in several statuses and mode sequences (incl. no release)."""
    rng = np.random.default_rng(7)
    W = np.column_stack([rng.uniform(0, 1, 300), rng.uniform(-1, 1, (300, 3))])
    W = np.vstack([BASE, [0, 0, 0, 0], [1, 1, 1, 1], [0.5, 0, 0, 0], W])
    return pitchbot.simulate_batch(W)


# ----------------------------------------------------------------------------- namespace
def test_public_names_resolve_with_docstrings():
    for name in pitchbot.__all__:
        obj = getattr(pitchbot, name)
        if name == "__version__":
            continue
        doc = inspect.getdoc(obj) or ""
        assert len(doc) > 20, f"pitchbot.{name} has no docstring"
    for name in ("simulate", "simulate_batch", "search", "plan", "plan_goal", "study_independent", "measure"):
        fn = getattr(pitchbot, name)
        assert callable(fn), name
        impl = getattr(pitchbot.api, name) if name in ("search", "plan", "measure") else fn
        assert inspect.signature(fn) == inspect.signature(impl)
        assert inspect.signature(fn).return_annotation is not inspect.Signature.empty, name
        assert "Parameters" in impl.__doc__ and "Returns" in impl.__doc__, name
    assert "pitchbot.simulate_batch" not in dir(pitchbot) and "search" in dir(pitchbot)
    with pytest.raises(AttributeError, match="no_such_name"):
        pitchbot.no_such_name  # noqa: B018


def test_callable_subpackages_keep_working_as_packages():
    import pitchbot.measure.fit as fit  # the `import a.b.c as d` form goes through attributes
    import pitchbot.plan.export  # noqa: F401
    import pitchbot.search.run as run
    import pitchbot.simulate  # noqa: F401  (first import of a submodule binds it on the parent)
    from pitchbot.search import Atlas

    assert run.run_search is pitchbot.search.run_search and fit.FlightFit is pitchbot.measure.FlightFit
    assert pitchbot.Atlas is Atlas is pitchbot.search.Atlas
    assert inspect.isfunction(pitchbot.simulate)  # the function, not the module of that name
    assert "grid" in inspect.signature(pitchbot.search).parameters
    assert "pitchbot.api.search" in pitchbot.search.__doc__


def _imports_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys, json; print(json.dumps(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(json.loads(out.stdout.splitlines()[-1]))


def test_import_is_light_and_simulate_needs_no_scipy_submodule():
    mods = _imports_after("import pitchbot")
    assert not {"numba", "scipy", "pyarrow", "matplotlib", "pandas", "cv2"} & mods
    mods = _imports_after("import pitchbot; pitchbot.simulate([0.451, 0.364, 0.628, 0.170])")
    # numba's own scipy imports (a version check, its BLAS probe) run with scipy hidden
    # (pitchbot.startup); pitchbot's engine reads the DOP853 tableau without scipy.integrate
    assert not {m for m in mods if m.split(".")[0] == "scipy"}
    assert not {"pyarrow", "matplotlib", "pandas", "cv2", "sympy"} & mods


# ----------------------------------------------------------------------------- BatchResult
def test_to_pandas_one_row_a_throw_with_labels(batch):
    pd = pytest.importorskip("pandas")
    df = batch.to_pandas()
    assert len(df) == len(batch)
    assert list(df.columns[:4]) == ["w1", "w2", "w3", "w4"]
    for col in ("v", "direction_deg", "omega_deg_s", "t_release", "x", "y", "vx", "vy", "slip"):
        np.testing.assert_array_equal(df[col].to_numpy(), np.asarray(getattr(batch, col)))
    assert isinstance(df["status"].dtype, pd.CategoricalDtype)
    assert list(df["status"].cat.categories) == [s.label for s in Status]
    assert list(df["final_mode"].cat.categories) == [m.label for m in Mode]
    for i in (0, 1, 2, 3, 50):
        row = batch.row(i)
        assert df["status"].iloc[i] == row.status.label
        assert df["modes"].iloc[i] == " > ".join(m.label for m, _ in row.modes)
        assert df["final_mode"].iloc[i] == row.modes[-1][0].label
        assert list(df["mode_times"].iloc[i]) == [t for _, t in row.modes]
    assert df["status"].iloc[1] == "no-release" and np.isnan(df["v"].iloc[1])
    assert df.attrs["pitchbot"]["plane"] == "horizontal"
    assert df.attrs["pitchbot"]["params"]["L"] == pytest.approx(0.165)


def test_to_arrow_and_parquet_round_trip(batch, tmp_path):
    pd = pytest.importorskip("pandas")
    import pyarrow as pa

    table = batch.to_arrow()
    assert table.num_rows == len(batch)
    assert pa.types.is_dictionary(table.schema.field("status").type)
    assert pa.types.is_list(table.schema.field("mode_times").type)
    meta = json.loads(table.schema.metadata[b"pitchbot"])
    assert meta["plane"] == "horizontal" and meta["params"]["mu"] == "inf"
    path = batch.to_parquet(tmp_path / "b.parquet")
    back = pd.read_parquet(path)
    assert isinstance(back["status"].dtype, pd.CategoricalDtype)
    direct = batch.to_pandas().drop(columns=["mode_times"])
    pd.testing.assert_frame_equal(back.drop(columns=["mode_times"]), direct, check_categorical=False)
    assert [p.name for p in tmp_path.iterdir()] == ["b.parquet"]  # no temporary file left


def test_new_fields_flow_through_the_conversions(batch):
    """A field another issue adds to BatchResult (e.g. an energy account) appears in every output."""
    extended = dataclasses.make_dataclass(
        "Extended",  # fields with defaults: BatchResult's last fields have defaults
        [("energy_J", np.ndarray, None), ("extra_2d", np.ndarray, None)],
        bases=(type(batch),),
    )
    values = {f.name: getattr(batch, f.name) for f in dataclasses.fields(batch)}
    n = len(batch)
    ext = extended(**values, energy_J=np.arange(n, dtype=float), extra_2d=np.ones((n, 2)))
    table = ext.to_arrow()
    assert table.column("energy_J").to_pylist()[:3] == [0.0, 1.0, 2.0]
    assert table.column("extra_2d").to_pylist()[0] == [1.0, 1.0]


def test_batch_repr_counts_statuses(batch):
    text = repr(batch)
    assert f"{len(batch)} throws" in text and "no-release" in text


# ----------------------------------------------------------------------------- ThrowResult.plot
def test_throw_plot_kinds():
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    r = pitchbot.simulate(BASE)
    assert r.trajectory is None
    fig = r.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    assert r.trajectory is not None  # re-simulated once, kept
    titles = [ax.get_title() for ax in fig.axes]
    assert "v = 1.239 m/s" in titles[0]
    for kind, ylabel in (("torque", "joint torque [N m]"), ("forces", "force [N]"), ("snapshots", "y [m]")):
        ax = r.plot(kind=kind)
        assert isinstance(ax, Axes) and ax.get_ylabel() == ylabel and ax.lines
    own = Figure().subplots()
    assert r.plot(ax=own, kind="torque") is own
    np.testing.assert_allclose(own.lines[-1].get_ydata(), r.trajectory.torque)
    with pytest.raises(ValueError, match="allowed: all, snapshots"):
        r.plot(kind="movie")
    with pytest.raises(ValueError, match="three panels"):
        r.plot(ax=own, kind="all")


def test_throw_repr_and_trajectory_table():
    pd = pytest.importorskip("pandas")
    r = pitchbot.simulate(BASE, trajectory=True)
    assert repr(r).startswith("<ThrowResult released-fingertip: v = 1.2395 m/s, direction = 195.28 deg")
    assert "no release" in repr(pitchbot.simulate([0, 0, 0, 0]))
    df = r.trajectory.to_pandas()
    assert len(df) == len(r.trajectory) and isinstance(df["mode"].dtype, pd.CategoricalDtype)
    assert set(df["mode"]) == {"stopper", "finger-link", "fingertip", "flight"}
    np.testing.assert_array_equal(df["torque"].to_numpy(), r.trajectory.torque)


def test_cli_plot_and_api_plot_draw_the_same(tmp_path):
    """`simulate --plot` and ThrowResult.plot() come from one function: same axes, same lines."""
    from pitchbot.plots import plot_throw, throw_figure

    r = pitchbot.simulate(BASE, trajectory=True)
    a = throw_figure(r)
    b = r.plot()
    assert [len(ax.lines) for ax in a.axes] == [len(ax.lines) for ax in b.axes]
    assert plot_throw(r, tmp_path / "t.png").stat().st_size > 10_000


# ----------------------------------------------------------------------------- RobotParams
def test_params_repr_is_readable_and_evaluable():
    p = RobotParams()
    assert repr(p) == "RobotParams()"
    q = p.replace(L=0.17, torque_gain=0.1)
    assert repr(q) == "RobotParams(L=0.17, torque_gain=0.1)"
    assert eval(repr(q), {"RobotParams": RobotParams}) == q
    text = q.describe()
    assert any(ln.split() == ["L", "0.17", "[m]", "set"] for ln in text.splitlines())
    assert "derived (uniform body)" in text


def test_replace_recomputes_derived_inertias_unless_set():
    p = RobotParams()
    q = p.replace(L=0.2, r=0.03)
    assert q.I1_value == pytest.approx(p.m1 * (0.2**2 + p.d**2) / 12)
    assert q.I2_value == pytest.approx(0.5 * p.m2 * 0.03**2)
    fixed = p.replace(I1=3e-4).replace(L=0.2)
    assert fixed.I1_value == 3e-4
    assert fixed.replace(I1=None).I1_value == pytest.approx(q.I1_value)
    # a parameter set written out (to_dict, `pitchbot params`) and read back keeps them derived
    back = RobotParams.from_mapping(p.to_dict())
    assert back.I1 is None and back == p
    assert back.replace(L=0.2).I1_value == pytest.approx(q.I1_value)
    assert RobotParams.from_mapping({"I1": 3e-4}).I1 == 3e-4


# ----------------------------------------------------------------------------- atlas, plan, measure
@pytest.fixture(scope="module")
def coarse_atlas(tmp_path_factory):
    return pitchbot.search("0:1:0.25,-1:1:0.5*3", out=tmp_path_factory.mktemp("a") / "a.parquet")


def test_search_returns_an_atlas_that_converts(coarse_atlas):
    pd = pytest.importorskip("pandas")
    df = coarse_atlas.to_pandas()
    assert len(df) == 5 * 5**3 == len(coarse_atlas)
    assert isinstance(df["status"].dtype, pd.CategoricalDtype)
    np.testing.assert_array_equal(df["v"].to_numpy(), coarse_atlas.v)
    i = int(np.flatnonzero(coarse_atlas.released)[3])
    r = pitchbot.simulate(coarse_atlas.weights[i])
    assert df["status"].iloc[i] == r.status.label and df["v"].iloc[i] == r.release.v
    assert df.attrs["pitchbot.atlas"]["plane"] == "horizontal"
    again = pitchbot.search("0:1:0.25,-1:1:0.5*3", out=coarse_atlas.path)
    np.testing.assert_array_equal(again.v, coarse_atlas.v)


def test_plan_draws_and_converts(coarse_atlas, tmp_path):
    from matplotlib.figure import Figure

    p = pitchbot.plan(1.2, 195.0, None, atlas=coarse_atlas)
    assert p.ok, p.message
    assert p.achieved[0] == pytest.approx(1.2, abs=1e-3)
    d = p.to_dict()
    assert json.loads(json.dumps(d, default=str))["method"] == "exact"
    fig = p.plot(tmp_path / "p.png")
    assert isinstance(fig, Figure) and len(fig.axes) >= 3 and (tmp_path / "p.png").stat().st_size > 0
    with pytest.raises(pitchbot.ParameterError, match="allowed"):
        pitchbot.plan(-1.0, 195.0, None, atlas=coarse_atlas)


def test_studies_draw_and_convert(coarse_atlas):
    from matplotlib.figure import Figure

    from pitchbot.studies import study_two_variable

    study = pitchbot.study_independent(atlas=coarse_atlas, ranges=False, dv=0.02, dd=1.0, domega=20.0)
    assert [t.name for t in study.throws] == ["base", "1", "2", "3", "4", "5", "6"]
    d = study.to_dict()
    assert d["study"] == "independent" and len(d["throws"]) == 7
    fig = study.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    seeds = pitchbot.seeds(atlas=coarse_atlas)
    two = study_two_variable(seeds)  # throws A-E
    assert two.to_dict()["study"] == "two-variable"
    assert isinstance(two.plot(), Figure)


def test_measure_a_rendered_throw_draws_and_converts(tmp_path):
    from matplotlib.figure import Figure

    from pitchbot.measure import RenderOptions

    r = pitchbot.simulate(BASE, trajectory=True)
    opt = RenderOptions(fps=240.0, scale=1000.0, noise=2.0, blur=0.5, size=(480, 320), flight=0.12, pre=0.03)
    video = pitchbot.render_throw(r, tmp_path / "t.avi", opt)
    m = pitchbot.measure(video.path, fps=240.0, scale=video.calibration)
    assert m.fit.v == pytest.approx(r.release.v, rel=2e-3)
    assert m.to_dict()["v"] == pytest.approx(m.fit.v)
    fig = m.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    with pytest.raises(pitchbot.ParameterError, match="--fps"):
        pitchbot.measure(video.path, fps=-1.0, scale=1000.0)
