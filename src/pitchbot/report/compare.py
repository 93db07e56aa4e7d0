"""The paper's numbers against ours, and what the paper left out (the report's comparison section).

The paper's text (as extracted) gives these numbers, which :func:`compare_with_paper`
sets against the reproduction:

* the base point of the three-variable study: 1.23 m/s, 195.0 deg, 868.4 deg/s
  (section 4.5);
* the widths of the independent changes of throws 1-2 and 3-4: 0.26 m/s and
  9.8 deg (Fig. 9); the width of the spin change (throws 5-6) was lost;
* the finding of Fig. 7 (d): "the velocity and angular velocity are strongly
  correlated", while velocity-direction (b) and angular velocity-direction (c)
  allow independent control;
* that throws A-E are fingertip releases except E (finger-link), and that V1 and
  V2 enter the box (Figs. 22-23).

The numbers of Tables 2 and 3 (simulation, experiment, errors) were lost from
the extracted text, so only our side of them is reported.

Correlation words (our rule for the verdicts): |r| >= 0.8 "strong", 0.5 <= |r| < 0.8
"moderate", 0.2 <= |r| < 0.5 "weak", below "none".
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["PAPER_NUMBERS", "compare_with_paper", "correlation_word", "parameter_rows"]

PAPER_NUMBERS: dict[str, Any] = {
    "base_point": (1.23, 195.0, 868.4),
    "range_v_m_s": 0.26,
    "range_direction_deg": 9.8,
    "v_omega": "strongly correlated (Fig. 7 (d))",
}
"""Numbers given in the paper's text."""


def correlation_word(r: float | None) -> str:
    """ "strong", "moderate", "weak" or "none" for a Pearson r (module docstring); "n/a" for None/NaN."""
    if r is None or not math.isfinite(r):
        return "n/a"
    a = abs(r)
    if a >= 0.8:
        return "strong"
    if a >= 0.5:
        return "moderate"
    if a >= 0.2:
        return "weak"
    return "none"


def _fmt(x: Any, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}g}" if math.isfinite(x) else "-"
    return str(x)


def _value(x: Any) -> Any:
    """Non-finite floats as the strings "inf", "-inf", "nan" (JSON keeps them)."""
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


def parameter_rows(params: Any, params_vertical: Any) -> list[dict[str, Any]]:
    """One row per canonical parameter: values in both planes, unit, and whether the paper gives it."""
    from pitchbot.goal.defaults import VERTICAL_CHANGES
    from pitchbot.params import PARAM_DOCS

    h, v = params.to_dict(), params_vertical.to_dict()
    rows = []
    for name, doc in PARAM_DOCS.items():
        if name not in h and name not in v:
            continue  # torque_family, spline_n: listed only for a family other than the paper's rbf
        h.setdefault(name, getattr(params, name))
        v.setdefault(name, getattr(params_vertical, name))
        in_paper = doc.source.startswith("paper")
        source = doc.source
        if not in_paper and not source.startswith("not in the paper"):
            source = "not in the paper: " + source
        if name in params.user_set:
            source = "set by you (--config/--set); default: " + doc.source
        elif name in params.preset_set:
            source = f"preset {params.preset!r} (--robot); default: " + doc.source
        if name in VERTICAL_CHANGES and v[name] != h[name]:
            source += (
                f"; vertical plane: {v[name]!r}, our choice for the vertical throws (pitchbot.goal.defaults)"
            )
        rows.append(
            {
                "name": name,
                "unit": doc.unit,
                "horizontal": _value(h[name]),
                "vertical": _value(v[name]),
                "in_paper": in_paper,
                "source": source,
            }
        )
    return rows


