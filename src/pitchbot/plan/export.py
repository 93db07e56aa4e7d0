"""Export a planned torque command for a motor controller.

``export_command(result, out_dir, rate_hz=1000)`` writes two files:

* ``torque.csv``: header ``time_s,torque_Nm``, one row per control tick
  t_k = k / rate_hz from 0 to ``t_end`` inclusive (the command is zero after
  ``t_end``; in the vertical plane the holding torque is included, as the
  simulator applies it);
* ``plan.json``: the weights, the robot parameters (the torque family and its
  whole basis among them: ``torque_family``, ``rbf_centers``, ``rbf_widths``,
  ``spline_n``) and plane, the control rate, the command (``torque``: family,
  gain and the family's own keys, peak torque and rate, the limits planned
  under), the target, and the predicted release state of the planned throw
  (time, v, direction, omega, position, velocity, release mode, flags).

The file alone reproduces the throw: :func:`load_plan` reads it back (robot, plane,
weights), and ``pitchbot simulate --plan FILE`` simulates it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.outputs import atomic_write_text, output_file
from pitchbot.params import ParameterError
from pitchbot.plan.criterion import PlanResult
from pitchbot.torque import torque_profile

__all__ = ["export_command", "command_samples", "load_plan"]

_FORMULAS = {
    "rbf": "tau(t) = torque_gain * sum_i w_i exp(-(t - c_i)^2 / (2 sigma_i^2)) for 0 <= t <= t_end",
    "spline": "tau(t) = torque_gain * sum_i c_i B_i(t) for 0 <= t <= t_end, B_i the cubic "
    "B-splines of the clamped knot vector on the uniform breakpoints knots_s (each end knot 4 times)",
}


def command_samples(result: PlanResult, rate_hz: float = 1000.0) -> tuple[np.ndarray, np.ndarray]:
    """Control ticks (s) and torque (N m) of the planned command at ``rate_hz``."""
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ParameterError(f"control rate {rate_hz!r} Hz is not allowed; allowed: a number > 0 (Hz)")
    t_end = result.params.t_end
    n = int(math.floor(t_end * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    return t, torque_profile(result.weights, result.params, t, result.plane)


def export_command(result: PlanResult, out_dir: str | Path, rate_hz: float = 1000.0) -> dict[str, Path]:
    """Write ``torque.csv`` and ``plan.json`` into ``out_dir`` (created if needed).

    Each file is written under a temporary name and renamed when complete; a bad rate is
    refused before anything is written.  For a whole new folder (nothing left on failure), write
    into :func:`pitchbot.outputs.output_folder`, as ``pitchbot plan --export`` does.

    Parameters
    ----------
    result : PlanResult
    out_dir : path
    rate_hz : float, Hz
        Control rate of the CSV (default 1 kHz).

    Returns
    -------
    dict
        ``{"csv": path, "json": path}``.
    """
    t, tau = command_samples(result, rate_hz)  # checks the rate before anything is written
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "torque.csv"
    with output_file(csv_path) as tmp, tmp.open("w", encoding="utf-8") as fh:
        fh.write("time_s,torque_Nm\n")
        for ti, xi in zip(t, tau, strict=True):
            fh.write(f"{ti:.6f},{xi:.9e}\n")
    rel: dict[str, Any] | None = None
    if result.throw is not None and result.throw.release is not None:
        r = result.throw.release
        rel = {
            "t_s": r.t,
            "v_m_s": r.v,
            "direction_deg": r.direction_deg,
            "omega_deg_s": r.omega_deg_s,
            "position_m": list(r.position),
            "velocity_m_s": list(r.velocity),
            "mode": r.mode.label,
            "recontact": bool(result.throw.recontact),
            "peak_friction_ratio": result.throw.peak_friction_ratio,
        }
    p = result.params
    from pitchbot.families import command_dict, family_of

    peak, rate = result.peaks
    torque = command_dict(p, result.weights)
    torque.update(
        {
            "formula": _FORMULAS[p.torque_family]
            + (" + hold torque" if result.plane == "vertical" and p.hold_torque else ""),
            "torque_gain_Nm": p.torque_gain,
            "hold_torque_Nm": p.hold_torque_value(result.plane),
            "peak_torque_Nm": float(np.max(np.abs(tau))),
            "peak_abs_torque_Nm": peak,
            "peak_rate_Nm_s": rate,
            "planned_family": (result.family or family_of(p)).to_dict(),
            "limits": (result.limits.to_dict() if result.limits is not None else None),
        }
    )
    if p.torque_family == "rbf":
        torque.setdefault("centers_s", list(p.rbf_centers))
        torque.setdefault("widths_s", list(p.rbf_widths))
    doc = {
        "weights": [float(x) for x in result.weights],
        "torque": torque,
        "control_rate_hz": float(rate_hz),
        "samples": int(t.size),
        "csv": csv_path.name,
        "plane": result.plane,
        "params": p.to_dict(),
        "target": result.target.to_dict(),
        "predicted_release": rel,
        "plan": {
            "method": result.method,
            "status": result.status,
            "J": result.J if math.isfinite(result.J) else None,
            "errors": [None if not math.isfinite(x) else float(x) for x in result.errors],
        },
    }
    json_path = out / "plan.json"
    atomic_write_text(json_path, json.dumps(doc, indent=2, default=_json_default) + "\n")
    return {"csv": csv_path, "json": json_path}


def _json_default(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON serialisable: {x!r}")


_PLAN_FILE = "a plan.json of `pitchbot plan --export`"


def load_plan(path: str | Path) -> tuple[Any, str, np.ndarray, dict[str, Any]]:
    """Read a ``plan.json`` of :func:`export_command`: (robot, plane, weights, the whole document).

    Raises
    ------
    ParameterError
        An unreadable file, not JSON, or a document without valid ``params``, ``plane``, ``weights``.
    """
    from pitchbot.params import RobotParams, check_plane
    from pitchbot.torque import check_weights

    where = f"--plan {str(path)!r}"
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or type(exc).__name__
        raise ParameterError(f"cannot read {where}: {reason}; allowed: {_PLAN_FILE}") from None
    try:
        doc = json.loads(text)
    except ValueError:
        raise ParameterError(f"{where} is not JSON; allowed: {_PLAN_FILE}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("params"), dict) or "weights" not in doc:
        raise ParameterError(f"{where} has no params and weights; allowed: {_PLAN_FILE}")
    plane = doc.get("plane")
    if not isinstance(plane, str):
        raise ParameterError(f"{where} has no plane; allowed: horizontal or vertical")
    check_plane(plane)
    values = {k: (math.inf if v == "inf" else v) for k, v in doc["params"].items()}
    robot = RobotParams.from_mapping(values)
    raw = doc["weights"]
    numbers = isinstance(raw, list) and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) for x in raw
    )
    if not numbers:
        raise ParameterError(
            f"{where}: weights are not a list of numbers; allowed: {robot.n_weights} numbers"
        )
    weights = check_weights(raw, robot.n_weights)
    return robot, plane, np.asarray(weights, dtype=float), doc
