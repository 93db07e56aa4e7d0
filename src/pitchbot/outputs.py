"""Writing outputs without losing a user's files.

Rules every pitchbot writer follows:

- A **file** output is written to a temporary name beside it (``.NAME.tmp-<pid>.EXT``, the same
  extension so that the format is still read from it) and renamed into place when complete
  (:func:`output_file`, :func:`save_figure`, :func:`atomic_write_text`).  A failed or interrupted
  write removes the temporary file; the old file at the path, if any, stays as it was.
- A **folder** output goes only to a new folder, an empty folder or a folder pitchbot made:
  one holding a manifest (:data:`MANIFEST`, JSON) that lists every file pitchbot wrote there with
  its SHA-256.  The folder is written as ``.NAME.tmp-<pid>`` beside it, gets its manifest, and
  is moved into place when complete (:func:`output_folder`).  An old pitchbot folder is renamed
  away first and then only the files of its manifest are removed; a file that is not in the
  manifest, or was changed since, is never removed: :func:`check_output_folder` refuses such a
  folder before any work, with one line naming those files.
- Every output path is checked before the work starts (:func:`check_output_folder`,
  :func:`check_output_file`): a missing or read-only parent folder, or a file where a folder
  should be, fails at once.

A kill (SIGKILL, power loss) can leave a hidden ``.NAME.tmp-<pid>`` behind, never a
half-written output under the user's name.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from pitchbot.params import ParameterError

__all__ = [
    "MANIFEST",
    "atomic_write_text",
    "check_output_file",
    "check_output_folder",
    "file_sha256",
    "foreign_files",
    "is_pitchbot_folder",
    "named_files",
    "output_file",
    "output_folder",
    "read_manifest",
    "remove_manifest_files",
    "replace_folder",
    "save_figure",
    "write_manifest",
]

MANIFEST = ".pitchbot-manifest.json"
"""Name of the manifest of a folder pitchbot wrote: every file with its SHA-256."""

_FORMAT = "pitchbot-manifest"
_MAX_NAMED = 3  # foreign files named in an error line


# ----------------------------------------------------------------------------- manifests
def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(folder: str | Path) -> dict[str, str] | None:
    """The files of a folder's manifest (relative POSIX path -> SHA-256), or None without one."""
    path = Path(folder) / MANIFEST
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("format") != _FORMAT or not isinstance(doc.get("files"), dict):
        return None
    files = doc["files"]
    if not all(isinstance(k, str) and isinstance(v, str) for k, v in files.items()):
        return None
    return dict(files)


def _files_under(folder: Path) -> list[str]:
    """Every file and link under ``folder`` (a link to a folder counts as a file: never followed)."""
    return sorted(
        p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_symlink() or not p.is_dir()
    )


def write_manifest(folder: str | Path, exclude: Iterable[str] = ()) -> dict[str, str]:
    """Hash every file under ``folder`` (except the manifest and ``exclude`` subfolders) into its manifest.

    Parameters
    ----------
    folder : path
    exclude : iterable of str
        First path components to leave out (e.g. ``".stages"``).

    Returns
    -------
    dict
        Relative POSIX path -> SHA-256 of each file listed.
    """
    folder = Path(folder)
    skip = set(exclude)
    files = {
        rel: file_sha256(folder / rel)
        for rel in _files_under(folder)
        if rel != MANIFEST and rel.split("/", 1)[0] not in skip
    }
    doc = {"format": _FORMAT, "version": 1, "files": files}
    atomic_write_text(folder / MANIFEST, json.dumps(doc, indent=1, sort_keys=True) + "\n")
    return files


def foreign_files(folder: str | Path) -> list[str] | None:
    """Files in a folder that pitchbot did not write there (or that changed since).

    Returns
    -------
    list of str or None
        None if the folder has no manifest; otherwise the relative paths of the files that
        are not in the manifest or whose bytes changed (empty: everything is pitchbot's).
    """
    folder = Path(folder)
    listed = read_manifest(folder)
    if listed is None:
        return None
    out = []
    for rel in _files_under(folder):
        if rel == MANIFEST:
            continue
        digest = listed.get(rel)
        p = folder / rel
        if digest is None or p.is_symlink() or file_sha256(p) != digest:
            out.append(rel)
    return out


