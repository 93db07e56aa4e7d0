"""CLI commands for throwing into a box: ``plan-goal`` and ``study vertical``.

Registered in :mod:`pitchbot.cli` through :data:`COMMANDS`.  The commands parse,
call :mod:`pitchbot.goal` and print.

Robot parameters: these commands start from the vertical-plane defaults
(:func:`pitchbot.goal.vertical_defaults`: theta0 = 0, torque_gain = 0.25 N m,
hold_torque = true) -- or from the horizontal defaults with ``--base horizontal``
-- then apply ``--config FILE``, then ``--set NAME=VALUE``.  A config file written
by ``pitchbot params`` holds every parameter, so it replaces the base entirely.

Exit codes: 0 planned (the pick enters the box and passed the independent check),
1 unreachable goal (the nearest miss is printed) or a pick the independent check
rejected, 2 bad input.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from pitchbot.cli.common import (
    Command,
    _param_list,
    add_cluster_options,
    add_family_options,
    add_friction_options,
    add_no_slip_option,
    add_robot_name_option,
    check_output_path,
    family_from_args,
    friction_assignments,
    print_json,
)
from pitchbot.outputs import check_output_folder, output_folder
from pitchbot.params import PLANES, ParameterError
from pitchbot.validate import Range, seed_arg

#: Limits of the goal options (documented in --help).
GOAL_XY = Range(-100.0, 100.0, "m")
WIDTH = Range(0.0, 10.0, "m", lo_open=True)
WALL_HEIGHT = Range(0.0, 10.0, "m", lo_open=True)
WALL_THICKNESS = Range(0.0, 1.0, "m", lo_open=True)
SEEDS = Range(1, 1000, "seeds", integer=True)
ITERATIONS = Range(0, 100_000, "iterations", integer=True)

__all__ = ["COMMANDS", "register"]

_PICK_HELP = (
    "which solution to return when several throws reach the goal: fastest = the shortest time from the "
    "start of the command to entering the box (release time + flight time; the paper's choice), "
    "slowest = the longest, safest = the largest smaller rim margin (default: %(default)s)"
)

_BOX_NOTE = """\
The box: an open-top box whose opening is centred at (x, y) (y = rim level, the top of the walls),
inner width --width, walls --wall-height tall and --wall-thickness thick, with a floor.  The disk
enters when its centre comes down through the rim level with the whole disk inside the opening,
without touching a wall or rim from outside first and without being struck again by the link.
Margins (m): the smaller of the clearance at that crossing and the closest approach to each wall.
"""

_STUDY_BOX_NOTE = """\
The boxes: V1 has its opening centred at (-0.70, -0.10) m, V2 at (-1.30, -0.30) m (y = rim level,
the top of the walls); both {width:g} m wide inside, walls {wall_height:g} m tall and {wall_thickness:g} m
thick, with a floor (pitchbot.flight.DEFAULT_BOX; use plan-goal for other boxes).  The disk enters
when its centre comes down through the rim level with the whole disk inside the opening, without
touching a wall or rim from outside first and without being struck again by the link.
"""

_NOTE = """\
Planner: seeds from the atlas (the paper's grid, 101,871 throws, cached in $PITCHBOT_CACHE or
~/.cache/pitchbot unless --atlas is given), annealing then bounded least squares on the landing
error, re-simulation with the closed-form box test, then the independent check of the pick: the
whole throw again with the scipy reference simulator and the flight and the link integrated
numerically (solve_ivp with events).

