"""The compiled engine compiles each function for one signature (issue 13: the first compile).

numba types an int or bool constant passed to a jitted function as a literal
(``Literal[int](3)``) and compiles a separate version of the callee, and of
everything it calls, for it: before this check, ``_step``, ``rhs``, ``_record``,
``mode_ddtheta`` and others were compiled two or three times each.  Constants are
passed as ``np.int64(...)`` instead.  This test reads the sources (no compile) and
fails on a call of a package njit function with an int or bool constant argument
or with a local the same block bound to one (``m = STOPPER; f(m)``: until stop 26
the lockstep engine compiled ``rhs`` and its callees three times that way),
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


def _called_name(call: ast.Call) -> str | None:
    """The name a call calls (``f(...)``, ``mod.f(...)``), or None."""
    f = call.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None


def _jitted_functions(sources: dict[Path, ast.Module]) -> list[tuple[Path, ast.FunctionDef]]:
    """The njit-decorated functions of the sources, with their files."""
    return [
        (path, fn)
        for path, tree in sources.items()
        for fn in ast.walk(tree)
        if isinstance(fn, ast.FunctionDef) and any(_is_njit(d) for d in fn.decorator_list)
    ]


def _jitted_and_constants(sources: dict[Path, ast.Module]) -> tuple[set[str], set[str]]:
    """Names of the package's jitted functions, and of its module-level int/bool constants."""
    jitted = {fn.name for _, fn in _jitted_functions(sources)}
    constants = set()
    for tree in sources.values():
        constants |= _int_constants(tree)
    # the model and common modules' constants, imported by name into the engine
    from pitchbot.engine import core
    from pitchbot.models import common

    constants |= {k for k, v in vars(common).items() if k.isupper() and isinstance(v, int)}
    constants |= {k for k, v in vars(core).items() if k.isupper() and isinstance(v, int)}
    return jitted, constants


def test_no_literal_constant_arguments_to_jitted_functions():
    sources = _jit_sources()
    jitted, constants = _jitted_and_constants(sources)
    assert {"rhs", "_step", "simulate_from", "torque", "accelerations"} <= jitted
    bad = []
    for path, fn in _jitted_functions(sources):
        for call in ast.walk(fn):
            if not isinstance(call, ast.Call):
                continue
            name = _called_name(call)
            if name not in jitted:
                continue
            for arg in call.args:
                literal = isinstance(arg, ast.Constant) and isinstance(arg.value, (bool, int))
                if literal or (isinstance(arg, ast.Name) and arg.id in constants):
                    where = f"{path.relative_to(ROOT)}:{call.lineno}"
                    bad.append(f"{where} {name}(... {ast.unparse(arg)} ...)")
    message = "int/bool constants passed to jitted functions (wrap them in np.int64()):\n"
    assert not bad, message + "\n".join(bad)


def _assigns(stmt: ast.stmt, name: str) -> bool:
    """Whether statement ``stmt`` (not what it nests) binds ``name``."""
    if isinstance(stmt, ast.Assign):
        targets = stmt.targets
    elif isinstance(stmt, (ast.AugAssign, ast.AnnAssign)):
        targets = [stmt.target]
    else:
        return False
    return any(isinstance(n, ast.Name) and n.id == name for t in targets for n in ast.walk(t))


def _constant_locals_reaching_jitted_calls(
    sources: dict[Path, ast.Module], jitted: set[str], constants: set[str]
) -> list[str]:
    """Calls of a function in ``jitted`` with a local that the same block bound to an int/bool constant.

    Returned as "path:line name (bound at line)"; ``constants``: module names of int constants.
    """

    def is_constant(v: ast.expr) -> bool:
        if isinstance(v, ast.Constant):
            return isinstance(v.value, (bool, int))
        return isinstance(v, ast.Name) and v.id in constants

    def jitted_calls_with(stmt: ast.stmt, name: str) -> list[int]:
        lines = []
        for c in ast.walk(stmt):
            if isinstance(c, ast.Call) and _called_name(c) in jitted:
                if any(isinstance(a, ast.Name) and a.id == name for a in c.args):
                    lines.append(c.lineno)
        return lines

    bad = []
    for path, fn in _jitted_functions(sources):
        for node in ast.walk(fn):
            for field in ("body", "orelse", "finalbody"):
                stmts = getattr(node, field, None)
                if not isinstance(stmts, list):
                    continue
                for i, st in enumerate(stmts):
                    if not (isinstance(st, ast.Assign) and len(st.targets) == 1):
                        continue
                    target = st.targets[0]
                    if not (isinstance(target, ast.Name) and is_constant(st.value)):
                        continue
                    for later in stmts[i + 1 :]:
                        for line in jitted_calls_with(later, target.id):
                            bad.append(f"{path}:{line} {target.id} (bound at {st.lineno})")
                        if _assigns(later, target.id):
                            break
    return bad


def test_no_local_bound_to_a_constant_reaches_a_jitted_call():
    """``m = STOPPER`` and then ``f(m, ...)`` compiles f for ``Literal[int](0)`` as well.

    numba types the variable after ``m = STOPPER`` as the literal until the next
    assignment in the same block, and even a flag set to ``True`` before a loop that may
    set it ``False`` reached ``_block_step`` as ``Literal[bool](True)`` (numba resolves
    calls while it still propagates types).  Measured with ``benchmarks/compile.py
    --profile``: the lockstep engine compiled ``rhs``, ``_entry``, ``mode_ddtheta`` and
    others for ``Literal[int](0)`` and ``(1)``, and ``_block_step`` for
    ``Literal[bool](True)`` and ``bool``: about 70 s of a first search.  The rule checked
    here: a local bound to an int or bool constant is not passed to a package jitted
    function by any later statement of the same block before it is bound again.
    """
    sources = _jit_sources()
    jitted, constants = _jitted_and_constants(sources)
    bad = _constant_locals_reaching_jitted_calls(sources, jitted, constants)
    message = "locals bound to int/bool constants reach jitted calls (bind np.int64()/np.bool_()):\n"
    assert not bad, message + "\n".join(bad)


def test_the_constant_local_rule_flags_the_pattern():
    """The rule on a made-up source: it flags ``m = 0; f(m)`` and a flag reset in a loop, not np.int64."""
    src = """
@njit
def f(m):
    return m

@njit
def g():
    m = STOPPER
    flag = True
    for i in range(3):
        flag = False
    f(flag)
    if m:
        m = 2
    return f(m)

@njit
def h():
    m = np.int64(0)
    k = 1
    k = m
    f(k)
    return f(m)
"""
    bad = _constant_locals_reaching_jitted_calls({Path("x.py"): ast.parse(src)}, {"f", "g", "h"}, {"STOPPER"})
    assert sorted(bad) == ["x.py:12 flag (bound at 9)", "x.py:15 m (bound at 8)"]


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
