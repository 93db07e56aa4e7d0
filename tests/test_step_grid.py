"""The engine's dyadic step grid (core.grid_step) and what it buys: lockstep blocks keep nearly
every step, bit for bit the scalar engine's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pitchbot import RobotParams
from pitchbot.engine import core, lockstep
from pitchbot.simulate import BatchSimulator, EngineOptions

HMAX = 0.02


def is_dyadic(h: float) -> bool:
    k = math.log2(HMAX / h)
    return abs(k - round(k)) < 1e-12


@pytest.mark.parametrize("want", [1.0, 0.02, 0.0199, 0.011, 0.01, 0.004, 1e-3, 3.7e-7])
def test_steps_are_dyadic_and_end_on_their_grid(want):
    """From a grid point the step is the largest h_max / 2**k <= the step asked for, and it ends on
    a multiple of itself (so its end is the same float for every throw that gets there)."""
    t = 0.0
    for _ in range(40):
        h, t_new = core.grid_step(t, want, HMAX, 10.0)
        assert h <= min(want, HMAX) * (1 + 1e-12)
        assert h > 0.5 * min(want, HMAX) * (1 - 1e-12)
        assert is_dyadic(h)
        q = HMAX / 2.0 ** round(math.log2(HMAX / h))  # the level, exactly
        m = t_new / q
        assert abs(m - round(m)) < 1e-9 * max(1.0, m)
        assert t_new == round(m) * q  # one product: the same float whatever path led here
        t = t_new


def test_grid_points_agree_across_step_sizes():
    """A throw stepping 0.005 and one stepping 0.02 meet at the very same t (the lockstep engine
    groups lanes by equal t)."""
    a = b = 0.0
    seen = set()
    for _ in range(12):
        b = core.grid_step(b, 0.02, HMAX, 10.0)[1]
        seen.add(b)
    hits = 0
    for _ in range(48):
        a = core.grid_step(a, 0.005, HMAX, 10.0)[1]
        hits += a in seen
    assert hits == 12


def test_off_grid_start_and_end_of_command():
    """After an event (t off the grid) the step goes to the next grid point; a step never passes
    t_stop, and a grid point closer than q / 1000 is skipped rather than stepped to."""
    h, t_new = core.grid_step(0.0333, 0.02, HMAX, 10.0)
    assert t_new == pytest.approx(0.04) and h == pytest.approx(0.0067)
    h, t_new = core.grid_step(0.04 - 1e-8, 0.02, HMAX, 10.0)
    assert t_new == pytest.approx(0.06)
    h, t_new = core.grid_step(0.99, 0.02, HMAX, 1.0)
    assert t_new == 1.0 and h == pytest.approx(0.01)


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_lockstep_keeps_most_steps_in_blocks_bit_for_bit(plane):
    """On paper-range throws the lockstep engine (own steps, bit for bit) keeps most of the steps
    inside blocks (measured: 89 % horizontal, 61 % vertical; it was 24 % / 12 % before the grid),
    and its rows equal the scalar engine's exactly; "shared" is the same engine (grid steps differ
    by 2x, more than SHARE_FLOOR lets a lane give up)."""
    rng = np.random.default_rng(5)
    n = 1500
    W = np.column_stack([rng.uniform(0, 1, n), rng.uniform(-1, 1, (n, 3))])
    rows = {}
    for engine in ("lockstep", "shared", "scalar"):
        sim = BatchSimulator(RobotParams(), plane, EngineOptions(batch_engine=engine, recontact=False))
        rows[engine] = sim.run(W)[1:]
        if engine == "lockstep":
            frac = sim.last_stats[:, lockstep.S_BLOCK_STEPS].sum() / rows[engine][0][:, core.O_N_STEPS].sum()
    assert frac > (0.8 if plane == "horizontal" else 0.5)
    for engine in ("lockstep", "shared"):
        for a, b in zip(rows[engine], rows["scalar"], strict=True):
            assert np.array_equal(a, b, equal_nan=True)


def test_next_step_takes_the_same_steps_as_the_growth_factor():
    """core.next_step skips the power only where h * grow_factor is at least h_max: the step every
    driver takes next (core.grid_step from it, or min(h, h_max)) is the same for all h and err."""
    rng = np.random.default_rng(5)
    hmax = 0.005
    t_end = 0.3
    n = 0
    for _ in range(20000):
        t = rng.uniform(0.0, t_end) if rng.uniform() < 0.5 else hmax * rng.integers(0, 60)
        # steps a rounding below h_max (t_new - t on the grid), and grid steps
        near = hmax * (1.0 - 10.0 ** rng.uniform(-17, -1))
        h = near if rng.uniform() < 0.5 else hmax * 2.0 ** -rng.integers(0, 6)
        edge = rng.choice([0.0, core.ERR_GROWS, 0.43, 0.999])
        err = 10.0 ** rng.uniform(-12, 0) if rng.uniform() < 0.9 else edge
        rej = np.bool_(rng.uniform() < 0.2)
        old = h * core.grow_factor(err, rej)
        new = core.next_step(h, err, rej, hmax)
        n += new != old
        assert core.grid_step(t, new, hmax, t_end) == core.grid_step(t, old, hmax, t_end), (t, h, err, rej)
        assert min(new, hmax) == min(old, hmax)
    assert n > 5000  # the power was skipped, and the steps are still the same
