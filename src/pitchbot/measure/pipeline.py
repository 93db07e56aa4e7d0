"""``measure_video``: from camera video to the disk's release values.

Steps: open the video (:mod:`~pitchbot.measure.video`), find the disk in every
frame (:mod:`~pitchbot.measure.detect`), convert to world coordinates
(:mod:`~pitchbot.measure.calibration`), find the free flight and fit it
(:mod:`~pitchbot.measure.fit`), then check that the result is physically
possible.

Frame rate checks (a wrong ``fps`` scales every speed and spin):

- ``fps`` must be a finite number > 0;
- when the video file stores a frame rate, ``fps`` must agree with it within
  5 %, unless ``ignore_file_fps`` is set (high-speed cameras often export
  slow-motion files tagged e.g. 30 fps for 240 fps footage: then pass
  ``--ignore-file-fps``);
- the fitted speed must lie in [``min_speed``, ``max_speed``] (default 0.02 to
  20 m/s) and the spin below ``max_spin`` (default 36,000 deg/s = 100 rev/s);
  the robot throws at about 1 to 2 m/s, so a speed outside this range means
  the frame rate or the scale is wrong (or no throw was filmed);
- the disk must not move more than one radius between frames (the tracker
  and the blur model would not hold).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.measure.calibration import Calibration
from pitchbot.measure.detect import Detection, detect_disk, frame_levels
from pitchbot.measure.fit import FlightFit, find_free_flight, fit_flight, unwrap_angles
from pitchbot.measure.video import open_video
from pitchbot.params import ParameterError, RobotParams
from pitchbot.progress import ProgressCallback

__all__ = ["MeasureOptions", "Measurement", "Track", "measure_video", "FPS_TOLERANCE"]

FPS_TOLERANCE = 0.05


@dataclass(frozen=True)
class MeasureOptions:
    """Settings of :func:`measure_video`.

    Parameters
    ----------
    fps : float, frames/s
    calibration : Calibration
    disk_radius : float, m
        Physical radius of the disk (default: the built-in robot's ``r``).
    roi : (u, v, width, height) px, optional
        Search the disk only in this rectangle.
    polarity : {"auto", "bright", "dark"}
        Disk brighter or darker than the background.
    window : (t0, t1) s, optional
        Use the frames with ``t0 <= k / fps <= t1`` as free flight instead of
        detecting the release.
    min_frames : int
        Free-flight frames needed at least.
    k_sigma : float
        Release detection threshold, in noise levels.
    ignore_file_fps : bool
        Do not compare ``fps`` with the frame rate stored in the file.
    min_speed, max_speed : float, m/s
    max_spin : float, deg/s
    keep_frame : {"first", "last", None}
        Keep one frame of the flight for plots.
    """

    fps: float
    calibration: Calibration
    disk_radius: float = RobotParams().r
    roi: tuple[int, int, int, int] | None = None
    polarity: str = "auto"
    window: tuple[float, float] | None = None
    min_frames: int = 10
    k_sigma: float = 4.0
    ignore_file_fps: bool = False
    min_speed: float = 0.02
    max_speed: float = 20.0
    max_spin: float = 36000.0
    keep_frame: str | None = "first"

    def __post_init__(self) -> None:
        if not (isinstance(self.fps, (int, float)) and math.isfinite(self.fps) and self.fps > 0):
            raise ParameterError(
                f"--fps = {self.fps!r} is not allowed; allowed: a number > 0 (frames per second)"
            )
        if not (math.isfinite(self.disk_radius) and self.disk_radius > 0):
            raise ParameterError(
                f"--disk-radius = {self.disk_radius!r} is not allowed; allowed: a number > 0 (m)"
            )
        if self.polarity not in ("auto", "bright", "dark"):
            raise ParameterError(
                f"--polarity = {self.polarity!r} is not allowed; allowed: auto, bright, dark"
            )
        if self.min_frames < 3:
            raise ParameterError(
                f"--min-frames = {self.min_frames!r} is not allowed; allowed: an integer >= 3"
            )
        if self.window is not None and not self.window[0] < self.window[1]:
            raise ParameterError(
                f"--window {self.window[0]!r} {self.window[1]!r} is not allowed; allowed: "
                "T0 < T1 (s from the first frame)"
            )
        if self.roi is not None and (
            self.roi[2] <= 0 or self.roi[3] <= 0 or self.roi[0] < 0 or self.roi[1] < 0
        ):
            raise ParameterError(
                f"--roi {' '.join(map(str, self.roi))} is not allowed; allowed: U V W H with "
                "U, V >= 0 and W, H > 0 (px)"
            )


@dataclass
class Track:
    """Per-frame detections (pixel coordinates; NaN where not found).

    Attributes
    ----------
    t : (n,) s, frame k at k / fps
    u, v, radius : (n,) px
    angle : (n,) rad, marker angle CCW in world axes (unwrapped over the flight)
    found : (n,) bool
    reason : list of str
    """

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    radius: np.ndarray
    angle: np.ndarray
    found: np.ndarray
    reason: list[str]


@dataclass
class Measurement:
    """Release values measured from video.

    Attributes
    ----------
    fit : FlightFit
        v [m/s], direction_deg, omega_deg_s (clockwise positive), their standard errors, ...
    first, last : int
        First and last frame of the free flight used.
    release_detected : bool
        The first frame came from release detection (False with a given window).
    n_frames : int
        Frames in the video.
    track : Track
    options : MeasureOptions
    source : str
    metadata_fps : float or None
    frame : ndarray or None
        One grayscale frame of the flight, for plots.
    """

    fit: FlightFit
    first: int
    last: int
    release_detected: bool
    n_frames: int
    track: Track
    options: MeasureOptions
    source: str
    metadata_fps: float | None
    frame: np.ndarray | None = field(default=None, repr=False)

    def plot(self, path: str | Path | None = None) -> Any:
        """The figure of ``pitchbot measure --plot``: the track and the fitted line over a frame
        of the flight (px; needs ``keep_frame``, the default), and the position (mm) and angle
        (deg) residuals of the fit against time (s).

        Parameters
        ----------
        path : str or Path, optional
            Also write the figure here (format from the extension: png, svg, pdf, ...).

        Returns
        -------
        matplotlib.figure.Figure
            A bare figure (not managed by pyplot); Jupyter shows it inline.
        """
        from pitchbot.measure.plots import measurement_figure
        from pitchbot.plots import shown

        return shown(measurement_figure(self), path, dpi=110)

    def to_dict(self) -> dict[str, Any]:
        """JSON of ``pitchbot measure --json`` (also the MEASURED file of ``pitchbot compare``)."""
        f = self.fit
        cal = self.options.calibration
        return {
            "v": f.v,
            "direction_deg": f.direction_deg,
            "omega_deg_s": f.omega_deg_s,
            "v_se": f.v_se,
            "direction_se_deg": f.direction_se_deg,
            "omega_se_deg_s": f.omega_se_deg_s,
            "velocity": [f.vx, f.vy],
            "velocity_se": [f.vx_se, f.vy_se],
            "position": [f.x0, f.y0],
            "t_first": f.t_ref,
            "frames_used": [self.first, self.last],
            "n_frames_used": self.last - self.first + 1,
            "n_angle_frames": f.n_angle,
            "n_frames": self.n_frames,
            "release_detected": self.release_detected,
            "residual_rms_m": f.rms_pos,
            "residual_rms_px": f.rms_pos * cal.scale,
            "residual_rms_angle_deg": f.rms_angle_deg,
            "radius_px": float(np.nanmedian(self.track.radius[self.first : self.last + 1])),
            "fps": self.options.fps,
            "metadata_fps": self.metadata_fps,
            "calibration": cal.to_dict(),
            "source": self.source,
            "units": {
                "v": "m/s",
                "direction_deg": "deg, atan2(vy, vx) in [0, 360)",
                "omega_deg_s": "deg/s, positive clockwise seen from above",
                "position": "m",
                "t_first": "s from frame 0",
            },
        }


def _frames_text(idx: np.ndarray) -> str:
    """'0-12, 15, 20-30' for sorted frame indices."""
    if len(idx) == 0:
        return "none"
    parts = []
    start = prev = int(idx[0])
    for k in list(idx[1:]) + [None]:
        if k is not None and int(k) == prev + 1:
            prev = int(k)
            continue
        parts.append(f"{start}" if start == prev else f"{start}-{prev}")
        if k is not None:
            start = prev = int(k)
    return ", ".join(parts)


def measure_video(
    path: str, options: MeasureOptions, progress: ProgressCallback | None = None
) -> Measurement:
    """Measure a thrown disk's speed, direction and spin from overhead video.

    Parameters
    ----------
    path : str
        Video file or folder of frames.
    options : MeasureOptions
    progress : callable(done, total, what), optional
        Told of the frames read (every 16th frame and the last).

    Returns
    -------
    Measurement

    Raises
    ------
    ParameterError
        Unreadable file; fps inconsistent with the file or implying an impossible
        motion; no disk in any frame; too few free-flight frames; no marker seen.
    """
    opt = options
    src = open_video(path)
    if src.metadata_fps is not None and not opt.ignore_file_fps:
        ratio = opt.fps / src.metadata_fps
        if abs(ratio - 1.0) > FPS_TOLERANCE:
            raise ParameterError(
                f"--fps {opt.fps:g} disagrees with the video file's {src.metadata_fps:g} fps "
                f"(factor {ratio:.3g}); allowed: the file's rate within 5 %, or --ignore-file-fps "
                "for a re-timed (slow-motion) file"
            )
    if opt.roi is not None:
        u, v, w, h = opt.roi
        if u + w > src.width or v + h > src.height:
            raise ParameterError(
                f"--roi {u} {v} {w} {h} reaches outside the {src.width}x{src.height} px frames; "
                "allowed: a rectangle inside the frame"
            )
    cal = opt.calibration
    radius_px = opt.disk_radius * cal.scale
    if radius_px < 4:
        raise ParameterError(
            f"the disk is {radius_px:.1f} px in radius at --scale {cal.scale:g} px/m; allowed: a "
            "scale that makes it at least 4 px (check --scale or --disk-radius)"
        )
    signs = {"bright": [1.0], "dark": [-1.0], "auto": [1.0, -1.0]}[opt.polarity]
    dets: list[Detection] = []
    frames: dict[int, np.ndarray] = {}
    n_total = max(1, int(src.n_frames))
    for k, gray in src.frames():
        if progress is not None and k % 16 == 0:
            progress(k, max(n_total, k + 1), f"frame {k}")
        levels = frame_levels(
            gray
            if opt.roi is None
            else gray[opt.roi[1] : opt.roi[1] + opt.roi[3], opt.roi[0] : opt.roi[0] + opt.roi[2]]
        )
        det = Detection(False, "none")
        for s in signs:
            det = detect_disk(gray, radius_px, s, levels, opt.roi)
            if det.found:
                signs = [s]  # polarity fixed from the first frame with a disk
                break
        dets.append(det)
        if opt.keep_frame is not None and det.found:
            if opt.keep_frame == "last" or not frames:
                frames = {k: gray}
    n = len(dets)
    if progress is not None:
        progress(n, max(n, 1), f"{n} frames read; fitting")
    if n == 0:
        raise ParameterError(
            f"cannot read video {path!r}: no frames decoded; allowed: a readable video or frames"
        )
    if src.kind == "video" and src.n_frames - n > max(1, 0.01 * src.n_frames):
        raise ParameterError(
            f"video {path!r} ends after {n} of the {src.n_frames} frames its header announces (truncated "
            "or damaged); allowed: a complete video file"
        )
    t = np.arange(n) / opt.fps
    found = np.array([d.found for d in dets])
    u = np.array([d.u if d.found else math.nan for d in dets])
    v = np.array([d.v if d.found else math.nan for d in dets])
    rad = np.array([d.radius if d.found else math.nan for d in dets])
    ang_img = np.array([d.angle if d.found else math.nan for d in dets])
    ang = np.asarray(cal.image_angle_to_world(ang_img))
    reasons = [d.reason for d in dets]
    track = Track(t, u, v, rad, ang, found, reasons)
    if not found.any():
        partial = [k for k, r in enumerate(reasons) if r == "partial"]
        hint = (
            f" (a disk cut by the frame edge in frames {_frames_text(np.array(partial))})" if partial else ""
        )
        raise ParameterError(
            f"no disk found in any of the {n} frames (frames 0-{n - 1}) of {path!r}{hint}; allowed: "
            "video of a "
            f"uniform disk of radius {radius_px:.0f} px ({opt.disk_radius:g} m at {cal.scale:g} px/m) with a "
            "marker, contrasting with a plain background (check --scale, --disk-radius, --polarity, --roi)"
        )
    if opt.window is not None:
        t0, t1 = opt.window
        sel = np.flatnonzero(found & (t >= t0 - 1e-12) & (t <= t1 + 1e-12))
        if len(sel) < opt.min_frames:
            raise ParameterError(
                f"--window {t0:g} {t1:g} s holds {len(sel)} frames with the disk in full view; allowed: "
                "a window "
                f"with at least {opt.min_frames} (--min-frames) such frames (the video has {n} frames, "
                f"{n / opt.fps:.4g} s)"
            )
        first, last = int(sel[0]), int(sel[-1])
        idx = sel
        detected = False
    else:
        first, last, why = find_free_flight(
            t, u, v, np.where(found, ang, np.nan), found, opt.min_frames, opt.k_sigma
        )
        if why:
            seen = last - first + 1
            after = reasons[last + 1] if last + 1 < n else "end"
            cause = {
                "partial": "the disk leaves the frame",
                "end": "the video ends",
                "none": "the disk is lost",
            }.get(after, "the disk is lost")
            raise ParameterError(
                f"{cause} after {seen} free-flight frames (frames {first}-{last}); allowed: at least "
                f"{opt.min_frames} (--min-frames) frames of free flight in full view (widen the view, "
                "raise the "
                "frame rate, or lower --min-frames)"
            )
        idx = np.arange(first, last + 1)
        detected = True
    # per-frame motion must stay below a radius
    step = np.hypot(np.diff(u[idx]), np.diff(v[idx])) / np.maximum(np.diff(idx), 1)
    if step.size and float(np.max(step)) > radius_px:
        raise ParameterError(
            f"the disk moves {float(np.max(step)):.0f} px between frames, more than its radius "
            f"({radius_px:.0f} px); allowed: video fast enough that it moves less (raise the "
            "frame rate)"
        )
    x, y = cal.to_world(u[idx], v[idx])
    a = unwrap_angles(ang[idx])
    if np.isfinite(a).sum() < max(3, len(idx) // 2):
        raise ParameterError(
            f"the disk's marker was seen in {int(np.isfinite(a).sum())} of {len(idx)} free-flight "
            "frames; allowed: a disk with one contrasting radial stripe or off-centre dot visible "
            "in most frames"
        )
    fit = fit_flight(t[idx], x, y, a)
    if not opt.min_speed <= fit.v <= opt.max_speed:
        raise ParameterError(
            f"measured speed {fit.v:.4g} m/s at --fps {opt.fps:g} and --scale {cal.scale:g} px/m is "
            "outside "
            f"{opt.min_speed:g}..{opt.max_speed:g} m/s; allowed: the camera's true frame rate and scale "
            "(or no "
            "throw was filmed)"
        )
    if abs(fit.omega_deg_s) > opt.max_spin:
        raise ParameterError(
            f"measured spin {fit.omega_deg_s:.4g} deg/s at --fps {opt.fps:g} exceeds {opt.max_spin:g} deg/s; "
            "allowed: the camera's true frame rate"
        )
    track.angle = np.where(np.isfinite(ang), ang, np.nan)
    track.angle[idx] = a
    frame = next(iter(frames.values())) if frames else None
    return Measurement(fit, first, last, detected, n, track, opt, str(path), src.metadata_fps, frame)
