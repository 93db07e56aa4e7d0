"""The search CLI: `search`, `atlas info`, `plot atlas`, bad input, and a killed-and-resumed search."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from pitchbot.cli import main
from pitchbot.search.atlas import load_atlas
from pitchbot.search.grids import SampleSpec, make_search_spec, parse_spec
from pitchbot.search.run import parts_dir_for, run_search
from pitchbot.simulate import EngineOptions

SMALL = "0:1:0.25,-1:1:0.5*3"  # 625 throws


def same_tables(p1, p2) -> bool:
    t1, t2 = pq.read_table(p1), pq.read_table(p2)
    if t1.schema.remove_metadata() != t2.schema.remove_metadata():
        return False
    for n in t1.column_names:
        a, b = t1.column(n).to_numpy(), t2.column(n).to_numpy()
        if not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
            return False
    return True


@pytest.fixture(scope="module")
def atlas_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "small.parquet"
    assert main(["search", "--grid", SMALL, "--out", str(out), "--quiet", "--chunk-size", "200"]) == 0
    return out


def test_search_and_info(atlas_file, capsys):
    assert atlas_file.exists() and not parts_dir_for(atlas_file).exists()
    assert main(["atlas", "info", str(atlas_file), "--json", "--near", "1.23,195,868.4"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["n_throws"] == 625
    assert sum(info["status_counts"].values()) == 625
    assert set(info["correlations"]) == {"v-d", "w-d", "v-w"}
    assert info["correlations"]["v-w"] > 0.9  # the paper's finding: v and omega strongly correlated
    assert len(info["nearest"]["throws"]) == 5
    assert info["nearest"]["throws"][0]["J"] < 10
    assert main(["atlas", "info", str(atlas_file)]) == 0
    text = capsys.readouterr().out
    assert "correlations" in text and "v-omega" in text and "released-fingertip" in text


def test_plot_atlas(atlas_file, tmp_path, capsys):
    fig = tmp_path / "fig7.png"
    assert main(["plot", "atlas", str(atlas_file), "--out", str(fig)]) == 0
    assert fig.stat().st_size > 10_000
    from PIL import Image

    with Image.open(fig) as im:
        assert im.size[0] > 800 and im.size[1] > 600


def _err(capsys, argv) -> str:
    code = main(argv)
    cap = capsys.readouterr()
    assert code == 2, cap
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1, cap.err
    assert "Traceback" not in cap.err
    return lines[0]


def test_other_torque_family_and_sampling(tmp_path, capsys):
    six = tmp_path / "six.parquet"
    family = [
        "--set",
        "rbf_centers=0.2,0.3,0.4,0.5,0.6,0.7",
        "--set",
        "rbf_widths=0.08,0.08,0.08,0.08,0.08,0.08",
    ]
    assert main(["search", "--grid", "0:1:0.5,-1:1:1*5", "--out", str(six), "--quiet", *family]) == 0
    atlas = load_atlas(six)
    assert atlas.weights.shape == (3 * 3**5, 6)
    assert atlas.meta["torque_family"]["n_weights"] == 6
    assert atlas.meta["params"]["rbf_centers"] == [0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    # the default robot has 4 weights: the 6-weight atlas was made with other parameters
    assert "rbf_centers" in _err(capsys, ["atlas", "info", str(six), "--set", "L=0.165"])
    capsys.readouterr()
    rnd = tmp_path / "rnd.parquet"
    argv = ["search", "--grid", "0:1,-1:1*3", "--samples", "300", "--sampler", "random", "--seed", "5"]
    assert main([*argv, "--out", str(rnd), "--quiet", "--chunk-size", "128"]) == 0
    a = load_atlas(rnd)
    assert len(a) == 300 and a.meta["spec"]["first"]["sampler"] == "random"
    assert a.meta["spec"]["first"]["seed"] == 5
    W = SampleSpec(parse_spec("0:1,-1:1*3", sampling=True), 300, "random", 5).points(0, 300)
    assert np.array_equal(a.weights, W)


def test_out_that_is_not_an_atlas_is_not_overwritten(tmp_path, capsys):
    keep = tmp_path / "notes.txt"
    keep.write_text("precious")
    assert "not a pitchbot atlas" in _err(capsys, ["search", "--grid", SMALL, "--out", str(keep)])
    assert keep.read_text() == "precious"


@pytest.mark.parametrize(
    ("grid", "words"),
    [
        ("0:1:0.1,-1:1:x*3", "not a number"),
        ("1:0:0.1,-1:1:0.1*3", "empty range"),
        ("0:1:0,-1:1:0.1*3", "zero step"),
        ("0:1:0.1*3", "torque family has 4"),
        ("0:1:0.1,-1:1*3", "no step"),
    ],
)
def test_bad_grids(capsys, tmp_path, grid, words):
    out = tmp_path / "a.parquet"
    assert words in _err(capsys, ["search", "--grid", grid, "--out", str(out), "--quiet"])
    assert not out.exists() and not parts_dir_for(out).exists()


def test_bad_paths_and_files(capsys, tmp_path, atlas_file):
    assert "does not exist" in _err(
        capsys, ["search", "--grid", SMALL, "--out", str(tmp_path / "no/a.parquet")]
    )
    junk = tmp_path / "junk.parquet"
    junk.write_text("not parquet")
    assert "not an atlas" in _err(capsys, ["atlas", "info", str(junk)])
    assert "not an atlas" in _err(capsys, ["plot", "atlas", str(junk), "--out", str(tmp_path / "f.png")])
    msg = _err(capsys, ["atlas", "info", str(atlas_file), "--set", "L=0.17"])
    assert "L = 0.165, not 0.17" in msg
    assert "vertical" in _err(capsys, ["plot", "atlas", str(atlas_file), "--plane", "vertical", "--out",
                                       str(tmp_path / "f.png")])  # fmt: skip
    assert "extension" in _err(capsys, ["plot", "atlas", str(atlas_file), "--out", str(tmp_path / "f.xyz")])
    assert not (tmp_path / "f.png").exists()
    assert "--refine-near" in _err(capsys, ["search", "--grid", "paper-fine", "--refine-near", "1,2", "--out",
                                            str(tmp_path / "b.parquet")])  # fmt: skip
    assert "samples" in _err(capsys, ["search", "--samples", "0", "--out", str(tmp_path / "c.parquet")])


_PACED = """
import sys, time

