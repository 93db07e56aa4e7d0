"""CLI commands of the planners and studies: ``plan``, ``study independent``, ``study two-variable``.

Registered in :mod:`pitchbot.cli` through :data:`COMMANDS`.  The commands only
parse, call :mod:`pitchbot.plan` / :mod:`pitchbot.studies` and print.

Exit codes: 0 planned (every throw verified), 1 a target was not reached (the
nearest throw found is printed with its errors) or a re-simulation disagreed,
2 bad input.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from pitchbot.cli.common import (
    Command,
    add_cluster_options,
    add_family_options,
    add_no_slip_option,
    add_robot_options,
    check_output_path,
    family_from_args,
    print_json,
    robot_from_args,
)
from pitchbot.outputs import check_output_folder, output_folder
from pitchbot.params import ParameterError
from pitchbot.validate import DIRECTION_RANGE, SPEED_RANGE, SPIN_RANGE, Range, check_budget, seed_arg

#: Limits of the planner options (documented in --help).
ITERATIONS = Range(1, 100_000, "iterations", integer=True)
SEEDS = Range(1, 1000, "seeds", integer=True)
TOL_V = Range(0.0, 10.0, "m/s", lo_open=True)
TOL_D = Range(0.0, 180.0, "deg", lo_open=True)
TOL_W = Range(0.0, 1e5, "deg/s", lo_open=True)
RATE = Range(1.0, 1e6, "Hz")
MAX_SAMPLES = 10_000_000
DV = Range(0.0, 10.0, "m/s", lo_open=True)
DD = Range(0.0, 180.0, "deg", lo_open=True)
DW = Range(0.0, 1e5, "deg/s", lo_open=True)
AT_RANGE = Range(0.0, 1.0, lo_open=True)

__all__ = ["COMMANDS", "register"]

_CACHE_NOTE = (
    "Without --atlas the planners use a cached atlas of the paper's grid (101,871 throws) for the "
    "parameters and plane in force, built on first use (a few seconds to a minute) at "
    "$PITCHBOT_CACHE/atlas-<hash>.parquet, default ~/.cache/pitchbot/atlas-<hash>.parquet; the hash "
    "covers the parameters, plane, grid, engine options and version."
)

_ANNEAL_NOTE = (
    "anneal (the paper's method): simulated annealing on J = 100|dv| + 10|dd_b| + 0.1|domega| "
    "(eq. 9) from the nearest atlas throw; N = --iterations steps (default 3000), one throw each; "
    "geometric cooling from T0 = 0.2 J_start to 1e-4; Gaussian neighbour step starting at 0.02 "
    "(weight units), adapted every 50 steps (x1.5 above 40%% acceptance, /1.5 below 15%%, within "
    "[1e-7, 0.02]), reflected into the weight bounds; Metropolis acceptance; the best throw visited is "
    "the answer; J is recorded at every iteration; same --seed, same result. That is the schedule of the "
    "paper's family (four fixed Gaussians); for any other family (--family/--n-basis/--free-*) each "
    "parameter's step is scaled by the half-width of its box, the iterations run as 4 legs for a fixed "
    "basis (3 from the nearest distinct seeds, the last from the best throw so far, each cooled afresh; "
    "one leg with free centres/widths), and the search stops at the first throw within tolerance. "
    "exact (default, beyond the paper): bounded damped Gauss-Newton on the three release equations, "
    "residuals scaled by the tolerances, from --seeds nearest atlas throws (default 8, at least 0.15 "
    "apart), each answer re-simulated; solutions closer than 0.02 in weights are one; the one with the "
    "smallest peak torque is chosen."
)


def _target_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("target (the release state wanted)")
    g.add_argument("--v", type=SPEED_RANGE.arg(), default=None, metavar="V",
                   help="speed [m/s], > 0 and <= 100 (omit to leave it free)")  # fmt: skip
    g.add_argument(
        "--direction",
        type=DIRECTION_RANGE.arg(),
        default=None,
        metavar="D",
        help="direction d_b [deg], atan2(vy, vx), -360 to 720 (taken modulo 360) (omit to leave it free)",
    )
    g.add_argument(
        "--omega",
        type=SPIN_RANGE.arg(),
        default=None,
        metavar="W",
        help="angular velocity [deg/s], positive clockwise, -1e6 to 1e6 (omit to leave it free)",
    )


def _planner_arguments(parser: argparse.ArgumentParser, studies: bool = False) -> None:
    g = parser.add_argument_group("planner")
    g.add_argument(
        "--method",
        choices=("exact", "anneal"),
        default="exact",
        help="exact: solve the release equations (default); anneal: the paper's simulated annealing",
    )
    g.add_argument("--atlas", metavar="FILE", default=None, help="atlas from `pitchbot search` to seed from "
                   "(must match the parameters and plane; default: the cached atlas, see below)")  # fmt: skip
    g.add_argument("--seed", type=seed_arg(), default=0,
                   help="random seed of the annealing, 0 to 2**63-1 (default: %(default)s)")  # fmt: skip
    g.add_argument(
        "--iterations",
        type=ITERATIONS.arg(),
        default=3000,
        metavar="N",
        help="annealing iterations (one throw each), 1 to 1e5 (default: %(default)s)",
    )
    g.add_argument(
        "--seeds", type=SEEDS.arg(), default=8, metavar="K",
        help="exact: atlas seeds tried, 1 to 1000 (default: %(default)s)",
    )  # fmt: skip
    g.add_argument(
        "--bounds",
        default=None,
        metavar="LO:HI,...",
        help="bounds on the weights, one LO:HI for all or one per weight, numbers from -1000 to 1000, "
        "LO < HI (default: the paper's 0:1,-1:1,-1:1,-1:1)",
    )
    g.add_argument("--tol-v", type=TOL_V.arg(), default=1e-4, metavar="DV",
                   help="tolerance on v [m/s], > 0 and <= 10 (default: %(default)s)")  # fmt: skip
    g.add_argument("--tol-direction", type=TOL_D.arg(), default=0.01, metavar="DD",
                   help="tolerance on d_b [deg], > 0 and <= 180 (default: %(default)s)")  # fmt: skip
    g.add_argument("--tol-omega", type=TOL_W.arg(), default=0.1, metavar="DW",
                   help="tolerance on omega [deg/s], > 0 and <= 1e5 (default: %(default)s)")  # fmt: skip
    g.add_argument(
        "--allow-recontact",
        action="store_true",
        help="accept throws whose disk the link touches again after release (default: rejected)",
    )
    add_no_slip_option(g)


def _common(args: argparse.Namespace, params=None):  # noqa: ANN001
    from pitchbot.plan import AnnealSchedule, Bounds, ExactOptions, Tolerance

    params = params or robot_from_args(args)
    if args.iterations < 1:
        raise ParameterError(f"--iterations {args.iterations}; allowed: an integer >= 1")
    if args.seeds < 1:
        raise ParameterError(f"--seeds {args.seeds}; allowed: an integer >= 1")
    bounds = Bounds.parse(args.bounds, params.n_weights) if args.bounds else Bounds.paper(params.n_weights)
    tol = Tolerance(args.tol_v, args.tol_direction, args.tol_omega)
    return params, bounds, tol, AnnealSchedule(iterations=args.iterations), ExactOptions(n_seeds=args.seeds)


def _load_seeds(args: argparse.Namespace, params, plane: str):
    """(Seeds, atlas path, note) from --atlas or the cache."""
    from pitchbot.plan import seeds_from_atlas

    if args.atlas:
        from pitchbot.search.atlas import load_atlas

        atlas = load_atlas(args.atlas, params=params, plane=plane)
        path, note = args.atlas, "given"
    else:
        from pitchbot.plan.cache import cached_atlas, cached_atlas_path
        from pitchbot.progress import status

        path = cached_atlas_path(params, plane)
        if not path.exists():
            status(f"building the atlas cache {path} (once for these parameters)")
        atlas, path, built = cached_atlas(params, plane, progress=True)
        note = "cached, built now" if built else "cached"
    seeds = seeds_from_atlas(atlas, args.allow_recontact, not args.no_slip)
    if len(seeds) == 0:
        raise ParameterError(
            f"atlas {str(path)!r} has no usable released throws; allowed: an atlas with some"
        )
    return seeds, str(path), note


# ----------------------------------------------------------------------------- plan
def _plan_arguments(parser: argparse.ArgumentParser) -> None:
    _target_arguments(parser)
    _planner_arguments(parser)
    add_robot_options(parser, friction=True)
    add_family_options(parser)
    add_cluster_options(parser)
    out = parser.add_argument_group("output")
    out.add_argument("--json", action="store_true", help="print JSON: weights, achieved {v [m/s], "
                     "direction_deg [deg], omega_deg_s [deg/s]}, errors (achieved - target, same units), J, "
                     "method, iterations, status (ok | unreachable), and more")  # fmt: skip
    out.add_argument(
        "--plot",
        metavar="FILE",
        help="draw the paper's per-throw figure: trajectory snapshots [m], J against iteration, "
        "torque command [N m] against time [s] (png, svg, pdf, ...)",
    )
    out.add_argument(
        "--export",
        metavar="DIR",
        help="write DIR/torque.csv (time_s, torque_Nm at --rate) and DIR/plan.json (weights, "
        "parameters, predicted release state) for a motor controller; DIR: a new folder, an empty one "
        "or one pitchbot wrote (replaced whole; a folder with other files is refused) (default: none)",
    )
    out.add_argument("--rate", type=RATE.arg(), default=1000.0, metavar="HZ",
                     help="control rate of --export [Hz], 1 to 1e6, at most 1e7 samples over t_end "
                     "(default: %(default)s)")  # fmt: skip


def _fmt_err(x: float, digits: int = 2) -> str:
    import math

    return "-" if not math.isfinite(x) else f"{x:+.{digits}e}"


def _atlas_robot(path: str):
    """The robot an atlas file was made with (None when its metadata cannot say)."""
    from pitchbot.params import RobotParams
    from pitchbot.search.atlas import read_meta

    try:
        made = read_meta(path).get("params")
        return RobotParams.from_mapping(made) if isinstance(made, dict) else None
    except (ParameterError, OSError, KeyError, TypeError, ValueError, AttributeError):
        return None


def _family_seeds(args: argparse.Namespace, base, fam, limits, target):
    """(Seeds, where they come from, note) for a family other than the robot's own.

    The nearest throws of the base robot's atlas (the paper's grid; only for a 4-weight rbf robot
    or with --atlas) projected into the family, plus 2,000 random vectors of the family's box
    (--seed), simulated, released ones kept (pitchbot.plan.family_seeds).
    """
    from pitchbot.plan import family_seeds
    from pitchbot.progress import status

    base_seeds = None
    where = "2000 random family vectors"
    if args.atlas or (base.torque_family == "rbf" and base.n_weights == 4):
        base_seeds, path, _ = _load_seeds(args, base, args.plane)
        where = f"{path} projected into the family + " + where
    status(f"simulating seeds for the {fam.name} family ({fam.size} parameters)")
    seeds = family_seeds(
        fam, args.plane, target, base_seeds, n_random=2000, seed=args.seed, limits=limits,
        allow_recontact=args.allow_recontact, allow_slip=not args.no_slip,
    )  # fmt: skip
    if len(seeds) == 0:
        raise ParameterError(
            f"no seed of the {fam.name} family releases the disk validly"
            + (" within the torque limits" if limits.active else "")
            + "; allowed: a family, bounds or limits that some throw meets"
        )
    return seeds, where, f"{len(seeds)} seeds"


def _family_atlas(path: str, fam) -> bool:  # noqa: ANN001
    """True when the atlas at ``path`` was searched over this very family (its ``family`` metadata,
    from ``pitchbot search --free-centers ...`` or ``--tau-max``) with the family's robot."""
    from pitchbot.search.atlas import read_meta

    try:
        made = read_meta(path).get("family")
    except (ParameterError, OSError):
        return False
    if not isinstance(made, dict):
        return False
    same = {k: made.get(k) for k in fam.to_dict()} == fam.to_dict()
    return same and _atlas_robot(path) == fam.robot0


