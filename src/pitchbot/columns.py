"""Columnar views of a :class:`~pitchbot.simulate.BatchResult`: Arrow, pandas, files, JSON lines.

The columns are built from the result's dataclass fields, so a field added
to :class:`~pitchbot.simulate.BatchResult` shows up in every output without
a change here:

- ``weights`` (N, n) becomes ``w1`` .. ``wn``;
- a 1-D array of N values becomes one column of the same name; the enum
  columns of :data:`ENUM_COLUMNS` (``status``, ``final_mode``) become
  dictionary (pandas: categorical) columns of the enum's labels, with every
  label of the enum as a category, in the enum's order;
- ``modes`` (N, MAX_SEGMENTS) becomes one categorical string per throw, the
  mode labels joined by ``" > "`` (``"stopper > finger-link > fingertip"``),
  and ``mode_times`` a list column of the ``n_modes`` entry times, s;
- any other 2-D array of N rows becomes a fixed-size list column;
- the other fields (``plane``, ``params``) go into the schema metadata
  (key ``pitchbot``, JSON).

:func:`json_lines` writes the lines of ``pitchbot simulate --weights-file F
--json`` column by column: the same bytes as ``to_json(batch.row(i).to_dict(
include_params=False), compact=True)``, several times faster.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

    from pitchbot.simulate import BatchResult

__all__ = [
    "ENUM_COLUMNS",
    "OUT_FORMATS",
    "SEQUENCE_SEPARATOR",
    "batch_columns",
    "json_lines",
    "to_arrow",
    "to_pandas",
    "write_batch",
]

#: Integer columns that hold enum values, and the enum (by name in :mod:`pitchbot.hybrid`).
ENUM_COLUMNS: dict[str, str] = {"status": "Status", "final_mode": "Mode"}

#: How a mode sequence is written in one cell.
SEQUENCE_SEPARATOR = " > "

#: File formats of :func:`write_batch` (by extension).
OUT_FORMATS: tuple[str, ...] = ("parquet", "csv", "jsonl")

META_KEY = b"pitchbot"
_SPECIAL = ("modes", "mode_times", "n_modes")


def _enum(name: str) -> Any:
    from pitchbot import hybrid

    return getattr(hybrid, ENUM_COLUMNS[name])


def _codes(values: np.ndarray, members: list[Any]) -> np.ndarray:
    """Positions of ``values`` in the enum's members (int32; -1 for a value not in the enum)."""
    ids = np.array([int(m) for m in members], dtype=np.int64)
    order = np.argsort(ids)
    v = np.asarray(values, dtype=np.int64)
    pos = np.clip(np.searchsorted(ids[order], v), 0, len(ids) - 1)
    found = ids[order][pos] == v
    return np.where(found, order[pos], -1).astype(np.int32)


def mode_sequences(batch: BatchResult) -> tuple[np.ndarray, list[str]]:
    """(codes, labels): row i's mode sequence is ``labels[codes[i]]``."""
    from pitchbot.hybrid import Mode

    n = len(batch)
    if n == 0:
        return np.zeros(0, dtype=np.int32), []
    counts = np.asarray(batch.n_modes, dtype=np.int64)
    width = max(int(counts.max()), 1)
    modes = np.asarray(batch.modes[:, :width], dtype=np.int64).copy()
    k = np.arange(width)
    modes[k[None, :] >= counts[:, None]] = -1  # unused slots, whatever they hold
    ids = modes + 1  # >= 0
    bits = max(int(ids.max()).bit_length(), 1)
    if bits * width <= 62:  # one integer key a row: a fast 1-D unique
        key = np.zeros(n, dtype=np.int64)
        for j in range(width):
            key = (key << bits) | ids[:, j]
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        uniq = modes[first]
    else:  # pragma: no cover - very long sequences
        uniq, inverse = np.unique(modes, axis=0, return_inverse=True)
    labels = [SEQUENCE_SEPARATOR.join(Mode(int(m)).label for m in row if m >= 0) for row in uniq]
    return inverse.reshape(-1).astype(np.int32), labels


