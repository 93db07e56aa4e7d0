"""The stages of ``pitchbot reproduce``, in order (:data:`STAGES`).

Each stage is a function ``run(cfg, work, prev) -> dict``: it reads the settings
(:class:`~pitchbot.report.pipeline.ReportConfig`), writes its files into the
working folder ``work`` and returns its numbers as plain JSON (``prev`` holds
the numbers of the stages before it).  File names in the results are relative
to the report folder.  The stages only call the library's public functions
(symbolic derivation, search, planners, studies, goal planner) and the plotting
modules; nothing here changes how a number is computed.

=================  ===========================================================
derivation         sympy derivation, Appendix A, the paper's equations checked
                   (cached in the cache folder; in the worker, beside the searches)
search-horizontal  global search on the air table: atlas, Fig. 7
search-vertical    global search in the vertical plane: atlas, Fig. 20
two-variable       throws A-E: Table 2 (simulation), Figs. 8, 15, 16
three-variable     base point and throws 1-6: Table 3, Fig. 9, Figs. 17-19,
                   and the independent-control ranges
animation          GIF and MP4 of the base throw (in the worker, beside the next stages)
friction           the planned throws at mu = 0.5, 1, 2, inf; ranges without slip
calibration        calibrating the unknowns: the stored ``calibrate --paper`` table
beyond             beyond the paper: richer torque families at the same peak
                   torque (continuation reach, with and without slip; throws 1-6)
vertical-throws    throws V1 and V2 into a box: Figs. 22-23
comparison         every number the paper's text gives, against ours;
                   the parameters the paper left out
=================  ===========================================================
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pitchbot.progress import StepBar
from pitchbot.report.background import call, draw

__all__ = ["STAGES", "Stage", "write_csv"]


@dataclass(frozen=True)
class Stage:
    """One step of the pipeline: a name (marker file), a title (progress line) and the work.

    ``background``: no later stage reads its numbers, so the pipeline may run it in its worker
    process (:mod:`pitchbot.report.background`) while the next stages compute; ``run`` must then
    be a module-level function.
    """

    name: str
    title: str
    run: Callable[[Any, Path, dict[str, dict[str, Any]]], dict[str, Any]]
    background: bool = False


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """Write a CSV table (non-finite numbers as empty cells); returns ``<folder>/<name>``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow(["" if isinstance(x, float) and not math.isfinite(x) else _cell(x) for x in row])
    return f"{path.parent.name}/{path.name}"


def _cell(x: Any) -> Any:
    if x is None:
        return ""
    if isinstance(x, float):
        return repr(x)
    return x


def _rel(work: Path, p: Path | str) -> str:
    return str(Path(p).relative_to(work))


def _dirs(work: Path) -> tuple[Path, Path, Path]:
    out = []
    for name in ("figures", "tables", "throws"):
        d = work / name
        d.mkdir(parents=True, exist_ok=True)
        out.append(d)
    return out[0], out[1], out[2]


def _both(work: Path, stem: str, svg: bool = True) -> tuple[list[Path], dict[str, str]]:
    """PNG and SVG paths of a figure, and their names relative to the report folder."""
    figs = work / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    paths = [figs / f"{stem}.png"] + ([figs / f"{stem}.svg"] if svg else [])
    return paths, {p.suffix.lstrip("."): _rel(work, p) for p in paths}


def _num(x: Any) -> float | None:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


# ============================================================================ derivation
_BLOCK_TITLES = {
    "finger_link": "Finger-link contact model, q = (theta, l)",
    "fingertip": "Fingertip contact model, q = (theta, phi)",
    "stopper": "Stopper mode, q = (theta); disk held at l = l0",
    "finger_link_sliding": "Finger-link sliding (finite mu), q = (theta, l, psi): "
    "M qdd + h + G = (tau, 0, 0) + f_t ds/dqdot, f_t = -mu sign(s) f_n",
    "fingertip_sliding": "Fingertip sliding (finite mu), q = (theta, phi, psi): "
    "M qdd + h + G = (tau, 0, 0) + f_t ds/dqdot, f_t = -mu sign(s) f_n",
    "stopper_sliding": "Stopper sliding (finite mu), q = (theta, psi); disk held at l = l0: "
    "M qdd + h + G = (tau, 0) + f_t ds/dqdot",
    "appendix_a": "Appendix A: d(q_dot^T M q_dot)/dq2 (non-zero: second-order nonholonomic)",
}


def _align_lines(tex: str) -> list[tuple[str, str]]:
    """(equation, label) per line of an ``align*`` block: ``&`` dropped, ``\\text{..}`` moved to the label."""
    body = tex.split("\\begin{align*}", 1)[1].split("\\end{align*}", 1)[0]
    out = []
    for line in body.split("\\\\"):
        line = line.strip()
        if not line:
            continue
        label = ""
        m = re.search(r"&\s*&\s*\\text\{([^}]*)\}\s*$", line)
        if m:
            label = m.group(1)
            line = line[: m.start()]
        out.append((line.replace("&", "").strip(), label))
    return out


#: Files of the derivation stage, relative to the report folder (what its cache entry holds).
_DERIVATION_FILES = ("derivation", "tables/paper_equation_checks.csv", "tables/appendix_a.csv")
#: Sources the derivation stage's output depends on (package-relative), in its cache key.
_DERIVATION_SOURCES = ("symbolic.py", "params.py", "report/stages.py", "report/plots.py")


def derivation_cache_key() -> str:
    """16 hex digits of SHA-256 over everything the derivation stage's output depends on.

    The sources of :mod:`pitchbot.symbolic`, :mod:`pitchbot.params` (the symbols' values),
    this module and :mod:`pitchbot.report.plots` (the drawing of the equations), and the
    versions of pitchbot, sympy and matplotlib: a change of any of them derives again.
    """
    import hashlib
    from importlib.metadata import version

    import pitchbot

    root = Path(pitchbot.__file__).resolve().parent
    h = hashlib.sha256()
    for rel in _DERIVATION_SOURCES:
        h.update(rel.encode())
        h.update((root / rel).read_bytes())
    for dist in ("sympy", "matplotlib"):
        h.update(f"{dist}={version(dist)}".encode())
    h.update(f"pitchbot={pitchbot.__version__}".encode())
    return h.hexdigest()[:16]


def _derivation_cache_dir() -> Path:
    from pitchbot.plan.cache import cache_dir

    return cache_dir() / f"derivation-{derivation_cache_key()}"


