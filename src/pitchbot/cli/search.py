"""CLI commands of the global search: ``search``, ``atlas info``, ``plot atlas``.

Registered in :mod:`pitchbot.cli` through :data:`COMMANDS` (see that module's
docs).  The commands only parse, call :mod:`pitchbot.search` and print.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from pitchbot.cli.common import (
    Command,
    add_batch_engine_option,
    add_cluster_options,
    add_family_options,
    add_recontact_option,
    add_robot_options,
    check_output_path,
    format_arc,
    print_json,
    robot_from_args,
)
from pitchbot.params import PLANES, ParameterError
from pitchbot.validate import Range, check_budget, check_target, seed_arg

__all__ = ["COMMANDS", "register"]

_GRID_HELP = (
    "what to search (default: %(default)s). "
    "'paper': the paper's coarse grid, 0<=w1<=1 and -1<=w2..w4<=1 in steps of 0.1 (101,871 throws). "
    "'paper-fine': the coarse grid plus the paper's 0.01 refinement; the paper's text lost the "
    "refinement's bounds, so by default the 0.01 grid covers the 0.1-wide box (+-0.05 per weight, "
    "shifted inward at the edge of the coarse range; 11^4 = 14,641 points less the coarse ones in it) "
    "around the coarse throw nearest under J (eq. 9) "
    "to the base point 1.23 m/s, 195.0 deg, 868.4 deg/s (--refine-near moves it). "
    "SPEC: one axis per weight, comma-separated: LO:HI:STEP (grid), LO:HI (with --samples), VALUE "
    "(fixed), each optionally *K to repeat it K times (K from 1 to 32); numbers from -1000 to 1000, steps "
    ">= 1e-9; e.g. 0:1:0.1,-1:1:0.1*3 is the paper's grid, "
    "and 0:1:0.1,-1:1:0.2*5 a 6-weight family (set rbf_centers/rbf_widths to match)"
)

_SEARCH_EPILOG = """\
The result is a Parquet atlas (pandas.read_parquet(FILE) opens it): one row per throw with the
weights, status, release time, v [m/s], direction_deg [deg], omega_deg_s [deg/s, clockwise],
release position x, y [m] and velocity vx, vy [m/s], final mode, slip and recontact flags, and
status_name, final_mode_name: the status and final mode as names (categoricals in pandas); its
metadata holds the robot parameters, torque family, spec, plane, version and date.

Torque families: --family/--n-basis change the robot's basis (a grid of its weights). With
--free-centers/--free-widths every row is a robot of its own and the box has more parameters than
a grid holds: --samples N --seed S samples the family's whole box (weights from --grid's ranges or
the family's, centres 0..t_end s, widths 0.02..0.3 t_end s); without --samples a grid (the weights at
the --grid steps, 11 levels per basis parameter) is run when it has at most --max-throws cells and
refused with its cell count above.
Such an atlas adds the columns c1..cN / sigma1..sigmaN [s] and is searched with the re-contact
check on (not resumable: one pass in this process). --tau-max/--tau-rate-max are marked, not
clipped: columns peak_torque_Nm [N m], peak_rate_Nm_s [N m/s] and within_limits, and metadata
family and limits; `pitchbot plan --atlas FILE` with the same family options seeds from it.

Finished chunks are kept in FILE.parts/ (or --parts) while the search runs: after Ctrl-C, a crash
or a kill, run the same command again to resume; the atlas is identical to an uninterrupted run,
on any back end (in-process, a local Dask cluster or a remote one; only the recorded back end and
timings differ).

examples:
  pitchbot search --out paper.parquet
  pitchbot search --grid paper-fine --out fine.parquet
  pitchbot search --grid paper-fine --refine-near 1.0,190,700 --out fine2.parquet
  pitchbot search --grid 0:1,-1:1*3 --samples 1000000 --sampler sobol --seed 1 --out sobol.parquet
  pitchbot search --plane vertical --out vertical.parquet
  pitchbot search --tau-max 0.02 --out limited.parquet      # peaks and within_limits marked
  pitchbot search --free-centers --samples 20000 --seed 1 --out free.parquet
  pitchbot plan --v 1.23 --direction 195 --omega 868.4 --free-centers --atlas free.parquet
  pitchbot search --grid paper --scheduler local --workers 2 --out paper.parquet
  pitchbot search --grid 0:1:0.01,-1:1:0.01*3 --scheduler tcp://10.0.0.1:8786 \\
      --parts /shared/fine.parts --layout dataset --out /shared/fine.atlas
  pitchbot atlas info paper.parquet
  pitchbot plot atlas paper.parquet --out fig7.png