def batch_columns(batch: BatchResult) -> dict[str, Any]:
    """The result's columns in order, as numpy arrays (enum columns as labels + codes).

    Returns
    -------
    dict
        name -> ndarray, or for categorical columns ``("categorical", codes, labels)``,
        or for list columns ``("list", offsets, values)``.
    """
    n = len(batch)
    cols: dict[str, Any] = {}
    for f in dataclasses.fields(batch):
        value = getattr(batch, f.name)
        if f.name == "weights":
            W = np.asarray(value)
            for k in range(W.shape[1]):
                cols[f"w{k + 1}"] = W[:, k]
        elif f.name == "modes":
            codes, labels = mode_sequences(batch)
            cols["modes"] = ("categorical", codes, labels)
        elif f.name == "mode_times":
            counts = np.asarray(batch.n_modes, dtype=np.int64)
            offsets = np.zeros(n + 1, dtype=np.int32)
            np.cumsum(counts, out=offsets[1:])
            mask = np.arange(np.asarray(value).shape[1])[None, :] < counts[:, None]
            cols["mode_times"] = ("list", offsets, np.asarray(value)[mask])
        elif f.name in ENUM_COLUMNS and isinstance(value, np.ndarray):
            members = list(_enum(f.name))
            cols[f.name] = ("categorical", _codes(value, members), [m.label for m in members])
        elif isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == n:
            cols[f.name] = value if value.ndim == 1 else ("fixed", value.reshape(n, -1))
    from pitchbot.simulate import ENDINGS

    # how each throw ended (a property of the result, not a field): clean, after-recontact, ...
    cols["ending"] = ("categorical", np.asarray(batch.ending, dtype=np.int32), list(ENDINGS))
    return cols


def batch_metadata(batch: BatchResult) -> dict[str, Any]:
    """The non-column fields (plane, params as canonical names, ...) and the pitchbot version."""
    from pitchbot import __version__
    from pitchbot.cli.common import _json_safe

    meta: dict[str, Any] = {"version": __version__}
    for f in dataclasses.fields(batch):
        value = getattr(batch, f.name)
        if isinstance(value, np.ndarray):
            continue
        meta[f.name] = value.to_dict() if hasattr(value, "to_dict") else value
    return _json_safe(meta)


def _bitmap(valid: np.ndarray) -> Any:
    import pyarrow as pa

    return pa.py_buffer(np.packbits(np.asarray(valid, dtype=bool), bitorder="little"))


def arrow_array(values: np.ndarray, valid: np.ndarray | None = None) -> pa.Array:
    """A 1-D numpy array (numbers or bools) as an Arrow array, sharing the numbers' memory.

    Built from buffers rather than with ``pa.array``, which imports pandas (about 0.5 s of
    start-up for ``pitchbot simulate --out``) whenever pandas is installed.
    """
    import pyarrow as pa

    a = np.ascontiguousarray(values)
    n = int(a.shape[0])
    mask = None if valid is None or bool(np.all(valid)) else _bitmap(valid)
    if a.dtype == np.bool_:
        return pa.Array.from_buffers(pa.bool_(), n, [mask, _bitmap(a)])
    return pa.Array.from_buffers(pa.from_numpy_dtype(a.dtype), n, [mask, pa.py_buffer(a)])


def numpy_codes(column: Any) -> np.ndarray:
    """An Arrow integer column without nulls (Array or ChunkedArray) as a numpy array, read from
    its buffers: ``Array.to_numpy`` imports pandas whenever pandas is installed."""
    import pyarrow as pa

    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    parts = []
    for c in chunks:
        if c.null_count or not pa.types.is_integer(c.type):
            parts.append(np.asarray(c.to_numpy(zero_copy_only=False)))
            continue
        dtype = np.dtype(f"{'i' if pa.types.is_signed_integer(c.type) else 'u'}{c.type.bit_width // 8}")
        parts.append(np.frombuffer(c.buffers()[1], dtype=dtype, count=c.offset + len(c))[c.offset :])
    if not parts:
        return np.zeros(0, dtype=np.int8)
    return parts[0].copy() if len(parts) == 1 else np.concatenate(parts)


