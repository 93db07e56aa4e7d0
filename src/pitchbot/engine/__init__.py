"""The numerical engine: the compiled hybrid integrator (:mod:`pitchbot.engine.core`),
its Butcher tableau (:mod:`pitchbot.engine.tableau`) and the slow scipy reference
(:mod:`pitchbot.engine.reference`)."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

__all__ = ["engine_fingerprint"]


@functools.cache
def engine_fingerprint() -> str:
    """A short hash of the source of everything that decides a throw's numbers.

    It covers the compiled engine, the contact models, the torque command and
    the parameter packing, so stored results (cached atlases, resumable search
    parts) made by other code are not mistaken for this code's, even within one
    pitchbot version.
    """
    root = Path(__file__).resolve().parent.parent
    files = sorted(
        [*root.joinpath("engine").glob("core.py"), *root.joinpath("engine").glob("tableau.py"),
         *root.joinpath("models").glob("*.py"), root / "torque.py", root / "params.py",
         root / "hybrid.py"]
    )  # fmt: skip
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]
