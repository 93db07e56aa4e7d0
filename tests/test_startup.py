"""Start-up: what each command imports, checked in a fresh interpreter (sys.modules after the call).

``pitchbot --help`` and ``pitchbot simulate --help`` build only the parser they print (no numpy);
the simulate path loads numba and the engine without scipy (:mod:`pitchbot.startup`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _run(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; it sets ``result`` (a dict); returns it with the
    modules loaded at the end (``modules``)."""
    script = (
        "import contextlib, io, json, sys\n" + code + "\nresult['modules'] = sorted(sys.modules)\n"
        "sys.__stdout__.write('\\nRESULT ' + json.dumps(result) + '\\n')\n"
    )
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env,
                          timeout=900)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT ") :])


def _cli(argv: list[str], stdout: str = "stdout") -> str:
    return (
        "from pitchbot.cli import main\nout = io.StringIO()\n"
        f"with contextlib.redirect_stdout(out):\n    code = main({argv!r})\n"
        f"result = {{'code': code, {stdout!r}: out.getvalue()}}\n"
    )


def _heavy(modules: list[str], names: tuple[str, ...]) -> list[str]:
    return [m for m in modules if m.split(".")[0] in names]


@pytest.mark.parametrize("argv", [["--help"], ["simulate", "--help"], ["atlas", "info", "--help"]])
def test_help_imports_no_numpy_and_prints_the_full_parsers_help(argv):
    got = _run(_cli(argv))
    assert got["code"] == 0
    assert _heavy(got["modules"], ("numpy", "numba", "scipy", "pyarrow", "matplotlib")) == []
    # the same text as the parser with every command's options (argv=None: all of them)
    want = _run(
        "from pitchbot.cli import build_parser\nimport argparse\np = build_parser()\n"
        f"argv = {argv[:-1]!r}\n"
        "for word in argv:\n"
        "    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))\n"
        "    p = sub.choices[word]\n"
        "result = {'stdout': p.format_help()}\n"
    )
    assert got["stdout"] == want["stdout"]
    if argv == ["simulate", "--help"]:
        assert "--weights-file" in got["stdout"] and "--out FILE" in got["stdout"]


def test_only_the_chosen_command_builds_its_options():
    from pitchbot.cli import Command, build_parser, chosen_command

    built = []

    def add(name):
        return lambda parser: (built.append(name), parser.add_argument("--x", type=int, default=1))

    cmds = [Command(n, n, add(n), lambda a: 0) for n in ("simulate", "atlas info", "atlas plot")]
    assert chosen_command(["atlas", "info", "--x", "2"], cmds) == "atlas info"
    assert chosen_command(["atlas", "--help"], cmds) is None
    assert chosen_command(["--help"], cmds) is None
    assert (
        build_parser(cmds, argv=["atlas", "info", "--x", "2"]).parse_args(["atlas", "info", "--x", "2"]).x
        == 2
    )
    assert built == ["atlas info"]
    build_parser(cmds)  # without argv: every command's options
    assert built == ["atlas info", "simulate", "atlas info", "atlas plot"]


def test_simulate_path_imports_no_scipy(tmp_path):
    weights = tmp_path / "w.csv"
    weights.write_text("w1,w2,w3,w4\n0.451,0.364,0.628,0.170\n0,0,0,0\n")
    out = tmp_path / "r.parquet"
    code = (
        _cli(["simulate", "--weights", "0.451", "0.364", "0.628", "0.170", "--json"], "one")
        + "first = result\n"
        + _cli(["simulate", "--weights-file", str(weights), "--json"], "lines")
        + "first.update(result)\n"
        + _cli(["simulate", "--weights-file", str(weights), "--out", str(out)], "none")
        + "first.update(result); result = first\n"
        "import numba.np.arraymath\nresult['have_blas'] = numba.np.arraymath._HAVE_BLAS\n"
    )
    got = _run(code)
    assert got["code"] == 0 and out.is_file()
    assert json.loads(got["one"])["release"]["v"] == pytest.approx(1.2394718577, abs=1e-9)
    assert len(got["lines"].splitlines()) == 2
    assert _heavy(got["modules"], ("scipy", "matplotlib", "sympy", "pandas")) == []
    assert "numba" in got["modules"] and got["have_blas"] is False  # the probe ran with scipy hidden
    # the library's first use of the engine too
    got = _run(
        "import pitchbot\nr = pitchbot.simulate([0.451, 0.364, 0.628, 0.170])\nresult = {'v': r.release.v}"
    )
    assert got["v"] == pytest.approx(1.2394718577, abs=1e-9)
    assert _heavy(got["modules"], ("scipy",)) == []


def test_scipy_and_blas_work_after_numba_loaded_without_scipy():
    """Hiding scipy is only for numba's start-up: scipy imports afterwards, and jitted np.dot compiles."""
    got = _run(
        "from pitchbot.startup import load_numba_without_scipy\nload_numba_without_scipy()\n"
        "before = [m for m in sys.modules if m.startswith('scipy')]\n"
        "import numpy as np, numba, scipy.linalg\n"
        "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
        "a = np.arange(6.0).reshape(2, 3)\n"
        "det = float(scipy.linalg.det(np.eye(2)))\n"
        "result = {'before': before, 'dot': dot(a, a.T).tolist(), 'det': det}\n"
    )
    assert got["before"] == []
    assert got["dot"] == [[5.0, 14.0], [14.0, 50.0]] and got["det"] == 1.0
