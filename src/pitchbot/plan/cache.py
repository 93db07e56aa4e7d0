"""The cached atlas the planners fall back on when no ``--atlas`` is given.

The cache directory is ``$PITCHBOT_CACHE`` if set, else ``~/.cache/pitchbot``.
The atlas for the parameters in force is
``<cache>/atlas-<hash>.parquet``, where the hash (16 hex digits of SHA-256)
covers the search spec, the robot parameters, the plane, the engine options
and the pitchbot version (:func:`pitchbot.search.run.search_key`), so a
change of any of them builds a new atlas.  It is made once with
:func:`pitchbot.search.run.run_search` on the paper's grid (101,871 throws;
a few seconds on two cores) or, for a torque family with another number of
weights, on 100,000 Sobol samples of the same box, and reused afterwards.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from pitchbot.params import RobotParams, check_plane
from pitchbot.simulate import EngineOptions

__all__ = ["cache_dir", "cached_atlas", "cached_atlas_path", "default_spec"]


def cache_dir() -> Path:
    """``$PITCHBOT_CACHE`` or ``~/.cache/pitchbot`` (not created here)."""
    env = os.environ.get("PITCHBOT_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "pitchbot"


def default_spec(params: RobotParams) -> Any:
    """The search behind the cached atlas: the paper's grid (4 weights) or 100,000 Sobol samples."""
    from pitchbot.search.grids import make_search_spec

    n = params.n_weights
    if n == 4:
        return make_search_spec("paper", n_weights=4)
    grid = "0:1" + (f",-1:1*{n - 1}" if n > 1 else "")
    return make_search_spec(grid, n_weights=n, samples=100_000, sampler="sobol", seed=0)


def cached_atlas_path(params: RobotParams, plane: str, options: EngineOptions | None = None) -> Path:
    """Where the cached atlas for these parameters and plane lives (it may not exist yet)."""
    from pitchbot.search.run import search_key

    check_plane(plane)
    key = search_key(default_spec(params), params, plane, options or EngineOptions())
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    return cache_dir() / f"atlas-{digest}.parquet"


def cached_atlas(
    params: RobotParams,
    plane: str,
    progress: bool = True,
    options: EngineOptions | None = None,
) -> tuple[Any, Path, bool]:
    """Load the cached atlas for ``params`` and ``plane``, building it first if needed.

    Returns
    -------
    atlas : pitchbot.search.atlas.Atlas
    path : Path
    built : bool
        True when this call ran the search.
    """
    from pitchbot.search.atlas import load_atlas
    from pitchbot.search.run import run_search

    path = cached_atlas_path(params, plane, options)
    built = False
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        run_search(default_spec(params), params, plane, path, progress=progress, options=options)
        built = True
    return load_atlas(path, params=params, plane=plane), path, built