Robot: the vertical defaults (theta0 = 0, torque_gain = 0.25 N m, hold_torque = true; others as
the horizontal robot), or --base horizontal; then --robot (its vertical values with --base
vertical), then --config, then --set, then --mu.
"""


def _robot_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("robot")
    g.add_argument(
        "--plane",
        choices=PLANES,
        default="vertical",
        help="plane of the throw; a box goal needs gravity, so horizontal is refused (default: %(default)s)",
    )
    g.add_argument(
        "--base",
        choices=("vertical", "horizontal"),
        default="vertical",
        help="defaults to start from before --config/--set: the vertical-plane set-up "
        "(theta0 = 0, torque_gain = 0.25 N m, hold_torque = true) or the horizontal robot "
        "(default: %(default)s)",
    )
    add_robot_name_option(g)
    g.add_argument(
        "--config",
        metavar="FILE",
        default=None,
        help="TOML file of robot parameters (canonical names, SI units), applied over --base and --robot",
    )
    g.add_argument(
        "--set",
        dest="assignments",
        metavar="NAME=VALUE",
        action="append",
        default=[],
        help="set one parameter after --config; repeatable. Numbers may be written as expressions "
        "(-pi/2, (1+2)/4). Names [unit] allowed range: " + _param_list(),
    )
    add_friction_options(g)


def _box_arguments(parser: argparse.ArgumentParser, goal: bool) -> None:
    from pitchbot.params import GOAL_BOX_DEFAULTS as DEFAULT_BOX

    g = parser.add_argument_group("goal box")
    if goal:
        g.add_argument(
            "--goal",
            nargs=2,
            type=GOAL_XY.arg(),
            metavar=("X", "Y"),
            required=True,
            help="centre of the box opening [m], each -100 to 100; Y is the rim level (joint at the origin)",
        )
    g.add_argument(
        "--width",
        type=WIDTH.arg(),
        default=DEFAULT_BOX["width"],
        metavar="W",
        help="inner width of the opening [m], > 0 and <= 10 (default: %(default)s)",
    )
    g.add_argument(
        "--wall-height",
        type=WALL_HEIGHT.arg(),
        default=DEFAULT_BOX["wall_height"],
        metavar="H",
        help="wall height below the rim [m], > 0 and <= 10 (default: %(default)s)",
    )
    g.add_argument(
        "--wall-thickness",
        type=WALL_THICKNESS.arg(),
        default=DEFAULT_BOX["wall_thickness"],
        metavar="T",
        help="wall and floor thickness [m], > 0 and <= 1 (default: %(default)s)",
    )


def _planner_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("planner")
    g.add_argument("--pick", choices=("fastest", "slowest", "safest"), default="fastest", help=_PICK_HELP)
    g.add_argument(
        "--atlas",
        metavar="FILE",
        default=None,
        help="atlas from `pitchbot search` (same parameters and plane) to seed from "
        "(default: the cached atlas of the paper's grid)",
    )
    g.add_argument(
        "--seeds", type=SEEDS.arg(), default=10, metavar="K",
        help="atlas throws refined, 1 to 1000 (default: %(default)s)",
    )  # fmt: skip
    g.add_argument(
        "--iterations",
        type=ITERATIONS.arg(),
        default=60,
        metavar="N",
        help="annealing iterations, all seeds in parallel (0: skip), 0 to 1e5 (default: %(default)s)",
    )
    g.add_argument("--seed", type=seed_arg(), default=0,
                   help="random seed of the annealing, 0 to 2**63-1 (default: %(default)s)")  # fmt: skip
    g.add_argument(
        "--verify",
        choices=("pick", "all", "none"),
        default="pick",
        help="which solutions get the independent check (default: %(default)s)",
    )
    add_no_slip_option(g)


def robot_for_goal(args: argparse.Namespace):
    """RobotParams from --base, --robot, --config, --set and --mu."""
    from pitchbot.goal import base_params
    from pitchbot.params import load_params

    assignments = [*args.assignments, *friction_assignments(args)]
    return load_params(
        args.config, assignments, base=base_params(args.base), plane=args.base,
        robot=getattr(args, "robot", None),
    )  # fmt: skip


def _check_gravity(params, plane: str) -> None:
    """A box goal needs a falling disk: refuse the air table (or g = 0) before any work."""
    if plane != "vertical":
        raise ParameterError(
            f"--plane {plane}: a box goal needs gravity (the disk must come down into the box), but the "
            "horizontal plane is the air table; allowed: --plane vertical"
        )
    if not params.gravity(plane) > 0:
        raise ParameterError(f"g = {params.g!r} m/s^2: a box goal needs gravity; allowed: g > 0")


def _options(args: argparse.Namespace):
    from pitchbot.goal import GoalOptions

    if args.seeds < 1:
        raise ParameterError(f"--seeds {args.seeds}; allowed: an integer >= 1")
    if args.iterations < 0:
        raise ParameterError(f"--iterations {args.iterations}; allowed: an integer >= 0")
    return GoalOptions(
        n_seeds=args.seeds, anneal_iterations=args.iterations, seed=args.seed, verify=args.verify,
        no_slip=getattr(args, "no_slip", False),
    )


def _atlas(args: argparse.Namespace, params, plane: str):
    from pitchbot.goal import cached_atlas

    if args.atlas:
        from pitchbot.search import load_atlas

        return load_atlas(args.atlas, params=params, plane=plane)
    return cached_atlas(params, plane, progress=True)


def _box(args: argparse.Namespace, x: float, y: float, params):
    from pitchbot.flight import GoalBox

    for name, value in (
        ("--goal X", x),
        ("--goal Y", y),
        ("--width", args.width),
        ("--wall-height", args.wall_height),
        ("--wall-thickness", args.wall_thickness),
    ):
        if not math.isfinite(value):
            raise ParameterError(f"{name} = {value!r}; allowed: a finite number (m)")
    box = GoalBox(x, y, args.width, args.wall_height, args.wall_thickness)
    return box.check_for(params)


def _mm(x: float) -> str:
    return f"{x * 1000:.1f} mm" if math.isfinite(x) else str(x)


def format_plan(plan) -> str:
    """A readable summary of a :class:`~pitchbot.goal.GoalPlan`."""
    b = plan.goal
    lines = [
        f"goal       box opening at ({b.x:g}, {b.y:g}) m, width {b.width:g} m, walls {b.wall_height:g} m "
        f"x {b.wall_thickness:g} m ({plan.plane} plane)",
        f"status     {plan.status}: {plan.message}",
    ]
    ch = plan.chosen
    if ch is not None:
        rel = ch.throw.release
        lm = ch.landing
        lines.append("weights    " + " ".join(f"{w:.6f}" for w in ch.weights))
        if rel is not None:
            lines.append(
                f"release    t = {rel.t:.4f} s from the {rel.mode.label}, v = {rel.v:.4f} m/s, "
                f"direction {rel.direction_deg:.2f} deg, omega {rel.omega_deg_s:.1f} deg/s, at "
                f"({rel.position[0]:.4f}, {rel.position[1]:.4f}) m"
            )
        crossing = (
            f"rim level crossed at x = {lm.x:.4f} m after {lm.t_flight:.4f} s (enters {lm.t_enter:.4f} s "
            "after the start)"
            if math.isfinite(lm.x)
            else "the disk never comes down through the rim level"
        )
        lines.append(
            f"landing    {lm.reason}: {crossing}, margins left {_mm(lm.margins['left'])}, "
            f"right {_mm(lm.margins['right'])}"
        )
        if ch.check is not None:
            c = ch.check
            lines.append(
                f"check      {c.reason} (reference simulator + solve_ivp flight): x = {c.x:.4f} m, "
                f"t_flight = {c.t_flight:.4f} s, margins {_mm(c.margins['left'])} / {_mm(c.margins['right'])}"
            )
    sols = plan.solutions
    if sols:
        lines.append(f"solutions  {len(sols)} distinct (t_enter [s], min margin [mm], weights):")
        for c in sorted(sols, key=lambda c: c.landing.t_enter):
            mark = "*" if c is ch else " "
            lines.append(
                f"  {mark} {c.landing.t_enter:.4f}  {c.landing.min_margin * 1000:6.1f}  "
                + " ".join(f"{w:+.4f}" for w in c.weights)
            )
    return "\n".join(lines)


# ----------------------------------------------------------------------------- plan-goal
def _family_table(args: argparse.Namespace, params, fam, limits):
    """The flight table of a family other than the robot's own (cached, keyed by the family)."""
    from pitchbot.goal.flights import family_flight_table

    base_atlas, base_key = None, None
    if args.atlas or (params.torque_family == "rbf" and params.n_weights == 4):
        base_atlas = _atlas(args, params, args.plane)
        if args.atlas:
            st = Path(args.atlas).stat()
            base_key = {"file": str(Path(args.atlas).resolve()), "size": st.st_size, "mtime": st.st_mtime}
    table = family_flight_table(
        fam, args.plane, base_atlas, seed=0, limits=limits, base_key=base_key, progress=True,
        allow_slip=not args.no_slip,
    )  # fmt: skip
    if not table.valid.any():
        raise ParameterError(
            f"no throw of the {fam.name} family releases the disk validly"
            + (" within the torque limits" if limits is not None else "")
            + "; allowed: a family or limits that some throw meets"
        )
    return table