"""


def _triple(text: str, option: str = "--refine-near") -> tuple[float, float, float]:
    return check_target(text, option)


#: Limits of the search options.
MAX_THROWS = Range(1, 10**10, "throws", integer=True)
DEFAULT_MAX_THROWS = 10_000_000
#: Rough speed of a search on two cores (air table), for the time in the budget's message.
THROWS_PER_S = 50_000
SAMPLES = Range(1, 10**10, "samples", integer=True)
CHUNK = Range(1, 10_000_000, "throws", integer=True)
REFINE_K = Range(1, 1000, integer=True)
MAX_POINTS_DRAWN = Range(1, 10_000_000, "points", integer=True)


def search_estimate(spec) -> int:  # noqa: ANN001
    """Throws a search spec will simulate (first stage plus the most its refinement can add)."""
    n = int(spec.first.n_points)
    if spec.refine is not None:
        per_box = 1
        for _ in range(spec.n_weights):
            per_box *= int(round(2 * spec.refine.half_width / spec.refine.step)) + 1
        n += spec.refine.k * per_box
    return n


def _search_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("search")
    g.add_argument("--grid", default="paper", metavar="paper|paper-fine|SPEC", help=_GRID_HELP)
    g.add_argument(
        "--samples",
        type=SAMPLES.arg(),
        metavar="N",
        default=None,
        help="sample N weight vectors in the box of --grid instead of gridding it (steps ignored), "
        "N from 1 to 1e10 (and at most --max-throws) (default: grid)",
    )
    g.add_argument(
        "--sampler",
        choices=("sobol", "random"),
        default="sobol",
        help="sampler for --samples: scrambled Sobol (scipy.stats.qmc) or uniform random "
        "(default: %(default)s)",
    )
    g.add_argument(
        "--seed", type=seed_arg(), default=0, help="seed of the sampler, 0 to 2**63-1 (default: %(default)s)"
    )
    g.add_argument(
        "--refine-near",
        metavar="V,D,OMEGA",
        default=None,
        help="add a 0.01 grid over the 0.1-wide box around the coarse throws nearest (under J) to this "
        "target: v [m/s, >0..100], d_b [deg, -360..720], omega [deg/s clockwise, -1e6..1e6] "
        "(default with paper-fine: 1.23,195.0,868.4)",
    )
    g.add_argument(
        "--refine-k",
        type=REFINE_K.arg(),
        default=1,
        metavar="K",
        help="refine around the K nearest coarse throws, 1 to 1000 (default: %(default)s)",
    )
    g.add_argument(
        "--max-throws",
        type=MAX_THROWS.arg(),
        default=DEFAULT_MAX_THROWS,
        metavar="N",
        help="refuse, before it starts, a search estimated at more than N throws (grid points or "
        "samples plus the refinement), from 1 to 1e10 (default: %(default)s, a few minutes on two "
        "cores at about 50,000 throws/s)",
    )
    o = parser.add_argument_group("output")
    o.add_argument(
        "--out", default="atlas.parquet", metavar="FILE", help="atlas file to write (default: %(default)s)"
    )
    o.add_argument(
        "--layout",
        choices=("file", "dataset"),
        default="file",
        help="file: one Parquet file at --out; dataset: --out is a folder, a partitioned Parquet dataset "
        "(the part files and _common_metadata, no merge: for searches too big for one file; atlas info, "
        "plot atlas, --atlas and pandas.read_parquet read it too) (default: %(default)s)",
    )
    o.add_argument(
        "--quiet", action="store_true", help="no progress bar (drawn on stderr only when it is a terminal)"
    )
    o.add_argument(
        "--fresh",
        action="store_true",
        help="discard the finished chunks of a different search found in FILE.parts/ (default: refuse)",
    )
    o.add_argument(
        "--chunk-size",
        type=CHUNK.arg(),
        default=None,
        metavar="N",
        help="throws per chunk, 1 to 1e7 (does not change the result; default: 20000, on a cluster "
        "enough chunks for 8 per worker thread, 2000-20000 throws each); with --scheduler, one chunk is "
        "one Dask task",
    )
    add_robot_options(parser, friction=True)
    add_family_options(parser)
    add_cluster_options(parser, parts=True)
    contact = parser.add_argument_group("contact")
    add_recontact_option(contact)
    contact.add_argument(
        "--recontact",
        action="store_true",
        help="run the post-release re-contact check on every throw (about a quarter of each throw's "
        "time). Without it the check is skipped: a released throw (or a disk left at rest) is then "
        "taken as free at its first separating release and labelled unchecked (column "
        "recontact_checked false, ending 'unchecked', never 'clean'; metadata recontact: unchecked, "
        "shown by `pitchbot atlas info`); the planners check the rows they use from the stored "
        "release state (default: off)",
    )
    add_batch_engine_option(parser.add_argument_group("engine"))


#: Rough speed of a free-basis family search (one robot a row, one core), throws/s.
FAMILY_THROWS_PER_S = 500


def _family_search_run(args: argparse.Namespace, fam, limits) -> int:  # noqa: ANN001
    """``search --free-centers/--free-widths``: a sample (or a small grid) of the family's whole box."""
    import numpy as np

    from pitchbot.search.family import BASIS_LEVELS, FamilyGrid, grid_cells, search_family
    from pitchbot.search.grids import Axis, SampleSpec, parse_spec
    from pitchbot.simulate import EngineOptions

    if args.refine_near is not None or args.grid == "paper-fine" or args.layout != "file":
        raise ParameterError(
            "--free-centers/--free-widths search a sample of the family's box; allowed: without "
            "--refine-near, paper-fine and --layout dataset"
        )
    n = fam.n_basis
    if args.grid == "paper":
        pairs = zip(fam.lower[:n], fam.upper[:n], strict=True)
        w_axes = tuple(Axis(float(a), float(b), 0.1) for a, b in pairs)
    else:
        w_axes = parse_spec(args.grid, sampling=args.samples is not None)
        if len(w_axes) != n:
            raise ParameterError(
                f"grid {args.grid!r} has {len(w_axes)} weights but the family has {n}; allowed: "
                f"exactly {n} axes"
            )
    basis = [Axis(float(a), float(b)) for a, b in zip(fam.lower[n:], fam.upper[n:], strict=True)]
    if args.samples is None:
        levels = [a.n if a.step else 1 for a in w_axes]
        cells = grid_cells(fam, levels)
        if cells > args.max_throws:
            raise ParameterError(
                f"a grid of the family's {fam.size} parameters has {cells:,} cells (basis at {BASIS_LEVELS} "
                f"levels), above --max-throws {args.max_throws:,}; allowed: --samples N --seed S"
            )
        spec = FamilyGrid(fam, [a.values() if a.step else np.array([a.lo]) for a in w_axes])
    else:
        spec = SampleSpec(tuple(Axis(a.lo, a.hi) for a in w_axes) + tuple(basis), int(args.samples),
                          args.sampler, int(args.seed), name="family")  # fmt: skip
    n_throws = spec.n_points
    check_budget(f"search of {n_throws:,} throws", n_throws, args.max_throws, "--max-throws",
                 "throws", rate=FAMILY_THROWS_PER_S)  # fmt: skip
    check_output_path(args.out, ("parquet",), "--out")
    t0 = time.perf_counter()
    out = search_family(
        fam, spec, args.plane, args.out, limits if limits.active else None,
        EngineOptions(on_recontact=args.on_recontact, batch_engine=args.batch_engine), not args.quiet,
    )  # fmt: skip
    dt = time.perf_counter() - t0
    print(f"atlas      {out}")
    marked = f"; limits {limits.to_dict()} marked (column within_limits)" if limits.active else ""
    rate = n_throws / max(dt, 1e-9)
    print(f"throws     {n_throws:,} in {dt:.1f} s ({rate:,.0f} throws/s); family {fam!r}{marked}")
    print(f"see        pitchbot atlas info {out}")
    return 0


