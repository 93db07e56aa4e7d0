"""Never lose a user's file: atomic outputs, pitchbot-made folders, paths checked before the work."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from pitchbot.cli import main
from pitchbot.outputs import (
    MANIFEST,
    check_output_folder,
    foreign_files,
    output_file,
    output_folder,
    read_manifest,
    remove_manifest_files,
    replace_folder,
    write_manifest,
)
from pitchbot.params import ParameterError

BASE = ["0.451", "0.364", "0.628", "0.170"]


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _one_error_line(capsys, argv: list[str]) -> str:
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2, (argv, err)
    assert out == "" and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert len(lines[0]) <= 200, lines[0]
    return lines[0]


# ----------------------------------------------------------------------------- the library
def test_output_file_replaces_only_when_complete(tmp_path: Path) -> None:
    target = tmp_path / "table.csv"
    target.write_text("old")
    with pytest.raises(RuntimeError), output_file(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".csv" and tmp != target
        tmp.write_text("half")
        raise RuntimeError("crash while writing")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]  # no temporary left
    with pytest.raises(KeyboardInterrupt), output_file(tmp_path / "new.png") as tmp:
        tmp.write_bytes(b"x")
        raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]
    with output_file(target) as tmp:
        tmp.write_text("new")
    assert target.read_text() == "new"


def test_manifest_lists_every_file_with_its_hash(tmp_path: Path) -> None:
    d = tmp_path / "out"
    (d / "sub").mkdir(parents=True)
    (d / "a.txt").write_text("a")
    (d / "sub" / "b.txt").write_text("b")
    files = write_manifest(d)
    assert set(files) == {"a.txt", "sub/b.txt"} and read_manifest(d) == files
    assert foreign_files(d) == []
    (d / "sub" / "b.txt").write_text("changed")
    (d / "mine.txt").write_text("mine")
    assert foreign_files(d) == ["mine.txt", "sub/b.txt"]
    assert foreign_files(tmp_path) is None  # no manifest: not pitchbot's at all
    (d / MANIFEST).write_text('{"files": {}}')  # not our format
    assert read_manifest(d) is None


def test_a_link_in_a_pitchbot_folder_is_foreign_and_never_followed(tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "precious.txt").write_text("mine")
    d = tmp_path / "out"
    d.mkdir()
    (d / "a.txt").write_text("a")
    write_manifest(d)
    (d / "link").symlink_to(elsewhere, target_is_directory=True)
    assert foreign_files(d) == ["link"]
    with pytest.raises(ParameterError, match="'link'"):
        check_output_folder(d)
    assert remove_manifest_files(d) == ["link"]
    assert (elsewhere / "precious.txt").read_text() == "mine" and (d / "link").is_symlink()


def test_remove_manifest_files_keeps_everything_else(tmp_path: Path) -> None:
    d = tmp_path / "out"
    (d / "sub").mkdir(parents=True)
    (d / "a.txt").write_text("a")
    (d / "sub" / "b.txt").write_text("b")
    write_manifest(d)
    (d / "sub" / "late.txt").write_text("the user's")
    (d / "a.txt").write_text("edited")
    assert remove_manifest_files(d) == ["a.txt", "sub/late.txt"]
    assert _tree(d) == {"a.txt": b"edited", "sub/late.txt": b"the user's"}
    write_manifest(d)
    assert remove_manifest_files(d) == [] and not d.exists()


def test_output_folder_new_empty_or_ours_and_nothing_left_on_failure(tmp_path: Path) -> None:
    out = tmp_path / "exp"
    with pytest.raises(RuntimeError), output_folder(out, "--export") as tmp:
        (tmp / "torque.csv").write_text("t")
        raise RuntimeError("export failed")
    assert list(tmp_path.iterdir()) == []  # neither exp/ nor a temporary folder
    with pytest.raises(KeyboardInterrupt), output_folder(tmp_path / "a" / "b" / "exp") as tmp:
        assert tmp.parent == tmp_path / "a" / "b"
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []  # the parents it made are gone again
    with output_folder(out, "--export") as tmp:
        (tmp / "torque.csv").write_text("1")
        (tmp / "old-only.txt").write_text("x")
    assert set(_tree(out)) == {"torque.csv", "old-only.txt", MANIFEST}
    with output_folder(out, "--export") as tmp:  # ours: replaced whole
        (tmp / "torque.csv").write_text("2")
    assert set(_tree(out)) == {"torque.csv", MANIFEST} and (out / "torque.csv").read_text() == "2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp"]
    empty = tmp_path / "empty"
    empty.mkdir()
    with output_folder(empty) as tmp:
        (tmp / "f").write_text("f")
    assert (empty / "f").read_text() == "f"


def test_output_folder_refuses_a_users_folder(tmp_path: Path) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.json").write_text("{}")
    (mine / "thesis.tex").write_text("mine")
    before = _tree(mine)
    for path in (mine, tmp_path / "f.txt"):
        if path.name == "f.txt":
            path.write_text("a file")
        with pytest.raises(ParameterError) as err:
            with output_folder(path, "--plot-dir"):
                raise AssertionError("must not be reached")
        msg = str(err.value)
        assert "--plot-dir" in msg and "allowed" in msg
    assert "thesis.tex" in _message(mine) and "report.json" in _message(mine)
    assert _tree(mine) == before
    for bad in ("", ".", ".."):
        with pytest.raises(ParameterError, match="allowed"):
            check_output_folder(bad, "--out")
    with pytest.raises(ParameterError, match="is a file, not a folder"):
        check_output_folder(tmp_path / "f.txt" / "sub", "--out")


def _message(path: Path) -> str:
    try:
        check_output_folder(path, "--out")
    except ParameterError as exc:
        return str(exc)
    raise AssertionError("not refused")


def test_replace_folder_keeps_a_file_that_appeared_after_the_check(tmp_path: Path, capsys) -> None:
    final, new = tmp_path / "out", tmp_path / "new"
    final.mkdir()
    (final / "a").write_text("old")
    write_manifest(final)
    new.mkdir()
    (new / "a").write_text("new")
    # a file appears between the last check and the rename: simulated by checking, then adding
    check_output_folder(final)
    (final / "late.txt").write_text("the user's")
    with pytest.raises(ParameterError, match="late.txt"):
        replace_folder(new, final)  # checks again before moving anything
    assert (final / "late.txt").read_text() == "the user's" and (final / "a").read_text() == "old"
    (final / "late.txt").unlink()
    replace_folder(new, final)
    assert _tree(final) == {"a": b"new"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# ----------------------------------------------------------------------------- the commands
def test_render_out_only_to_a_new_file_or_our_folder(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "keep.txt").write_text("mine")
    small = ["--scale", "800", "--size", "160x120", "--flight", "0.02", "--pre", "0.01", "--fps", "120"]
    for out in ("", ".", "..", "./"):
        line = _one_error_line(capsys, ["render", ",".join(BASE), "--out", out, *small])
        assert "--out" in line and "allowed" in line
    line = _one_error_line(capsys, ["render", ",".join(BASE), "--out", str(tmp_path), *small])
    assert "keep.txt" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]  # no frames, no .json sidecar
    # a description beside the video that is not an earlier render's is not replaced
    (tmp_path / "clip.avi.json").write_text('{"mine": 1}')
    line = _one_error_line(capsys, ["render", ",".join(BASE), "--out", "clip.avi", *small])
    assert "clip.avi.json" in line
    (tmp_path / "clip.avi.json").unlink()
    # an existing video that is not an earlier render is not replaced either
    (tmp_path / "holiday.avi").write_bytes(b"my own video")
    line = _one_error_line(capsys, ["render", ",".join(BASE), "--out", "holiday.avi", *small])
    assert "holiday.avi" in line and "earlier render" in line
    assert (tmp_path / "holiday.avi").read_bytes() == b"my own video"
    (tmp_path / "holiday.avi").unlink()
    # a new folder: frames, manifest, description beside; rendering again replaces it
    assert main(["render", ",".join(BASE), "--out", "frames", *small]) == 0
    capsys.readouterr()
    first = _tree(tmp_path / "frames")
    assert MANIFEST in first and any(name.endswith(".png") for name in first)
    assert json.loads((tmp_path / "frames.json").read_text())["render"]["video"] == "frames"
    assert main(["render", ",".join(BASE), "--out", "frames", *small, "--seed", "1"]) == 0
    capsys.readouterr()
    second = _tree(tmp_path / "frames")
    n = json.loads((tmp_path / "frames.json").read_text())["render"]["n_frames"]
    assert MANIFEST in second and sum(name.endswith(".png") for name in second) == n == len(second) - 1
    assert second != first  # replaced whole (another seed: other noise)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames", "frames.json", "keep.txt"]


@pytest.mark.parametrize("out", ["r.avi", "frames"])
def test_interrupted_or_failed_render_leaves_nothing(tmp_path: Path, monkeypatch, out: str) -> None:
    import pitchbot.measure.video as video
    from pitchbot.measure import RenderOptions, render_throw, simulate_for_render

    result = simulate_for_render([float(w) for w in BASE], __import__("pitchbot").RobotParams())
    opt = RenderOptions(fps=120.0, scale=800.0, size=(160, 120), flight=0.03, pre=0.01)
    real_write = video.VideoOut.write
    for error in (KeyboardInterrupt, OSError):

        def failing_write(self, gray, error=error):
            real_write(self, gray)
            if self.count >= 3:
                raise error("disk full" if error is OSError else "")

        monkeypatch.setattr(video.VideoOut, "write", failing_write)
        with pytest.raises(error):
            render_throw(result, tmp_path / out, opt)
        assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(video.VideoOut, "write", real_write)
    info = render_throw(result, tmp_path / out, opt)
    assert info.path == str(tmp_path / out) and (tmp_path / f"{out}.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([out, f"{out}.json"])
    # an earlier render is replaced; a failure while replacing it leaves the earlier one whole
    before = {p.name: (p.read_bytes() if p.is_file() else sorted(x.name for x in p.iterdir()))
              for p in tmp_path.iterdir()}  # fmt: skip
    monkeypatch.setattr(video.VideoOut, "write", failing_write)
    with pytest.raises(OSError):
        render_throw(result, tmp_path / out, opt)
    after = {p.name: (p.read_bytes() if p.is_file() else sorted(x.name for x in p.iterdir()))
             for p in tmp_path.iterdir()}  # fmt: skip
    assert after == before
    monkeypatch.setattr(video.VideoOut, "write", real_write)
    render_throw(result, tmp_path / out, RenderOptions(fps=100.0, scale=800.0, size=(160, 120), flight=0.03))
    assert json.loads((tmp_path / f"{out}.json").read_text())["render"]["fps"] == 100.0


def test_plan_export_bad_rate_and_bad_paths_refused_before_the_work(tmp_path: Path, capsys, monkeypatch):
    import pitchbot.cli.goal as goal_cli
    import pitchbot.cli.plan as plan_cli

    def no_work(*_a, **_k):
        raise AssertionError("the work started before the output paths were checked")

    monkeypatch.setattr(plan_cli, "_load_seeds", no_work)
    monkeypatch.setattr(goal_cli, "_atlas", no_work)
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    target = ["--v", "1.23", "--direction", "195", "--omega", "868.4"]
    line = _one_error_line(capsys, ["plan", *target, "--rate", "inf", "--export", str(tmp_path / "exp")])
    assert "--rate" in line
    cases = [
        (["plan", *target, "--export", str(a_file / "exp")], "--export"),
        (["plan", *target, "--export", str(a_file)], "--export"),
        (["study", "independent", "--plot-dir", str(a_file / "figs")], "--plot-dir"),
        (["study", "two-variable", "--plot-dir", str(a_file)], "--plot-dir"),
        (["study", "vertical", "--out", str(a_file / "v")], "--out"),
        (["plan-goal", "--goal", "-0.7", "-0.1", "--plot", str(a_file / "v.png")], "--plot"),
        (["plan-goal", "--goal", "-0.7", "-0.1", "--export", str(a_file / "v")], "--export"),
    ]
    for argv, option in cases:
        line = _one_error_line(capsys, argv)
        assert option in line and "a-file" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]  # no empty exp/ or figs/


def test_study_plot_dir_refuses_a_folder_of_ones_own(tmp_path: Path, capsys, monkeypatch) -> None:
    import pitchbot.cli.plan as plan_cli

    monkeypatch.setattr(plan_cli, "_load_seeds", lambda *a, **k: pytest.fail("work started"))
    figs = tmp_path / "figs"
    figs.mkdir()
    (figs / "fig9-independent.png").write_bytes(b"my own figure")
    line = _one_error_line(capsys, ["study", "independent", "--plot-dir", str(figs)])
    assert "fig9-independent.png" in line and "--plot-dir" in line
    assert (figs / "fig9-independent.png").read_bytes() == b"my own figure"


def test_simulate_plot_failure_leaves_no_file(tmp_path: Path, capsys, monkeypatch) -> None:
    import matplotlib.figure

    def broken_savefig(self, fname, **kwargs):
        Path(fname).write_bytes(b"half a png")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", broken_savefig)
    line = _one_error_line(capsys, ["simulate", "--weights", *BASE, "--plot", str(tmp_path / "t.png")])
    assert "--plot" in line and "No space left" in line
    assert list(tmp_path.iterdir()) == []


def test_compare_csv_is_written_whole(tmp_path: Path, capsys, monkeypatch) -> None:
    import csv as csv_module

    sim = tmp_path / "sim.json"
    assert main(["simulate", "--weights", *BASE, "--json"]) == 0
    sim.write_text(capsys.readouterr().out)
    meas = tmp_path / "meas.json"
    meas.write_text(json.dumps({"v": 1.2, "direction_deg": 195.0, "omega_deg_s": 860.0}))
    table = tmp_path / "t2.csv"
    table.write_text("the old table")
    real_writer = csv_module.writer

    class Broken:
        def __init__(self, fh):
            self.w = real_writer(fh)
            self.n = 0

        def writerow(self, row):
            self.n += 1
            if self.n > 1:
                raise OSError(5, "Input/output error")
            self.w.writerow(row)

    monkeypatch.setattr(csv_module, "writer", Broken)
    _one_error_line(capsys, ["compare", str(sim), str(meas), "--csv", str(table)])
    assert table.read_text() == "the old table"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["meas.json", "sim.json", "t2.csv"]
    monkeypatch.setattr(csv_module, "writer", real_writer)
    assert main(["compare", str(sim), str(meas), "--csv", str(table)]) == 0
    assert table.read_text().startswith("throw") or "," in table.read_text()


def test_search_fresh_never_removes_a_folder_that_is_not_its_parts(tmp_path: Path, capsys) -> None:
    out = tmp_path / "a.parquet"
    parts = tmp_path / "a.parquet.parts"
    parts.mkdir()
    (parts / "mine.txt").write_text("mine")
    line = _one_error_line(
        capsys, ["search", "--grid", "0:1:1,-1:1:2*3", "--out", str(out), "--fresh", "--quiet"]
    )
    assert "a.parquet.parts" in line and "allowed" in line
    assert (parts / "mine.txt").read_text() == "mine" and not out.exists()


def test_atomic_writes_use_hidden_names_beside_the_target(tmp_path: Path) -> None:
    seen: list[str] = []
    with output_file(tmp_path / "x.svg") as tmp:
        seen.append(tmp.name)
        tmp.write_text("<svg/>")
    assert seen[0].startswith(".x.tmp-") and seen[0].endswith(f"{os.getpid()}.svg")


def test_ctrl_c_between_the_renames_puts_the_old_folder_back(tmp_path: Path, monkeypatch) -> None:
    import pitchbot.outputs as outputs

    final, new = tmp_path / "out", tmp_path / "new"
    final.mkdir()
    (final / "a").write_text("old")
    write_manifest(final)
    new.mkdir()
    (new / "a").write_text("new")
    real_rename = os.rename
    calls = []

    def rename(src, dst):
        calls.append((Path(src).name, Path(dst).name))
        if Path(src) == new:
            raise KeyboardInterrupt
        real_rename(src, dst)

    monkeypatch.setattr(outputs.os, "rename", rename)
    with pytest.raises(KeyboardInterrupt):
        replace_folder(new, final)
    assert (final / "a").read_text() == "old" and (new / "a").read_text() == "new"
    assert len(calls) == 3  # old away, new in (interrupted), old back