def _plan_with_family(args: argparse.Namespace, params, box, options):
    """plan_goal with the family options: today's path without them, else the family's table."""
    from pitchbot.families import family_of
    from pitchbot.goal import plan_goal

    fam, limits, robot = family_from_args(args, params)
    limits = limits if limits.active else None
    own = fam.fixed_basis and repr(fam) == repr(family_of(params)) and robot == params
    if own and limits is None:
        return plan_goal(box, params, args.plane, _atlas(args, params, args.plane), args.pick, options)
    if own:  # the robot's own command under limits: its atlas, the limits as constraints
        atlas = _atlas(args, params, args.plane)
        return plan_goal(box, params, args.plane, atlas, args.pick, options, family=fam, limits=limits)
    table = _family_table(args, params, fam, limits)
    return plan_goal(box, params, args.plane, table, args.pick, options, family=fam, limits=limits)


def _plan_goal_arguments(parser: argparse.ArgumentParser) -> None:
    _box_arguments(parser, goal=True)
    _planner_arguments(parser)
    _robot_arguments(parser)
    add_family_options(parser)
    add_cluster_options(parser)
    out = parser.add_argument_group("output")
    out.add_argument(
        "--json",
        action="store_true",
        help="print JSON: status, message, goal, weights, release (as in simulate), landing "
        "{x [m], t_flight [s], t_enter [s], margins {left, right} [m], ...}, check, pick, "
        "candidates (every distinct solution), params",
    )
    out.add_argument(
        "--plot",
        metavar="FILE",
        help="draw Figs. 22-23: link and disk snapshots, the flight, the box, the torque "
        "(format from the extension)",
    )
    out.add_argument(
        "--export",
        metavar="DIR",
        help="write torque.csv (time_s, torque_Nm at 1 kHz) and plan.json into DIR: a new folder, an "
        "empty one or one pitchbot wrote (replaced whole; a folder with other files is refused) "
        "(default: none)",
    )


