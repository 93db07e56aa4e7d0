"""The command line: output of params and simulate, batch, plot, bad input, registry."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from pitchbot.cli import Command, build_parser, main, read_weights_csv
from pitchbot.params import ParameterError

BASE = ["0.451", "0.364", "0.628", "0.170"]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def simulate_json(capsys, *argv: str) -> dict:
    code, out, err = run(capsys, "simulate", *argv, "--json")
    assert code == 0, err
    return json.loads(out, parse_constant=_reject_constant)


def _reject_constant(name: str):
    raise AssertionError(f"non-standard JSON constant {name}")


def numbers_close(a, b, rel: float = 1e-12) -> None:
    """Recursive equality with a relative tolerance on floats."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            numbers_close(a[k], b[k], rel)
    elif isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            numbers_close(x, y, rel)
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=rel, abs=1e-15)
    else:
        assert a == b


# ----------------------------------------------------------------------------- simulate
def test_simulate_json_base_throw(capsys):
    d = simulate_json(capsys, "--weights", *BASE)
    assert d["status"] == "released-fingertip"
    assert "fingertip" in d["message"]
    assert d["modes"] == ["stopper", "finger-link", "fingertip"]
    rel = d["release"]
    assert set(rel) >= {"t", "v", "direction_deg", "omega_deg_s", "position", "velocity"}
    assert rel["v"] == pytest.approx(1.2395, abs=5e-4)
    assert rel["direction_deg"] == pytest.approx(195.28, abs=0.02)
    assert rel["omega_deg_s"] == pytest.approx(874.8, abs=0.3)
    assert 0.4 < rel["t"] < 0.8
    vx, vy = rel["velocity"]
    assert (vx**2 + vy**2) ** 0.5 == pytest.approx(rel["v"], rel=1e-12)
    assert set(d["flags"]) == {"slip", "recontact", "impacts", "not_separated", "peak_friction_ratio"}
    assert d["ending"] == "clean" and d["on_recontact"] == "continue"
    assert d["flags"]["slip"] is False
    params = d["params"]
    assert params["L"] == 0.165 and params["torque_gain"] == 0.025 and params["m1"] == 0.096
    assert params["mu"] == "inf"  # strict JSON: non-finite numbers as strings
    assert len(params["rbf_centers"]) == 4


def test_simulate_plain_summary(capsys):
    code, out, err = run(capsys, "simulate", "--weights", *BASE)
    assert code == 0 and err == ""
    assert "released-fingertip" in out
    assert "stopper at 0.0000 s -> finger-link at 0.0000 s -> fingertip at 0.5994 s" in out
    assert "1.2395 m/s" in out
    assert "195.28 deg" in out
    assert "874.8 deg/s" in out
    assert "slip: no" in out and "recontact: no" in out


def test_simulate_set_and_plane_change_the_throw(capsys):
    base = simulate_json(capsys, "--weights", *BASE)
    longer = simulate_json(capsys, "--weights", *BASE, "--set", "L=0.17", "--set", "torque_gain=0.03")
    assert longer["params"]["L"] == 0.17 and longer["params"]["torque_gain"] == 0.03
    assert longer["release"]["v"] != pytest.approx(base["release"]["v"], abs=1e-3)
    vertical = simulate_json(capsys, "--weights", *BASE, "--plane", "vertical")
    assert vertical["plane"] == "vertical"
    assert vertical["release"] is None or vertical["release"]["v"] != pytest.approx(
        base["release"]["v"], abs=1e-3
    )


def test_no_release_gives_null_release(capsys):
    d = simulate_json(capsys, "--weights", "0", "0", "0", "0")
    assert d["status"] == "no-release"
    assert d["release"] is None
    assert d["modes"] == ["stopper"]


# ----------------------------------------------------------------------------- batch
def test_weights_file_json_lines_match_single_runs(capsys, tmp_path):
    rows = [BASE, ["0.5", "0", "0", "0"], ["1", "1", "1", "1"], ["0", "0", "0", "0"]]
    csv = tmp_path / "w.csv"
    csv.write_text(
        "w1,w2,w3,w4\n"
        + "\n".join(",".join(r) for r in rows[:2])
        + "\n\n  \n"
        + "\n".join(", ".join(r) for r in rows[2:])
        + "\n"
    )
    code, out, err = run(capsys, "simulate", "--weights-file", str(csv), "--json")
    assert code == 0, err
    lines = out.splitlines()
    assert len(lines) == len(rows)
    for line, r in zip(lines, rows, strict=True):
        got = json.loads(line)
        assert "params" not in got
        single = simulate_json(capsys, "--weights", *r)
        del single["params"]
        numbers_close(got, single)
    assert json.loads(lines[0])["release"]["v"] == pytest.approx(1.2395, abs=5e-4)
    assert json.loads(lines[3])["status"] == "no-release"