def _choices(cfg: Any, prev: dict[str, dict[str, Any]]) -> list[dict[str, str]]:
    three = prev.get("three-variable", {})
    two = prev.get("two-variable", {})
    vert = prev.get("vertical-throws", {})
    search = prev.get("search-horizontal", {})
    chosen = two.get("chosen", {})
    rows = [
        {
            "what": "search grid",
            "paper": "0 <= w1 <= 1, -1 <= w2..w4 <= 1, step 0.1 (101,871 throws), then a 0.01 refinement",
            "ours": f"{search.get('grid', '?')}"
            + (
                " (--quick: step 0.2)"
                if cfg.quick
                else " (the paper's coarse grid; no refinement: the planners start from the coarse throws)"
            ),
        },
        {
            "what": "planner of the studies",
            "paper": "simulated annealing on J = 100|dv| + 10|dd_b| + 0.1|domega| (eq. 9); "
            "schedule not given",
            "ours": (
                f"{cfg.method}"
                + (
                    f", {cfg.anneal_iterations} iterations per throw from the nearest atlas "
                    "throw, geometric cooling (pitchbot.plan.anneal), seed "
                    f"{cfg.seed} + throw index"
                    if cfg.method == "anneal"
                    else " (bounded Gauss-Newton on the release equations)"
                )
            ),
        },
        {
            "what": "throws A-E (v, d_b)",
            "paper": "shown in Fig. 8; their values were lost from Table 2 in the extracted text",
            "ours": ", ".join(f"{k} = ({v[0]:g} m/s, {v[1]:g} deg)" for k, v in chosen.items())
            + "; spin free",
        },
        {
            "what": "spin change of throws 5-6",
            "paper": "lost from Fig. 9",
            "ours": f"{three.get('spin_change', '?')} deg/s full width (inside our measured range)",
        },
        {
            "what": "independent-control ranges",
            "paper": "the velocity and direction changes of Fig. 9 (0.26 m/s, 9.8 deg); method not given",
            "ours": "widest symmetric change +-delta with both sides planned within tolerance "
            "(exact planner, "
            "doubling then bisection; pitchbot.studies.independent_ranges)",
        },
        {
            "what": "tolerance of a planned throw",
            "paper": "not given",
            "ours": "|dv| <= 1e-4 m/s, |dd_b| <= 0.01 deg, |domega| <= 0.1 deg/s",
        },
        {
            "what": "goals of V1, V2",
            "paper": "not given (Fig. 21 shows an open-top box on the floor)",
            "ours": ", ".join(
                f"{k} opening at ({v[0]:g}, {v[1]:g}) m" for k, v in vert.get("goals", {}).items()
            )
            + "; 0.15 m wide, 0.10 m walls (pitchbot.goal.study)",
        },
        {
            "what": "vertical-plane robot",
            "paper": "not given",
            "ours": "theta0 = 0 rad, torque_gain = 0.25 N m, hold torque on (pitchbot.goal.defaults)",
        },
    ]
    return rows


_SIDES = {"both": "on both sides", "-": "on the - side", "+": "on the + side", "cap": "at the search cap"}