def _plan_goal_run(args: argparse.Namespace) -> int:
    from pitchbot.goal import export_goal_plan

    params = robot_for_goal(args)
    _check_gravity(params, args.plane)
    box = _box(args, args.goal[0], args.goal[1], params)
    options = _options(args)
    if args.plot:
        from pitchbot.plots import PLOT_FORMATS

        check_output_path(args.plot, PLOT_FORMATS, "--plot")
    if args.export:
        check_output_folder(args.export, "--export")
    plan = _plan_with_family(args, params, box, options)
    if args.plot:
        from pitchbot.goal.plots import plot_goal_plan

        plot_goal_plan(plan, args.plot)
    written = {}
    if args.export and plan.chosen is not None:
        with output_folder(args.export, "--export") as tmp:
            done = export_goal_plan(plan, tmp)
        written = {k: Path(args.export) / Path(v).relative_to(tmp) for k, v in done.items()}
    if args.json:
        print_json(plan.to_dict())
    else:
        print(format_plan(plan))
        if args.plot:
            print(f"plot       {args.plot}")
        if written:
            print("export     " + ", ".join(str(p) for p in written.values()))
    return 0 if plan.ok else 1


# ----------------------------------------------------------------------------- study vertical
def _study_arguments(parser: argparse.ArgumentParser) -> None:
    _planner_arguments(parser)
    _robot_arguments(parser)
    add_family_options(parser)
    add_cluster_options(parser)
    out = parser.add_argument_group("output")
    out.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="write v1.png, v2.png (Figs. 22-23), fig20.png (the atlas) and v1/, v2/ "
        "(torque.csv, plan.json) into DIR: a new folder, an empty one or one pitchbot wrote (replaced "
        "whole; a folder with other files is refused) (default: no files)",
    )
    out.add_argument("--json", action="store_true", help="print the study as JSON")


