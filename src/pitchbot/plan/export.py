"""Export a planned torque command for a motor controller.

``export_command(result, out_dir, rate_hz=1000)`` writes two files:

* ``torque.csv``: header ``time_s,torque_Nm``, one row per control tick
  t_k = k / rate_hz from 0 to ``t_end`` inclusive (the command is zero after
  ``t_end``; in the vertical plane the holding torque is included, as the
  simulator applies it);
* ``plan.json``: the weights, the robot parameters and plane, the control
  rate, the basis (centres, widths, gain), the target, and the predicted
  release state of the planned throw (time, v, direction, omega, position,
  velocity, release mode, flags).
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

__all__ = ["export_command", "command_samples"]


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
    doc = {
        "weights": [float(x) for x in result.weights],
        "torque": {
            "formula": "tau(t) = torque_gain * sum_i w_i exp(-(t - c_i)^2 / (2 sigma_i^2)) "
            "for 0 <= t <= t_end"
            + (" + hold torque" if result.plane == "vertical" and p.hold_torque else ""),
            "torque_gain_Nm": p.torque_gain,
            "centers_s": list(p.rbf_centers),
            "widths_s": list(p.rbf_widths),
            "t_end_s": p.t_end,
            "hold_torque_Nm": p.hold_torque_value(result.plane),
            "peak_torque_Nm": float(np.max(np.abs(tau))),
        },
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
