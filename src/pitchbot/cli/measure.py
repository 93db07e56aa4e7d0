"""CLI commands ``measure``, ``render`` and ``compare``: measuring real throws from video.

``pitchbot measure`` reads overhead video of a throw and prints the disk's
release speed, direction and spin with standard errors; ``pitchbot render``
makes synthetic video of a simulated throw (to test the measurement, or a
camera setup); ``pitchbot compare`` prints the paper's Table 2 for pairs of
simulated and measured throws.  The library is :mod:`pitchbot.measure`.
"""

from __future__ import annotations

import argparse
import math
import sys

from pitchbot.cli.common import Command, add_robot_options, check_output_path, print_json, robot_from_args
from pitchbot.params import ParameterError, RobotParams
from pitchbot.validate import Range, check_budget, seed_arg

#: Limits of the camera and detection options (documented in --help).
FPS = Range(1.0, 100_000.0, "frames/s")
SCALE = Range(10.0, 100_000.0, "px/m")
PIXEL = Range(-100_000.0, 100_000.0, "px")
WORLD = Range(-100.0, 100.0, "m")
DISK_RADIUS = Range(1e-4, 1.0, "m")
ROI = Range(0, 100_000, "px", integer=True)
WINDOW = Range(0.0, 100_000.0, "s")
MIN_FRAMES = Range(3, 1_000_000, "frames", integer=True)
K_SIGMA = Range(0.0, 1000.0, lo_open=True)
SPEED = Range(0.0, 1000.0, "m/s", lo_open=True)
SPIN = Range(0.0, 1e7, "deg/s", lo_open=True)
MAX_FRAMES = Range(1, 10**8, "frames", integer=True)
DEFAULT_MAX_FRAMES = 100_000
NOISE = Range(0.0, 255.0, "grey levels")
BLUR = Range(0.0, 1.0)
RENDER_PRE = Range(0.0, 10.0, "s")
RENDER_FLIGHT = Range(0.0, 10.0, "s", lo_open=True)
MAX_PIXELS = Range(1, 10**13, "pixel draws", integer=True)
DEFAULT_RENDER_FRAMES = 10_000
DEFAULT_RENDER_PIXELS = 10_000_000_000
#: Highest frame rate an .avi file keeps (OpenCV's AVI writer drops frames above it).
AVI_MAX_FPS = 1000.0

__all__ = ["COMMANDS"]

_CAMERA = """\
camera model:
  The camera looks straight down on the air table. Image columns u grow to the right along world x,
  image rows v grow downward, toward world -y:
      x = (u - u0) / scale,   y = -(v - v0) / scale      (u0, v0: the joint's pixel, --origin)
  --points U1 V1 X1 Y1 U2 V2 X2 Y2 calibrates from two marks of known world position instead (pixels,
  then metres): it gives the scale, the origin and the camera's small rotation about the vertical.
  Frame k is taken at t = k / fps. Directions are atan2(vy, vx) in [0, 360) deg; omega is positive
  CLOCKWISE seen from above (README, Conventions).

the scene:
  A uniform disk (radius --disk-radius) with one contrasting radial stripe or off-centre dot, on a
  plain background; the link should contrast less with the background than the disk does, or at least
  not look like a disk. The free flight is found automatically (the track turns into a straight line at
  constant spin, followed back from the last frame with the disk in full view) or given by --window.

frame-rate checks (exit code 2):
  --fps must be > 0 and agree within 5 % with the rate stored in a video file (--ignore-file-fps for
  slow-motion exports); the fitted speed must be 0.02..20 m/s (--min-speed, --max-speed) and the spin
  below 36000 deg/s (--max-spin), otherwise the frame rate or the scale is wrong.
"""

_MEASURE_EPILOG = (
    _CAMERA
    + """
examples:
  pitchbot measure throw.avi --fps 240 --scale 2000 --origin 1225 589
  pitchbot measure frames/ --fps 240 --points 100 800 0 0 1100 800 0.5 0 --json > measured.json
  pitchbot measure throw.avi --fps 240 --scale 2000 --window 0.05 0.3 --plot track.png
"""
)


