"""Synthetic overhead camera video of a simulated throw.

The scene, seen from above (MODEL.md section 1 frames; pixels by
:class:`~pitchbot.measure.calibration.Calibration`):

- a plain background (grey level 40);
- the link: a bar of width ``d`` from 15 mm behind the joint to its tip at
  ``L`` (grey 100), with a round hub of radius 12 mm at the joint;
- the disk of radius ``r`` (grey 220) with its marker (grey 40): a radial
  stripe from 0.1 r to 0.85 r of width 0.16 r (default), or a dot of radius
  0.15 r centred 0.55 r from the centre, along the disk's orientation
  ``ball_angle`` (CCW).

Before release the link angle and disk state are interpolated (cubic
Hermite, with their rates) between the simulator's recorded points; after
release the disk's flight is computed exactly (straight line at constant spin
in the horizontal plane) and the link's own motion (torque still applied) is
integrated from the release state.

Each frame ``k`` is the exposure centred at ``t_k = t_first + k / fps``; with
``blur = B`` the shutter is open for ``B / fps`` seconds and the frame is the
mean of enough sub-frames that nothing moves more than half a pixel between
two of them.  Gaussian sensor noise of standard deviation ``noise`` grey
levels is added and the frame is rounded to 8 bits.  The disk's and marker's
edges are anti-aliased by their exact signed distance, so the disk's centre in
the images is unbiased to well below 0.05 px.

Framing: by default a 1280 x 960 px image (0.64 x 0.48 m at 2000 px/m).  The
video starts ``pre`` = 0.05 s before release and lasts ``flight`` = 0.3 s after
it.  The origin (joint pixel) is placed so that the disk's whole path in the
video fits, centred; when the path is longer than the image along an axis, the
release end of the path is kept in view and the flight runs out of the frame.
``size="auto"`` instead sizes the image to the path (multiple of 16 px, at most
4096 px a side).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.measure.calibration import Calibration
from pitchbot.params import ParameterError, RobotParams

__all__ = [
    "RenderOptions",
    "RenderResult",
    "Scene",
    "check_render_output",
    "render_throw",
    "load_throw_source",
    "simulate_for_render",
]

HUB_RADIUS = 0.012  # m
TAIL = 0.015  # m, link behind the joint
MAX_SIDE = 4096  # px


@dataclass(frozen=True)
class RenderOptions:
    """Camera and scene settings of :func:`render_throw`.

    Parameters
    ----------
    fps : float, frames/s
    scale : float, px/m
    noise : float, grey levels
        Standard deviation of the Gaussian sensor noise (0..255 scale).
    blur : float
        Exposure as a fraction of the frame interval, 0 (instant) to 1.
    size : (width, height) px, or None for "auto" (sized to the path)
    origin : (u0, v0) px of the joint, or None to place it automatically
    pre, flight : float, s
        Video before and after release.
    marker : {"stripe", "dot"}
    background, link, disk, marker_level : float, grey levels
    seed : int
        Seeds the sensor noise and the phase of the frame clock against release.
    """

    fps: float = 240.0
    scale: float = 2000.0
    noise: float = 2.0
    blur: float = 0.5
    size: tuple[int, int] | None = (1280, 960)
    origin: tuple[float, float] | None = None
    pre: float = 0.05
    flight: float = 0.3
    marker: str = "stripe"
    background: float = 40.0
    link: float = 100.0
    disk: float = 220.0
    marker_level: float = 40.0
    seed: int = 0

    def __post_init__(self) -> None:
        def bad(name: str, value: Any, allowed: str) -> ParameterError:
            return ParameterError(f"{name} = {value!r} is not allowed; allowed: {allowed}")

        if not (math.isfinite(self.fps) and self.fps > 0):
            raise bad("--fps", self.fps, "a number > 0 (frames per second)")
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise bad("--scale", self.scale, "a number > 0 (pixels per metre)")
        if not (math.isfinite(self.noise) and self.noise >= 0):
            raise bad("--noise", self.noise, "a number >= 0 (grey levels, standard deviation)")
        if not (math.isfinite(self.blur) and 0 <= self.blur <= 1):
            raise bad("--blur", self.blur, "0 <= B <= 1 (exposure as a fraction of the frame interval)")
        if not (math.isfinite(self.pre) and self.pre >= 0):
            raise bad("--pre", self.pre, "a number >= 0 (s)")
        if not (math.isfinite(self.flight) and self.flight > 0):
            raise bad("--flight", self.flight, "a number > 0 (s)")
        if self.marker not in ("stripe", "dot"):
            raise bad("--marker", self.marker, "stripe or dot")
        if self.size is not None:
            w, h = self.size
            if not (16 <= w <= MAX_SIDE and 16 <= h <= MAX_SIDE):
                raise bad("--size", f"{w}x{h}", f"WxH with 16..{MAX_SIDE} px a side, or auto")


@dataclass
class RenderResult:
    """What :func:`render_throw` wrote.

    Attributes
    ----------
    path : str
        The video file or frame folder.
    kind : {"video", "folder"}
    n_frames : int
    size : (width, height), px
    calibration : Calibration
    t_first : float, s
        Simulation time of frame 0 (frame k is at t_first + k / fps).
    release : dict
        The simulated release (t, v, direction_deg, omega_deg_s, position, velocity).
    release_frame : float
        Release time in frames since frame 0.
    frames_in_flight : int
        Frames after release in which the whole disk is inside the image.
    options : RenderOptions
    throw : dict
        ``ThrowResult.to_dict()`` of the simulated throw.
    """

    path: str
    kind: str
    n_frames: int
    size: tuple[int, int]
    calibration: Calibration
    t_first: float
    release: dict
    release_frame: float
    frames_in_flight: int
    options: RenderOptions
    throw: dict = field(repr=False, default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON of the render; also a valid PREDICTED file for ``pitchbot compare``."""
        out = dict(self.throw)
        out["render"] = {
            "video": self.path,
            "kind": self.kind,
            "n_frames": self.n_frames,
            "size_px": list(self.size),
            "fps": self.options.fps,
            "t_first": self.t_first,
            "release_frame": self.release_frame,
            "frames_in_flight": self.frames_in_flight,
            "calibration": self.calibration.to_dict(),
            "options": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self.options).items()},
        }
        return out


