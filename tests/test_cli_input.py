"""Every number a user can type is accepted; bad input gives one short line; Ctrl-C at start-up."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from pitchbot.cli import build_parser, main
from pitchbot.cli.common import MAX_ERROR_LINE, fit_line

BASE = ["0.451", "0.364", "0.628", "0.170"]
ROOT = Path(__file__).resolve().parents[1]


def _env() -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _error_line(capsys, argv: list[str]) -> str:
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2, (argv, err)
    assert out == "" and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert len(lines[0]) <= MAX_ERROR_LINE, len(lines[0])
    return lines[0]


# ----------------------------------------------------------------------------- negative numbers
W = "--weights"


@pytest.mark.parametrize(
    "argv, attr, value",
    [
        (["simulate", W, "0.451", "-1e-3", "0.628", "0.17"], "weights", [0.451, -0.001, 0.628, 0.17]),
        (["simulate", W, "-.5", "-5E-1", "-0.5e0", "-1e0"], "weights", [-0.5, -0.5, -0.5, -1.0]),
        (["plan", "--bounds", "-1:1"], "bounds", "-1:1"),
        (["plan", "--v", "1.2", "--direction", "-1.5e1"], "direction", -15.0),
        (["plan-goal", "--goal", "-7e-1", "-1e-1"], "goal", [-0.7, -0.1]),
        (["measure", "v.avi", "--fps", "240", "--scale", "2e3", "--origin", "-1e3", "5"],
         "origin", [-1e3, 5]),
        (["search", "--grid", "-50:50:50*4"], "grid", "-50:50:50*4"),
        (["render", "-4e-1,0.3,0,0", "--out", "x.avi", "--origin", "-2e2", "-1e1"], "origin", [-200, -10]),
    ],
)
def test_negative_numbers_are_values_not_options(argv, attr, value):
    args = build_parser().parse_args(argv)
    assert getattr(args, attr) == value
    if argv[0] == "render":
        assert args.source == "-4e-1,0.3,0,0"


def test_negative_exponent_weight_simulates_what_the_user_meant(capsys):
    assert main(["simulate", "--weights", "0.451", "-1e-3", "0.628", "0.17", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["weights"] == [0.451, -0.001, 0.628, 0.17]
    assert main(["simulate", "--weights", "0.451", "-0.001", "0.628", "0.17", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == d


def test_negative_bounds_and_grid_reach_the_library():
    from pitchbot.plan import Bounds
    from pitchbot.search.grids import make_search_spec

    args = build_parser().parse_args(["plan", "--bounds", "-1:1"])
    b = Bounds.parse(args.bounds, 4)
    assert list(b.lo) == [-1.0] * 4 and list(b.hi) == [1.0] * 4
    args = build_parser().parse_args(["search", "--grid", "-50:50:50*4"])
    spec = make_search_spec(grid=args.grid, n_weights=4)
    assert spec.n_weights == 4 and spec.first.shape == (3, 3, 3, 3)
    assert spec.first.points(0, 1).tolist() == [[-50.0] * 4]


def test_non_finite_weight_is_refused_by_value_not_as_an_option(capsys):
    line = _error_line(capsys, ["simulate", "--weights", "0.451", "-inf", "0.628", "0.17"])
    assert "'-inf'" in line and "finite" in line and "unrecognized" not in line


# ----------------------------------------------------------------------------- config files
@pytest.mark.parametrize(
    "encoding, expected",
    [("utf-16", "UTF-16"), ("latin-1", "Latin-1"), ("utf-32", "UTF-32"), ("utf-16-le", "UTF-16 or UTF-32")],
)
def test_config_not_utf8_names_the_file_option_and_encoding(tmp_path, capsys, encoding, expected):
    cfg = tmp_path / "robot.toml"
    cfg.write_bytes('# Länge des Fingers\nL = 0.17\n'.encode(encoding))
    line = _error_line(capsys, ["simulate", "--weights", *BASE, "--config", str(cfg)])
    assert "--config" in line and "robot.toml" in line and "UTF-8" in line and expected in line


def test_config_with_a_utf8_byte_order_mark_is_read(tmp_path, capsys):
    cfg = tmp_path / "robot.toml"
    cfg.write_bytes("\ufeff# Länge\nL = 0.17\n".encode())
    assert main(["params", "--config", str(cfg)]) == 0
    assert "L = 0.17" in capsys.readouterr().out


def test_weights_file_encodings(tmp_path, capsys):
    from pitchbot.cli import read_weights_csv

    bom = tmp_path / "excel.csv"
    bom.write_bytes("0.451,0.364,0.628,0.170\n".encode("utf-8-sig"))  # Excel's "CSV UTF-8"
    assert read_weights_csv(str(bom), 4).tolist() == [[0.451, 0.364, 0.628, 0.170]]
    latin = tmp_path / "latin.csv"
    latin.write_bytes("# Gewichte für Wurf A\n0.451,0.364,0.628,0.170\n".encode("latin-1"))
    line = _error_line(capsys, ["simulate", "--weights-file", str(latin)])
    assert "--weights-file" in line and "latin.csv" in line and "UTF-8" in line


# ----------------------------------------------------------------------------- long values
@pytest.mark.parametrize("size", [5_000, 100_000])
def test_long_bad_values_are_cut_in_the_error_line(tmp_path, capsys, size):
    value = "7" * 3 + "x" * size
    line = _error_line(capsys, ["simulate", "--weights", *BASE, "--set", f"L={value}"])
    assert "L" in line and f"({len(value)} characters)" in line
    cfg = tmp_path / "long.toml"
    cfg.write_text(f'L = "{value}"\n', encoding="utf-8")
    line = _error_line(capsys, ["simulate", "--weights", *BASE, "--config", str(cfg)])
    assert "L" in line and "characters)" in line
    line = _error_line(capsys, ["render", "x" * size, "--out", str(tmp_path / "r.avi")])
    assert f"'{'x' * 20}" in line and f"({size} characters)" in line


def test_argparse_errors_are_cut_too(capsys):
    code = main(["simulate", "--weights", *BASE, "--plane", "p" * 5000])
    err = capsys.readouterr().err
    assert code == 2
    last = err.strip().splitlines()[-1]
    assert "--plane" in last and "5000 characters" in last and len(last) <= MAX_ERROR_LINE
    assert all(len(line) <= MAX_ERROR_LINE for line in err.splitlines())


def test_fit_line_keeps_the_option_and_what_is_allowed():
    text = f"--weights-file {'w' * 300!r} row 3: 'abc' is not a number; allowed: finite numbers"
    line = fit_line(text)
    assert len(line) <= MAX_ERROR_LINE
    assert line.startswith("--weights-file 'www")
    assert line.endswith("'abc' is not a number; allowed: finite numbers")
    assert fit_line("short   line\n two") == "short line two"
    # an apostrophe is no quote: only the long quoted value is cut, the words stay whole
    text = f"--fps 120 disagrees with the file's 240 fps; allowed: the file's rate, got {'9' * 400!r}"
    line = fit_line(text)
    assert line.startswith("--fps 120 disagrees with the file's 240 fps; allowed: the file's rate, got '999")
    assert line.endswith("999' (400 characters)") and len(line) <= MAX_ERROR_LINE
    unquoted = "x " * 400 + "allowed: a number"
    assert len(fit_line(unquoted)) <= MAX_ERROR_LINE and fit_line(unquoted).endswith("allowed: a number")


# ----------------------------------------------------------------------------- Ctrl-C at start-up
_INTERRUPT_AT_IMPORT = """
import sys