def _search_run(args: argparse.Namespace) -> int:
    from pitchbot.startup import load_numba_without_scipy

    load_numba_without_scipy()  # numba's scipy.linalg import is 0.15-0.65 s of start-up (pitchbot.startup)
    from pitchbot.cli.common import family_from_args
    from pitchbot.search.grids import make_search_spec
    from pitchbot.search.run import SearchInterrupted, run_search
    from pitchbot.simulate import EngineOptions

    fam, limits, params = family_from_args(args, robot_from_args(args))  # the robot's basis
    if not fam.fixed_basis:
        return _family_search_run(args, fam, limits)
    if limits.active and args.layout != "file":
        raise ParameterError(
            "--tau-max/--tau-rate-max with --layout dataset; allowed: --layout file (the limits are "
            "marked in the one atlas file)"
        )
    refine_near = None if args.refine_near is None else _triple(args.refine_near)
    spec = make_search_spec(
        grid=args.grid,
        n_weights=params.n_weights,
        samples=args.samples,
        sampler=args.sampler,
        seed=args.seed,
        refine_near=refine_near,
        refine_k=args.refine_k,
    )
    n_est = search_estimate(spec)
    check_budget(
        f"search --grid {args.grid!r}", n_est, args.max_throws, "--max-throws", "throws", rate=THROWS_PER_S
    )
    progress = not args.quiet  # drawn on stderr only when it is a terminal
    t0 = time.perf_counter()
    try:
        out = run_search(
            spec,
            params=params,
            plane=args.plane,
            out=args.out,
            progress=progress,
            chunk_size=args.chunk_size,
            fresh=args.fresh,
            options=EngineOptions(
                on_recontact=args.on_recontact, recontact=args.recontact, batch_engine=args.batch_engine
            ),
            parts=args.parts,
            layout=args.layout,
        )
    except SearchInterrupted as exc:
        print(
            f"pitchbot search: interrupted; {exc.done:,} throws kept in {exc.parts_dir}; run the same "
            "command again to resume",
            file=sys.stderr,
        )
        return 130
    if limits.active:
        from pitchbot.search.family import mark_limits

        mark_limits(out, fam, limits)
    dt = time.perf_counter() - t0
    from pitchbot.search.atlas import read_meta

    meta = read_meta(out)
    n = int(meta["n_throws"])
    print(f"atlas      {out}")
    print(f"throws     {n:,} in {dt:.1f} s ({n / dt:,.0f} throws/s, this run incl. resume and merge)")
    backend = meta.get("backend") or {"kind": "in-process"}
    if backend.get("kind") == "dask":
        print(f"backend    dask, scheduler {backend.get('scheduler')}, {backend.get('workers')} workers")
    refine = meta["spec"].get("refine")
    if refine:
        print(f"refinement {refine['result']['n_points']:,} throws: {refine['rule']}")
    if limits.active:
        print(f"limits     {limits.to_dict()} marked (columns peak_torque_Nm, peak_rate_Nm_s, within_limits)")
    if meta.get("recontact") == "unchecked":
        print("recontact  not checked (released rows labelled unchecked; --recontact checks every row)")
    print(f"see        pitchbot atlas info {out}")
    return 0