def arrow_strings(texts: list[str]) -> pa.Array:
    """A list of str as an Arrow string array (from buffers, see :func:`arrow_array`)."""
    import pyarrow as pa

    encoded = [t.encode("utf-8") for t in texts]
    offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
    np.cumsum([len(b) for b in encoded], out=offsets[1:])
    return pa.Array.from_buffers(
        pa.string(), len(encoded), [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))]
    )


def to_arrow(batch: BatchResult) -> pa.Table:
    """The batch as a :class:`pyarrow.Table` (see the module docs for the columns)."""
    import pyarrow as pa

    arrays = []
    names = []
    for name, col in batch_columns(batch).items():
        if isinstance(col, tuple):
            kind = col[0]
            if kind == "categorical":
                codes = np.asarray(col[1], dtype=np.int32)
                indices = arrow_array(np.maximum(codes, 0), valid=codes >= 0)
                arr = pa.DictionaryArray.from_arrays(indices, arrow_strings(col[2]))
            elif kind == "list":
                arr = pa.ListArray.from_arrays(arrow_array(col[1]), arrow_array(col[2]))
            else:
                values = col[1]
                arr = pa.FixedSizeListArray.from_arrays(arrow_array(values.reshape(-1)), values.shape[1])
        else:
            arr = arrow_array(col)
        arrays.append(arr)
        names.append(name)
    table = pa.Table.from_arrays(arrays, names=names)
    return table.replace_schema_metadata({META_KEY: json.dumps(batch_metadata(batch)).encode()})


def to_pandas(batch: BatchResult) -> pd.DataFrame:
    """The batch as a :class:`pandas.DataFrame`: one row a throw, categorical ``status``,
    ``final_mode`` and ``modes``; ``df.attrs["pitchbot"]`` holds plane and parameters."""
    import pandas as pd

    data: dict[str, Any] = {}
    for name, col in batch_columns(batch).items():
        if isinstance(col, tuple):
            kind = col[0]
            if kind == "categorical":
                data[name] = pd.Categorical.from_codes(col[1], categories=col[2])
            elif kind == "list":
                data[name] = np.split(col[2], col[1][1:-1]) if len(col[1]) > 1 else []
            else:
                data[name] = list(col[1])
        else:
            data[name] = col
    df = pd.DataFrame(data, copy=False)
    df.attrs["pitchbot"] = batch_metadata(batch)
    return df


def _csv_table(table: pa.Table) -> pa.Table:
    """Columns CSV can hold: categories as text, lists as ``;``-joined text."""
    import pyarrow as pa

    out = []
    for name in table.column_names:
        col = table.column(name).combine_chunks()
        if pa.types.is_dictionary(col.type):
            col = col.cast(pa.string())
        elif pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
            col = arrow_strings([";".join(map(repr, v or ())) for v in col.to_pylist()])
        out.append(col)
    return pa.Table.from_arrays(out, names=table.column_names)


def write_batch(batch: BatchResult, path: str | Path) -> Path:
    """Write the batch to ``path``: ``.parquet`` (the Arrow table with its metadata), ``.csv``
    (one header row, categories as labels, the mode times ``;``-joined, s) or ``.jsonl`` (the
    lines of :func:`json_lines`).  The file appears complete or not at all
    (:func:`pitchbot.outputs.output_file`: a temporary name beside it, then a rename).

    Returns
    -------
    Path
    """
    from pitchbot.outputs import output_file

    path = Path(path)
    ext = path.suffix.lower().lstrip(".")
    if ext not in OUT_FORMATS:
        raise ValueError(f"unknown format {ext!r}; allowed: {', '.join(OUT_FORMATS)}")
    with output_file(path) as tmp:
        if ext == "jsonl":
            with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
                for chunk in json_lines(batch):
                    fh.write(chunk)
        else:
            table = to_arrow(batch)
            if ext == "parquet":
                import pyarrow as pa
                import pyarrow.parquet as pq

                # dictionary encoding only for the categorical columns: on the float columns it
                # finds few repeats and costs about 3x the write (0.30 s against 0.09 s, 50k rows)
                cats = [f.name for f in table.schema if pa.types.is_dictionary(f.type)]
                pq.write_table(table, tmp, use_dictionary=cats)
            else:
                import pyarrow.csv as pcsv

                pcsv.write_csv(_csv_table(table), tmp, pcsv.WriteOptions(quoting_style="needed"))
    return path