def is_pitchbot_folder(folder: str | Path) -> bool:
    """True if ``folder`` holds a manifest and nothing but the unchanged files it lists."""
    return foreign_files(folder) == []


def remove_manifest_files(folder: str | Path) -> list[str]:
    """Remove the files of a folder's manifest (unchanged ones only), then empty subfolders.

    The folder itself is removed when nothing is left.

    Returns
    -------
    list of str
        What is left (relative paths): files pitchbot did not write, or changed.
    """
    folder = Path(folder)
    listed = read_manifest(folder) or {}
    for rel, digest in listed.items():
        p = folder / rel
        try:
            if p.is_file() and not p.is_symlink() and file_sha256(p) == digest:
                p.unlink()
        except OSError:
            pass
    with contextlib.suppress(OSError):
        (folder / MANIFEST).unlink()
    for d in sorted((p for p in folder.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)):
        with contextlib.suppress(OSError):
            d.rmdir()  # only succeeds if empty
    left = _files_under(folder) if folder.is_dir() else []
    if not left:
        with contextlib.suppress(OSError):
            folder.rmdir()
    return left


# ----------------------------------------------------------------------------- checks
def named_files(files: list[str]) -> str:
    """At most three file names for an error line (``'a', 'b', 'c' and 4 more``)."""
    shown = ", ".join(repr(f) for f in files[:_MAX_NAMED])
    more = len(files) - _MAX_NAMED
    return shown + (f" and {more} more" if more > 0 else "")


def _check_parent(path: Path, what: str) -> None:
    """The nearest existing ancestor of ``path`` must be a writable folder."""
    parent = path.parent if str(path.parent) else Path(".")
    probe = parent
    while not probe.exists():
        if probe.is_symlink() or probe == probe.parent:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ParameterError(
            f"{what} {str(path)!r}: {probe.name!r} in it is a file, not a folder; allowed: a path in "
            "a writable folder"
        )
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise ParameterError(
            f"{what} {str(path)!r}: folder {str(probe)!r} is not writable; allowed: a path in a "
            "writable folder"
        )


def check_output_folder(path: str | Path, what: str = "output folder") -> Path:
    """Check, before any work, that a folder output may be written at ``path``.

    Allowed: a new folder (missing parents are created when it is written), an empty folder,
    or a folder pitchbot made (:func:`is_pitchbot_folder`; it will be replaced).

    Parameters
    ----------
    path : path
    what : str
        The option, for the message (e.g. ``"--export"``).

    Raises
    ------
    ParameterError
        ``path`` is empty, ``.`` or ``..``, a file, a folder with files pitchbot did not write
        (named, at most three), or not writable.
    """
    text = str(path)
    p = Path(text)
    if text.strip() == "" or p.name in ("", ".", ".."):
        raise ParameterError(
            f"{what} {text!r} is not a folder name; allowed: a new folder, an empty one or one "
            "pitchbot wrote (not '', '.' or '..')"
        )
    if p.exists() or p.is_symlink():
        if not p.is_dir() or p.is_symlink():
            raise ParameterError(
                f"{what} {text!r} is a file or a link; allowed: a new folder, an empty one or one "
                "pitchbot wrote"
            )
        if any(p.iterdir()):
            foreign = foreign_files(p)
            if foreign is None:
                raise ParameterError(
                    f"{what} {text!r} holds files pitchbot did not write: "
                    f"{named_files(_files_under(p) or [x.name for x in p.iterdir()])}; allowed: a new "
                    "folder, an empty one or one pitchbot wrote"
                )
            if foreign:
                raise ParameterError(
                    f"{what} {text!r} holds files pitchbot did not write or that changed: "
                    f"{named_files(foreign)}; allowed: a folder of pitchbot's files only"
                )
        if not os.access(p, os.W_OK | os.X_OK):
            raise ParameterError(f"{what} {text!r} is not writable; allowed: a writable folder")
    _check_parent(p, what)
    return p