def _check_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("check (optional)")
    g.add_argument(
        "--plane",
        choices=PLANES,
        default=None,
        help="fail unless the atlas is of this plane (default: no check)",
    )
    add_robot_options(parser, plane=False)


def _asked_params(args: argparse.Namespace):
    if args.config is None and not args.assignments:
        return None
    return robot_from_args(args)


def _info_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file", metavar="FILE", help="an atlas made by pitchbot search (a file, or a --layout dataset folder)"
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--near",
        metavar="V,D,OMEGA",
        default=None,
        help="also list the 5 throws nearest under J (eq. 9) to v [m/s], d_b [deg], omega [deg/s]",
    )
    _check_arguments(parser)


def _r(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:+.3f}"


def _span(pair: list[float], digits: int) -> str:
    lo, hi = pair
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "n/a (no released throw that moves)"
    return f"{lo:.{digits}f} .. {hi:.{digits}f}"


def _check_line(info: dict, meta: dict) -> str:
    """How the atlas's re-contact check was run, in words."""
    said = meta.get("recontact")
    if info["recontact_check"] == "checked":
        how = "checked on every row"
        if said == "unchecked":
            how += " (searched without the check, completed afterwards)"
        return how
    n = info["n_unchecked"]
    return (
        f"{info['recontact_check']}: {n:,} rows not checked (ending 'unchecked'; `pitchbot search "
        "--recontact` checks every row)"
    )