def _measure_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "video",
        metavar="VIDEO_OR_FRAME_FOLDER",
        help="video file (anything OpenCV reads: .avi, .mp4, ...) or a folder of frames "
        "(png, jpg, bmp, tif; natural order of file names)",
    )
    parser.add_argument(
        "--fps",
        type=FPS.arg(),
        required=True,
        metavar="F",
        help="frame rate of the camera, frames/s, 1 to 1e5 (frame k is at t = k / F)",
    )
    cal = parser.add_argument_group("calibration (one of --scale, --points)")
    which = cal.add_mutually_exclusive_group(required=True)
    which.add_argument("--scale", type=SCALE.arg(), metavar="PX_PER_M",
                       help="image scale, pixels per metre, 10 to 1e5")  # fmt: skip
    which.add_argument(
        "--points",
        type=PIXEL.arg(),
        nargs=8,
        metavar=("U1", "V1", "X1", "Y1", "U2", "V2", "X2", "Y2"),
        help="two marks: pixel position (px, -1e5 to 1e5) and world position (m, -100 to 100) of each",
    )
    cal.add_argument(
        "--origin",
        type=PIXEL.arg(),
        nargs=2,
        metavar=("U", "V"),
        default=None,
        help="pixel position of the joint (world origin), px, -1e5 to 1e5; with --scale only (default: 0 0, "
        "the top-left pixel; v, d_b and omega do not depend on it)",
    )
    det = parser.add_argument_group("detection")
    det.add_argument(
        "--disk-radius",
        type=DISK_RADIUS.arg(),
        default=RobotParams().r,
        metavar="M",
        help="disk radius, m, 1e-4 to 1 (default: %(default)s, the built-in robot's r)",
    )
    det.add_argument(
        "--roi",
        type=ROI.arg(),
        nargs=4,
        metavar=("U", "V", "W", "H"),
        default=None,
        help="search the disk only in this rectangle, px, integers 0 to 1e5, W and H >= 1 "
        "(default: the whole frame)",
    )
    det.add_argument(
        "--polarity",
        choices=("auto", "bright", "dark"),
        default="auto",
        help="disk brighter or darker than the background (default: %(default)s)",
    )
    det.add_argument(
        "--window",
        type=WINDOW.arg(),
        nargs=2,
        metavar=("T0", "T1"),
        default=None,
        help="use the frames with T0 <= t <= T1 (s from frame 0, 0 to 1e5, T0 < T1) as free flight "
        "instead of detecting the release",
    )
    det.add_argument(
        "--min-frames",
        type=MIN_FRAMES.arg(),
        default=10,
        metavar="N",
        help="free-flight frames needed at least, 3 to 1e6 (default: %(default)s)",
    )
    det.add_argument(
        "--k-sigma",
        type=K_SIGMA.arg(),
        default=4.0,
        metavar="K",
        help="release detection: deviation from the flight line, in noise levels, that ends the "
        "free flight going back in time, > 0 and <= 1000 (default: %(default)s)",
    )
    chk = parser.add_argument_group("frame-rate checks")
    chk.add_argument(
        "--ignore-file-fps",
        action="store_true",
        help="do not compare --fps with the frame rate stored in the video file",
    )
    chk.add_argument(
        "--min-speed",
        type=SPEED.arg(),
        default=0.02,
        metavar="V",
        help="lowest plausible speed, m/s, > 0 and <= 1000 (default: %(default)s)",
    )
    chk.add_argument(
        "--max-speed",
        type=SPEED.arg(),
        default=20.0,
        metavar="V",
        help="highest plausible speed, m/s, > 0 and <= 1000 (default: %(default)s)",
    )
    chk.add_argument(
        "--max-spin",
        type=SPIN.arg(),
        default=36000.0,
        metavar="W",
        help="highest plausible |omega|, deg/s, > 0 and <= 1e7 (default: %(default)s)",
    )
    chk.add_argument(
        "--max-frames",
        type=MAX_FRAMES.arg(),
        default=DEFAULT_MAX_FRAMES,
        metavar="N",
        help="refuse a video of more than N frames (from its header, before decoding), 1 to 1e8 "
        "(default: %(default)s, several minutes of decoding)",
    )
    out = parser.add_argument_group("output")
    out.add_argument(
        "--json",
        action="store_true",
        help="print JSON: v [m/s], direction_deg [deg], omega_deg_s [deg/s, clockwise], their "
        "standard errors v_se, direction_se_deg, omega_se_deg_s, frames_used [first, last], "
        "residual_rms_px, residual_rms_angle_deg, velocity, position [m], calibration, ...",
    )
    out.add_argument(
        "--plot",
        metavar="FILE",
        default=None,
        help="draw the track and the fit over a frame of the flight (png, pdf, svg, jpg)",
    )


