"""The documentation (Sphinx + numpydoc) builds without a single warning and covers the public API."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import pitchbot

DOCS = Path(__file__).resolve().parent.parent / "docs"


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    out = tmp_path / "html"
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(DOCS), str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    api = (out / "api.html").read_text(encoding="utf-8")
    missing = [
        n for n in pitchbot.__all__
        if n != "__version__" and f'id="pitchbot.{n}"' not in api and f'id="pitchbot.api.{n}"' not in api
    ]  # fmt: skip
    assert not missing, f"public names without an API entry: {missing}"
    guide = (out / "guide.html").read_text(encoding="utf-8")
    assert "fig07-search-horizontal.png" in guide
    assert (out / "_images" / "fig07-search-horizontal.png").exists()
    # numpydoc rendered the sections (a docstring that broke would show raw underlines)
    assert "Parameters" in api and "----------" not in api