def _info_run(args: argparse.Namespace) -> int:
    from pitchbot.search.atlas import atlas_info, load_atlas

    atlas = load_atlas(args.file, params=_asked_params(args), plane=args.plane)
    info = atlas_info(atlas)
    near = None
    if args.near is not None:
        target = _triple(args.near, "--near")
        idx, J = atlas.nearest(target, k=5)
        near = [
            {
                "row": int(i),
                "J": float(j),
                "weights": atlas.weights[i].tolist(),
                "v": float(atlas.v[i]),
                "direction_deg": float(atlas.direction_deg[i]),
                "omega_deg_s": float(atlas.omega_deg_s[i]),
            }
            for i, j in zip(idx, J, strict=True)
        ]
        info["nearest"] = {"target": list(target), "throws": near}
    if not math.isfinite(info["ranges"]["v"][0]):
        info["notes"] = {
            "ranges": "null: the atlas has no released throw that moves (v >= 1 mm/s)",
            "correlations": "null where fewer than 2 such throws or no spread",
        }
    if args.json:
        print_json(info)
        return 0
    m = info["meta"]
    rng = info["ranges"]
    c = info["correlations"]
    lines = [
        f"atlas        {info['path']}",
        f"made         pitchbot {m['version']}, {m['date']}; {m['plane']} plane; {m['n_weights']} weights",
        f"search       {m['spec']}: {m['first_stage']}",
    ]
    if m["refine"]:
        lines.append(f"refinement   {m['refine']}")
    if m.get("family"):
        f = m["family"]
        lines.append(f"family       {f.get('family')} ({', '.join(f.get('parameters', []))})")
    if m.get("limits"):
        lines.append(f"limits       {m['limits']} (columns peak_torque_Nm, peak_rate_Nm_s, within_limits)")
    lines += [
        f"throws       {info['n_throws']:,} ({info['n_released']:,} released)",
        "status       " + ", ".join(f"{k} {v:,}" for k, v in info["status_counts"].items()),
        "final mode   " + ", ".join(f"{k} {v:,}" for k, v in info["final_mode_counts"].items()),
        f"flags        slip {info['slip']:,}, recontact {info['recontact']:,}",
        f"re-contact   {_check_line(info, atlas.meta)}",
        "ended        " + ", ".join(f"{k} {v:,}" for k, v in info["ending_counts"].items()),
        "ranges over released throws that move:",
        f"  v          {_span(rng['v'], 4)} m/s",
        f"  d_b        {format_arc(rng['direction_deg'][0], rng['direction_deg'][1], 2)}",
        f"  omega      {_span(rng['omega_deg_s'], 1)} deg/s (clockwise)",
        f"correlations (Pearson r over the {info['n_released'] - info['n_at_rest']:,} released throws "
        f"that move; {info['n_at_rest']:,} released at rest left out):",
        f"  all         v-d_b {_r(c['v-d'])}   omega-d_b {_r(c['w-d'])}   v-omega {_r(c['v-w'])}",
    ]
    for mode, cm in info["correlations_by_release_mode"].items():
        lines.append(
            f"  {mode:<11} v-d_b {_r(cm['v-d'])}   omega-d_b {_r(cm['w-d'])}   v-omega {_r(cm['v-w'])}"
            f"   ({cm['n']:,} released from the {mode})"
        )
    sl = info["slices"]
    at, hw = sl["at"], sl["half_widths"]
    units = {"v": "m/s", "direction_deg": "deg", "omega_deg_s": "deg/s"}
    short = {"v": "v", "direction_deg": "d_b", "omega_deg_s": "omega"}
    lines.append("slices (the paper: v and omega tied, d_b free of both):")
    for k, (name, entry) in enumerate((n, sl[n]) for n in ("v", "direction_deg", "omega_deg_s")):
        parts = []
        for other, o in entry.items():
            if other == "n" or entry["n"] == 0:
                continue
            parts.append(
                f"{short[other]} spans {o['range'][0]:.4g}..{o['range'][1]:.4g} {units[other]} "
                f"({100 * o['fraction_of_full_span']:.0f}% of its full span)"
            )
        where = f"{short[name]} = {at[k]:.4g} +- {hw[k]:g} {units[name]}"
        lines.append(f"  {where:<28} {entry['n']:>7,} throws: " + ("; ".join(parts) or "none"))
    if near is not None:
        t = info["nearest"]["target"]
        lines.append(f"nearest to   v={t[0]:g} m/s, d_b={t[1]:g} deg, omega={t[2]:g} deg/s (J, eq. 9):")
        for row in near:
            w = " ".join(f"{x:.4g}" for x in row["weights"])
            lines.append(
                f"  row {row['row']:>9}  J={row['J']:8.3f}  W=({w})  v={row['v']:.4f} "
                f"d_b={row['direction_deg']:.2f} omega={row['omega_deg_s']:.1f}"
            )
    print("\n".join(lines))
    return 0


