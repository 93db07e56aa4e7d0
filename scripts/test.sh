#!/usr/bin/env bash
# Set everything up in .venv and run the whole test suite (lint included).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[test,docs]"
.venv/bin/ruff check src tests benchmarks
.venv/bin/python -m pytest -n 2 -q --durations=25 "$@"
