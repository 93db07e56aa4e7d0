"""``pitchbot calibrate --paper``: candidate robots against the paper's published numbers.

The paper lost its link length and gives neither the inertias nor the torque scale.  What it
does publish are results; this module turns them into *targets* and checks each candidate robot
(a grid over the chosen unknowns, e.g. ``L``, ``torque_gain``, ``I1``) against every one of them,
simulated with sliding contact at the friction coefficient ``mu`` (so that what is found is
physically possible with that friction), and reports which targets each candidate meets: a table,
not one blended score.

Targets (:data:`TARGETS`):

========  ==================================================================================
base      the base point (1.23 m/s, 195.0 deg, 868.4 deg/s) is planned within tolerance
          (1e-4 m/s, 0.01 deg, 0.1 deg/s) and a fresh simulation confirms it
v width   the velocity can be changed around the base point, the other two held, over a full
          width of at least the paper's 0.26 m/s (throws 1-2)
d width   the same for the direction, at least the paper's 9.8 deg (throws 3-4)
A-D tip   two-variable throws A-D (spin free; :data:`pitchbot.studies.TWO_VARIABLE_THROWS`:
          the paper's Table 2 values were lost) are planned and released from the fingertip
E link    throw E: C's direction (195.0 deg), speed free, planned from the finger-link seeds,
          released from the finger-link, slower than D (1.0 m/s)
v-omega   v and omega strongly correlated over the paper's grid: Pearson r >= 0.9 over the clean
          releases of the robot's atlas (the paper's word "strongly"; 0.9 is our threshold)
========  ==================================================================================

The widths are only measured when the base point is reachable; a candidate that misses the base
point meets no width target.  The friction column gives the largest ``|f_t| / f_n`` that the
planned throws need (while sliding this is ``mu``), and whether any of them slides early.

The *best* candidate is the one that meets the most targets; ties go to the smaller ``miss``
= sqrt(ln(w_v / 0.26)^2 + ln(w_d / 9.8)^2) (closest widths to the paper's on a log scale).  This is
only an order for ``--out``: the table shows every target of every candidate.

Cost: each candidate builds (or loads from the cache, :func:`pitchbot.plan.cache.cached_atlas`)
its paper-grid atlas at its ``mu`` (101,871 throws), plans the base point, measures two ranges
by bisection (:func:`pitchbot.studies.independent_ranges`) and plans A-E.  The default grid
(:data:`DEFAULT_GRID`) is sized to finish in under 10 minutes on two cores with a cold cache
(``benchmarks/calibration.py --paper`` prints the time).

The command (``src/pitchbot/cli/calibrate.py``) calls :func:`add_arguments` with an argument group
and :func:`run` with the parsed arguments.  :func:`run` reads the robot options (``--robot``,
``--config``, ``--set``, ``--mu``, ``--mu-static``) through
:func:`pitchbot.cli.common.robot_from_args` and ``--json``, ``--out``, ``--plot`` when the
command defines them; :func:`add_arguments` adds those of them the parser does not have yet.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from pitchbot.params import CANONICAL_NAMES, PARAM_RANGES, ParameterError, RobotParams
from pitchbot.validate import Range, evaluate

__all__ = [
    "DEFAULT_GRID",
    "QUICK_GRID",
    "TARGETS",
    "CandidateResult",
    "PaperCalibration",
    "TargetResult",
    "add_arguments",
    "calibrate_paper",
    "candidate_grid",
    "evaluate_candidate",
    "parse_vary",
    "run",
    "stored_run",
]

PLANE = "horizontal"

#: Target name -> what it asks (the table's legend).
TARGETS: dict[str, str] = {
    "base": "base point 1.23 m/s, 195.0 deg, 868.4 deg/s planned and verified",
    "v_width": "velocity changed by >= 0.26 m/s (full width), direction and spin held",
    "d_width": "direction changed by >= 9.8 deg (full width), velocity and spin held",
    "A-D_tip": "throws A-D planned, all released from the fingertip",
    "E_link": "throw E: 195.0 deg (as C, D) released from the finger-link, slower than D (1.0 m/s)",
    "v_omega": "v and omega strongly correlated over the paper's grid: r >= 0.9",
}
CORRELATION_MIN = 0.9
"""Pearson r of v and omega over the atlas's clean releases that counts as "strongly correlated"."""

