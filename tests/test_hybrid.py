"""The hybrid machine of the fast engine: event location, entry checks, reachable
statuses, determinism, mode sequences and the per-throw flags (slip, re-contact)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import pitchbot
from pitchbot import Mode, RobotParams, Status
from pitchbot.engine.reference import simulate_reference
from test_invariants import run_mode

# the release itself (its guard, root, status) is seen best without continuing through re-contacts
FLAG = pitchbot.EngineOptions(on_recontact="flag")


def grid(step_values=(-0.5, 0.0, 0.5), w1_values=(0.2, 0.5, 0.8)) -> np.ndarray:
    return np.array(list(itertools.product(w1_values, step_values, step_values, step_values)), dtype=float)


def random_weights(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    W = rng.uniform(-1.0, 1.0, (n, 4))
    W[:, 0] = rng.uniform(0.0, 1.0, n)
    return W


def inside_release_rows(b, status: Status, k: int = 4) -> np.ndarray:
    """Rows released with `status` strictly after entering their last mode."""
    last_t = b.mode_times[np.arange(len(b)), b.n_modes.astype(int) - 1]
    return np.nonzero((b.status == int(status)) & (b.t_release > last_t + 1e-6))[0][:k]


@pytest.mark.parametrize(
    "plane, status",
    [
        ("horizontal", Status.RELEASED_FINGER_LINK),
        ("horizontal", Status.RELEASED_FINGERTIP),
        ("vertical", Status.RELEASED_FINGER_LINK),
        ("vertical", Status.RELEASED_STOPPER),
    ],
)
def test_release_located_at_the_root_of_the_normal_force(plane, status):
    W = random_weights(300, seed=4)
    b = pitchbot.simulate_batch(W, plane=plane, options=FLAG)
    rows = inside_release_rows(b, status)
    assert len(rows) >= 1, f"no {status.label} release inside a mode"
    for i in rows:
        r = pitchbot.simulate(W[i], plane=plane, trajectory=True, options=FLAG)
        tr = r.trajectory
        k = np.nonzero(tr.mode != int(Mode.FLIGHT))[0][-1]
        assert tr.t[k] == pytest.approx(r.release.t, abs=1e-9)  # the record is a second, finer run
        peak = np.max(np.abs(tr.normal_force))
        assert abs(tr.normal_force[k]) <= 1e-9 * peak
        # the engine returns the root on the negative side of the guard (the record's forces are
        # recomputed with torque_profile, which differs from the compiled torque by rounding)
        assert tr.normal_force[k] <= 1e-13 * peak


def test_fingertip_transition_located_at_l_equals_L():
    W = random_weights(100, seed=6)
    b = pitchbot.simulate_batch(W)
    rows = np.nonzero((b.modes == int(Mode.FINGERTIP)).any(axis=1))[0][:5]
    assert len(rows) >= 3
    L = RobotParams().L
    for i in rows:
        tr = pitchbot.simulate(W[i], trajectory=True).trajectory
        k = np.nonzero((tr.mode[:-1] == int(Mode.FINGER_LINK)) & (tr.mode[1:] == int(Mode.FINGERTIP)))[0][0]
        assert abs(tr.q2[k] - L) <= 1e-12 * L
        assert tr.q2[k + 1] == math.pi / 2


def test_release_on_entering_the_fingertip():
    W = grid()
    b = pitchbot.simulate_batch(W)
    fingertip_entry = b.mode_times[:, 2]
    rows = np.nonzero(
        (b.status == int(Status.RELEASED_FINGERTIP)) & (b.n_modes == 3) & (b.t_release == fingertip_entry)
    )[0]
    assert len(rows) >= 1, "no throw released on entering the fingertip in the grid"
    w = W[rows[0]]
    r = pitchbot.simulate(w)
    assert [m for m, _ in r.modes] == [Mode.STOPPER, Mode.FINGER_LINK, Mode.FINGERTIP]
    assert r.status == Status.RELEASED_FINGERTIP
    assert r.release.mode == Mode.FINGERTIP
    assert r.release.t == r.modes[-1][1]
    ref = simulate_reference(w, recontact=False)
    assert ref.status == Status.RELEASED_FINGERTIP and len(ref.modes) == 3
    assert ref.end_time == ref.modes[-1][1]  # zero-length fingertip segment there too
    # the tip's normal force is negative at once: the contact force jumps at the transition
    tr = pitchbot.simulate(w, trajectory=True).trajectory
    k = np.nonzero(tr.mode == int(Mode.FINGERTIP))[0][0]
    assert tr.normal_force[k] < 0.0 < tr.normal_force[k - 1]


@pytest.mark.parametrize(
    "status, plane",
    [
        (Status.NO_RELEASE, "horizontal"),
        (Status.NO_RELEASE, "vertical"),
        (Status.RELEASED_STOPPER, "vertical"),
        (Status.RELEASED_FINGER_LINK, "horizontal"),
        (Status.RELEASED_FINGER_LINK, "vertical"),
        (Status.RELEASED_FINGERTIP, "horizontal"),
        (Status.RELEASED_FINGERTIP, "vertical"),
        (Status.NO_CLEAN_RELEASE, "horizontal"),
        (Status.NO_CLEAN_RELEASE, "vertical"),
        (Status.LEFT_AT_REST, "horizontal"),
    ],
)
def test_status_reachable_with_default_robot(status, plane):
    W = random_weights(3000, seed=1)
    W[:100, 0] = 0.0  # some commands that start negative
    b = pitchbot.simulate_batch(W, plane=plane, options=FLAG)
    rows = np.nonzero(b.status == int(status))[0]
    assert len(rows) >= 1
    r = pitchbot.simulate(W[rows[0]], plane=plane, options=FLAG)
    assert r.status == status
    assert r.released == status.released
    if status == Status.NO_RELEASE:
        assert r.release is None and r.end_time == RobotParams().t_end
    elif not status.released:
        assert r.release is None
    else:
        assert r.release.mode == Mode(int(status))


def test_left_at_rest_in_horizontal_plane_with_negative_start_torque():
    # w1 = 0: the command starts negative, the link swings away from the disk at once (issue 19)
    r = pitchbot.simulate([0.0, -1.0, 0.0, 0.0])
    assert r.status == Status.LEFT_AT_REST and r.release is None
    assert [m for m, _ in r.modes] == [Mode.STOPPER]


# Fingertip states (theta, phi, dtheta, dphi) in the vertical plane with a strong early command
# where the engine's fingertip guards phi < 0 (wrapped) and phi > pi/2 (rolled back) fire; no
# weight vector of the default or the tried odd robots reached them from a real throw.
STRONG = RobotParams(torque_gain=1.0, rbf_centers=(0.0, 0.1, 0.2, 0.3))


@pytest.mark.parametrize(
    "w, y0, event",
    [
        ((-0.375, -0.317, -0.691, -0.179), (2.378, 0.023, -1.425, -11.576), 1),
        ((-0.035, -0.036, -0.045, -0.868), (2.002, 0.205, 1.76, -13.629), 1),
        ((0.015, 0.579, -0.815, 0.158), (0.394, 1.238, -0.446, 39.096), 2),
    ],
)
def test_fingertip_wrap_and_roll_back_guards_fire(w, y0, event):
    ev, t, rec, _ = run_mode(Mode.FINGERTIP, y0, 0.5, STRONG, "vertical", w=w)
    assert ev == event and t > 0.0
    phi = rec[-1, 3]
    if event == 1:
        assert phi <= 0.0 and abs(phi) < 1e-12
    else:
        assert phi >= math.pi / 2 and abs(phi - math.pi / 2) < 1e-12


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_determinism(plane):
    W = random_weights(50, seed=9)
    a = pitchbot.simulate_batch(W, plane=plane)
    b = pitchbot.simulate_batch(W, plane=plane)
    for name in ("status", "t_release", "v", "direction_deg", "omega_deg_s", "modes", "mode_times"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    r1 = pitchbot.simulate(W[0], plane=plane, trajectory=True)
    r2 = pitchbot.simulate(W[0], plane=plane, trajectory=True)
    assert r1.to_dict() == r2.to_dict()
    assert np.array_equal(r1.trajectory.theta, r2.trajectory.theta)


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_mode_sequence_starts_with_stopper_at_zero(plane):
    W = random_weights(500, seed=12)
    b = pitchbot.simulate_batch(W, plane=plane)
    assert np.all(b.modes[:, 0] == int(Mode.STOPPER))
    assert np.all(b.mode_times[:, 0] == 0.0)
    assert np.all(b.n_modes >= 1)
    # entry times never decrease, and unused slots are -1
    for i in range(len(b)):
        n = int(b.n_modes[i])
        assert np.all(np.diff(b.mode_times[i, :n]) >= 0.0)
        assert np.all(b.modes[i, n:] == -1)


def test_slip_flag_against_mu():
    W = random_weights(200, seed=13)
    for mu in (0.01, 0.3, 1.0, math.inf):
        b = pitchbot.simulate_batch(W, params=RobotParams(mu=mu))
        assert np.array_equal(b.slip, b.peak_friction_ratio > mu)
        if mu == 0.01:
            assert b.slip[b.released].all()
        if mu == math.inf:
            assert not b.slip.any()
    r = pitchbot.simulate([0.451, 0.364, 0.628, 0.170], params=RobotParams(mu=0.01))
    assert r.slip and r.peak_friction_ratio > 0.01
    assert r.to_dict()["flags"]["slip"] is True


def test_recontact_flag_on_some_throws():
    W = random_weights(200, seed=14)
    b = pitchbot.simulate_batch(W, options=FLAG)
    assert 0 < b.recontact.sum() < b.released.sum()
    # without a release only a disk that never got free carries the flag
    assert np.all(b.status[b.recontact & ~b.released] == int(Status.NO_CLEAN_RELEASE))
    i = int(np.nonzero(b.recontact & b.released)[0][0])
    r = pitchbot.simulate(W[i], options=FLAG)
    assert r.recontact and r.recontact_time is not None and r.recontact_time > r.release.t
    ref = simulate_reference(W[i], on_recontact="flag")
    assert ref.recontact and ref.min_gap < -1e-6
    assert abs(ref.recontact_time - r.recontact_time) < 5e-3  # the engine samples every ~1 mm