def check_output_file(path: str | Path, what: str = "output") -> Path:
    """Check, before any work, that a file can be written at ``path`` (replacing a file there).

    Raises
    ------
    ParameterError
        ``path`` is empty or a folder, its folder is missing or read-only, or the file is read-only.
    """
    text = str(path)
    p = Path(text)
    if text.strip() == "" or p.name in ("", ".", ".."):
        raise ParameterError(f"{what} {text!r} is not a file name; allowed: a file path")
    if p.is_dir():
        raise ParameterError(f"{what} {text!r} is a folder; allowed: a file path")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        _check_parent(p, what)  # a file in the way, or a read-only folder
        raise ParameterError(
            f"{what} {text!r}: folder {str(parent)!r} does not exist; allowed: a path in an "
            "existing, writable folder"
        )
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ParameterError(f"{what} {text!r} is not writable; allowed: a path in a writable folder")
    return p


# ----------------------------------------------------------------------------- writing
def _temp_name(path: Path) -> Path:
    return path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")


@contextlib.contextmanager
def output_file(path: str | Path) -> Iterator[Path]:
    """Write a file through a temporary name: yields the temporary path (same extension).

    On success the temporary file replaces ``path`` (:func:`os.replace`); on any error or
    Ctrl-C it is removed and ``path`` is left as it was.
    """
    final = Path(path)
    tmp = _temp_name(final)
    try:
        yield tmp
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            if tmp.is_dir():
                shutil.rmtree(tmp)
            else:
                tmp.unlink()
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file and a rename."""
    with output_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def save_figure(fig: Any, path: str | Path, **kwargs: Any) -> Path:
    """``fig.savefig(path, **kwargs)`` through a temporary file (format from the extension)."""
    final = Path(path)
    kwargs.setdefault("format", final.suffix.lstrip(".").lower() or None)
    with output_file(final) as tmp:
        fig.savefig(tmp, **kwargs)
    return final


@contextlib.contextmanager
def output_folder(path: str | Path, what: str = "output folder") -> Iterator[Path]:
    """Write a folder output: yields a new temporary folder beside ``path`` to fill.

    ``path`` is checked first (:func:`check_output_folder`).  On success the temporary folder
    gets its manifest and replaces ``path``: an old pitchbot folder there is renamed away,
    the new one renamed in, then only the old manifest's files are removed.  On any error or
    Ctrl-C the temporary folder is removed and ``path`` is left as it was.
    """
    final = Path(path)
    check_output_folder(final, what)
    created = [p for p in final.parents if not p.exists()]  # missing parents, made now
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.name}.tmp-{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)  # our own leftover: the name carries this process's id
    try:
        tmp.mkdir()
        yield tmp
        write_manifest(tmp)
        replace_folder(tmp, final, what)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for p in created:  # innermost first; only if still empty
            with contextlib.suppress(OSError):
                p.rmdir()
        raise


def replace_folder(new: Path, final: Path, what: str = "output folder") -> None:
    """Move the complete folder ``new`` to ``final``, replacing an empty or pitchbot-made folder there.

    Raises
    ------
    ParameterError
        ``final`` gained files pitchbot did not write since it was checked (nothing is moved).
    """
    old = None
    if final.exists():
        check_output_folder(final, what)  # again: files may have appeared during the work
        if not any(final.iterdir()):
            final.rmdir()
        else:
            old = final.with_name(f".{final.name}.old-{os.getpid()}")
            if old.exists():
                remove_manifest_files(old)
            os.rename(final, old)
    try:
        os.rename(new, final)
    except BaseException:  # e.g. Ctrl-C between the two renames: put the old folder back
        if old is not None and not final.exists():
            os.rename(old, final)
        raise
    if old is not None:
        left = remove_manifest_files(old)
        if left:  # a file appeared between the check and the rename: keep it, and say where
            import sys

            print(
                f"pitchbot: kept {len(left)} file(s) that appeared in {str(final)!r} during the run "
                f"in {str(old)!r}",
                file=sys.stderr,
            )
