"""Searches of a torque family's whole parameter vector, and torque limits marked in an atlas.

``pitchbot search`` grids or samples the *weights* of one robot (:func:`pitchbot.search.run_search`).
A family with free centres or widths (:class:`pitchbot.families.RBFFamily` with
``free_centers``/``free_widths``) has more parameters than a grid can hold (a grid of 8
parameters at 11 levels is 2e8 cells), and every row is a robot of its own; so its search is a
sample of the family's box (:func:`search_family`): ``n`` vectors (scrambled Sobol or uniform
random, seeded, the :class:`~pitchbot.search.grids.SampleSpec` of the box), each simulated
with its own basis and the re-contact check on, written to one Parquet atlas with

* the weight columns ``w1..wN`` and every atlas column (:data:`pitchbot.search.atlas.COLUMNS`),
* the basis columns (``c1..cN`` s, ``sigma1..sigmaN`` s, as free),
* ``peak_torque_Nm``, ``peak_rate_Nm_s`` (the family's peaks over [0, t_end]) and
  ``within_limits`` (the limits are constraints: a throw over one is *marked*, never clipped),
* metadata ``family`` (:meth:`~pitchbot.families.TorqueFamily.to_dict` plus the parameter names)
  and ``limits`` (:meth:`~pitchbot.families.Limits.to_dict`, or null).

:func:`mark_limits` adds the three peak columns and the same metadata to an atlas made by
:func:`~pitchbot.search.run_search` (a fixed basis: the robot's weights are the whole vector).
:func:`family_vectors` reads the parameter vectors back (weights, then basis columns), which is
what the planners seed from (``pitchbot plan --atlas FILE`` with the same family options).
"""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pitchbot.params import ParameterError

__all__ = ["FamilyGrid", "family_vectors", "grid_cells", "mark_limits", "search_family"]

#: Rows simulated between two progress updates of :func:`search_family`.
CHUNK = 500
#: Levels per basis parameter of a notional grid (the message of the cell limit).
BASIS_LEVELS = 11


def grid_cells(family: Any, weight_levels: list[int]) -> int:
    """Cells of a grid over the family's whole vector: the weights' levels times
    :data:`BASIS_LEVELS` per basis parameter (the number a grid would have to simulate)."""
    n = 1
    for k in weight_levels:
        n *= int(k)
    return n * BASIS_LEVELS ** (family.size - family.n_basis)


class FamilyGrid:
    """A grid over a family's whole vector: the weight axes' values, then :data:`BASIS_LEVELS`
    evenly spaced values per basis parameter over its box (for small families only; the CLI
    refuses a grid above ``--max-throws`` cells).  Has the :class:`~pitchbot.search.grids.SampleSpec`
    interface :func:`search_family` uses (``n_weights``, ``n_points``, ``points``, ``to_dict``)."""

    def __init__(self, family: Any, weight_values: list[np.ndarray]) -> None:
        n = family.n_basis
        box = zip(family.lower[n:], family.upper[n:], strict=True)
        self.values = [np.asarray(v, dtype=float) for v in weight_values]
        self.values += [np.linspace(lo, hi, BASIS_LEVELS) for lo, hi in box]

    @property
    def n_weights(self) -> int:
        return len(self.values)

    @property
    def n_points(self) -> int:
        return int(np.prod([len(v) for v in self.values]))

    def points(self, start: int, stop: int) -> np.ndarray:
        idx = np.unravel_index(np.arange(start, stop), [len(v) for v in self.values])
        return np.column_stack([v[i] for v, i in zip(self.values, idx, strict=True)])

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "family-grid",
            "levels": [len(v) for v in self.values],
            "axes": [{"lo": float(v[0]), "hi": float(v[-1]), "n": len(v)} for v in self.values],
            "n_points": self.n_points,
        }


def _peak_columns(family: Any, X: np.ndarray, limits: Any) -> dict[str, np.ndarray]:
    pk = np.zeros((len(X), 2))
    for a in range(0, len(X), 20_000):  # the rbf peak grid is (rows, ~500) per chunk
        pk[a : a + 20_000] = family.peaks_many(X[a : a + 20_000])
    ok = family.feasible(X, limits) if limits is not None else np.ones(len(X), dtype=bool)
    return {"peak_torque_Nm": pk[:, 0], "peak_rate_Nm_s": pk[:, 1], "within_limits": ok}


def _family_meta(family: Any, limits: Any) -> dict[str, Any]:
    return {
        "family": {**family.to_dict(), "parameters": list(family.names), "units": list(family.units)},
        "limits": None if limits is None or not limits.active else limits.to_dict(),
    }