def _plot_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file", metavar="FILE", help="an atlas made by pitchbot search (a file, or a --layout dataset folder)"
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="FIG",
        help="figure file; format from the extension (png, svg, pdf, ...)",
    )
    parser.add_argument(
        "--max-points",
        type=MAX_POINTS_DRAWN.arg(),
        default=200_000,
        metavar="N",
        help="draw at most N released throws, 1 to 1e7 (a seeded random subset beyond; default: %(default)s)",
    )
    parser.add_argument("--no-mark", action="store_true", help="do not mark the paper's base point")
    _check_arguments(parser)


def _plot_run(args: argparse.Namespace) -> int:
    from pitchbot.plots import PLOT_FORMATS

    check_output_path(args.out, PLOT_FORMATS, "--out")
    if args.max_points < 1:
        raise ParameterError(f"--max-points {args.max_points}; allowed: an integer >= 1")
    from pitchbot.search.atlas import load_atlas

    atlas = load_atlas(args.file, params=_asked_params(args), plane=args.plane)
    from pitchbot.search.atlas import V_MOVING

    if not (atlas.released & (atlas.v >= V_MOVING)).any():
        raise ParameterError(
            f"atlas {args.file!r} has no released throw that moves (v >= 1 mm/s) to draw; allowed: an "
            "atlas with at least one"
        )
    from pitchbot.search.plots import plot_atlas

    try:
        plot_atlas(
            atlas, args.out, max_points=args.max_points, mark=None if args.no_mark else (1.23, 195.0, 868.4)
        )
    except OSError as exc:
        raise ParameterError(f"cannot write --out {args.out!r}: {exc.strerror or exc}") from None
    print(f"figure     {args.out}")
    return 0


COMMANDS = [
    Command(
        "search",
        "the paper's global search of the torque weights (and beyond) into an atlas",
        _search_arguments,
        _search_run,
        description="Run the preliminary global search (paper section 4.3): simulate every weight vector "
        "of a grid or sample\non all cores, in resumable chunks, into a Parquet atlas of release states.",
        epilog=_SEARCH_EPILOG,
    ),
    Command(
        "atlas info",
        "summarise an atlas: counts by status and mode, ranges, correlations",
        _info_arguments,
        _info_run,
        description="Summarise an atlas: counts by status and final mode, slip and re-contact flags, the "
        "ranges of v, d_b and omega\nover released throws and their correlations (Pearson r).",
    ),
    Command(
        "plot atlas",
        "the paper's Fig. 7 (Fig. 20 for a vertical atlas) from an atlas",
        _plot_arguments,
        _plot_run,
        description="Draw the paper's Fig. 7 (vertical plane: Fig. 20): a 3-D scatter of (v, d_b, omega) "
        "over released throws\nand its projections v-d_b, omega-d_b, omega-v.",
    ),
]


def register(subparsers) -> None:  # noqa: ANN001
    """Add the commands to an argparse subparsers object (for front ends other than pitchbot.cli)."""
    for cmd in COMMANDS:
        words = cmd.name.split()
        sub = subparsers.add_parser("-".join(words), help=cmd.help, description=cmd.description)
        cmd.add_arguments(sub)
        sub.set_defaults(_run=cmd.run, _name=cmd.name)


if __name__ == "__main__":  # pragma: no cover
    from pitchbot.cli import main

    sys.exit(main())
