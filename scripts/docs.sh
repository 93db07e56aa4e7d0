#!/usr/bin/env bash
# Build the documentation (Sphinx + numpydoc) into docs/_build/html; any warning is an error.
# Needs the docs extra: .venv/bin/python -m pip install -e ".[docs]" (scripts/test.sh installs it).
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m sphinx -W --keep-going -q -b html docs docs/_build/html "$@"
echo "docs/_build/html/index.html"
