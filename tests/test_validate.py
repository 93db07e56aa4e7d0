"""Property-based tests (hypothesis) of the parsers and validators that take numbers from outside.

Every parser may raise nothing but :class:`ParameterError` for any input, and what it accepts is
finite and inside its documented range.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pitchbot.cli.common import read_weights_csv
from pitchbot.params import PARAM_RANGES, ParameterError, RobotParams, load_params, parse_assignment
from pitchbot.plan.criterion import Bounds
from pitchbot.search.grids import parse_spec
from pitchbot.validate import (
    MAX_TEXT,
    WEIGHT_RANGE,
    Range,
    check_budget,
    check_seed,
    check_target,
    evaluate,
)

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

# text that looks like numbers and expressions, plus arbitrary text
_TOKENS = st.sampled_from(
    ["0", "1", "2", "-", "+", "*", "/", "**", "(", ")", ".", "e", "E", "pi", "inf", "nan", "1e308", "9", " ",
     "_", "x", "'", "__import__", ",", "[", "]", "٣", "０", "\u2212", "1e-400", "j"]
)  # fmt: skip
NUMBERISH = st.lists(_TOKENS, max_size=12).map("".join)
ANY_TEXT = st.one_of(NUMBERISH, st.text(max_size=40))


# ----------------------------------------------------------------------------- evaluate
@FAST
@given(ANY_TEXT)
def test_evaluate_raises_only_parameter_error_and_returns_finite(text):
    try:
        x = evaluate(text, "x")
    except ParameterError as exc:
        assert "x" in str(exc) and "allowed" in str(exc)
        assert "\n" not in str(exc)
        return
    assert isinstance(x, float) and math.isfinite(x)


@FAST
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_evaluate_reads_every_float_repr_back_exactly(x):
    assert evaluate(repr(x)) == x
    assert evaluate(f"-({x!r})") == -x
    assert evaluate(f"({x!r})") == x


_LITERAL = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False).map(repr) | st.sampled_from(["pi", "e"])


def _expressions():
    return st.recursive(
        _LITERAL,
        lambda inner: st.one_of(
            st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "**"]), inner).map(
                lambda t: f"({t[0]}{t[1]}{t[2]})"
            ),
            inner.map(lambda s: f"-{s}"),
        ),
        max_leaves=6,
    )


@FAST
@given(_expressions())
def test_evaluate_agrees_with_python_float_arithmetic(expr):
    # every literal is a float, so Python's own arithmetic is float arithmetic (no huge ints)
    try:
        want = eval(expr, {"__builtins__": {}}, {"pi": math.pi, "e": math.e})  # noqa: S307
    except (ZeroDivisionError, OverflowError):
        want = None
    if want is None or isinstance(want, complex) or not math.isfinite(want):
        with pytest.raises(ParameterError):
            evaluate(expr)
    else:
        assert evaluate(expr) == want


@pytest.mark.parametrize(
    "text, value",
    [("-pi/2", -math.pi / 2), ("(1+2)/4", 0.75), ("2*pi/3", 2 * math.pi / 3), ("-(1e-3)", -1e-3),
     ("+5", 5.0), ("2**-1", 0.5), (" 0.17 ", 0.17), ("\u22120.5", -0.5), ("１.５", 1.5),
     ("tau/4", math.pi / 2), ("(" * 90 + "1" + ")" * 90, 1.0)],
)  # fmt: skip
def test_evaluate_accepts_leading_minus_parentheses_and_unicode(text, value):
    assert evaluate(text) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize(
    "text, why",
    [("1/0", "divides by zero"), ("9**9**9", "too large"), ("(-8)**0.5", "not a real"), ("x", "unknown name"),
     ("__import__('os')", "only numbers"), ("1" * (MAX_TEXT + 1), "longer than"), ("", "empty"),
     ("nan", "NaN"), ("inf", "not finite"), ("inf-inf", "NaN"), ("-" * 190 + "1", "nested too deeply")],
)  # fmt: skip
def test_evaluate_refuses_with_the_reason(text, why):
    with pytest.raises(ParameterError, match=why):
        evaluate(text, "value")


# ----------------------------------------------------------------------------- ranges, seeds, budgets
@FAST
@given(
    st.one_of(st.floats(), st.integers(min_value=-(10**400), max_value=10**400), ANY_TEXT, st.booleans()),
    st.sampled_from(list(PARAM_RANGES.values()) + [WEIGHT_RANGE, Range(1, 100, integer=True)]),
)
def test_range_check_accepts_only_values_inside(value, rng):
    try:
        x = rng.check("p", value)
    except ParameterError as exc:
        assert "allowed" in str(exc)
        return
    if rng.allow_inf and x == math.inf:
        return
    assert math.isfinite(x)
    assert rng.lo is None or x >= rng.lo
    assert rng.hi is None or x <= rng.hi
    if rng.integer:
        assert isinstance(x, int)


@FAST
@given(st.one_of(st.integers(min_value=-(2**70), max_value=2**70), NUMBERISH))
def test_seed_is_a_63_bit_non_negative_integer(value):
    try:
        s = check_seed(value)
    except ParameterError as exc:
        assert "--seed" in str(exc)
        return
    assert 0 <= s < 2**63
    np.random.default_rng(s)  # numpy takes every accepted seed


def test_budget_names_the_estimate_and_the_option():
    check_budget("work", 10, 10, "--max-x", "things")
    with pytest.raises(ParameterError, match=r"11 things; allowed: at most 10 things .*--max-x"):
        check_budget("work", 11, 10, "--max-x", "things")
    with pytest.raises(ParameterError):
        check_budget("work", math.nan, 10, "--max-x")


@FAST
@given(ANY_TEXT)
def test_target_triple(text):
    try:
        v, d, w = check_target(text, "--near")
    except ParameterError as exc:
        assert "--near" in str(exc)
        return
    assert 0 <= v <= 100 and -360 <= d <= 720 and abs(w) <= 1e6


# ----------------------------------------------------------------------------- robot parameters
_NAMES = st.sampled_from([n for n in PARAM_RANGES if hasattr(RobotParams(), n)] + ["hold_torque", "nope", ""])
_VALUES = st.one_of(
    st.floats(), st.integers(min_value=-(10**400), max_value=10**400), NUMBERISH, st.booleans(), st.none(),
    st.lists(st.one_of(st.floats(), NUMBERISH), max_size=40),
)  # fmt: skip


@FAST
@given(st.dictionaries(_NAMES, _VALUES, max_size=4))
def test_parameters_from_any_mapping_are_in_range_or_refused(values):
    try:
        p = RobotParams.from_mapping(values)
    except ParameterError as exc:
        assert "allowed" in str(exc) or "unknown" in str(exc)
        return
    for name, rng in PARAM_RANGES.items():
        if not hasattr(p, name):
            continue
        value = getattr(p, name)
        for x in value if isinstance(value, tuple) else [value]:
            if x is None:
                continue
            assert (rng.allow_inf and x == math.inf) or rng.lo <= x <= rng.hi, (name, x)


@FAST
@given(st.text(max_size=60))
def test_set_assignment_any_text(text):
    try:
        name, _ = parse_assignment(text)
        load_params(assignments=[text])
    except ParameterError:
        return


@FAST
@given(st.dictionaries(_NAMES.filter(bool), _VALUES, max_size=3), st.booleans())
def test_config_file_any_values(tmp_path_factory, values, under_robot):
    import tomli_w

    clean = {k: v for k, v in values.items() if v is not None}
    try:
        text = tomli_w.dumps({"robot": clean} if under_robot else clean)
    except (TypeError, ValueError):
        return  # not representable in TOML
    path = tmp_path_factory.mktemp("cfg") / "robot.toml"
    path.write_text(text, encoding="utf-8")
    try:
        load_params(path)
    except ParameterError as exc:
        assert "robot.toml" in str(exc)


@FAST
@given(st.text(max_size=200))
def test_config_file_any_text(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("cfg") / "any.toml"
    path.write_text(text, encoding="utf-8")
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        pass
    try:
        load_params(path)
    except ParameterError as exc:
        assert "any.toml" in str(exc)


# ----------------------------------------------------------------------------- files and specs
@FAST
@given(st.lists(st.lists(st.one_of(NUMBERISH, st.floats().map(repr)), max_size=6), max_size=6))
def test_weights_csv_any_cells(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("csv") / "w.csv"
    path.write_text("\n".join(",".join(r) for r in rows), encoding="utf-8")
    try:
        W = read_weights_csv(str(path), 4, max_rows=100)
    except ParameterError as exc:
        assert "w.csv" in str(exc)
        return
    assert W.shape[1] == 4 and W.shape[0] >= 1
    assert np.all(np.isfinite(W)) and np.all(np.abs(W) <= WEIGHT_RANGE.hi)


@FAST
@given(ANY_TEXT, st.booleans())
def test_grid_spec_any_text(text, sampling):
    try:
        axes = parse_spec(text, sampling=sampling)
    except ParameterError:
        return
    assert 1 <= len(axes)
    for a in axes:
        assert math.isfinite(a.lo) and math.isfinite(a.hi) and a.lo <= a.hi


@FAST
@given(
    st.lists(
        st.tuples(
            st.integers(-5, 5), st.integers(1, 4), st.sampled_from(["0.5", "1", "0.25"]), st.integers(1, 3)
        ),
        min_size=1,
        max_size=4,
    )
)
def test_grid_spec_counts_points(axes):
    spec = ",".join(f"{lo}:{lo + span}:{step}*{k}" for lo, span, step, k in axes)
    parsed = parse_spec(spec)
    assert len(parsed) == sum(k for *_, k in axes)
    want = 1
    for _lo, span, step, k in axes:
        want *= (int(span / float(step)) + 1) ** k
    assert math.prod(a.n for a in parsed) == want


@FAST
@given(ANY_TEXT)
def test_weight_bounds_any_text(text):
    try:
        b = Bounds.parse(text, 4)
    except ParameterError:
        return
    assert np.all(b.lo < b.hi) and np.all(np.abs(b.lo) <= 1000) and np.all(np.abs(b.hi) <= 1000)


def test_every_number_parameter_has_a_documented_range():
    from pitchbot.params import _FLOAT_NAMES, _TUPLE_NAMES, params_to_toml, range_text

    assert set(_FLOAT_NAMES) | set(_TUPLE_NAMES) <= set(PARAM_RANGES)
    toml = params_to_toml(RobotParams())
    for name in set(_FLOAT_NAMES) | set(_TUPLE_NAMES):
        assert f"#   allowed: {range_text(name)}" in toml