def _family_atlas_seeds(args: argparse.Namespace, fam):  # noqa: ANN001
    """(Seeds, path, note) of an atlas searched over the family: rows are its parameter vectors."""
    import dataclasses

    from pitchbot.plan import seeds_from_atlas
    from pitchbot.search.atlas import load_atlas
    from pitchbot.search.family import family_vectors

    atlas = load_atlas(args.atlas, params=fam.robot0, plane=args.plane)
    X, _ = family_vectors(args.atlas, atlas.weights)
    if not fam.fixed_basis:  # rows of free-basis atlases are checked at search time (one robot a row)
        atlas = dataclasses.replace(atlas, weights=X)
    seeds = seeds_from_atlas(atlas, args.allow_recontact, not args.no_slip)
    if len(seeds) == 0:
        raise ParameterError(
            f"atlas {args.atlas!r} has no usable released throws; allowed: an atlas with some"
        )
    return seeds, str(args.atlas), f"searched over the family, {len(seeds)} seeds"


def _plan_run(args: argparse.Namespace) -> int:
    from pitchbot.families import family_of
    from pitchbot.plan import Bounds, Target, export_command, plan

    params = robot_from_args(args)
    fam, limits, robot = family_from_args(args, params)
    # the family's own atlas seeds it: the paper-grid cache for a 4-weight rbf robot, or an --atlas
    # made with the family's robot (pitchbot search --family ...); otherwise seeds are projected
    own = fam.fixed_basis and repr(fam) == repr(family_of(robot))
    if own and robot == params and (args.atlas or (robot.torque_family == "rbf" and robot.n_weights == 4)):
        pass  # no family option changed the robot: today's path (the atlas must match the robot)
    elif own and args.atlas:
        own = _atlas_robot(args.atlas) == robot
    else:
        own = False
    if own and robot == params:
        params, bounds, tol, schedule, exact = _common(args, params)  # today's path, bit for bit
    else:
        saved, args.bounds = args.bounds, None
        _, _, tol, schedule, exact = _common(args, params)
        args.bounds = saved
        lo, hi = fam.lower[: fam.n_basis], fam.upper[: fam.n_basis]
        if args.bounds:
            wb = Bounds.parse(args.bounds, fam.n_basis)
            lo, hi = wb.lo, wb.hi
        bounds = Bounds(*fam.bounds_with(lo, hi))
        if own:
            params = robot
    target = Target(args.v, args.direction, args.omega)
    if args.plot:
        from pitchbot.plots import PLOT_FORMATS

        check_output_path(args.plot, PLOT_FORMATS, "--plot")
    if args.export:
        check_budget(f"--export at --rate {args.rate:g} Hz over t_end = {params.t_end:g} s",
                     params.t_end * args.rate + 1, MAX_SAMPLES, "a lower --rate or t_end (no option)",
                     "samples")  # fmt: skip
        check_output_folder(args.export, "--export")
    if own:
        seeds, atlas_path, note = _load_seeds(args, params, args.plane)
    elif args.atlas and _family_atlas(args.atlas, fam):
        seeds, atlas_path, note = _family_atlas_seeds(args, fam)
    else:
        seeds, atlas_path, note = _family_seeds(args, params, fam, limits, target)
    result = plan(
        target, seeds, args.method, params, args.plane, bounds, tol, seed=args.seed, schedule=schedule,
        exact=exact, allow_recontact=args.allow_recontact, allow_slip=not args.no_slip,
        family=fam, limits=limits if limits.active else None,
    )  # fmt: skip
    files = []
    if args.plot:
        from pitchbot.plan.plots import plot_plan

        files.append(str(plot_plan(result, args.plot)))
    if args.export:  # a new folder, moved into place complete (nothing is left on failure)
        with output_folder(args.export, "--export") as tmp:
            written = export_command(result, tmp, args.rate)
        files += [str(Path(args.export) / written[k].name) for k in ("csv", "json")]
    if args.json:
        d = result.to_dict()
        d["atlas"] = atlas_path
        d["files"] = files
        print_json(d)
    else:
        a, e = result.achieved, result.errors
        tv, td, tw = target.values()
        print(f"status     {result.status}: {result.message}")
        print(f"method     {result.method}, {result.iterations} iterations, {result.n_throws} throws, "
              f"{result.time_s:.3f} s")  # fmt: skip
        print(f"atlas      {atlas_path} ({note})")
        print(f"family     {fam!r}" + (f"; limits {limits.to_dict()}" if limits.active else ""))
        print("weights    " + " ".join(f"{w:.6f}" for w in result.weights))
        if not fam.fixed_basis and result.x is not None:
            pairs = zip(fam.names[fam.n_basis :], result.x[fam.n_basis :], strict=True)
            print("basis      " + " ".join(f"{n}={v:.6f}" for n, v in pairs))
        print(f"{'':11}{'target':>12}{'achieved':>14}{'error':>12}{'tolerance':>11}")
        rows = [("v [m/s]", tv, a[0], e[0], tol.v, 6), ("d_b [deg]", td, a[1], e[1], tol.direction_deg, 4),
                ("omega [deg/s]", tw, a[2], e[2], tol.omega_deg_s, 3)]  # fmt: skip
        for name, t, x, err, tl, dg in rows:
            ts = "free" if t is None else f"{t:.{dg}f}"
            xs = f"{x:.{dg}f}" if math.isfinite(x) else "none"
            print(f"{name:<13}{ts:>10}{xs:>14}{(_fmt_err(err) if t is not None else '-'):>12}{tl:>11g}")
        print(f"J          {result.J:.4g}")
        if result.throw is not None:
            th = result.throw
            print(f"release    {th.status.label}, t = {th.end_time:.4f} s; recontact: "
                  f"{'yes' if th.recontact else 'no'}; peak torque {result.peaks[0]:.4f} N m, "
                  f"peak rate {result.peaks[1]:.4f} N m/s")  # fmt: skip
        if result.method == "exact":
            print(
                f"solutions  {result.n_solutions} distinct (weights >= 0.02 apart), "
                f"chosen by {result.selection}"
            )
        for f in files:
            print(f"wrote      {f}")
    return 0 if result.ok else 1


