"""Simulation against measurement, throw by throw (the paper's Table 2).

For each throw a PREDICTED file (``pitchbot simulate --json``, or the
``OUT.json`` that ``pitchbot render`` writes: release values under
``"release"``) is paired with a MEASURED file (``pitchbot measure --json``:
values at top level).  Either layout is accepted for either role.

The error of each quantity is given in percent of the simulated value, as in
the paper::

    error % = (experiment - simulation) / simulation * 100

For the direction the difference is taken on the circle (wrapped into
[-180, 180) deg) before dividing by the simulated direction.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pitchbot.params import ParameterError

__all__ = [
    "QUANTITIES",
    "ReleaseValues",
    "ComparisonRow",
    "read_release",
    "compare_throws",
    "write_csv",
    "comparison_table",
]

QUANTITIES = (("v", "v", "m/s"), ("direction_deg", "d_b", "deg"), ("omega_deg_s", "omega", "deg/s"))


@dataclass(frozen=True)
class ReleaseValues:
    """v [m/s], direction_deg [deg], omega_deg_s [deg/s, clockwise] of one throw, from a file."""

    v: float
    direction_deg: float
    omega_deg_s: float
    source: str

    def get(self, key: str) -> float:
        return float(getattr(self, key))


@dataclass(frozen=True)
class ComparisonRow:
    """One throw: simulation, experiment, difference and error in percent.

    Attributes
    ----------
    label : str
    simulation, experiment : ReleaseValues
    difference : dict name -> float
        experiment - simulation (direction wrapped to [-180, 180) deg).
    error_pct : dict name -> float
        difference / simulation * 100 (NaN when the simulated value is 0).
    """

    label: str
    simulation: ReleaseValues
    experiment: ReleaseValues
    difference: dict[str, float]
    error_pct: dict[str, float]


def read_release(path: str | Path) -> ReleaseValues:
    """Release values from a simulate/render JSON ("release": {...}) or a measure JSON (top level).

    Raises
    ------
    ParameterError
        Unreadable or non-JSON file, a throw without release, missing or non-numeric values.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except OSError as exc:
        raise ParameterError(
            f"cannot read {str(path)!r}: {exc.strerror or exc}; allowed: a JSON file from "
            "`pitchbot simulate --json` or `pitchbot measure --json`"
        ) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(
            f"{str(path)!r} is not JSON ({exc}); allowed: the output of `pitchbot simulate "
            "--json` or `pitchbot measure --json`"
        ) from None
    if not isinstance(data, dict):
        raise ParameterError(
            f"{str(path)!r} holds no JSON object; allowed: the output of `pitchbot simulate "
            "--json` or `pitchbot measure --json`"
        )
    src = data
    if "v" not in data and "release" in data:
        src = data["release"]
        if src is None:
            raise ParameterError(
                f"{str(path)!r}: the simulated throw does not release "
                f"({data.get('status', '?')}); allowed: a throw that releases the disk"
            )
    values = {}
    for key, _, unit in QUANTITIES:
        if not isinstance(src, dict) or key not in src:
            raise ParameterError(
                f"{str(path)!r} has no {key!r}; allowed: JSON with v, direction_deg and "
                'omega_deg_s (top level or under "release")'
            )
        try:
            x = float(src[key])
        except (TypeError, ValueError):
            raise ParameterError(f"{str(path)!r}: {key} = {src[key]!r}; allowed: a number ({unit})") from None
        if not math.isfinite(x):
            raise ParameterError(f"{str(path)!r}: {key} = {src[key]!r}; allowed: a finite number ({unit})")
        values[key] = x
    return ReleaseValues(values["v"], values["direction_deg"], values["omega_deg_s"], str(path))


def _row(label: str, sim: ReleaseValues, exp: ReleaseValues) -> ComparisonRow:
    diff: dict[str, float] = {}
    pct: dict[str, float] = {}
    for key, _, _ in QUANTITIES:
        d = exp.get(key) - sim.get(key)
        if key == "direction_deg":
            d = (d + 180.0) % 360.0 - 180.0
        diff[key] = d
        s = sim.get(key)
        pct[key] = d / s * 100.0 if s != 0 else math.nan
    return ComparisonRow(label, sim, exp, diff, pct)


