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

    data = "".join(texts).encode("utf-8")
    lengths = np.fromiter(map(len, texts), dtype=np.int64, count=len(texts))
    if len(data) != int(lengths.sum()):  # not all ASCII: lengths in bytes, text by text
        lengths = np.fromiter((len(t.encode("utf-8")) for t in texts), dtype=np.int64, count=len(texts))
    offsets = np.zeros(len(texts) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    return pa.Array.from_buffers(pa.string(), len(texts), [None, pa.py_buffer(offsets), pa.py_buffer(data)])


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
            texts = _float_list_texts(col, ";")
            if texts is None:  # not plain float lists: Python's repr of each item
                texts = [";".join(map(repr, v or ())) for v in col.to_pylist()]
            col = arrow_strings(texts)
        out.append(col)
    return pa.Table.from_arrays(out, names=table.column_names)


def _float_list_texts(col: Any, sep: str) -> list[str] | None:
    """Each entry of an Arrow list column of float64 (no nulls) as ``repr`` of its items joined by
    ``sep``, formatted a block of equal-length rows at a time (:func:`_row_texts`); None for other
    list columns."""
    import pyarrow as pa

    if col.null_count or not pa.types.is_float64(col.type.value_type):
        return None
    if pa.types.is_fixed_size_list(col.type):
        flat = col.flatten()
        width = col.type.list_size
        offsets = np.arange(len(col) + 1, dtype=np.int64) * width
    else:
        flat = col.flatten()  # the values of this (sliced) array, from its first offset
        offsets = numpy_codes(col.offsets).astype(np.int64)
        offsets -= offsets[0]
    if flat.null_count:
        return None
    values = np.frombuffer(flat.buffers()[1], dtype=np.float64, count=flat.offset + len(flat))[flat.offset :]
    counts = np.diff(offsets)
    out = [""] * len(col)
    for k in np.unique(counts).tolist():
        rows = np.flatnonzero(counts == k)
        block = values[offsets[rows][:, None] + np.arange(k)] if k else np.zeros((rows.size, 0))
        texts = _row_texts(block, special=repr)
        if sep != ",":
            texts = "\n".join(texts).replace(",", sep).split("\n") if texts else []
        for i, text in zip(rows.tolist(), texts, strict=True):
            out[i] = text
    return out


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
# The lines are built from the columns, never a row at a time:
#
# - Numbers are formatted by orjson, a whole column (or block of columns) per call.  It writes the
#   shortest text that reads back as the same float, as repr (and so json.dumps) does, at about
#   30 ns a value against repr's 300-600 ns for full-precision values.  It differs from repr only
#   outside the positional range 1e-4 <= |x| < 1e15 (0.00001 against 1e-05) and for inf (null;
#   NaN is null in both): :func:`_plain` picks those values out and they take repr (or "inf",
#   "-inf", as :func:`pitchbot.cli.common.to_json` writes them).
# - Columns of few values (status, mode sequence, flags, ending) are looked up in a table of
#   their JSON texts; neighbouring ones share one lookup; a column with one value in the whole
#   chunk (no sliding: slide_time 0.0, slide_start null) becomes part of the line's template.
# - A chunk of lines is one ``str.join`` of its pieces, laid out row by row with one strided
#   slice assignment a column (:func:`_fill`).


def _plain(a: np.ndarray) -> np.ndarray:
    """True where orjson writes the value as :func:`_float_json` does: 0, 1e-4 <= |x| < 1e15 and NaN
    (null)."""
    mag = np.abs(a)
    return ((mag >= 1e-4) & (mag < 1e15)) | (a == 0.0) | np.isnan(a)


def _float_json(x: float) -> str:
    """One float as :func:`pitchbot.cli.common.to_json` writes it (NaN null, +-inf strings)."""
    if math.isfinite(x):
        return repr(x)
    return "null" if math.isnan(x) else ('"inf"' if x > 0 else '"-inf"')


def _row_texts(M: np.ndarray, special: Any = None) -> list[str]:
    """Each row of a 2-D float array as JSON numbers joined by ``,`` (as ``json.dumps`` writes them).

    Parameters
    ----------
    M : (n, m) array of float
    special : callable, optional
        Text of a value orjson does not write as wanted (outside :func:`_plain`, and NaN when
        given): default :func:`_float_json` (JSON: NaN null, inf "inf"); ``repr`` for Python's text.

    Returns
    -------
    list of str
        n strings, e.g. ``"0.451,0.364,0.628,0.17"`` for a row of weights.
    """
    import orjson

    M = np.ascontiguousarray(M, dtype=np.float64)
    n, m = M.shape
    if n == 0:
        return []
    if m == 0:
        return [""] * n
    if m == 1:  # one column: "[a,b,c]" -> ["a", "b", "c"] (shorter text, a one-character split)
        rows = orjson.dumps(M[:, 0], option=orjson.OPT_SERIALIZE_NUMPY).decode("ascii")[1:-1].split(",")
    else:  # "[[a,b],[c,d]]" -> ["a,b", "c,d"]
        rows = orjson.dumps(M, option=orjson.OPT_SERIALIZE_NUMPY).decode("ascii")[2:-2].split("],[")
    odd = ~_plain(M)
    if special is None:
        special = _float_json
    else:
        odd |= np.isnan(M)
    if m == 1:
        idx = np.flatnonzero(odd[:, 0])
        for i, x in zip(idx.tolist(), M[idx, 0].tolist(), strict=True):
            rows[i] = special(x)
    else:
        for i in np.flatnonzero(odd.any(axis=1)).tolist():
            rows[i] = ",".join(map(special, M[i].tolist()))
    return rows


def _number_column(a: np.ndarray) -> str | list[str]:
    """A float column's JSON texts, or one text if every value is the same (bit for bit)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    bits = a.view(np.int64)
    if a.size and np.all(bits == bits[0]):
        return _float_json(float(a[0]))
    return _row_texts(a[:, None])


def _lookup(texts: list[str], codes: np.ndarray) -> str | list[str]:
    """``[texts[c] for c in codes]`` (by numpy indexing of an object array); one text if all alike."""
    codes = np.asarray(codes, dtype=np.intp)
    if codes.size and np.all(codes == codes[0]):
        return texts[int(codes[0])]
    table = np.empty(len(texts), dtype=object)
    table[:] = texts
    return table[codes].tolist()


def _combined(keys: list[np.ndarray], text: Any) -> str | list[str]:
    """One text a row for columns of few distinct values: ``text(*values)`` once per distinct row.

    Parameters
    ----------
    keys : list of (n,) integer arrays
    text : callable
        Takes one value of each key (Python ints), returns the row's text.
    """
    key = np.zeros(len(keys[0]), dtype=np.int64)
    bases, sizes = [], []
    for k in keys:  # mixed radix over each key's range (small counts and codes): one key a row
        k = np.asarray(k, dtype=np.int64)
        lo, hi = (int(k.min()), int(k.max())) if k.size else (0, 0)
        bases.append(lo)
        sizes.append(hi - lo + 1)
        key = key * (hi - lo + 1) + (k - lo)
    total = math.prod(sizes)
    if total >= 2**62:  # pragma: no cover - counts far beyond any throw's: a row unique, no radix key
        stacked = np.column_stack([np.asarray(k, dtype=np.int64) for k in keys])
        uniq_rows, inverse = np.unique(stacked, axis=0, return_inverse=True)
        return _lookup([text(*r) for r in uniq_rows.tolist()], inverse.reshape(-1))
    if total <= 4 * key.size + 1024:  # distinct keys by a table lookup, no sort
        present = np.zeros(total, dtype=bool)
        present[key] = True
        uniq = np.flatnonzero(present)
        inverse = (np.cumsum(present) - 1)[key]
    else:
        uniq, inverse = np.unique(key, return_inverse=True)
    texts = []
    for code in uniq.tolist():
        row = []
        for lo, size in zip(reversed(bases), reversed(sizes), strict=True):
            code, r = divmod(code, size)
            row.append(lo + r)
        texts.append(text(*reversed(row)))
    return _lookup(texts, inverse.reshape(-1))


def _fill(parts: list[str | list[str]], n: int) -> str:
    """n rows of text: each row the concatenation of ``parts`` (a str: the same in every row; a list:
    one str a row), joined once (the pieces laid out row by row with strided slice assignments)."""
    merged: list[str | list[str]] = []
    for p in parts:  # neighbouring constants become one piece
        if isinstance(p, str) and merged and isinstance(merged[-1], str):
            merged[-1] += p
        else:
            merged.append(p)
    m = len(merged)
    flat: list[str] = [""] * (n * m)
    for j, p in enumerate(merged):
        if isinstance(p, str):
            flat[j::m] = [p] * n
        elif len(p) != n:
            raise ValueError(f"a column of {len(p)} texts for {n} rows")
        else:
            flat[j::m] = p
    return "".join(flat)


def _sequences_json(batch: BatchResult) -> tuple[np.ndarray, list[str]]:
    codes, labels = mode_sequences(batch)
    compact = (",", ":")
    texts = [json.dumps(lbl.split(SEQUENCE_SEPARATOR) if lbl else [], separators=compact) for lbl in labels]
    return codes, texts


def _mode_times_json(mt: np.ndarray, nm: np.ndarray) -> list[str]:
    """Each row's first ``nm[i]`` mode entry times, s, as JSON numbers joined by ``,``."""
    counts = np.unique(nm).tolist()
    if len(counts) == 1:
        return _row_texts(mt[:, : max(int(counts[0]), 0)])
    out = [""] * mt.shape[0]
    for k in counts:
        rows = np.flatnonzero(nm == k)
        for i, text in zip(rows.tolist(), _row_texts(mt[rows, : max(int(k), 0)]), strict=True):
            out[i] = text
    return out


def _release_json(batch: BatchResult, rows: Any, released: np.ndarray) -> str | list[str]:
    """Each row's ``"release"`` value: ``null``, or the object of :meth:`Release.to_dict`."""
    n = released.size
    idx = np.flatnonzero(released)
    if idx.size == 0:
        return "null"
    whole = idx.size == n

    def col(*names: str) -> str | list[str]:
        block = np.column_stack([np.asarray(getattr(batch, k), dtype=np.float64)[rows] for k in names])
        block = block if whole else block[idx]
        return _number_column(block[:, 0]) if len(names) == 1 else _row_texts(block)

    parts = ['{"t":', col("t_release"), ',"v":', col("v"), ',"direction_deg":', col("direction_deg"),
             ',"omega_deg_s":', col("omega_deg_s"), ',"position":[', col("x", "y"), '],"velocity":[',
             col("vx", "vy"), "]}\n"]  # fmt: skip
    texts = _fill(parts, idx.size).split("\n")[:-1]  # a JSON text holds no raw newline
    if whole:
        return texts
    out = ["null"] * n
    for i, text in zip(idx.tolist(), texts, strict=True):
        out[i] = text
    return out


def _lines_fast(batch: BatchResult, rows: slice | np.ndarray, seq: tuple[np.ndarray, list[str]]) -> str:
    """The JSON lines of some rows (a slice or an index array), as one string, column by column."""
    from pitchbot.hybrid import Status
    from pitchbot.simulate import ENDINGS, throw_ending

    def take(name: str) -> np.ndarray:
        return np.asarray(getattr(batch, name))[rows]

    status = take("status").astype(np.int64)
    n = status.size
    if n == 0:
        return ""
    codes, seq_json = seq
    dumps = json.dumps
    impacts, nonsep = take("impacts"), take("not_separated")
    ending = throw_ending(status, take("recontact"), impacts, nonsep, take("recontact_checked"))

    def head(s: int, m: int) -> str:
        st = Status(s)
        return f'{{"status":{dumps(st.label)},"message":{dumps(st.message)},"modes":{seq_json[m]}'

    def flags(slip: int, rec: int, impacts: int, nonsep: int) -> str:
        t = ("false", "true")
        return f'"slip":{t[slip]},"recontact":{t[rec]},"impacts":{impacts},"not_separated":{nonsep}'

    parts: list[str | list[str]] = [
        _combined([status, codes[rows]], head),
        ',"mode_times":[',
        _mode_times_json(take("mode_times"), take("n_modes")),
        '],"release":',
        _release_json(batch, rows, status <= int(Status.RELEASED_FINGERTIP)),
        ',"flags":{',
        _combined([take("slip"), take("recontact"), impacts, nonsep], flags),
        ',"peak_friction_ratio":',
        _number_column(take("peak_friction_ratio")),
        '},"ending":',
        _lookup([dumps(e) for e in ENDINGS], ending),
        f',"on_recontact":{dumps(batch.on_recontact)},"weights":[',
        _row_texts(take("weights")),
        f'],"plane":{dumps(batch.plane)}',
    ]
    # sliding and the energy account (ThrowResult.to_dict's keys after "plane")
    if batch.slide_time is not None:
        start = take("slide_start").astype(np.float64)
        start_json = _number_column(np.where(start >= 0.0, start, np.nan))  # never slid: null
        parts += [',"slide_time_s":', _number_column(take("slide_time")), ',"slide_start_s":', start_json]
    else:
        parts.append(',"slide_time_s":0.0,"slide_start_s":null')
    if batch.work is not None:
        keys = ("work", "kinetic_release", "potential_change", "dissipated", "impact_loss")
        for k, key in enumerate(keys):
            parts += [(',"energy":{"' if k == 0 else ',"') + key + '_J":', _number_column(take(key))]
        parts.append("}")
    parts.append("}\n")
    return _fill(parts, n)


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
    rows = np.sort(first)[:64]
    return _lines_fast(batch, rows, seq) == "".join(_line_slow(batch, i) for i in rows.tolist())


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
            yield _lines_fast(batch, slice(lo, hi), seq)
        else:  # pragma: no cover - only when to_dict gained a field this module does not write
            yield "".join(_line_slow(batch, i) for i in range(lo, hi))