# ----------------------------------------------------------------------------- studies
def _study_arguments(parser: argparse.ArgumentParser, independent: bool) -> None:
    _planner_arguments(parser, studies=True)
    add_family_options(parser)
    add_robot_options(parser, friction=True)
    add_cluster_options(parser)
    g = parser.add_argument_group("study")
    if independent:
        g.add_argument("--dv", type=DV.arg(), default=0.26,
                       help="full width of the velocity change of throws 1-2 [m/s], > 0 and <= 10 "
                       "(default: the paper's %(default)s)")  # fmt: skip
        g.add_argument("--dd", type=DD.arg(), default=9.8,
                       help="full width of the direction change of throws 3-4 [deg], > 0 and <= 180 "
                       "(default: the paper's %(default)s)")  # fmt: skip
        g.add_argument("--domega", type=DW.arg(), default=40.0,
                       help="full width of the spin change of throws 5-6 [deg/s], > 0 and <= 1e5 "
                       "(default: %(default)s, inside the default robot's range)")  # fmt: skip
        g.add_argument("--at-range", type=AT_RANGE.arg(), default=None, metavar="F",
                       help="measure the ranges first and plan throws 1-6 at the fraction F of them "
                       "(e.g. 0.9; > 0 and <= 1) instead of --dv/--dd/--domega")  # fmt: skip
        g.add_argument("--no-ranges", action="store_true",
                       help="skip the reach of each variable (continuation from the base point, one-sided "
                       "reaches minus/plus and the full width)")  # fmt: skip
        g.add_argument("--reach-variables", default="v,direction_deg,omega_deg_s", metavar="NAMES",
                       type=_variables_arg,
                       help="comma-separated variables whose reach is walked, among v, direction_deg, "
                       "omega_deg_s (default: all three; a walk takes seconds to minutes)")  # fmt: skip
        g.add_argument("--bisection", action="store_true",
                       help="also measure the old range: the widest symmetric change found by doubling then "
                       "bisection (it under-reports where one trial point fails)")  # fmt: skip
    out = parser.add_argument_group("output")
    out.add_argument("--json", action="store_true", help="print the study as JSON")
    out.add_argument(
        "--plot-dir",
        metavar="DIR",
        help="write the study's figures into DIR (png): a new "
        "folder, an empty one or one pitchbot wrote (replaced whole; other folders refused) "
        "(default: no figures)",
    )


