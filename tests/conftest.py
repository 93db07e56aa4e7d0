"""Test-session settings shared by every test module."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

# The planners fall back on an atlas cached in $PITCHBOT_CACHE (default ~/.cache/pitchbot).
# Tests get a cache of their own, shared by the xdist workers of one run (the search
# serialises concurrent builds with a lock), so they neither read nor fill the user's.
_run = os.environ.get("PYTEST_XDIST_TESTRUNUID") or f"pid{os.getpid()}"
os.environ["PITCHBOT_CACHE"] = str(Path(tempfile.gettempdir()) / f"pitchbot-test-cache-{_run}")