def _calibration(args: argparse.Namespace):
    from pitchbot.measure import Calibration

    if args.points is not None:
        if args.origin is not None:
            raise ParameterError(
                "--origin cannot be combined with --points (the two points give the origin); "
                "allowed: --scale with --origin, or --points alone"
            )
        p = args.points
        for k in (2, 3, 6, 7):
            WORLD.check(f"--points {'XY'[k % 2]}{1 + k // 4}", p[k])
        return Calibration.from_two_points([(p[0], p[1]), (p[4], p[5])], [(p[2], p[3]), (p[6], p[7])])
    u0, v0 = args.origin if args.origin is not None else (0.0, 0.0)
    return Calibration(args.scale, u0, v0)


def _measure_run(args: argparse.Namespace) -> int:
    from pitchbot.measure import MeasureOptions, measure_video

    if args.plot is not None:
        from pitchbot.measure.plots import PLOT_FORMATS

        check_output_path(args.plot, PLOT_FORMATS, "--plot")
    if args.min_speed >= args.max_speed:
        raise ParameterError(
            f"--min-speed {args.min_speed:g} >= --max-speed {args.max_speed:g}; allowed: min below max"
        )
    if args.window is not None and not args.window[0] < args.window[1]:
        raise ParameterError(f"--window {args.window[0]:g} {args.window[1]:g}; allowed: T0 < T1 (s)")
    if args.roi is not None and (args.roi[2] < 1 or args.roi[3] < 1):
        raise ParameterError(f"--roi {' '.join(map(str, args.roi))}; allowed: width and height >= 1 px")
    from pitchbot.measure.video import open_video

    src = open_video(args.video)
    check_budget(f"measure {args.video!r}", src.n_frames, args.max_frames, "--max-frames", "frames")
    opt = MeasureOptions(
        fps=args.fps,
        calibration=_calibration(args),
        disk_radius=args.disk_radius,
        roi=tuple(args.roi) if args.roi else None,
        polarity=args.polarity,
        window=tuple(args.window) if args.window else None,
        min_frames=args.min_frames,
        k_sigma=args.k_sigma,
        ignore_file_fps=args.ignore_file_fps,
        min_speed=args.min_speed,
        max_speed=args.max_speed,
        max_spin=args.max_spin,
        keep_frame="first" if args.plot else None,
    )
    from pitchbot.progress import StepBar

    with StepBar("measure") as bar:
        m = measure_video(args.video, opt, progress=bar.update)
    if args.plot is not None:  # before printing, so that a failed plot prints only the error
        from pitchbot.measure.plots import plot_measurement

        try:
            plot_measurement(m, args.plot)
        except OSError as exc:
            raise ParameterError(f"cannot write --plot {args.plot!r}: {exc.strerror or exc}") from None
    if args.json:
        print_json(m.to_dict())
    else:
        f = m.fit
        how = "detected release" if m.release_detected else "given --window"
        print(f"v          {f.v:.4f} ± {f.v_se:.2g} m/s")
        print(f"direction  {f.direction_deg:.3f} ± {f.direction_se_deg:.2g} deg (atan2(vy, vx), in [0, 360))")
        print(f"omega      {f.omega_deg_s:.2f} ± {f.omega_se_deg_s:.2g} deg/s (positive clockwise)")
        print(
            f"frames     {m.first}-{m.last} of {m.n_frames} ({how}; t = {m.track.t[m.first]:.4f}.."
            f"{m.track.t[m.last]:.4f} s)"
        )
        print(f"residual   {f.rms_pos * m.options.calibration.scale:.3f} px, {f.rms_angle_deg:.3f} deg (rms)")
        print(f"position   ({f.x0:.4f}, {f.y0:.4f}) m at the first frame used")
    if args.plot is not None and not args.json:
        print(f"plot       {args.plot}")
    return 0