#: The unknowns one may vary: numeric robot parameters, plus ``I1_scale`` (I1 as a multiple of
#: the uniform bar m1 (L^2 + d^2) / 12 of each candidate's own L).
VARIABLE_NAMES: tuple[str, ...] = (
    "L", "torque_gain", "I1", "I1_scale", "I2", "m1", "m2", "d", "r_g1", "r", "l0", "theta0",
    *(n for n in ("joint_damping", "joint_friction") if n in CANONICAL_NAMES),
)  # fmt: skip
I1_SCALE = Range(0.01, 100.0, "x the uniform bar")
MAX_CANDIDATES = 400

#: Default grid: link lengths around today's default, gains from today's default (0.025 N m) to the
#: strong torques that widen the ranges (I1 the uniform bar of each L; vary I1_scale to add inertia).
DEFAULT_GRID: dict[str, tuple[float, ...]] = {
    "L": (0.155, 0.16, 0.165),
    "torque_gain": (0.025, 0.05, 0.08, 0.10),
}
#: ``--quick``: the default robot and the closest-to-the-paper robot only.
QUICK_GRID: dict[str, tuple[float, ...]] = {"L": (0.155, 0.165), "torque_gain": (0.025, 0.08)}
DEFAULT_MU = 1.5
"""Friction used when neither ``--mu`` nor the robot sets a finite one: anti-skid rubber at most."""

#: Bisection resolution of the widths (full --paper run, and --quick).
RESOLUTION = {"v": 0.002, "direction_deg": 0.05}
QUICK_RESOLUTION = {"v": 0.008, "direction_deg": 0.2}


# ----------------------------------------------------------------------------- candidates
def parse_vary(items: Sequence[str]) -> dict[str, tuple[float, ...]]:
    """``["L=0.155,0.165", "torque_gain=0.025:0.08:3"]`` -> {name: values}.

    A value list is comma-separated numbers (expressions such as 1/40 work) or ``LO:HI:N``
    (N evenly spaced values from LO to HI, N from 1 to 50).

    Raises
    ------
    ParameterError
        Unknown name, bad value, a name given twice.
    """
    out: dict[str, tuple[float, ...]] = {}
    allowed_names = ", ".join(VARIABLE_NAMES)
    for item in items:
        name, sep, text = str(item).partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParameterError(f"--vary {item!r} is not NAME=VALUES; allowed names: {allowed_names}")
        if name not in VARIABLE_NAMES:
            raise ParameterError(f"--vary name {name!r} is not allowed; allowed: {allowed_names}")
        if name in out:
            raise ParameterError(f"--vary {name} given twice; allowed: each name once")
        rng = I1_SCALE if name == "I1_scale" else PARAM_RANGES.get(name)
        allowed = rng.text if rng is not None else "a finite number"
        parts = text.split(":")
        if len(parts) == 3:
            lo = evaluate(parts[0], f"--vary {name} start", allowed=allowed)
            hi = evaluate(parts[1], f"--vary {name} end", allowed=allowed)
            n = evaluate(parts[2], f"--vary {name} count", allowed="an integer from 1 to 50")
            if not (n == int(n) and 1 <= n <= 50):
                raise ParameterError(
                    f"--vary {name} count {parts[2]!r} is not allowed; allowed: an integer from 1 to 50"
                )
            n = int(n)
            values = [lo + (hi - lo) * i / (n - 1) for i in range(n)] if n > 1 else [lo]
        else:
            values = [
                evaluate(x, f"--vary {name} value", allowed=allowed) for x in text.split(",") if x.strip()
            ]
        if not values:
            raise ParameterError(
                f"--vary {name} has no values; allowed: numbers, comma-separated, or LO:HI:N"
            )
        if rng is not None:
            values = [rng.check(f"--vary {name} value", x) for x in values]
        out[name] = tuple(dict.fromkeys(float(x) for x in values))
    return out