def test_weights_file_table(capsys, tmp_path):
    csv = tmp_path / "w.csv"
    csv.write_text(",".join(BASE) + "\n0,0,0,0\n")
    code, out, err = run(capsys, "simulate", "--weights-file", str(csv))
    assert code == 0, err
    assert "released-fingertip" in out and "no-release" in out
    assert "1.2395" in out and "195.28" in out


def test_read_weights_csv_header_comments_blank_lines(tmp_path):
    p = tmp_path / "w.csv"
    p.write_text("# my weights\nw1,w2\n\n1, 2\n3,4\n")
    W = read_weights_csv(str(p), 2)
    assert W.tolist() == [[1.0, 2.0], [3.0, 4.0]]
    p.write_text("1,2\nw1,w2\n")  # a header only as the first row
    with pytest.raises(ParameterError, match="row 2, column 1: 'w1'"):
        read_weights_csv(str(p), 2)


# ----------------------------------------------------------------------------- plot
def test_plot_writes_png(capsys, tmp_path):
    png = tmp_path / "throw.png"
    code, out, err = run(capsys, "simulate", "--weights", *BASE, "--plot", str(png))
    assert code == 0, err
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 20_000
    assert str(png) in out


def test_plot_with_json_keeps_stdout_json(capsys, tmp_path):
    svg = tmp_path / "throw.svg"
    d = simulate_json(
        capsys, "--weights", "0.8", "0.3", "0.1", "0", "--plane", "vertical", "--plot", str(svg)
    )
    assert d["plane"] == "vertical"
    assert svg.read_text()[:200].lstrip().startswith("<?xml")


# ----------------------------------------------------------------------------- params
def test_params_is_toml_that_round_trips(capsys, tmp_path):
    code, out, err = run(capsys, "params", "--set", "L=0.17", "--set", "mu=0.6")
    assert code == 0, err
    first = tomllib.loads(out)
    assert first["L"] == 0.17 and first["mu"] == 0.6 and first["m1"] == 0.096
    assert "[m]" in out and "paper, Table 1" in out and "set by you" in out
    cfg = tmp_path / "robot.toml"
    cfg.write_text(out)
    code, out2, err = run(capsys, "params", "--config", str(cfg))
    assert code == 0, err
    assert tomllib.loads(out2) == first
    # the same throw from the file as from the --set options
    a = simulate_json(capsys, "--weights", *BASE, "--config", str(cfg))
    b = simulate_json(capsys, "--weights", *BASE, "--set", "L=0.17", "--set", "mu=0.6")
    numbers_close(a, b)


def test_params_default_mu_inf_and_plane(capsys):
    code, out, _ = run(capsys, "params", "--plane", "vertical")
    assert code == 0
    data = tomllib.loads(out)
    assert data["mu"] == float("inf")
    assert data["hold_torque"] is True
    assert "plane: vertical" in out