# ----------------------------------------------------------------------------- JSON lines
def _json_floats(a: np.ndarray) -> list[str]:
    """JSON text of each float as ``json.dumps`` writes it; NaN as null, +-inf as "inf"/"-inf"."""
    a = np.asarray(a, dtype=np.float64)
    # columns with few distinct values (grid weights, mode entry times 0.0): format each value
    # once; not with a -0.0, which np.unique takes for 0.0 but JSON writes as "-0.0"
    if a.size > 64 and not np.any(np.signbit(a) & (a == 0.0)):
        uniq, inverse = np.unique(a, return_inverse=True)
        if uniq.size * 4 <= a.size:
            texts = _json_floats(uniq)
            return [texts[i] for i in inverse.reshape(-1).tolist()]
    out = list(map(float.__repr__, a.tolist()))
    bad = np.flatnonzero(~np.isfinite(a))
    for i in bad.tolist():
        x = float(a[i])
        out[i] = "null" if math.isnan(x) else ('"inf"' if x > 0 else '"-inf"')
    return out


def _json_lists(cols: list[list[str]]) -> list[str]:
    return ["[" + ",".join(t) + "]" for t in zip(*cols, strict=True)]


def _sequences_json(batch: BatchResult) -> tuple[np.ndarray, list[str]]:
    codes, labels = mode_sequences(batch)
    compact = (",", ":")
    texts = [json.dumps(lbl.split(SEQUENCE_SEPARATOR) if lbl else [], separators=compact) for lbl in labels]
    return codes, texts


def _lines_fast(batch: BatchResult, lo: int, hi: int, seq: tuple[np.ndarray, list[str]]) -> list[str]:
    from pitchbot.hybrid import Status

    status = np.asarray(batch.status[lo:hi], dtype=np.int64)
    n = hi - lo
    s_json = {int(s): (json.dumps(s.label), json.dumps(s.message)) for s in Status}
    st = [s_json[s] for s in status.tolist()]
    # mode sequences and entry times, grouped by sequence length
    codes, lab_json = seq
    modes = [lab_json[c] for c in codes[lo:hi].tolist()]
    nm = np.asarray(batch.n_modes[lo:hi], dtype=np.int64)
    times = [""] * n
    mt = np.asarray(batch.mode_times[lo:hi])
    for k in np.unique(nm).tolist():
        rows = np.flatnonzero(nm == k)
        parts = [_json_floats(mt[rows, j]) for j in range(k)]
        for i, text in zip(rows.tolist(), _json_lists(parts) if k else ["[]"] * rows.size, strict=True):
            times[i] = text
    released = status <= int(Status.RELEASED_FINGERTIP)
    rel = ["null"] * n
    idx = np.flatnonzero(released)
    if idx.size:
        names = ("t_release", "v", "direction_deg", "omega_deg_s", "x", "y", "vx", "vy")
        sub = {name: _json_floats(np.asarray(getattr(batch, name)[lo:hi])[idx]) for name in names}
        texts = [
            f'{{"t":{t},"v":{v},"direction_deg":{d},"omega_deg_s":{o},"position":[{x},{y}],'
            f'"velocity":[{vx},{vy}]}}'
            for t, v, d, o, x, y, vx, vy in zip(
                sub["t_release"], sub["v"], sub["direction_deg"], sub["omega_deg_s"],
                sub["x"], sub["y"], sub["vx"], sub["vy"], strict=True,
            )  # fmt: skip
        ]
        for i, text in zip(idx.tolist(), texts, strict=True):
            rel[i] = text
    slip = ["true" if b else "false" for b in np.asarray(batch.slip[lo:hi]).tolist()]
    rec = ["true" if b else "false" for b in np.asarray(batch.recontact[lo:hi]).tolist()]
    impacts = list(map(str, np.asarray(batch.impacts[lo:hi]).tolist()))
    nonsep = list(map(str, np.asarray(batch.not_separated[lo:hi]).tolist()))
    peak = _json_floats(np.asarray(batch.peak_friction_ratio[lo:hi]))
    from pitchbot.simulate import ENDINGS

    ending_json = [json.dumps(e) for e in ENDINGS]
    ending = [ending_json[e] for e in np.asarray(batch.ending[lo:hi]).tolist()]
    tail = f'"on_recontact":{json.dumps(batch.on_recontact)},'
    W = np.asarray(batch.weights[lo:hi])
    weights = _json_lists([_json_floats(W[:, k]) for k in range(W.shape[1])])
    plane = json.dumps(batch.plane)
    # sliding and the energy account (ThrowResult.to_dict's keys after "plane")
    if batch.slide_time is not None:
        start = np.asarray(batch.slide_start[lo:hi], dtype=float)
        start_json = _json_floats(start)
        tails = [
            f',"slide_time_s":{a},"slide_start_s":{b if x >= 0 else "null"}'
            for a, b, x in zip(_json_floats(np.asarray(batch.slide_time[lo:hi])), start_json, start.tolist(),
                               strict=True)
        ]  # fmt: skip
    else:
        tails = [',"slide_time_s":0.0,"slide_start_s":null'] * n
    if batch.work is not None:
        keys = ("work", "kinetic_release", "potential_change", "dissipated", "impact_loss")
        cols = [_json_floats(np.asarray(getattr(batch, k)[lo:hi])) for k in keys]
        tails = [
            t + f',"energy":{{"work_J":{a},"kinetic_release_J":{b},"potential_change_J":{c},'
            f'"dissipated_J":{d},"impact_loss_J":{e}}}'
            for t, a, b, c, d, e in zip(tails, *cols, strict=True)
        ]
    return [
        f'{{"status":{s[0]},"message":{s[1]},"modes":{m},"mode_times":{t},"release":{r},'
        f'"flags":{{"slip":{sl},"recontact":{rc},"impacts":{im},"not_separated":{ns},'
        f'"peak_friction_ratio":{p}}},"ending":{e},{tail}"weights":{w},"plane":{plane}{tl}}}\n'
        for s, m, t, r, sl, rc, im, ns, p, e, w, tl in zip(
            st, modes, times, rel, slip, rec, impacts, nonsep, peak, ending, weights, tails, strict=True
        )
    ]