def compare_with_paper(cfg: Any, prev: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The comparison rows from the stage results (:mod:`pitchbot.report.stages`).

    Parameters
    ----------
    cfg : ReportConfig
    prev : dict
        Results of the stages before ``comparison`` by stage name.

    Returns
    -------
    dict
        ``numbers`` (rows: quantity, paper, ours, unit, verdict), ``base_point``,
        ``ranges``, ``correlations``, ``parameters`` (:func:`parameter_rows`) and
        ``choices`` (what the paper left out and what we chose).
    """
    rows: list[dict[str, Any]] = []
    three = prev["three-variable"]
    base = next(t for t in three["throws"] if t["name"] == "base")
    names = ("v", "direction d_b", "angular velocity omega (clockwise)")
    units = ("m/s", "deg", "deg/s")
    tol = (1e-4, 0.01, 0.1)
    bp = PAPER_NUMBERS["base_point"]
    for k in range(3):
        a = base["achieved"][k]
        err = None if a is None else a - bp[k]
        ok = err is not None and abs(err) <= tol[k] + 1e-12
        o = base.get("other") or {}
        oa = (o.get("achieved") or [None] * 3)[k]
        other = "" if oa is None else f"; {o['method']} planner: {oa:.6g}"
        rows.append(
            {
                "quantity": f"base point: {names[k]}",
                "paper": bp[k],
                "ours": a,
                "unit": units[k],
                "verdict": ("reached" if ok else "missed") + f" by {base['method']} (error {_fmt(err, 3)}, "
                f"tolerance {tol[k]:g}){other}",
            }
        )
    ranges = three.get("ranges", {})
    for var, key, unit in (("v", "range_v_m_s", "m/s"), ("direction_deg", "range_direction_deg", "deg")):
        r = ranges.get(var)
        paper = PAPER_NUMBERS[key]
        if r is None:
            continue
        width = r["width"]
        ratio = width / paper if paper else math.nan
        verdict = (
            f"{'narrower' if width < paper else 'wider'} than the paper's: {100 * ratio:.0f}% of it "
            f"(+-{r['half_width']:.4g} {unit}; +-{r['failed_at_half_width']:.4g} fails "
            f"{_SIDES.get(r['failed_side'], r['failed_side'])})"
        )
        rows.append(
            {
                "quantity": f"independent-control range of {'v' if var == 'v' else 'd_b'} (full width)",
                "paper": paper,
                "ours": width,
                "unit": unit,
                "verdict": verdict,
            }
        )
    if "omega_deg_s" in ranges:
        r = ranges["omega_deg_s"]
        rows.append(
            {
                "quantity": "independent-control range of omega (full width)",
                "paper": None,
                "ours": r["width"],
                "unit": "deg/s",
                "verdict": "the paper's value was lost from Fig. 9; ours is measured the same way",
            }
        )
    # the paper's throws 1-4 with its widths: reached?
    for t in three["throws"]:
        if t["name"] in ("1", "2", "3", "4", "5", "6"):
            o = t.get("other") or {}
            statuses = {t["method"]: t["status"], o.get("method", "-"): o.get("status", "-")}
            reached = "ok" in statuses.values()
            by = [m for m, s in statuses.items() if s == "ok"]
            change = "paper's change" if t["name"] in ("1", "2", "3", "4") else "our spin change"
            rows.append(
                {
                    "quantity": f"throw {t['name']} ({change}, other two held)",
                    "paper": "planned (Table 3)",
                    "ours": ", ".join(f"{m}: {s}" for m, s in statuses.items()),
                    "unit": "",
                    "verdict": f"reached (by {' and '.join(by)})"
                    if reached
                    else "out of reach for our robot with the paper's weight "
                    "bounds (neither planner): nearest throw reported",
                }
            )
    info = prev["search-horizontal"]["info"]
    c = info["correlations"]
    word = correlation_word(c.get("v-w"))
    rows.append(
        {
            "quantity": "Pearson r of v and omega over the released throws (Fig. 7 (d))",
            "paper": PAPER_NUMBERS["v_omega"],
            "ours": c.get("v-w"),
            "unit": "",
            "verdict": f"{word} ({'agrees' if word == 'strong' and (c.get('v-w') or 0) > 0 else 'differs'}"
            " with the paper's 'strongly correlated')",
        }
    )
    for key, fig in (("v-d", "Fig. 7 (b)"), ("w-d", "Fig. 7 (c)")):
        w = correlation_word(c.get(key))
        rows.append(
            {
                "quantity": f"Pearson r of {key.replace('w', 'omega').replace('d', 'd_b')} ({fig})",
                "paper": "independent control feasible",
                "ours": c.get(key),
                "unit": "",
                "verdict": f"{w} correlation over the whole atlas; the paper reads independent control from "
                "the spread of one variable at a fixed other (see the slice row)",
            }
        )
    sl = info.get("slices", {})
    if sl.get("v", {}).get("n", 0):
        s = sl["v"]
        rows.append(
            {
                "quantity": f"at v = {sl['at'][0]:g} +- {sl['half_widths'][0]:g} m/s: span of d_b, of omega",
                "paper": "d_b free of v, omega tied to v",
                "ours": f"d_b {s['direction_deg']['span']:.3g} deg "
                f"({100 * s['direction_deg']['fraction_of_full_span']:.0f}%"
                f" of its full span), omega {s['omega_deg_s']['span']:.3g} deg/s "
                f"({100 * s['omega_deg_s']['fraction_of_full_span']:.0f}%)",
                "unit": "",
                "verdict": f"{s['n']:,} throws in the slice",
            }
        )
    two = prev.get("two-variable", {})
    for t in two.get("throws", []):
        rows.append(
            {
                "quantity": f"throw {t['name']}: release mode",
                "paper": "finger-link" if t["name"] == "E" else "fingertip",
                "ours": (t["release_mode"] or "-").replace("released-", ""),
                "unit": "",
                "verdict": "same"
                if (t["release_mode"] or "").endswith("finger-link" if t["name"] == "E" else "fingertip")
                else "differs",
            }
        )
    for t in prev.get("vertical-throws", {}).get("throws", []):
        rows.append(
            {
                "quantity": f"throw {t['name']} enters the box",
                "paper": f"yes (Fig. {t['figure_number']})",
                "ours": t["status"],
                "unit": "",
                "verdict": "same" if t["status"] == "ok" else "differs",
            }
        )
    return {
        "numbers": rows,
        "base_point": {
            "paper": list(bp),
            "achieved": base["achieved"],
            "weights": base["weights"],
            "status": base["status"],
        },
        "ranges": ranges,
        "correlations": {"all": c, "by_release_mode": info.get("correlations_by_release_mode", {})},
        "parameters": parameter_rows(cfg.params, cfg.vertical),
        "choices": _choices(cfg, prev),
    }