def candidate_grid(
    base: RobotParams, grid: dict[str, Sequence[float]]
) -> list[tuple[dict[str, float], RobotParams]]:
    """Every combination of ``grid`` applied to ``base``: (values, robot), last name fastest.

    ``I1_scale`` sets I1 to that multiple of the uniform bar of the candidate's own L; without
    ``I1`` or ``I1_scale`` in the grid, I1 stays as in ``base`` (derived from L if unset there).

    Raises
    ------
    ParameterError
        A combination that is not a valid robot (e.g. l0 >= L), or more than
        :data:`MAX_CANDIDATES` candidates.
    """
    import itertools

    names = list(grid)
    n = math.prod(len(grid[k]) for k in names) if names else 1
    if n > MAX_CANDIDATES:
        raise ParameterError(
            f"--vary gives {n} candidates; allowed: at most {MAX_CANDIDATES} (each costs an atlas and "
            "about a minute)"
        )
    out = []
    for combo in itertools.product(*(grid[k] for k in names)):
        values = dict(zip(names, combo, strict=True))
        changes = {k: v for k, v in values.items() if k != "I1_scale"}
        try:
            p = base.replace(**changes)
            if "I1_scale" in values:
                p = p.replace(I1=None)
                p = p.replace(I1=values["I1_scale"] * p.I1_value)
        except ParameterError as exc:
            shown = ", ".join(f"{k} = {v:g}" for k, v in values.items())
            raise ParameterError(f"candidate {shown}: {exc}") from None
        out.append((values, p))
    return out


# ----------------------------------------------------------------------------- results
@dataclass
class TargetResult:
    """One target of one candidate: met or not, the value measured and a short note."""

    met: bool
    value: Any = None
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"met": self.met, "value": _json(self.value), "note": self.note}


@dataclass
class CandidateResult:
    """What was measured for one candidate robot.

    Attributes
    ----------
    values : dict
        The varied unknowns (SI units; ``I1_scale`` a multiple of the uniform bar).
    params : RobotParams
    targets : dict of target name -> TargetResult
    widths : dict, full widths of v (m/s) and direction (deg) (NaN: not measured)
    peak_friction_ratio : float, largest ``|f_t| / f_n`` over the planned throws
    slides : bool, a planned throw slid earlier than 1 ms before release
    seconds : float, wall time of this candidate
    atlas_built : bool
    """

    values: dict[str, float]
    params: RobotParams
    targets: dict[str, TargetResult] = field(default_factory=dict)
    widths: dict[str, float] = field(default_factory=dict)
    peak_friction_ratio: float = math.nan
    slides: bool = False
    seconds: float = math.nan
    atlas_built: bool = False

    @property
    def n_met(self) -> int:
        """Number of targets met."""
        return sum(t.met for t in self.targets.values())

    @property
    def miss(self) -> float:
        """sqrt(ln(w_v / 0.26)^2 + ln(w_d / 9.8)^2); inf when a width is 0 or not measured."""
        from pitchbot.studies import PAPER_CHANGES

        s = 0.0
        for var, paper in PAPER_CHANGES.items():
            w = self.widths.get(var, math.nan)
            if not (math.isfinite(w) and w > 0):
                return math.inf
            s += math.log(w / paper) ** 2
        return math.sqrt(s)

    def to_dict(self) -> dict[str, Any]:
        p = self.params
        return {
            "values": dict(self.values),
            "robot": {
                "L": p.L,
                "torque_gain": p.torque_gain,
                "I1": p.I1_value,
                "I2": p.I2_value,
                "mu": _json(p.mu),
                "mu_static": _json(p.mu_static_value),
            },
            "targets": {k: t.to_dict() for k, t in self.targets.items()},
            "n_met": self.n_met,
            "widths": {k: _json(v) for k, v in self.widths.items()},
            "miss": _json(self.miss),
            "peak_friction_ratio": _json(self.peak_friction_ratio),
            "slides": self.slides,
            "seconds": self.seconds,
            "atlas_built": self.atlas_built,
        }


