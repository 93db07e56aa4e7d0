"""The compiled engine compiles each function for one signature (issue 13: the first compile).

numba types an int or bool constant passed to a jitted function as a literal
(``Literal[int](3)``) and compiles a separate version of the callee, and of
everything it calls, for it: before this check, ``_step``, ``rhs``, ``_record``,
``mode_ddtheta`` and others were compiled two or three times each.  Constants are
passed as ``np.int64(...)`` instead.  This test reads the sources (no compile) and
fails on a call of a package njit function with an int or bool constant argument,
and on numba IR inlining (``inline="always"``) of anything holding the right-hand
side, which copied it into every caller and made the first compile take minutes.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pitchbot

ROOT = Path(pitchbot.__file__).resolve().parent


def _jit_sources() -> dict[Path, ast.Module]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if "njit" in text:
            out[path] = ast.parse(text)
    return out


def _is_njit(dec: ast.expr) -> bool:
    node = dec.func if isinstance(dec, ast.Call) else dec
    return (isinstance(node, ast.Name) and node.id == "njit") or (
        isinstance(node, ast.Attribute) and node.attr == "njit"
    )


def _int_constants(tree: ast.Module) -> set[str]:
    """Module-level names bound to int or bool constants (numba freezes them as literals)."""
    names = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant):
            if isinstance(node.value.value, (bool, int)):
                names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return names


def test_no_literal_constant_arguments_to_jitted_functions():
    sources = _jit_sources()
    jitted = set()
    constants = set()
    for tree in sources.values():
        constants |= _int_constants(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and any(_is_njit(d) for d in node.decorator_list):
                jitted.add(node.name)
    assert {"rhs", "_step", "simulate_from", "torque", "accelerations"} <= jitted
    # the model and common modules' constants, imported by name into the engine
    from pitchbot.engine import core
    from pitchbot.models import common

    constants |= {k for k, v in vars(common).items() if k.isupper() and isinstance(v, int)}
    constants |= {k for k, v in vars(core).items() if k.isupper() and isinstance(v, int)}
    bad = []
    for path, tree in sources.items():
        for fn in ast.walk(tree):
            if not (isinstance(fn, ast.FunctionDef) and any(_is_njit(d) for d in fn.decorator_list)):
                continue
            for call in ast.walk(fn):
                if not isinstance(call, ast.Call):
                    continue
                f = call.func
                name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
                if name not in jitted:
                    continue
                for arg in call.args:
                    literal = isinstance(arg, ast.Constant) and isinstance(arg.value, (bool, int))
                    if literal or (isinstance(arg, ast.Name) and arg.id in constants):
                        where = f"{path.relative_to(ROOT)}:{call.lineno}"
                        bad.append(f"{where} {name}(... {ast.unparse(arg)} ...)")
    message = "int/bool constants passed to jitted functions (wrap them in np.int64()):\n"
    assert not bad, message + "\n".join(bad)


def _inlined_and_calls() -> tuple[set[str], dict[str, set[str]]]:
    """Names of IR-inlined functions (inline="always", or a twin made with it) and, for every
    jitted function, the names it calls."""
    inlined, calls = set(), {}
    for tree in _jit_sources().values():
        for node in ast.walk(tree):
            if isinstance(node, ast.Assign) and isinstance(node.value, ast.Call):
                # a twin: name = njit(..., inline="always")(f.py_func)
                inner = node.value.func
                if isinstance(inner, ast.Call) and _is_njit(inner):
                    if any(k.arg == "inline" for k in inner.keywords):
                        inlined.update(t.id for t in node.targets if isinstance(t, ast.Name))
            if isinstance(node, ast.FunctionDef) and any(_is_njit(d) for d in node.decorator_list):
                for dec in node.decorator_list:
                    if _is_njit(dec) and isinstance(dec, ast.Call):
                        if any(k.arg == "inline" for k in dec.keywords):
                            inlined.add(node.name)
                names = calls.setdefault(node.name, set())
                for c in ast.walk(node):
                    if isinstance(c, ast.Call):
                        f = c.func
                        names.add(f.id if isinstance(f, ast.Name) else getattr(f, "attr", ""))
    return inlined, calls


def test_ir_inlining_stays_below_the_right_hand_side():
    """numba IR inlining (inline="always") copies a function's typed IR into each caller; the
    engine used it on everything up to rhs, so each of ~15 callers of rhs got the whole
    right-hand side (all contact models, the torque) and the first compile took 376 s.  Now
    the parts of the right-hand side are inlined into rhs, rhs itself is an ordinary call,
    and its inlined twin is used in the DOP853 step alone (13 evaluations a step)."""
    inlined, calls = _inlined_and_calls()
    assert "_rhs_losses" in inlined and "_rhs_inline" in inlined  # the hot path stays flat
    assert "rhs" not in inlined
    users = sorted(f for f, names in calls.items() if "_rhs_inline" in names)
    assert users == ["_step"], users
    # no inlined function contains a call of rhs or of the step (a copy of the right-hand side)
    heavy = {"rhs", "_rhs_inline", "_step", "_dense_setup", "_integrate_mode", "simulate_from"}
    bad = sorted(f for f in inlined & set(calls) if calls[f] & heavy)
    assert not bad, bad
