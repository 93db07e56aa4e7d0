"""Ballistic flight, rim crossings and the goal-box test (pitchbot.flight)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from pitchbot.flight import (
    GoalBox,
    check_flight_numeric,
    landing,
    landing_batch,
    link_gap,
    rim_crossings,
    swing_radius,
)
from pitchbot.goal import vertical_defaults
from pitchbot.params import ParameterError, RobotParams

G = 9.81
R = 0.0365
BOX = GoalBox(-0.7, -0.1, 0.15, 0.10, 0.01)


def _release(pos, vel, t=0.4, theta=math.nan, rate=math.nan):
    return SimpleNamespace(t=t, position=tuple(pos), velocity=tuple(vel), link_angle=theta, link_rate=rate)


def _drop_at(xc: float, height: float = 0.3):
    """A disk dropped from rest `height` above the rim, centre at x = xc."""
    return (xc, BOX.y + height), (0.0, 0.0)


def test_rim_crossings_of_a_parabola():
    # from y0 = 0 with vy = 2 m/s: crosses y = 0.1 up and down at s = (2 -+ sqrt(4 - 2 g 0.1)) / g
    c = rim_crossings((0.0, 0.0), (-1.0, 2.0), 0.1, G)
    q = math.sqrt(4 - 2 * G * 0.1)
    assert [x.direction for x in c] == ["up", "down"]
    assert c[0].t_flight == pytest.approx((2 - q) / G, rel=1e-12)
    assert c[1].t_flight == pytest.approx((2 + q) / G, rel=1e-12)
    assert c[1].x == pytest.approx(-(2 + q) / G, rel=1e-12)
    assert rim_crossings((0.0, 0.0), (1.0, 1.0), 1.0, G) == []  # apex 0.051 m, never reaches 1 m


def test_straight_line_in_the_horizontal_plane():
    box = GoalBox(0.5, -0.5, 0.2, 0.1, 0.01)
    lm = landing((0.5, 0.0), (0.0, -1.0), box, R, 0.0)
    assert lm.entered and lm.t_flight == pytest.approx(0.5)
    assert lm.margins["left"] == pytest.approx(0.1 - R) and lm.margins["right"] == pytest.approx(0.1 - R)


def test_drop_at_the_centre_enters_with_full_margins():
    pos, vel = _drop_at(BOX.x)
    lm = landing(pos, vel, BOX, R, G, t_release=0.4)
    assert lm.entered and lm.reason == "entered"
    assert lm.t_flight == pytest.approx(math.sqrt(2 * 0.3 / G), rel=1e-12)
    assert lm.t_enter == pytest.approx(0.4 + math.sqrt(2 * 0.3 / G), rel=1e-12)
    assert lm.margins["left"] == pytest.approx(0.075 - R, abs=1e-12)
    assert lm.margins["right"] == pytest.approx(0.075 - R, abs=1e-12)


@pytest.mark.parametrize("offset, entered", [(1e-6, True), (-1e-6, False)])
def test_a_disk_grazing_the_rim(offset, entered):
    # straight down with the disk's edge 1 um inside / outside the left inner face
    xc = BOX.left_inner + R + offset
    pos, vel = _drop_at(xc)
    lm = landing(pos, vel, BOX, R, G)
    assert lm.entered is entered
    assert lm.margins["left"] == pytest.approx(offset, abs=1e-9)
    if not entered:
        assert lm.reason in ("hit-left", "outside")


def test_a_slanting_disk_clips_the_near_rim_before_its_centre_reaches_the_rim_level():
    # moving left and down at 45 deg, the centre would cross the rim level 2 mm inside the right
    # inner face + r; the disk's lower-left edge meets the right wall's top corner first
    s = 0.2
    xc = BOX.right_inner - R - 0.002
    vx, vy_c = -2.0, -2.0
    vy0 = vy_c + G * s
    pos = (xc - vx * s, BOX.y - vy0 * s + 0.5 * G * s * s)
    lm = landing(pos, (vx, vy0), BOX, R, G)
    assert lm.x == pytest.approx(xc, abs=1e-12)
    assert not lm.entered and lm.reason == "hit-right"
    assert lm.margins["right"] < 0 and lm.contact is not None and lm.contact[1] < lm.t_flight
    num = check_flight_numeric(_release(pos, (vx, vy0)), BOX, vertical_defaults(), "vertical")
    assert num.reason == "hit-right" and num.margins["right"] < 0


def test_coming_up_through_the_opening_does_not_count():
    # from inside the box, below the rim, thrown up and sideways: rises through the opening,
    # comes down outside to the right
    pos, vel = (BOX.x, BOX.y - 0.02), (0.6, 2.5)
    lm = landing(pos, vel, BOX, R, G)
    assert [c.direction for c in lm.crossings] == ["up", "down"]
    assert not lm.entered and lm.reason == "outside"
    assert lm.margins["right"] < 0 < lm.margins["left"]
    # straight up and back down through the opening: only the downward crossing enters
    lm2 = landing(pos, (0.0, 2.5), BOX, R, G)
    assert lm2.entered and lm2.t_flight == pytest.approx(lm2.crossings[-1].t_flight)
    assert lm2.t_flight > lm2.crossings[0].t_flight
    num = check_flight_numeric(_release(pos, (0.0, 2.5)), BOX, vertical_defaults(), "vertical")
    assert num.entered and num.t_flight == pytest.approx(lm2.t_flight, abs=1e-9)


def test_falls_outside_beyond_the_far_wall():
    pos, vel = _drop_at(BOX.x - 0.3)
    lm = landing(pos, vel, BOX, R, G)
    assert not lm.entered and lm.reason == "outside"
    assert lm.margins["left"] == pytest.approx(-0.3 - R + 0.075, abs=1e-12)


def test_hits_the_outer_face_of_a_wall():
    # flying left, level with the middle of the wall, from the right of the box
    pos, vel = (BOX.right_inner + 0.3, BOX.y - 0.04), (-3.0, 0.4)
    lm = landing(pos, vel, BOX, R, G)
    assert lm.reason == "hit-right" and not lm.entered


def test_never_reaching_the_rim_level_is_a_miss():
    box = GoalBox(-0.7, 0.5, 0.15, 0.1, 0.01)
    lm = landing((-0.2, 0.1), (-1.0, 1.0), box, R, G)
    assert lm.reason == "no-crossing" and not lm.entered and math.isnan(lm.x)
    assert lm.margins["left"] < 0 and lm.margins["right"] < 0


def test_the_link_striking_the_disk_again_is_a_miss():
    pos, vel = _drop_at(BOX.x)
    lm = landing(pos, vel, BOX, R, G, struck=True, struck_time=0.1)
    assert lm.reason == "link" and not lm.entered


def test_numeric_check_finds_a_link_strike():
    # the disk 5 mm above the horizontal link, rising slowly; the link swings up at 20 rad/s
    p = vertical_defaults()
    a = p.r + p.d / 2
    pos = (0.10, a + 0.005)
    assert link_gap(0.0, *pos, p) == pytest.approx(0.005, abs=1e-12)
    rel = _release(pos, (-2.0, 1.0), t=0.3, theta=0.0, rate=20.0)
    lm = check_flight_numeric(rel, BOX, p, "vertical", weights=np.zeros(4))
    assert lm.reason == "link" and not lm.entered
    assert 0.0 < lm.contact[1] < 0.01
    # the same flight with the link at rest is not struck
    rel0 = _release(pos, (-2.0, 1.0), t=0.3, theta=0.0, rate=0.0)
    lm0 = check_flight_numeric(rel0, BOX, p, "vertical", weights=np.zeros(4))
    assert lm0.reason != "link"


def test_numeric_check_agrees_with_the_closed_form():
    rng = np.random.default_rng(3)
    p = vertical_defaults()
    n_same = 0
    for _ in range(12):
        pos = (rng.uniform(-0.2, 0.0), rng.uniform(0.0, 0.2))
        vel = (rng.uniform(-3.5, -1.5), rng.uniform(-0.5, 2.0))
        lm = landing(pos, vel, BOX, R, G)
        num = check_flight_numeric(_release(pos, vel), BOX, p, "vertical")
        assert num.reason == lm.reason
        if lm.reason in ("entered", "outside"):
            assert num.x == pytest.approx(lm.x, abs=1e-8)
            assert num.t_flight == pytest.approx(lm.t_flight, abs=1e-9)
            assert num.margins["left"] == pytest.approx(lm.margins["left"], abs=1e-6)
            assert num.margins["right"] == pytest.approx(lm.margins["right"], abs=1e-6)
            n_same += 1
    assert n_same >= 6


def test_landing_batch_matches_landing():
    rng = np.random.default_rng(4)
    n = 200
    x, y = rng.uniform(-0.2, 0.0, n), rng.uniform(0.0, 0.2, n)
    vx, vy = rng.uniform(-3.5, -1.5, n), rng.uniform(-0.5, 2.0, n)
    lb = landing_batch(x, y, vx, vy, BOX, R, G, n_samples=400)
    agree = 0
    for i in range(n):
        lm = landing((x[i], y[i]), (vx[i], vy[i]), BOX, R, G)
        if math.isfinite(lm.x):
            assert lb["x_cross"][i] == pytest.approx(lm.x, abs=1e-12)
        agree += bool(lb["entered"][i]) == lm.entered
    assert agree >= n - 2  # the batch samples the approach: a hair's difference near a graze
    assert lb["entered"].sum() > 5


def test_box_validation():
    p = RobotParams()
    with pytest.raises(ParameterError, match="finite"):
        GoalBox(math.nan, 0.0)
    with pytest.raises(ParameterError, match="finite"):
        GoalBox(-1.0, math.inf)
    with pytest.raises(ParameterError, match="> 0"):
        GoalBox(-1.0, 0.0, width=-0.1)
    with pytest.raises(ParameterError, match="wider than the disk"):
        GoalBox(-1.0, 0.0, width=0.07).check_for(p)
    with pytest.raises(ParameterError, match="swing"):
        GoalBox(-0.2, 0.0).check_for(p)
    assert GoalBox(-1.0, 0.0).check_for(p).x == -1.0
    assert swing_radius(p) == pytest.approx(math.hypot(0.165, 0.0075) + 0.073)
