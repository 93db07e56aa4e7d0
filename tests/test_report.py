"""Tests of ``pitchbot reproduce`` (pitchbot.report): files, numbers, resuming, the page in a real browser.

The quick report is made once per test session (shared across xdist workers via a
lock file) by running the real command in a subprocess; the pipeline's own logic
(markers, resume, atomic replacement) is also tested with tiny fake stages.
"""

from __future__ import annotations

import csv
import fcntl
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pitchbot.outputs import file_sha256, read_manifest, write_manifest
from pitchbot.params import ParameterError
from pitchbot.report import ReportConfig, partial_dir_for, reproduce
from pitchbot.report.pipeline import MARKER_DIR, _check_out, _move_into_place, strip_times
from pitchbot.report.stages import Stage

ROOT = Path(__file__).resolve().parents[1]


def _run_cli(args: list[str], **kw) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "pitchbot", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=kw.pop("cwd", None),
        timeout=kw.pop("timeout", 600),
        **kw,
    )


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory) -> Path:
    """``pitchbot reproduce --quick`` run once for the whole session (all xdist workers)."""
    base = tmp_path_factory.getbasetemp()
    # under xdist every worker has its own basetemp inside one per-session folder: share that
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    out = shared / "quick-report"
    with open(shared / "quick-report.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (out / "report.json").is_file():
            proc = _run_cli(["reproduce", "--quick", "--out", str(out)])
            assert proc.returncode == 0, proc.stderr[-3000:]
            (shared / "quick-report.stdout").write_text(proc.stdout)
            (shared / "quick-report.stderr").write_text(proc.stderr)
    return out


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# ----------------------------------------------------------------------------- the folder
@pytest.mark.slow
def test_report_folder_has_every_part(quick_report: Path) -> None:
    out = quick_report
    for name in (
        "report.html",
        "report.json",
        "numbers.json",
        "params/horizontal.toml",
        "params/vertical.toml",
        "derivation/derivation.tex",
        "derivation/derivation.txt",
        "animation/base-throw.gif",
        "atlases/horizontal.parquet",
        "atlases/vertical.parquet",
    ):
        assert (out / name).is_file(), name
        assert (out / name).stat().st_size > 0, name
    # every main figure as PNG and SVG
    for stem in (
        "fig07-search-horizontal",
        "fig20-search-vertical",
        "fig08-two-variable",
        "fig09-independent",
        "fig17-19-one-variable",
        "fig22-v1",
        "fig23-v2",
        "base-throw",
        "eq-finger-link",
        "eq-fingertip",
        "eq-stopper",
        "eq-finger-link-sliding",
        "eq-fingertip-sliding",
        "eq-stopper-sliding",
        "eq-appendix-a",
    ):
        png, svg = out / "figures" / f"{stem}.png", out / "figures" / f"{stem}.svg"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", stem
        assert b"<svg" in svg.read_bytes()[:2000], stem
    # no working folder or markers left behind
    assert not partial_dir_for(out).exists()
    assert not (out / MARKER_DIR).exists()
    manifest = json.loads((out / "report.json").read_text())
    assert manifest["version"] and manifest["settings"]["quick"] is True and manifest["settings"]["seed"] == 0
    assert set(manifest["stage_time_s"]) == {
        "derivation",
        "search-horizontal",
        "search-vertical",
        "two-variable",
        "three-variable",
        "friction",
        "calibration",
        "beyond",
        "vertical-throws",
        "animation",
        "comparison",
    }
    for f in manifest["files"]:
        assert (out / f).is_file(), f


@pytest.mark.slow
def test_report_beyond_the_paper_quick_variant(quick_report: Path) -> None:
    """--quick: throws 1-6 with the richer family under the paper base throw's peak torque, no walk."""
    rows = _csv(quick_report / "tables" / "beyond_throws.csv")
    assert [r["throw"] for r in rows] == ["base", "1", "2", "3", "4", "5", "6"]
    base = rows[0]
    assert base["status"] == "ok" and base["verified"] == "True"
    page = (quick_report / "report.html").read_text()
    assert "Beyond the paper" in page


@pytest.mark.slow
def test_report_says_what_friction_changes(quick_report: Path) -> None:
    """The planned throws re-simulated at mu = 0.5, 1, 2, inf; the ranges at mu = 1 without slip."""
    rows = _csv(quick_report / "tables" / "friction_changes.csv")
    assert {r["mu"] for r in rows} == {"0.5", "1.0", "2.0", "inf"}
    names = {r["throw"] for r in rows}
    assert {"base", "A", "E"} <= names
    for r in rows:
        if r["mu"] == "inf":
            assert float(r["slide_time_ms"]) == 0.0 and float(r["dissipated_mJ"]) == 0.0
            assert float(r["dv"]) == 0.0
    ranges = _csv(quick_report / "tables" / "friction_ranges_no_slip.csv")
    assert {r["variable"] for r in ranges} == {"v", "direction_deg", "omega_deg_s"}
    assert "What friction changes" in (quick_report / "report.html").read_text()


@pytest.mark.slow
def test_report_has_the_calibration_candidates_table(quick_report: Path) -> None:
    """"Calibrating the unknowns": the stored calibrate --paper table, its CSV and figure."""
    from pitchbot.calibrate.paper import stored_run

    rows = _csv(quick_report / "tables" / "calibration_candidates.csv")
    assert len(rows) == len(stored_run()["candidates"])
    wanted = {"L", "torque_gain", "base", "v width", "d width", "A-D tip", "E link", "v-omega r"}
    assert wanted <= set(rows[0])
    html = (quick_report / "report.html").read_text()
    assert "Calibrating the unknowns" in html and "calibrate --paper" in html
    assert (quick_report / "figures" / "calibration-candidates.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_tables_and_exports(quick_report: Path) -> None:
    out = quick_report
    t2 = _csv(out / "tables" / "table2_simulation.csv")
    assert [r["throw"] for r in t2] == ["A", "B", "C", "D", "E"]
    t3 = _csv(out / "tables" / "table3_simulation.csv")
    assert [r["throw"] for r in t3] == ["base", "1", "2", "3", "4", "5", "6"]
    for r in t2:  # A-E: v and d_b set, reached within 1 mm/s and 0.01 deg with --quick
        assert abs(float(r["v_m_s"]) - float(r["target_v_m_s"])) < 1e-3
        assert abs(float(r["direction_deg"]) - float(r["target_direction_deg"])) < 0.05
        assert r["target_omega_deg_s"] == ""  # spin free
    ranges = {r["variable"]: r for r in _csv(out / "tables" / "independent_ranges.csv")}
    assert set(ranges) == {"v", "direction_deg", "omega_deg_s"}
    assert 0 < float(ranges["v"]["width"]) < 0.26
    assert 0 < float(ranges["direction_deg"]["width"]) < 9.8
    # every planned throw has its 1 kHz command; it matches the table's weights
    for r in t2 + t3:
        d = out / "throws" / f"throw-{r['throw']}"
        rows = _csv(d / "torque.csv")
        assert len(rows) == 1001 and float(rows[1]["time_s"]) == pytest.approx(0.001)
        plan = json.loads((d / "plan.json").read_text())
        assert plan["control_rate_hz"] == 1000.0
        np.testing.assert_allclose(
            plan["weights"], [float(r[f"w{k}"]) for k in range(1, 5)], rtol=0, atol=1e-12
        )
    for name in ("V1", "V2"):
        assert (out / "throws" / name / "torque.csv").is_file()
    params = {r["name"]: r for r in _csv(out / "tables" / "parameters.csv")}
    assert params["m1"]["in_paper"] == "True" and params["L"]["in_paper"] == "False"
    assert "not in the paper" in params["torque_gain"]["source"]
    cmp = _csv(out / "tables" / "comparison_with_paper.csv")
    quantities = " ".join(r["quantity"] for r in cmp)
    for needle in ("base point: v", "range of v", "range of d_b", "v and omega"):
        assert needle in quantities


@pytest.mark.slow
def test_numbers_agree_with_a_fresh_simulation(quick_report: Path) -> None:
    from pitchbot import simulate

    numbers = json.loads((quick_report / "numbers.json").read_text())
    st = numbers["stages"]
    base = next(t for t in st["three-variable"]["throws"] if t["name"] == "base")
    r = simulate(base["weights"])
    assert r.release is not None
    np.testing.assert_allclose(
        [r.release.v, r.release.direction_deg, r.release.omega_deg_s], base["achieved"], rtol=0, atol=1e-9
    )
    # the paper: v and omega strongly correlated over the search (Fig. 7 (d))
    assert st["search-horizontal"]["info"]["correlations"]["v-w"] > 0.8
    assert st["search-horizontal"]["info"]["n_throws"] == 6 * 11**3
    # no run times in numbers.json
    assert "time_s" not in json.dumps(st)
    # Appendix A: both models second-order nonholonomic
    assert all(a["nonzero"] and a["matches_expected"] for a in st["derivation"]["appendix_a"])
    # the animation shows the modes up to the flight
    assert st["animation"]["modes_shown"][-1] == "flight"


@pytest.mark.slow
def test_animation_is_a_moving_gif(quick_report: Path) -> None:
    from PIL import Image

    with Image.open(quick_report / "animation" / "base-throw.gif") as im:
        assert im.format == "GIF"
        n = im.n_frames
        assert n > 20
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=int)
        im.seek(n // 2)
        middle = np.asarray(im.convert("RGB"), dtype=int)
    assert np.abs(first - middle).sum() > 1000  # the link and disk moved


@pytest.mark.slow
def test_animation_mp4_is_h264_with_the_gifs_frames(quick_report: Path) -> None:
    import subprocess as sp

    from imageio_ffmpeg import get_ffmpeg_exe
    from PIL import Image

    st = json.loads((quick_report / "numbers.json").read_text())["stages"]["animation"]
    mp4 = quick_report / st["mp4"]
    assert mp4.stat().st_size > 5_000
    probe = sp.run([get_ffmpeg_exe(), "-i", str(mp4)], capture_output=True, text=True).stderr
    assert "Video: h264" in probe and "yuv420p" in probe
    with Image.open(quick_report / st["gif"]) as im:
        assert im.n_frames == st["frames"]  # the caption's count is the GIF's
    text = (quick_report / "report.html").read_text(encoding="utf-8")
    assert f"{st['frames']} frames at" in text and st["mp4"] in text


@pytest.mark.slow
def test_throws_are_reported_by_the_best_planner_and_the_summary_covers_1_to_6(quick_report: Path) -> None:
    st = json.loads((quick_report / "numbers.json").read_text())["stages"]
    for stage in ("two-variable", "three-variable"):
        for t in st[stage]["throws"]:
            o = t["other"]
            # never shown as a failure when the other planner reached the target
            assert not (t["status"] != "ok" and o["status"] == "ok" and o["verified"]), t["name"]
            assert set(t["mode_durations_s"]) == {"stopper", "finger-link", "fingertip"}
            if t["t_release"] is not None:
                assert sum(t["mode_durations_s"].values()) == pytest.approx(t["t_release"], abs=1e-9)
    quantities = " ".join(r["quantity"] for r in st["comparison"]["numbers"])
    for k in "123456":
        assert f"throw {k} (" in quantities
    tip = st["three-variable"]["fingertip_phase"]
    assert tip["n"] > 0 and 0 <= tip["median_s"] <= tip["max_s"]
    text = (quick_report / "report.html").read_text(encoding="utf-8")
    assert "<b>Reproduced:</b>" in text and "<b>Not reproduced:</b>" in text
    assert "Time in each contact mode" in text and "@media print" in text


@pytest.mark.slow
def test_html_is_self_contained(quick_report: Path) -> None:
    text = (quick_report / "report.html").read_text(encoding="utf-8")
    srcs = re.findall(r'<img[^>]*\ssrc="([^"]*)"', text)
    assert len(srcs) >= 20
    assert all(s.startswith("data:image/") for s in srcs)
    assert "data:image/gif;base64," in text
    assert not re.search(r'(src|href)="(https?:)?//', text)  # nothing from the network
    assert "<script" not in text
    for needle in (
        "Appendix A",
        "Fig. 7",
        "Fig. 20",
        "Table 2",
        "Table 3",
        "Figs. 22-23",
        "0.26",
        "9.8",
        "868.4",
        "not in the paper",
        "numbers.json",
        "pitchbot 0.",
    ):
        assert needle in text, needle


# ----------------------------------------------------------------------------- the browser
def _chromium() -> tuple[str, str] | None:
    browser = shutil.which("chromium") or (
        "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None
    )
    driver = shutil.which("chromedriver") or (
        "/usr/bin/chromedriver" if Path("/usr/bin/chromedriver").exists() else None
    )
    return (browser, driver) if browser and driver else None


def _chrome(tmp_path: Path, width: int = 1280):
    """A headless Chromium driven by selenium (skips, or fails in CI, when not installed)."""
    found = _chromium()
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("chromium and chromedriver must be installed in CI (.ci/run installs them)")
        pytest.skip("chromium/chromedriver not installed (apt-get install chromium chromium-driver)")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        if os.environ.get("CI"):
            raise
        pytest.skip("selenium not installed (pip install -e '.[test]')")

    browser, driver_path = found
    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for a in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        f"--window-size={width},1400",
    ):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(driver_path), options=opts)