@dataclass
class PaperCalibration:
    """Result of :func:`calibrate_paper`: every candidate and the best one.

    Attributes
    ----------
    candidates : list of CandidateResult, in grid order
    mu : float, the friction simulated
    allow_slip : bool, sliding throws accepted (False: ``--no-slip``)
    seconds : float, wall time
    """

    candidates: list[CandidateResult]
    mu: float
    allow_slip: bool
    seconds: float = math.nan

    @property
    def best(self) -> CandidateResult | None:
        """Most targets met, ties to the smaller :attr:`CandidateResult.miss`, then grid order."""
        if not self.candidates:
            return None
        return min(self.candidates, key=lambda c: (-c.n_met, c.miss))

    def table(self) -> str:
        """The candidates table: the varied values, every target (yes/NO with its value), friction."""
        return format_table(self.to_dict())

    def to_dict(self) -> dict[str, Any]:
        from pitchbot.params import params_to_toml

        best = self.best
        return {
            "calibration": "paper",
            "plane": PLANE,
            "mu": _json(self.mu),
            "allow_slip": self.allow_slip,
            "targets": dict(TARGETS),
            "candidates": [c.to_dict() for c in self.candidates],
            "best": None if best is None else self.candidates.index(best),
            "config": None if best is None else params_to_toml(best.params, PLANE),
            "seconds": self.seconds,
        }

    def plot(self, path: Any = None) -> Any:
        """The candidates' widths against the paper's (left) and which targets each meets (right).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from pitchbot.plots import shown

        return shown(calibration_figure(self.to_dict()), path)


def _json(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


# ----------------------------------------------------------------------------- evaluation
def _mode(result: Any) -> str:
    if result is None or result.throw is None:
        return "-"
    return result.throw.status.label.replace("released-", "")


def evaluate_candidate(
    params: RobotParams,
    values: dict[str, float] | None = None,
    allow_slip: bool = True,
    resolution: dict[str, float] | None = None,
    progress: Callable[[str], None] | None = None,
) -> CandidateResult:
    """Check one robot against every target of :data:`TARGETS` (horizontal plane).

    Parameters
    ----------
    params : RobotParams
        The candidate, with the friction ``mu`` to simulate.
    values : dict, optional
        The varied unknowns, recorded in the result.
    allow_slip : bool
        Accept throws that slide before the last 1 ms before release (False: the paper's
        no-slip assumption must hold for every planned throw).
    resolution : dict, optional
        Bisection resolution of the widths: ``v`` m/s, ``direction_deg`` deg (default
        :data:`RESOLUTION`).
    progress : callable(what), optional
        Called with the step under way.

    Returns
    -------
    CandidateResult
    """
    import numpy as np

    from pitchbot.hybrid import Status
    from pitchbot.plan import Target, plan, seeds_from_atlas
    from pitchbot.plan.cache import cached_atlas
    from pitchbot.studies import BASE_POINT, PAPER_CHANGES, TWO_VARIABLE_THROWS, independent_ranges, recheck

    tell = progress or (lambda _w: None)
    t0 = time.perf_counter()
    out = CandidateResult(values=dict(values or {}), params=params)
    tell("atlas")
    atlas, _, out.atlas_built = cached_atlas(params, PLANE, progress=False)
    seeds = seeds_from_atlas(atlas, allow_slip=allow_slip)
    planned = []

    def plan_one(target: Any, pool: Any) -> Any:
        r = plan(target, pool, "exact", params, PLANE, allow_slip=allow_slip)
        planned.append(r)
        return r, bool(r.ok and recheck(r))

    # v-omega correlation over the clean releases of the grid
    clean = np.asarray(atlas.clean) & np.isfinite(atlas.v) & np.isfinite(atlas.omega_deg_s)
    if not allow_slip:
        clean &= ~np.asarray(atlas.slip, dtype=bool)
    if clean.sum() >= 3 and np.std(atlas.v[clean]) > 0 and np.std(atlas.omega_deg_s[clean]) > 0:
        rv = float(np.corrcoef(atlas.v[clean], atlas.omega_deg_s[clean])[0, 1])
    else:
        rv = math.nan
    out.targets["v_omega"] = TargetResult(
        bool(rv >= CORRELATION_MIN), rv, f"r = {rv:.3f} over {int(clean.sum())} clean releases"
    )
    if len(seeds) == 0:
        for name in ("base", "v_width", "d_width", "A-D_tip", "E_link"):
            out.targets[name] = TargetResult(False, None, "no usable release in the atlas")
        out.targets = {k: out.targets[k] for k in TARGETS}
        out.seconds = time.perf_counter() - t0
        return out

    tell("base point")
    r, ok = plan_one(Target(*BASE_POINT), seeds)
    errs = [float(e) for e in r.errors]
    out.targets["base"] = TargetResult(
        ok, errs, f"{_mode(r)}; errors {errs[0]:+.1e} m/s {errs[1]:+.1e} deg {errs[2]:+.2f} deg/s"
        if all(map(math.isfinite, errs)) else "no throw",
    )  # fmt: skip
    out.widths = {"v": math.nan, "direction_deg": math.nan}
    if ok:
        res = dict(RESOLUTION, **(resolution or {}))
        for name, var in (("v_width", "v"), ("d_width", "direction_deg")):
            tell(f"range of {var}")
            rr = independent_ranges(
                seeds, params, PLANE, BASE_POINT, variables=(var,), resolution={var: res[var]},
                allow_slip=allow_slip,
            )[var]  # fmt: skip
            planned.extend(x for x in (rr.low, rr.high) if x is not None)
            out.widths[var] = rr.width
            paper = PAPER_CHANGES[var]
            unit = "m/s" if var == "v" else "deg"
            out.targets[name] = TargetResult(
                rr.width >= paper - 1e-12, rr.width,
                f"{rr.width:.3g} {unit} ({rr.width / paper:.0%} of the paper's {paper:g}); "
                f"stopped by {rr.failed_side or '-'}",
            )  # fmt: skip
    else:
        for name in ("v_width", "d_width"):
            out.targets[name] = TargetResult(False, None, "not measured: the base point is not reachable")

    tell("throws A-E")
    modes = {}
    oks = {}
    for name in ("A", "B", "C", "D"):
        v, d = TWO_VARIABLE_THROWS[name]
        r, ok = plan_one(Target(v, d, None), seeds)
        modes[name], oks[name] = _mode(r), ok
    ad = ["A", "B", "C", "D"]
    ad_ok = all(oks[k] and modes[k] == "fingertip" for k in ad)
    out.targets["A-D_tip"] = TargetResult(
        ad_ok, {k: modes[k] if oks[k] else f"{modes[k]} (missed)" for k in ad},
        " ".join(f"{k}:{modes[k][:3] if oks[k] else 'miss'}" for k in ad),
    )  # fmt: skip
    # E: C's direction from the finger-link, slower than D (the speed is free: Table 2's was lost)
    d_e = TWO_VARIABLE_THROWS["C"][1]
    v_d = TWO_VARIABLE_THROWS["D"][0]
    link = seeds.only_status(Status.RELEASED_FINGER_LINK)
    if len(link) == 0:
        out.targets["E_link"] = TargetResult(False, None, "no finger-link release in the atlas")
    else:
        r, ok = plan_one(Target(None, d_e, None), link)
        v_e = float(r.achieved[0]) if r.throw is not None and r.throw.release is not None else math.nan
        met = bool(ok and _mode(r) == "finger-link" and v_e < v_d)
        d_got = float(r.achieved[1]) if math.isfinite(v_e) else math.nan
        note = f"{_mode(r)} {v_e:.3f} m/s at {d_got:.2f} deg" if math.isfinite(v_e) else "no release"
        out.targets["E_link"] = TargetResult(met, None if not math.isfinite(v_e) else v_e, note)
    ratios = [r.throw.peak_friction_ratio for r in planned if r.throw is not None and r.ok]
    ratios = [x for x in ratios if math.isfinite(x)]
    out.peak_friction_ratio = max(ratios) if ratios else math.nan
    out.slides = any(bool(r.throw.slip) for r in planned if r.throw is not None and r.ok)
    out.targets = {k: out.targets[k] for k in TARGETS}
    out.seconds = time.perf_counter() - t0
    return out


def calibrate_paper(
    base: RobotParams,
    grid: dict[str, Sequence[float]] | None = None,
    allow_slip: bool = True,
    resolution: dict[str, float] | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> PaperCalibration:
    """Check every candidate of ``grid`` (over ``base``, at ``base.mu``) against :data:`TARGETS`.

    Parameters
    ----------
    base : RobotParams
        The robot the unknowns are varied on; its ``mu`` (and ``mu_static``) is simulated.
    grid : dict name -> values, optional
        Default :data:`DEFAULT_GRID`; see :func:`parse_vary` and :func:`candidate_grid`.
    allow_slip, resolution : as in :func:`evaluate_candidate`
    progress : callable(done, total, what), optional

    Returns
    -------
    PaperCalibration
    """
    cands = candidate_grid(base, DEFAULT_GRID if grid is None else grid)
    tell = progress or (lambda _d, _n, _w: None)
    t0 = time.perf_counter()
    results = []
    for i, (values, p) in enumerate(cands):
        label = ", ".join(f"{k} {v:g}" for k, v in values.items())
        tell(i, len(cands), label)
        results.append(
            evaluate_candidate(
                p,
                values,
                allow_slip,
                resolution,
                lambda w, i=i, label=label: tell(i, len(cands), f"{label}: {w}"),
            )
        )
    tell(len(cands), len(cands), "done")
    return PaperCalibration(results, float(base.mu), allow_slip, time.perf_counter() - t0)


# ----------------------------------------------------------------------------- output
_SHORT = {"base": "base", "v_width": "v width", "d_width": "d width", "A-D_tip": "A-D tip",
          "E_link": "E link", "v_omega": "v-omega r"}  # fmt: skip


def _cell(name: str, t: dict[str, Any]) -> str:
    mark = "yes" if t["met"] else "NO"
    v = t["value"]
    if name == "v_width" and isinstance(v, float):
        return f"{mark} {v:.3f}"
    if name == "d_width" and isinstance(v, float):
        return f"{mark} {v:.2f}"
    if name == "v_omega" and isinstance(v, float):
        return f"{mark} {v:.3f}"
    if name == "A-D_tip" and not t["met"]:
        return f"{mark} {t['note']}"
    if name == "E_link":
        return f"{mark} {t['note']}"
    return mark


def _label(c: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in c["values"].items()) or "robot"


def table_rows(data: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Header and rows (strings) of the candidates table of :meth:`PaperCalibration.to_dict` output."""
    cands = data["candidates"]
    names = list(cands[0]["values"]) if cands else []
    header = [*names, "I1 [kg m2]", *(_SHORT[k] for k in TARGETS), "met", "peak |ft|/fn", "slides", "s"]
    rows = []
    for i, c in enumerate(cands):
        row = [f"{c['values'][k]:g}" for k in names]
        row.append(f"{c['robot']['I1']:.3e}")
        row += [_cell(k, c["targets"][k]) for k in TARGETS]
        row.append(f"{c['n_met']}/{len(TARGETS)}" + (" *" if i == data["best"] else ""))
        ratio = c["peak_friction_ratio"]
        row.append("-" if not isinstance(ratio, (int, float)) else f"{ratio:.2f}")
        row.append("yes" if c["slides"] else "no")
        row.append(f"{c['seconds']:.0f}")
        rows.append(row)
    return header, rows


