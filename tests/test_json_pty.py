"""Every ``--json`` command prints one JSON document on stdout, even with progress on a terminal.

Each command runs in a subprocess with stderr on a pseudo-terminal 80 columns
wide (so rich believes a person is watching and draws its bars) and stdout on a
pipe, with an empty atlas cache (``PITCHBOT_CACHE`` pointing at a new folder),
so that the first command that plans in each plane builds its atlas, with its
progress bar, in the same run (the studies after it reuse that atlas and show
their own bars).  stdout must parse as exactly one JSON document; where a bar is
expected, the terminal must have received it (so the test really exercised the
progress path).
"""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import struct
import subprocess
import sys
import termios
import threading
from pathlib import Path

import pytest

BASE_W = ["0.451", "0.364", "0.628", "0.170"]


def run_pty(args: list[str], cache: Path, cwd: Path, columns: int = 80) -> tuple[int, str, str]:
    """Run ``python -m pitchbot ARGS`` with stderr on a pty: (exit code, stdout, what the pty got)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    env = dict(os.environ, MPLBACKEND="Agg", PITCHBOT_CACHE=str(cache), COLUMNS=str(columns))
    env.pop("NO_COLOR", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "pitchbot", *args],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=slave,
        env=env,
        cwd=cwd,
    )
    os.close(slave)
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # the child closed its end
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        out, _ = proc.communicate(timeout=600)
    finally:
        reader.join(10)
        os.close(master)
    return proc.returncode, out.decode("utf-8"), b"".join(chunks).decode("utf-8", "replace")


def one_document(stdout: str) -> object:
    """The single JSON document on stdout (fails on anything before, after or between)."""
    doc, end = json.JSONDecoder().raw_decode(stdout.lstrip())
    assert stdout.lstrip()[end:].strip() == "", "more than one JSON document on stdout"
    return doc


@pytest.fixture
def empty_cache(tmp_path: Path) -> Path:
    cache = tmp_path / "cache"
    cache.mkdir()
    return cache


def test_pty_helper_gives_a_terminal_on_stderr_only() -> None:
    # the helper itself: a child sees a terminal on stderr, a pipe on stdout
    code = "import sys; print(sys.stdout.isatty(), sys.stderr.isatty())"
    master, slave = pty.openpty()
    proc = subprocess.run([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    os.close(master)
    assert proc.stdout.split() == ["False", "True"]


def test_simulate_json(tmp_path: Path, empty_cache: Path) -> None:
    code, out, _ = run_pty(["simulate", "--weights", *BASE_W, "--json"], empty_cache, tmp_path)
    assert code == 0
    assert one_document(out)["status"] == "released-fingertip"


def test_simulate_batch_json_lines(tmp_path: Path, empty_cache: Path) -> None:
    (tmp_path / "w.csv").write_text("w1,w2,w3,w4\n" + ",".join(BASE_W) + "\n0.5,0,0,0\n")
    code, out, _ = run_pty(["simulate", "--weights-file", "w.csv", "--json"], empty_cache, tmp_path)
    assert code == 0
    lines = out.splitlines()
    assert len(lines) == 2 and all(isinstance(json.loads(line), dict) for line in lines)


@pytest.mark.slow
def test_plan_and_the_studies_json_with_empty_cache(tmp_path: Path, empty_cache: Path) -> None:
    # plan runs first, with the empty cache: it builds the atlas with its bar on the terminal;
    # the studies then run on that cache, each with its own progress bar
    args = ["plan", "--v", "1.23", "--direction", "195.0", "--omega", "868.4", "--json"]
    code, out, tty = run_pty(args, empty_cache, tmp_path)
    assert code == 0, tty[-2000:]
    assert one_document(out)["status"] == "ok"
    assert "search" in tty and "building the atlas cache" in tty  # the bar went to the terminal
    # fitted to 80 columns: no drawn line of the bar is wider
    plain = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", tty)
    widths = [len(seg) for line in plain.split("\n") for seg in line.split("\r") if "search" in seg]
    assert widths and max(widths) <= 80

    code, out, tty = run_pty(["study", "two-variable", "--seeds", "2", "--json"], empty_cache, tmp_path)
    doc = one_document(out)
    assert code in (0, 1), tty[-2000:]
    assert doc["study"] == "two-variable" and len(doc["throws"]) == 5
    assert "study two-variable" in tty  # its own progress bar

    args = ["study", "independent", "--no-ranges", "--seeds", "2", "--json"]
    code, out, tty = run_pty(args, empty_cache, tmp_path)
    doc = one_document(out)
    assert code in (0, 1), tty[-2000:]
    assert doc["study"] == "independent" and len(doc["throws"]) == 7
    assert "study independent" in tty


@pytest.mark.slow
def test_plan_goal_and_study_vertical_json_with_empty_cache(tmp_path: Path, empty_cache: Path) -> None:
    args = ["plan-goal", "--goal", "-0.70", "-0.10", "--seeds", "2", "--iterations", "5", "--json"]
    code, out, tty = run_pty(args, empty_cache, tmp_path)
    doc = one_document(out)
    assert code in (0, 1), tty[-2000:]
    assert doc["status"] in ("ok", "unreachable") and "goal" in doc
    assert "search" in tty  # the atlas was built, its bar on the terminal

    args = ["study", "vertical", "--seeds", "2", "--iterations", "5", "--verify", "none", "--json"]
    code, out, tty = run_pty(args, empty_cache, tmp_path)
    doc = one_document(out)
    assert code in (0, 1), tty[-2000:]
    assert set(doc["throws"]) == {"V1", "V2"}
    assert "study vertical" in tty


def test_atlas_info_json(tmp_path: Path, empty_cache: Path) -> None:
    code, _, tty = run_pty(
        ["search", "--grid", "0:1:0.5,-1:1:1*3", "--out", "a.parquet"], empty_cache, tmp_path
    )
    assert code == 0, tty[-2000:]
    code, out, _ = run_pty(["atlas", "info", "a.parquet", "--json"], empty_cache, tmp_path)
    assert code == 0
    assert one_document(out)["n_throws"] == 3 * 27


@pytest.mark.slow
def test_render_measure_compare_json(tmp_path: Path, empty_cache: Path) -> None:
    code, out, tty = run_pty(["simulate", "--weights", *BASE_W, "--json"], empty_cache, tmp_path)
    (tmp_path / "sim.json").write_text(out)
    render = ["render", "sim.json", "--out", "frames", "--fps", "240", "--scale", "1000", "--size", "480x320",
              "--flight", "0.15", "--pre", "0.04", "--json"]  # fmt: skip
    code, out, tty = run_pty(render, empty_cache, tmp_path)
    assert code == 0, tty[-2000:]
    info = one_document(out)
    origin = [str(x) for x in info["render"]["calibration"]["origin_px"]]
    measure = ["measure", "frames", "--fps", "240", "--scale", "1000", "--origin", *origin, "--json"]
    code, out, tty = run_pty(measure, empty_cache, tmp_path)
    assert code == 0, tty[-2000:]
    assert "measure" in tty  # the frame bar went to the terminal
    m = one_document(out)
    assert m["v"] == pytest.approx(1.2395, rel=1e-2)
    (tmp_path / "meas.json").write_text(out)
    code, out, tty = run_pty(["compare", "sim.json", "meas.json", "--json"], empty_cache, tmp_path)
    assert code == 0, tty[-2000:]
    one_document(out)