@pytest.mark.slow
def test_report_in_headless_chromium(quick_report: Path, tmp_path: Path) -> None:
    drv = _chrome(tmp_path)
    try:
        drv.set_page_load_timeout(120)
        drv.get((quick_report / "report.html").resolve().as_uri())
        for _ in range(100):  # wait until every image has decoded
            if drv.execute_script("return Array.from(document.images).every(i => i.complete)"):
                break
            time.sleep(0.1)
        images = drv.execute_script(
            "return Array.from(document.images).map(i => [i.id, i.getAttribute('data-file'), i.complete, "
            "i.naturalWidth, i.naturalHeight])"
        )
        assert len(images) >= 20
        broken = [img for img in images if not (img[2] and img[3] > 0 and img[4] > 0)]
        assert not broken, broken
        anim = drv.execute_script(
            "const a = document.getElementById('base-throw-animation');"
            "return a && [a.complete, a.naturalWidth, a.currentSrc.slice(0, 22)]"
        )
        assert anim and anim[0] and anim[1] > 100 and anim[2] == "data:image/gif;base64,"
        title = drv.title
        assert "pitchbot" in title
        log = drv.get_log("browser")
        errors = [e for e in log if e.get("level") in ("SEVERE", "ERROR")]
        assert not errors, errors
        shot = tmp_path / "report-screenshot.png"
        assert drv.save_screenshot(str(shot))
        assert shot.stat().st_size > 10_000
        keep = os.environ.get("PITCHBOT_SCREENSHOT")
        if keep:
            shutil.copy(shot, keep)
    finally:
        drv.quit()