def format_table(data: dict[str, Any]) -> str:
    """The candidates table as aligned text, with a legend of the targets."""
    header, rows = table_rows(data)
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    mu = "inf (no sliding)" if data["mu"] == "inf" else f"{data['mu']:g}"
    lines.append("")
    lines.append(
        f"mu = {mu}; sliding throws {'accepted' if data['allow_slip'] else 'rejected (--no-slip)'}; "
        "widths are full widths in m/s and deg; * = best (most targets met, then closest widths)"
    )
    lines += [f"  {_SHORT[k]:<10} {text}" for k, text in TARGETS.items()]
    return "\n".join(lines)


def calibration_figure(data: dict[str, Any]) -> Any:
    """Left: full widths of v and d_b per candidate against the paper's; right: the targets met.

    ``data`` is :meth:`PaperCalibration.to_dict` output (or a stored run of it).
    """
    import numpy as np
    from matplotlib.figure import Figure

    from pitchbot.studies import PAPER_CHANGES

    cands = data["candidates"]
    fig = Figure(figsize=(11, 1.6 + 0.28 * max(8, len(cands))), layout="constrained")
    ax, ax2 = fig.subplots(1, 2, width_ratios=(1, 1.3))
    labels = [_label(c) for c in cands]
    for c, lab in zip(cands, labels, strict=True):
        wv, wd = c["widths"].get("v"), c["widths"].get("direction_deg")
        if isinstance(wv, float) and isinstance(wd, float):
            ax.scatter(wv, wd, s=30 + 15 * c["n_met"], zorder=3)
            ax.annotate(lab, (wv, wd), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.axvline(PAPER_CHANGES["v"], color="k", lw=0.8, ls="--")
    ax.axhline(PAPER_CHANGES["direction_deg"], color="k", lw=0.8, ls="--")
    ax.scatter([PAPER_CHANGES["v"]], [PAPER_CHANGES["direction_deg"]], marker="*", s=160, color="k", zorder=4,
               label="paper (0.26 m/s, 9.8 deg)")  # fmt: skip
    ax.set_xlabel("velocity full width [m/s]")
    ax.set_ylabel("direction full width [deg]")
    ax.set_title("independent-control ranges (base point reachable)", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    names = list(TARGETS)
    met = np.array([[c["targets"][k]["met"] for k in names] for c in cands], dtype=float)
    met = met.reshape(-1, len(names))
    ax2.imshow(met, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    ax2.set_xticks(range(len(names)), [_SHORT[k] for k in names], rotation=30, ha="right", fontsize=8)
    ax2.set_yticks(range(len(labels)), labels, fontsize=7)
    for i in range(met.shape[0]):
        for j in range(met.shape[1]):
            ax2.text(j, i, "yes" if met[i, j] else "no", ha="center", va="center", fontsize=7)
    mu = data["mu"] if data["mu"] == "inf" else f"{data['mu']:g}"
    how = "--no-slip" if not data["allow_slip"] else "sliding simulated"
    ax2.set_title(f"targets met (mu = {mu}; {how})", fontsize=10)
    return fig


def stored_run() -> dict[str, Any]:
    """The stored ``calibrate --paper`` run shipped with pitchbot (``paper_run.json`` in this package):
    :meth:`PaperCalibration.to_dict` output plus ``command``, ``date``, ``version`` and ``load`` (the
    machine's load average while it ran).  The report's "Calibrating the unknowns" shows it; refresh
    it with ``python benchmarks/calibration.py --paper --store``."""
    import json
    from importlib import resources

    text = resources.files("pitchbot.calibrate").joinpath("paper_run.json").read_text(encoding="utf-8")
    return json.loads(text)


# ----------------------------------------------------------------------------- CLI
def _has(group: Any, flag: str) -> bool:
    return flag in getattr(group, "_option_string_actions", {})


def add_arguments(group: Any) -> None:
    """Add the options of ``calibrate --paper`` to an argument group (or parser).

    Adds ``--vary``, ``--quick``, ``--no-slip``, and ``--mu``, ``--mu-static``, ``--json``,
    ``--out``, ``--plot`` when the parser does not have them yet.
    """
    group.add_argument(
        "--vary",
        metavar="NAME=VALUES",
        action="append",
        default=[],
        help="an unknown and the values to try, repeatable; candidates are every combination. VALUES: "
        "comma-separated numbers (expressions work) or LO:HI:N (N values, 1 to 50). NAMES: "
        f"{', '.join(VARIABLE_NAMES)} (SI units; I1_scale = I1 as a multiple of the uniform bar of the "
        "candidate's own L). Default: "
        + "; ".join(f"{k}={','.join(f'{x:g}' for x in v)}" for k, v in DEFAULT_GRID.items())
        + f" ({math.prod(len(v) for v in DEFAULT_GRID.values())} candidates, under 10 min on 2 cores)",
    )
    group.add_argument(
        "--quick",
        action="store_true",
        help="coarser widths (0.008 m/s, 0.2 deg instead of 0.002 m/s, 0.05 deg) and, without --vary, "
        "only the grid " + "; ".join(f"{k}={','.join(f'{x:g}' for x in v)}" for k, v in QUICK_GRID.items()),
    )
    if not _has(group, "--no-slip"):
        group.add_argument(
            "--no-slip",
            action="store_true",
            help="accept only planned throws whose disk does not slide before the last 1 ms before "
            "release (the paper's no-slip assumption); default: sliding throws are simulated and accepted",
        )
    if not _has(group, "--mu"):
        group.add_argument(
            "--mu",
            metavar="MU",
            default=None,
            help="kinetic friction coefficient link-disk [-] simulated for every candidate "
            f"(default: the robot's mu if finite, else {DEFAULT_MU:g}, anti-skid rubber at most)",
        )
    if not _has(group, "--mu-static"):
        group.add_argument("--mu-static", metavar="MU_S", default=None,
                           help="static friction coefficient [-], >= mu (default: equal to mu)")  # fmt: skip
    if not _has(group, "--json"):
        group.add_argument(
            "--json", action="store_true", help="print one JSON object on stdout (nothing else)"
        )
    if not _has(group, "--out"):
        group.add_argument(
            "--out",
            metavar="FILE.toml",
            default=None,
            help="write the best candidate as a --config TOML file (default: not written)",
        )
    if not _has(group, "--plot"):
        group.add_argument("--plot", metavar="FILE", default=None,
                           help="write the figure (png, svg, pdf) (default: no figure)")  # fmt: skip


def robot_for_paper(args: argparse.Namespace) -> RobotParams:
    """The base robot of ``--paper``: the robot options, at ``--mu`` (default: finite or 1.5)."""
    from pitchbot.cli.common import robot_from_args

    ns = argparse.Namespace(**vars(args))
    ns.plane = "horizontal"
    p = robot_from_args(ns)
    if getattr(args, "mu", None) is None and not math.isfinite(p.mu):
        p = p.replace(mu=DEFAULT_MU, mu_static=None if p.mu_static is None else max(p.mu_static, DEFAULT_MU))
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``calibrate --paper``: check the candidates, print the table (or JSON), write --out/--plot.

    Returns 0 (also when no candidate meets every target: the table says which it meets).
    Bad input raises :class:`~pitchbot.params.ParameterError` before any work.
    """
    from pitchbot.cli.common import check_output_path, print_json
    from pitchbot.outputs import atomic_write_text
    from pitchbot.params import params_to_toml
    from pitchbot.progress import StepBar

    base = robot_for_paper(args)
    vary = list(getattr(args, "vary", []) or [])
    quick = bool(getattr(args, "quick", False))
    grid = parse_vary(vary) if vary else (QUICK_GRID if quick else DEFAULT_GRID)
    cands = candidate_grid(base, grid)  # checks every candidate before the work
    out = getattr(args, "out", None)
    plot = getattr(args, "plot", None)
    if out:
        check_output_path(out, ("toml",), "--out")
    if plot:
        from pitchbot.plots import PLOT_FORMATS

        check_output_path(plot, PLOT_FORMATS, "--plot")
    as_json = bool(getattr(args, "json", False))
    mu = "inf" if math.isinf(base.mu) else f"{base.mu:g}"
    if not as_json:
        print(f"calibrate --paper: {len(cands)} candidates at mu = {mu}, horizontal plane; "
              f"sliding throws {'rejected (--no-slip)' if getattr(args, 'no_slip', False) else 'accepted'}",
              flush=True)  # fmt: skip
    with StepBar("calibrate --paper", total=len(cands)) as bar:
        cal = calibrate_paper(
            base, grid, allow_slip=not getattr(args, "no_slip", False),
            resolution=QUICK_RESOLUTION if quick else None, progress=bar.update,
        )  # fmt: skip
    best = cal.best
    if out and best is not None:
        atomic_write_text(out, params_to_toml(best.params, PLANE))
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        cal.plot(plot)
    if as_json:
        print_json(cal.to_dict())
        return 0
    print(cal.table())
    if best is not None:
        shown = ", ".join(f"{k} = {v:g}" for k, v in best.values.items())
        print(f"best: {shown} ({best.n_met} of {len(TARGETS)} targets met); {len(cands)} candidates in "
              f"{cal.seconds:.0f} s")  # fmt: skip
    if out:
        print(f"wrote {out} (the best candidate; load with --config {out})")
    if plot:
        print(f"wrote {plot}")
    return 0
