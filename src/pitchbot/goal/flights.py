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

A torque family other than the robot's own (``plan-goal --family ...``) has its own table,
:func:`family_flight_table`, keyed by the family, its limits, the robot and plane and kept as
``goal-family-<plane>-<hash>.npz``: the base atlas's valid throws projected into the family
plus random vectors of the family's box, all simulated with the family's command.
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

__all__ = ["FlightTable", "cache_dir", "cached_atlas", "family_flight_table", "flight_table"]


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


def family_flight_table(
    family: Any,
    plane: str = "vertical",
    base_atlas: Any = None,
    n_project: int = 20_000,
    n_random: int = 2_000,
    seed: int = 0,
    limits: Any = None,
    engine: Any = None,
    cache: str | Path | None = None,
    base_key: Any = None,
    progress: bool = False,
    allow_slip: bool = True,
) -> FlightTable:
    """The flight table of a torque family: its rows are the family's parameter vectors.

    Two sources, simulated with the family's command (the engine of the planners):

    * up to ``n_project`` valid throws of ``base_atlas`` (an atlas of ``family.base``'s own
      command, e.g. the paper's grid; drawn without replacement with ``seed`` when there are
      more), projected into the family (:func:`pitchbot.plan.criterion.project_weights`);
      with ``limits``, the projections above them are added scaled down to 0.999 of them;
    * ``n_random`` vectors drawn uniformly from the family's box (``seed``).

    A row is valid when the disk is released with no re-contact (and, unless ``allow_slip``,
    no slide before its last millisecond) and the command is within ``limits`` (a throw over
    a limit is kept and marked invalid, never clipped).

    Parameters
    ----------
    family : pitchbot.families.TorqueFamily
    plane : {"vertical", "horizontal"}
    base_atlas : Atlas or FlightTable, optional
        Throws of the base robot's own command (None: random vectors only).
    n_project, n_random : int
    seed : int
    limits : pitchbot.families.Limits, optional
    engine : EngineOptions, optional
    cache : path or None
        Folder of the cached table (default :func:`cache_dir`); ``False`` builds it without caching.
    base_key : any JSON-able, optional
        What identifies ``base_atlas`` in the cache key (e.g. its file and size); default:
        the base robot and plane (the cached paper-grid atlas).
    progress : bool
        A status line on stderr while building.
    allow_slip : bool
        Keep throws that slide (finite mu) as valid.

    Returns
    -------
    FlightTable
    """
    from pitchbot import __version__
    from pitchbot.engine import core
    from pitchbot.plan.criterion import Evaluator, project_weights, scale_into_limits
    from pitchbot.simulate import BatchSimulator, EngineOptions

    check_plane(plane)
    lim = limits if limits is not None and getattr(limits, "active", False) else None
    key = {
        "family": family.to_dict(),
        "robot": family.robot0.to_dict(),
        "base": base_key if base_key is not None else family.base.to_dict(),
        "has_base": base_atlas is not None,
        "plane": plane,
        "limits": None if lim is None else lim.to_dict(),
        "n_project": int(n_project),
        "n_random": int(n_random),
        "seed": int(seed),
        "engine": None if engine is None else repr(engine),
        "allow_slip": bool(allow_slip),
        "version": __version__,
    }
    digest = hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()[:16]
    path = None
    if cache is not False:
        folder = Path(cache) if cache is not None else cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"goal-family-{plane}-{digest}.npz"
        if path.is_file():
            try:
                with np.load(path) as z:
                    return FlightTable(*(np.array(z[k]) for k in _TABLE_KEYS))
            except (OSError, KeyError, ValueError):
                pass  # a damaged file: built again below
    if progress:
        from pitchbot.progress import status

        status(f"simulating the flight table of the {family.name} family ({family.size} parameters), once")
    rng = np.random.default_rng(seed)
    options = engine or EngineOptions()
    parts: list[np.ndarray] = []
    outs: list[np.ndarray] = []
    if base_atlas is not None and n_project > 0:
        base = base_atlas if isinstance(base_atlas, FlightTable) else flight_table(base_atlas)
        rows = np.flatnonzero(base.valid)
        if rows.size > n_project:
            rows = np.sort(rng.choice(rows, size=int(n_project), replace=False))
        Xp = project_weights(family, base.weights[rows]) if rows.size else None
        if Xp is not None:
            if lim is not None:
                Xp = np.vstack([Xp, scale_into_limits(family, Xp, lim)])
            # every projection has the family's default basis: one batch of one robot
            sim = BatchSimulator(family.robot(family.initial()), plane, options)
            parts.append(Xp)
            outs.append(sim.run(family.weights(Xp))[1])
    if n_random > 0:
        Xr = family.sample(rng, n_random)
        ev = Evaluator(family.robot0, plane, options, True, True, family=family)
        parts.append(Xr)
        outs.append(ev.outputs(Xr))
    if not parts:
        z = np.zeros(0)
        return FlightTable(np.zeros((0, family.size)), z, z, z, z, z, np.zeros(0, dtype=bool))
    X = np.vstack(parts)
    out = np.vstack(outs)
    st = out[:, core.O_STATUS].astype(int)
    valid = (st >= 0) & (st <= 2) & (out[:, core.O_RECONTACT] == 0.0) & np.isfinite(out[:, core.O_VX])
    if lim is not None:
        valid &= family.feasible(X, lim)
    if not allow_slip:
        from pitchbot.simulate import slipped

        valid &= ~slipped(out[:, core.O_T_SLIDE], out[:, core.O_T_RELEASE], st, family.robot0)
    nan = ~((st >= 0) & (st <= 2))
    which = (core.O_T_RELEASE, core.O_X, core.O_Y, core.O_VX, core.O_VY)
    cols = [np.where(nan, np.nan, out[:, c]) for c in which]
    table = FlightTable(X, *cols, valid)
    if path is not None:
        from pitchbot.outputs import output_file

        with output_file(path) as tmp:
            with tmp.open("wb") as fh:
                np.savez(fh, **{k: getattr(table, k) for k in _TABLE_KEYS})
    return table


_TABLE_KEYS = ("weights", "t_release", "x", "y", "vx", "vy", "valid")