_TABLES_JS = """
return Array.from(document.querySelectorAll('table')).map(t => {
  const box = t.parentElement;
  const cols = t.rows.length ? t.rows[0].cells.length : 0;
  const last = t.rows.length ? t.rows[0].cells[cols - 1].getBoundingClientRect() : null;
  return {caption: (t.caption ? t.caption.textContent : t.rows[0].textContent).slice(0, 60),
          width: t.getBoundingClientRect().width, box: box.clientWidth,
          scroll: box.scrollWidth, right: last ? last.right : 0,
          main: document.querySelector('main').getBoundingClientRect().right};
});
"""


def _cut_tables(drv) -> list[dict]:
    """Tables wider than their container, scrolling inside it, or with a column past the page."""
    rows = drv.execute_script(_TABLES_JS)
    assert len(rows) >= 10
    return [r for r in rows if max(r["width"], r["scroll"]) > r["box"] + 1 or r["right"] > r["main"] + 1]


@pytest.mark.slow
def test_report_tables_fit_at_1280_px_and_in_print(quick_report: Path, tmp_path: Path) -> None:
    import base64

    drv = _chrome(tmp_path, width=1280)
    try:
        drv.set_page_load_timeout(120)
        drv.get((quick_report / "report.html").resolve().as_uri())
        assert drv.execute_script("return window.innerWidth") <= 1280
        cut = _cut_tables(drv)
        assert not cut, cut
        # the opening summary in words comes before the first table
        order = drv.execute_script(
            "const s = document.querySelector('.summary'), t = document.querySelector('table');"
            "return s && (s.compareDocumentPosition(t) & Node.DOCUMENT_POSITION_FOLLOWING) > 0"
        )
        assert order
        # print: the page's @media print rule at the width of an A4 page inside 1.4 cm margins
        drv.execute_cdp_cmd("Emulation.setEmulatedMedia", {"media": "print"})
        drv.execute_cdp_cmd(
            "Emulation.setDeviceMetricsOverride",
            {"width": 688, "height": 1000, "deviceScaleFactor": 1, "mobile": False},
        )
        cut = _cut_tables(drv)
        assert not cut, cut
        drv.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})
        pdf = base64.b64decode(drv.print_page())
        assert pdf[:5] == b"%PDF-" and pdf.count(b"/Type /Page") + pdf.count(b"/Type/Page") > 3
        (tmp_path / "report.pdf").write_bytes(pdf)
        keep = os.environ.get("PITCHBOT_REPORT_PDF")
        if keep:
            shutil.copy(tmp_path / "report.pdf", keep)
    finally:
        drv.quit()