def _line_slow(batch: BatchResult, i: int) -> str:
    from pitchbot.cli.common import to_json

    return to_json(batch.row(i).to_dict(include_params=False), compact=True) + "\n"


def fast_json_matches(batch: BatchResult, seq: tuple[np.ndarray, list[str]] | None = None) -> bool:
    """Whether the column-wise lines equal the row-by-row ones, checked on the first row of
    each distinct status and mode sequence (so a field added to ``ThrowResult.to_dict`` but
    not here is noticed, and :func:`json_lines` falls back to the row-by-row lines)."""
    n = len(batch)
    if n == 0:
        return True
    seq = seq or _sequences_json(batch)
    key = np.asarray(batch.status, dtype=np.int64) * 100_000 + seq[0]
    _, first = np.unique(key, return_index=True)
    for i in first.tolist()[:64]:
        if _lines_fast(batch, i, i + 1, seq)[0] != _line_slow(batch, i):
            return False
    return True


def json_lines(batch: BatchResult, chunk: int = 20_000) -> Iterator[str]:
    """The JSON lines of ``pitchbot simulate --weights-file F --json``, in chunks of text.

    Each line is ``to_json(batch.row(i).to_dict(include_params=False), compact=True)``
    and a newline; the text is built column by column (several times faster than row by
    row).  If the check :func:`fast_json_matches` fails, the lines are built row by row.

    Yields
    ------
    str
        Up to ``chunk`` lines of text.
    """
    n = len(batch)
    seq = _sequences_json(batch)
    fast = fast_json_matches(batch, seq)
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        if fast:
            yield "".join(_lines_fast(batch, lo, hi, seq))
        else:  # pragma: no cover - only when to_dict gained a field this module does not write
            yield "".join(_line_slow(batch, i) for i in range(lo, hi))