def _study_run(args: argparse.Namespace) -> int:
    from pitchbot.goal import run_vertical_study

    params = robot_for_goal(args)
    _check_gravity(params, args.plane)
    options = _options(args)
    if args.out is not None:
        check_output_folder(args.out, "--out")
    from pitchbot.families import family_of

    fam, limits, robot = family_from_args(args, params)
    limits = limits if limits.active else None
    own = fam.fixed_basis and repr(fam) == repr(family_of(params)) and robot == params
    atlas = _atlas(args, params, args.plane) if own else _family_table(args, params, fam, limits)
    kw = {} if own and limits is None else {"family": fam, "limits": limits}
    from pitchbot.progress import StepBar

    with StepBar("study vertical") as bar:
        if args.out is None:
            study = run_vertical_study(
                params, atlas, None, args.plane, args.pick, options, progress=bar.update, **kw
            )
        else:  # a new folder, moved into place complete (nothing is left on failure)
            with output_folder(args.out, "--out") as tmp:
                study = run_vertical_study(
                    params, atlas, tmp, args.plane, args.pick, options, progress=bar.update, **kw
                )
            study.files = {
                k: [Path(args.out) / Path(f).relative_to(tmp) for f in v] for k, v in study.files.items()
            }
    if args.json:
        print_json(study.to_dict())
    else:
        for name, plan in study.plans.items():
            print(f"== Throw {name}")
            print(format_plan(plan))
            print()
        print("reachable region (downward rim crossings of valid atlas throws, box outside the swing):")
        print("  rim y [m]   throws   x 5%..95% [m]       x min..max [m]")
        for row in study.region:
            print(
                f"  {round(row['y'], 6) + 0.0:+8.2f}  {row['n']:7d}   {row['x_p5']:+.3f} .. "
                f"{row['x_p95']:+.3f}   "
                f"{row['x_min']:+.3f} .. {row['x_max']:+.3f}"
            )
        for name, files in study.files.items():
            print(f"files {name}: " + ", ".join(str(f) for f in files))
    return 0 if all(p.ok for p in study.plans.values()) else 1


def _study_note() -> str:
    from pitchbot.params import GOAL_BOX_DEFAULTS  # = pitchbot.flight.DEFAULT_BOX, without numpy

    return _STUDY_BOX_NOTE.format(**GOAL_BOX_DEFAULTS) + "\n" + _NOTE


COMMANDS = [
    Command(
        "plan-goal",
        "plan a throw that lands the disk in an open-top box (vertical plane)",
        _plan_goal_arguments,
        _plan_goal_run,
        description="Plan a torque command that throws the disk into an open-top box at --goal X Y "
        "(paper section 6).",
        epilog=_BOX_NOTE + "\n" + _NOTE + "\nexamples:\n  pitchbot plan-goal --goal -0.7 -0.1\n"
        "  pitchbot plan-goal --goal -1.3 -0.3 --pick safest --json\n"
        "  pitchbot plan-goal --goal -0.7 -0.1 --plot v.png --export out/\n"
        "  pitchbot plan-goal --goal -0.7 -0.1 --family spline --n-basis 8 --tau-max 0.4\n\n"
        "torque families: with --family/--n-basis/--free-centers/--free-widths the planner searches that "
        "family's parameters; its flight table (the atlas's valid throws projected into the family, at most "
        "20,000, plus 2,000 random vectors of the family's box, seed 0) is simulated once and cached as "
        "goal-family-<plane>-<hash>.npz, keyed by the family, the limits and the robot. "
        "--tau-max/--tau-rate-max are constraints (commands above them are invalid throws, never clipped).\n",
    ),
    Command(
        "study vertical",
        "throws V1 and V2 into a box in the vertical plane (Figs. 20, 22, 23)",
        _study_arguments,
        _study_run,
        description="Plan, draw and export throws V1 (box at (-0.70, -0.10) m) and V2 (box at (-1.30, -0.30) "
        "m), and print the reachable region.",
        epilog=_study_note(),
    ),
]


def register(subparsers=None) -> list[Command]:
    """The commands of this module (the CLI reads :data:`COMMANDS`)."""
    return COMMANDS