def search_family(
    family: Any,
    spec: Any,
    plane: str = "horizontal",
    out: str | Path = "atlas.parquet",
    limits: Any = None,
    options: Any = None,
    progress: bool = True,
) -> Path:
    """Simulate a sample of a family's parameter box into a Parquet atlas (module docstring).

    Parameters
    ----------
    family : pitchbot.families.TorqueFamily
    spec : pitchbot.search.grids.SampleSpec
        One axis per entry of the family's vector (weights, then centres s, widths s).
    plane : {"horizontal", "vertical"}
    out : path
        The atlas file (written through a temporary name: complete or not at all).
    limits : pitchbot.families.Limits, optional
        Marked in ``within_limits`` and the metadata.
    options : EngineOptions, optional
        The re-contact check is always on (each row is a robot of its own).
    progress : bool
        A progress bar on stderr (when it is a terminal).

    Returns
    -------
    Path
    """
    import dataclasses

    from pitchbot import __version__
    from pitchbot.outputs import output_file
    from pitchbot.params import check_plane
    from pitchbot.search.atlas import FORMAT, FORMAT_VERSION, META_KEY, atlas_schema, batch_table, with_names
    from pitchbot.search.run import _Progress
    from pitchbot.simulate import EngineOptions, simulate_batch

    check_plane(plane)
    if spec.n_weights != family.size:
        raise ParameterError(
            f"the sample has {spec.n_weights} axes but the {family.name} family has {family.size} "
            "parameters; allowed: one axis per parameter"
        )
    options = dataclasses.replace(options or EngineOptions(), recontact=True)
    out = Path(out)
    if out.is_dir():
        raise ParameterError(f"--out {str(out)!r} is a folder; allowed: a file path")
    X = spec.points(0, spec.n_points)
    bar = _Progress(progress, len(X), 0, f"search ({family.name} family, {family.size} parameters)")
    tables = []
    try:
        for a in range(0, len(X), CHUNK):
            part = X[a : a + CHUNK]
            if family.fixed_basis:
                batch = simulate_batch(family.weights(part), family.robot0, plane, options)
                tables.append(batch_table(batch))
            else:
                for x in part:
                    robot, w = family.split(x)
                    tables.append(batch_table(simulate_batch(w[None], robot, plane, options)))
            bar.advance(len(part))
    finally:
        bar.close()
    table = with_names(pa.concat_tables(tables)) if tables else atlas_schema(family.n_basis).empty_table()
    for i, name in enumerate(family.names[family.n_basis :], start=family.n_basis):
        table = table.append_column(pa.field(name, pa.float64()), pa.array(X[:, i]))
    for name, col in _peak_columns(family, X, limits).items():
        table = table.append_column(name, pa.array(col))
    robot0 = family.robot0
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "params": json.loads(json.dumps(robot0.to_dict())),
        "plane": plane,
        "torque_family": {
            "kind": robot0.torque_family,
            "n_weights": family.n_basis,
            "centers_s": list(robot0.rbf_centers),
            "widths_s": list(robot0.rbf_widths),
            "spline_n": robot0.spline_n,
            "torque_gain_Nm": robot0.torque_gain,
            "t_end_s": robot0.t_end,
        },
        "spec": {"label": f"{family.name} family {spec.to_dict().get('kind', 'sample')}",
                 "first": {**spec.to_dict(), "spec": getattr(spec, "text", lambda: "family box")()},
                 "refine": None},  # fmt: skip
        "engine_options": dataclasses.asdict(options),
        "recontact": "checked",
        "version": __version__,
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "n_throws": len(X),
        "backend": {"kind": "in-process"},
        **_family_meta(family, limits),
    }
    from pitchbot.simulate import ENDINGS

    meta["endings"] = list(ENDINGS)
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, default=str).encode()})
    with output_file(out) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return out


def mark_limits(path: str | Path, family: Any, limits: Any) -> Path:
    """Add ``peak_torque_Nm``, ``peak_rate_Nm_s``, ``within_limits`` and the ``family``/``limits``
    metadata to an atlas file of ``family``'s robot (a fixed basis), in place (atomically)."""
    from pitchbot.outputs import output_file
    from pitchbot.search.atlas import META_KEY

    path = Path(path)
    if path.is_dir():
        raise ParameterError(
            "--tau-max/--tau-rate-max with --layout dataset; allowed: --layout file (the limits are "
            "marked in the one atlas file)"
        )
    table = pq.read_table(path)
    meta = json.loads(table.schema.metadata[META_KEY])
    n = family.n_basis
    X = np.stack([table.column(f"w{i + 1}").to_numpy() for i in range(n)], axis=1)
    for name, col in _peak_columns(family, X, limits).items():
        if name in table.column_names:
            table = table.drop_columns([name])
        table = table.append_column(name, pa.array(col))
    meta.update(_family_meta(family, limits))
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, default=str).encode()})
    with output_file(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return path


def family_vectors(path: str | Path, weights: np.ndarray) -> tuple[np.ndarray, dict[str, Any] | None]:
    """(parameter vectors, the atlas's ``family`` metadata or None) of an atlas file.

    The vectors are the weights followed by the basis columns the metadata names (free centres,
    widths); an atlas without family metadata gives its weights.
    """
    from pitchbot.search.atlas import read_meta

    meta = read_meta(path)
    fam = meta.get("family")
    if not isinstance(fam, dict):
        return np.asarray(weights, dtype=float), None
    names = [str(x) for x in fam.get("parameters", [])][int(fam.get("n_basis", 0)) :]
    if not names:
        return np.asarray(weights, dtype=float), fam
    try:
        cols = pq.read_table(path, columns=names)
    except (pa.ArrowException, OSError, KeyError) as exc:
        raise ParameterError(
            f"atlas {str(path)!r}: basis columns {names[0]}.. cannot be read ({str(exc)[:60]})"
        ) from None
    basis = np.stack([cols.column(c).to_numpy() for c in names], axis=1)
    return np.hstack([np.asarray(weights, dtype=float), basis]), fam