class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == {module!r}:
            raise KeyboardInterrupt
        return None

sys.meta_path.insert(0, Interrupt())
sys.argv = ["pitchbot", "simulate", "--weights", "0.451", "0.364", "0.628", "0.170"]
from pitchbot.__main__ import run
sys.exit(run())
"""


@pytest.mark.parametrize("module", ["numba", "pitchbot.cli.simulate", "argparse"])
def test_ctrl_c_during_start_up_exits_130_with_one_line(module):
    """Ctrl-C while the CLI, the engine or numba are being imported (the start-up of a command)."""
    proc = subprocess.run(
        [sys.executable, "-c", _INTERRUPT_AT_IMPORT.format(module=module)],
        capture_output=True, text=True, env=_env(), timeout=600,
    )  # fmt: skip
    assert proc.returncode == 130, proc.stderr
    assert proc.stdout == ""
    assert proc.stderr == "pitchbot: interrupted\n"


_HOLD_AT_IMPORT = """
import sys, time

class Hold:
    def find_spec(self, name, path=None, target=None):
        if name == "pitchbot.outputs":  # a command module is importing it: start-up is under way
            sys.meta_path.remove(self)
            print("holding at the import of pitchbot.outputs", file=sys.stderr, flush=True)
            deadline = time.monotonic() + 600
            while time.monotonic() < deadline:  # until the test's SIGINT arrives
                time.sleep(0.01)
        return None

sys.meta_path.insert(0, Hold())
sys.argv = ["pitchbot", "simulate", "--weights", "0.451", "0.364", "0.628", "0.170"]
from pitchbot.__main__ import run
sys.exit(run())
"""


def test_real_sigint_during_start_up_exits_130_with_one_line():
    """A real SIGINT (the default handler, not a raised KeyboardInterrupt) while a command module
    imports pitchbot.outputs, in the middle of start-up.  The child holds at that import until the
    signal comes, and the test sends it only once the child said so on stderr: a state, not a moment,
    so a loaded machine cannot let the command finish first."""
    proc = subprocess.Popen(
        [sys.executable, "-c", _HOLD_AT_IMPORT],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
    )  # fmt: skip
    try:
        before = []  # stderr up to the hold (blocks until the child holds, or ends: "")
        while (line := proc.stderr.readline()) and not line.startswith("holding"):
            before.append(line)
        if line:
            proc.send_signal(signal.SIGINT)
        rest = proc.stderr.read()
        out = proc.stdout.read()
        code = proc.wait(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert line == "holding at the import of pitchbot.outputs\n", "".join(before)[-2000:] + rest[-2000:]
    assert code == 130, rest[-2000:]
    assert rest == "pitchbot: interrupted\n"
    assert out == ""


def test_ctrl_c_while_building_the_parser_exits_130(capsys, monkeypatch):
    import pitchbot.cli as cli

    def interrupted(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "all_commands", interrupted)
    assert main(["simulate", "--weights", *BASE]) == 130
    out, err = capsys.readouterr()
    assert out == "" and err == "pitchbot: interrupted\n"


def test_console_script_goes_through_the_guarded_entry_point():
    import tomllib

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["pitchbot"] == "pitchbot.__main__:run"


def test_importing_the_cli_does_not_load_the_engine():
    code = (
        "import sys, pitchbot.cli; from pitchbot.cli import build_parser; build_parser(); "
        "print(sorted(m for m in ('numba', 'pitchbot.simulate', 'pitchbot.engine') if m in sys.modules)); "
        "from pitchbot import simulate, RobotParams; print(callable(simulate), RobotParams().L)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=_env(), timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["[]", "True 0.165"]