def stage_derivation(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Symbolic derivation of the three rolling and three sliding modes, Appendix A and the
    paper-equation checks.

    The sympy derivation and the drawing of its equations take about a minute; their output
    (files and numbers) is kept in the cache folder (``$PITCHBOT_CACHE`` or ``~/.cache/pitchbot``)
    under ``derivation-<key>`` (:func:`derivation_cache_key`: the sources and library versions
    it depends on) and copied from there while the key is the same.  A cold cache, or
    ``PITCHBOT_NO_DERIVATION_CACHE=1``, derives.
    """
    import json
    import os
    import shutil

    cached = _derivation_cache_dir()
    use_cache = not os.environ.get("PITCHBOT_NO_DERIVATION_CACHE")
    if use_cache:
        try:
            result = json.loads((cached / "result.json").read_text(encoding="utf-8"))
            for rel in _DERIVATION_FILES:
                src, dst = cached / rel, work / rel
                dst.parent.mkdir(parents=True, exist_ok=True)
                if src.is_dir():
                    shutil.copytree(src, dst, dirs_exist_ok=True)
                else:
                    shutil.copy2(src, dst)
            for fig in (cached / "figures").glob("eq-*"):
                (work / "figures").mkdir(parents=True, exist_ok=True)
                shutil.copy2(fig, work / "figures" / fig.name)
            return result
        except (OSError, ValueError):  # no entry, or a damaged one (removed): derive
            if cached.exists():
                shutil.rmtree(cached, ignore_errors=True)
    result = _derive_stage(work)
    if use_cache:
        _store_derivation(work, result, cached)
    return result


def _store_derivation(work: Path, result: dict[str, Any], cached: Path) -> None:
    """Keep the derivation stage's files and numbers under ``cached`` (written whole, then renamed)."""
    import json
    import os
    import shutil

    tmp = cached.with_name(f".{cached.name}.tmp-{os.getpid()}")
    try:
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        for rel in _DERIVATION_FILES:
            src, dst = work / rel, tmp / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            if src.is_dir():
                shutil.copytree(src, dst)
            else:
                shutil.copy2(src, dst)
        (tmp / "figures").mkdir()
        for fig in (work / "figures").glob("eq-*"):
            shutil.copy2(fig, tmp / "figures" / fig.name)
        (tmp / "result.json").write_text(json.dumps(result), encoding="utf-8")
        os.replace(tmp, cached)
    except OSError:  # a read-only or full cache folder: the report is still complete
        shutil.rmtree(tmp, ignore_errors=True)


def _derive_stage(work: Path) -> dict[str, Any]:
    import sympy as sp

    from pitchbot import symbolic
    from pitchbot.report import plots

    _, tables, _ = _dirs(work)
    tex = symbolic.latex_report()
    text = symbolic.text_report()
    d = work / "derivation"
    d.mkdir(exist_ok=True)
    (d / "derivation.tex").write_text(
        "% pitchbot: the derived equations (needs amsmath)\n\n" + "\n\n".join(tex.values()) + "\n",
        encoding="utf-8",
    )
    (d / "derivation.txt").write_text(text, encoding="utf-8")
    blocks = []
    for key in (
        "finger_link", "fingertip", "stopper", "finger_link_sliding", "fingertip_sliding", "stopper_sliding",
        "appendix_a",
    ):  # fmt: skip
        lines = _align_lines(tex[key])
        paths, rel = _both(work, f"eq-{key.replace('_', '-')}")
        try:
            plots.render_equations(lines, paths, title=_BLOCK_TITLES[key])
            figure: dict[str, str] | None = rel
        except ValueError:  # mathtext could not draw a line: the LaTeX source is still shown
            figure = None
        blocks.append(
            {
                "key": key,
                "title": _BLOCK_TITLES[key],
                "latex": tex[key],
                "lines": [{"latex": a, "label": b} for a, b in lines],
                "figure": figure,
            }
        )
    checks = [
        {"name": c.name, "holds": bool(c.holds), "note": c.note} for c in symbolic.paper_equation_checks()
    ]
    appx = [
        {
            "model": r.model,
            "expression": sp.sstr(r.expression),
            "latex": sp.latex(r.expression),
            "nonzero": bool(r.nonzero),
            "matches_expected": bool(r.matches_expected),
        }
        for r in symbolic.appendix_a()
    ]
    t1 = write_csv(
        tables / "paper_equation_checks.csv",
        ["equation", "holds", "note"],
        [[c["name"], c["holds"], c["note"]] for c in checks],
    )
    t2 = write_csv(
        tables / "appendix_a.csv",
        ["model", "d(qdot^T M qdot)/dq2", "nonzero", "matches_expected"],
        [[a["model"], a["expression"], a["nonzero"], a["matches_expected"]] for a in appx],
    )
    return {
        "blocks": blocks,
        "checks": checks,
        "appendix_a": appx,
        "text": text,
        "files": {"tex": "derivation/derivation.tex", "txt": "derivation/derivation.txt"},
        "tables": {"paper_equation_checks": t1, "appendix_a": t2},
    }


# ============================================================================ search
def _search(cfg: Any, work: Path, plane: str) -> dict[str, Any]:
    from pitchbot.search import atlas_info, load_atlas, make_search_spec, run_search
    from pitchbot.search.plots import ATLAS_DPI, atlas_figure

    params = cfg.params if plane == "horizontal" else cfg.vertical
    _, tables, _ = _dirs(work)
    atlases = work / "atlases"
    atlases.mkdir(exist_ok=True)
    grid = cfg.grid_for(params)
    spec = make_search_spec(grid, n_weights=params.n_weights)
    path = atlases / f"{plane}.parquet"
    run_search(spec, params, plane, path, progress=True, fresh=True)  # drawn only on a terminal
    atlas = load_atlas(path, params=params, plane=plane)
    info = atlas_info(atlas)
    fig = "fig07-search-horizontal" if plane == "horizontal" else "fig20-search-vertical"
    paths, rel = _both(work, fig)
    title = None
    if plane == "vertical":
        title = (
            f"Fig. 20: global search, vertical plane ({int(info['n_released']):,} released of {len(atlas):,})"
        )
    kw = {"seed": cfg.seed, "title": title}
    draw(atlas_figure, (atlas,), paths, kw, dpi=ATLAS_DPI, bbox_inches="tight")
    rows = [
        ["throws", info["n_throws"], ""],
        ["released", info["n_released"], ""],
        ["released at rest (left out of correlations)", info["n_at_rest"], ""],
    ]
    rows += [[f"status: {k}", v, ""] for k, v in info["status_counts"].items()]
    rows += [[f"released from: {k}", v, ""] for k, v in info["release_mode_counts"].items()]
    rows += [["slip", info["slip"], ""], ["recontact", info["recontact"], ""]]
    rows += [[f"ended: {k}", v, ""] for k, v in info.get("ending_counts", {}).items()]
    units = {"v": "m/s", "direction_deg": "deg", "omega_deg_s": "deg/s"}
    for k, (lo, hi) in info["ranges"].items():
        rows.append([f"min {k}", lo, units[k]])
        rows.append([f"max {k}", hi, units[k]])
    for k, r in info["correlations"].items():
        rows.append([f"Pearson r {k} (all moving released)", r, ""])
    for mode, c in info["correlations_by_release_mode"].items():
        for k in ("v-d", "w-d", "v-w"):
            rows.append([f"Pearson r {k} (released from {mode}, n={c['n']})", c[k], ""])
    table = write_csv(tables / f"atlas_summary_{plane}.csv", ["quantity", "value", "unit"], rows)
    info.pop("path", None)
    return {
        "plane": plane,
        "grid": grid,
        "spec": spec.to_dict(),
        "atlas": _rel(work, path),
        "info": info,
        "figure": rel,
        "tables": {"summary": table},
    }


def stage_search_horizontal(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Global search of the weight grid on the air table (Fig. 7)."""
    return _search(cfg, work, "horizontal")


def stage_search_vertical(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Global search of the weight grid in the vertical plane (Fig. 20)."""
    return _search(cfg, work, "vertical")


# ============================================================================ studies
def _seeds(cfg: Any, work: Path):
    from pitchbot.plan import seeds_from_atlas
    from pitchbot.search import load_atlas

    atlas = load_atlas(work / "atlases" / "horizontal.parquet", params=cfg.params, plane="horizontal")
    return seeds_from_atlas(atlas)


def _planner_kwargs(cfg: Any) -> dict[str, Any]:
    from pitchbot.plan import AnnealSchedule

    return {"seed": cfg.seed, "schedule": AnnealSchedule(iterations=cfg.anneal_iterations)}


def _other(method: str) -> str:
    return "exact" if method == "anneal" else "anneal"


def _good(t: Any) -> bool:
    return t.result.ok and bool(t.verified)


def best_of(study: Any, check: Any) -> tuple[Any, list[Any]]:
    """The study with each throw taken from the better planner, and the throws not chosen.

    A throw is reported by the best of the two planners: the first planner's
    (``cfg.method``) when it reached the target and re-simulation agreed, else
    the other planner's when that one did, else the first planner's nearest
    throw.  Returns (the study with the chosen throws, the other planner's throw
    for each row).
    """
    import dataclasses

    chosen, others = [], []
    for t, o in zip(study.throws, check.throws, strict=True):
        if not _good(t) and _good(o):
            t, o = o, t
        chosen.append(t)
        others.append(o)
    return dataclasses.replace(study, throws=chosen), others


def mode_durations(throw: Any) -> dict[str, float]:
    """Time spent in each contact mode before release (or the end), s, by mode label."""
    out = {"stopper": 0.0, "finger-link": 0.0, "fingertip": 0.0}
    if throw is None:
        return out
    modes = list(throw.modes)
    end = throw.release.t if throw.release is not None else throw.end_time
    for k, (m, t0) in enumerate(modes):
        t1 = modes[k + 1][1] if k + 1 < len(modes) else end
        if m.label in out:
            out[m.label] += max(0.0, float(t1) - float(t0))
    return out


def fingertip_phase(atlas: Any, params: Any, n: int = 300, seed: int = 0) -> dict[str, Any]:
    """How long the fingertip contact lasts in ``n`` atlas throws released from the fingertip.

    The throws are drawn at random (``seed``) from the atlas's fingertip releases and
    simulated again for their mode entry times.

    Returns
    -------
    dict
        ``n`` (throws), ``durations_s`` summary: ``median``, ``p90``, ``max``, ``mean`` (s),
        ``n_zero`` (released on entering the fingertip, < 1 us), ``n_over_1ms``, and the
        finger-link durations' ``finger_link_median_s`` for scale.
    """
    import numpy as np

    from pitchbot.hybrid import Mode, Status
    from pitchbot.simulate import simulate_batch

    rows = np.flatnonzero(np.asarray(atlas.status) == int(Status.RELEASED_FINGERTIP))
    if rows.size == 0:
        return {"n": 0}
    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(rows, size=min(n, rows.size), replace=False))
    b = simulate_batch(atlas.weights[pick], params=params, plane="horizontal")
    tip, link = [], []
    for i in range(len(pick)):
        k = int(b.n_modes[i])
        modes, times = list(b.modes[i, :k]), list(b.mode_times[i, :k])
        ends = times[1:] + [float(b.t_release[i])]
        d = dict.fromkeys(("tip", "link"), 0.0)
        for m, t0, t1 in zip(modes, times, ends, strict=True):
            if int(m) == int(Mode.FINGERTIP):
                d["tip"] += t1 - t0
            elif int(m) == int(Mode.FINGER_LINK):
                d["link"] += t1 - t0
        tip.append(d["tip"])
        link.append(d["link"])
    tip_a = np.array(tip)
    return {
        "n": int(len(pick)),
        "seed": seed,
        "median_s": float(np.median(tip_a)),
        "p90_s": float(np.percentile(tip_a, 90)),
        "max_s": float(tip_a.max()),
        "mean_s": float(tip_a.mean()),
        "n_zero": int((tip_a < 1e-6).sum()),
        "n_over_1ms": int((tip_a > 1e-3).sum()),
        "finger_link_median_s": float(np.median(link)),
    }


def _throw_row(t: Any, work: Path, export_dir: Path, other: Any = None) -> dict[str, Any]:
    """One planned throw as JSON, its command exported; ``other``: the same throw by the other planner."""
    from pitchbot.plan import export_command

    r = t.result
    files = export_command(r, export_dir, 1000.0)
    throw = r.throw
    rel = None if throw is None else throw.release
    return {
        "name": t.name,
        "varied": t.varied,
        "target": list(t.target.values()),
        "achieved": [_num(x) for x in r.achieved],
        "errors": [
            _num(x) if v is not None else None for x, v in zip(r.errors, t.target.values(), strict=True)
        ],
        "status": r.status,
        "verified": bool(t.verified),
        "release_mode": None if throw is None else throw.status.label,
        "t_release": None if rel is None else rel.t,
        "mode_durations_s": mode_durations(throw),
        "weights": [float(x) for x in r.weights],
        "J": _num(r.J),
        "method": r.method,
        "iterations": int(r.iterations),
        "n_throws": int(r.n_throws),
        "peak_torque_Nm": float(r.peak_torque),
        "recontact": None if throw is None else bool(throw.recontact),
        "time_s": float(r.time_s),
        "export": {"csv": _rel(work, files["csv"]), "json": _rel(work, files["json"])},
        "other": None
        if other is None
        else {
            "method": other.result.method,
            "status": other.result.status,
            "verified": bool(other.verified),
            "achieved": [_num(x) for x in other.result.achieved],
            "weights": [float(x) for x in other.result.weights],
        },
    }


def _per_throw_figures(
    study: Any, work: Path, prefix: str, title: str, svg: bool
) -> dict[str, dict[str, str]]:
    """One plan figure per throw (PNG, and SVG unless ``svg`` is False: ``--quick`` saves the time)."""
    from pitchbot.plan.plots import plan_figure

    out = {}
    for t in study.throws:
        paths, rel = _both(work, f"{prefix}-{t.name}", svg)
        draw(plan_figure, (t.result, f"{title} {t.name}"), paths, dpi=100)
        out[t.name] = rel
    return out


_STUDY_HEADER = [
    "throw",
    "varied",
    "target_v_m_s",
    "target_direction_deg",
    "target_omega_deg_s",
    "v_m_s",
    "direction_deg",
    "omega_deg_s",
    "error_v_m_s",
    "error_direction_deg",
    "error_omega_deg_s",
    "status",
    "release_mode",
    "verified",
    "t_release_s",
    "J",
    "w1",
    "w2",
    "w3",
    "w4",
    "peak_torque_Nm",
]


def _study_csv(path: Path, rows: list[dict[str, Any]]) -> str:
    n_w = max((len(r["weights"]) for r in rows), default=4)
    header = (
        _STUDY_HEADER[:16]
        + [f"w{k + 1}" for k in range(n_w)]
        + [
            "peak_torque_Nm",
            "method",
            "other_method",
            "other_status",
            "other_v_m_s",
            "other_direction_deg",
            "other_omega_deg_s",
            "time_stopper_s",
            "time_finger_link_s",
            "time_fingertip_s",
        ]
    )
    body = []
    for r in rows:
        o = r["other"] or {"method": "", "status": "", "achieved": [None] * 3}
        body.append(
            [
                r["name"],
                r["varied"] or "",
                *(r["target"]),
                *r["achieved"],
                *r["errors"],
                r["status"],
                r["release_mode"],
                r["verified"],
                r["t_release"],
                r["J"],
                *r["weights"],
                r["peak_torque_Nm"],
                r["method"],
                o["method"],
                o["status"],
                *o["achieved"],
                *(r["mode_durations_s"][m] for m in ("stopper", "finger-link", "fingertip")),
            ]
        )
    return write_csv(path, header, body)


def stage_two_variable(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Throws A-E (Table 2's simulation column, Figs. 8, 15, 16)."""
    from pitchbot.plan.plots import two_variable_figure
    from pitchbot.studies import TWO_VARIABLE_THROWS, study_two_variable

    _, tables, throws = _dirs(work)
    seeds = _seeds(cfg, work)
    with StepBar(f"A-E, {cfg.method}") as bar:
        study = study_two_variable(
            seeds, cfg.params, "horizontal", cfg.method, progress=bar.update, **_planner_kwargs(cfg)
        )
    with StepBar(f"A-E, {_other(cfg.method)}") as bar:
        check = study_two_variable(
            seeds, cfg.params, "horizontal", _other(cfg.method), progress=bar.update, **_planner_kwargs(cfg)
        )
    study, others = best_of(study, check)
    rows = [
        _throw_row(t, work, throws / f"throw-{t.name}", o) for t, o in zip(study.throws, others, strict=True)
    ]
    paths, fig = _both(work, "fig08-two-variable")
    draw(two_variable_figure, (study, seeds), paths, dpi=150)
    per = _per_throw_figures(study, work, "throw", "throw", svg=not cfg.quick)
    table = _study_csv(tables / "table2_simulation.csv", rows)
    return {
        "method": cfg.method,
        "other_method": _other(cfg.method),
        "anneal_iterations": cfg.anneal_iterations,
        "chosen": {k: list(v) for k, v in TWO_VARIABLE_THROWS.items()},
        "throws": rows,
        "figure": fig,
        "throw_figures": per,
        "tables": {"table2": table},
    }


def stage_three_variable(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Base point and throws 1-6 (Table 3, Figs. 9, 17-19) and the independent-control ranges."""
    from pitchbot.plan.plots import independent_figure
    from pitchbot.report import plots
    from pitchbot.studies import BASE_POINT, PAPER_CHANGES, SPIN_CHANGE, study_independent

    _, tables, throws = _dirs(work)
    seeds = _seeds(cfg, work)
    from pitchbot.search import load_atlas

    tip = fingertip_phase(
        load_atlas(work / "atlases" / "horizontal.parquet", params=cfg.params, plane="horizontal"),
        cfg.params,
        seed=cfg.seed,
    )
    with StepBar(f"ranges, 1-6, {cfg.method}") as bar:
        study = study_independent(
            seeds,
            cfg.params,
            "horizontal",
            cfg.method,
            ranges=True,
            range_resolution=cfg.range_resolution,
            progress=bar.update,
            **_planner_kwargs(cfg),
        )
    with StepBar(f"1-6, {_other(cfg.method)}") as bar:
        check = study_independent(
            seeds, cfg.params, "horizontal", _other(cfg.method), ranges=False, progress=bar.update,
            **_planner_kwargs(cfg),
        )  # fmt: skip
    study, others = best_of(study, check)
    rows = [
        _throw_row(t, work, throws / f"throw-{t.name}", o) for t, o in zip(study.throws, others, strict=True)
    ]
    paths, fig9 = _both(work, "fig09-independent")
    draw(independent_figure, (study,), paths, dpi=150)
    paths, fig17 = _both(work, "fig17-19-one-variable")
    call(plots.plot_variable_pairs, study, paths)
    per = _per_throw_figures(study, work, "throw", "throw", svg=not cfg.quick)
    table = _study_csv(tables / "table3_simulation.csv", rows)
    ranges = {k: r.to_dict() for k, r in (study.ranges or {}).items()}
    rtable = write_csv(
        tables / "independent_ranges.csv",
        [
            "variable",
            "unit",
            "half_width",
            "width",
            "paper_width",
            "failed_at_half_width",
            "failed_side",
            "n_plans",
        ],
        [
            [
                k,
                r["unit"],
                r["half_width"],
                r["width"],
                r["paper_width"],
                r["failed_at_half_width"],
                r["failed_side"],
                r["n_plans"],
            ]
            for k, r in ranges.items()
        ],
    )
    return {
        "method": cfg.method,
        "other_method": _other(cfg.method),
        "anneal_iterations": cfg.anneal_iterations,
        "base": list(BASE_POINT),
        "changes": dict(study.changes),
        "paper_changes": dict(PAPER_CHANGES),
        "spin_change": SPIN_CHANGE,
        "range_resolution": cfg.range_resolution,
        "throws": rows,
        "ranges": ranges,
        "fingertip_phase": tip,
        "figures": {"fig9": fig9, "fig17_19": fig17},
        "throw_figures": per,
        "tables": {"table3": table, "ranges": rtable},
    }


# ============================================================================ friction
FRICTION_MUS: tuple[float, ...] = (0.5, 1.0, 2.0, math.inf)
"""Friction coefficients of the report's "What friction changes" (inf: the paper's rolling)."""
NO_SLIP_MU = 1.0
PAPER_RANGES_ROBOT: dict[str, float] = {"L": 0.155, "torque_gain": 0.08}
"""The robot of ``configs/paper-ranges.toml`` (its ranges near the paper's), over the default one:
its throws need friction ratios near 5, so the section shows what sliding does."""
SLIDING_SAMPLE = (2000, 400)  # random throws (paper's weight ranges) on that robot: full, quick


def _sliding_robot(cfg: Any) -> dict[str, Any]:
    """Friction on the paper-ranges robot: the sampled throw nearest the base point, and the
    sample's statistics, at every mu of :data:`FRICTION_MUS`."""
    import numpy as np

    from pitchbot.hybrid import Status
    from pitchbot.plan.criterion import Target, criterion
    from pitchbot.simulate import simulate_batch
    from pitchbot.studies import BASE_POINT

    robot = cfg.params.replace(**PAPER_RANGES_ROBOT)
    n = SLIDING_SAMPLE[1] if cfg.quick else SLIDING_SAMPLE[0]
    rng = np.random.default_rng(cfg.seed)
    W = np.column_stack([rng.uniform(0.0, 1.0, n), rng.uniform(-1.0, 1.0, (n, 3))])
    by_mu = {mu: simulate_batch(W, robot.replace(mu=mu)) for mu in FRICTION_MUS}
    ref = by_mu[math.inf]
    clean = ref.released & (ref.impacts == 0) & (ref.not_separated == 0)
    vals = np.column_stack([ref.v, ref.direction_deg, ref.omega_deg_s])
    J = criterion(vals, Target(*BASE_POINT))
    J = np.where(clean, J, np.inf)
    k = int(np.argmin(J))
    base_rows, stats = [], []
    for mu in FRICTION_MUS:
        b = by_mu[mu]
        both = b.released & ref.released
        dd = (b.direction_deg - ref.direction_deg + 180.0) % 360.0 - 180.0
        dv, dom = np.abs(b.v - ref.v)[both], np.abs(b.omega_deg_s - ref.omega_deg_s)[both]
        add = np.abs(dd)[both]
        start = float(b.slide_start[k])
        base_rows.append(
            {
                "mu": mu if math.isfinite(mu) else "inf",
                "status": Status(int(b.status[k])).label,
                "v": _num(b.v[k]), "direction_deg": _num(b.direction_deg[k]),
                "omega_deg_s": _num(b.omega_deg_s[k]),
                "dv": _num(b.v[k] - ref.v[k]) if both[k] else None,
                "ddirection_deg": _num(dd[k]) if both[k] else None,
                "domega_deg_s": _num(b.omega_deg_s[k] - ref.omega_deg_s[k]) if both[k] else None,
                "before_release_ms": (float(b.t_release[k]) - start) * 1e3 if start >= 0 else None,
                "slide_time_ms": float(b.slide_time[k]) * 1e3,
                "dissipated_mJ": float(b.dissipated[k]) * 1e3,
                "work_mJ": float(b.work[k]) * 1e3,
            }
        )  # fmt: skip
        rel = b.released
        stats.append(
            {
                "mu": mu if math.isfinite(mu) else "inf",
                "n": int(n),
                "released": int(rel.sum()),
                "slide_early": int((rel & b.slip).sum()),
                "status_changed": int((b.status != ref.status).sum()),
                "median_dv": _num(np.median(dv)) if dv.size else None,
                "max_dv": _num(dv.max()) if dv.size else None,
                "median_ddirection_deg": _num(np.median(add)) if add.size else None,
                "max_ddirection_deg": _num(add.max()) if add.size else None,
                "median_domega_deg_s": _num(np.median(dom)) if dom.size else None,
                "max_domega_deg_s": _num(dom.max()) if dom.size else None,
                "median_dissipated_pct": _num(
                    100.0 * np.median(b.dissipated[rel] / np.maximum(b.work[rel], 1e-12))
                ) if rel.any() else None,
            }
        )  # fmt: skip
    return {
        "robot": dict(PAPER_RANGES_ROBOT),
        "n": int(n),
        "seed": int(cfg.seed),
        "base_weights": [float(x) for x in W[k]],
        "base_peak_friction_ratio": float(ref.peak_friction_ratio[k]),
        "base_rows": base_rows,
        "stats": stats,
    }


def stage_friction(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """What friction changes: the planned throws re-simulated at mu = 0.5, 1, 2, inf, and the
    independent-control ranges at mu = 1 with throws that do not slide before their last 1 ms."""
    import numpy as np

    from pitchbot.hybrid import Status
    from pitchbot.simulate import NO_SLIP_WINDOW, simulate_batch
    from pitchbot.studies import independent_ranges

    _, tables, _ = _dirs(work)
    planned = [(t["name"], t) for t in prev["three-variable"]["throws"] if t["weights"]]
    planned += [(t["name"], t) for t in prev["two-variable"]["throws"] if t["weights"]]
    W = np.array([t["weights"] for _, t in planned], dtype=float)
    by_mu = {mu: simulate_batch(W, cfg.params.replace(mu=mu)) for mu in FRICTION_MUS}
    ref = by_mu[math.inf]
    rows = []
    for mu in FRICTION_MUS:
        b = by_mu[mu]
        for i, (name, _) in enumerate(planned):
            rel = bool(b.released[i] and ref.released[i])
            start = float(b.slide_start[i])
            dd = (b.direction_deg[i] - ref.direction_deg[i] + 180.0) % 360.0 - 180.0
            rows.append(
                {
                    "throw": name,
                    "mu": mu if math.isfinite(mu) else "inf",
                    "status": Status(int(b.status[i])).label,
                    "v": _num(b.v[i]),
                    "direction_deg": _num(b.direction_deg[i]),
                    "omega_deg_s": _num(b.omega_deg_s[i]),
                    "dv": _num(b.v[i] - ref.v[i]) if rel else None,
                    "ddirection_deg": _num(dd) if rel else None,
                    "domega_deg_s": _num(b.omega_deg_s[i] - ref.omega_deg_s[i]) if rel else None,
                    "slide_start_s": start if start >= 0 else None,
                    "before_release_ms": (float(b.t_release[i]) - start) * 1e3 if start >= 0 else None,
                    "slides_early": bool(b.slip[i]),
                    "slide_time_ms": float(b.slide_time[i]) * 1e3,
                    "dissipated_mJ": float(b.dissipated[i]) * 1e3,
                    "work_mJ": float(b.work[i]) * 1e3,
                }
            )
    head = list(rows[0])
    table = write_csv(tables / "friction_changes.csv", head, [[_cell(r[k]) for k in head] for r in rows])
    # the ranges at mu = 1 with throws that do not slide before their last millisecond
    params = cfg.params.replace(mu=NO_SLIP_MU)
    ranges = independent_ranges(
        _seeds(cfg, work), params, "horizontal", resolution=cfg.range_resolution, allow_slip=False
    )
    rdict = {k: r.to_dict() for k, r in ranges.items()}
    sliding = _sliding_robot(cfg)
    head_b = list(sliding["base_rows"][0])
    btable = write_csv(
        tables / "friction_sliding_robot_base.csv", head_b,
        [[_cell(r[k]) for k in head_b] for r in sliding["base_rows"]],
    )  # fmt: skip
    head_s = list(sliding["stats"][0])
    stable = write_csv(
        tables / "friction_sliding_robot_sample.csv", head_s,
        [[_cell(r[k]) for k in head_s] for r in sliding["stats"]],
    )  # fmt: skip
    inf_ranges = prev["three-variable"]["ranges"]
    rtable = write_csv(
        tables / "friction_ranges_no_slip.csv",
        ["variable", "unit", "half_width", "width", "width_mu_inf", "paper_width", "n_plans"],
        [
            [k, r["unit"], r["half_width"], r["width"], inf_ranges.get(k, {}).get("width"), r["paper_width"],
             r["n_plans"]]
            for k, r in rdict.items()
        ],
    )  # fmt: skip
    return {
        "mus": [m if math.isfinite(m) else "inf" for m in FRICTION_MUS],
        "no_slip_window_ms": NO_SLIP_WINDOW * 1e3,
        "rows": rows,
        "ranges_mu": NO_SLIP_MU,
        "ranges_no_slip": rdict,
        "sliding_robot": sliding,
        "tables": {"changes": table, "ranges": rtable, "sliding_base": btable, "sliding_sample": stable},
    }


# ============================================================================ calibration
def stage_calibration(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Calibrating the unknowns: the candidates table of the stored ``calibrate --paper`` run that
    ships with pitchbot (:func:`pitchbot.calibrate.paper.stored_run`; no new simulation, so the
    report's time does not grow), with its figure and where the report's own robot stands."""
    from pitchbot.calibrate.paper import calibration_figure, stored_run, table_rows

    _, tables, _ = _dirs(work)
    data = stored_run()
    header, rows = table_rows(data)
    table = write_csv(tables / "calibration_candidates.csv", header, rows)
    paths, files = _both(work, "calibration-candidates")
    fig = calibration_figure(data)
    for p in paths:
        fig.savefig(p, dpi=120)
    p = cfg.params
    mine = [
        i for i, c in enumerate(data["candidates"])
        if math.isclose(c["robot"]["L"], p.L) and math.isclose(c["robot"]["torque_gain"], p.torque_gain)
        and math.isclose(c["robot"]["I1"], p.I1_value, rel_tol=1e-9)
    ]  # fmt: skip
    return {
        "run": {
            k: data.get(k) for k in ("command", "date", "version", "load", "seconds", "mu", "allow_slip")
        },
        "targets": data["targets"],
        "header": header,
        "rows": rows,
        "best": data["best"],
        "best_values": None if data["best"] is None else data["candidates"][data["best"]]["values"],
        "report_robot_row": mine[0] if mine else None,
        "figure": files,
        "table": table,
    }


# ============================================================================ vertical
def stage_vertical(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Throws V1 and V2 into a box in the vertical plane (Figs. 22-23)."""
    from pitchbot.goal import GoalOptions, export_goal_plan, run_vertical_study
    from pitchbot.goal.plots import goal_plan_figure
    from pitchbot.goal.study import VERTICAL_GOALS
    from pitchbot.search import load_atlas

    _, tables, throws = _dirs(work)
    atlas = load_atlas(work / "atlases" / "vertical.parquet", params=cfg.vertical, plane="vertical")
    options = (
        GoalOptions(seed=cfg.seed)
        if not cfg.quick
        else GoalOptions(seed=cfg.seed, n_seeds=4, anneal_iterations=20)
    )
    with StepBar("V1, V2") as bar:
        study = run_vertical_study(
            cfg.vertical, atlas, None, "vertical", "fastest", options, progress=bar.update
        )
    rows = []
    figs = {}
    for k, (name, plan) in enumerate(study.plans.items()):
        fig_no = 22 + k
        paths, rel = _both(work, f"fig{fig_no}-{name.lower()}")
        draw(goal_plan_figure, (plan, f"Fig. {fig_no}: throw {name}"), paths, dpi=110)
        figs[name] = rel
        export = {}
        if plan.chosen is not None:
            files = export_goal_plan(plan, throws / name)
            export = {k2: _rel(work, v) for k2, v in files.items()}
        d = plan.to_dict()
        d.pop("candidates", None)
        d.pop("params", None)
        rel_state = d.get("release") or {}
        rows.append({"name": name, "figure_number": fig_no, "export": export, **d, "release": rel_state})
    header = [
        "throw",
        "goal_x_m",
        "goal_y_m",
        "status",
        "v_m_s",
        "direction_deg",
        "omega_deg_s",
        "t_release_s",
        "entered",
        "x_at_rim_m",
        "t_flight_s",
        "margin_left_m",
        "margin_right_m",
        "n_solutions",
        "w1",
        "w2",
        "w3",
        "w4",
    ]
    body = []
    for r in rows:
        rel_state, land = r["release"], r.get("landing") or {}
        body.append(
            [
                r["name"],
                r["goal"]["x"],
                r["goal"]["y"],
                r["status"],
                rel_state.get("v"),
                rel_state.get("direction_deg"),
                rel_state.get("omega_deg_s"),
                rel_state.get("t"),
                land.get("entered"),
                land.get("x"),
                land.get("t_flight"),
                (land.get("margins") or {}).get("left"),
                (land.get("margins") or {}).get("right"),
                r["n_solutions"],
                *(r["weights"] or []),
            ]
        )
    t1 = write_csv(tables / "vertical_throws.csv", header, body)
    t2 = write_csv(
        tables / "vertical_reachable_region.csv",
        ["rim_level_y_m", "n_throws", "x_min_m", "x_max_m", "x_p5_m", "x_p95_m"],
        [[r["y"], r["n"], r["x_min"], r["x_max"], r["x_p5"], r["x_p95"]] for r in study.region],
    )
    return {
        "goals": {k: list(v) for k, v in VERTICAL_GOALS.items()},
        "options": {
            "n_seeds": options.n_seeds,
            "anneal_iterations": options.anneal_iterations,
            "seed": options.seed,
            "pick": "fastest",
        },
        "throws": rows,
        "region": study.region,
        "figures": figs,
        "tables": {"throws": t1, "region": t2},
    }


# ============================================================================ animation
def stage_animation(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """GIF of the base throw (the planned base point of the three-variable study)."""
    from pitchbot.plots import throw_figure
    from pitchbot.report import plots
    from pitchbot.simulate import simulate

    base = next(t for t in prev["three-variable"]["throws"] if t["name"] == "base")
    throw = simulate(base["weights"], cfg.params, "horizontal", trajectory=True)
    d = work / "animation"
    d.mkdir(exist_ok=True)
    path = d / "base-throw.gif"
    mp4 = d / "base-throw.mp4"
    frame_dt = 0.01 if cfg.quick else 0.005
    info = plots.animate_throw(
        throw,
        path,
        frame_dt=frame_dt,
        fps=20,
        title="Base throw (planned), W = (" + ", ".join(f"{w:.4f}" for w in base["weights"]) + ")",
        mp4=mp4,
    )
    paths, rel = _both(work, "base-throw")
    draw(throw_figure, (throw,), paths, dpi=150)
    r = throw.release
    return {
        "gif": _rel(work, path),
        "mp4": _rel(work, mp4),
        "bytes": path.stat().st_size,
        "mp4_bytes": mp4.stat().st_size,
        "figure": rel,
        "weights": base["weights"],
        "release": None
        if r is None
        else {
            "t": r.t,
            "v": r.v,
            "direction_deg": r.direction_deg,
            "omega_deg_s": r.omega_deg_s,
            "mode": r.mode.label,
        },
        "modes": [[m.label, t] for m, t in throw.modes],
        **info,
    }


# ============================================================================ comparison
def stage_comparison(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Every number of the paper's text against ours, and the parameters the paper left out."""
    from pitchbot.report.compare import compare_with_paper

    _, tables, _ = _dirs(work)
    cmp = compare_with_paper(cfg, prev)
    files = {
        "numbers": write_csv(
            tables / "comparison_with_paper.csv",
            ["quantity", "paper", "ours", "unit", "verdict"],
            [[r["quantity"], r["paper"], r["ours"], r["unit"], r["verdict"]] for r in cmp["numbers"]],
        ),
        "parameters": write_csv(
            tables / "parameters.csv",
            ["name", "unit", "horizontal", "vertical", "in_paper", "source"],
            [
                [r["name"], r["unit"], r["horizontal"], r["vertical"], r["in_paper"], r["source"]]
                for r in cmp["parameters"]
            ],
        ),
        "choices": write_csv(
            tables / "our_choices.csv",
            ["what", "paper", "our choice"],
            [[r["what"], r["paper"], r["ours"]] for r in cmp["choices"]],
        ),
    }
    return {**cmp, "tables": files}

# ============================================================================ beyond the paper
#: Torque families of "Beyond the paper": the paper's (first) and the richer ones, (name, N).
BEYOND_FAMILIES: tuple[tuple[str, int], ...] = (("rbf", 4), ("rbf", 8))
#: Friction settings of the comparison: (mu, no-slip); mu = 1 with --no-slip is the slip limit.
BEYOND_FRICTION: tuple[tuple[float, bool], ...] = ((math.inf, False), (1.0, True))


def stage_beyond(cfg: Any, work: Path, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Beyond the paper: the continuation reach of the paper's torque family and of richer ones
    at the paper-family base throw's peak torque, without and with a slip limit (mu = 1, no
    sliding), and throws 1-6 redone with the best family.

    The reach walks (the slow part: tens of minutes on two cores) run only with
    ``cfg.beyond_reach`` (``reproduce --beyond-reach``); otherwise, and always with ``--quick``,
    the stage plans throws 1-6 with the richer family under the same peak-torque limit.
    """
    import numpy as np

    from pitchbot.families import Limits, command_peaks, family_from_options
    from pitchbot.plan import ExactOptions, Target, family_seeds
    from pitchbot.reach import family_reach, reach_figure, reachable_figure
    from pitchbot.studies import BASE_POINT, study_independent

    figures, tables, _ = _dirs(work)
    volumes: list[dict[str, Any]] = []
    seeds = _seeds(cfg, work)
    base = next(t for t in prev["three-variable"]["throws"] if t["name"] == "base")
    tau = command_peaks(cfg.params, np.asarray(base["weights"], dtype=float))[0]
    variables = ("v", "direction_deg")
    rows: list[dict[str, Any]] = []
    files: dict[str, str] = {}
    best = BEYOND_FAMILIES[1]
    results: list[Any] = []
    if cfg.beyond_reach and not cfg.quick:
        with StepBar("beyond the paper: reach by family") as bar:
            n = len(BEYOND_FAMILIES) * len(BEYOND_FRICTION)
            i = 0
            for mu, no_slip in BEYOND_FRICTION:
                robot = cfg.params.replace(mu=mu)
                fseeds = seeds if math.isinf(mu) else _seeds_mu(cfg, work, robot, no_slip)
                for name, nb in BEYOND_FAMILIES:
                    bar.update(i, n, f"{name} {nb}, mu = {mu:g}")
                    fam = family_from_options(name, nb, base=robot)
                    label = f"{name} {nb}" + (" (paper)" if (name, nb) == BEYOND_FAMILIES[0] else "")
                    fr = family_reach(fam, fseeds, tau, variables=variables, allow_slip=not no_slip,
                                      label=label, seed=cfg.seed)  # fmt: skip
                    results.append((mu, no_slip, fr))
                    rows.append({**fr.row(), "no_slip": no_slip, "mu": mu if math.isfinite(mu) else "inf"})
                    i += 1
            bar.update(n, n, "done")
        inf_rows = [fr for mu, _, fr in results if math.isinf(mu)]
        richer = inf_rows[1:]
        if richer:
            ref = inf_rows[0].reach
            score = [sum(fr.reach[v].full / max(ref[v].full, 1e-12) for v in variables) for fr in richer]
            best = BEYOND_FAMILIES[1 + int(np.argmax(score))]
        png = figures / "beyond-reach.png"
        reach_figure(inf_rows, png)
        files["figure"] = _rel(work, png)
        sets = [fr.reachable() for fr in inf_rows]
        png = figures / "beyond-reachable-set.png"
        reachable_figure(sets, png)
        files["slices"] = _rel(work, png)
        volumes = [rs.to_dict() for rs in sets]
        head = list(rows[0])
        cells = [[_cell(r[k]) for k in head] for r in rows]
        files["reach"] = write_csv(tables / "beyond_reach.csv", head, cells)
    # throws 1-6 with the best family, at the paper's changes, under the same peak torque
    fam = family_from_options(best[0], best[1], base=cfg.params)
    fseeds = family_seeds(fam, "horizontal", Target(*BASE_POINT), base_seeds=seeds,
                          n_random=500 if cfg.quick else 2000, n_project=1000 if cfg.quick else 5000,
                          seed=cfg.seed)  # fmt: skip
    opts = ExactOptions(n_seeds=2, retry_seeds=0) if cfg.quick else None
    with StepBar(f"beyond the paper: throws 1-6, {best[0]} {best[1]}") as bar:
        study = study_independent(fseeds, fam.robot0, "horizontal", "exact", ranges=False, exact=opts,
                                  family=fam, limits=Limits(tau_max=tau), progress=bar.update)  # fmt: skip
    trows = []
    for t in study.throws:
        r = t.result
        trows.append({
            "throw": t.name, "target_v": t.target.v, "target_direction_deg": t.target.direction_deg,
            "target_omega_deg_s": t.target.omega_deg_s, "v": _num(r.achieved[0]),
            "direction_deg": _num(r.achieved[1]), "omega_deg_s": _num(r.achieved[2]),
            "err_v": _num(r.errors[0]), "err_direction_deg": _num(r.errors[1]),
            "err_omega_deg_s": _num(r.errors[2]),
            "status": r.status, "verified": t.verified,
            "peak_torque_Nm": command_peaks(r.params, r.weights)[0],
        })  # fmt: skip
    head = list(trows[0])
    cells = [[_cell(r[k]) for k in head] for r in trows]
    files["throws"] = write_csv(tables / "beyond_throws.csv", head, cells)
    extremes = _beyond_extremes(cfg, work, seeds, tau, rows, variables, files, results)
    return {
        "extremes": extremes,
        "quick": bool(cfg.quick),
        "tau_max_Nm": tau,
        "families": [f"{n} {k}" for n, k in BEYOND_FAMILIES],
        "friction": [[m if math.isfinite(m) else "inf", ns] for m, ns in BEYOND_FRICTION],
        "variables": list(variables),
        "reach": rows,
        "reachable_sets": volumes,
        "best": f"{best[0]} {best[1]}",
        "throws": trows,
        "tables": files,
    }


#: Families of the extreme search in "Beyond the paper": (name, N, free centres, free widths, label).
BEYOND_EXTREME_FAMILIES: tuple[tuple[str, int, bool, bool], ...] = (
    ("rbf", 4, False, False),
    ("rbf", 8, False, False),
    ("rbf", 8, False, True),
    ("spline", 8, False, False),
)


def _beyond_extremes(
    cfg: Any, work: Path, seeds: Any, tau: float, reach_rows: list[dict[str, Any]], variables: Any,
    files: dict[str, str], reaches: Sequence[Any] = (),
) -> dict[str, Any]:
    """The extreme search (pitchbot.extremes) of each family of :data:`BEYOND_EXTREME_FAMILIES` at the
    same peak torque, at mu = inf and at mu = 1 without sliding with ``--beyond-reach`` (otherwise, and
    always with ``--quick``: the first two families at mu = inf, one start), beside the continuation
    widths where the reach walks ran (their end throws are extra starts of the same family's search)."""
    import numpy as np

    from pitchbot.extremes import ExtremeOptions, extreme_search, extremes_figure, family_label
    from pitchbot.families import RBFFamily, SplineFamily
    from pitchbot.reach import _vector

    figures, tables, _ = _dirs(work)
    # the whole search (every family, both frictions, 6 starts) takes far longer than the rest of the
    # report, so like the reach walks it runs only with --beyond-reach; otherwise the --quick settings
    full = cfg.beyond_reach and not cfg.quick  # the same rule as the reach walks above
    fams = BEYOND_EXTREME_FAMILIES if full else BEYOND_EXTREME_FAMILIES[:2]
    frictions = BEYOND_FRICTION if full else BEYOND_FRICTION[:1]
    opts = (ExtremeOptions(n_starts=6, max_iter=150) if full
            else ExtremeOptions(n_starts=1, max_iter=25, n_random=200, n_project=300))  # fmt: skip
    cont = {(r["family"].replace(" (paper)", ""), str(r["mu"])): r for r in reach_rows}
    results, out_rows = [], []
    n = len(fams) * len(frictions)
    with StepBar("beyond the paper: extreme search by family") as bar:
        i = 0
        for mu, no_slip in frictions:
            robot = cfg.params.replace(mu=mu)
            for name, nb, fc, fw in fams:
                fam = SplineFamily(nb, robot) if name == "spline" else RBFFamily(nb, robot, fc, fw)
                bar.update(i, n, f"{family_label(fam)}, mu = {mu:g}")
                ends = [_vector(side.result) for m, ns, fr in reaches
                        if m == mu and ns == no_slip and fr.label.replace(" (paper)", "") == family_label(fam)
                        for rr in fr.reach.values() for side in (rr.minus, rr.plus)
                        if side.result is not None and side.reach > 0]  # fmt: skip
                r = extreme_search(fam, tau, seeds, "horizontal", variables, no_slip=no_slip, options=opts,
                                   seed=cfg.seed, starts=np.array(ends) if ends else None)  # fmt: skip
                results.append(r)
                mu_key = "inf" if math.isinf(mu) else mu
                c = cont.get((family_label(fam), str(mu_key)), {})
                row: dict[str, Any] = {"family": r.label, "tau_max_Nm": tau, "mu": mu_key, "no_slip": no_slip}
                for v in variables:
                    row[f"{v}_continuation"] = c.get(f"{v}_full")
                    row[f"{v}_minus"] = r.side(v, -1)
                    row[f"{v}_plus"] = r.side(v, 1)
                    row[f"{v}_extreme"] = r.full(v)
                row["reference_ok"] = r.reference_ok
                row["time_s"] = r.time_s
                out_rows.append(row)
                i += 1
        bar.update(n, n, "done")
    head = list(out_rows[0])
    files["extremes"] = write_csv(tables / "beyond_extremes.csv", head,
                                  [[_cell(r[k]) for k in head] for r in out_rows])  # fmt: skip
    png = figures / "beyond-extremes.png"
    conts = {r.label: {v: c for v in variables if (c := cont.get((r.label, "inf"), {}).get(f"{v}_full"))
                       is not None} for r in results}  # fmt: skip
    extremes_figure([r for r in results if math.isinf(r.mu)], conts, path=png)
    files["extremes_figure"] = _rel(work, png)
    # reachable sets at the same tau_max: the paper family's atlas and a dense sample of the best richer
    # family, each with the constrained throws its extreme search met (the boundary along the held lines)
    from pitchbot.extremes import dense_sample, reachable_with_extremes
    from pitchbot.reach import reachable_figure

    # (the same number of random commands of each family, scaled into the limit: volumes comparable)
    inf = [r for r in results if math.isinf(r.mu)]
    pair = inf[:1]
    if len(inf) > 1:
        pair.append(max(inf[1:], key=lambda r: sum(r.full(v) / max(inf[0].full(v), 1e-12)
                                                   for v in variables)))  # fmt: skip
    n_dense = 20000 if full else 2000
    sets = [reachable_with_extremes(dense_sample(r.family, tau, n_dense, cfg.seed), r.family, tau, r,
                                    label=r.label) for r in pair]  # fmt: skip
    png = figures / "beyond-extremes-reachable.png"
    reachable_figure(sets, png)
    files["extremes_slices"] = _rel(work, png)
    energy = []
    for r in results:
        for e in r.extremes.values():
            if e.energy and e.variable == "v":
                keys = ("v", "v_bound", "work_J", "bound_J", "work_fraction", "swept_rad",
                        "effective_mass_kg")
                energy.append({"family": r.label, "mu": "inf" if math.isinf(r.mu) else r.mu, "side": e.name,
                               **{k: e.energy[k] for k in keys}})  # fmt: skip
    return {"rows": out_rows, "energy": energy, "reachable_sets": [rs.to_dict() for rs in sets],
            "options": {"n_starts": opts.n_starts, "max_iter": opts.max_iter}}  # fmt: skip


def _seeds_mu(cfg: Any, work: Path, robot: Any, no_slip: bool):
    """Seeds for the robot at another mu: the atlas throws re-simulated with its friction."""
    from pitchbot.plan import seeds_from_batch
    from pitchbot.simulate import simulate_batch

    s = _seeds(cfg, work)
    return seeds_from_batch(simulate_batch(s.weights, robot), allow_slip=not no_slip)



STAGES: tuple[Stage, ...] = (
    Stage("derivation", "symbolic derivation and Appendix A", stage_derivation, background=True),
    Stage("search-horizontal", "global search, horizontal plane (Fig. 7)", stage_search_horizontal),
    Stage("search-vertical", "global search, vertical plane (Fig. 20)", stage_search_vertical),
    Stage("two-variable", "two-variable study, throws A-E (Table 2, Figs. 8, 15, 16)", stage_two_variable),
    Stage(
        "three-variable",
        "three-variable study, throws 1-6 and ranges (Table 3, Figs. 9, 17-19)",
        stage_three_variable,
    ),
    # the animation needs only the base throw: it is drawn beside the stages after it
    Stage("animation", "animation of the base throw", stage_animation, background=True),
    Stage("friction", "what friction changes (mu = 0.5, 1, 2, inf; ranges without slip)", stage_friction),
    Stage("calibration", "calibrating the unknowns (stored calibrate --paper run)", stage_calibration),
    Stage("beyond", "beyond the paper: richer torque families at the same peak torque", stage_beyond),
    Stage("vertical-throws", "vertical throws V1, V2 (Figs. 22-23)", stage_vertical),
    Stage("comparison", "comparison with the paper's numbers", stage_comparison),
)
"""The pipeline, in order."""
