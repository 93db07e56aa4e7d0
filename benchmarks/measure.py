"""Accuracy of the video measurement on synthetic throws.

Draws weight vectors (seeded) from the paper's ranges (0<=w1<=1, -1<=w2..w4<=1),
keeps throws that release with v > 0.3 m/s and do not touch the link again after
release, renders each as overhead camera video (default 240 fps, 2000 px/m,
1280x960 px, sensor noise 3 grey levels, motion blur over half the frame
interval, MJPG .avi), measures it with ``measure_video`` (release detected, not
given) and prints per throw the simulated and measured values and the errors,
then pass/fail against the issue's targets:

    |dv|/v <= 1 %,  |d direction| <= 0.5 deg,  |d omega|/|omega| <= 2 % (for |omega| > 100 deg/s)

    python benchmarks/measure.py [--n 20] [--seed 0] [--fps 240] [--scale 2000] [--noise 3] [--blur 0.5]
                                 [--format avi|mp4|png] [--keep DIR]

Each throw takes a few seconds (render + measure); timings on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pitchbot import RobotParams, simulate_batch
from pitchbot.measure import MeasureOptions, RenderOptions, measure_video, render_throw, simulate_for_render

TOL_V_PCT = 1.0
TOL_D_DEG = 0.5
TOL_W_PCT = 2.0
W_MIN = 100.0


def paper_random(n: int, rng: np.random.Generator) -> np.ndarray:
    """Random weight vectors in the paper's ranges (0<=w1<=1, -1<=w2..w4<=1)."""
    return np.column_stack([rng.uniform(0, 1, n), rng.uniform(-1, 1, (n, 3))])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20, help="throws to render and measure (default 20)")
    ap.add_argument(
        "--seed", type=int, default=0, help="random seed of the weights and the noise (default 0)"
    )
    ap.add_argument("--fps", type=float, default=240.0)
    ap.add_argument("--scale", type=float, default=2000.0, help="px/m")
    ap.add_argument("--noise", type=float, default=3.0, help="grey levels (std)")
    ap.add_argument("--blur", type=float, default=0.5, help="exposure fraction of the frame interval")
    ap.add_argument("--format", choices=("avi", "mp4", "png"), default="avi")
    ap.add_argument("--keep", default=None, help="keep the videos in this folder")
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    params = RobotParams()
    W = paper_random(max(10 * args.n, 100), rng)
    batch = simulate_batch(W, params=params)
    good = np.flatnonzero(batch.released & (batch.v > 0.3) & ~batch.recontact)
    skipped_recontact = int(np.sum(batch.released & (batch.v > 0.3) & batch.recontact))
    chosen = good[: args.n]
    print(
        f"{len(W)} random weight vectors: {int(batch.released.sum())} release, {len(good)} with v > 0.3 m/s "
        f"and no re-contact ({skipped_recontact} re-contact throws skipped); measuring {len(chosen)}"
    )
    print(
        f"camera: {args.fps:g} fps, {args.scale:g} px/m, noise {args.noise:g} grey levels, "
        f"blur {args.blur:g}, .{args.format}"
    )
    hdr = (
        f"{'#':>3} {'v sim':>7} {'v meas':>8} {'dv/v %':>8} {'d sim':>8} {'d meas':>8} {'dd deg':>8} "
        f"{'w sim':>8} {'w meas':>8} {'dw/w %':>8} {'frames':>7} {'rel.fr':>6} {'s':>5}  ok"
    )
    print(hdr)
    tmp = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="pitchbot-measure-"))
    tmp.mkdir(parents=True, exist_ok=True)
    worst = {"v": 0.0, "d": 0.0, "w": 0.0}
    n_fail = 0
    for k, i in enumerate(chosen):
        t0 = time.perf_counter()
        result = simulate_for_render(W[i], params)
        out = tmp / (f"throw{k:02d}" + ("" if args.format == "png" else f".{args.format}"))
        opt = RenderOptions(
            fps=args.fps, scale=args.scale, noise=args.noise, blur=args.blur, seed=args.seed + k
        )
        info = render_throw(result, out, opt)
        m = measure_video(
            str(out), MeasureOptions(fps=args.fps, calibration=info.calibration, keep_frame=None)
        )
        dt = time.perf_counter() - t0
        rel = result.release
        f = m.fit
        dv = (f.v - rel.v) / rel.v * 100
        dd = (f.direction_deg - rel.direction_deg + 180) % 360 - 180
        dw = (f.omega_deg_s - rel.omega_deg_s) / abs(rel.omega_deg_s) * 100
        w_checked = abs(rel.omega_deg_s) > W_MIN
        ok = abs(dv) <= TOL_V_PCT and abs(dd) <= TOL_D_DEG and (not w_checked or abs(dw) <= TOL_W_PCT)
        n_fail += not ok
        worst["v"] = max(worst["v"], abs(dv))
        worst["d"] = max(worst["d"], abs(dd))
        if w_checked:
            worst["w"] = max(worst["w"], abs(dw))
        print(
            f"{k + 1:>3} {rel.v:7.4f} {f.v:8.4f} {dv:+8.4f} {rel.direction_deg:8.3f} {f.direction_deg:8.3f} "
            f"{dd:+8.4f} {rel.omega_deg_s:8.1f} {f.omega_deg_s:8.1f} {dw:+8.4f}{'' if w_checked else '*'} "
            f"{m.last - m.first + 1:>6} {info.release_frame:6.1f} {dt:5.1f}  {'yes' if ok else 'NO'}"
        )
        if not args.keep:
            for p in sorted(tmp.glob(out.name + "*"), reverse=True):
                if p.is_dir():
                    for q in p.iterdir():
                        q.unlink()
                    p.rmdir()
                else:
                    p.unlink()
    if not args.keep:
        try:
            tmp.rmdir()
        except OSError:
            pass
    print("(* |omega| <= 100 deg/s: omega not checked)")
    print(
        f"worst: |dv|/v = {worst['v']:.4f} % (target <= {TOL_V_PCT:g} %), |d direction| = "
        f"{worst['d']:.4f} deg (<= {TOL_D_DEG:g} deg), |d omega|/|omega| = "
        f"{worst['w']:.4f} % (<= {TOL_W_PCT:g} %)"
    )
    passed = n_fail == 0 and len(chosen) >= min(args.n, 20)
    print(
        f"{'PASS' if passed else 'FAIL'}: {len(chosen) - n_fail} of {len(chosen)} throws within all targets"
    )
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