# ----------------------------------------------------------------------------- interrupted, rerun
@pytest.mark.slow
def test_killed_run_resumes_and_gives_the_same_numbers(quick_report: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    work = partial_dir_for(out)
    marker = work / MARKER_DIR / "derivation.json"
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.Popen(
        [sys.executable, "-m", "pitchbot", "reproduce", "--quick", "--quiet", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    try:
        deadline = time.monotonic() + 900  # generous: a cold derivation took 164 s at load 18
        while not marker.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert marker.exists(), "the first stage never finished"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert not out.exists()  # nothing half-written where the report goes
    assert work.is_dir()
    done = _run_cli(["reproduce", "--quick", "--out", str(out)])
    assert done.returncode == 0, done.stderr[-3000:]
    assert "resuming" not in done.stderr  # status lines only when stderr is a terminal
    manifest = json.loads((out / "report.json").read_text())
    assert manifest["resumed"] is True and manifest["stage_reused"]["derivation"] is True
    assert manifest["stage_reused"]["animation"] is False
    assert not work.exists()
    # the same seed gives the same numbers (the other stages ran again in a new process)
    a = json.loads((quick_report / "numbers.json").read_text())
    b = json.loads((out / "numbers.json").read_text())
    assert a == b


# ----------------------------------------------------------------------------- the pipeline, fast
def _fake_stages(calls: list[str], fail_at: str | None = None) -> list[Stage]:
    def make(name: str):
        def run(cfg, work, prev):
            calls.append(name)
            if name == fail_at:
                raise KeyboardInterrupt
            (work / f"{name}.txt").write_text(name)
            return {"value": len(prev), "time_s": 1.0, "seed": cfg.seed}

        return Stage(name, f"stage {name}", run)

    return [make(n) for n in ("one", "two", "three")]


@pytest.fixture
def no_html(monkeypatch):
    import pitchbot.report.html as html

    monkeypatch.setattr(
        html, "write_html", lambda path, cfg, records, manifest: path.write_text("<html></html>")
    )


def test_pipeline_resumes_after_an_interrupt(tmp_path: Path, no_html) -> None:
    out = tmp_path / "rep"
    calls: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, ReportConfig(quick=True), progress=None, stages=_fake_stages(calls, fail_at="two"))
    assert calls == ["one", "two"]
    work = partial_dir_for(out)
    assert (work / MARKER_DIR / "one.json").is_file() and not (work / MARKER_DIR / "two.json").exists()
    assert not out.exists()
    calls.clear()
    seen = []
    m = reproduce(
        out,
        ReportConfig(quick=True),
        progress=None,
        stages=_fake_stages(calls),
        on_stage=lambda rec: seen.append((rec.name, rec.reused)),
    )
    assert calls == ["two", "three"]  # "one" was reused
    assert seen == [("one", True), ("two", False), ("three", False)]
    assert m["resumed"] is True
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["one.txt", "two.txt", "three.txt", "numbers.json", "report.json", "report.html", "params",
         ".pitchbot-manifest.json"]
    )  # fmt: skip
    numbers = json.loads((out / "numbers.json").read_text())
    assert numbers["stages"]["three"] == {"value": 2, "seed": 0}  # run times stripped


def test_pipeline_discards_a_partial_of_other_settings(tmp_path: Path, no_html) -> None:
    out = tmp_path / "rep"
    calls: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, ReportConfig(quick=True, seed=1), progress=None, stages=_fake_stages(calls, "three"))
    calls.clear()
    reproduce(out, ReportConfig(quick=True, seed=2), progress=None, stages=_fake_stages(calls))
    assert calls == ["one", "two", "three"]  # nothing reused: the seed changed
    assert json.loads((out / "numbers.json").read_text())["stages"]["one"]["seed"] == 2