def _variables_arg(text: str) -> tuple[str, ...]:
    names = tuple(x.strip() for x in text.split(",") if x.strip())
    allowed = ("v", "direction_deg", "omega_deg_s")
    bad = [x for x in names if x not in allowed]
    if bad or not names or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not allowed; allowed: distinct names among {', '.join(allowed)}, comma-separated"
        )
    return names


def _check_dir(path: str) -> None:
    check_output_folder(path, "--plot-dir")


def _study_finish(args, study, figures) -> int:
    if args.json:
        d = study.to_dict()
        d["figures"] = figures
        print_json(d)
    else:
        print(study.table())
        for f in figures:
            print(f"wrote {f}")
    return 0 if all(t.verified for t in study.throws) else 1


def _study_setup(args: argparse.Namespace, what: str):
    """Shared set-up of the study commands: parameters, --plot-dir check, seeds, the atlas line.

    Returns (params, bounds, tol, schedule, exact, seeds).
    """
    params, bounds, tol, schedule, exact = _common(args)
    if args.plot_dir:
        _check_dir(args.plot_dir)
    seeds, atlas_path, note = _load_seeds(args, params, args.plane)
    if not args.json:
        print(f"atlas {atlas_path} ({note}); method {args.method}{what}")
    return params, bounds, tol, schedule, exact, seeds


