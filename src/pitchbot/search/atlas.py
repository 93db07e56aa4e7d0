"""The atlas: the global search's table of throws, on disk as Parquet.

One row per throw, in search order.  Columns (units):

============================ ======== ==============================================
``w1`` .. ``wn``             -        torque weights (n = the torque family's size)
``status``                   int8     :class:`pitchbot.Status` value
``t_release``                s        release time (end time when not released)
``v``                        m/s      release speed (NaN if not released)
``direction_deg``            deg      release direction d_b in [0, 360)
``omega_deg_s``              deg/s    spin, positive clockwise
``x``, ``y``                 m        release position of the disk centre
``vx``, ``vy``               m/s      release velocity
``final_mode``               int8     last contact mode (:class:`pitchbot.Mode`)
``n_modes``                  int8     length of the mode sequence
``peak_friction_ratio``      -        largest |f_t| / f_n the throw needs (mu while sliding)
``slip``                     bool     the disk slides before the last 1 ms before release
                                      (finite mu; always false at mu = inf)
``recontact``                bool     the link met the disk after a candidate release
                                      (flagged, continued through, or never free)
``stage``                    int8     0 first stage, 1 refinement
``ending``                   int8     how the throw ended: index into
                                      :data:`pitchbot.simulate.ENDINGS` (clean,
                                      after-recontact, recontact, no-clean-release,
                                      left-at-rest, failed); the labels are in the
                                      metadata under ``endings``
``status_name``              category ``status`` as its name ("released-fingertip", ...)
``final_mode_name``          category ``final_mode`` as its name ("fingertip", ...)
``work_J``                   J        the motor's work up to release
``kinetic_release_J``        J        kinetic energy of link and disk at release
``potential_change_J``       J        potential energy change (vertical plane)
``dissipated_J``             J        lost to sliding friction and plastic impacts
``slide_time_s``             s        time spent sliding
``link_angle_release``       rad      link angle at release (NaN if not released)
``link_rate_release``        rad/s    link rate at release (NaN if not released)
``recontact_checked``        bool     the post-release re-contact check ran for this row
                                      (False: ``pitchbot search`` without ``--recontact``,
                                      for released throws and disks left at rest; their
                                      ``ending`` is ``unchecked``, never ``clean``)
============================ ======== ==============================================

Re-contact: ``pitchbot search`` skips the post-release re-contact check unless
``--recontact`` is given (it is about a quarter of every throw).  The metadata's
``recontact`` field says which (``"checked"``, ``"unchecked"``), so does
``pitchbot atlas info``; :meth:`Atlas.check_recontact` runs the check afterwards
from the stored release states (and re-runs in full the rows the link meets
again), which the planners do for the seeds they use.

An atlas is one Parquet file or, for searches too big to merge into one file
(``pitchbot search --layout dataset``), a partitioned Parquet dataset: a
folder of part files (``s0-<start>-<stop>.parquet``, in row order by name)
with the metadata in ``_common_metadata``; :func:`load_atlas`,
:func:`read_meta` and ``pitchbot atlas info`` read both, and so do pandas
and pyarrow (``pandas.read_parquet(folder)``).

Only ``clean`` throws (released, the disk separated, the link never met it
again) are offered by :meth:`Atlas.nearest` with ``exclude_recontact`` and by
the planners' seeds.  An atlas written before the ``ending`` column existed
is read with it derived from ``status`` and ``recontact``; one written before
the energy columns (:class:`pitchbot.simulate.EnergyAccount`) loads with None
for them.

The two ``*_name`` columns are dictionary-encoded strings (pandas reads them as
``category``), so an atlas reads on its own without pitchbot::

    import pandas as pd
    df = pd.read_parquet("paper.parquet")
    df.groupby("status_name", observed=True).size()
    df[df.status_name == "released-fingertip"][["v", "direction_deg", "omega_deg_s"]]

Their dictionaries hold every name of :class:`pitchbot.Status` and
:class:`pitchbot.Mode` in code order, so the category's codes equal the integer
columns.  Atlases written before these columns existed load as before.

The file's schema metadata (key ``pitchbot.atlas``, JSON) holds the robot
parameters, plane, torque family, search spec, engine options, pitchbot
version and date, so an atlas describes itself; pandas and pyarrow open it
directly (``pandas.read_parquet(path)``).

Planners query it with :meth:`Atlas.nearest`, which ranks throws by the
paper's criterion (eq. 9)::

    J = K_v |v_d - v| + K_d |d_d - d_b| + K_w |w_d - w|,  K = (100, 10, 0.1)

an L1 distance on the scaled coordinates (100 v, 10 d_b, 0.1 w), hence a
:class:`scipy.spatial.cKDTree` with ``p=1``.  The direction difference is
taken on the circle (wrapped to [-180, 180)): the tree is queried at the
target and at its copies shifted by +-360 deg and the best J per throw is
kept, which is exact.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pitchbot.hybrid import Mode, Status
from pitchbot.params import ParameterError, RobotParams, check_plane

__all__ = [
    "Atlas",
    "J_WEIGHTS",
    "META_KEY",
    "COLUMNS",
    "NAME_COLUMNS",
    "atlas_info",
    "criterion",
    "dataset_files",
    "load_atlas",
    "read_meta",
    "batch_table",
    "atlas_schema",
]

#: The paper's criterion weights (eq. 9): K_v per m/s, K_d per deg, K_w per deg/s.
J_WEIGHTS: tuple[float, float, float] = (100.0, 10.0, 0.1)

META_KEY = b"pitchbot.atlas"
FORMAT = "pitchbot-atlas"
FORMAT_VERSION = 1

#: Result columns after the weights, with their Arrow types and units.
COLUMNS: dict[str, tuple[pa.DataType, str]] = {
    "status": (pa.int8(), "pitchbot.Status"),
    "t_release": (pa.float64(), "s"),
    "v": (pa.float64(), "m/s"),
    "direction_deg": (pa.float64(), "deg"),
    "omega_deg_s": (pa.float64(), "deg/s clockwise"),
    "x": (pa.float64(), "m"),
    "y": (pa.float64(), "m"),
    "vx": (pa.float64(), "m/s"),
    "vy": (pa.float64(), "m/s"),
    "final_mode": (pa.int8(), "pitchbot.Mode"),
    "n_modes": (pa.int8(), "-"),
    "peak_friction_ratio": (pa.float64(), "-"),
    "slip": (pa.bool_(), "-"),
    "recontact": (pa.bool_(), "-"),
    "stage": (pa.int8(), "0 first stage, 1 refinement"),
    "ending": (pa.int8(), "index into pitchbot.simulate.ENDINGS"),
    "work_J": (pa.float64(), "J"),
    "kinetic_release_J": (pa.float64(), "J"),
    "potential_change_J": (pa.float64(), "J"),
    "dissipated_J": (pa.float64(), "J"),
    "slide_time_s": (pa.float64(), "s"),
    "link_angle_release": (pa.float64(), "rad"),
    "link_rate_release": (pa.float64(), "rad/s"),
    "recontact_checked": (pa.bool_(), "-"),
}
#: Atlas columns taken from a BatchResult attribute of another name.
_BATCH_ATTRIBUTE = {
    "work_J": "work",
    "kinetic_release_J": "kinetic_release",
    "potential_change_J": "potential_change",
    "dissipated_J": "dissipated",
    "slide_time_s": "slide_time",
    "link_angle_release": "link_angle",
    "link_rate_release": "link_rate",
}
# derived (ending; recontact_checked True) or None (the energy account, the link state) when an
# older atlas lacks them
OPTIONAL_COLUMNS = ("ending", "recontact_checked", *_BATCH_ATTRIBUTE)


#: Name columns (dictionary-encoded strings) added after :data:`COLUMNS`: name -> (code column, enum).
NAME_COLUMNS: dict[str, tuple[str, type]] = {
    "status_name": ("status", Status),
    "final_mode_name": ("final_mode", Mode),
}


def _dictionary(enum: type) -> pa.Array:
    """The labels of an IntEnum indexed by code 0..max (an unused code reads "code-K")."""
    by_code = {int(m): m.label for m in enum}  # type: ignore[attr-defined]
    return pa.array([by_code.get(k, f"code-{k}") for k in range(max(by_code) + 1)], pa.string())


def name_column(codes: np.ndarray, enum: type) -> pa.DictionaryArray:
    """Integer codes as a dictionary-encoded column of their labels (codes index the dictionary)."""
    from pitchbot.columns import arrow_array, arrow_strings

    by_code = {int(m): m.label for m in enum}  # type: ignore[attr-defined]
    labels = arrow_strings([by_code.get(k, f"code-{k}") for k in range(max(by_code) + 1)])
    return pa.DictionaryArray.from_arrays(arrow_array(np.asarray(codes, dtype=np.int8)), labels)


def with_names(table: pa.Table) -> pa.Table:
    """``table`` with the :data:`NAME_COLUMNS` appended (or rebuilt) from the code columns."""
    for name, (code, enum) in NAME_COLUMNS.items():
        if name in table.column_names:
            table = table.drop_columns([name])
        from pitchbot.columns import numpy_codes

        col = name_column(numpy_codes(table.column(code)), enum)
        table = table.append_column(pa.field(name, col.type), col)
    return table


def weight_names(n_weights: int) -> list[str]:
    return [f"w{i + 1}" for i in range(n_weights)]


def atlas_schema(n_weights: int, meta: dict[str, Any] | None = None) -> pa.Schema:
    """The Arrow schema of an atlas with ``n_weights`` weights (and its metadata)."""
    fields = [pa.field(n, pa.float64()) for n in weight_names(n_weights)]
    fields += [pa.field(n, t) for n, (t, _) in COLUMNS.items()]
    fields += [pa.field(n, pa.dictionary(pa.int8(), pa.string())) for n in NAME_COLUMNS]
    schema = pa.schema(fields)
    if meta is not None:
        from pitchbot.simulate import ENDINGS

        meta = {**meta, "endings": list(ENDINGS)}
        schema = schema.with_metadata({META_KEY: json.dumps(meta).encode()})
    return schema


_NUMPY_TYPES = {pa.float64(): np.float64, pa.int8(): np.int8, pa.bool_(): np.bool_}


def batch_table(batch: Any, stage: int = 0) -> pa.Table:
    """A :class:`pitchbot.BatchResult` as atlas rows (no metadata)."""
    n_w = batch.weights.shape[1]
    cols: dict[str, np.ndarray] = {n: batch.weights[:, i] for i, n in enumerate(weight_names(n_w))}
    for name in COLUMNS:
        if name == "stage":
            cols[name] = np.full(len(batch), stage, dtype=np.int8)
        else:
            value = getattr(batch, _BATCH_ATTRIBUTE.get(name, name))
            cols[name] = np.full(len(batch), np.nan) if value is None else np.asarray(value)
    # from buffers, not pa.array: pa.array of a numpy array imports pandas (seconds under load)
    from pitchbot.columns import arrow_array

    types = {**dict.fromkeys(weight_names(n_w), pa.float64()), **{n: t for n, (t, _) in COLUMNS.items()}}
    arrays: dict[str, Any] = {
        n: arrow_array(np.asarray(cols[n], dtype=_NUMPY_TYPES[types[n]])) for n in cols
    }
    for name, (code, enum) in NAME_COLUMNS.items():
        arrays[name] = name_column(cols[code], enum)
    return pa.Table.from_pydict(arrays, schema=atlas_schema(n_w))


def criterion(
    v: np.ndarray | float,
    direction_deg: np.ndarray | float,
    omega_deg_s: np.ndarray | float,
    target: tuple[float, float, float],
) -> np.ndarray:
    """The paper's J (eq. 9) of throws against a target, direction difference on the circle.

    Parameters
    ----------
    v : m/s;  direction_deg : deg;  omega_deg_s : deg/s clockwise
    target : (v_d m/s, d_d deg, omega_d deg/s)

    Returns
    -------
    J : array (NaN where a throw was not released)
    """
    kv, kd, kw = J_WEIGHTS
    dd = (np.asarray(direction_deg, dtype=float) - target[1] + 180.0) % 360.0 - 180.0
    return (
        kv * np.abs(np.asarray(v, dtype=float) - target[0])
        + kd * np.abs(dd)
        + kw * np.abs(np.asarray(omega_deg_s, dtype=float) - target[2])
    )


@dataclass
class Atlas:
    """An atlas in memory: one array per column, row i = throw i.

    Attributes
    ----------
    weights : (N, n_weights) array
    status, final_mode, n_modes, stage : (N,) int8
    t_release, v, direction_deg, omega_deg_s, x, y, vx, vy, peak_friction_ratio : (N,) float
        s, m/s, deg, deg/s (clockwise), m, m, m/s, m/s, -
    slip, recontact : (N,) bool
    ending : (N,) int8, index into :data:`pitchbot.simulate.ENDINGS`
    work_J, kinetic_release_J, potential_change_J, dissipated_J : (N,) float, J
    slide_time_s : (N,) float, s
    link_angle_release, link_rate_release : (N,) float, rad, rad/s (None in older atlases)
    recontact_checked : (N,) bool, the re-contact check ran (see :meth:`check_recontact`)
    meta : dict
        params, plane, torque_family, spec, engine_options, version, date, ...
    path : Path or None
    """

    weights: np.ndarray
    status: np.ndarray
    t_release: np.ndarray
    v: np.ndarray
    direction_deg: np.ndarray
    omega_deg_s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    final_mode: np.ndarray
    n_modes: np.ndarray
    peak_friction_ratio: np.ndarray
    slip: np.ndarray
    recontact: np.ndarray
    stage: np.ndarray
    meta: dict[str, Any]
    path: Path | None = None
    ending: np.ndarray | None = None
    work_J: np.ndarray | None = None
    kinetic_release_J: np.ndarray | None = None
    potential_change_J: np.ndarray | None = None
    dissipated_J: np.ndarray | None = None
    slide_time_s: np.ndarray | None = None
    link_angle_release: np.ndarray | None = None
    link_rate_release: np.ndarray | None = None
    recontact_checked: np.ndarray | None = None
    _trees: dict[Any, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.recontact_checked is None:
            self.recontact_checked = np.ones(len(self.status), dtype=bool)
        if self.ending is None:
            from pitchbot.simulate import throw_ending

            n = len(self.status)
            self.ending = np.atleast_1d(
                throw_ending(self.status, self.recontact, np.zeros(n), np.zeros(n), self.recontact_checked)
            )

    @property
    def fully_checked(self) -> bool:
        """True when every row had the post-release re-contact check."""
        return bool(np.all(self.recontact_checked))

    def check_recontact(self, rows: np.ndarray | None = None) -> Atlas:
        """The atlas with the re-contact check run on its unchecked rows (the second pass).

        Each unchecked released row is checked from its stored release state
        (``t_release``, ``link_angle_release``, ``link_rate_release``, ``x``, ``y``,
        ``vx``, ``vy``); rows the link meets again, and disks left at rest, are re-run
        in full with the check on (with ``on_recontact="continue"`` their status,
        release and ending change).  The rows then equal those of a search with
        ``--recontact``.

        Parameters
        ----------
        rows : (m,) int array, optional
            Only these rows (default: every unchecked row).

        Returns
        -------
        Atlas
            A new atlas (this one is not changed); its ``meta["recontact"]`` says
            ``"checked"`` once no row is left unchecked.
        """
        import dataclasses

        from pitchbot.simulate import EngineOptions, recheck_rows, simulate_batch, throw_ending

        todo = np.flatnonzero(~np.asarray(self.recontact_checked, dtype=bool))
        if rows is not None:
            todo = np.intersect1d(todo, np.asarray(rows, dtype=np.int64))
        n = len(self)
        new = {
            f.name: (v.copy() if isinstance(v, np.ndarray) and v.shape[:1] == (n,) else v)
            for f in dataclasses.fields(self)
            if f.name != "_trees"
            for v in [getattr(self, f.name)]
        }
        new["meta"] = dict(self.meta)
        if todo.size:
            known = {f.name for f in dataclasses.fields(EngineOptions)}
            opts = {k: v for k, v in (self.meta.get("engine_options") or {}).items() if k in known}
            options = EngineOptions(**{**opts, "recontact": True})
            params, plane = self.params, self.plane
            if self.link_angle_release is None or self.link_rate_release is None:
                rerun = todo  # an atlas without the link state: re-run every row in full
            else:
                rerun = todo[
                    recheck_rows(
                        self.weights[todo], self.status[todo], self.t_release[todo],
                        self.link_angle_release[todo], self.link_rate_release[todo], self.x[todo],
                        self.y[todo], self.vx[todo], self.vy[todo], params, plane, options,
                    )  # fmt: skip
                ]
            if rerun.size:
                again = batch_table(simulate_batch(self.weights[rerun], params, plane, options))
                for name in COLUMNS:
                    if name == "stage" or new.get(name) is None:
                        continue
                    new[name][rerun] = again.column(name).to_numpy(zero_copy_only=False)
            new["recontact_checked"][todo] = True
            # rows checked without a re-run keep their first-pass result; a released one
            # flagged re-contact there went through impacts before its release (continue)
            kept = np.setdiff1d(todo, rerun)
            flagged = np.asarray(new["recontact"][kept], dtype=np.int64)
            new["ending"][kept] = throw_ending(new["status"][kept], False, flagged, flagged)
        if bool(np.all(new["recontact_checked"])):
            new["meta"]["recontact"] = "checked"
        return Atlas(**new)

    @property
    def clean(self) -> np.ndarray:
        """(N,) bool: released, the disk separated and the link never met it again."""
        from pitchbot.simulate import ENDINGS

        return self.ending == ENDINGS.index("clean")

    def __len__(self) -> int:
        return int(self.status.shape[0])

    @property
    def released(self) -> np.ndarray:
        """(N,) bool: the disk left the link."""
        return self.status <= int(Status.RELEASED_FINGERTIP)

    @property
    def n_weights(self) -> int:
        return int(self.weights.shape[1])

    @property
    def plane(self) -> str:
        return str(self.meta["plane"])

    @property
    def params(self) -> RobotParams:
        """The robot parameters the atlas was made with."""
        return RobotParams.from_mapping(self.meta["params"])

    @property
    def release_state(self) -> np.ndarray:
        """(N, 3) array of (v m/s, d_b deg, omega deg/s)."""
        return np.stack([self.v, self.direction_deg, self.omega_deg_s], axis=1)

    def _tree(self, released_only: bool, exclude_recontact: bool):
        key = (released_only, exclude_recontact)
        if key not in self._trees:
            from scipy.spatial import cKDTree

            mask = self.released & np.isfinite(self.v)
            if exclude_recontact:
                mask &= ~self.recontact & self.clean
            idx = np.flatnonzero(mask)
            kv, kd, kw = J_WEIGHTS
            pts = np.stack(
                [kv * self.v[idx], kd * self.direction_deg[idx], kw * self.omega_deg_s[idx]], axis=1
            )
            self._trees[key] = (cKDTree(pts) if idx.size else None, idx)
        return self._trees[key]

    def nearest(
        self,
        target: tuple[float, float, float],
        k: int = 5,
        released_only: bool = True,
        exclude_recontact: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` throws with the smallest J (eq. 9) to a target.

        Parameters
        ----------
        target : (v_d m/s, d_d deg, omega_d deg/s clockwise)
        k : int
            How many throws (fewer if the atlas holds fewer candidates).
        released_only : bool
            Only released throws (a throw that was not released has no release
            state, so it is never returned either way; kept for clarity).
        exclude_recontact : bool
            Leave out throws whose disk the link touches again after release.

        Returns
        -------
        idx : (m,) int array
            Row numbers in the atlas, best first.
        J : (m,) float array
            Their criterion values, ascending.
        """
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise ParameterError(f"k = {k!r}; allowed: an integer >= 1")
        v_d, d_d, w_d = (float(x) for x in target)
        if not all(math.isfinite(x) for x in (v_d, d_d, w_d)):
            raise ParameterError(f"target {target!r}; allowed: three finite numbers (v, d_b, omega)")
        tree, idx = self._tree(released_only, exclude_recontact)
        if tree is None:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        kq = int(min(k, idx.size))
        kv, kd, kw = J_WEIGHTS
        d0 = d_d % 360.0
        best: dict[int, float] = {}
        for shift in (0.0, -360.0, 360.0):
            q = np.array([kv * v_d, kd * (d0 + shift), kw * w_d])
            dist, pos = tree.query(q, k=kq, p=1)
            for dj, pj in zip(np.atleast_1d(dist), np.atleast_1d(pos), strict=True):
                if np.isfinite(dj):
                    row = int(idx[pj])
                    if dj < best.get(row, math.inf):
                        best[row] = float(dj)
        rows = sorted(best, key=lambda r: (best[r], r))[:kq]
        out_idx = np.array(rows, dtype=np.int64)
        # recompute exactly (the tree's sums may differ in the last bit)
        J = criterion(self.v[out_idx], self.direction_deg[out_idx], self.omega_deg_s[out_idx], (v_d, d0, w_d))
        order = np.lexsort((out_idx, J))
        return out_idx[order], J[order]

    def within(
        self,
        target: tuple[float, float, float],
        J_max: float,
        exclude_recontact: bool = False,
    ) -> np.ndarray:
        """Row numbers of the released throws with J < ``J_max`` (sorted by row)."""
        tree, idx = self._tree(True, exclude_recontact)
        if tree is None:
            return np.zeros(0, dtype=np.int64)
        kv, kd, kw = J_WEIGHTS
        v_d, d_d, w_d = (float(x) for x in target)
        found: set[int] = set()
        for shift in (0.0, -360.0, 360.0):
            q = np.array([kv * v_d, kd * (d_d % 360.0 + shift), kw * w_d])
            found.update(tree.query_ball_point(q, r=float(J_max), p=1))
        rows = np.array(sorted(int(idx[p]) for p in found), dtype=np.int64)
        if rows.size:
            J = criterion(self.v[rows], self.direction_deg[rows], self.omega_deg_s[rows], (v_d, d_d, w_d))
            rows = rows[J < J_max]
        return rows

    def to_pandas(self) -> Any:
        """The atlas as a :class:`pandas.DataFrame`, one row a throw (needs pandas).

        Columns ``w1`` .. ``wn`` and :data:`COLUMNS` with their units (``v`` m/s,
        ``direction_deg`` deg, ``omega_deg_s`` deg/s clockwise, ...); integer enum
        columns (``status``, ``final_mode``) become categoricals of their labels
        (``"released-fingertip"``, ``"fingertip"``), every label a category.
        ``df.attrs["pitchbot.atlas"]`` holds the metadata.
        """
        import pandas as pd

        from pitchbot.columns import ENUM_COLUMNS, _codes, _enum

        data: dict[str, Any] = {n: self.weights[:, i] for i, n in enumerate(weight_names(self.n_weights))}
        for name in COLUMNS:
            values = getattr(self, name)
            if name in ENUM_COLUMNS and np.issubdtype(np.asarray(values).dtype, np.integer):
                members = list(_enum(name))
                values = pd.Categorical.from_codes(_codes(values, members), [m.label for m in members])
            data[name] = values
        df = pd.DataFrame(data)
        df.attrs["pitchbot.atlas"] = self.meta
        return df


