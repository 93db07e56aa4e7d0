"""Cheap checks of benchmarks/engine.py: its options are checked before any throw runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "engine.py"


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--n", "0"], "--n must be at least 1, got 0"),
        (["--repeat", "-2"], "--repeat must be at least 1, got -2"),
        (["--sample", "0"], "--sample must be at least 1, got 0"),
        (["--mu", "nan"], "--mu: mu = nan is not allowed; allowed: a number from 0"),
        (["--mu", "-1"], "--mu: mu = -1"),
    ],
)
def test_bad_options_are_one_line_with_exit_2(argv, needle):
    run = subprocess.run([sys.executable, str(_PATH), *argv], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stderr
    assert run.stdout == ""
    last = run.stderr.strip().splitlines()[-1]
    assert needle in last and "Traceback" not in run.stderr
