"""The re-contact check as a second pass (issue 13 item 2).

A batch simulated without the post-release re-contact check, completed by
:func:`pitchbot.simulate.check_recontact` (the check from the stored release
state, the rows the link meets again re-run in full), must equal the one-pass
batch bit for bit, in both planes and both ``on_recontact`` settings; rows left
unchecked must never read as clean; a search without ``--recontact`` says so in
its metadata, its rows and ``atlas info``, and the planners check the rows they use.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from pitchbot.cli import main
from pitchbot.search import load_atlas, make_search_spec, run_search
from pitchbot.simulate import ENDINGS, EngineOptions, check_recontact, simulate_batch

CLEAN = ENDINGS.index("clean")
UNCHECKED = ENDINGS.index("unchecked")


def _weights(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 1, n), rng.uniform(-1, 1, (n, 3))])


def _assert_same(a, b) -> None:
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype, f.name
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f.name
        elif f.name != "params":
            assert x == y, f.name


@pytest.mark.parametrize(
    ("plane", "on", "n"),
    [("horizontal", "continue", 600), ("horizontal", "flag", 300), ("vertical", "continue", 300),
     ("vertical", "flag", 200)],
)  # fmt: skip
def test_second_pass_equals_one_pass(plane: str, on: str, n: int) -> None:
    W = _weights(n, 13)
    one = simulate_batch(W, plane=plane, options=EngineOptions(on_recontact=on))
    first = simulate_batch(W, plane=plane, options=EngineOptions(on_recontact=on, recontact=False))
    # skipping the check changes some rows: the second pass is not a no-op
    changed = first.ending != one.ending
    assert changed.sum() > 0
    # what the first pass cannot know is labelled, never clean
    needs = first.released | (first.status == 9)
    assert np.all(first.ending[needs] == UNCHECKED)
    assert not np.any(first.recontact_checked[needs])
    assert np.all(first.recontact_checked[~needs])
    assert not np.any(first.clean)
    both = check_recontact(first)
    _assert_same(one, both)
    assert np.all(both.recontact_checked)
    # checking an already checked batch changes nothing
    _assert_same(one, check_recontact(one))


def test_unchecked_search_labelled_and_completed(tmp_path) -> None:
    spec = make_search_spec("0:1:0.25,-1:1:0.5*3")  # 5 * 5**3 = 625 throws
    a = run_search(spec, out=tmp_path / "u.parquet", progress=False, options=EngineOptions(recontact=False))
    b = run_search(spec, out=tmp_path / "c.parquet", progress=False)
    un, ch = load_atlas(a), load_atlas(b)
    assert un.meta["recontact"] == "unchecked" and ch.meta["recontact"] == "checked"
    needs = un.released | (un.status == 9)
    assert needs.sum() > 0
    assert not np.any(un.recontact_checked[needs]) and not np.any(un.clean)
    assert np.all(un.ending[needs] == UNCHECKED)
    assert np.all(ch.recontact_checked)
    done = un.check_recontact()
    assert done.meta["recontact"] == "checked" and np.all(done.recontact_checked)
    for name in ("status", "t_release", "v", "direction_deg", "omega_deg_s", "x", "vy", "recontact",
                 "ending", "final_mode", "n_modes", "link_angle_release", "work_J"):  # fmt: skip
        x, y = getattr(done, name), getattr(ch, name)
        assert np.array_equal(x, y, equal_nan=np.asarray(x).dtype.kind == "f"), name
    assert (ch.ending != un.ending).sum() >= needs.sum()  # every checked row lost its "unchecked"
    # the planners' seeds from the unchecked atlas are those of the checked one
    from pitchbot.plan import seeds_from_atlas

    s_un, s_ch = seeds_from_atlas(un), seeds_from_atlas(ch)
    assert np.array_equal(s_un.weights, s_ch.weights) and np.array_equal(s_un.values, s_ch.values)


def test_cli_search_recontact_option(tmp_path, capsys) -> None:
    grid = "0:1:0.5,-1:1:1*3"  # 81 throws
    un, ch = tmp_path / "u.parquet", tmp_path / "c.parquet"
    assert main(["search", "--grid", grid, "--out", str(un), "--quiet"]) == 0
    assert "not checked" in capsys.readouterr().out
    assert main(["search", "--grid", grid, "--out", str(ch), "--quiet", "--recontact"]) == 0
    capsys.readouterr()
    assert main(["atlas", "info", str(un), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["recontact_check"] == "unchecked" and info["meta"]["recontact"] == "unchecked"
    assert info["n_unchecked"] > 0 and info["ending_counts"]["unchecked"] == info["n_unchecked"]
    assert info["ending_counts"]["clean"] == 0
    assert main(["atlas", "info", str(ch), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["recontact_check"] == "checked" and info["n_unchecked"] == 0
    assert "unchecked" not in info["ending_counts"]
    assert main(["atlas", "info", str(un)]) == 0
    assert "rows not checked" in capsys.readouterr().out


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_look_ahead_without_the_check_stops_at_the_separation(plane: str) -> None:
    """Without the check, a candidate release whose gap does not open at once (gap acceleration
    <= 0) runs only the separation test's look-ahead: up to the first sample where the gap exceeds
    the tolerance, not to the end of the command.  The outcome of every throw is the one the
    whole look-ahead gives (the same statuses, mode sequences and release values as the one-pass
    run wherever that run found no re-contact after the separation)."""
    from pitchbot.engine import core
    from pitchbot.params import RobotParams
    from pitchbot.simulate import BatchSimulator

    W = _weights(3000, 5)
    runs = {}
    for check in (False, True):
        sim = BatchSimulator(RobotParams(), plane, EngineOptions(recontact=check, batch_engine="scalar"))
        runs[check] = sim.run(W)[1:]
    (off, seq_off, _), (on, seq_on, _) = runs[False], runs[True]
    looked = (off[:, core.O_SEP_ACC] <= 0.0) & (off[:, core.O_T_RELEASE] > 0.0)
    looked &= on[:, core.O_T_RECONTACT] < 0.0  # no re-contact in the whole check
    assert looked.sum() > 30, looked.sum()
    assert np.array_equal(off[looked, core.O_STATUS], on[looked, core.O_STATUS])
    assert np.array_equal(seq_off[looked], seq_on[looked])
    for col in (core.O_T_RELEASE, core.O_VX, core.O_VY, core.O_SPIN):
        assert np.array_equal(off[looked, col], on[looked, col], equal_nan=True)
    # it stopped early: checked up to a time before the whole check's (its smallest gap after the
    # separation is over fewer samples, so never below the whole check's)
    t_off, t_on = off[looked, core.O_T_CHECKED], on[looked, core.O_T_CHECKED]
    assert np.all(t_off <= t_on)
    assert np.mean(t_off < t_on) > 0.9
    assert np.all(off[looked, core.O_MIN_GAP] >= on[looked, core.O_MIN_GAP])