def test_existing_report_is_replaced_whole(tmp_path: Path, no_html) -> None:
    out = tmp_path / "rep"
    calls: list[str] = []
    reproduce(out, ReportConfig(quick=True), progress=None, stages=_fake_stages(calls))
    listed = read_manifest(out)
    assert listed is not None and {"one.txt", "report.json", "report.html", "numbers.json"} <= set(listed)
    assert all(listed[f] == file_sha256(out / f) for f in listed)
    (out / "two.txt").unlink()  # a listed file that is gone is fine
    calls.clear()
    reproduce(out, ReportConfig(quick=True, seed=3), progress=None, stages=_fake_stages(calls))
    assert calls == ["one", "two", "three"]
    assert (out / "two.txt").read_text() == "two"
    assert json.loads((out / "report.json").read_text())["settings"]["seed"] == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no .old-*, no .partial, no lock file
    # a file of the old report changed by hand is the user's now: refused, named, kept
    (out / "one.txt").write_text("edited by hand")
    with pytest.raises(ParameterError, match=r"changed: 'one.txt'; allowed"):
        reproduce(out, ReportConfig(quick=True, seed=4), progress=None, stages=_fake_stages(calls))
    assert (out / "one.txt").read_text() == "edited by hand"


def test_report_with_a_foreign_file_is_refused_untouched(tmp_path: Path, no_html) -> None:
    out = tmp_path / "rep"
    calls: list[str] = []
    reproduce(out, ReportConfig(quick=True), progress=None, stages=_fake_stages(calls))
    (out / "notes.txt").write_text("mine")
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    calls.clear()
    with pytest.raises(ParameterError, match="notes.txt") as err:
        reproduce(out, ReportConfig(quick=True, seed=3), progress=None, stages=_fake_stages(calls))
    assert calls == []  # refused before any work
    assert "one.txt" not in str(err.value)  # names only the files that are not ours
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_folder_with_a_stray_report_json_survives_reproduce(tmp_path: Path) -> None:
    """A folder of one's own holding a report.json (from anything) is not a pitchbot report."""
    mine = tmp_path / "mine"
    (mine / "sub").mkdir(parents=True)
    files = {
        mine / "report.json": b'{"format": "pitchbot-report", "files": ["report.json"]}',
        mine / "thesis.tex": b"\\section{mine}",
        mine / "sub" / "data.csv": b"1,2\n",
    }
    for p, data in files.items():
        p.write_bytes(data)
    proc = _run_cli(["reproduce", "--quick", "--out", str(mine)])
    assert proc.returncode == 2 and proc.stdout == ""
    line = proc.stderr.strip()
    assert proc.stderr.count("\n") == 1 and len(line) <= 200
    assert "not a pitchbot report" in line and "thesis.tex" in line
    assert sorted(p for p in mine.rglob("*") if p.is_file()) == sorted(files)
    assert all(p.read_bytes() == data for p, data in files.items())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]  # no partial, no lock left behind