# ----------------------------------------------------------------------------- render
_RENDER_EPILOG = """\
the video:
  Overhead view (image x along world x, rows toward world -y): plain background (grey 40), the link as a
  bar of width d and length L with a hub at the joint (grey 100), the disk of radius r (grey 220) with a
  dark radial stripe (or --marker dot). Frame k is the exposure centred at t_first + k / fps, open for
  --blur / fps seconds (motion blur by averaging sub-frames); Gaussian noise of --noise grey levels.
  Default framing: 1280x960 px, from 0.05 s before release (--pre) to 0.3 s after it (--flight); the
  joint's pixel is placed so that the disk's path fits (centred), or, if the path is too long, so that
  the release end stays in view. --size auto sizes the image to the path.
  Writes OUT (.avi/.mkv: MJPG, .mp4: mp4v, any other path: a new, empty or pitchbot-made folder of PNG
  frames; not '', '.' or '..') and OUT.json beside it (never over a file that is not a render's): the
  simulated throw (a PREDICTED file for `pitchbot compare`) with the camera settings, frame times and
  calibration (scale, origin) to pass to `pitchbot measure`.

examples:
  pitchbot render 0.451,0.364,0.628,0.170 --out throw.avi
  pitchbot simulate --weights 0.451 0.364 0.628 0.170 --json > sim.json
  pitchbot render sim.json --out frames --fps 480 --noise 4 --blur 1
"""


def _size(text: str):
    if text.strip().lower() == "auto":
        return None
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise ParameterError(
            f"--size {text!r} is not allowed; allowed: WxH in px (e.g. 1280x960) or auto"
        ) from None
    return (w, h)


def _render_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "source",
        metavar="SIM_JSON_OR_WEIGHTS",
        help="a JSON file of `pitchbot simulate --json` (weights, params, plane), or the weights "
        "as comma-separated numbers, e.g. 0.451,0.364,0.628,0.170 (each from -1000 to 1000)",
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="VIDEO",
        help="output video (.avi, .mp4, .mkv: a new file, or an earlier render, replaced) or, for PNG "
        "frames, a new folder, an empty one or one pitchbot wrote (replaced whole); the description goes "
        "to VIDEO.json beside it. Written under temporary names and moved into place complete",
    )
    cam = parser.add_argument_group("camera")
    cam.add_argument(
        "--fps", type=FPS.arg(), default=240.0, metavar="F",
        help="frame rate, frames/s, 1 to 1e5 (default: %(default)s)",
    )  # fmt: skip
    cam.add_argument(
        "--scale", type=SCALE.arg(), default=2000.0, metavar="S",
        help="pixels per metre, 10 to 1e5 (default: %(default)s)",
    )  # fmt: skip
    cam.add_argument(
        "--noise",
        type=NOISE.arg(),
        default=2.0,
        metavar="N",
        help="sensor noise, standard deviation in grey levels of 255, 0 to 255 (default: %(default)s)",
    )
    cam.add_argument(
        "--blur",
        type=BLUR.arg(),
        default=0.5,
        metavar="B",
        help="exposure as a fraction of the frame interval, 0..1 (motion blur) (default: %(default)s)",
    )
    cam.add_argument(
        "--size",
        type=_size,
        default=(1280, 960),
        metavar="WxH",
        help="image size in px, or auto (sized to the disk's path) (default: 1280x960)",
    )
    cam.add_argument(
        "--origin",
        type=PIXEL.arg(),
        nargs=2,
        metavar=("U", "V"),
        default=None,
        help="pixel of the joint, px, -1e5 to 1e5 (default: placed so that the throw fits)",
    )
    cam.add_argument(
        "--pre", type=RENDER_PRE.arg(), default=0.05, metavar="T",
        help="video before release, s, 0 to 10 (default: %(default)s)",
    )  # fmt: skip
    cam.add_argument(
        "--flight", type=RENDER_FLIGHT.arg(), default=0.3, metavar="T",
        help="video after release, s, > 0 and <= 10 (default: %(default)s)",
    )  # fmt: skip
    cam.add_argument(
        "--marker", choices=("stripe", "dot"), default="stripe", help="disk marker (default: %(default)s)"
    )
    cam.add_argument(
        "--seed", type=seed_arg(), default=0,
        help="seed of the noise and of the frame clock, 0 to 2**63-1 (default: %(default)s)",
    )  # fmt: skip
    cam.add_argument(
        "--max-frames", type=MAX_FRAMES.arg(), default=DEFAULT_RENDER_FRAMES, metavar="N",
        help="refuse, before rendering, a video estimated at more than N frames ((--pre + --flight) x "
        "--fps), 1 to 1e8 (default: %(default)s)",
    )  # fmt: skip
    cam.add_argument(
        "--max-pixels", type=MAX_PIXELS.arg(), default=DEFAULT_RENDER_PIXELS, metavar="N",
        help="refuse, before rendering, a video estimated at more than N pixel draws (frames x width x "
        "height x motion-blur sub-frames; --size auto counts 4096x4096), 1 to 1e13; it bounds the "
        "rendering time, 1e8 to 3e8 draws a second (default: %(default)s, the default video needs "
        "about 1.3e9)",
    )  # fmt: skip
    add_robot_options(parser, plane=False)
    parser.add_argument("--json", action="store_true", help="print the render description (OUT.json) as JSON")


