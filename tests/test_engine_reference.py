"""The fast engine against the slow scipy reference (pitchbot.engine.reference).

Both walk the same hybrid table with independent integrators and root
finders; they must agree on status and mode sequence, and on the release
values to the issue's accuracy.  A 40-throw version runs here; the scalar engine's large
comparison, 2,000 paper-range throws a plane, shares its reference run with the lockstep
engine's in test_lockstep.test_engines_match_reference_2000 (marked slow).
"""

from __future__ import annotations

import numpy as np
import pytest

import pitchbot
from pitchbot import RobotParams, Status
from pitchbot.engine.reference import reference_batch, reference_torque, simulate_reference
from pitchbot.torque import torque_profile

TOL_V = 1e-7  # m/s
TOL_DIR = 1e-6  # deg
TOL_OMEGA = 1e-5  # deg/s
TOL_T = 1e-8  # s
RECONTACT_TOL = 1e-6  # m, the engine's default
GRAZE_BAND = 1e-5  # m: re-contact flags may differ only for penetrations this close to the tolerance
# Throws continued through a re-contact impact (on_recontact="continue"): the hit is where the
# penetration reaches the tolerance, typically at a small approach speed, so its time is
# ill-conditioned (dt = d(gap) / (dgap/dt)): a 1e-10 m difference in the gap moves it by ~1e-6 s.
TOL_IMPACT = {"v": 1e-4, "direction_deg": 1e-3, "omega_deg_s": 0.1, "t_release": 1e-5, "mode_times": 1e-5}


def paper_weights(n: int, seed: int) -> np.ndarray:
    """n random weight vectors from the paper's ranges (w1 in [0,1], w2..w4 in [-1,1])."""
    rng = np.random.default_rng(seed)
    W = rng.uniform(-1.0, 1.0, (n, 4))
    W[:, 0] = rng.uniform(0.0, 1.0, n)
    return W


def compare(
    W: np.ndarray, plane: str, processes: int, params: RobotParams | None = None, **ref_kwargs
) -> dict[str, float]:
    """Run both engines on W and assert agreement; returns the largest errors."""
    ref = reference_batch(W, params=params, plane=plane, processes=processes, **ref_kwargs)
    fast = pitchbot.simulate_batch(W, params=params, plane=plane)
    return check_against_reference(ref, fast, plane, params, **ref_kwargs)