def test_report_of_an_earlier_pitchbot_without_manifest_is_replaced(tmp_path: Path, no_html) -> None:
    out = tmp_path / "rep"
    reproduce(out, ReportConfig(quick=True), progress=None, stages=_fake_stages([]))
    (out / ".pitchbot-manifest.json").unlink()  # as an earlier pitchbot wrote it: report.json lists all
    reproduce(out, ReportConfig(quick=True, seed=6), progress=None, stages=_fake_stages([]))
    assert json.loads((out / "report.json").read_text())["settings"]["seed"] == 6
    # ... but not with a file its report.json does not list
    (out / ".pitchbot-manifest.json").unlink()
    (out / "mine.txt").write_text("mine")
    with pytest.raises(ParameterError, match="not a pitchbot report"):
        reproduce(out, ReportConfig(quick=True, seed=7), progress=None, stages=_fake_stages([]))
    assert (out / "mine.txt").read_text() == "mine" and not (out / ".pitchbot-manifest.json").exists()


def test_foreign_file_added_during_the_run_stops_the_move(tmp_path: Path, no_html) -> None:
    out = tmp_path / "rep"
    reproduce(out, ReportConfig(quick=True), progress=None, stages=_fake_stages([]))
    stages = _fake_stages([])
    first = stages[0].run

    def sneak(cfg, work, prev):
        (out / "late.txt").write_text("written by the user while the report ran")
        return first(cfg, work, prev)

    stages[0] = Stage(stages[0].name, stages[0].title, sneak)
    with pytest.raises(ParameterError, match="late.txt"):
        reproduce(out, ReportConfig(quick=True, seed=5), progress=None, stages=stages)
    assert (out / "late.txt").is_file()
    assert json.loads((out / "report.json").read_text())["settings"]["seed"] == 0  # the old report stays
    (out / "late.txt").unlink()
    calls: list[str] = []
    reproduce(out, ReportConfig(quick=True, seed=5), progress=None, stages=_fake_stages(calls))
    assert calls == []  # every stage of the stopped run is reused
    assert json.loads((out / "report.json").read_text())["settings"]["seed"] == 5


def test_move_into_place_keeps_old_until_new_is_in(tmp_path: Path) -> None:
    out, work = tmp_path / "r", tmp_path / "r.partial"
    out.mkdir()
    (out / "old").write_text("old")
    write_manifest(out)
    work.mkdir()
    (work / "new").write_text("new")
    _move_into_place(work, out)
    assert sorted(p.name for p in out.iterdir()) == [".pitchbot-manifest.json", "new"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_out_must_be_a_report_or_new(tmp_path: Path) -> None:
    other = tmp_path / "docs"
    other.mkdir()
    (other / "thesis.tex").write_text("mine")
    with pytest.raises(ParameterError, match="not a pitchbot report"):
        _check_out(other)
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ParameterError, match="is a file"):
        _check_out(f)
    _check_out(tmp_path / "new")  # fine
    proc = _run_cli(["reproduce", "--quick", "--out", str(other)])
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "not a pitchbot report" in proc.stderr
    assert (other / "thesis.tex").read_text() == "mine"


def test_bad_settings_are_one_line_errors(tmp_path: Path) -> None:
    proc = _run_cli(["reproduce", "--seed", "-1", "--out", str(tmp_path / "rep")])
    assert proc.returncode == 2 and "--seed" in proc.stderr
    proc = _run_cli(["reproduce", "--set", "L=-1", "--out", str(tmp_path / "rep")])
    assert proc.returncode == 2 and "L" in proc.stderr and "Traceback" not in proc.stderr
    with pytest.raises(ParameterError):
        ReportConfig(method="newton")


def test_strip_times() -> None:
    d = {"a": 1, "time_s": 2.0, "b": [{"elapsed_s": 1, "c": 3}], "date": "x"}
    assert strip_times(d) == {"a": 1, "b": [{"c": 3}]}


def test_help_lists_reproduce() -> None:
    proc = _run_cli(["reproduce", "--help"])
    assert proc.returncode == 0
    for opt in ("--out", "--quick", "--config", "--set", "--seed"):
        assert opt in proc.stdout