def _render_run(args: argparse.Namespace) -> int:
    from pitchbot.measure import RenderOptions, render_throw, simulate_for_render
    from pitchbot.measure.render import check_render_output, load_throw_source

    check_render_output(args.out)  # before any work
    opt = RenderOptions(
        fps=args.fps,
        scale=args.scale,
        noise=args.noise,
        blur=args.blur,
        size=args.size,
        origin=tuple(args.origin) if args.origin else None,
        pre=args.pre,
        flight=args.flight,
        marker=args.marker,
        seed=args.seed,
    )
    from pitchbot.measure.render import MAX_SIDE, Scene

    if args.out.lower().endswith(".avi") and args.fps > AVI_MAX_FPS:
        raise ParameterError(
            f"--fps {args.fps:g} for an .avi --out: an .avi file keeps at most {AVI_MAX_FPS:g} frames/s "
            "(it drops the others); allowed: a lower --fps, or .mp4, .mkv or a folder of PNG frames"
        )
    frames = math.floor((args.pre + args.flight) * args.fps) + 2
    what = f"render at --fps {args.fps:g} for --pre {args.pre:g} + --flight {args.flight:g} s"
    check_budget(what, frames, args.max_frames, "--max-frames", "frames")
    base = robot_from_args(args)
    weights, params, plane = load_throw_source(args.source, base)
    result = simulate_for_render(weights, params, plane)
    # the drawing work, before any frame is drawn: frames x pixels x motion-blur sub-frames
    scene = Scene(result)
    p = scene.params
    speed = max(scene.release.v, abs(scene.release.link_rate) * (p.L + p.r))  # m/s, as render_scene
    n_sub = (
        1 if args.blur == 0 else min(64, max(2, math.ceil(speed * args.scale * args.blur / args.fps / 0.5)))
    )
    w, h = args.size if args.size is not None else (MAX_SIDE, MAX_SIDE)
    draws = frames * w * h * n_sub
    check_budget(f"{what} at {w}x{h} px with {n_sub} blur sub-frames", draws, args.max_pixels, "--max-pixels",
                 "pixel draws")  # fmt: skip
    info = render_throw(result, args.out, opt)
    if args.json:
        print_json(info.to_dict())
        return 0
    cal = info.calibration
    rel = info.release
    print(
        f"wrote      {info.path} ({info.kind}, {info.n_frames} frames, {info.size[0]}x{info.size[1]} px) and "
        f"{info.path.rstrip('/')}.json"
    )
    print(f"release    frame {info.release_frame:.2f}; {info.frames_in_flight} frames of flight in full view")
    print(
        f"simulated  v = {rel['v']:.4f} m/s, direction = {rel['direction_deg']:.3f} deg, "
        f"omega = {rel['omega_deg_s']:.2f} deg/s"
    )
    print(
        f"measure    pitchbot measure {info.path} --fps {opt.fps:g} --scale {cal.scale:g} "
        f"--origin {cal.u0:.2f} {cal.v0:.2f}"
    )
    return 0