def _study_figures(args: argparse.Namespace, study, main_figure) -> list[str]:
    """Write the study's figures into --plot-dir (main figure, then one per throw)."""
    if not args.plot_dir:
        return []
    from pitchbot.plan.plots import plot_study_throws

    with output_folder(args.plot_dir, "--plot-dir") as tmp:
        written = [main_figure(tmp)]
        written += plot_study_throws(study, tmp, prefix="throw")
    return [str(Path(args.plot_dir) / Path(p).name) for p in written]


def _independent_run(args: argparse.Namespace) -> int:
    from pitchbot.progress import StepBar
    from pitchbot.studies import BASE_POINT, study_independent

    params0, bounds, tol, schedule, exact = _common(args)
    family, limits, robot = family_from_args(args, params0)
    own = family.fixed_basis and robot == params0
    limits = limits if limits.active else None
    if args.bounds and not own:
        from pitchbot.plan import Bounds

        bounds = Bounds.parse(args.bounds, family.size)
    elif not own:
        bounds = None  # the family's own box
    params, _b, tol, schedule, exact, seeds = _study_setup(
        args, "" if own else f"; family {family.name}, {family.n_basis} basis functions"
    )
    if not own:
        from pitchbot.plan import Target, family_seeds
        from pitchbot.progress import status

        status(f"seeds for the {family.name} family: atlas throws near the base point projected, random ones")
        seeds = family_seeds(family, args.plane, Target(*BASE_POINT), base_seeds=seeds, n_random=2000,
                             n_project=5000, allow_recontact=args.allow_recontact,
                             allow_slip=not args.no_slip)  # fmt: skip
    with StepBar("study independent") as bar:
        study = study_independent(
            seeds, family.robot0, args.plane, args.method, dv=args.dv, dd=args.dd, domega=args.domega,
            ranges=args.bisection and not args.no_ranges, at_range=args.at_range, seed=args.seed,
            bounds=bounds, tolerance=tol, schedule=schedule, exact=exact,
            allow_recontact=args.allow_recontact, allow_slip=not args.no_slip, progress=bar.update,
            reach=not args.no_ranges, reach_variables=args.reach_variables,
            family=None if own else family, limits=limits,
        )  # fmt: skip
    from pitchbot.plan.plots import plot_independent

    figures = _study_figures(args, study, lambda tmp: plot_independent(study, tmp / "fig9-independent.png"))
    return _study_finish(args, study, figures)