# ----------------------------------------------------------------------------- the scene over time
class Scene:
    """Link angle and disk pose of a simulated throw as functions of time.

    Parameters
    ----------
    result : ThrowResult
        A released throw simulated with ``trajectory=True`` in the horizontal plane.
    """

    def __init__(self, result) -> None:
        from scipy.interpolate import CubicHermiteSpline

        from pitchbot.hybrid import Mode

        if result.release is None:
            raise ParameterError(
                f"the throw does not release ({result.status.label}: {result.message}); "
                "allowed: weights of a throw that releases the disk"
            )
        if result.plane != "horizontal":
            raise ParameterError(f"plane {result.plane!r} cannot be filmed from above; allowed: horizontal")
        tr = result.trajectory
        rel = result.release
        self.params: RobotParams = result.params
        self.release = rel
        contact = tr.mode != int(Mode.FLIGHT)
        t = tr.t[contact]
        # unique times (a mode switch repeats the instant): keep the last record of each
        last = np.r_[np.diff(t) > 0, True]
        t = t[last]
        sel = np.flatnonzero(contact)[last]
        self.t_rel = float(rel.t)
        if t[-1] < self.t_rel - 1e-12:
            t = np.r_[t, self.t_rel]
            sel = np.r_[sel, sel[-1]]
        self._th = CubicHermiteSpline(t, tr.theta[sel], tr.dtheta[sel])
        self._bx = CubicHermiteSpline(t, tr.ball_x[sel], tr.ball_vx[sel])
        self._by = CubicHermiteSpline(t, tr.ball_y[sel], tr.ball_vy[sel])
        self._ba = CubicHermiteSpline(t, tr.ball_angle[sel], tr.spin[sel])
        self.t_start = float(t[0])
        self.angle_rel = float(self._ba(self.t_rel))
        self.spin = -math.radians(rel.omega_deg_s)
        self._weights = np.asarray(result.weights, dtype=float)
        self._link = None

    def link_after(self, t_end: float) -> None:
        """Integrate the link's motion after release up to ``t_end``, s (torque still applied)."""
        from scipy.integrate import solve_ivp

        from pitchbot.models import free_link
        from pitchbot.models.common import pack_params
        from pitchbot.torque import make_basis

        P = pack_params(self.params, "horizontal")
        basis = make_basis(self.params)
        w = self._weights

        def tau(t: float) -> float:
            if t < 0 or t > basis.t_end:
                return 0.0
            dt = t - basis.centers
            return float(basis.gain * np.sum(w * np.exp(-dt * dt * basis.inv2s2)))

        b_j = self.params.joint_damping
        f_j = self.params.joint_friction

        def rhs(t, y):
            # joint losses (pitchbot.models.joint); a link at rest is drawn at rest while the
            # command is within the joint's friction
            tq = tau(t)
            if f_j and y[1] == 0.0 and abs(tq) <= f_j:  # horizontal: no holding torque
                return [0.0, 0.0]
            return [y[1], free_link.acceleration(y[0], y[1], tq - b_j * y[1] - f_j * np.sign(y[1]), P)]

        t_end = max(t_end, self.t_rel + 1e-6)
        sol = solve_ivp(
            rhs,
            (self.t_rel, t_end),
            [self.release.link_angle, self.release.link_rate],
            method="DOP853",
            rtol=1e-9,
            atol=1e-12,
            dense_output=True,
            max_step=0.005,
        )
        self._link = sol.sol

    def pose(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(theta rad, disk x m, disk y m, disk angle rad CCW) at times ``t``, s."""
        t = np.asarray(t, dtype=float)
        tc = np.clip(t, self.t_start, self.t_rel)
        th = self._th(tc)
        x, y, a = self._bx(tc), self._by(tc), self._ba(tc)
        after = t > self.t_rel
        if np.any(after):
            s = t[after] - self.t_rel
            x = x.copy()
            y = y.copy()
            a = a.copy()
            x[after] = self.release.position[0] + self.release.velocity[0] * s
            y[after] = self.release.position[1] + self.release.velocity[1] * s
            a[after] = self.angle_rel + self.spin * s
            if self._link is None:
                self.link_after(float(np.max(t)))
            th = th.copy()
            th[after] = self._link(t[after])[0]
        return th, x, y, a


# ----------------------------------------------------------------------------- drawing
def _coverage_disk(uu, vv, cu, cv, rad):
    return np.clip(rad + 0.5 - np.hypot(uu - cu, vv - cv), 0.0, 1.0)


def _coverage_box(uu, vv, cu, cv, ex, ey, half_len, half_wid):
    """Coverage of an oriented box centred (cu, cv) with unit axis (ex, ey) in pixel axes."""
    du, dv = uu - cu, vv - cv
    a = du * ex + dv * ey
    b = -du * ey + dv * ex
    qa = np.abs(a) - half_len
    qb = np.abs(b) - half_wid
    outside = np.hypot(np.maximum(qa, 0), np.maximum(qb, 0))
    inside = np.minimum(np.maximum(qa, qb), 0)
    return np.clip(0.5 - (outside + inside), 0.0, 1.0)


def _link_polygons(cal: Calibration, theta: float, p: RobotParams):
    """Pixel corners of the link bar and (centre, radius) of the hub at link angle ``theta``."""
    e = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-math.sin(theta), math.cos(theta)])
    corners = np.array(
        [-TAIL * e - p.d / 2 * n, p.L * e - p.d / 2 * n, p.L * e + p.d / 2 * n, -TAIL * e + p.d / 2 * n]
    )
    cu, cv = cal.to_pixel(corners[:, 0], corners[:, 1])
    hu, hv = cal.to_pixel(0.0, 0.0)
    return np.column_stack([cu, cv]), (float(hu), float(hv)), HUB_RADIUS * cal.scale


def _link_coverage(shape, off_u, off_v, cal: Calibration, thetas, p: RobotParams) -> np.ndarray:
    """Mean coverage (0..1) of the link over the link angles ``thetas`` on a patch at (off_u, off_v)."""
    import cv2

    shift = 4
    acc = np.zeros(shape, np.float32)
    for th in thetas:
        corners, (hu, hv), hr = _link_polygons(cal, float(th), p)
        pts = np.round((corners - [off_u, off_v]) * (1 << shift)).astype(np.int32)
        mask = np.zeros(shape, np.uint8)
        cv2.fillConvexPoly(mask, pts, 255, lineType=cv2.LINE_AA, shift=shift)
        centre = (int(round((hu - off_u) * (1 << shift))), int(round((hv - off_v) * (1 << shift))))
        cv2.circle(mask, centre, int(round(hr * (1 << shift))), 255, -1, cv2.LINE_AA, shift)
        acc += mask
    return acc / (255.0 * len(thetas))


def _disk_layer(uu, vv, cal: Calibration, x, y, ang, p: RobotParams, opt: RenderOptions):
    """(coverage, coverage * level) of the disk with its marker at one instant, on pixel grids uu, vv."""
    cu, cv = cal.to_pixel(x, y)
    cu, cv = float(cu), float(cv)
    rad = p.r * cal.scale
    cov = _coverage_disk(uu, vv, cu, cv, rad)
    # pixel direction of the marker: the world direction (cos ang, sin ang) through the calibration
    du, dv = cal.to_pixel(x + math.cos(ang), y + math.sin(ang))
    ex, ey = float(du) - cu, float(dv) - cv
    nrm = math.hypot(ex, ey)
    ex, ey = ex / nrm, ey / nrm
    if opt.marker == "stripe":
        mid = 0.5 * (0.1 + 0.85) * rad
        mk = _coverage_box(uu, vv, cu + mid * ex, cv + mid * ey, ex, ey, 0.5 * 0.75 * rad, 0.08 * rad)
    else:
        mk = _coverage_disk(uu, vv, cu + 0.55 * rad * ex, cv + 0.55 * rad * ey, 0.15 * rad)
    return cov, cov * (opt.disk + (opt.marker_level - opt.disk) * mk)


def _compose_frame(ts, scene: Scene, cal: Calibration, size, opt: RenderOptions, n_link: int) -> np.ndarray:
    """Mean image over the exposure instants ``ts`` (before noise), float32 grey levels.

    Link and disk are separate layers (they only touch): the link's mean coverage
    A_L comes from ``n_link`` of the instants, the disk's mean coverage A_D and
    premultiplied level P_D from all of them, and the frame is
    ``(bg (1 - A_L) + link A_L) (1 - A_D) + P_D``.
    """
    w, h = size
    p = scene.params
    th, x, y, a = scene.pose(ts)
    frame = np.full((h, w), opt.background, np.float32)
    # link layer
    pick = np.unique(np.linspace(0, len(ts) - 1, n_link).round().astype(int))
    pts = np.concatenate([_link_polygons(cal, float(th[j]), p)[0] for j in pick])
    ju, jv = cal.to_pixel(0.0, 0.0)
    hr = HUB_RADIUS * cal.scale
    lo_u = int(max(0, min(pts[:, 0].min(), float(ju) - hr) - 3))
    hi_u = int(min(w, max(pts[:, 0].max(), float(ju) + hr) + 4))
    lo_v = int(max(0, min(pts[:, 1].min(), float(jv) - hr) - 3))
    hi_v = int(min(h, max(pts[:, 1].max(), float(jv) + hr) + 4))
    if lo_u < hi_u and lo_v < hi_v:
        cov = _link_coverage((hi_v - lo_v, hi_u - lo_u), lo_u, lo_v, cal, th[pick], p)
        frame[lo_v:hi_v, lo_u:hi_u] += (opt.link - opt.background) * cov
    # disk layer
    du, dv = cal.to_pixel(x, y)
    rad = p.r * cal.scale
    lo_u = int(max(0, du.min() - rad - 3))
    hi_u = int(min(w, du.max() + rad + 4))
    lo_v = int(max(0, dv.min() - rad - 3))
    hi_v = int(min(h, dv.max() + rad + 4))
    if lo_u < hi_u and lo_v < hi_v:
        vv, uu = np.mgrid[lo_v:hi_v, lo_u:hi_u].astype(np.float32)
        ad = np.zeros(uu.shape, np.float32)
        pd = np.zeros(uu.shape, np.float32)
        for j in range(len(ts)):
            c, pc = _disk_layer(uu, vv, cal, float(x[j]), float(y[j]), float(a[j]), p, opt)
            ad += c
            pd += pc
        ad /= len(ts)
        pd /= len(ts)
        sub = frame[lo_v:hi_v, lo_u:hi_u]
        frame[lo_v:hi_v, lo_u:hi_u] = sub * (1.0 - ad) + pd
    return frame


def _framing(scene: Scene, opt: RenderOptions, t: np.ndarray) -> tuple[tuple[int, int], Calibration]:
    p = scene.params
    _, x, y, _ = scene.pose(t)
    margin = p.r + 0.01
    lo = np.array([x.min() - margin, y.min() - margin])
    hi = np.array([x.max() + margin, y.max() + margin])
    if opt.size is None:
        span = (hi - lo) * opt.scale
        w = int(min(MAX_SIDE, 16 * math.ceil(span[0] / 16)))
        h = int(min(MAX_SIDE, 16 * math.ceil(span[1] / 16)))
    else:
        w, h = opt.size
    if opt.origin is not None:
        return (w, h), Calibration(opt.scale, float(opt.origin[0]), float(opt.origin[1]))
    rel = np.array(scene.release.position)
    extent = np.array([w, h]) / opt.scale  # m
    lo_view = np.zeros(2)
    for k in range(2):
        if hi[k] - lo[k] <= extent[k]:
            lo_view[k] = 0.5 * (lo[k] + hi[k]) - 0.5 * extent[k]
        elif rel[k] - lo[k] < hi[k] - rel[k]:  # release near the low end: keep that end
            lo_view[k] = lo[k]
        else:
            lo_view[k] = hi[k] - extent[k]
    # world x = lo_view[0] at u = 0; world y = lo_view[1] + extent at v = 0
    u0 = -lo_view[0] * opt.scale
    v0 = (lo_view[1] + extent[1]) * opt.scale
    return (w, h), Calibration(opt.scale, float(u0), float(v0))


def render_scene(
    scene,
    out: str | Path,
    t_frames: np.ndarray,
    calibration: Calibration,
    size: tuple[int, int],
    options: RenderOptions,
    speed: float,
    rng: np.random.Generator,
) -> tuple[str, int]:
    """Write the frames of any scene (the drawing loop of :func:`render_throw`).

    Parameters
    ----------
    scene : object
        With ``params`` (RobotParams: L, d, r), ``t_rel`` (s; flight after it) and
        ``pose(t) -> (theta, x, y, angle)`` arrays (rad, m, m, rad CCW), like :class:`Scene`.
    out : str or Path
        Video file or frame folder (see :func:`~pitchbot.measure.video.open_writer`).
    t_frames : (n,) s
        Mid-exposure time of each frame.
    calibration : Calibration
    size : (width, height), px
    options : RenderOptions
        fps, noise, blur, grey levels, marker.
    speed : float, m/s
        Largest speed in the scene (sets the number of sub-frames for the blur).
    rng : numpy.random.Generator
        Sensor noise.

    Returns
    -------
    (kind, frames_in_flight) : (str, int)
        "video" or "folder"; frames after ``t_rel`` with the disk in full view.
    """
    from pitchbot.measure.video import open_writer

    opt = options
    cal = calibration
    w, h = size
    p = scene.params
    dt = 1.0 / opt.fps
    half_exp = 0.5 * opt.blur * dt
    # sub-frames: nothing moves more than 0.5 px between two of them
    n_sub = 1 if opt.blur == 0 else int(min(64, max(2, math.ceil(speed * cal.scale * opt.blur * dt / 0.5))))
    writer = open_writer(out, opt.fps, (w, h))
    rad_px = p.r * cal.scale
    n_link = min(n_sub, 6)
    frames_in_flight = 0
    try:
        for tk in t_frames:
            if n_sub > 1:
                ts = tk + (np.arange(n_sub) + 0.5) / n_sub * 2 * half_exp - half_exp
            else:
                ts = np.array([tk])
            frame = _compose_frame(ts, scene, cal, (w, h), opt, n_link)
            if opt.noise > 0:
                frame += opt.noise * rng.standard_normal(frame.shape, dtype=np.float32)
            writer.write(np.clip(np.rint(frame), 0, 255).astype(np.uint8))
            _, xk, yk, _ = scene.pose(np.array([tk]))
            cu, cv = cal.to_pixel(xk[0], yk[0])
            inside = rad_px <= cu <= w - 1 - rad_px and rad_px <= cv <= h - 1 - rad_px
            if tk > scene.t_rel and inside:
                frames_in_flight += 1
    finally:
        writer.close()
    return writer.kind, frames_in_flight


def render_throw(result, out: str | Path, options: RenderOptions | None = None) -> RenderResult:
    """Render a simulated throw as overhead camera video.

    Parameters
    ----------
    result : ThrowResult
        From ``simulate(..., trajectory=True)`` in the horizontal plane, released.
    out : str or Path
        ``.avi`` / ``.mkv`` (MJPG), ``.mp4`` (mp4v), or a folder path for PNG frames
        (lossless; best for tests).
    options : RenderOptions, optional

    Returns
    -------
    RenderResult
        Also written as JSON next to the video (``OUT.json``), usable as the
        PREDICTED file of ``pitchbot compare``.
    """
    from pitchbot.outputs import output_file, output_folder

    opt = options or RenderOptions()
    out_path, sidecar = check_render_output(out)
    if result.trajectory is None:
        raise ParameterError("render_throw needs a throw simulated with trajectory=True")
    scene = Scene(result)
    rng = np.random.default_rng(opt.seed)
    dt = 1.0 / opt.fps
    phase = float(rng.uniform(0.0, dt))
    t_first = max(scene.t_start, scene.t_rel - opt.pre) + phase
    n_frames = int(math.floor((scene.t_rel + opt.flight - t_first) / dt)) + 1
    t_frames = t_first + dt * np.arange(n_frames)
    half_exp = 0.5 * opt.blur * dt
    scene.link_after(float(t_frames[-1] + half_exp + dt))
    (w, h), cal = _framing(scene, opt, t_frames)
    p = scene.params
    speed = max(scene.release.v, abs(scene.release.link_rate) * (p.L + p.r))  # m/s
    target = output_file(out_path) if _is_video_path(out_path) else output_folder(out_path, "--out")
    # both written under temporary names, then moved into place (video first, then its description);
    # an error or Ctrl-C on the way removes them and leaves nothing under the user's names
    with output_file(sidecar) as tmp_sidecar, target as tmp_out:
        kind, frames_in_flight = render_scene(scene, tmp_out, t_frames, cal, (w, h), opt, speed, rng)
        info = _render_info(result, str(out), kind, n_frames, (w, h), cal, t_first, opt, frames_in_flight)
        tmp_sidecar.write_text(
            json.dumps(info.to_dict(), indent=2, default=_json_default) + "\n", encoding="utf-8"
        )
    return info


def _render_info(result, path, kind, n_frames, size, cal, t_first, opt, frames_in_flight) -> RenderResult:
    rel = result.release
    return RenderResult(
        path=path,
        kind=kind,
        n_frames=n_frames,
        size=size,
        calibration=cal,
        t_first=t_first,
        release=rel.to_dict(),
        release_frame=(rel.t - t_first) * opt.fps,
        frames_in_flight=frames_in_flight,
        options=opt,
        throw=result.to_dict(),
    )


def _is_video_path(path: Path) -> bool:
    from pitchbot.measure.video import WRITE_FOURCC

    return path.suffix.lower() in WRITE_FOURCC


def _is_render_description(path: Path) -> bool:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and isinstance(doc.get("render"), dict) and "calibration" in doc["render"]


def check_render_output(out: str | Path) -> tuple[Path, Path]:
    """Check, before any work, where :func:`render_throw` may write; returns (output, OUT.json).

    Allowed: a new video file (``.avi``, ``.mkv``, ``.mp4``) or an earlier render's (its
    description ``OUT.json`` is beside it; replaced), or for PNG frames a new folder, an empty one
    or one pitchbot wrote (replaced whole); ``OUT.json`` may only replace an earlier render's.

    Raises
    ------
    ParameterError
        ``''``, ``.`` or ``..``, a single image name, a folder with files pitchbot did not write,
        a file where the frame folder should go, a missing or read-only folder, or an
        ``OUT.json`` that is not an earlier render's description.
    """
    from pitchbot.measure.video import FRAME_EXTENSIONS
    from pitchbot.outputs import check_output_file, check_output_folder

    text = str(out)
    p = Path(text)
    if text.strip() == "" or p.name in ("", ".", ".."):
        raise ParameterError(
            f"--out {text!r} names no new video or folder; allowed: a video file (.avi, .mp4, .mkv) "
            "or a folder name for PNG frames (not '', '.' or '..')"
        )
    sidecar = Path(text.rstrip("/") + ".json")
    if _is_video_path(p):
        check_output_file(p, "--out")
        if p.exists() and not _is_render_description(sidecar):
            raise ParameterError(
                f"--out {text!r} exists and is not an earlier render (no render description "
                f"{sidecar.name!r} beside it); allowed: a new file, or an earlier render (replaced)"
            )
    elif p.suffix.lower() in FRAME_EXTENSIONS:
        raise ParameterError(
            f"--out {text!r} looks like one image; allowed: a .avi, .mp4 or .mkv video, or "
            "a folder path for PNG frames"
        )
    else:
        check_output_folder(p, "--out")
    if sidecar.exists() and (sidecar.is_dir() or not _is_render_description(sidecar)):
        raise ParameterError(
            f"--out {text!r}: its description {str(sidecar)!r} would replace a file that is not an "
            "earlier render's; allowed: another --out, or move that file away"
        )
    check_output_file(sidecar, "--out description")
    return p, sidecar


def _json_default(x):
    if hasattr(x, "item"):
        return x.item()
    if hasattr(x, "tolist"):
        return x.tolist()
    return str(x)


def load_throw_source(source: str, params: RobotParams | None = None, plane: str = "horizontal"):
    """Weights, params and plane from a ``pitchbot simulate --json`` file or "w1,w2,...".

    Parameters
    ----------
    source : str
        Path of a JSON file with "weights" (and optionally "params", "plane"), or
        comma-separated weights.
    params : RobotParams, optional
        Used for comma-separated weights (default: the built-in robot).
    plane : str

    Returns
    -------
    (weights ndarray, RobotParams, plane str)
    """
    p = Path(source)
    if p.suffix.lower() == ".json" or p.is_file():
        try:
            data = json.loads(p.read_text())
        except OSError as exc:
            raise ParameterError(
                f"cannot read {source!r}: {exc.strerror or exc}; allowed: a JSON file written "
                "by `pitchbot simulate --json`, or weights as w1,w2,..."
            ) from None
        except json.JSONDecodeError as exc:
            raise ParameterError(
                f"{source!r} is not JSON ({exc.msg}, line {exc.lineno}); allowed: the output of "
                "`pitchbot simulate --json`"
            ) from None
        if not isinstance(data, dict) or "weights" not in data:
            raise ParameterError(
                f'{source!r} has no "weights"; allowed: the output of `pitchbot simulate --json`'
            )
        weights = _weights_from_json(data["weights"], source)
        if "plane" in data and not isinstance(data["plane"], str):
            raise ParameterError(f'{source!r}: "plane" is {data["plane"]!r}; allowed: "horizontal"')
        if "params" in data and isinstance(data["params"], dict):
            params = RobotParams.from_mapping(_json_params(data["params"]), base=RobotParams())
        return weights, params or RobotParams(), str(data.get("plane", plane))
    from pitchbot.validate import WEIGHT_RANGE

    try:
        weights = np.array([WEIGHT_RANGE.check("weight", x) for x in source.replace(" ", "").split(",") if x])
    except ParameterError:
        raise ParameterError(
            f"{source!r} is neither a JSON file nor weights; allowed: a `pitchbot simulate "
            "--json` file or comma-separated numbers such as 0.451,0.364,0.628,0.170"
        ) from None
    if weights.size == 0:
        raise ParameterError(
            "no weights given; allowed: comma-separated numbers such as 0.451,0.364,0.628,0.170"
        )
    return weights, params or RobotParams(), plane


def _weights_from_json(value, source: str) -> np.ndarray:  # noqa: ANN001
    from pitchbot.validate import WEIGHT_RANGE

    if not isinstance(value, list) or not value or len(value) > 32:
        raise ParameterError(
            f'{source!r}: "weights" is {str(value)[:40]}; allowed: a list of 1 to 32 numbers'
        )
    return np.array([WEIGHT_RANGE.check(f"{source!r}: weight w{i + 1}", x) for i, x in enumerate(value)])


def _json_params(values: dict) -> dict:
    out = {}
    for k, v in values.items():
        if isinstance(v, str) and v in ("inf", "-inf", "nan"):
            v = float(v)
        out[k] = v
    return out


def simulate_for_render(
    weights: Sequence[float] | np.ndarray, params: RobotParams, plane: str = "horizontal"
):
    """``simulate(weights, params, plane, trajectory=True)`` with the checks render needs."""
    from pitchbot import simulate

    if plane != "horizontal":
        raise ParameterError(f"plane {plane!r} cannot be filmed from above; allowed: horizontal")
    result = simulate(weights, params=params, plane=plane, trajectory=True)
    if result.release is None:
        raise ParameterError(
            f"the throw does not release ({result.status.label}: {result.message}); "
            "allowed: weights of a throw that releases the disk"
        )
    return result
