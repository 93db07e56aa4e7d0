"""The report page: one self-contained ``report.html``.

Every figure is embedded as a base64 PNG (``data:`` URL), the animation as a
base64 GIF, and the style sheet inline, so the page opens from any folder in any
browser with no server and no network.  The same figures sit beside it as PNG
and SVG files (linked under each figure), the tables as CSV.

Equations: the page does not use MathJax or any other script (no internet).
Each derived equation is drawn with matplotlib's mathtext into an image
(:func:`pitchbot.report.plots.render_equations`), and the LaTeX source of every
block is shown below it in a ``<pre>`` (and written to ``derivation/derivation.tex``).
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pitchbot.text import format_arc

__all__ = ["write_html"]

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#1d2327;
background:#fafafa;line-height:1.45}
main{max-width:1180px;margin:0 auto;padding:1.2em 2em 4em}
h1{font-size:1.7em;margin:.4em 0 .2em}h2{border-bottom:2px solid #d0d7de;padding-bottom:.2em;margin-top:2.2em}
h3{margin-top:1.6em}
nav{background:#fff;border:1px solid #d0d7de;border-radius:6px;padding:.5em 1em;margin:1em 0}
nav{display:flex;flex-wrap:wrap;gap:.2em 1.1em}nav a{white-space:nowrap}
.scroll{max-width:100%}
table{border-collapse:collapse;margin:.6em 0 1em;font-size:.88em;background:#fff;max-width:100%}
table.wide{font-size:.8em;width:100%}
th,td{border:1px solid #d0d7de;padding:.25em .5em;text-align:left;vertical-align:top;overflow-wrap:break-word}
td code{overflow-wrap:anywhere}td.stack{white-space:nowrap;text-align:right;font-variant-numeric:tabular-nums}
th{background:#eef1f4}td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
tr.bad td{background:#fff4f4}tr.good td{background:#f3fbf3}
figure{margin:1em 0;background:#fff;border:1px solid #d0d7de;border-radius:6px;padding:.6em}
figure img{max-width:100%;height:auto;display:block;margin:0 auto}
figcaption{font-size:.88em;color:#444;margin-top:.4em}
pre{background:#f3f4f6;border:1px solid #d0d7de;border-radius:4px;padding:.6em;overflow-x:auto;font-size:.8em}
details{margin:.5em 0}summary{cursor:pointer;color:#0b5cad}
.note{background:#fff8e1;border-left:4px solid #f0b400;padding:.5em 1em;margin:1em 0}
.meta{color:#555;font-size:.9em}.ok{color:#1a7f37;font-weight:600}.no{color:#b42318;font-weight:600}
.grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(520px,1fr));gap:.8em}
.summary{background:#fff;border:1px solid #d0d7de;border-radius:6px;padding:.2em 1.2em}
.summary li{margin:.3em 0}
@media print{
body{background:#fff;font-size:9.5pt}main{max-width:none;padding:0}nav{display:none}
table,table.wide{font-size:7pt;width:100%;max-width:100%}th,td{padding:.12em .22em}th{overflow-wrap:anywhere}
td.num,td.stack{white-space:normal}
figure,tr,.summary{break-inside:avoid}h2,h3{break-after:avoid}
figure img{max-height:23cm;width:auto}a{color:inherit;text-decoration:none}
details>summary{display:none}details{display:block}
}
@page{size:A4;margin:1.4cm}
"""


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _n(x: Any, digits: int = 6) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return f"{x:,}"
    if isinstance(x, float):
        if not math.isfinite(x):
            return "-"
        return f"{x + 0.0:.{digits}g}"  # + 0.0: no "-0"
    return _e(x)


def _pv(x: Any) -> str:
    """A parameter value as text (lists joined, inf kept)."""
    if isinstance(x, list):
        return ", ".join(_pv(v) for v in x)
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return f"{x:.6g}" if math.isfinite(x) else ("inf" if x > 0 else "-inf" if x < 0 else "nan")
    if x is None:
        return "-"
    return _e(x)


def _data_url(path: Path) -> str:
    mime = {"png": "image/png", "gif": "image/gif", "svg": "image/svg+xml"}[path.suffix.lstrip(".").lower()]
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


class _Stack(str):
    """A cell of several values, one a line (right-aligned numbers)."""


def _stack(values: Sequence[str]) -> _Stack:
    return _Stack("<br>".join(values))


class _Page:
    def __init__(self, work: Path) -> None:
        self.work = work
        self.parts: list[str] = []
        self.toc: list[tuple[str, str]] = []
        self.n_fig = 0

    def add(self, text: str) -> None:
        self.parts.append(text)

    def h2(self, anchor: str, title: str) -> None:
        self.toc.append((anchor, title))
        self.add(f'<h2 id="{anchor}">{_e(title)}</h2>')

    def p(self, text: str) -> None:
        self.add(f"<p>{text}</p>")

    def figure(
        self, files: dict[str, str] | None, caption: str, alt: str | None = None, key: str = "png"
    ) -> None:
        if not files:
            self.add(f'<p class="note">figure missing: {_e(caption)}</p>')
            return
        self.n_fig += 1
        src = _data_url(self.work / files[key])
        links = " ".join(f'<a href="{_e(v)}">{_e(k.upper())}</a>' for k, v in files.items())
        self.add(
            f'<figure id="fig-{self.n_fig}"><img src="{src}" alt="{_e(alt or caption)}" '
            f'data-file="{_e(files[key])}"><figcaption>{caption} '
            f'<span class="meta">({links})</span></figcaption></figure>'
        )

    def table(
        self,
        header: Sequence[str],
        rows: Sequence[Sequence[Any]],
        csv: str | None = None,
        classes: Sequence[str] | None = None,
        caption: str | None = None,
        wide: bool = False,
    ) -> None:
        out = ['<div class="scroll">', '<table class="wide">' if wide else "<table>"]
        if caption:
            out.append(f"<caption style='text-align:left;font-weight:600'>{caption}</caption>")
        out.append("<tr>" + "".join(f"<th>{_e(h)}</th>" for h in header) + "</tr>")
        for i, row in enumerate(rows):
            cls = f' class="{classes[i]}"' if classes and classes[i] else ""
            cells = []
            for x in row:
                num = isinstance(x, (int, float)) and not isinstance(x, bool)
                if isinstance(x, _Stack):
                    cells.append(f'<td class="stack">{x}</td>')
                    continue
                cells.append(
                    f'<td class="num">{_n(x)}</td>'
                    if num
                    else f"<td>{_n(x) if x is None or isinstance(x, bool) else x}</td>"
                )
            out.append(f"<tr{cls}>" + "".join(cells) + "</tr>")
        out.append("</table></div>")
        if csv:
            out.append(f'<p class="meta">CSV: <a href="{_e(csv)}">{_e(csv)}</a></p>')
        self.add("\n".join(out))

    def render(self, title: str, header: str) -> str:
        nav = "<nav>" + "".join(f'<a href="#{a}">{_e(t)}</a>' for a, t in self.toc) + "</nav>"
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f'<title>{_e(title)}</title><link rel="icon" href="data:,"><style>{_CSS}</style></head>'
            f"<body><main>{header}{nav}\n" + "\n".join(self.parts) + "\n</main></body></html>\n"
        )


