"""Where a search keeps its part files: a local folder or any fsspec URL.

:class:`PartStore` is the one place the runner touches its sidecar of part
files (:mod:`pitchbot.search.run`), so that the same code works on a local
folder (the default, ``OUT.parts/``), a shared filesystem mounted on every
worker (``/shared/atlas.parts``), or an object store through fsspec
(``s3://bucket/atlas.parts``, ``gcs://...``; the protocol's fsspec package,
e.g. ``s3fs``, must be installed on the client and the workers).  fsspec is
the filesystem layer Dask itself uses.

Every file is written to a hidden temporary name in the same folder and then
moved onto its final name, so a part either exists complete or not at all
(on object stores a single PUT is atomic anyway).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from pitchbot.params import ParameterError

__all__ = ["PartStore", "is_url"]


def is_url(location: str | Path) -> bool:
    """True for ``PROTOCOL://...`` strings other than ``file://``."""
    text = str(location)
    return "://" in text and not text.startswith("file://")


class PartStore:
    """A folder of part files, local or behind an fsspec URL.

    Parameters
    ----------
    location : str or Path
        A local path, ``file://...`` or any fsspec URL (``s3://bucket/dir``).

    Raises
    ------
    ParameterError
        An unknown protocol or one whose fsspec package is not installed.
    """

    def __init__(self, location: str | Path) -> None:
        import fsspec

        self.location = str(location)
        try:
            self.fs, root = fsspec.core.url_to_fs(self.location)
        except (ImportError, ValueError) as exc:
            raise ParameterError(
                f"parts location {self.location!r}: {str(exc).splitlines()[0][:120]}; allowed: a local "
                "folder or an fsspec URL whose package is installed (s3:// needs s3fs, gcs:// gcsfs)"
            ) from None
        self.root = root.rstrip("/") or "/"
        self._rows: dict[str, int] = {}  # footers already read (a part never changes once written)
        self.protocol = self.location.split("://", 1)[0] if is_url(self.location) else "file"

    def __repr__(self) -> str:
        return f"PartStore({self.location!r})"

    def __str__(self) -> str:
        return self.location

    def __getstate__(self) -> dict[str, Any]:  # ship the location, not the filesystem object
        # a local folder travels as its absolute path (workers may run in another directory)
        return {"location": self.root if self.is_local else self.location}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["location"])  # type: ignore[misc]

    @property
    def is_local(self) -> bool:
        """True when the parts live on this machine's filesystem (a path or ``file://``)."""
        return self.protocol == "file"

    def path(self, name: str) -> str:
        """The full path (in the store's filesystem) of the file ``name``."""
        return f"{self.root}/{name}" if self.root != "/" else f"/{name}"

    def exists(self, name: str | None = None) -> bool:
        """Whether the folder (or the file ``name`` in it) exists."""
        self.fs.invalidate_cache(self.root)
        return bool(self.fs.exists(self.root if name is None else self.path(name)))

    def makedirs(self) -> None:
        """Create the folder (and its parents) if needed."""
        try:
            self.fs.makedirs(self.root, exist_ok=True)
        except OSError as exc:
            raise ParameterError(f"cannot create {self.location!r}: {exc.strerror or exc}") from None

    def names(self) -> list[str]:
        """The names of the files in the folder (empty if it does not exist)."""
        self.fs.invalidate_cache(self.root)
        try:
            entries = self.fs.ls(self.root, detail=False)
        except FileNotFoundError:
            return []
        return sorted(str(e).rstrip("/").rsplit("/", 1)[-1] for e in entries)

    def _tmp(self, name: str) -> str:
        return self.path(f".{name}.tmp-{os.getpid()}-{id(self):x}")

    def read_text(self, name: str) -> str:
        with self.fs.open(self.path(name), "rb") as fh:
            return fh.read().decode("utf-8")

    def write_text(self, name: str, text: str) -> None:
        """Write a text file atomically (temporary name, then move)."""
        tmp = self._tmp(name)
        with self.fs.open(tmp, "wb") as fh:
            fh.write(text.encode("utf-8"))
        self.fs.mv(tmp, self.path(name))

    def write_table(self, name: str, table: pa.Table) -> None:
        """Write a Parquet file (zstd) atomically (temporary name, then move)."""
        tmp = self._tmp(name)
        try:
            with self.fs.open(tmp, "wb") as fh:
                pq.write_table(table, fh, compression="zstd")
            self.fs.mv(tmp, self.path(name))
        except BaseException:
            self.remove_quietly(tmp, full=True)
            raise

    def num_rows(self, name: str) -> int:
        """Rows of a Parquet file (raises on an unreadable or truncated file).

        Each file's footer is read once per store object: on an object store
        a search of 40,000 parts would otherwise re-read them at every stage.
        """
        if name not in self._rows:
            with self.fs.open(self.path(name), "rb") as fh:
                self._rows[name] = int(pq.read_metadata(fh).num_rows)
        return self._rows[name]

    def read_table(self, name: str, columns: list[str] | None = None) -> pa.Table:
        with self.fs.open(self.path(name), "rb") as fh:
            # ParquetFile, not pq.read_table: that goes through pyarrow.dataset, which imports pandas
            return pq.ParquetFile(fh).read(columns=columns)

    def remove_quietly(self, name: str, full: bool = False) -> None:
        """Delete a file, ignoring a missing one."""
        self._rows.pop(name, None)
        try:
            self.fs.rm(name if full else self.path(name))
        except (FileNotFoundError, OSError):
            pass

    def remove_all(self) -> None:
        """Delete the folder and everything in it (a missing folder is fine)."""
        self._rows.clear()
        try:
            self.fs.rm(self.root, recursive=True)
        except (FileNotFoundError, OSError):
            pass

    def local_path(self) -> Path | None:
        """The folder as a local Path, or None for a remote store."""
        return Path(self.root) if self.is_local else None