#: The file of a partitioned atlas that holds its schema and metadata.
DATASET_META = "_common_metadata"


def dataset_files(path: str | Path) -> list[Path]:
    """The part files of a partitioned atlas, in row order (sorted names; ``_*`` and ``.*`` left out)."""
    path = Path(path)
    return sorted(
        p
        for p in path.iterdir()
        if p.suffix == ".parquet" and not p.name.startswith(("_", ".")) and p.is_file()
    )


def read_meta(path: str | Path) -> dict[str, Any]:
    """The metadata of an atlas (a file, or a partitioned dataset folder), without reading its rows.

    Raises
    ------
    ParameterError
        The file is missing, not Parquet, or not a pitchbot atlas.
    """
    path = Path(path)
    where = path
    if path.is_dir():
        where = path / DATASET_META
        if not where.is_file():
            raise ParameterError(
                f"{str(path)!r} is a folder without {DATASET_META}; allowed: an atlas file or an atlas "
                "dataset folder from pitchbot search --layout dataset"
            )
    elif not path.is_file():
        raise ParameterError(f"atlas file {str(path)!r} does not exist; allowed: a file from pitchbot search")
    try:
        schema = pq.read_schema(where)
    except (pa.ArrowException, OSError) as exc:
        raise ParameterError(
            f"{str(path)!r} is not an atlas: not a Parquet file ({str(exc).splitlines()[0][:80]})"
        ) from None
    raw = (schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise ParameterError(f"{str(path)!r} is not an atlas: a Parquet file without pitchbot metadata")
    try:
        meta = json.loads(raw)
    except ValueError:
        raise ParameterError(f"{str(path)!r} is not an atlas: its pitchbot metadata is not JSON") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ParameterError(f"{str(path)!r} is not an atlas: unknown metadata format")
    if meta.get("format_version", 0) > FORMAT_VERSION:
        raise ParameterError(
            f"atlas {str(path)!r} has format version {meta.get('format_version')}; "
            f"allowed: <= {FORMAT_VERSION} (upgrade pitchbot)"
        )
    return meta


def _fmt(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def check_meta(meta: dict[str, Any], path: str | Path, params: RobotParams | None, plane: str | None) -> None:
    """Raise ParameterError if the atlas was made with other parameters or another plane."""
    if plane is not None:
        check_plane(plane)
        if meta.get("plane") != plane:
            raise ParameterError(
                f"atlas {str(path)!r} was made in the {meta.get('plane')} plane, not the {plane} plane "
                "asked for; rebuild it with pitchbot search --plane " + plane
            )
    if params is not None:
        asked = json.loads(json.dumps(params.to_dict()))
        made = meta.get("params", {})
        for name, value in asked.items():
            if made.get(name) != value:
                raise ParameterError(
                    f"atlas {str(path)!r} was made with {name} = {_fmt(made.get(name))}, not "
                    f"{_fmt(value)} as asked; rebuild it with pitchbot search or drop the --config/--set"
                )


def _check_meta_values(meta: dict[str, Any], path: Path) -> None:
    """The numbers and names of an atlas's metadata, as :func:`load_atlas` and its users need them."""
    where = f"atlas {str(path)!r}: metadata"
    if meta.get("plane") not in ("horizontal", "vertical"):
        plane = str(meta.get("plane"))[:40]
        raise ParameterError(f"{where} plane is {plane!r}; allowed: horizontal, vertical")
    if not isinstance(meta.get("params"), dict):
        raise ParameterError(f"{where} params is not a table; allowed: an atlas written by pitchbot search")
    try:
        RobotParams.from_mapping(meta["params"])
    except ParameterError as exc:
        raise ParameterError(f"{where} params: {exc}") from None
    if not isinstance(meta.get("spec", {}), dict):
        raise ParameterError(f"{where} spec is not a table; allowed: an atlas written by pitchbot search")


def load_atlas(
    path: str | Path,
    params: RobotParams | None = None,
    plane: str | None = None,
) -> Atlas:
    """Open an atlas file.

    Parameters
    ----------
    path : str or Path
    params : RobotParams, optional
        If given, the atlas must have been made with exactly these parameters.
    plane : {"horizontal", "vertical"}, optional
        If given, the atlas must be of this plane.

    Raises
    ------
    ParameterError
        Not an atlas, or made with other parameters / another plane.
    """
    path = Path(path)
    meta = read_meta(path)
    _check_meta_values(meta, path)
    check_meta(meta, path, params, plane)
    try:
        if path.is_dir():
            n_w = int(meta["torque_family"]["n_weights"])
            pieces = [pq.ParquetFile(f).read().replace_schema_metadata(None) for f in dataset_files(path)]
            table = pa.concat_tables(pieces) if pieces else atlas_schema(n_w).empty_table()
        else:  # ParquetFile, not pq.read_table (pyarrow.dataset, which imports pandas)
            table = pq.ParquetFile(path).read()
    except (pa.ArrowException, OSError) as exc:
        raise ParameterError(f"atlas {str(path)!r} cannot be read: {str(exc).splitlines()[0][:80]}") from None
    try:
        n_w = meta["torque_family"]["n_weights"]
    except (KeyError, TypeError):
        n_w = None
    if isinstance(n_w, bool) or not isinstance(n_w, int) or not 1 <= n_w <= 32:
        raise ParameterError(
            f"{str(path)!r} is not an atlas: its metadata torque_family.n_weights is {n_w!r}; "
            "allowed: an integer from 1 to 32"
        )
    if len(table) == 0:
        raise ParameterError(
            f"atlas {str(path)!r} has no throws; allowed: an atlas of at least one throw (pitchbot search)"
        )
    names = weight_names(n_w)
    missing = [n for n in names + list(COLUMNS) if n not in table.column_names and n not in OPTIONAL_COLUMNS]
    if missing:
        raise ParameterError(f"{str(path)!r} is not an atlas: column {missing[0]!r} is missing")
    weights = (
        np.stack([table.column(n).to_numpy() for n in names], axis=1) if len(table) else np.zeros((0, n_w))
    )
    cols = {n: table.column(n).to_numpy(zero_copy_only=False) for n in COLUMNS if n in table.column_names}
    return Atlas(weights=weights, meta=meta, path=path, **cols)


def _unwrap_deg(d: np.ndarray) -> np.ndarray:
    """Directions unwrapped round their circular mean (for statistics across the 0/360 seam)."""
    if d.size == 0:
        return d
    rad = np.radians(d)
    mean = math.degrees(math.atan2(np.sin(rad).mean(), np.cos(rad).mean())) % 360.0
    return mean + (d - mean + 180.0) % 360.0 - 180.0


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    if a.size < 2 or np.std(a) == 0 or np.std(b) == 0:
        return math.nan
    return float(np.corrcoef(a, b)[0, 1])


#: Released throws slower than this (m/s) have no meaningful direction (atan2(0, 0)) and are
#: left out of the correlations and slices of :func:`atlas_info`: e.g. a torque that starts
#: negative swings the link away from the disk, which is "released" at rest at t = 0.
V_MOVING = 1e-3

#: Half-widths of the slices of :func:`atlas_info`: m/s, deg, deg/s.
SLICE_HALF_WIDTHS: tuple[float, float, float] = (0.01, 0.5, 10.0)


def _correlations(v: np.ndarray, d: np.ndarray, w: np.ndarray) -> dict[str, float]:
    d = _unwrap_deg(d)
    return {"v-d": _pearson(v, d), "w-d": _pearson(w, d), "v-w": _pearson(v, w)}


def _slices(v: np.ndarray, d: np.ndarray, w: np.ndarray, at: tuple[float, float, float]) -> dict[str, Any]:
    """Spans of two variables among throws whose third lies within a narrow window of ``at``."""
    hv, hd, hw = SLICE_HALF_WIDTHS
    dd = np.abs((d - at[1] + 180.0) % 360.0 - 180.0)
    out: dict[str, Any] = {}
    for name, mask, others in (
        ("v", np.abs(v - at[0]) <= hv, ("direction_deg", "omega_deg_s")),
        ("direction_deg", dd <= hd, ("v", "omega_deg_s")),
        ("omega_deg_s", np.abs(w - at[2]) <= hw, ("v", "direction_deg")),
    ):
        cols = {"v": v, "direction_deg": _unwrap_deg(d), "omega_deg_s": w}
        entry: dict[str, Any] = {"n": int(mask.sum())}
        for o in others:
            x = cols[o][mask]
            full = cols[o]
            span = float(x.max() - x.min()) if x.size else math.nan
            full_span = float(full.max() - full.min()) if full.size else math.nan
            entry[o] = {
                "range": [float(x.min()), float(x.max())] if x.size else [math.nan, math.nan],
                "span": span,
                "fraction_of_full_span": span / full_span if full_span > 0 else math.nan,
            }
        out[name] = entry
    return out


def _recontact_check(atlas: Atlas) -> str:
    """"checked", "unchecked" or "partly checked": was the re-contact check run on the rows?"""
    checked = np.asarray(atlas.recontact_checked, dtype=bool)
    if checked.all():
        return "checked"
    needs = atlas.released | (np.asarray(atlas.status) == int(Status.LEFT_AT_REST))
    return "unchecked" if not checked[needs].any() else "partly checked"


def _ending_counts(atlas: Atlas) -> dict[str, int]:
    from pitchbot.simulate import ENDINGS

    counts = np.bincount(np.asarray(atlas.ending, dtype=np.int64), minlength=len(ENDINGS))
    # "unchecked" only where some row is (a search without --recontact)
    return {label: int(counts[i]) for i, label in enumerate(ENDINGS) if label != "unchecked" or counts[i]}


def atlas_info(atlas: Atlas, at: tuple[float, float, float] | None = None) -> dict[str, Any]:
    """A summary of an atlas.

    Parameters
    ----------
    atlas : Atlas
    at : (v m/s, d_b deg, omega deg/s), optional
        Centre of the slices (default: the paper's base point for a
        horizontal-plane atlas, else the medians of the released throws).

    Returns
    -------
    dict
        ``n_throws``, ``n_released``, ``status_counts`` (label -> count),
        ``final_mode_counts`` (all throws) and ``release_mode_counts``
        (released throws), ``slip`` and ``recontact`` counts, ``recontact_check``
        ("checked", "unchecked" or "partly checked": was the post-release re-contact
        check run) and ``n_unchecked`` (rows without it), ``ending_counts``
        (label of :data:`pitchbot.simulate.ENDINGS` -> count), ``ranges``
        (min, max of v m/s, direction_deg deg, omega_deg_s deg/s over released
        throws that move), ``correlations`` (Pearson r of ``v-d``, ``w-d``, ``v-w`` over
        released throws that move, v >= :data:`V_MOVING`; directions unwrapped
        round their circular mean), ``n_at_rest`` (released throws left out of
        them), ``correlations_by_release_mode``, ``slices`` (for throws with v,
        d_b or omega within :data:`SLICE_HALF_WIDTHS` of ``at``, the ranges of
        the other two: the paper's finding is that at a fixed v, d_b still
        spans a range while omega is tied to v), and ``meta`` (plane, spec,
        version, date, n_weights).
    """
    rel = atlas.released & np.isfinite(atlas.v)
    moving = rel & (atlas.v >= V_MOVING)
    status_counts = {
        Status(int(s)).label: int(n)
        for s, n in zip(*np.unique(atlas.status, return_counts=True), strict=True)
    }
    mode_counts = {
        Mode(int(m)).label: int(n)
        for m, n in zip(*np.unique(atlas.final_mode, return_counts=True), strict=True)
    }
    rel_modes = {
        Mode(int(m)).label: int(n)
        for m, n in zip(*np.unique(atlas.final_mode[rel], return_counts=True), strict=True)
    }
    v = atlas.v[moving]
    d = atlas.direction_deg[moving]
    w = atlas.omega_deg_s[moving]
    if at is None:
        if atlas.meta.get("plane", "horizontal") == "horizontal" or v.size == 0:
            at = (1.23, 195.0, 868.4)
        else:
            at = (float(np.median(v)), float(np.median(_unwrap_deg(d)) % 360.0), float(np.median(w)))

    def rng(a: np.ndarray) -> list[float]:
        return [float(a.min()), float(a.max())] if a.size else [math.nan, math.nan]

    d_range = rng(_unwrap_deg(d))
    if d.size:
        d_range = [d_range[0] % 360.0, d_range[1] % 360.0]
    by_mode = {}
    for m in (Mode.STOPPER, Mode.FINGER_LINK, Mode.FINGERTIP):
        sel = atlas.final_mode[moving] == int(m)
        if sel.sum() >= 3:
            by_mode[m.label] = {"n": int(sel.sum()), **_correlations(v[sel], d[sel], w[sel])}
    meta = atlas.meta
    spec = meta.get("spec", {})
    return {
        "path": None if atlas.path is None else str(atlas.path),
        "n_throws": len(atlas),
        "n_released": int(rel.sum()),
        "n_at_rest": int((rel & ~moving).sum()),
        "status_counts": status_counts,
        "final_mode_counts": mode_counts,
        "release_mode_counts": rel_modes,
        "slip": int(atlas.slip.sum()),
        "recontact": int(atlas.recontact.sum()),
        "recontact_check": _recontact_check(atlas),
        "n_unchecked": int((~np.asarray(atlas.recontact_checked, dtype=bool)).sum()),
        "ending_counts": _ending_counts(atlas),
        "ranges": {
            "v": rng(v),
            "direction_deg": d_range,
            "omega_deg_s": rng(w),
        },
        "correlations": _correlations(v, d, w),
        "correlations_by_release_mode": by_mode,
        "slices": {"at": list(at), "half_widths": list(SLICE_HALF_WIDTHS), **_slices(v, d, w, at)},
        "meta": {
            "plane": meta.get("plane"),
            "spec": spec.get("label"),
            "first_stage": spec.get("first", {}).get("spec"),
            "refine": (spec.get("refine") or {}).get("rule"),
            "n_weights": meta.get("torque_family", {}).get("n_weights"),
            "recontact": meta.get("recontact", "checked"),
            "version": meta.get("version"),
            "date": meta.get("date"),
            "family": meta.get("family"),
            "limits": meta.get("limits"),
        },
    }
