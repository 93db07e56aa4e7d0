"""CLI tests of ``pitchbot plan`` and ``pitchbot study`` (on a small atlas made here)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pitchbot import simulate
from pitchbot.cli import main


@pytest.fixture(scope="module")
def atlas_path(tmp_path_factory):
    from pitchbot.search.grids import make_search_spec
    from pitchbot.search.run import run_search

    out = tmp_path_factory.mktemp("atlas") / "coarse.parquet"
    spec = make_search_spec("0:1:0.25,-1:1:0.25*3", n_weights=4)
    return str(run_search(spec, out=out, progress=False))


def test_plan_json_and_export(atlas_path, tmp_path, capsys):
    code = main(["plan", "--v", "1.23", "--direction", "195.0", "--omega", "868.4", "--atlas", atlas_path,
                 "--json", "--export", str(tmp_path / "cmd")])  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    for key in ("weights", "achieved", "errors", "J", "method", "iterations", "status"):
        assert key in out
    assert out["status"] == "ok" and out["method"] == "exact"
    assert set(out["achieved"]) == {"v", "direction_deg", "omega_deg_s"}
    r = simulate(np.array(out["weights"]))  # from scratch
    assert abs(r.release.v - 1.23) <= 1e-4
    assert abs(r.release.direction_deg - 195.0) <= 0.01
    assert abs(r.release.omega_deg_s - 868.4) <= 0.1
    assert (tmp_path / "cmd" / "torque.csv").read_text().startswith("time_s,torque_Nm\n")
    assert len((tmp_path / "cmd" / "torque.csv").read_text().splitlines()) == 1002  # 1 kHz, 0..1 s
    doc = json.loads((tmp_path / "cmd" / "plan.json").read_text())
    assert doc["weights"] == pytest.approx(out["weights"])


def test_plan_anneal_deterministic(atlas_path, capsys):
    args = ["plan", "--v", "1.23", "--direction", "195.0", "--omega", "868.4", "--atlas", atlas_path,
            "--method", "anneal", "--iterations", "200", "--seed", "5", "--json"]  # fmt: skip
    main(args)
    a = json.loads(capsys.readouterr().out)
    main(args)
    b = json.loads(capsys.readouterr().out)
    assert a["weights"] == b["weights"] and a["method"] == "anneal" and a["iterations"] == 200
    assert len(a["J_history"]) == 201


def test_plan_unreachable_exit_code(atlas_path, capsys):
    code = main(["plan", "--v", "5", "--direction", "195", "--omega", "868.4", "--atlas", atlas_path])
    out = capsys.readouterr().out
    assert code == 1
    assert "unreachable" in out and "error" in out


def test_plan_bad_input_exit_2(atlas_path, capsys):
    assert main(["plan", "--v", "-1", "--direction", "195", "--atlas", atlas_path]) == 2
    assert "error" in capsys.readouterr().err
    assert main(["plan", "--v", "1.2", "--atlas", atlas_path, "--bounds", "1:0"]) == 2
    assert main(["plan", "--v", "1.2", "--atlas", atlas_path, "--plot", "x.unknown"]) == 2
    assert main(["plan", "--v", "1.2", "--atlas", atlas_path, "--set", "L=0.2"]) == 2  # atlas mismatch
    err = capsys.readouterr().err
    assert "Traceback" not in err


def test_plan_plot(atlas_path, tmp_path, capsys):
    png = tmp_path / "p.png"
    code = main(["plan", "--v", "1.0", "--direction", "190", "--atlas", atlas_path, "--plot", str(png)])
    assert code == 0 and png.stat().st_size > 10_000
    assert "free" in capsys.readouterr().out


def test_cached_atlas_location(monkeypatch, tmp_path):
    from pitchbot import RobotParams
    from pitchbot.plan.cache import cache_dir, cached_atlas_path

    monkeypatch.setenv("PITCHBOT_CACHE", str(tmp_path))
    assert cache_dir() == tmp_path
    p1 = cached_atlas_path(RobotParams(), "horizontal")
    p2 = cached_atlas_path(RobotParams(L=0.17), "horizontal")
    p3 = cached_atlas_path(RobotParams(), "vertical")
    assert p1.parent == tmp_path and p1.name.startswith("atlas-") and p1.suffix == ".parquet"
    assert len({p1, p2, p3}) == 3


def test_study_two_variable_cli(atlas_path, capsys):
    code = main(["study", "two-variable", "--atlas", atlas_path, "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert [t["name"] for t in out["throws"]] == ["A", "B", "C", "D", "E"]
    assert all(t["verified"] and t["status"] == "ok" for t in out["throws"])
