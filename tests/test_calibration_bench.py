"""Cheap checks of benchmarks/calibration.py (no atlas, no planning)."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest

from pitchbot.params import ParameterError, RobotParams

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "calibration.py"
_spec = importlib.util.spec_from_file_location("calibration_bench", _PATH)
assert _spec is not None and _spec.loader is not None
calib = importlib.util.module_from_spec(_spec)
sys.modules["calibration_bench"] = calib  # dataclasses look their module up
_spec.loader.exec_module(calib)


def test_candidate_params_scale_I1_from_the_uniform_bar():
    p = calib.Candidate(0.2, 0.03, 1.5).params()
    assert p.L == 0.2 and p.torque_gain == 0.03
    bar = p.m1 * (0.2**2 + p.d**2) / 12.0
    assert p.I1_value == pytest.approx(1.5 * bar, rel=1e-12)
    # d and r_g1 stay at the paper's values, scale 1 is the uniform bar (I1 unset)
    d = RobotParams()
    assert (p.d, p.r_g1) == (d.d, d.r_g1)
    assert calib.Candidate(0.165, 0.025).params() == d
    with pytest.raises(ParameterError):
        calib.Candidate(0.165, 0.025, 0.0).params()


def test_grid_and_parse():
    grid = calib.candidates()
    assert len(grid) == 32 and len(set(grid)) == 32
    assert calib.parse_floats("0.15,0.2", "L") == (0.15, 0.2)
    for bad in ("0.15,x", "-1", "nan"):
        with pytest.raises(ParameterError):
            calib.parse_floats(bad, "L")


def test_miss_is_zero_at_the_paper_widths_and_inf_without_ranges():
    row = calib.Row(0.165, 0.025, 1.0, 2.2e-4, True, "ok", (0.0, 0.0, 0.0), "fingertip")
    assert row.miss == math.inf
    row.widths = {"v": 0.26, "direction_deg": 9.8, "omega_deg_s": 50.0}
    assert row.miss == pytest.approx(0.0, abs=1e-12)
    row.widths = {"v": 0.26 / math.e, "direction_deg": 9.8 * math.e, "omega_deg_s": 50.0}
    assert row.miss == pytest.approx(math.sqrt(2.0), rel=1e-12)
    line = calib.format_row(row)
    assert "0.096" in line and "26.64" in line and "1.41" in line