def _two_variable_run(args: argparse.Namespace) -> int:
    from pitchbot.progress import StepBar
    from pitchbot.studies import study_two_variable

    params0 = robot_from_args(args)
    family, limits, robot = family_from_args(args, params0)
    own = family.fixed_basis and robot == params0
    limits = limits if limits.active else None
    params, bounds, tol, schedule, exact, seeds = _study_setup(
        args, "; spin free" + ("" if own else f"; family {family.name}, {family.n_basis} basis functions")
    )
    if not own:
        from pitchbot.plan import Bounds
        from pitchbot.progress import status
        from pitchbot.studies import two_variable_seeds

        bounds = Bounds.parse(args.bounds, family.size) if args.bounds else None
        status(f"seeds for the {family.name} family: atlas throws near A-E projected, random ones")
        seeds = two_variable_seeds(
            family, seeds, args.plane, seed=args.seed, limits=limits,
            allow_recontact=args.allow_recontact, allow_slip=not args.no_slip,
        )  # fmt: skip
    with StepBar("study two-variable") as bar:
        study = study_two_variable(
            seeds, params, args.plane, args.method, seed=args.seed, bounds=bounds, tolerance=tol,
            schedule=schedule, exact=exact, allow_recontact=args.allow_recontact, allow_slip=not args.no_slip,
            progress=bar.update, family=None if own else family, limits=limits,
        )  # fmt: skip
    from pitchbot.plan.plots import plot_two_variable

    figures = _study_figures(
        args, study, lambda tmp: plot_two_variable(study, tmp / "fig8-two-variable.png", seeds)
    )
    return _study_finish(args, study, figures)