# ----------------------------------------------------------------------------- animation frames
def test_throw_frames_follow_the_throw() -> None:
    import math

    from pitchbot import simulate
    from pitchbot.hybrid import Mode
    from pitchbot.report.frames import throw_frames

    r = simulate([0.451, 0.364, 0.628, 0.170], trajectory=True)
    rel = r.release
    fr = throw_frames(r, frame_dt=0.01, flight_time=0.1)
    assert np.all(np.diff(fr.t) > 0)
    assert fr.t[0] < rel.t < fr.t[-1] and fr.t[-1] == pytest.approx(rel.t + 0.1, abs=0.01)
    after = fr.t >= rel.t
    assert np.all(fr.mode[after] == int(Mode.FLIGHT)) and np.all(fr.mode[~after] != int(Mode.FLIGHT))
    s = fr.t[after] - rel.t
    np.testing.assert_allclose(fr.ball_x[after], rel.position[0] + rel.velocity[0] * s, atol=1e-12)
    # the marker turns clockwise at omega after release
    rate = np.diff(fr.ball_angle[after]) / np.diff(fr.t[after])
    np.testing.assert_allclose(rate, -math.radians(rel.omega_deg_s), rtol=1e-9)
    # before release the disk is where the engine put it (linear interpolation of its steps)
    tr = r.trajectory
    i = int(np.argmin(np.abs(fr.t - 0.4)))
    assert fr.ball_x[i] == pytest.approx(np.interp(fr.t[i], tr.t, tr.ball_x))
    # the link keeps turning after the recorded trajectory ends (free link under the command)
    assert np.all(np.diff(fr.theta[fr.t > tr.t[-1]]) > 0)


def test_correlation_words() -> None:
    from pitchbot.report.compare import correlation_word

    assert [correlation_word(x) for x in (0.95, -0.6, 0.3, 0.1, None, float("nan"))] == [
        "strong",
        "moderate",
        "weak",
        "none",
        "n/a",
        "n/a",
    ]


# ----------------------------------------------------------------------------- the derivation cache
def test_derivation_stage_is_cached_by_its_sources(tmp_path: Path, monkeypatch) -> None:
    """A cold cache derives and keeps the stage's files; a warm one copies them, derives nothing;
    a damaged entry derives again; another key (a changed source) is another entry."""
    from pitchbot.report import stages

    monkeypatch.setenv("PITCHBOT_CACHE", str(tmp_path / "cache"))
    calls: list[Path] = []

    def fake_derive(work: Path) -> dict:
        calls.append(work)
        (work / "derivation").mkdir(parents=True, exist_ok=True)
        (work / "derivation" / "derivation.tex").write_text(f"tex {len(calls)}")
        (work / "tables").mkdir(parents=True, exist_ok=True)
        for name in ("paper_equation_checks.csv", "appendix_a.csv"):
            (work / "tables" / name).write_text(f"{name} {len(calls)}")
        (work / "figures").mkdir(parents=True, exist_ok=True)
        (work / "figures" / "eq-stopper.png").write_bytes(b"png %d" % len(calls))
        return {"blocks": [{"key": "stopper", "n": len(calls)}], "text": "t"}

    monkeypatch.setattr(stages, "_derive_stage", fake_derive)
    a = stages.stage_derivation(None, tmp_path / "a", {})
    assert len(calls) == 1 and a["blocks"][0]["n"] == 1
    entry = stages._derivation_cache_dir()
    assert (entry / "result.json").is_file() and not list(entry.parent.glob(".derivation-*tmp*"))
    b = stages.stage_derivation(None, tmp_path / "b", {})
    assert len(calls) == 1 and b == a  # a hit: nothing derived, the same numbers
    for rel in ("derivation/derivation.tex", "tables/appendix_a.csv", "figures/eq-stopper.png"):
        assert (tmp_path / "b" / rel).read_bytes() == (tmp_path / "a" / rel).read_bytes()
    (entry / "tables" / "appendix_a.csv").unlink()  # damaged: derive again
    c = stages.stage_derivation(None, tmp_path / "c", {})
    assert len(calls) == 2 and c["blocks"][0]["n"] == 2
    assert (entry / "tables" / "appendix_a.csv").read_text() == "appendix_a.csv 2"  # stored again
    monkeypatch.setenv("PITCHBOT_NO_DERIVATION_CACHE", "1")
    stages.stage_derivation(None, tmp_path / "d", {})
    assert len(calls) == 3
    key = stages.derivation_cache_key()
    monkeypatch.setattr(stages, "_DERIVATION_SOURCES", stages._DERIVATION_SOURCES[:-1])
    assert stages.derivation_cache_key() != key and len(key) == 16


