"""Extreme search (pitchbot.extremes): constrained maxima of one release variable, two held.

Seeds come from a small grid (step 0.25) as in test_reach.py; starts and iterations are cut so
the module runs in well under a minute once the engine is compiled.  Every check below can fail:
the constraints are re-evaluated independently (rigorous peaks, a fresh simulation, the scipy
reference run again here), and the energy bound is checked against the engine's own energy account.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pitchbot.engine.reference import simulate_reference
from pitchbot.extremes import (
    TOLERANCE,
    ExtremeOptions,
    energy_bound,
    extreme_search,
    family_label,
)
from pitchbot.families import RBFFamily, SplineFamily, command_peaks, command_values
from pitchbot.params import ParameterError, RobotParams
from pitchbot.plan import ExactOptions, Target, grid_seeds, plan
from pitchbot.reach import continuation_reach
from pitchbot.simulate import simulate
from pitchbot.studies import BASE_POINT

# 3 starts: with 2, the search reached the continuation's end on scipy 1.15's SLSQP only; the rewritten
# SLSQP of scipy 1.16+ takes the first start to a local maximum (reach 0.033 m/s of 0.045 on the v- side)
FAST = ExtremeOptions(n_starts=3, max_iter=100, n_random=100, n_project=200, n_verify=3, n_restarts=1)


@pytest.fixture(scope="module")
def seeds():
    return grid_seeds(step=0.25)


@pytest.fixture(scope="module")
def base_peak(seeds) -> float:
    r = plan(Target(*BASE_POINT), seeds, "exact")
    assert r.ok
    return command_peaks(r.params, r.weights)[0]


@pytest.fixture(scope="module")
def rbf4_v(seeds, base_peak):
    """rbf 4 (the paper's family), v pushed both ways under the base throw's peak."""
    return extreme_search(RBFFamily(4), base_peak, seeds, variables=("v",), options=FAST, seed=1)


def test_extremes_satisfy_every_constraint(rbf4_v, base_peak):
    """Each end throw: rigorous peak <= tau_max, the two held variables within half the tolerance on a
    fresh simulation, and the scipy reference (run again here) within the tolerance of all three."""
    res = rbf4_v
    assert res.full("v") > 0.0
    for (var, sign), e in res.extremes.items():
        assert var == "v"
        assert e.reach > 0.0, e.name
        robot, w = res.family.split(e.x)
        # the peak on a grid 200 times finer than the search's, and the conservative bound of families.py
        dense = np.abs(command_values(robot, w, np.linspace(0.0, robot.t_end, 400_001))).max()
        assert dense <= base_peak * (1 + 1e-7) and e.peak_torque_Nm == pytest.approx(dense, rel=1e-6)
        assert command_peaks(robot, w)[0] <= base_peak * (1 + 5e-4)
        th = simulate(w, robot)
        got = np.array([th.release.v, th.release.direction_deg, th.release.omega_deg_s])
        assert got == pytest.approx(e.achieved, abs=1e-12)
        assert abs(got[1] - BASE_POINT[1]) <= 0.5 * TOLERANCE[1]
        assert abs(got[2] - BASE_POINT[2]) <= 0.5 * TOLERANCE[2]
        assert sign * (got[0] - BASE_POINT[0]) == pytest.approx(e.reach, abs=1e-12)
        ref = simulate_reference(w, robot, "horizontal").release
        rv = np.array([ref.v, ref.direction_deg, ref.omega_deg_s])
        want = np.array([got[0], BASE_POINT[1], BASE_POINT[2]])
        assert np.all(np.abs(rv - want) <= np.array(TOLERANCE))
        assert e.reference_ok
        assert rv == pytest.approx(e.reference, abs=1e-12)
    assert res.reference_ok
    d = json.loads(json.dumps(res.to_dict()))
    assert d["ranges"]["v"]["full"] == pytest.approx(res.full("v"))
    assert d["extremes"][0]["torque"]["family"] == "rbf"


def test_extreme_search_reaches_at_least_the_continuation(seeds, base_peak, rbf4_v):
    """Same robot, family, limit and seeds: the extreme of each side is never short of the continuation's
    end (continuation steps are coarse, so its walk is short; each of its ends is also a start's rival)."""
    from pitchbot.families import Limits

    steps = {"v": (0.01, 0.004, 0.03, 1.0)}
    c = continuation_reach(seeds, variables=("v",), exact=ExactOptions(n_seeds=2, retry_seeds=0), steps=steps,
                           limits=Limits(tau_max=base_peak))["v"]  # fmt: skip
    assert c.full > 0.0
    assert rbf4_v.side("v", -1) >= c.minus.reach - 1e-9
    assert rbf4_v.side("v", +1) >= c.plus.reach - 1e-9


def test_energy_bound_holds(rbf4_v, base_peak):
    """Motor work = kinetic energy at release (horizontal, rolling), work <= tau_max * swept angle,
    and the achieved speed <= the bound at the throw's release geometry."""
    for e in rbf4_v.extremes.values():
        en = energy_bound(rbf4_v.family, e.x, base_peak)
        assert en == e.energy or not e.energy
        assert en["work_J"] == pytest.approx(en["kinetic_J"], rel=1e-6)
        assert en["work_J"] <= en["bound_J"]
        assert 0.0 < en["work_fraction"] <= 1.0
        assert en["v"] <= en["v_bound"]
        assert en["effective_mass_kg"] > 0.0
        # the bound tightens to the achieved speed when tau_max is the work over the swept angle
        tight = energy_bound(rbf4_v.family, e.x, en["work_J"] / en["swept_rad"])
        assert tight["v_bound"] == pytest.approx(en["v"], rel=1e-6)


def test_bound_fails_for_a_limit_below_the_command(rbf4_v, base_peak):
    """Negative control: with tau_max far below the command's own peak the 'bound' is violated,
    so the check above is not a tautology."""
    e = rbf4_v.extremes[("v", 1)]
    en = energy_bound(rbf4_v.family, e.x, 0.3 * base_peak)
    assert en["work_J"] > en["bound_J"]
    assert en["v"] > en["v_bound"]


def test_free_width_spline_and_no_slip_run(seeds, base_peak):
    """A free-width RBF family and a spline at mu = 1 with no slip: constraints hold on what is found."""
    fam = RBFFamily(4, free_widths=True)
    assert family_label(fam) == "rbf 4 free widths"
    opts = ExtremeOptions(n_starts=1, max_iter=20, n_random=50, n_project=100, n_verify=2, n_restarts=0)
    res = extreme_search(fam, base_peak, seeds, variables=("direction_deg",), sides=(1,), options=opts)
    e = res.extremes[("direction_deg", 1)]
    if e.x is not None:
        assert e.peak_torque_Nm <= base_peak and e.reference_ok
        assert abs(e.achieved[0] - BASE_POINT[0]) <= 0.5 * TOLERANCE[0]
    robot = RobotParams().replace(mu=1.0)
    sp = SplineFamily(6, robot)
    r2 = extreme_search(sp, base_peak, seeds, variables=("v",), sides=(1,), no_slip=True, options=opts,
                        energy=False)  # fmt: skip
    assert r2.no_slip and r2.mu == 1.0
    e2 = r2.extremes[("v", 1)]
    if e2.x is not None:
        assert not e2.slid and e2.peak_ratio <= 1.0
        assert sp.peaks(e2.x)[0] <= base_peak  # exact for the spline


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match="variables"):
        extreme_search(RBFFamily(4), 0.02, None, variables=("speed",))
    with pytest.raises(ParameterError, match="tau_max"):
        extreme_search(RBFFamily(4), -1.0, None)
    with pytest.raises(ParameterError, match="sides"):
        extreme_search(RBFFamily(4), 0.02, None, sides=(2,))
    with pytest.raises(ParameterError, match="n_starts"):
        ExtremeOptions(n_starts=0)
    with pytest.raises(ParameterError, match="margin"):
        ExtremeOptions(margin=math.inf)


def test_cli_refuses_bad_options_on_one_line():
    import subprocess
    import sys

    for argv in (["--starts", "0"], ["--sweep", "0.02,-1"], ["--variables", "speed"], ["--no-slip"]):
        cmd = [sys.executable, "-m", "pitchbot", "study", "extremes", *argv]
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert p.returncode == 2, (argv, p.stderr)
        assert p.stdout == ""
        lines = [x for x in p.stderr.splitlines() if x.strip() and "compiling" not in x]
        assert len(lines) <= 2 and "Traceback" not in p.stderr, p.stderr


def test_free_basis_rows_equal_the_batch_engine():
    """The extreme search's own loop for free centres/widths (cached table columns) gives the batch
    engine's rows bit for bit, finite-difference rows included."""
    from pitchbot.extremes import _Problem
    from pitchbot.simulate import BatchSimulator

    fam = RBFFamily(4, free_centers=True, free_widths=True)
    prob = _Problem(fam, "horizontal", None, None, False, np.array(BASE_POINT), np.array(TOLERANCE),
                    ExtremeOptions())  # fmt: skip
    x = fam.initial()
    x[:4] = [0.451, 0.364, 0.628, 0.170]
    X = np.vstack([x, x + np.diag(np.full(fam.size, 1e-6))])
    X[1:, 4:] += 1e-3  # a non-uniform layout too
    got = prob.rows(X)
    want = np.array([BatchSimulator(fam.robot(r), "horizontal").run(fam.weights(r)[None])[1][0] for r in X])
    assert np.array_equal(got, want)