_PLAN_EPILOG = (
    "methods:\n  " + _ANNEAL_NOTE.replace("%%", "%") + "\n\n" + _CACHE_NOTE + "\n\n"
    "exit codes: 0 planned within tolerance; 1 unreachable (the nearest throw found and its errors are "
    "printed); 2 bad input.\n\n"
    "examples:\n"
    "  pitchbot plan --v 1.23 --direction 195.0 --omega 868.4\n"
    "  pitchbot plan --v 1.23 --direction 195.0 --omega 868.4 --method anneal --seed 1 --plot throw.png\n"
    "  pitchbot plan --v 1.23 --direction 195.0 --omega 868.4 --json --export out/\n"
    "  pitchbot plan --v 1.0 --direction 190 --atlas paper.parquet   # spin free\n"
    "  pitchbot plan --v 1.23 --direction 195.0 --omega 868.4 --family spline --n-basis 8 --tau-max 0.02 "
    "--export out/\n"
    "  pitchbot simulate --plan out/plan.json\n\n"
    "torque families: without --family/--n-basis/--free-* the robot's own command (the paper's four "
    "Gaussians) is planned from the atlas; with them, the seeds are the atlas's nearest throws projected "
    "into the family (least squares on the torque) plus 2,000 random vectors of the family's box "
    "(--seed), and --bounds bounds the weights only. --tau-max/--tau-rate-max are constraints: the "
    "annealing rejects commands above them, the exact solver starts only from seeds within them and "
    "keeps the active peaks at 0.999 of the limit (gradient projection).\n"
)

_STUDY_NOTE = (
    "Every planned throw is simulated again from scratch (column 'verified'). "
    "Exit code 0 when every throw verified (unreachable targets are findings, not errors), 1 otherwise.\n\n"
    + _CACHE_NOTE
)

COMMANDS = [
    Command(
        "plan",
        "find the torque command (weights) for a wanted release v, direction, spin",
        _plan_arguments,
        _plan_run,
        description="Plan a throw: find RBF weights whose throw releases the disk at the wanted speed, "
        "direction and\nangular velocity, within tolerance (default |dv| <= 1e-4 m/s, |dd_b| <= 0.01 deg, "
        "|domega| <= 0.1 deg/s).",
        epilog=_PLAN_EPILOG,
    ),
    Command(
        "study independent",
        "the paper's three-variable study: base point, throws 1-6, ranges (Table 3, Fig. 9)",
        lambda p: _study_arguments(p, True),
        _independent_run,
        description="Plan the paper's base point (1.23 m/s, 195.0 deg, 868.4 deg/s) and throws 1-6, each "
        "changing one variable\n(velocity by --dv, direction by --dd, spin by --domega, full widths) and "
        "holding the other two;\nthen find, for each variable, the widest symmetric change that can "
        "still be planned (exact planner).",
        epilog=_STUDY_NOTE,
    ),
    Command(
        "study two-variable",
        "the paper's two-variable study: throws A-E (Figs. 8, 15, 16)",
        lambda p: _study_arguments(p, False),
        _two_variable_run,
        description="Plan throws A-C (1.23 m/s at 190, 192.5, 195 deg) and C-E (195 deg at 1.23, 1.0, "
        "0.8 m/s), spin free,\nchosen from the default robot's atlas (see pitchbot.studies).",
        epilog=_STUDY_NOTE,
    ),
]


def register(subparsers) -> None:  # noqa: ANN001
    """Add the commands to an argparse subparsers object (for front ends other than pitchbot.cli)."""
    for cmd in COMMANDS:
        sub = subparsers.add_parser("-".join(cmd.name.split()), help=cmd.help, description=cmd.description)
        cmd.add_arguments(sub)
        sub.set_defaults(_run=cmd.run, _name=cmd.name)
