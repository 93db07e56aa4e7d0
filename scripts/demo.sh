#!/usr/bin/env bash
# Set everything up in .venv and run the main job on the built-in default robot:
# simulate the paper's base throw (W = 0.451 0.364 0.628 0.170) and draw it to throw.png.
# The first run compiles the engine (numba, cached on disk): allow a minute; later runs take seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e .
.venv/bin/pitchbot simulate --weights 0.451 0.364 0.628 0.170 --plot throw.png
echo "figure written to $(pwd)/throw.png"