# ----------------------------------------------------------------------------- compare
def _compare_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "files",
        nargs="+",
        metavar="PREDICTED.json MEASURED.json",
        help="pairs of files, one pair per throw: `pitchbot simulate --json` (or render's OUT.json) "
        "output, then `pitchbot measure --json` output",
    )
    parser.add_argument(
        "--labels",
        default=None,
        metavar="L1,L2,...",
        help="names of the throws, one per pair of files (a trailing comma is ignored; an empty name "
        "means the number) (default: 1, 2, ...)",
    )
    parser.add_argument(
        "--csv",
        default=None,
        metavar="FILE",
        help="also write the table as CSV (v [m/s], d_b [deg], omega [deg/s]: sim, exp, exp - sim, error %%)",
    )
    parser.add_argument("--json", action="store_true", help="print the rows as JSON instead of a table")


def _compare_run(args: argparse.Namespace) -> int:
    from pitchbot.measure.compare import QUANTITIES, compare_throws, comparison_table, write_csv

    if args.csv is not None:
        check_output_path(args.csv, ("csv",), "--csv")
    labels = None
    if args.labels is not None:
        labels = [s.strip() for s in args.labels.split(",")]
        if len(labels) > 1 and labels[-1] == "":  # a trailing comma ends the list
            labels.pop()
    rows = compare_throws(args.files, labels)
    if args.csv is not None:  # before printing, so that a failed write prints only the error
        try:
            write_csv(rows, args.csv)
        except OSError as exc:
            raise ParameterError(f"cannot write --csv {args.csv!r}: {exc.strerror or exc}") from None
    if args.json:
        print_json(
            [
                {
                    "throw": r.label,
                    "simulation": {k: r.simulation.get(k) for k, _, _ in QUANTITIES},
                    "experiment": {k: r.experiment.get(k) for k, _, _ in QUANTITIES},
                    "difference": r.difference,
                    "error_pct": r.error_pct,
                    **(
                        {"error_pct_note": "null where the simulated value is 0 (no percent of 0)"}
                        if any(not math.isfinite(x) for x in r.error_pct.values())
                        else {}
                    ),
                    "predicted_file": r.simulation.source,
                    "measured_file": r.experiment.source,
                }
                for r in rows
            ]
        )
    else:
        from rich.console import Console

        Console(soft_wrap=False, width=None if sys.stdout.isatty() else 200).print(comparison_table(rows))
    if args.csv is not None and not args.json:
        print(f"csv        {args.csv}")
    return 0


COMMANDS = [
    Command(
        "measure",
        "measure a thrown disk's v, direction and spin from overhead video",
        _measure_arguments,
        _measure_run,
        description="Measure the disk's release speed v [m/s], direction d_b [deg] and spin omega [deg/s, "
        "clockwise] from\noverhead camera video: find the disk and its marker in each frame, find where it "
        "leaves the link,\nand fit a straight line at constant spin over the free flight (least squares, "
        "with standard errors).",
        epilog=_MEASURE_EPILOG,
    ),
    Command(
        "render",
        "synthetic camera video of a simulated throw (to test `measure`)",
        _render_arguments,
        _render_run,
        description="Render overhead camera video of a simulated throw: link, disk with marker, "
        "background, sensor noise\nand motion blur. For testing `pitchbot measure` and checking a camera "
        "setup.",
        epilog=_RENDER_EPILOG,
    ),
    Command(
        "compare",
        "the paper's Table 2: simulation vs measurement, error in percent",
        _compare_arguments,
        _compare_run,
        description="Compare simulated and measured throws (the paper's Table 2): v, d_b and "
        "omega of each throw\nfrom simulation and experiment, and the error in percent:\n"
        "    error % = (experiment - simulation) / simulation * 100\n(direction difference wrapped into "
        "[-180, 180) deg first).",
    ),
]