def compare_throws(files: Sequence[str], labels: Sequence[str] | None = None) -> list[ComparisonRow]:
    """Rows of the comparison for files given as PREDICTED1 MEASURED1 PREDICTED2 MEASURED2 ...

    Parameters
    ----------
    files : sequence of str, even length
    labels : sequence of str, optional
        One per throw (default, and for an empty label: "1", "2", ...).
    """
    if len(files) == 0 or len(files) % 2:
        raise ParameterError(
            f"got {len(files)} files; allowed: pairs PREDICTED.json MEASURED.json, one pair per throw"
        )
    n = len(files) // 2
    if labels is not None and len(labels) != n:
        raise ParameterError(f"--labels has {len(labels)} names for {n} throws; allowed: one label per throw")
    rows = []
    for i in range(n):
        sim = read_release(files[2 * i])
        exp = read_release(files[2 * i + 1])
        label = labels[i] if labels is not None and labels[i] else str(i + 1)
        rows.append(_row(label, sim, exp))
    return rows


CSV_HEADER = [
    "throw",
    "v_sim",
    "v_exp",
    "v_diff",
    "v_err_pct",
    "d_b_sim",
    "d_b_exp",
    "d_b_diff",
    "d_b_err_pct",
    "omega_sim",
    "omega_exp",
    "omega_diff",
    "omega_err_pct",
    "predicted_file",
    "measured_file",
]


def _csv_cells(row: ComparisonRow) -> list[Any]:
    out: list[Any] = [row.label]
    for key, _, _ in QUANTITIES:
        out += [row.simulation.get(key), row.experiment.get(key), row.difference[key], row.error_pct[key]]
    return out + [row.simulation.source, row.experiment.source]


def write_csv(rows: Sequence[ComparisonRow], path: str | Path) -> None:
    """CSV: one line per throw, units m/s, deg, deg/s; errors in percent of the simulation."""
    from pitchbot.outputs import output_file

    with output_file(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_HEADER)
        for row in rows:
            # an error in percent of a zero simulated value is undefined: an empty cell, not "nan"
            w.writerow(
                [
                    (f"{c:.6g}" if math.isfinite(c) else "") if isinstance(c, float) else c
                    for c in _csv_cells(row)
                ]
            )


def comparison_table(rows: Sequence[ComparisonRow]):
    """A rich Table in the layout of the paper's Table 2 (plus the mean absolute error)."""
    from rich.table import Table

    table = Table(
        title="Simulation vs experiment (error % = (experiment - simulation) / simulation * 100)",
        show_edge=False,
        header_style="bold",
    )
    table.add_column("throw")
    fmt = {"v": "{:.3f}", "direction_deg": "{:.1f}", "omega_deg_s": "{:.1f}"}
    for _key, name, unit in QUANTITIES:
        table.add_column(f"{name} sim [{unit}]", justify="right")
        table.add_column(f"{name} exp [{unit}]", justify="right")
        table.add_column(f"{name} err [%]", justify="right")
    for row in rows:
        cells = [row.label]
        for key, _, _ in QUANTITIES:
            cells += [
                fmt[key].format(row.simulation.get(key)),
                fmt[key].format(row.experiment.get(key)),
                f"{row.error_pct[key]:+.2f}" if math.isfinite(row.error_pct[key]) else "n/a (sim 0)",
            ]
        table.add_row(*cells)
    if len(rows) > 1:
        cells = ["mean |err|"]
        for key, _, _ in QUANTITIES:
            errs = [abs(r.error_pct[key]) for r in rows if math.isfinite(r.error_pct[key])]
            cells += ["", "", f"{sum(errs) / len(errs):.2f}" if errs else "-"]
        table.add_row(*cells, style="italic")
    return table