def _other_cell(o: dict[str, Any] | None) -> str:
    if not o:
        return "-"
    a = o["achieved"]
    vals = "<br>".join("-" if x is None else f"{x:.6g}" for x in a)
    return (
        f'{_e(o["method"])}: <span class="{"ok" if o["status"] == "ok" else "no"}">{_e(o["status"])}</span>'
        f"<br>{vals}"
    )


def _ms(x: float | None) -> str:
    return "-" if x is None else f"{1000 * x:.1f}"


def _study_rows(throws: list[dict[str, Any]]) -> tuple[list[list[Any]], list[str]]:
    rows, classes = [], []
    digits = (6, 6, 5)
    for t in throws:
        tv = t["target"]
        a, e = t["achieved"], t["errors"]
        md = t.get("mode_durations_s") or {}
        rows.append(
            [
                _e(t["name"]),
                _stack(["free" if x is None else f"{x:g}" for x in tv]),
                _stack(["-" if x is None else f"{x:.{d}g}" for x, d in zip(a, digits, strict=True)]),
                _stack(["-" if x is None else f"{x:+.1e}" for x in e]),
                f'<span class="{"ok" if t["status"] == "ok" else "no"}">{_e(t["status"])}</span>'
                f"<br>by {_e(t['method'])}",
                _e((t["release_mode"] or "-").replace("released-", "")),
                _stack([_ms(md.get(m)) for m in ("stopper", "finger-link", "fingertip")]),
                t["verified"],
                _stack([f"{w:+.4f}" for w in t["weights"]]),
                t["peak_torque_Nm"],
                f'<a href="{_e(t["export"]["csv"])}">csv</a> <a href="{_e(t["export"]["json"])}">json</a>',
                _other_cell(t.get("other")),
            ]
        )
        classes.append("good" if t["status"] == "ok" else "bad")
    return rows, classes


_STUDY_HEAD = [
    "throw",
    "target v [m/s], d_b [deg], omega [deg/s]",
    "achieved v, d_b, omega",
    "error (achieved - target)",
    "status, planner",
    "released from",
    "time in stopper, finger-link, fingertip [ms]",
    "verified",
    "weights W",
    "peak torque [N m]",
    "command (1 kHz)",
    "other planner: status, v, d_b, omega",
]


def _method_text(study: dict[str, Any]) -> str:
    names = {
        "anneal": f"the paper's simulated annealing ({study['anneal_iterations']} iterations per throw, from "
        "the nearest atlas throw)",
        "exact": "the exact solver (bounded Gauss-Newton on the release equations, beyond the paper)",
    }
    return (
        f"{names[study['method']]}, and each throw also by {names[study['other_method']]}; a throw is "
        "reported by the best of the two planners (the first one's unless it missed and the other reached "
        "the target; the column 'status, planner' says which), and the last column gives the other "
        "planner's result"
    )


def _names(items: Sequence[str]) -> str:
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def _ok_names(
    throws: list[dict[str, Any]], names: Sequence[str] | None = None
) -> tuple[list[str], list[str]]:
    sel = [t for t in throws if names is None or t["name"] in names]
    return [t["name"] for t in sel if t["status"] == "ok"], [t["name"] for t in sel if t["status"] != "ok"]