def check_against_reference(
    ref: dict[str, np.ndarray], fast, plane: str, params: RobotParams | None = None, **ref_kwargs
) -> dict[str, float]:
    """Assert that a BatchResult ``fast`` agrees with ``reference_batch``'s ``ref`` on the same weights
    (run with the same params, plane and ``ref_kwargs``); returns the largest errors."""
    W = fast.weights
    bad = np.nonzero(ref["status"] != fast.status)[0]
    assert bad.size == 0, (
        f"status differs for rows {bad[:10]}: ref {ref['status'][bad[:10]]}, fast {fast.status[bad[:10]]}"
    )
    n_ref = (ref["modes"] >= 0).sum(axis=1)
    assert np.array_equal(n_ref, fast.n_modes)
    assert np.array_equal(ref["modes"], fast.modes.astype(np.int64))
    impacted = fast.impacts > 0
    assert np.array_equal(ref["impacts"], fast.impacts)
    mask = (ref["modes"] >= 0) & ~impacted[:, None]
    err_tmodes = float(np.max(np.abs(ref["mode_times"] - fast.mode_times)[mask], initial=0.0))
    rel_all = fast.released
    assert np.array_equal(rel_all, np.isfinite(ref["v"]))
    if impacted.any():
        ri = rel_all & impacted
        ddir_i = (ref["direction_deg"] - fast.direction_deg + 180.0) % 360.0 - 180.0
        errs_i = {
            "v": float(np.max(np.abs(ref["v"] - fast.v)[ri], initial=0.0)),
            "direction_deg": float(np.max(np.abs(ddir_i)[ri], initial=0.0)),
            "omega_deg_s": float(np.max(np.abs(ref["omega_deg_s"] - fast.omega_deg_s)[ri], initial=0.0)),
            "t_release": float(np.max(np.abs(ref["t_release"] - fast.t_release)[impacted])),
            "mode_times": float(
                np.max(np.abs(ref["mode_times"] - fast.mode_times)[(ref["modes"] >= 0) & impacted[:, None]])
            ),
        }
        print(f"\n{plane}: {int(impacted.sum())} throws continued through re-contact, errors {errs_i}")
        for k, tol in TOL_IMPACT.items():
            assert errs_i[k] <= tol, (k, errs_i[k])
    rel = rel_all & ~impacted
    ddir = (ref["direction_deg"] - fast.direction_deg + 180.0) % 360.0 - 180.0
    errs = {
        "v": float(np.max(np.abs(ref["v"] - fast.v)[rel], initial=0.0)),
        "direction_deg": float(np.max(np.abs(ddir)[rel], initial=0.0)),
        "omega_deg_s": float(np.max(np.abs(ref["omega_deg_s"] - fast.omega_deg_s)[rel], initial=0.0)),
        "t_release": float(np.max(np.abs(ref["t_release"] - fast.t_release)[~impacted], initial=0.0)),
        "mode_times": err_tmodes,
        "position": float(np.max(np.hypot(ref["x"] - fast.x, ref["y"] - fast.y)[rel], initial=0.0)),
    }
    counts = np.bincount(fast.status, minlength=10)
    print(f"\n{plane}: {len(W)} throws, statuses {counts}, largest errors {errs}")
    assert errs["v"] <= TOL_V
    assert errs["direction_deg"] <= TOL_DIR
    assert errs["omega_deg_s"] <= TOL_OMEGA
    assert errs["t_release"] <= TOL_T
    assert errs["mode_times"] <= TOL_T
    assert errs["position"] <= 1e-8
    if params is not None and params.sliding:
        errs["slide_time"] = float(np.max(np.abs(ref["slide_time"] - fast.slide_time)))
        assert errs["slide_time"] <= 2 * TOL_T
        if ref_kwargs.get("work"):
            scale = np.maximum(np.abs(ref["work"]), 1e-6)  # J: throws of less work are at rounding level
            errs["work_rel"] = float(np.max(np.abs(ref["work"] - fast.work) / scale))
            errs["dissipated"] = float(np.max(np.abs(ref["dissipated"] - fast.dissipated) / scale))
            assert errs["work_rel"] <= 1e-8
            assert errs["dissipated"] <= 1e-8
            closure = ref["work"] - ref["kinetic_release"] - ref["potential_change"] - ref["dissipated"]
            assert np.all(np.abs(closure) <= 1e-9 * scale + 1e-15)
    if not ref_kwargs.get("recontact", True):
        return errs
    # re-contact: the engine samples the gap more coarsely; the flags may differ only for grazes
    differ = np.nonzero(ref["recontact"] != fast.recontact)[0]
    graze = np.abs(ref["min_gap"][differ] + RECONTACT_TOL) < GRAZE_BAND
    assert graze.all(), f"re-contact differs beyond a graze in rows {differ[~graze]}"
    assert len(differ) <= max(2, len(W) // 100)
    return errs


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_engine_matches_reference_quick(plane):
    compare(paper_weights(40, seed=11), plane, processes=1)


@pytest.mark.slow
def test_engine_matches_reference_vertical_defaults():
    """The vertical plane's own defaults (theta0 = 0, torque_gain = 0.25 N m): faster throws,
    releases from all three modes, the link striking the disk again."""
    from pitchbot.params import default_params

    compare(paper_weights(300, seed=7), "vertical", processes=2, params=default_params("vertical"))


def test_engine_matches_reference_sliding_quick():
    """Finite friction: both engines walk the sliding rows of the table the same way."""
    from pitchbot.params import default_params

    params = default_params("horizontal").replace(mu=0.5)
    compare(paper_weights(30, seed=12), "horizontal", processes=1, params=params, work=True)


@pytest.mark.slow
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
@pytest.mark.parametrize("mu", [0.3, 1.0])
def test_engine_matches_reference_sliding_250(plane, mu):
    """250 throws at each of mu = 0.3 and 1, so 500 a plane: same statuses and mode
    sequences, the issue's release tolerances, slide time, work and dissipation, with
    the separation check and re-contact continuation of issue 17 in both.

    The vertical plane was an xfail until both engines took every switch on the same
    side of its guard: the engine's re-contact samples now read the free link's angle
    from the DOP853 dense output (its cubic Hermite interpolant was ~5e-6 rad off over
    long free-link steps, so a hit could be bracketed where the exact link had not yet
    penetrated: hit times 1e-6 s off, no-clean-release end times 1.6e-4 s off); the
    reference moves each located root to the guard's negative side and counts a slip
    within 1e-13 m/s as zero, as the engine does (a slide entered where rolling needs
    only just more than mu_static f_n grows from rounding level; a bare sign test sent
    it straight back to rolling, 7 reference-only chatters in 250 throws).
    """
    from pitchbot.params import default_params

    params = default_params(plane).replace(mu=mu)
    errs = compare(paper_weights(250, seed=300 + int(10 * mu)), plane, processes=2, params=params, work=True)
    assert errs["slide_time"] >= 0.0


@pytest.mark.slow
@pytest.mark.parametrize("mu", [0.3, 1.0])
def test_engine_matches_reference_sliding_vertical_default_robot(mu):
    """The vertical plane with RobotParams() (theta0 = pi/4, the horizontal torque scale): the
    case where the reference alone chattered at the stick-slip switch."""
    params = RobotParams(mu=mu)
    compare(paper_weights(250, seed=300 + int(10 * mu)), "vertical", processes=2, params=params, work=True)


def test_base_throw_matches_reference_and_paper_calibration():
    w = [0.451, 0.364, 0.628, 0.170]
    r = simulate_reference(w)
    f = pitchbot.simulate(w)
    assert r.status == f.status == Status.RELEASED_FINGERTIP
    assert [m for m, _ in r.modes] == [m for m, _ in f.modes]
    assert abs(r.release.v - f.release.v) < TOL_V
    assert abs(r.release.direction_deg - f.release.direction_deg) < TOL_DIR
    assert abs(r.release.omega_deg_s - f.release.omega_deg_s) < TOL_OMEGA
    assert abs(r.release.link_angle - f.release.link_angle) < 1e-8
    assert r.release.v == pytest.approx(1.239, abs=1e-3)
    assert r.release.direction_deg == pytest.approx(195.28, abs=1e-2)
    assert r.release.omega_deg_s == pytest.approx(874.8, abs=0.1)


def test_radau_agrees_with_dop853():
    w = [0.451, 0.364, 0.628, 0.170]
    a = simulate_reference(w, plane="vertical", recontact=False)
    b = simulate_reference(w, plane="vertical", method="Radau", recontact=False)
    assert a.status == b.status
    assert [m for m, _ in a.modes] == [m for m, _ in b.modes]
    assert abs(a.release.v - b.release.v) < 1e-7
    assert abs(a.release.t - b.release.t) < 1e-8


def test_reference_torque_is_torque_profile():
    p = RobotParams(rbf_centers=(0.2, 0.5, 0.55), rbf_widths=(0.05, 0.1, 0.07))
    w = [0.3, -0.7, 0.9]
    tau = reference_torque(w, p, "vertical")
    ts = np.linspace(-0.1, 1.1, 121)
    assert np.allclose([tau(t) for t in ts], torque_profile(w, p, ts, "vertical"), rtol=1e-13, atol=1e-16)


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_batch_rows_are_bit_identical_to_single(plane):
    W = paper_weights(60, seed=5)
    b = pitchbot.simulate_batch(W, plane=plane)
    for i, w in enumerate(W):
        r = pitchbot.simulate(w, plane=plane)
        assert int(r.status) == int(b.status[i])
        assert r.end_time == b.t_release[i]
        assert [int(m) for m, _ in r.modes] == list(b.modes[i, : b.n_modes[i]])
        assert [t for _, t in r.modes] == list(b.mode_times[i, : b.n_modes[i]])
        assert r.peak_friction_ratio == b.peak_friction_ratio[i]
        assert r.slip == bool(b.slip[i]) and r.recontact == bool(b.recontact[i])
        if r.release is None:
            assert np.isnan(b.v[i])
            continue
        assert (r.release.v, r.release.direction_deg, r.release.omega_deg_s) == (
            b.v[i],
            b.direction_deg[i],
            b.omega_deg_s[i],
        )
        assert r.release.position == (b.x[i], b.y[i])
        assert r.release.velocity == (b.vx[i], b.vy[i])


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_peak_friction_ratio_matches_reference(plane):
    """The engine samples the friction ratio inside near-release steps and at the
    exact floor crossing, so its peak agrees with the reference's fine sampling
    (2,000 points a segment): median within 2 %, every throw within -40 %/+20 %."""
    W = paper_weights(40, seed=11)
    ref = reference_batch(W, plane=plane, processes=2)
    fast = pitchbot.simulate_batch(W, plane=plane)
    ok = fast.released & (ref["peak_friction_ratio"] > 0)
    assert ok.sum() >= 30
    ratio = fast.peak_friction_ratio[ok] / ref["peak_friction_ratio"][ok]
    assert abs(np.median(ratio) - 1.0) < 0.02
    assert ratio.min() > 0.6 and ratio.max() < 1.2


@pytest.mark.parametrize("family", ["rbf", "spline"])
def test_vector_force_samples_are_the_scalar_forces_bit_for_bit(family):
    """The reference samples its force guards and the peak friction ratio with one compiled loop
    (_forces_many, _solvable_many); each value must be the per-sample Python path's own bits, in
    every mode, turning, stuck (joint friction: the holding torque) and with joint damping."""
    from pitchbot.engine import reference as ref
    from pitchbot.hybrid import Mode
    from pitchbot.models.common import pack_params

    rng = np.random.default_rng(4)
    n = 40
    ts = np.concatenate([rng.uniform(0.0, 0.6, n - 2), [-0.01, 5.0]])  # outside the command too
    ys = np.vstack([rng.uniform(0.2, 1.2, n), rng.uniform(0.01, 0.15, n), rng.uniform(-20, 20, n),
                    rng.uniform(-2, 2, n), rng.uniform(-1, 1, n)])  # fmt: skip
    base = RobotParams(torque_family="spline", spline_n=6) if family == "spline" else RobotParams()
    w = rng.uniform(-1.0, 1.0, base.n_weights)
    for params, plane, jdir in [
        (base.replace(mu=0.4), "horizontal", 1.0),
        (base.replace(mu=0.4, joint_damping=0.002, joint_friction=0.003), "vertical", -1.0),
        (base.replace(mu=0.4, joint_friction=0.003), "vertical", 0.0),
    ]:
        tau = ref.reference_torque(w, params, plane)
        P = pack_params(params, plane)
        for mode in Mode:
            if mode == Mode.FLIGHT:
                continue
            for sigma in (1.0, -1.0):
                many = ref._forces_many(int(mode), ts, ys, tau, P, sigma, jdir)
                one = np.array([ref._forces(int(mode), float(ts[j]), ys[:, j], tau, P, sigma, jdir)
                                for j in range(n)]).T  # fmt: skip
                assert np.array_equal(many, one, equal_nan=True), (mode, sigma, jdir)
            if not mode.sliding:
                ok = ref._solvable_many(int(mode), np.ascontiguousarray(ys[:4]), many[1], P)
                sign = np.where(many[1] > 0.0, -1.0, 1.0)
                assert list(ok) == [ref._solvable(int(mode), ys[:, j], sign[j], P) for j in range(n)]