@pytest.mark.slow
def test_cached_derivation_is_the_derived_one(quick_report: Path, tmp_path: Path) -> None:
    """The session's quick report filled the cache; the stage copied from it gives the files and
    numbers of the report (which derived on a cold cache, or copied the same entry)."""
    from pitchbot.report.stages import _derivation_cache_dir, stage_derivation

    assert (_derivation_cache_dir() / "result.json").is_file()
    result = json.loads(json.dumps(stage_derivation(None, tmp_path, {})))
    numbers = json.loads((quick_report / "numbers.json").read_text())["stages"]["derivation"]
    assert result == numbers
    for p in [*(quick_report / "derivation").iterdir(), *(quick_report / "figures").glob("eq-*")]:
        rel = p.relative_to(quick_report)
        assert (tmp_path / rel).read_bytes() == p.read_bytes(), rel


# ----------------------------------------------------------------------------- the worker beside the stages
def _aside_stage(cfg, work, prev) -> dict:
    """A background stage (module level: it is pickled to the worker)."""
    (work / "aside.txt").write_text("aside")
    return {"pid": os.getpid(), "before": sorted(prev)}


def _label_figure(label: str):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 1))
    fig.text(0.1, 0.5, label)
    return fig


def _drawing_stage(cfg, work, prev) -> dict:
    from pitchbot.report.background import draw

    (work / "figures").mkdir(exist_ok=True)
    draw(_label_figure, ("drawn",), [work / "figures" / "f.png", work / "figures" / "f.svg"], dpi=50)
    return {"n": len(prev)}


def test_pipeline_draws_and_runs_background_stages_in_a_worker(tmp_path: Path, no_html) -> None:
    """Figures drawn by the worker, a background stage run there, the numbers and files the same
    as everything in one process; the stage order of the report is kept."""
    stages = [
        Stage("one", "drawing", _drawing_stage),
        Stage("aside", "aside", _aside_stage, background=True),
        Stage("two", "after", _drawing_stage),
    ]
    m1 = reproduce(tmp_path / "a", ReportConfig(quick=True), progress=None, stages=stages)
    m2 = reproduce(tmp_path / "b", ReportConfig(quick=True), progress=None, stages=stages, background=False)
    a = json.loads((tmp_path / "a" / "numbers.json").read_text())["stages"]
    b = json.loads((tmp_path / "b" / "numbers.json").read_text())["stages"]
    assert list(m1["stage_time_s"]) == ["one", "aside", "two"] == list(m2["stage_time_s"])
    assert a["aside"]["pid"] != os.getpid() and b["aside"]["pid"] == os.getpid()
    assert a["aside"]["before"] == ["one"] and a["two"] == b["two"] == {"n": 1}
    for name in ("figures/f.png", "aside.txt"):  # (an SVG holds its date: not compared)
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert b"drawn" in (tmp_path / "a" / "figures" / "f.svg").read_bytes()
    assert m1["background_busy_s"] > 0 and m2["background_busy_s"] == 0


def _failing_figure(label: str):
    raise RuntimeError(f"cannot draw {label}")


def _failing_drawing_stage(cfg, work, prev) -> dict:
    from pitchbot.report.background import draw

    draw(_failing_figure, ("x",), [work / "x.png"])
    return {}


def test_pipeline_a_failed_drawing_fails_the_run_and_keeps_no_marker(tmp_path: Path, no_html) -> None:
    out = tmp_path / "rep"
    stages = [Stage("one", "drawing", _drawing_stage), Stage("bad", "bad", _failing_drawing_stage)]
    with pytest.raises(RuntimeError, match="cannot draw x"):
        reproduce(out, ReportConfig(quick=True), progress=None, stages=stages)
    markers = partial_dir_for(out) / MARKER_DIR
    assert (markers / "one.json").is_file() and not (markers / "bad.json").exists()
    assert not out.exists()


def test_background_worker_ends_when_its_parent_is_killed(tmp_path: Path) -> None:
    """A SIGKILLed reproduce must not leave its spawned worker waiting for ever."""
    script = (
        "import os, sys, time\n"
        "from pitchbot.report.background import Background\n"
        "bg = Background()\n"
        "print(bg.submit(os.getpid).result()[0], flush=True)\n"
        "time.sleep(600)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        worker = int(proc.stdout.readline())
        os.kill(worker, 0)  # the worker is alive while its parent is
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    def gone() -> bool:  # a zombie waiting for its new parent to reap it counts as gone
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return True
        status = Path(f"/proc/{worker}/status")
        return status.exists() and "\nState:\tZ" in status.read_text()

    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if gone():
            break
        time.sleep(0.1)
    else:
        os.kill(worker, signal.SIGKILL)
        raise AssertionError(f"worker {worker} outlived its killed parent by 30 s")