def opening_summary(R: dict[str, dict[str, Any]]) -> str:
    """The report's opening in words: what was reproduced, what was not, and why (HTML)."""
    three, two, vt = R["three-variable"], R["two-variable"], R["vertical-throws"]
    cmp = R["comparison"]
    base = next(t for t in three["throws"] if t["name"] == "base")
    done, missed = [], []
    if base["status"] == "ok":
        a = base["achieved"]
        done.append(
            f"the paper's <b>base point</b> (1.23 m/s, 195.0 deg, 868.4 deg/s) is planned to within the "
            f"tolerances ({a[0]:.4f} m/s, {a[1]:.3f} deg, {a[2]:.2f} deg/s, by {_e(base['method'])})"
        )
    else:
        missed.append("the base point (nearest throw reported)")
    ok2, miss2 = _ok_names(two["throws"])
    if ok2:
        done.append(f"throws <b>{_names(ok2)}</b> of the two-variable study (velocity and direction set)")
    if miss2:
        missed.append(f"throws {_names(miss2)} of the two-variable study")
    ok56, miss56 = _ok_names(three["throws"], ("5", "6"))
    if ok56:
        by = sorted({t["method"] for t in three["throws"] if t["name"] in ok56})
        done.append(f"the spin changes <b>{_names(ok56)}</b> (by {_names(by)}) with v and d_b held")
    okv, missv = _ok_names(vt["throws"])
    if okv:
        done.append(f"the vertical throws <b>{_names(okv)}</b> land in their boxes")
    if missv:
        missed.append(f"the vertical throws {_names(missv)}")
    rg = three.get("ranges") or {}
    pw = three.get("paper_changes") or {}
    parts = []
    for var, unit, label in (("v", "m/s", "v"), ("direction_deg", "deg", "d_b")):
        r, paper = rg.get(var), pw.get(var)
        if r and paper:
            share = 100 * r["width"] / paper
            parts.append(f"{label} {r['width']:.3g} {unit} against {paper:g} ({share:.0f} %)")
    ok14, miss14 = _ok_names(three["throws"], ("1", "2", "3", "4"))
    why = []
    if parts:
        missed.append(
            "the <b>independent-control ranges</b> are narrower than the paper's (" + "; ".join(parts) + ")"
        )
    if miss14:
        missed.append(
            f"so throws <b>{_names(miss14)}</b>, which ask for the paper's full changes, are out of reach "
            "(neither planner; the nearest throws are shown)"
        )
    if miss56:
        missed.append(f"the spin changes {_names(miss56)} (neither planner)")
    modes = [r for r in cmp["numbers"] if "release mode" in r["quantity"] and r["verdict"] == "differs"]
    for r in modes:
        name = r["quantity"].split(":")[0]
        missed.append(
            f"{_e(name)} is released from the <b>{_e(r['ours'])}</b> where the paper's was released from "
            f"the {_e(r['paper'])}"
        )
    if parts or miss14:
        why.append(
            "The paper's link length was lost and its motor, belt and losses are not listed, so we chose "
            "L = 0.165 m and a torque scale of 0.025 N m per unit weight to put the base point inside the "
            "paper's weight grid. That robot reaches the base point but its region of independent control "
            "around it is smaller than the real arm's: how wide it is depends on these unknown values "
            "(<a href='#calibration'>Calibrating the unknowns</a>: <code>pitchbot calibrate --paper</code> "
            "checks candidate robots against the paper's numbers; the ones that reach the paper's widths "
            "need more friction than rubber gives, or a disk that slides)."
        )
    if modes:
        why.append(
            "Which contact releases a throw also depends on these choices: in our model the disk leaves "
            "the fingertip the moment it gets there in almost every throw (see "
            "<a href='#fingertip'>time in each contact mode</a>)."
        )
    out = ["<div class='summary'><p><b>In short.</b></p><ul>"]
    if done:
        out.append("<li><b>Reproduced:</b> " + "; ".join(done) + ".</li>")
    if missed:
        out.append("<li><b>Not reproduced:</b> " + "; ".join(missed) + ".</li>")
    if why:
        out.append("<li><b>Why:</b> " + " ".join(why) + "</li>")
    out.append(
        "<li>Every number below is set against the paper's in the <a href='#summary'>summary table</a>; "
        "the values the paper left out and our choices are <a href='#choices'>listed</a>.</li></ul></div>"
    )
    return "".join(out)


def fingertip_text(three: dict[str, Any]) -> str:
    """What the time spent in each contact mode means for the paper's fingertip claim (HTML)."""
    tip = three.get("fingertip_phase") or {}
    rows = three["throws"]
    per = [
        f"{_e(t['name'])}: {_ms((t.get('mode_durations_s') or {}).get('fingertip'))} ms"
        for t in rows
        if (t.get("release_mode") or "").endswith("fingertip")
    ]
    text = (
        "The paper expects the fingertip contact to add range: &ldquo;the combination of throws with and "
        "without the transition is expected to realize a wider range of kinematic variables than assuming "
        "a single contact model&rdquo;. In our model the disk rolls along the link for most of a throw and, "
        "when it reaches the tip, it almost always leaves at once: the tip's normal force jumps on entry "
        "(the disk's path turns from a straight line onto a circle round the corner) and is already "
        "negative in most throws, so the throw counts as released from the fingertip after a fingertip "
        "phase of zero length."
    )
    if tip.get("n"):
        text += (
            f" Over {tip['n']} throws of the atlas released from the fingertip (drawn at random, seed "
            f"{tip['seed']}), the fingertip contact lasts {_ms(tip['median_s'])} ms at the median "
            f"({tip['n_zero']} of them under 1 &micro;s, {tip['n_over_1ms']} over 1 ms, the longest "
            f"{_ms(tip['max_s'])} ms), against a finger-link phase of "
            f"{1000 * tip['finger_link_median_s']:.0f} ms at the median."
        )
    if per:
        text += " Fingertip contact in the planned throws of Table 3: " + "; ".join(per) + "."
    text += (
        " So the release state of these throws is, to within that short phase, the state in which the "
        "disk reaches the end of the link: in our robot the fingertip phase adds almost nothing beyond "
        "leaving the link at its end, and the paper's claim cannot be confirmed here (it may hold for "
        "the real arm, whose length and motor differ from our choices). For the same reason the "
        "animation's orange (fingertip) colour does not show in the base throw."
    )
    return text