import pitchbot.search.run as search_run

advance = search_run._Progress.advance  # called once a chunk is written (or, on Dask, reported done)


def paced(self, n):
    advance(self, n)
    time.sleep({pause!r})


search_run._Progress.advance = paced
sys.argv = ["pitchbot", *{argv!r}]
from pitchbot.__main__ import run
sys.exit(run())
"""


def paced_command(argv: list[str], pause: float) -> list[str]:
    """``python -m pitchbot *argv`` that sleeps ``pause`` s after each chunk it finishes.

    The signal tests wait for a state (k chunks written) before they act; without a pace, a search
    whose chunks take milliseconds can finish between the poll that sees the state and the signal
    when the machine is loaded.  Paced, the search still runs for (chunks left) * pause seconds."""
    return [sys.executable, "-c", _PACED.format(pause=pause, argv=argv)]


def wait_for_parts(proc: subprocess.Popen, parts, n: int, deadline_s: float = 600.0) -> int:
    """Poll until ``parts`` holds at least ``n`` finished stage-0 chunks; returns their count.

    Fails (with the process's stderr) if the process ended first or the generous deadline passed."""
    deadline = time.monotonic() + deadline_s
    have = 0
    while proc.poll() is None and time.monotonic() < deadline:
        have = len(list(parts.glob("s0-*.parquet"))) if parts.exists() else 0
        if have >= n:
            return have
        time.sleep(0.01)
    alive = proc.poll() is None
    if alive:
        proc.kill()
    _, err = proc.communicate(timeout=60)
    state = "was still running" if alive else f"ended with exit {proc.returncode}"
    pytest.fail(f"{have} of {n} chunks after {deadline_s:.0f} s; the search {state}: {err[-2000:]}")


def _start_and_stop(cmd, env, parts, min_parts, sig):
    """Start ``cmd``, wait until ``parts`` holds ``min_parts`` finished chunks, send ``sig``."""
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wait_for_parts(proc, parts, min_parts)
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


@pytest.mark.slow
def test_killed_search_resumes_to_the_same_atlas(tmp_path):
    """Ctrl-C, then SIGKILL, a running `python -m pitchbot search`; rerun; compare with a clean run."""
    spec = "0:1:0.1,-1:1:0.2*3"  # 11 * 11^3 = 14,641 throws, 147 chunks of 100
    out = tmp_path / "killed.parquet"
    parts = parts_dir_for(out)
    argv = ["search", "--grid", spec, "--out", str(out), "--quiet", "--chunk-size", "100"]
    cmd = [sys.executable, "-m", "pitchbot", *argv]
    paced = paced_command(argv, 0.2)  # >= 25 s from any 3 chunks to the end: the signals find it running
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    # 1. Ctrl-C: exit code 130, a one-line note, the finished chunks kept
    code, err = _start_and_stop(paced, env, parts, 3, signal.SIGINT)
    assert code == 130, err
    assert "interrupted" in err and "resume" in err and "Traceback" not in err
    n_int = len(list(parts.glob("s0-*.parquet")))
    assert n_int >= 3 and not out.exists()
    # 2. resume, and SIGKILL it part-way: no clean-up at all
    code, _ = _start_and_stop(paced, env, parts, n_int + 3, signal.SIGKILL)
    assert code == -signal.SIGKILL
    n_kill = len(list(parts.glob("s0-*.parquet")))
    assert n_int + 3 <= n_kill < 147
    assert not out.exists()  # nothing looks complete
    # 3. resume again with the same command: it finishes
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert out.exists() and not parts.exists()
    # an uninterrupted run in-process, with another chunk size, gives the same table
    ref = tmp_path / "ref.parquet"
    run_search(make_search_spec(spec), out=ref, progress=False, chunk_size=5000,
               options=EngineOptions(recontact=False))  # the CLI's default: no re-contact check
    assert same_tables(out, ref)
    assert pq.read_metadata(out).num_rows == 14_641


@pytest.mark.slow
def test_two_processes_building_the_same_atlas_take_turns(tmp_path, atlas_file):
    out = tmp_path / "shared.parquet"
    cmd = [sys.executable, "-m", "pitchbot", "search", "--grid", SMALL, "--out", str(out), "--quiet",
           "--chunk-size", "50"]  # fmt: skip
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in "ab"]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    assert same_tables(out, atlas_file)
    assert not parts_dir_for(out).exists()
