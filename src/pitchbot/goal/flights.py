"""Flights of many throws: the table the goal planner screens, and where it comes from.

A :class:`FlightTable` holds, per throw, the weights and the release state
(time, position, velocity) with a validity mask (released, no re-contact
before ``t_end``, no slip against ``mu``).  It is built from a stored atlas
(:func:`pitchbot.search.load_atlas`), from any :class:`pitchbot.BatchResult`,
or by :func:`cached_atlas`, which runs the global search
(:func:`pitchbot.search.run_search`) once per robot, plane and grid and keeps
the Parquet atlas in the cache folder: ``$PITCHBOT_CACHE`` if set, else
``~/.cache/pitchbot``.  The paper's grid goes through the planners' cache
(:mod:`pitchbot.plan.cache`, ``atlas-<hash>.parquet``), so ``pitchbot plan`` and
``pitchbot plan-goal`` share one atlas per robot and plane; other grids are kept
as ``goal-atlas-<plane>-<hash>.parquet``.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.params import RobotParams, check_plane

__all__ = ["FlightTable", "cache_dir", "cached_atlas", "flight_table"]


def cache_dir() -> Path:
    """The cache folder: ``$PITCHBOT_CACHE`` or ``~/.cache/pitchbot`` (created)."""
    root = os.environ.get("PITCHBOT_CACHE") or str(Path.home() / ".cache" / "pitchbot")
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


@dataclass
class FlightTable:
    """Release states of many throws.

    Attributes
    ----------
    weights : (N, n_weights)
    t_release : (N,) s
    x, y, vx, vy : (N,) m, m/s (NaN if not released)
    valid : (N,) bool
        Released, no re-contact before t_end (and no slip unless allowed).
    """

    weights: np.ndarray
    t_release: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    valid: np.ndarray

    def __len__(self) -> int:
        return int(self.valid.shape[0])


def flight_table(source: Any, allow_slip: bool = True) -> FlightTable:
    """A :class:`FlightTable` from an Atlas, a BatchResult or any object with the same arrays.

    ``allow_slip`` false also drops throws flagged ``slip`` (they slide before their
    last millisecond; only possible with a finite mu).  An atlas searched without
    the re-contact check is checked first (:func:`pitchbot.plan.planner.completed_atlas`).
    """
    from pitchbot.plan.planner import completed_atlas

    source = completed_atlas(source)
    status = np.asarray(source.status).astype(int)
    v = np.asarray(source.vx, dtype=float)
    valid = (status >= 0) & (status <= 2) & np.isfinite(v)
    for flag in ("recontact",) if allow_slip else ("recontact", "slip"):
        arr = getattr(source, flag, None)
        if arr is not None:
            valid &= ~np.asarray(arr, dtype=bool)
    return FlightTable(
        weights=np.asarray(source.weights, dtype=float),
        t_release=np.asarray(source.t_release, dtype=float),
        x=np.asarray(source.x, dtype=float),
        y=np.asarray(source.y, dtype=float),
        vx=np.asarray(source.vx, dtype=float),
        vy=np.asarray(source.vy, dtype=float),
        valid=valid,
    )


def cached_atlas(
    params: RobotParams,
    plane: str = "vertical",
    grid: str = "paper",
    progress: bool = False,
    cache: str | Path | None = None,
):
    """The atlas of ``grid`` for this robot and plane, searched once and cached.

    Parameters
    ----------
    params : RobotParams
    plane : {"vertical", "horizontal"}
    grid : str
        ``paper`` (101,871 throws, a few seconds) or a SPEC such as ``0:1:0.25,-1:1:0.25*3``
        (see :func:`pitchbot.search.make_search_spec`).
    progress : bool
        Progress bar on stderr while searching.
    cache : path, optional
        Folder (default :func:`cache_dir`).

    Returns
    -------
    pitchbot.search.Atlas
    """
    from pitchbot import __version__
    from pitchbot.search import load_atlas, make_search_spec, run_search

    check_plane(plane)
    if grid == "paper" and cache is None:
        # the planners' own cache (pitchbot.plan.cache): one atlas per robot and plane, shared
        from pitchbot.plan.cache import cached_atlas as plan_cached_atlas

        return plan_cached_atlas(params, plane, progress=progress)[0]
    spec = make_search_spec(grid, n_weights=params.n_weights)
    key = {"params": params.to_dict(), "plane": plane, "spec": spec.to_dict(), "version": __version__}
    digest = hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()[:16]
    folder = Path(cache) if cache is not None else cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"goal-atlas-{plane}-{digest}.parquet"
    if not path.is_file():
        run_search(spec, params, plane, out=path, progress=progress)
    return load_atlas(path, params=params, plane=plane)