def write_html(path: Path, cfg: Any, records: dict[str, Any], manifest: dict[str, Any]) -> Path:
    """Write the report page ``path`` from the stage results (see :mod:`pitchbot.report.stages`).

    Parameters
    ----------
    path : Path
        ``report.html`` inside the working folder (file links are relative to it).
    cfg : ReportConfig
    records : dict of stage name -> StageRecord
    manifest : dict
        Version, settings, run times (written to ``report.json``).

    Returns
    -------
    Path
    """
    work = path.parent
    R = {k: r.result for k, r in records.items()}
    pg = _Page(work)
    quick = " (--quick: coarse grid, fewer iterations)" if cfg.quick else ""
    header = (
        "<h1>pitchbot: reproducing Mori, Ueda and Ogasawara's 1-DOF pitching robot</h1>"
        "<p class='meta'>&ldquo;1-DOF Dynamic Pitching Robot that Independently Controls Velocity, Angular "
        f"Velocity, and Direction of a Ball&rdquo;. Made by <b>pitchbot {_e(manifest['version'])}</b> with "
        f"<code>{_e(cfg.command)}</code>{_e(quick)}; seed {cfg.seed}; finished {_e(manifest['finished'])}; "
        f"run time {manifest['run_time_s']:.1f} s"
        + (" (resumed: some stages were reused)" if manifest.get("resumed") else "")
        + ".</p>"
    )

    # ----------------------------------------------------------------- summary
    cmp = R["comparison"]
    pg.add(opening_summary(R))
    pg.h2("summary", "Summary: the paper's numbers and ours")
    pg.p(
        "Every number the paper's text gives, set against this reproduction on the default robot. "
        "Where the paper left a value out we say what we chose (<a href='#choices'>below</a>)."
    )
    pg.table(
        ["quantity", "paper", "ours", "unit", "verdict"],
        [
            [
                _e(r["quantity"]),
                r["paper"] if isinstance(r["paper"], (int, float)) else _e(r["paper"] or "-"),
                r["ours"]
                if isinstance(r["ours"], (int, float))
                else _e(r["ours"] if r["ours"] is not None else "-"),
                _e(r["unit"]),
                _e(r["verdict"]),
            ]
            for r in cmp["numbers"]
        ],
        cmp["tables"]["numbers"],
    )

    an = R["animation"]
    rel = an.get("release") or {}
    pg.h2("animation", "The base throw, animated")
    pg.add(
        f'<figure id="animation"><img id="base-throw-animation" src="{_data_url(work / an["gif"])}" '
        f'alt="animation of the base throw" data-file="{_e(an["gif"])}"><figcaption><b>Animation.</b> '
        f"The planned base throw W = ({', '.join(f'{w:.4f}' for w in an['weights'])}): the link (dark bar) "
        "turns about the joint (black dot); the disk rolls along it, its radial line is the spin marker, "
        "its edge colour is the contact mode (grey stopper, blue finger-link, orange fingertip, green "
        f"flight); the star marks the release ({_e(rel.get('mode', '-'))}, t = {_n(rel.get('t'), 4)} s, "
        f"v = {_n(rel.get('v'), 4)} m/s, d_b = {_n(rel.get('direction_deg'), 5)} deg, omega = "
        f"{_n(rel.get('omega_deg_s'), 5)} deg/s clockwise). {an['frames']} frames at {an['fps']} fps "
        f"(the last one held {an.get('hold_s', 0):.1f} s), {an['slow_motion']:.0f}x slow motion. "
        "The orange fingertip colour hardly shows: the disk leaves the tip almost the moment it gets there "
        "(<a href='#fingertip'>time in each contact mode</a>). "
        f"<span class='meta'>(<a href=\"{_e(an['gif'])}\">GIF</a>"
        + (f', <a href="{_e(an["mp4"])}">MP4</a>, H.264' if an.get("mp4") else "")
        + ")</span></figcaption></figure>"
    )
    pg.figure(
        an["figure"],
        "The base throw as in the paper's Figs. 10-14 (a): snapshots every 25 ms, "
        "torque and contact forces against time with the contact modes shaded.",
    )

    # ----------------------------------------------------------------- derivation
    der = R["derivation"]
    pg.h2("derivation", "Contact models: symbolic derivation and Appendix A")
    pg.p(
        "Lagrange's equations of the three contact modes derived with sympy (M: inertia matrix, h: "
        "velocity terms, G: gravity terms, the disk's position, velocity and spin, the contact forces), "
        "then the three sliding modes of a finite friction coefficient mu, where the disk's own angle psi "
        "is a coordinate: their M, h, G, the slip velocity s of the disk's contact point, the friction's "
        "generalised direction ds/dq_dot and the normal force; with f_t = -mu sign(s) f_n the equations "
        "M q_ddot + h + G = (tau, 0, ...) + f_t ds/dq_dot are one linear system in q_ddot. "
        "Equations are drawn with matplotlib's mathtext (no TeX, no network); the LaTeX source of each "
        f"block is below it and in <a href='{_e(der['files']['tex'])}'>{_e(der['files']['tex'])}</a> "
        f"(plain text: <a href='{_e(der['files']['txt'])}'>{_e(der['files']['txt'])}</a>)."
    )
    for b in der["blocks"]:
        if b["figure"]:
            pg.figure(b["figure"], _e(b["title"]), alt="equations: " + b["title"])
        else:
            pg.add(
                f"<h3>{_e(b['title'])}</h3><p class='note'>mathtext could not draw this block; the LaTeX "
                "source follows.</p>"
            )
        pg.add(f"<details><summary>LaTeX source</summary><pre>{_e(b['latex'])}</pre></details>")
    apx = der["appendix_a"]
    pg.table(
        [
            "model",
            "d(q_dot^T M q_dot)/dq2",
            "non-zero (second-order nonholonomic)",
            "matches the paper's form",
        ],
        [
            [_e(a["model"]), f"<code>{_e(a['expression'])}</code>", a["nonzero"], a["matches_expected"]]
            for a in apx
        ],
        der["tables"]["appendix_a"],
        caption="Appendix A check",
    )
    n_hold = sum(c["holds"] for c in der["checks"])
    pg.table(
        ["equation", "holds", "note"],
        [
            [
                _e(c["name"]),
                f"<span class='{'ok' if c['holds'] else 'no'}'>{'yes' if c['holds'] else 'no'}</span>",
                _e(c["note"]),
            ]
            for c in der["checks"]
        ],
        der["tables"]["paper_equation_checks"],
        caption=f"The paper's printed equations against the derivation "
        f"({n_hold} of {len(der['checks'])} hold "
        "as printed; the others are typos or omissions, each with its corrected form)",
    )

    # ----------------------------------------------------------------- search
    pg.h2("search", "Global search (Figs. 7 and 20)")
    for key, fig in (("search-horizontal", "Fig. 7"), ("search-vertical", "Fig. 20")):
        s = R[key]
        info = s["info"]
        c = info["correlations"]
        rg = info["ranges"]
        pg.add(f"<h3>{fig}: {_e(s['plane'])} plane</h3>")
        pg.p(
            f"Grid <code>{_e(s['grid'])}</code>: {info['n_throws']:,} throws, "
            f"{info['n_released']:,} released "
            f"(v {rg['v'][0]:.3f} to {rg['v'][1]:.3f} m/s, d_b {_e(format_arc(*rg['direction_deg']))}, omega "
            f"{rg['omega_deg_s'][0]:.0f} to {rg['omega_deg_s'][1]:.0f} "
            f"deg/s). Pearson r: v-d_b {_n(c['v-d'], 3)}, omega-d_b {_n(c['w-d'], 3)}, v-omega "
            f"{_n(c['v-w'], 3)}. Atlas: <a href='{_e(s['atlas'])}'>{_e(s['atlas'])}</a> (Parquet; "
            "<code>pitchbot atlas info</code> reads it)."
        )
        robot = "the default robot" if s["plane"] == "horizontal" else "the vertical-plane robot"
        pg.figure(
            s["figure"],
            f"{fig}: release states of the global search ({robot}), coloured by the contact "
            "the disk left from; (b)-(d) the projections. The streaks are the grid's lines: neighbouring "
            "weight vectors 0.1 apart give neighbouring release states.",
        )
        pg.add(
            f"<p class='meta'>summary table: <a href='{_e(s['tables']['summary'])}'>"
            f"{_e(s['tables']['summary'])}</a></p>"
        )

    # ----------------------------------------------------------------- two variables
    two = R["two-variable"]
    pg.h2("two-variable", "Two variables: throws A-E (Table 2, Figs. 8, 15, 16)")
    pg.p(
        f"Velocity and direction set, spin free, planned with {_method_text(two)}. "
        "Table 2's simulation column: the "
        "paper's own numbers (simulation, experiment, error) were lost from the extracted text, so only ours "
        "are shown. Each throw's torque command is exported at 1 kHz (CSV) with its plan (JSON)."
    )
    rows, classes = _study_rows(two["throws"])
    pg.table(_STUDY_HEAD, rows, two["tables"]["table2"], classes, wide=True)
    pg.figure(
        two["figure"],
        "Fig. 8 (throws A-E in the v-d_b plane over the atlas) with Figs. 15 and 16 (disk "
        "paths of A-C, same velocity, and C-E, same direction).",
    )
    pg.add(
        "<details><summary>Per-throw figures (as the paper's Figs. 10-14: (a) simulation, (c) J against "
        "iteration, (d) torque)</summary><div class='grid'>"
    )
    for name, f in two["throw_figures"].items():
        pg.figure(f, f"throw {_e(name)}")
    pg.add("</div></details>")

    # ----------------------------------------------------------------- three variables
    three = R["three-variable"]
    pg.h2("three-variable", "Three variables: base point and throws 1-6 (Table 3, Figs. 9, 17-19)")
    ch = three["changes"]
    meth = _method_text(three)
    pg.p(
        f"Base point ({', '.join(f'{x:g}' for x in three['base'])}) m/s, deg, deg/s; throws 1-6 change one "
        f"variable by the full widths {ch['v']:g} m/s, {ch['direction_deg']:g} deg (the paper's) and "
        f"{ch['omega_deg_s']:g} deg/s (ours: the paper's was lost), holding the other two; planned with "
        f"{meth}. A throw outside tolerance is marked unreachable and shows the nearest throw found."
    )
    rows, classes = _study_rows(three["throws"])
    pg.table(_STUDY_HEAD, rows, three["tables"]["table3"], classes, wide=True)
    rg = three["ranges"]
    pg.table(
        ["variable", "+-delta", "full width", "paper's width", "unit", "next tried", "plans"],
        [
            [
                _e(k),
                r["half_width"],
                r["width"],
                r["paper_width"] if r["paper_width"] is not None else "lost",
                _e(r["unit"]),
                f"+-{r['failed_at_half_width']:.4g} fails "
                + {"both": "on both sides", "-": "on the - side", "+": "on the + side"}.get(
                    r["failed_side"], _e(r["failed_side"])
                ),
                r["n_plans"],
            ]
            for k, r in rg.items()
        ],
        three["tables"]["ranges"],
        caption="Independent-control ranges: the widest symmetric change of one variable with the other two "
        "held within tolerance (exact planner)",
    )
    pg.figure(
        three["figures"]["fig9"],
        "Fig. 9: the base point and throws 1-6 in the (v, d_b, omega) space, each throw by the better "
        "planner; squares are targets, dots planned throws that reach them, crosses the nearest throws of "
        "unreachable targets; colours say which variable a throw changes.",
    )
    pg.figure(
        three["figures"]["fig17_19"],
        "Figs. 17-19 (simulated counterparts of the paper's experiments): "
        "per variable, the base throw and the two throws that change it; disk paths and torque commands.",
    )
    pg.add("<details><summary>Per-throw figures</summary><div class='grid'>")
    for name, f in three["throw_figures"].items():
        pg.figure(f, f"throw {_e(name)}")
    pg.add("</div></details>")
    pg.add("<h3 id='fingertip'>Time in each contact mode, and the fingertip claim</h3>")
    pg.p(fingertip_text(three))

    # ----------------------------------------------------------------- friction
    fr = R.get("friction")
    if fr is not None:
        pg.h2("friction", "What friction changes")
        pg.p(
            "The paper assumes the disk never slips (anti-skid rubber; our mu = inf). With "
            "Coulomb friction (kinetic mu, static equal) the disk slides when rolling needs more "
            "than mu times the normal force (pitchbot.hybrid: finger-link-, fingertip- and "
            "stopper-sliding). The planned throws above, re-simulated unchanged at mu = "
            f"{', '.join(str(m) for m in fr['mus'])}: the change of each release value against "
            "mu = inf, when the disk starts to slide, and the energy sliding dissipates. Since "
            "the normal force falls to zero at release while the friction rolling needs does not, nearly "
            f"every throw slides in its last instant; 'early' marks sliding that starts more than "
            f"{fr['no_slip_window_ms']:g} ms before release."
        )
        frows, fclasses = [], []
        for r in fr["rows"]:
            if r["mu"] == "inf":
                continue
            frows.append(
                [
                    _e(r["throw"]), r["mu"], _e(r["status"]), r["dv"], r["ddirection_deg"],
                    r["domega_deg_s"],
                    r["before_release_ms"] if r["before_release_ms"] is not None else "never",
                    "yes" if r["slides_early"] else "no", r["slide_time_ms"], r["dissipated_mJ"],
                    r["work_mJ"],
                ]
            )  # fmt: skip
            fclasses.append("bad" if r["slides_early"] else "good")
        pg.table(
            [
                "throw", "mu", "status", "dv [m/s]", "dd_b [deg]", "domega [deg/s]",
                "slides from [ms before release]", "early", "sliding [ms]", "dissipated [mJ]", "work [mJ]",
            ],
            frows, fr["tables"]["changes"], fclasses, wide=True,
            caption="Planned throws re-simulated with friction (differences against mu = inf)",
        )  # fmt: skip
        rg = fr["ranges_no_slip"]
        pg.table(
            ["variable", "+-delta", "full width", "unit", "plans"],
            [[_e(k), r["half_width"], r["width"], _e(r["unit"]), r["n_plans"]] for k, r in rg.items()],
            fr["tables"]["ranges"],
            caption=f"Independent-control ranges at mu = {fr['ranges_mu']:g} with throws that do not slide "
            f"before their last {fr['no_slip_window_ms']:g} ms (exact planner)",
        )
        sr = fr.get("sliding_robot")
        if sr is not None:
            pg.add("<h3 id='friction-robot'>A robot that needs the friction: where sliding shows</h3>")
            pg.p(
                "On the default robot the planned throws leave the tip the instant they reach it and need "
                "a friction ratio of about 0.26, so nothing above slides early. The robot of "
                f"configs/paper-ranges.toml (L = {sr['robot']['L']:g} m, torque_gain = "
                f"{sr['robot']['torque_gain']:g} N m; its independent-control ranges come near the paper's) "
                f"throws harder: of {sr['n']} random throws (seed {sr['seed']}, the paper's weight ranges) "
                "the one nearest the base point needs a friction ratio of "
                f"{sr['base_peak_friction_ratio']:.2f} to roll. Below: that throw, and the whole sample, "
                "re-simulated at each mu."
            )
            pg.table(
                [
                    "mu", "status", "v [m/s]", "d_b [deg]", "omega [deg/s]", "dv", "dd_b", "domega",
                    "slides from [ms before release]", "sliding [ms]", "dissipated [mJ]", "work [mJ]",
                ],
                [
                    [
                        r["mu"], _e(r["status"]), r["v"], r["direction_deg"], r["omega_deg_s"], r["dv"],
                        r["ddirection_deg"], r["domega_deg_s"],
                        r["before_release_ms"] if r["before_release_ms"] is not None else "never",
                        r["slide_time_ms"], r["dissipated_mJ"], r["work_mJ"],
                    ]
                    for r in sr["base_rows"]
                ],
                fr["tables"]["sliding_base"], wide=True,
                caption="The sampled throw nearest the base point on the paper-ranges robot, against mu",
            )  # fmt: skip
            pg.table(
                [
                    "mu", "throws", "released", "slide early", "status changed", "median |dv| [m/s]",
                    "max |dv|", "median |dd_b| [deg]", "max |dd_b|", "median |domega| [deg/s]",
                    "max |domega|", "median dissipated [% of work]",
                ],
                [
                    [
                        r["mu"], r["n"], r["released"], r["slide_early"], r["status_changed"], r["median_dv"],
                        r["max_dv"], r["median_ddirection_deg"], r["max_ddirection_deg"],
                        r["median_domega_deg_s"], r["max_domega_deg_s"], r["median_dissipated_pct"],
                    ]
                    for r in sr["stats"]
                ],
                fr["tables"]["sliding_sample"], wide=True,
                caption="Random throws on the paper-ranges robot: what each mu changes against mu = inf",
            )  # fmt: skip

    # ----------------------------------------------------------------- calibration
    cal = R.get("calibration")
    if cal is not None:
        pg.h2("calibration", "Calibrating the unknowns")
        run = cal["run"]
        mu = run["mu"]
        best = cal["best_values"]
        mine = cal["report_robot_row"]
        pg.p(
            "The paper lost the link length L and gives neither the inertias nor the torque scale "
            "(torque_gain). <code>pitchbot calibrate --paper</code> checks candidate robots against what the "
            "paper does publish and says which targets each meets (not one blended score), simulating "
            f"sliding contact at mu = {_e(mu)} so that every throw counted is possible with that friction"
            + ("" if run["allow_slip"] else ", and rejecting throws that slide early")
            + ". The table comes from a stored run shipped with pitchbot (<code>"
            + _e(run["command"] or "")
            + f"</code>, {_e(run['date'] or '')}, {_e(run['seconds'] and round(run['seconds']))} s at load "
            f"{_e(run['load'] or '-')}); this report does not re-run it. "
            + (
                f"The best candidate (most targets met, then widths closest to the paper's) is "
                f"{_e(', '.join(f'{k} = {v:g}' for k, v in best.items()))}. "
                if best
                else ""
            )
            + (
                f"This report's robot is row {mine + 1}."
                if mine is not None
                else "This report's robot is not among the candidates."
            )
        )
        pg.add(
            "<ul>" + "".join(f"<li><b>{_e(k)}</b>: {_e(v)}</li>" for k, v in cal["targets"].items()) + "</ul>"
        )
        classes = ["good" if i == cal["best"] else "" for i in range(len(cal["rows"]))]
        pg.table(cal["header"], [[_e(x) for x in r] for r in cal["rows"]], cal["table"], classes, wide=True,
                 caption="Candidates against the paper's targets (widths: full widths in m/s and deg; "
                 "peak |ft|/fn: the largest friction ratio the planned throws need)")  # fmt: skip
        pg.figure(cal["figure"], "Candidates: independent-control widths against the paper's, and the "
                  "targets each meets")  # fmt: skip
    # ----------------------------------------------------------------- beyond the paper
    bp = R.get("beyond")
    if bp is not None:
        pg.h2("beyond", "Beyond the paper: richer torque families")
        pg.p(
            "The paper asks whether another torque generation would widen the independent-control range. "
            f"Here every command is held to the peak torque of the paper-family base throw "
            f"({bp['tau_max_Nm']:.5f} N m, a constraint of the planner) and each variable is walked from the "
            "base point by continuation (pitchbot.reach: warm starts, step control, retries from other seeds "
            "at the first failure), once at mu = inf and once at mu = 1 with throws that do not slide. "
            "Every end throw is re-simulated by the scipy reference."
        )
        if bp["reach"]:
            hdr = ["family", "mu", "no slip", "base peak [N m]"]
            for v in bp["variables"]:
                hdr += [f"{v} minus", f"{v} plus", f"{v} full"]
            hdr += ["reference ok"]
            brows = []
            for r in bp["reach"]:
                row = [_e(r["family"]), r["mu"], "yes" if r["no_slip"] else "no", r["base_peak_Nm"]]
                for v in bp["variables"]:
                    row += [r[f"{v}_minus"], r[f"{v}_plus"], r[f"{v}_full"]]
                brows.append(row + ["yes" if r["reference_ok"] else "NO"])
            pg.table(hdr, brows, bp["tables"]["reach"], wide=True,
                     caption="Continuation reach (m/s, deg) at the same peak torque, by family")  # fmt: skip
            pg.figure({"png": bp["tables"]["figure"]}, "Full widths by family (mu = inf)")
            pg.table(
                ["family", "throws", "occupied cells", "volume [m/s deg deg/s]"],
                [[_e(v["label"]), v["n_points"], v["n_cells"], v["volume"]]
                 for v in bp["reachable_sets"]],
                caption="Reachable sets within the peak-torque limit (dense search plus the end throws; "
                "cells 0.01 m/s x 0.25 deg x 5 deg/s)",
            )
            pg.figure({"png": bp["tables"]["slices"]},
                      "Slices of the reachable sets through the base point (Fig. 7 (b)-(d)), boundaries "
                      "drawn")
        else:
            pg.p(
                "The reach walks (tens of minutes on two cores) are left out of this run: "
                "<code>pitchbot reproduce --beyond-reach</code> adds them, and "
                "<code>scripts/beyond_paper.py</code> runs them on their own. Measured on the default "
                "robot at the paper base throw's peak torque (mu = inf): the paper's 4 RBFs reach full "
                "widths of 0.046 m/s and 1.75 deg, 4 RBFs with free centres 0.071 m/s and 3.64 deg, 8 RBFs "
                "0.069 m/s and 3.34 deg (0.063 m/s and 3.04 deg "
                "at mu = 1 without sliding), a 6-coefficient spline 0.046 m/s and 2.33 deg (the paper: "
                "0.26 m/s and 9.8 deg)."
            )
        pg.table(
            ["throw", "target v", "target d_b", "target omega", "v", "d_b", "omega", "status", "peak [N m]"],
            [[_e(t["throw"]), t["target_v"], t["target_direction_deg"], t["target_omega_deg_s"], t["v"],
              t["direction_deg"], t["omega_deg_s"], _e(t["status"]), t["peak_torque_Nm"]]
             for t in bp["throws"]],
            bp["tables"]["throws"],
            caption=f"The paper's base point and throws 1-6 with the {_e(bp['best'])} family at the same "
            "peak torque",
        )  # fmt: skip
        ex = bp.get("extremes")
        if ex and ex.get("rows"):
            pg.p(
                "Extreme search (pitchbot.extremes) asks the question directly: for each variable and side "
                "it maximises (minimises) the variable over the family's parameters with the other two held "
                "at the base point within the planner tolerance and the peak torque within the same limit, "
                f"a constrained NLP solved by SLSQP from {ex['options']['n_starts']} seeded starts per side "
                "(atlas throws projected into the family, random ones), gradients by batched finite "
                "differences on the engine. Every end throw is re-simulated by the scipy reference. It is "
                "not limited to the branch continuation walks on, so its widths are at least as large."
            )
            vs = bp["variables"]
            hdr = ["family", "tau_max [N m]", "mu", "no slip"]
            for v in vs:
                hdr += [f"{v} continuation", f"{v} minus", f"{v} plus", f"{v} extreme"]
            hdr += ["reference ok"]
            erows = []
            for r in ex["rows"]:
                row = [_e(r["family"]), r["tau_max_Nm"], r["mu"], "yes" if r["no_slip"] else "no"]
                for v in vs:
                    c = r[f"{v}_continuation"]
                    row += ["-" if c is None else c, r[f"{v}_minus"], r[f"{v}_plus"], r[f"{v}_extreme"]]
                erows.append(row + ["yes" if r["reference_ok"] else "NO"])
            pg.table(hdr, erows, bp["tables"]["extremes"], wide=True,
                     caption="Full widths (m/s, deg) by continuation (where the reach walks ran) and by "
                     "extreme search, at the same peak torque")  # fmt: skip
            pg.figure({"png": bp["tables"]["extremes_figure"]},
                      "Full widths by extreme search (bars: minus below plus), continuation marked, the "
                      "paper's changes dashed")  # fmt: skip
            if ex.get("reachable_sets"):
                pg.table(
                    ["family", "throws", "occupied cells", "volume [m/s deg deg/s]"],
                    [[_e(v["label"]), v["n_points"], v["n_cells"], v["volume"]]
                     for v in ex["reachable_sets"]],
                    caption="Reachable sets within the peak-torque limit: the paper family's atlas and a "
                    "dense sample of the best richer family, each with the constrained throws of its "
                    "extreme search (cells 0.01 m/s x 0.25 deg x 5 deg/s)",
                )  # fmt: skip
                pg.figure({"png": bp["tables"]["extremes_slices"]},
                          "Slices through the base point (Fig. 7 (b)-(d)), boundaries (convex hulls) "
                          "drawn")  # fmt: skip
            if ex.get("energy"):
                pg.p(
                    "Why not further: with the direction and spin held the release geometry is nearly fixed. "
                    "In the horizontal plane without sliding the motor's work W equals the kinetic energy "
                    "at release and W <= tau_max S (S the angle swept before release), so "
                    "v <= sqrt((2 tau_max S - I2 omega^2) / (m2 + c)), c the link's effective mass at that "
                    "geometry (its kinetic energy is c v^2 / 2)."
                )
                pg.table(
                    ["family", "mu", "end", "v [m/s]", "v bound [m/s]", "work [J]", "tau_max S [J]",
                     "W / (tau_max S)", "S [rad]", "c [kg]"],
                    [[_e(e["family"]), e["mu"], _e(e["side"]), e["v"], e["v_bound"], e["work_J"],
                      e["bound_J"], e["work_fraction"], e["swept_rad"], e["effective_mass_kg"]]
                     for e in ex["energy"]],
                    caption="Energy accounting of the v end throws against the peak-torque bound",
                )  # fmt: skip

    # ----------------------------------------------------------------- vertical
    vt = R["vertical-throws"]
    pg.h2("vertical", "Vertical plane: throws V1 and V2 into a box (Figs. 22-23)")
    o = vt["options"]
    pg.p(
        "The goal planner (pitchbot.goal) screens the vertical atlas for flights that come down into the "
        f"box, then refines {o['n_seeds']} seeds ({o['anneal_iterations']} annealing steps each and least "
        f"squares on the landing error, seed {o['seed']}) and picks the {o['pick']} throw that enters; every "
        "pick is checked again with the reference simulator and a numerical flight."
    )
    vrows, vclasses = [], []
    for t in vt["throws"]:
        r = t["release"] or {}
        land = t.get("landing") or {}
        m = land.get("margins") or {}
        vrows.append(
            [
                _e(t["name"]),
                f"({t['goal']['x']:g}, {t['goal']['y']:g})",
                f'<span class="{"ok" if t["status"] == "ok" else "no"}">{_e(t["status"])}</span>',
                _stack([_n(r.get("v")), _n(r.get("direction_deg")), _n(r.get("omega_deg_s"))]),
                _stack([_n(r.get("t"), 4), _n(land.get("t_flight"), 4)]),
                _stack([_ms(m.get("left")), _ms(m.get("right"))]),
                t["n_solutions"],
                _stack([f"{w:+.4f}" for w in (t["weights"] or [])]),
                " ".join(f'<a href="{_e(v)}">{_e(k)}</a>' for k, v in t["export"].items()) or "-",
            ]
        )
        vclasses.append("good" if t["status"] == "ok" else "bad")
    pg.table(
        [
            "throw",
            "box opening (x, y) [m]",
            "status",
            "release v [m/s], d_b [deg], omega [deg/s]",
            "release time, flight time [s]",
            "rim margin left, right [mm]",
            "solutions",
            "weights W",
            "command (1 kHz)",
        ],
        vrows,
        vt["tables"]["throws"],
        vclasses,
        wide=True,
    )
    for t in vt["throws"]:
        pg.figure(
            vt["figures"][t["name"]], f"Fig. {t['figure_number']}: throw {_e(t['name'])}: {_e(t['message'])}"
        )
    pg.table(
        ["rim level y [m]", "throws coming down through it", "x min [m]", "x max [m]"],
        [[r["y"], r["n"], r["x_min"], r["x_max"]] for r in vt["region"]],
        vt["tables"]["region"],
        caption="Reachable region of the vertical robot (valid throws of the atlas, outside the swing)",
    )

    # ----------------------------------------------------------------- parameters and choices
    pg.h2("choices", "What the paper left out, and what we chose")
    pg.table(
        ["what", "paper", "our choice"],
        [[_e(r["what"]), _e(r["paper"]), _e(r["ours"])] for r in cmp["choices"]],
        cmp["tables"]["choices"],
    )
    pg.table(
        ["name", "unit", "horizontal", "vertical", "in the paper", "source"],
        [
            [
                _e(r["name"]),
                _e(r["unit"]),
                _pv(r["horizontal"]),
                _pv(r["vertical"]),
                r["in_paper"],
                _e(r["source"]),
            ]
            for r in cmp["parameters"]
        ],
        cmp["tables"]["parameters"],
        caption="Robot parameters (SI units)",
    )

    # ----------------------------------------------------------------- how it was made
    pg.h2("made", "How this report was made")
    env = manifest["environment"]
    pg.p(
        f"pitchbot {_e(manifest['version'])}; command <code>{_e(cfg.command)}</code>; seed {cfg.seed} (the "
        "annealing of throw i uses seed + i; the vertical planner and the subset of points drawn in Fig. 7 "
        "use "
        f"the seed); settings digest <code>{_e(manifest['digest'])}</code>. "
        f"Python {_e(env['python'])}, numpy "
        f"{_e(env['numpy'])}, scipy {_e(env['scipy'])}, numba {_e(env['numba'])}, matplotlib "
        f"{_e(env['matplotlib'])}, {_e(env['cpus'])} CPUs, {_e(env['platform'])}. Started "
        f"{_e(manifest['started'])}, finished {_e(manifest['finished'])}."
    )
    pg.p(
        "Running the same command again with the same seed gives the same numbers: every number of this page "
        "is in <a href='numbers.json'>numbers.json</a>, which holds no run times or dates; "
        "<a href='report.json'>report.json</a> adds them. The parameters in force are in "
        "<a href='params/horizontal.toml'>params/horizontal.toml</a> and "
        "<a href='params/vertical.toml'>params/vertical.toml</a> (valid <code>--config</code> files)."
    )
    if manifest.get("sources"):
        pg.p("Parameter sources given: " + _e(manifest["sources"]))
    titles = {k: r.title for k, r in records.items()}
    pg.table(
        ["stage", "run time [s]", "this run"],
        [
            [_e(titles[k]), round(float(t), 2), "reused" if manifest["stage_reused"][k] else "ran"]
            for k, t in manifest["stage_time_s"].items()
        ],
        caption=f"Stage run times "
        f"(total this run {manifest['run_time_s']:.1f} s; timings on a shared machine are "
        "noisy)",
    )
    return _write(path, pg.render("pitchbot reproduce: report", header))


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path