# ----------------------------------------------------------------------------- bad input
def _bad_inputs(tmp: Path) -> list[tuple[list[str], str]]:
    (tmp / "bad.toml").write_text("m1 = [\n")
    (tmp / "unknown.toml").write_text("mass = 1.0\n")
    (tmp / "nonnum.csv").write_text("w1,w2,w3,w4\n1,2,3,4\n1,x,3,4\n")
    (tmp / "count.csv").write_text("1,2,3,4\n1,2,3\n")
    (tmp / "nan.csv").write_text("\n1,2,3,4\n1,2,nan,4\n")
    (tmp / "empty.csv").write_text("\n\n")
    (tmp / "folder.png").mkdir(exist_ok=True)
    (tmp / "ok.csv").write_text("1,2,3,4\n")
    sim = ["simulate", "--weights", *BASE]
    return [
        (["simulate", "--weights", "nan", "0.3", "0.6", "0.1"], "--weights: 'nan'"),
        (["simulate", "--weights", "0.4", "0.3", "0.6", "inf"], "--weights: 'inf'"),
        (["simulate", "--weights", "0.4", "0.3", "0.6"], "got 3 values"),
        (["simulate", "--weights", "1", "2", "3", "4", "5"], "exactly 4"),
        ([*sim, "--set", "m1=-1"], "m1 = -1.0"),
        ([*sim, "--set", "m2=0"], "m2 = 0.0"),
        ([*sim, "--set", "L=-0.1"], "L = -0.1"),
        ([*sim, "--set", "r=0"], "r = 0.0"),
        ([*sim, "--set", "l0=0.2"], "l0 = 0.2"),
        ([*sim, "--set", "L=0.05"], "l0 = 0.06"),
        ([*sim, "--set", "foo=1"], "'foo'"),
        ([*sim, "--set", "m1=heavy"], "'heavy'"),
        ([*sim, "--set", "m1"], "'m1'"),
        ([*sim, "--config", str(tmp / "bad.toml")], "bad.toml"),
        ([*sim, "--config", str(tmp / "unknown.toml")], "'mass'"),
        ([*sim, "--config", str(tmp / "missing.toml")], "missing.toml"),
        (["params", "--set", "d=-1"], "d = -1.0"),
        (["params", "--config", str(tmp / "bad.toml")], "not valid TOML"),
        (["simulate", "--weights-file", str(tmp / "missing.csv")], "missing.csv"),
        (["simulate", "--weights-file", str(tmp / "nonnum.csv")], "row 3, column 2: 'x'"),
        (["simulate", "--weights-file", str(tmp / "count.csv")], "row 2: 3 values"),
        (["simulate", "--weights-file", str(tmp / "nan.csv")], "row 3: w3 = 'nan'"),
        (["simulate", "--weights-file", str(tmp / "empty.csv")], "no weight rows"),
        ([*sim, "--plot", str(tmp / "no" / "such" / "dir" / "t.png")], "does not exist"),
        ([*sim, "--plot", str(tmp / "ok.csv" / "t.png")], "'ok.csv' in it is a file"),
        ([*sim, "--plot", str(tmp / "t.gif")], "'.gif'"),
        ([*sim, "--plot", str(tmp / "folder.png")], "is a folder"),
        (["simulate", "--weights-file", str(tmp / "ok.csv"), "--plot", str(tmp / "t.png")], "--plot"),
    ]


def test_bad_input_exit_2_one_line(capsys, tmp_path):
    cases = _bad_inputs(tmp_path)
    for argv, expected in cases:
        code, out, err = run(capsys, *argv)
        assert code == 2, (argv, err)
        assert out == "", (argv, out)
        lines = err.strip().splitlines()
        assert len(lines) == 1, (argv, err)
        assert "Traceback" not in err
        assert expected in lines[0], (argv, lines[0])
        assert "allowed" in lines[0] or "TOML" in lines[0] or "cannot read" in lines[0], lines[0]


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["simulate", "--weights", "abc", "1", "1", "1"], "'abc'"),
        (["simulate", "--weights", *BASE, "--plane", "diagonal"], "'diagonal'"),
        (["simulate"], "--weights"),
        (["frobnicate"], "'frobnicate'"),
        ([], "COMMAND"),
    ],
)
def test_usage_errors_exit_2(capsys, argv, expected):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert "Traceback" not in err
    assert expected in err.strip().splitlines()[-1]


@pytest.mark.parametrize("argv", [[], ["params"], ["simulate"]])
def test_help_on_every_command(capsys, argv):
    code, out, _ = run(capsys, *argv, "--help")
    assert code == 0
    assert "usage: pitchbot" in out
    if argv == ["simulate"]:
        for word in (
            "--weights",
            "--weights-file",
            "--config",
            "--set",
            "--plane",
            "--json",
            "--plot",
            "default: horizontal",
            "[kg]",
            "m/s",
        ):
            assert word in out


# ----------------------------------------------------------------------------- registry
def test_registry_nested_commands():
    seen = {}

    def args_info(p):
        p.add_argument("--path", default="atlas.parquet", help="atlas file (default: %(default)s)")

    def run_info(args):
        seen["path"] = args.path
        return 0

    cmds = [
        Command("atlas info", "summarise an atlas", args_info, run_info),
        Command("atlas list", "list atlases", lambda p: None, lambda a: 0),
    ]
    parser = build_parser(cmds)
    args = parser.parse_args(["atlas", "info", "--path", "x.parquet"])
    assert args._run(args) == 0 and seen["path"] == "x.parquet"
    assert args._name == "atlas info"
    with pytest.raises(SystemExit):
        parser.parse_args(["atlas"])  # a group needs its sub-command


