"""Goal planner benchmark: random reachable goals, checked by an independent path.

For N random goals inside the reachable region of the vertical defaults
(:func:`pitchbot.goal.random_goals`: rim levels uniform in [-0.4, 0.15] m, each
drawn from an atlas throw's own downward crossing, boxes 0.15 m wide), the
planner picks a throw by the closed form alone (``verify="none"``); then each
picked throw is checked by the independent path: the whole throw re-simulated
with the scipy reference simulator (:func:`pitchbot.engine.reference.simulate_reference`)
and the flight and the link after release integrated numerically with solve_ivp
and events (:func:`pitchbot.flight.check_flight_numeric`).  Prints one row per
goal and the success rate.

    python benchmarks/goal.py [--n 20] [--seed 1] [--pick fastest]

Timing on a shared 2-core machine is noisy.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pitchbot.goal import (
    GoalOptions,
    cached_atlas,
    flight_table,
    plan_goal,
    random_goals,
    verify_throw,
    vertical_defaults,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20, help="number of random goals (default: 20)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the goals (default: 1)")
    ap.add_argument("--pick", default="fastest", choices=("fastest", "slowest", "safest"))
    args = ap.parse_args()
    params = vertical_defaults()
    t0 = time.perf_counter()
    atlas = cached_atlas(params, "vertical", progress=False)
    table = flight_table(atlas)
    print(f"atlas: {len(table)} throws, {int(table.valid.sum())} valid ({time.perf_counter() - t0:.1f} s)")
    goals = random_goals(table, params, args.n, np.random.default_rng(args.seed))
    header = (
        f"{'#':>3} {'x [m]':>8} {'y [m]':>7} {'status':>11} {'sol':>4} {'t_enter':>8} {'margin':>8}  "
        f"{'check':>10} {'dx [mm]':>8} {'c.margin':>8} {'time':>6}"
    )
    print(header)
    ok = 0
    planned = 0
    for k, box in enumerate(goals):
        t = time.perf_counter()
        plan = plan_goal(box, params, "vertical", table, args.pick, GoalOptions(verify="none", seed=k))
        ch = plan.chosen
        if plan.ok and ch is not None:
            planned += 1
            check = verify_throw(ch.weights, box, params, "vertical")
            ok += bool(check.entered)
            dx = (check.x - ch.landing.x) * 1000
            print(
                f"{k + 1:>3} {box.x:8.3f} {box.y:7.3f} {plan.status:>11} {len(plan.solutions):>4} "
                f"{ch.landing.t_enter:8.3f} {ch.landing.min_margin * 1000:8.1f}  {check.reason:>10} "
                f"{dx:8.3f} {check.min_margin * 1000:8.1f} {time.perf_counter() - t:6.1f}"
            )
        else:
            print(
                f"{k + 1:>3} {box.x:8.3f} {box.y:7.3f} {plan.status:>11} {len(plan.solutions):>4} "
                f"{'-':>8} {'-':>8}  {'-':>10} {'-':>8} {'-':>8} {time.perf_counter() - t:6.1f}"
            )
    n = len(goals)
    print(
        f"planned {planned}/{n}; entered by the independent path: {ok}/{n} = {100.0 * ok / max(n, 1):.1f} %"
    )


if __name__ == "__main__":
    main()
