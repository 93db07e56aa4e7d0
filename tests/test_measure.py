"""Measuring throws from video: calibration, fitting, render -> measure round trips, errors, compare."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pitchbot import RobotParams
from pitchbot.cli import main
from pitchbot.measure import (
    Calibration,
    MeasureOptions,
    RenderOptions,
    compare_throws,
    measure_video,
    render_throw,
    simulate_for_render,
)
from pitchbot.measure.fit import find_free_flight, fit_flight
from pitchbot.measure.render import render_scene
from pitchbot.params import ParameterError

BASE_W = [0.451, 0.364, 0.628, 0.170]


# ----------------------------------------------------------------------------- helpers
class LineScene:
    """A disk in free flight from t = 0 (straight line, constant CCW spin); the link points to -y.

    With the joint below the image (origin v0 = 460 px in a 320 px frame) the link is out of view.
    """

    def __init__(self, p0, vel, spin_ccw, angle0=0.3, params=None):
        self.params = params or RobotParams()
        self.t_rel = 0.0
        self.p0, self.vel, self.spin, self.angle0 = np.array(p0), np.array(vel), spin_ccw, angle0

    def pose(self, t):
        t = np.asarray(t, dtype=float)
        th = np.full_like(t, -math.pi / 2)  # link pointing to -y, out of the way
        x = self.p0[0] + self.vel[0] * t
        y = self.p0[1] + self.vel[1] * t
        return th, x, y, self.angle0 + self.spin * t


def _line_video(
    tmp_path: Path,
    vel,
    spin_ccw,
    name="line",
    n=40,
    fps=240.0,
    scale=1000.0,
    size=(420, 320),
    noise=2.0,
    blur=0.5,
    p0=(0.0, 0.0),
    origin=(210.0, 460.0),
    seed=1,
):
    scene = LineScene(p0, vel, spin_ccw)
    cal = Calibration(scale, *origin)
    opt = RenderOptions(fps=fps, scale=scale, noise=noise, blur=blur, size=size, seed=seed)
    out = tmp_path / name
    t = np.arange(n) / fps
    speed = float(np.hypot(*vel))
    render_scene(scene, out, t, cal, size, opt, speed, np.random.default_rng(seed))
    return out, cal


# ----------------------------------------------------------------------------- calibration
def test_calibration_round_trip_and_axes():
    cal = Calibration(2000.0, 640.0, 480.0)
    x, y = cal.to_world(np.array([640.0, 840.0, 640.0]), np.array([480.0, 480.0, 280.0]))
    np.testing.assert_allclose(x, [0.0, 0.1, 0.0])
    np.testing.assert_allclose(y, [0.0, 0.0, 0.1])  # rows grow toward world -y: up in the image is +y
    u, v = cal.to_pixel(x, y)
    np.testing.assert_allclose(u, [640.0, 840.0, 640.0])
    np.testing.assert_allclose(v, [480.0, 480.0, 280.0])


def test_two_point_calibration_recovers_scale_origin_rotation():
    truth = Calibration(1500.0, 300.0, 700.0, psi=math.radians(3.0))
    world = [(0.05, 0.02), (0.40, -0.10)]
    pix = [tuple(float(c) for c in truth.to_pixel(*w)) for w in world]
    cal = Calibration.from_two_points(pix, world)
    assert cal.scale == pytest.approx(1500.0, rel=1e-12)
    assert (cal.u0, cal.v0) == pytest.approx((300.0, 700.0), abs=1e-9)
    assert math.degrees(cal.psi) == pytest.approx(3.0, abs=1e-9)
    aligned = Calibration.from_two_points([(100, 800), (1100, 800)], [(0, 0), (0.5, 0)])
    assert aligned.scale == pytest.approx(2000.0)
    assert (aligned.u0, aligned.v0, aligned.psi) == pytest.approx((100.0, 800.0, 0.0))
    with pytest.raises(ParameterError, match="rotated by"):
        Calibration.from_two_points([(100, 800), (100, 100)], [(0, 0), (0.5, 0)])
    with pytest.raises(ParameterError, match="--scale"):
        Calibration(0.0)


# ----------------------------------------------------------------------------- fitting
def test_fit_flight_values_and_standard_errors():
    rng = np.random.default_rng(3)
    t = np.arange(60) / 240.0
    vx, vy, w = -1.2, -0.33, math.radians(-875.0)  # clockwise spin is a falling CCW angle
    sig = 2e-5
    n_rep = 300
    vs, ws = [], []
    for _ in range(n_rep):
        x = 0.1 + vx * t + rng.normal(0, sig, t.size)
        y = 0.2 + vy * t + rng.normal(0, sig, t.size)
        a = 1.0 + w * t + rng.normal(0, 1e-3, t.size)
        f = fit_flight(t, x, y, (a + math.pi) % (2 * math.pi) - math.pi)  # wrapped angles are unwrapped
        vs.append(f.v)
        ws.append(f.omega_deg_s)
    assert f.direction_deg == pytest.approx(math.degrees(math.atan2(vy, vx)) % 360, abs=0.01)
    assert np.mean(ws) == pytest.approx(875.0, rel=1e-4)
    # the reported standard errors match the scatter over repetitions (within 20 %)
    assert np.std(vs) == pytest.approx(f.v_se, rel=0.2)
    assert np.std(ws) == pytest.approx(f.omega_se_deg_s, rel=0.2)


def test_find_free_flight_stops_near_release():
    fps = 240.0
    t = np.arange(80) / fps
    t_rel = t[25] + 0.4 / fps
    # before release: circular motion about the joint (radius 0.2 m, 7 rad/s); after: the tangent line
    R, om = 0.2, 7.0
    ph = om * (t - t_rel)
    x = np.where(t < t_rel, R * np.cos(ph), R - 0 * t)
    y = np.where(t < t_rel, R * np.sin(ph), R * om * (t - t_rel))
    a = np.where(t < t_rel, ph, om * (t - t_rel))
    rng = np.random.default_rng(0)
    u = x * 2000 + rng.normal(0, 0.03, t.size)
    v = -y * 2000 + rng.normal(0, 0.03, t.size)
    first, last, why = find_free_flight(t, u, v, a, np.ones(t.size, bool), min_frames=10)
    assert why == "" and last == 79
    assert 22 <= first <= 26


# ----------------------------------------------------------------------------- render -> measure
def test_sign_conventions_on_known_motion(tmp_path):
    # up-right at 45 deg, spinning counter-clockwise: d_b = 45, omega (clockwise positive) < 0
    vel = (0.5 * math.cos(math.radians(45)), 0.5 * math.sin(math.radians(45)))
    out, cal = _line_video(tmp_path, vel, math.radians(600.0), p0=(-0.05, 0.25))
    m = measure_video(str(out), MeasureOptions(fps=240.0, calibration=cal))
    f = m.fit
    assert f.v == pytest.approx(0.5, rel=2e-3)
    assert f.direction_deg == pytest.approx(45.0, abs=0.1)
    assert f.omega_deg_s == pytest.approx(-600.0, rel=5e-3)
    assert (m.first, m.last) == (0, 39)
    assert (f.x0, f.y0) == pytest.approx((-0.05, 0.25), abs=5e-5)
    # down-left (225 deg) with clockwise spin
    vel = (-0.4 * math.cos(math.radians(45)), -0.4 * math.sin(math.radians(45)))
    out, cal = _line_video(tmp_path, vel, math.radians(-300.0), name="line2", p0=(0.04, 0.33))
    f = measure_video(str(out), MeasureOptions(fps=240.0, calibration=cal)).fit
    assert f.direction_deg == pytest.approx(225.0, abs=0.1)
    assert f.omega_deg_s == pytest.approx(300.0, rel=5e-3)


@pytest.fixture(scope="module")
def base_render(tmp_path_factory):
    """The default throw rendered small and short: 240 fps, 1000 px/m, noise, blur, lossless frames."""
    tmp = tmp_path_factory.mktemp("render")
    result = simulate_for_render(BASE_W, RobotParams())
    opt = RenderOptions(fps=240.0, scale=1000.0, noise=3.0, blur=0.6, size=(480, 320), flight=0.15, pre=0.04)
    info = render_throw(result, tmp / "base", opt)
    return info, result, tmp


def test_render_then_measure_within_tolerance(base_render):
    info, result, _ = base_render
    assert info.kind == "folder" and info.frames_in_flight >= 30
    m = measure_video(info.path, MeasureOptions(fps=240.0, calibration=info.calibration))
    rel = result.release
    f = m.fit
    assert abs(f.v - rel.v) / rel.v < 0.005
    assert abs(f.direction_deg - rel.direction_deg) < 0.2
    assert abs(f.omega_deg_s - rel.omega_deg_s) / rel.omega_deg_s < 0.01
    # the free flight starts within two frames of the simulated release
    assert abs(m.first - info.release_frame) <= 2.0
    assert (f.x0, f.y0) == pytest.approx(
        (
            rel.position[0] + rel.velocity[0] * (f.t_ref - (rel.t - info.t_first)),
            rel.position[1] + rel.velocity[1] * (f.t_ref - (rel.t - info.t_first)),
        ),
        abs=5e-4,
    )
    # the sidecar is a PREDICTED file
    side = json.loads(Path(info.path + ".json").read_text())
    assert side["release"]["v"] == pytest.approx(rel.v)
    assert side["render"]["calibration"]["scale_px_per_m"] == 1000.0


@pytest.mark.slow
def test_render_measure_second_throw_avi(tmp_path):
    # (a throw the link meets again after release would not be filmed as a clean flight: use a clean one)
    result = simulate_for_render([0.6, 0.2, 0.3, 0.1], RobotParams())
    opt = RenderOptions(
        fps=240.0, scale=1000.0, noise=2.0, blur=0.5, size=(480, 320), flight=0.15, pre=0.03, seed=5
    )
    info = render_throw(result, tmp_path / "t.avi", opt)
    assert info.kind == "video"
    m = measure_video(info.path, MeasureOptions(fps=240.0, calibration=info.calibration))
    rel = result.release
    assert abs(m.fit.v - rel.v) / rel.v < 0.01
    assert abs(m.fit.direction_deg - rel.direction_deg) < 0.5
    assert abs(m.fit.omega_deg_s - rel.omega_deg_s) / abs(rel.omega_deg_s) < 0.02


def test_measure_window_and_cli_json(base_render, capsys):
    info, result, tmp = base_render
    cal = info.calibration
    t0 = (math.ceil(info.release_frame) + 2) / 240.0
    code = main(
        [
            "measure",
            info.path,
            "--fps",
            "240",
            "--scale",
            "1000",
            "--origin",
            str(cal.u0),
            str(cal.v0),
            "--window",
            str(t0),
            "1.0",
            "--json",
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in (
        "v",
        "direction_deg",
        "omega_deg_s",
        "v_se",
        "direction_se_deg",
        "omega_se_deg_s",
        "frames_used",
        "residual_rms_px",
    ):
        assert key in out
    assert out["release_detected"] is False
    assert out["frames_used"][0] == math.ceil(info.release_frame) + 2
    assert out["v"] == pytest.approx(result.release.v, rel=5e-3)
    assert 0 < out["v_se"] < 1e-3 and 0 < out["omega_se_deg_s"] < 5
    # compare the render's sidecar with the measurement
    (tmp / "m.json").write_text(json.dumps(out))
    code = main(["compare", info.path + ".json", str(tmp / "m.json"), "--csv", str(tmp / "t2.csv")])
    assert code == 0
    text = (tmp / "t2.csv").read_text().splitlines()
    assert len(text) == 2 and text[0].startswith("throw,v_sim,v_exp")


def test_measure_plot(base_render, tmp_path):
    info, _, _ = base_render
    cal = info.calibration
    png = tmp_path / "track.png"
    code = main(
        [
            "measure",
            info.path,
            "--fps",
            "240",
            "--scale",
            "1000",
            "--origin",
            str(cal.u0),
            str(cal.v0),
            "--plot",
            str(png),
        ]
    )
    assert code == 0 and png.stat().st_size > 10_000


# ----------------------------------------------------------------------------- errors
def _run_error(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert "\n" not in err and "Traceback" not in err
    return err


def test_error_no_disk(tmp_path, capsys):
    import cv2

    folder = tmp_path / "empty"
    folder.mkdir()
    rng = np.random.default_rng(0)
    for k in range(12):
        img = np.clip(40 + rng.normal(0, 2, (240, 320)), 0, 255).astype(np.uint8)
        img[100:115, 20:200] = 100  # a link-like bar is not a disk
        cv2.imwrite(str(folder / f"f{k}.png"), img)
    err = _run_error(capsys, ["measure", str(folder), "--fps", "240", "--scale", "1000"])
    assert "no disk found" in err and "frames 0-11" in err


def test_error_disk_leaves_frame_too_early(tmp_path, capsys):
    # the disk starts near the right edge and leaves after a few frames
    out, cal = _line_video(tmp_path, (1.5, 0.0), 0.5, n=20, p0=(0.12, 0.30))
    err = _run_error(capsys, ["measure", str(out), "--fps", "240", "--scale", "1000"])
    assert "leaves the frame" in err and "at least 10" in err
    with pytest.raises(ParameterError, match=r"after \d+ free-flight frames"):
        measure_video(str(out), MeasureOptions(fps=240.0, calibration=cal))


def test_error_unreadable_file(tmp_path, capsys):
    bad = tmp_path / "broken.avi"
    bad.write_bytes(b"this is not a video" * 100)
    err = _run_error(capsys, ["measure", str(bad), "--fps", "240", "--scale", "2000"])
    assert "cannot read video" in err
    err = _run_error(capsys, ["measure", str(tmp_path / "missing.mp4"), "--fps", "240", "--scale", "2000"])
    assert "does not exist" in err


def test_error_wrong_frame_rate(tmp_path, capsys, base_render):
    info, _, _ = base_render
    err = _run_error(capsys, ["measure", info.path, "--fps", "0", "--scale", "1000"])
    assert "--fps" in err
    # 100x too fast a clock: an impossible speed
    err = _run_error(capsys, ["measure", info.path, "--fps", "24000", "--scale", "1000"])
    assert "measured speed" in err and "frame rate" in err
    # the file says 240 fps
    out, _ = _line_video(tmp_path, (0.5, 0.0), 3.0, name="clip.avi", n=24, p0=(-0.05, 0.30))
    err = _run_error(capsys, ["measure", str(out), "--fps", "120", "--scale", "1000"])
    assert "disagrees with the video file's 240 fps" in err
    assert main(["measure", str(out), "--fps", "120", "--scale", "1000", "--ignore-file-fps"]) == 0


# ----------------------------------------------------------------------------- compare
def _write(path: Path, obj) -> str:
    path.write_text(json.dumps(obj))
    return str(path)


def test_compare_numbers_and_csv(tmp_path, capsys):
    p1 = _write(
        tmp_path / "p1.json",
        {"status": "fingertip", "release": {"v": 1.25, "direction_deg": 195.0, "omega_deg_s": 800.0}},
    )
    m1 = _write(tmp_path / "m1.json", {"v": 1.20, "direction_deg": 197.0, "omega_deg_s": 840.0})
    p2 = _write(tmp_path / "p2.json", {"release": {"v": 1.0, "direction_deg": 359.0, "omega_deg_s": 500.0}})
    m2 = _write(tmp_path / "m2.json", {"v": 1.1, "direction_deg": 1.0, "omega_deg_s": 450.0})
    rows = compare_throws([p1, m1, p2, m2], labels=["A", "B"])
    assert rows[0].error_pct["v"] == pytest.approx(-4.0)
    assert rows[0].error_pct["direction_deg"] == pytest.approx(2.0 / 195.0 * 100)
    assert rows[0].error_pct["omega_deg_s"] == pytest.approx(5.0)
    assert rows[1].difference["direction_deg"] == pytest.approx(2.0)  # across 0/360
    assert rows[1].error_pct["v"] == pytest.approx(10.0)
    csv_path = tmp_path / "table.csv"
    assert main(["compare", p1, m1, p2, m2, "--labels", "A,B", "--csv", str(csv_path)]) == 0
    shown = capsys.readouterr().out
    assert "-4.00" in shown and "+10.00" in shown and "mean |err|" in shown
    import csv

    rows_csv = list(csv.DictReader(csv_path.open()))
    assert [r["throw"] for r in rows_csv] == ["A", "B"]
    assert float(rows_csv[0]["omega_err_pct"]) == pytest.approx(5.0)
    err = _run_error(capsys, ["compare", p1, m1, p2])
    assert "pairs" in err
    nr = _write(tmp_path / "nr.json", {"status": "no_release", "release": None})
    err = _run_error(capsys, ["compare", nr, m1])
    assert "does not release" in err


# ----------------------------------------------------------------------------- render CLI
def test_render_cli(tmp_path, capsys):
    out = tmp_path / "clip"
    argv = [
        "render",
        ",".join(map(str, BASE_W)),
        "--out",
        str(out),
        "--scale",
        "800",
        "--size",
        "320x240",
        "--flight",
        "0.03",
        "--pre",
        "0.01",
        "--noise",
        "1",
        "--blur",
        "0.3",
        "--json",
    ]
    assert main(argv) == 0
    info = json.loads(capsys.readouterr().out)
    n = info["render"]["n_frames"]
    assert n == len(list(out.glob("*.png"))) >= 9
    assert info["release"]["v"] == pytest.approx(1.2395, abs=1e-3)
    assert (tmp_path / "clip.json").exists()
    # a throw that does not release, a vertical-plane file, bad options
    err = _run_error(capsys, ["render", "0,0,0,0", "--out", str(tmp_path / "x")])
    assert "does not release" in err
    vert = tmp_path / "v.json"
    vert.write_text(json.dumps({"weights": BASE_W, "plane": "vertical"}))
    err = _run_error(capsys, ["render", str(vert), "--out", str(tmp_path / "y")])
    assert "horizontal" in err
    err = _run_error(capsys, ["render", "0.4,0.3,0.6,0.1", "--out", str(tmp_path / "z"), "--blur", "2"])
    assert "--blur" in err


def test_dot_marker_on_dark_disk(tmp_path):
    """A dark disk (darker than the background) with a bright off-centre dot, fast clockwise spin."""
    opt = RenderOptions(
        fps=240.0,
        scale=1000.0,
        noise=3.0,
        blur=0.8,
        size=(420, 320),
        marker="dot",
        disk=15.0,
        marker_level=200.0,
        seed=2,
    )
    cal = Calibration(1000.0, 210.0, 460.0)
    scene = LineScene((-0.1, 0.3), (0.8, -0.2), math.radians(-1500.0))
    out = tmp_path / "dark"
    render_scene(scene, out, np.arange(40) / 240.0, cal, (420, 320), opt, 0.85, np.random.default_rng(0))
    f = measure_video(str(out), MeasureOptions(fps=240.0, calibration=cal, polarity="auto")).fit
    assert f.v == pytest.approx(math.hypot(0.8, 0.2), rel=1e-3)
    assert f.direction_deg == pytest.approx(math.degrees(math.atan2(-0.2, 0.8)) % 360, abs=0.05)
    assert f.omega_deg_s == pytest.approx(1500.0, rel=5e-3)