# ----------------------------------------------------------------------------- python -m pitchbot
def _env() -> dict[str, str]:
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[1] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_python_m_pitchbot_json():
    proc = subprocess.run(
        [sys.executable, "-m", "pitchbot", "simulate", "--weights", *BASE, "--json"],
        capture_output=True, text=True, env=_env(), timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["status"] == "released-fingertip"
    assert d["release"]["v"] == pytest.approx(1.2395, abs=5e-4)


def test_python_m_pitchbot_bad_input_and_lazy_imports():
    proc = subprocess.run(
        [sys.executable, "-m", "pitchbot", "simulate", "--weights", "1", "2"],
        capture_output=True, text=True, env=_env(), timeout=600,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "got 2 values" in proc.stderr
    code = (
        "import sys; from pitchbot.cli import main; rc = main(['simulate', '--weights', "
        + ", ".join(repr(w) for w in BASE)
        + "]); heavy = [m for m in ('matplotlib', 'sympy', 'pitchbot.symbolic', 'pitchbot.plots') "
        "if m in sys.modules]; print('HEAVY', heavy, rc)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=_env(), timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    assert "HEAVY [] 0" in proc.stdout


# ----------------------------------------------------------------------------- issue 14's small ones
def test_help_texts_name_only_what_exists(capsys):
    assert main(["measure", "--help"]) == 0
    assert "MODEL.md" not in capsys.readouterr().out
    assert main(["study", "vertical", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--width" not in out and "--wall-height" not in out and "0.15 m wide" in out
    assert main(["plan-goal", "--help"]) == 0
    assert "--width" in capsys.readouterr().out


def test_plan_goal_refuses_the_horizontal_plane_at_once(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("PITCHBOT_CACHE", str(tmp_path))  # nothing may be built
    for cmd in (["plan-goal", "--goal", "-0.7", "-0.1"], ["study", "vertical"]):
        assert main([*cmd, "--plane", "horizontal"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "needs gravity" in err and "--plane vertical" in err
    assert main(["plan-goal", "--goal", "-0.7", "-0.1", "--set", "g=0"]) == 2
    assert "g > 0" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_direction_ranges_print_on_the_circle():
    from pitchbot.text import format_arc

    assert format_arc(137.7, 201.4) == "137.7 .. 201.4 deg"
    text = format_arc(358.9, 358.6)
    assert text.startswith("358.9 .. 360/0 .. 358.6 deg") and "359.7 deg wide" in text


def test_range_table_says_which_sides_failed():
    from pitchbot.studies import RangeResult, _range_table

    r = RangeResult("v", 0.01, 0.02, 0.26, 0.012, "both", 3, None, None)
    assert "fails (both sides)" in _range_table({"v": r})
    r = RangeResult("v", 0.01, 0.02, 0.26, 0.012, "+", 3, None, None)
    assert "fails (the + side)" in _range_table({"v": r})


def test_search_and_columnar_outputs_import_nothing_heavy(tmp_path):
    """A search and ``simulate --weights-file --out .parquet`` import no pandas, plotting, sympy,
    dask or rich (pa.array of a numpy array, Array.to_numpy and pq.read_table import pandas:
    the atlas rows are built from buffers)."""
    (tmp_path / "w.csv").write_text("0.451,0.364,0.628,0.170\n0.5,0.3,0.8,-1.0\n")
    code = (
        "import sys; from pitchbot.cli import main; "
        f"a = main(['search', '--grid', '0,0,0,0', '--out', {str(tmp_path / 'a.parquet')!r}, '--quiet']); "
        f"b = main(['simulate', '--weights-file', {str(tmp_path / 'w.csv')!r}, '--out', "
        f"{str(tmp_path / 'o.parquet')!r}]); "
        "heavy = [m for m in ('pandas', 'matplotlib', 'sympy', 'pitchbot.symbolic', 'dask', 'distributed', "
        "'rich') if m in sys.modules]; print('HEAVY', heavy, a, b)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(),
                          timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "HEAVY [] 0 0" in proc.stdout, proc.stdout
