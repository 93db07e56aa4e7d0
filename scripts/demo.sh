#!/usr/bin/env bash
# Set everything up in .venv and run the main job on the built-in default robot:
# reproduce the paper end to end into report/ (open report/report.html in any browser).
# Extra arguments go to `pitchbot reproduce`, e.g. `bash scripts/demo.sh --quick --out quick`.
# The first run compiles the engine (numba, cached on disk): allow several minutes more (about
# 130 s of CPU for the simulate entry point, benchmarks/compile.py; more on a busy machine); later
# runs take a few minutes (--quick less).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e .
.venv/bin/pitchbot reproduce "$@"
