"""The numba on-disk cache follows every source the compiled engine is built from."""

from pathlib import Path

_CORE = "from numba import njit\n@njit(cache=True)\ndef f(): pass\n"


def _engine_tree(tmp_path: Path) -> tuple[Path, Path]:
    """A small package tree as drop_stale_numba_cache sees it: (its root, a cached compile's path)."""
    root = tmp_path / "pitchbot"
    (root / "engine" / "__pycache__").mkdir(parents=True)
    (root / "models").mkdir()
    (root / "engine" / "core.py").write_text(_CORE)
    for name in ("torque.py", "params.py", "hybrid.py"):
        (root / name).write_text("\n")
    return root, root / "engine" / "__pycache__" / "core.f-3.py311.nbi"


def test_stale_numba_cache_dropped_when_an_inlined_source_changes(tmp_path):
    """numba checks only a function's own file: a change to torque.py (inlined into the engine)
    must still drop the engine's cached compile."""
    from pitchbot.engine import drop_stale_numba_cache

    root, cached = _engine_tree(tmp_path)
    (root / "torque.py").write_text("X = 1\n")
    cached.write_bytes(b"old")
    assert drop_stale_numba_cache(root) is True and not cached.exists()  # no marker yet: dropped
    cached.write_bytes(b"fresh")
    assert drop_stale_numba_cache(root) is False and cached.exists()  # same sources: kept
    (root / "torque.py").write_text("X = 2\n")  # only the inlined file changes
    assert drop_stale_numba_cache(root) is True and not cached.exists()
    assert drop_stale_numba_cache(root) is False


def test_stale_numba_cache_dropped_when_an_intrinsic_changes(tmp_path):
    """A module of numba intrinsics (code generated into the compiled engine, no njit of its own,
    as engine/borrow.py and engine/prefetch.py) counts as a source too."""
    from pitchbot.engine import drop_stale_numba_cache

    root, cached = _engine_tree(tmp_path)
    hint = root / "engine" / "hint.py"
    hint.write_text("from numba.extending import intrinsic\n@intrinsic\ndef g(ctx): pass\n")
    drop_stale_numba_cache(root)  # writes the marker
    cached.write_bytes(b"fresh")
    assert drop_stale_numba_cache(root) is False and cached.exists()
    hint.write_text("from numba.extending import intrinsic\n@intrinsic\ndef g(ctx): return 1\n")
    assert drop_stale_numba_cache(root) is True and not cached.exists()
