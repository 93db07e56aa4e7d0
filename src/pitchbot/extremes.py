"""How far independent control can reach, by constrained extreme search (issue 12).

:mod:`pitchbot.reach` walks outwards from the base point (continuation); it finds the
edge of the branch of solutions it starts on.  This module asks the question directly:
for each variable ``k`` of (v, d_b, omega) and each side, *maximise* (or *minimise*) it over
the torque family's parameters ``x``, subject to

* the other two release values held at the base point: ``|value_j - base_j| <= tol_j``
  (the planner tolerance, 1e-4 m/s, 0.01 deg, 0.1 deg/s; solved as equalities and accepted
  within :attr:`ExtremeOptions.margin` of it, so that the scipy reference lands inside too);
* the peak torque ``|tau(t)| <= tau_max`` over [0, t_end] (and ``|dtau/dt| <= tau_rate_max`` when
  set): one constraint per local maximum of ``|tau|`` (the ``n_basis + 2`` largest, each bracketed
  on a grid of :attr:`ExtremeOptions.n_grid` times and refined by a parabola, its gradient by the
  envelope theorem) at :attr:`ExtremeOptions.tau_margin` of the limit.  The verified throw's
  refined peak (true to about 1e-7 relative) must be within the limit; the conservative upper bound of
  :meth:`pitchbot.families.TorqueFamily.peaks` (up to about 2e-4 above the true peak for Gaussians) is
  reported beside it;
* with ``no_slip``: the friction ratio the rolling throw needs (engine output
  ``O_PEAK_RATIO``) ``<= ratio_margin * mu``; the throw is then re-simulated on the robot
  with its finite mu and must not slide before its last millisecond (the ``--no-slip`` rule);
* the family's box bounds,

as a nonlinear programme solved by scipy's SLSQP from many seeded starts (atlas throws
projected into the family nearest the base point and best towards the side, random vectors
scaled into the limit, and any given starts such as continuation ends).  Gradients of the
release values are forward differences from one batch of the compiled engine (``size + 1``
throws per evaluation); the torque constraints are linear in the weights for a fixed basis
and have analytic weight columns otherwise.  Every evaluated throw that satisfies the
constraints is a candidate, so the best point met on any start's path counts (the search
also finds branches that continuation from the base point never reaches).  The best candidates are then
re-simulated from scratch and by the tight scipy reference (:mod:`pitchbot.engine.reference`);
the first that passes every check is the side's extreme.

An extreme search is a lower bound on the true extreme (a found, verified throw) that is
usually much closer to it than continuation; the union of the two sides is the *full width*
``minus + plus`` about the base point (the interval between the two extremes need not be connected).

Why not further: :func:`energy_bound`.  In the horizontal plane, rolling without slip, the
motor's work W = integral tau dtheta equals the kinetic energy at release, and
W <= tau_max * S with S = integral |dtheta/dt| dt the angle the link sweeps before release.
Splitting the kinetic energy at release into the disk's (m2 v^2/2 + I2 omega^2/2) and the
link's (written c v^2 / 2, c the link's *effective mass* at that release geometry) gives
v <= sqrt((2 tau_max S - I2 omega^2) / (m2 + c)): with the direction and spin held, the
geometry (S, c) is nearly fixed, so the speed is bounded by the peak torque.
:func:`extreme_sensitivity` measures how much width one more mN m buys (the Lagrange multiplier
of the active peak constraint, by re-solving) and :func:`width_vs_tau` the width against tau_max.

Examples
--------
>>> from pitchbot.families import RBFFamily
>>> from pitchbot.extremes import extreme_search
>>> # res = extreme_search(RBFFamily(8), tau_max=0.0186485, seeds=pitchbot.api.seeds())
>>> # res.full("v"), res.extremes[("v", +1)].reference_ok
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pitchbot.params import ParameterError, RobotParams

__all__ = [
    "EXTREME_SCALE",
    "Extreme",
    "ExtremeOptions",
    "ExtremeResult",
    "energy_bound",
    "extreme_search",
    "extreme_sensitivity",
    "extremes_figure",
    "family_label",
    "dense_sample",
    "reachable_with_extremes",
    "tau_needed",
    "width_vs_tau",
]

VARIABLES: tuple[str, str, str] = ("v", "direction_deg", "omega_deg_s")
_UNIT = {"v": "m/s", "direction_deg": "deg", "omega_deg_s": "deg/s"}

#: Scale of each variable in the objective (m/s, deg, deg/s): the objective is change / scale.
EXTREME_SCALE: dict[str, float] = {"v": 0.1, "direction_deg": 5.0, "omega_deg_s": 50.0}

#: The planner tolerance of the headline (m/s, deg, deg/s).
TOLERANCE: tuple[float, float, float] = (1e-4, 0.01, 0.1)


@dataclass(frozen=True)
class ExtremeOptions:
    """Settings of :func:`extreme_search`.

    Attributes
    ----------
    n_starts : int
        SLSQP starts per variable and side (half nearest the base point, half best towards
        the side among seeds near it in the held variables, random vectors if too few).
    max_iter : int
        SLSQP iterations per start.
    fd_step : float
        Forward-difference step of the release Jacobian (parameter units).
    n_grid : int
        Grid on [0, t_end] that brackets the local maxima of the torque (and rate).
    tau_margin : float
        The peak constraints use this fraction of tau_max (and of tau_rate_max).
    ratio_margin : float
        With ``no_slip``: the friction ratio rolling needs is kept below ratio_margin * mu.
    margin : float
        A candidate's held variables must lie within margin * tolerance on the engine.
    n_random, n_project : int
        Seeds of a family without its own atlas (:func:`pitchbot.plan.family_seeds`).
    n_polish : int
        Minimum-norm Newton steps on the held residuals after each SLSQP run.
    eq_scale : float
        The held residuals enter SLSQP as error / (eq_scale * tolerance).
    n_restarts : int
        SLSQP restarts of one start when it stops early (iteration limit, singular step): from the best
        constrained throw of the side met so far on this start.
    n_verify : int
        Best candidates per side re-simulated (engine and reference) until one passes.
    """

    n_starts: int = 8
    max_iter: int = 150
    fd_step: float = 1e-6
    n_grid: int = 2001
    tau_margin: float = 0.99999
    ratio_margin: float = 0.95
    margin: float = 0.5
    n_random: int = 1000
    n_project: int = 2000
    n_polish: int = 3
    n_restarts: int = 3
    eq_scale: float = 1.0
    n_verify: int = 20

    def __post_init__(self) -> None:
        checks = (
            ("n_starts", 1, 10_000), ("max_iter", 1, 100_000), ("n_grid", 11, 100_001),
            ("n_random", 0, 1_000_000), ("n_project", 0, 1_000_000), ("n_polish", 0, 100),
            ("n_restarts", 0, 100),
            ("n_verify", 1, 1000),
        )  # fmt: skip
        for name, lo, hi in checks:
            x = getattr(self, name)
            if not (isinstance(x, (int, np.integer)) and lo <= x <= hi):
                raise ParameterError(f"{name} = {x!r} is not allowed; allowed: an integer from {lo} to {hi}")
        for name, lo, hi in (("fd_step", 1e-12, 1e-2), ("tau_margin", 0.5, 1.0), ("ratio_margin", 0.1, 1.0),
                             ("margin", 0.01, 1.0), ("eq_scale", 1e-3, 1e6)):  # fmt: skip
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and lo <= x <= hi):
                raise ParameterError(
                    f"{name} = {x!r} is not allowed; allowed: a number from {lo:g} to {hi:g}"
                )


def family_label(family: Any) -> str:
    """A short name: ``rbf 4``, ``rbf 6 free widths``, ``rbf 4 free centres+widths``, ``spline 8``."""
    label = f"{family.name} {family.n_basis}"
    free = [w for w, on in (("centres", getattr(family, "free_centers", False)),
                            ("widths", getattr(family, "free_widths", False))) if on]  # fmt: skip
    if free:
        label += " free " + "+".join(free)
    return label


def _rebase(family: Any, base: RobotParams) -> Any:
    """The same family built on another robot (e.g. the same robot at mu = inf)."""
    from pitchbot.families import RBFFamily, SplineFamily

    if family.name == "spline":
        return SplineFamily(family.n_basis, base)
    return RBFFamily(
        family.n_basis, base, family.free_centers, family.free_widths, family.centers, family.widths
    )


# ----------------------------------------------------------------------------- the problem
class _Problem:
    """Release values, their Jacobian, the torque grid and the candidate store of one family."""

    def __init__(
        self,
        family: Any,
        plane: str,
        tau_max: float | None,
        tau_rate_max: float | None,
        no_slip: bool,
        base: np.ndarray,
        tolerance: np.ndarray,
        options: ExtremeOptions,
        allow_recontact: bool = False,
    ) -> None:
        from pitchbot.simulate import BatchSimulator

        self.family = family  # on the robot to verify on (its mu)
        self.mu = float(family.base.mu)
        self.no_slip = bool(no_slip) and math.isfinite(self.mu)
        # the NLP runs on the rolling robot (mu = inf): smooth, and equal to the finite-mu robot
        # wherever the ratio constraint holds
        self.fam = _rebase(family, family.base.replace(mu=math.inf)) if self.no_slip else family
        self.plane = plane
        self.tau_max = tau_max
        self.tau_rate_max = tau_rate_max
        self.base = np.asarray(base, dtype=float)
        self.tol = np.asarray(tolerance, dtype=float)
        self.eq_scale = self.tol * float(options.eq_scale)
        self.opt = options
        self.allow_recontact = allow_recontact
        self.n = int(family.size)
        self.nw = int(family.n_basis)
        self.t = np.linspace(0.0, float(family.base.t_end), int(options.n_grid))
        self._sim = BatchSimulator(self.fam.robot0, plane) if self.fam.fixed_basis else None
        self._cols: dict[tuple, np.ndarray] = {}
        self._P: np.ndarray | None = None
        self._opts: np.ndarray | None = None
        self._gcache: dict[bytes, Any] = {}
        self.n_throws = 0
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]] = {}
        self.cand_x: list[np.ndarray] = []
        self.cand_v: list[np.ndarray] = []

    # -- engine
    def rows(self, X: np.ndarray) -> np.ndarray:
        """Raw engine rows (k, N_OUT) of parameter vectors (k, size)."""
        from pitchbot.engine import core

        X = np.atleast_2d(X)
        self.n_throws += len(X)
        if self._sim is not None:
            return self._sim.run(self.fam.weights(X))[1]
        from pitchbot.hybrid import MAX_SEGMENTS
        from pitchbot.models.common import pack_params
        from pitchbot.simulate import EngineOptions

        if self._P is None:
            self._P = pack_params(self.fam.robot0, self.plane)
            self._opts = EngineOptions().as_array()
        out = np.zeros((len(X), core.N_OUT))
        seq = np.full(MAX_SEGMENTS, -1, dtype=np.int64)
        seq_t = np.zeros(MAX_SEGMENTS)
        rec = np.zeros((0, 7))
        for i, x in enumerate(X):
            seq[:] = -1
            w = np.ascontiguousarray(self.fam.weights(x), dtype=np.float64)
            table = self._rbf_table(self.fam.robot(x))
            core.simulate_one(w, table, self._P, self._opts, out[i], seq, seq_t, rec)
        return out

    def _rbf_table(self, robot: RobotParams) -> np.ndarray:
        """The engine's Gaussian table of a robot (:class:`pitchbot.torque.RBFBasis`), built from cached
        columns: a finite-difference row changes one centre or width, so one column is new."""
        from pitchbot.torque import POLY_HEADER, POLY_ROWS, RBFBasis, _taylor_tables, poly_layout

        c = np.asarray(robot.rbf_centers, dtype=np.float64)
        s = np.asarray(robot.rbf_widths, dtype=np.float64)
        n_pieces, inv_h = poly_layout(robot)
        n = c.size
        spacing = np.diff(c)
        same = np.allclose(s, s[0], rtol=1e-13, atol=0.0)
        if n >= 2 and same and np.allclose(spacing, spacing[0], rtol=1e-12, atol=0.0):
            return RBFBasis(robot).table  # the uniform layout's recurrence: the torque module builds it
        table = np.zeros((POLY_HEADER + 3 * n_pieces * POLY_ROWS, n))
        table[0] = c
        table[1] = 1.0 / (2.0 * s**2)
        mids = None
        for i in range(n):
            key = (float(c[i]), float(s[i]), int(n_pieces), float(inv_h))
            col = self._cols.get(key)
            if col is None:
                if mids is None:
                    mids = (np.arange(n_pieces) + 0.5) / inv_h
                if len(self._cols) > 4096:
                    self._cols.clear()
                col = self._cols[key] = _taylor_tables(c[i], s[i], mids).reshape(-1)
            table[POLY_HEADER:, i] = col
        return table

    def values(self, out: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(values (k, 3), valid (k,), needed friction ratio (k,)) of engine rows."""
        from pitchbot.engine import core
        from pitchbot.hybrid import Status
        from pitchbot.simulate import release_values

        status = out[:, core.O_STATUS].astype(int)
        v, d, om = release_values(out[:, core.O_VX], out[:, core.O_VY], out[:, core.O_SPIN])
        vals = np.column_stack([v, d, om])
        valid = (status <= int(Status.RELEASED_FINGERTIP)) & (v > 0) & np.all(np.isfinite(vals), axis=1)
        if not self.allow_recontact:
            valid &= out[:, core.O_RECONTACT] == 0.0
        return vals, valid, out[:, core.O_PEAK_RATIO].copy()

    # -- peaks: the local maxima of |tau| (deriv 0) or |dtau/dt| (deriv 1), refined, and their Jacobians
    def maxima(self, x: np.ndarray, deriv: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Times (s) of every local maximum of abs(f) on [0, t_end] (the ends included) and f there.

        f is tau (deriv 0, N m, hold torque left out) or dtau/dt (deriv 1, N m/s).  Maxima are
        bracketed on the grid of ``n_grid`` times and refined by a parabola through the three grid
        values (error O(h^4): about 1e-7 of the peak for the narrowest allowed Gaussian).
        """
        from pitchbot.families import command_values

        robot, w = self.fam.robot(x), self.fam.weights(x)
        t = self.t
        a = np.abs(command_values(robot, w, t, deriv))
        idx = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:]) & (a[1:-1] > 0)) + 1
        h = t[1] - t[0]
        den = a[idx - 1] - 2.0 * a[idx] + a[idx + 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            off = np.where(den < 0, 0.5 * (a[idx - 1] - a[idx + 1]) / den, 0.0)
        ts = np.concatenate([[t[0], t[-1]], t[idx] + np.clip(off, -1.0, 1.0) * h])
        return ts, command_values(robot, w, ts, deriv)

    def exact_peaks(self, x: np.ndarray) -> tuple[float, float]:
        """(peak abs(tau) N m, peak abs(dtau/dt) N m/s) from the refined maxima (NaN rate without a limit)."""
        pk = float(np.max(np.abs(self.maxima(x, 0)[1])))
        rate = float(np.max(np.abs(self.maxima(x, 1)[1]))) if self.tau_rate_max is not None else math.nan
        return pk, rate

    def peak_constraint(self, x: np.ndarray, deriv: int) -> tuple[np.ndarray, np.ndarray]:
        """The K = n_basis + 2 largest local maxima of abs(f) (padded with the smallest) and their
        gradients in x (envelope theorem: the gradient of sign(f) f at the fixed maximiser)."""
        from pitchbot.families import command_values

        key = (x.tobytes(), deriv)
        hit = self._gcache.get(key)
        if hit is not None:
            return hit
        ts, f = self.maxima(x, deriv)
        order = np.argsort(-np.abs(f))
        K = self.nw + 2
        order = np.concatenate([order, np.repeat(order[-1:], max(0, K - len(order)))])[:K]
        ts, f = ts[order], f[order]
        sgn = np.where(f >= 0, 1.0, -1.0)
        robot = self.fam.robot(x)
        J = np.zeros((K, self.n))
        J[:, : self.nw] = command_values(robot, np.eye(self.nw), ts, deriv)
        hstep = 1e-7
        for i in range(self.nw, self.n):
            xp = x.copy()
            xp[i] += hstep
            J[:, i] = (command_values(self.fam.robot(xp), self.fam.weights(xp), ts, deriv) - f) / hstep
        res = (np.abs(f), sgn[:, None] * J)
        if len(self._gcache) > 32:
            self._gcache.clear()
        self._gcache[key] = res
        return res

    def grid_ok(self, x: np.ndarray) -> bool:
        """The refined peaks within the limits at tau_margin."""
        if self.tau_max is None and self.tau_rate_max is None:
            return True
        pk, rate = self.exact_peaks(x)
        m = self.opt.tau_margin * (1 + 1e-9)
        ok = self.tau_max is None or pk <= m * self.tau_max
        if self.tau_rate_max is not None:
            ok = ok and rate <= m * self.tau_rate_max
        return bool(ok)

    # -- values and Jacobian with the candidate store
    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
        """(values (3,), Jacobian (3, size), ratio, d ratio / dx (size,), valid) at ``x`` (cached)."""
        key = x.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        hi = self.fam.upper
        h = np.where(x + self.opt.fd_step <= hi, self.opt.fd_step, -self.opt.fd_step)
        X = np.vstack([x, x + np.diag(h)])
        vals, valid, ratio = self.values(self.rows(X))
        self._store(X, vals, valid, ratio)
        J = np.zeros((3, self.n))
        dr = np.zeros(self.n)
        if valid[0]:
            d = vals[1:] - vals[0]
            d[:, 1] = (d[:, 1] + 180.0) % 360.0 - 180.0
            good = valid[1:]
            J[:, good] = (d[good] / h[good, None]).T
            dr[good] = (ratio[1:][good] - ratio[0]) / h[good]
        res = (vals[0], J, float(ratio[0]), dr, bool(valid[0]))
        if len(self._cache) > 64:
            self._cache.clear()
        self._cache[key] = res
        return res

    def held_ok(self, vals: np.ndarray, k: int) -> bool:
        err = vals - self.base
        err[1] = (err[1] + 180.0) % 360.0 - 180.0
        held = [j for j in range(3) if j != k]
        return bool(np.all(np.abs(err[held]) <= self.opt.margin * self.tol[held]))

    def _store(self, X: np.ndarray, vals: np.ndarray, valid: np.ndarray, ratio: np.ndarray) -> None:
        """Keep every evaluated throw that some side could use (within the margin in two variables)."""
        err = vals - self.base
        err[:, 1] = (err[:, 1] + 180.0) % 360.0 - 180.0
        inside = np.abs(err) <= self.opt.margin * self.tol
        keep = valid & (inside.sum(axis=1) >= 2)
        if self.no_slip:
            keep &= ratio <= self.opt.ratio_margin * self.mu
        for i in np.flatnonzero(keep):
            if self.grid_ok(X[i]):
                self.cand_x.append(X[i].copy())
                self.cand_v.append(vals[i].copy())


# ----------------------------------------------------------------------------- results
@dataclass
class Extreme:
    """The verified extreme of one variable on one side.

    Attributes
    ----------
    variable : str
    sign : int
        +1 maximised, -1 minimised.
    reach : float
        How far past the base value the extreme lies on this side (>= 0; m/s, deg or deg/s);
        0 when no verified throw beyond the base point was found.
    x : ndarray or None
        The family parameter vector of the extreme throw.
    achieved : ndarray
        Engine release (v m/s, d_b deg, omega deg/s) of a fresh simulation (on the robot's mu).
    reference : ndarray
        The scipy reference's release of the same command.
    reference_ok : bool
        The reference lies within the tolerance of (the extreme value, the held base values).
    peak_torque_Nm, peak_rate_Nm_s : float
        Peaks of the command from the refined local maxima (N m, N m/s).
    peak_bound_Nm : float
        The conservative upper bound of :meth:`TorqueFamily.peaks` (N m), for comparison.
    rejected : list of str
        Why each better candidate failed its checks ("reference", "held", "peak", "slides", ...).
    peak_ratio : float
        Friction ratio the throw needs (rolling), |f_t| / f_n.
    slid : bool
        The verification throw slid before its last millisecond (only at a finite mu).
    n_starts, n_candidates, n_throws : int
    torque : dict
        The whole command (:func:`pitchbot.families.command_dict`).
    energy : dict
        :func:`energy_bound` of the throw (empty until computed).
    """

    variable: str
    sign: int
    reach: float
    x: np.ndarray | None
    achieved: np.ndarray
    reference: np.ndarray
    reference_ok: bool
    peak_torque_Nm: float
    peak_rate_Nm_s: float
    peak_ratio: float
    slid: bool
    n_starts: int
    n_candidates: int
    n_throws: int
    torque: dict[str, Any] = field(default_factory=dict)
    energy: dict[str, float] = field(default_factory=dict)
    peak_bound_Nm: float = math.nan
    rejected: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        return f"{self.variable}{'+' if self.sign > 0 else '-'}"

    def to_dict(self) -> dict[str, Any]:
        def num(a: Any) -> Any:
            a = np.asarray(a, dtype=float)
            return [float(v) if math.isfinite(v) else None for v in a.ravel()]

        return {
            "name": self.name, "variable": self.variable, "side": "plus" if self.sign > 0 else "minus",
            "reach": self.reach, "unit": _UNIT[self.variable], "achieved": num(self.achieved),
            "reference": num(self.reference), "reference_ok": self.reference_ok,
            "peak_torque_Nm": self.peak_torque_Nm, "peak_rate_Nm_s": self.peak_rate_Nm_s,
            "peak_bound_Nm": self.peak_bound_Nm, "rejected": self.rejected,
            "peak_ratio": self.peak_ratio if math.isfinite(self.peak_ratio) else None, "slid": self.slid,
            "n_starts": self.n_starts, "n_candidates": self.n_candidates, "n_throws": self.n_throws,
            "torque": self.torque, "energy": self.energy,
        }  # fmt: skip


@dataclass
class ExtremeResult:
    """Extreme search of one family under one set of limits.

    Attributes
    ----------
    label : str
    family : TorqueFamily
    tau_max, tau_rate_max : float or None (N m, N m/s)
    mu : float
    no_slip : bool
    base : ndarray (3,)
    extremes : dict (variable, sign) -> Extreme
    time_s : float
    n_throws : int
    """

    label: str
    family: Any
    tau_max: float | None
    tau_rate_max: float | None
    mu: float
    no_slip: bool
    base: np.ndarray
    extremes: dict[tuple[str, int], Extreme]
    time_s: float
    n_throws: int
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def side(self, variable: str, sign: int) -> float:
        e = self.extremes.get((variable, sign))
        return 0.0 if e is None else e.reach

    def full(self, variable: str) -> float:
        """minus + plus of a variable (its unit)."""
        return self.side(variable, -1) + self.side(variable, +1)

    @property
    def variables(self) -> list[str]:
        return list(dict.fromkeys(v for v, _ in self.extremes))

    @property
    def reference_ok(self) -> bool:
        """Every extreme with a non-zero reach is confirmed by the scipy reference."""
        return all(e.reference_ok for e in self.extremes.values() if e.reach > 0)

    def ranges(self) -> dict[str, dict[str, float]]:
        return {v: {"minus": self.side(v, -1), "plus": self.side(v, +1), "full": self.full(v),
                    "unit": _UNIT[v]} for v in self.variables}  # fmt: skip

    def row(self) -> dict[str, Any]:
        """A flat table row."""
        mu = self.mu if math.isfinite(self.mu) else "inf"
        out: dict[str, Any] = {"family": self.label, "tau_max_Nm": self.tau_max, "mu": mu,
                               "no_slip": self.no_slip}  # fmt: skip
        for v in self.variables:
            out[f"{v}_minus"] = self.side(v, -1)
            out[f"{v}_plus"] = self.side(v, +1)
            out[f"{v}_full"] = self.full(v)
        out["reference_ok"] = self.reference_ok
        out["time_s"] = self.time_s
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label, "family": self.family.to_dict(), "tau_max_Nm": self.tau_max,
            "tau_rate_max_Nm_s": self.tau_rate_max, "mu": self.mu if math.isfinite(self.mu) else None,
            "no_slip": self.no_slip, "base": [float(b) for b in self.base], "ranges": self.ranges(),
            "reference_ok": self.reference_ok, "extremes": [e.to_dict() for e in self.extremes.values()],
            "time_s": self.time_s, "n_throws": self.n_throws,
        }  # fmt: skip


# ----------------------------------------------------------------------------- the search
def _starts(
    prob: _Problem, k: int, sign: int, seeds: Any, extra: np.ndarray | None, n: int, rng: np.random.Generator
) -> np.ndarray:
    """Start vectors of one side: given starts, seeds nearest the base and best towards the side, random."""
    fam = prob.family
    out: list[np.ndarray] = []
    if extra is not None and len(extra):
        out.extend(np.atleast_2d(np.asarray(extra, dtype=float)))
    if seeds is not None and len(seeds):
        X = np.asarray(seeds.weights, dtype=float)
        V = np.asarray(seeds.values, dtype=float)
        err = V - prob.base
        err[:, 1] = (err[:, 1] + 180.0) % 360.0 - 180.0
        held = [j for j in range(3) if j != k]
        scale = np.array([EXTREME_SCALE[v] for v in VARIABLES])
        dist = np.sqrt(np.sum((err[:, held] / scale[held]) ** 2, axis=1))
        near = np.argsort(dist)[: max(1, n // 2)]
        out.extend(X[near])
        window = dist <= 1.0
        if window.any():
            score = np.where(window, sign * err[:, k] / scale[k] - dist, -np.inf)
            best = np.argsort(-score)[: n - len(near)]
            out.extend(X[best[np.isfinite(score[best])]])
    while len(out) < n:
        x = fam.sample(rng, 1)[0]
        out.append(x)
    X = np.clip(np.array(out[: max(n, len(extra) if extra is not None else 0)]), fam.lower, fam.upper)
    if prob.tau_max is not None:  # scale the weights into the limit (a feasible start for the peak)
        for i, x in enumerate(X):
            pk = prob.exact_peaks(x)[0]
            if pk > prob.opt.tau_margin * prob.tau_max:
                X[i, : prob.nw] *= 0.995 * prob.opt.tau_margin * prob.tau_max / pk
    X = np.clip(X, fam.lower, fam.upper)
    _, idx = np.unique(np.round(X, 12), axis=0, return_index=True)
    return X[np.sort(idx)]


def _solve(prob: _Problem, k: int, sign: int, x0: np.ndarray) -> np.ndarray:
    """SLSQP from one start, then a few minimum-norm Newton steps on the held residuals."""
    from scipy.optimize import minimize

    held = [j for j in range(3) if j != k]
    sc = EXTREME_SCALE[VARIABLES[k]]
    opt = prob.opt

    def obj(x: np.ndarray) -> float:
        vals, _J, _r, _dr, ok = prob.evaluate(x)
        return -sign * (vals[k] - prob.base[k]) / sc if ok else 10.0

    def obj_jac(x: np.ndarray) -> np.ndarray:
        _vals, J, _r, _dr, ok = prob.evaluate(x)
        return -sign * J[k] / sc if ok else np.zeros(prob.n)

    def eq(x: np.ndarray) -> np.ndarray:
        vals, _J, _r, _dr, ok = prob.evaluate(x)
        if not ok:
            return np.full(2, 1e3)
        err = vals[held] - prob.base[held]
        if 1 in held:
            i = held.index(1)
            err[i] = (err[i] + 180.0) % 360.0 - 180.0
        return err / prob.eq_scale[held]

    def eq_jac(x: np.ndarray) -> np.ndarray:
        _vals, J, _r, _dr, _ok = prob.evaluate(x)
        return J[held] / prob.eq_scale[held, None]

    cons: list[dict[str, Any]] = [{"type": "eq", "fun": eq, "jac": eq_jac}]
    for deriv, limit in ((0, prob.tau_max), (1, prob.tau_rate_max)):
        if limit is None:
            continue
        lim = opt.tau_margin * limit

        def pcon(x: np.ndarray, deriv: int = deriv, lim: float = lim, limit: float = limit) -> np.ndarray:
            return (lim - prob.peak_constraint(x, deriv)[0]) / limit

        def pjac(x: np.ndarray, deriv: int = deriv, limit: float = limit) -> np.ndarray:
            return -prob.peak_constraint(x, deriv)[1] / limit

        cons.append({"type": "ineq", "fun": pcon, "jac": pjac})
    if prob.no_slip:
        cap = opt.ratio_margin * prob.mu
        cons.append({"type": "ineq", "fun": lambda x: np.array([(cap - prob.evaluate(x)[2]) / prob.mu]),
                     "jac": lambda x: -prob.evaluate(x)[3][None] / prob.mu})  # fmt: skip
    box = list(zip(prob.family.lower, prob.family.upper, strict=True))
    x = np.asarray(x0, dtype=float)
    n0 = len(prob.cand_x)
    best = -math.inf
    for _attempt in range(1 + opt.n_restarts):
        try:
            with np.errstate(all="ignore"):
                sol = minimize(obj, x, jac=obj_jac, method="SLSQP", bounds=box, constraints=cons,
                               options={"maxiter": int(opt.max_iter), "ftol": 1e-10})  # fmt: skip
        except (ValueError, np.linalg.LinAlgError):
            break
        x_end = np.clip(np.asarray(sol.x, dtype=float), prob.family.lower, prob.family.upper)
        # the best constrained throw of this side met since this start, the restart point when SLSQP
        # stopped early (iteration limit, or a singular step after wandering into throws that do not release)
        cand = [(sign * (v[k] - prob.base[k]), i) for i, v in enumerate(prob.cand_v[n0:], n0)
                if prob.held_ok(v.copy(), k)]  # fmt: skip
        top = max(cand) if cand else None
        if sol.status == 0:
            x = x_end
            break
        if top is not None and top[0] > best + 1e-12:
            best = top[0]
            x = prob.cand_x[top[1]].copy()
        elif prob.evaluate(x_end)[4]:
            x = x_end
        else:
            x = x_end
            break
    for _ in range(opt.n_polish):  # Newton on the held residuals: lands the last iterate inside the band
        r = eq(x) * opt.eq_scale  # in tolerances
        if not np.all(np.isfinite(r)) or np.max(np.abs(r)) > 50 or np.max(np.abs(r)) <= 0.05:
            break
        J = eq_jac(x) * opt.eq_scale
        step = -np.linalg.lstsq(J, r, rcond=None)[0]
        x = np.clip(x + step, prob.family.lower, prob.family.upper)
    prob.evaluate(x)
    return x


def _verify(prob: _Problem, k: int, x: np.ndarray, plane: str) -> tuple[bool, dict[str, Any]]:
    """Fresh simulation on the robot's own mu, rigorous peaks, no-slip rule, scipy reference."""
    from pitchbot.engine import core
    from pitchbot.engine.reference import simulate_reference
    from pitchbot.families import command_dict
    from pitchbot.simulate import release_values, slipped

    fam = prob.family
    robot, w = fam.split(x)
    pk, rate = prob.exact_peaks(x)
    if prob.tau_rate_max is None:
        rate = fam.peaks(x)[1]
    info: dict[str, Any] = {"peak": pk, "rate": rate, "bound": fam.peaks(x)[0],
                            "torque": command_dict(robot, w)}  # fmt: skip
    if prob.tau_max is not None and pk > prob.tau_max:
        info["why"] = "peak"
        return False, info
    if prob.tau_rate_max is not None and rate > prob.tau_rate_max:
        info["why"] = "rate"
        return False, info
    out = _rows_of(fam, plane, x)
    vals = np.array(release_values(out[core.O_VX], out[core.O_VY], out[core.O_SPIN]), dtype=float)
    info["achieved"] = vals
    info["ratio"] = float(out[core.O_PEAK_RATIO])
    slid = bool(slipped(out[core.O_T_SLIDE], out[core.O_T_RELEASE], int(out[core.O_STATUS]), robot))
    info["slid"] = slid
    if prob.no_slip and slid:
        info["why"] = "slides"
        return False, info
    if not prob.held_ok(vals.copy(), k):
        info["why"] = "held"
        return False, info
    if not prob.allow_recontact and out[core.O_RECONTACT] != 0.0:
        info["why"] = "recontact"
        return False, info
    ref = simulate_reference(w, robot, plane)
    if ref.release is None:
        info["reference"] = np.full(3, np.nan)
        info["why"] = "reference: no release"
        return False, info
    rv = np.array([ref.release.v, ref.release.direction_deg, ref.release.omega_deg_s])
    info["reference"] = rv
    want = prob.base.copy()
    want[k] = vals[k]
    err = rv - want
    err[1] = (err[1] + 180.0) % 360.0 - 180.0
    ok = bool(np.all(np.abs(err) <= prob.tol))
    if not ok:
        info["why"] = "reference"
    return ok, info


def _rows_of(family: Any, plane: str, x: np.ndarray) -> np.ndarray:
    from pitchbot.simulate import BatchSimulator

    robot, w = family.split(x)
    return BatchSimulator(robot, plane).run(w[None])[1][0]


def extreme_search(
    family: Any,
    tau_max: float | None = None,
    seeds: Any = None,
    plane: str = "horizontal",
    variables: Sequence[str] = ("v", "direction_deg"),
    sides: Sequence[int] = (-1, +1),
    base: Sequence[float] | None = None,
    tolerance: Sequence[float] = TOLERANCE,
    tau_rate_max: float | None = None,
    no_slip: bool = False,
    starts: np.ndarray | None = None,
    options: ExtremeOptions | None = None,
    seed: int | np.random.Generator = 0,
    energy: bool = True,
    label: str | None = None,
    progress: Any = None,
) -> ExtremeResult:
    """The largest verified change of each variable, each side, the other two held (module docstring).

    Parameters
    ----------
    family : pitchbot.families.TorqueFamily
        Built on the robot to answer for (its ``mu`` is the friction of the verification throws).
    tau_max : float or None, N m
        Peak torque limit (None: none; the family's box only).
    seeds : Seeds, optional
        Throws of the base robot's own family (an atlas, :func:`pitchbot.api.seeds`); projected into
        ``family`` by :func:`pitchbot.plan.family_seeds` unless it is the robot's own family.
        Without seeds the starts are random vectors (and ``starts``).
    plane : {"horizontal", "vertical"}
    variables : sequence of str
        Among "v", "direction_deg", "omega_deg_s".
    sides : sequence of int
        -1 (minimise) and/or +1 (maximise).
    base : (v m/s, d_b deg, omega deg/s), optional
        Default the paper's base point.
    tolerance : (3,) m/s, deg, deg/s
        Held variables must be within it on the reference (within ``options.margin`` of it on the engine).
    tau_rate_max : float or None, N m/s
    no_slip : bool
        At a finite mu: no sliding before the last millisecond (``--no-slip``).
    starts : (k, size) ndarray, optional
        Extra start vectors for every side (e.g. continuation ends, the base plan).
    options : ExtremeOptions, optional
    seed : int or Generator
        Random starts and the family's random seeds.
    energy : bool
        Attach :func:`energy_bound` to every verified extreme (horizontal plane).
    progress : callable(done, total, what), optional

    Returns
    -------
    ExtremeResult
    """
    from pitchbot.params import check_plane
    from pitchbot.studies import BASE_POINT

    check_plane(plane)
    opt = options or ExtremeOptions()
    bad = [v for v in variables if v not in VARIABLES]
    if bad or not variables:
        raise ParameterError(
            f"variables {list(variables)!r} are not allowed; allowed: among {', '.join(VARIABLES)}"
        )
    if any(s not in (-1, 1) for s in sides) or not sides:
        raise ParameterError(f"sides {list(sides)!r} are not allowed; allowed: -1 and/or +1")
    for name, val in (("tau_max", tau_max), ("tau_rate_max", tau_rate_max)):
        if val is not None and not (math.isfinite(val) and val > 0):
            raise ParameterError(f"{name} = {val!r} is not allowed; allowed: a number > 0 or None")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    base_arr = np.asarray(base if base is not None else BASE_POINT, dtype=float)
    t0 = time.perf_counter()
    tol = np.asarray(tolerance, dtype=float)
    prob = _Problem(family, plane, tau_max, tau_rate_max, no_slip, base_arr, tol, opt)
    fseeds = seeds
    if seeds is not None and len(seeds):
        own = family.fixed_basis and family.robot0 == family.base and seeds.weights.shape[1] == family.size
        if not own:
            from pitchbot.families import Limits
            from pitchbot.plan import Target, family_seeds

            lim = Limits(tau_max=tau_max, tau_rate_max=tau_rate_max) if (tau_max or tau_rate_max) else None
            fseeds = family_seeds(prob.fam, plane, Target(*base_arr), base_seeds=seeds, n_random=opt.n_random,
                                  n_project=opt.n_project, seed=rng, limits=lim)  # fmt: skip
    jobs = [(v, s) for v in variables for s in sides]
    extremes: dict[tuple[str, int], Extreme] = {}
    total = len(jobs) * opt.n_starts
    done = 0
    for var, sign in jobs:
        k = VARIABLES.index(var)
        X0 = _starts(prob, k, sign, fseeds, starts, opt.n_starts, rng)
        n_start = len(X0)
        throws0 = prob.n_throws
        for i, x0 in enumerate(X0):
            if progress is not None:
                progress(done, total, f"{var} {'+' if sign > 0 else '-'}: start {i + 1} of {n_start}")
            _solve(prob, k, sign, x0)
            done += 1 if i < opt.n_starts else 0
        extremes[(var, sign)] = _best(prob, k, sign, plane, n_start, prob.n_throws - throws0)
        if progress is not None:
            progress(done, total, f"{var} {'+' if sign > 0 else '-'}: {extremes[(var, sign)].reach:.4g}")
    if energy and plane == "horizontal":
        for e in extremes.values():
            if e.x is not None and tau_max is not None:
                e.energy = energy_bound(family, e.x, tau_max, plane)
    pts = np.array(prob.cand_v).reshape(-1, 3)
    res = ExtremeResult(label or family_label(family), family, tau_max, tau_rate_max, prob.mu, prob.no_slip,
                        base_arr, extremes, time.perf_counter() - t0, prob.n_throws, pts)  # fmt: skip
    if progress is not None:
        progress(total, total, "done")
    return res


def _best(prob: _Problem, k: int, sign: int, plane: str, n_start: int, n_throws: int) -> Extreme:
    """The best verified candidate of one side (engine, peaks, no-slip, reference)."""
    var = VARIABLES[k]
    X = np.array(prob.cand_x).reshape(-1, prob.n)
    V = np.array(prob.cand_v).reshape(-1, 3)
    nan3 = np.full(3, np.nan)
    none = Extreme(var, sign, 0.0, None, nan3, nan3, False, math.nan, math.nan, math.nan, False, n_start, 0,
                   n_throws)  # fmt: skip
    if not len(X):
        return none
    ok = np.array([prob.held_ok(v.copy(), k) for v in V])
    X, V = X[ok], V[ok]
    if not len(X):
        return none
    gain = sign * (V[:, k] - prob.base[k])
    order = np.argsort(-gain)
    tried = 0
    last_v: float | None = None
    failed: float | None = None
    whys: list[str] = []
    for i in order:
        if gain[i] <= 0 or tried >= prob.opt.n_verify:
            break
        if last_v is not None and abs(V[i, k] - last_v) < 1e-12:
            continue
        # after a failure back off by 0.5 % of the gain: the best throws often sit on a kink of the
        # release (a mode switch) where the engine and the reference part; the next ones are nearby
        if failed is not None and gain[i] > failed - 0.005 * failed:
            continue
        last_v = V[i, k]
        tried += 1
        good, info = _verify(prob, k, X[i], plane)
        if not good:
            failed = float(gain[i])
            whys.append(str(info.get("why", "?")))
        if good:
            reach = max(0.0, sign * (info["achieved"][k] - prob.base[k]))
            e = Extreme(var, sign, float(reach), X[i].copy(), info["achieved"], info["reference"], True,
                        info["peak"], info["rate"], info["ratio"], info["slid"], n_start, len(X), n_throws,
                        info["torque"])  # fmt: skip
            e.peak_bound_Nm = float(info["bound"])
            e.rejected = whys
            return e
    e = Extreme(var, sign, 0.0, None, nan3, nan3, False, math.nan, math.nan, math.nan, False, n_start, len(X),
                n_throws)  # fmt: skip
    e.rejected = whys
    return e


# ----------------------------------------------------------------------------- why: the energy bound
def energy_bound(family: Any, x: np.ndarray, tau_max: float, plane: str = "horizontal") -> dict[str, float]:
    """The energy accounting of one throw and the speed bound it implies under ``tau_max``.

    In the horizontal plane without sliding the motor's work W = int tau dtheta equals the kinetic
    energy at release T = T_disk + T_link (less any plastic stopper impact), and
    W <= tau_max * S with S = int |dtheta/dt| dt up to release.  With T_disk = m2 v^2/2 + I2 omega^2/2
    and T_link = c v^2 / 2 (c the link's effective mass at this release geometry, kg):

        v <= v_bound = sqrt((2 tau_max S - I2 omega^2) / (m2 + c)).

    ``tau_needed(v)`` below is the peak torque the same command shape would need for speed v at the
    same geometry, tau_max (m2 + c) v^2 / 2 + I2 omega^2 / 2) / W (the work scales with the torque).

    Returns
    -------
    dict
        ``work_J``, ``kinetic_J``, ``disk_kinetic_J``, ``link_kinetic_J``, ``swept_rad`` (S),
        ``bound_J`` (tau_max S), ``work_fraction`` (W / (tau_max S): how much of the bound the command's
        shape delivers), ``effective_mass_kg`` (c), ``v``, ``v_bound`` (m/s), ``tau_per_v_Nm``
        (dtau/dv at this geometry and shape: 2 tau_max T_v / (W v), N m per m/s, T_v the
        speed-dependent part).
    """
    from pitchbot.simulate import simulate

    robot, w = family.split(np.asarray(x, dtype=float))
    th = simulate(w, robot, plane, trajectory=True)
    if th.release is None or th.energy is None or th.trajectory is None:
        return {}
    tr = th.trajectory
    t_rel = float(th.end_time)
    m = tr.t <= t_rel
    a, tt = np.abs(tr.dtheta[m]), tr.t[m]
    swept = float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(tt)))
    v = float(th.release.v)
    om = math.radians(float(th.release.omega_deg_s))
    disk = 0.5 * robot.m2 * v * v + 0.5 * robot.I2_value * om * om
    kin = float(th.energy.kinetic_release)
    link = kin - disk
    c = 2.0 * link / (v * v)
    work = float(th.energy.work)
    bound = tau_max * swept
    vb = math.sqrt(max(0.0, 2.0 * bound - robot.I2_value * om * om) / (robot.m2 + c))
    tv = 0.5 * (robot.m2 + c) * v * v
    return {
        "work_J": work, "kinetic_J": kin, "disk_kinetic_J": disk, "link_kinetic_J": link,
        "swept_rad": swept, "bound_J": bound, "work_fraction": work / bound if bound > 0 else math.nan,
        "effective_mass_kg": c, "v": v, "v_bound": vb,
        "tau_per_v_Nm": 2.0 * tau_max * tv / (work * v) if work > 0 else math.nan,
    }  # fmt: skip


def tau_needed(
    energy: dict[str, float], v: float, tau_max: float, robot: RobotParams, omega_deg_s: float
) -> float:
    """Peak torque (N m) the same command shape and release geometry would need for speed ``v`` (m/s)."""
    om = math.radians(omega_deg_s)
    need = 0.5 * (robot.m2 + energy["effective_mass_kg"]) * v * v + 0.5 * robot.I2_value * om * om
    return tau_max * need / energy["work_J"]


# ----------------------------------------------------------------------------- sensitivity and sweeps
def extreme_sensitivity(
    result: ExtremeResult,
    d_tau: float = 1e-3,
    plane: str = "horizontal",
    options: ExtremeOptions | None = None,
) -> dict[str, float]:
    """How much each side's reach grows with ``d_tau`` (N m) more peak torque, per mN m.

    Re-solves every side from its extreme at ``tau_max + d_tau`` (the same starts plus the extreme;
    engine and reference checks as always) and returns ``{name: (reach(tau + d) - reach(tau)) / (d / 1e-3)}``,
    the finite-difference Lagrange multiplier of the active peak constraint (units per mN m).
    """
    if result.tau_max is None:
        return {}
    opt = options or ExtremeOptions(n_starts=1, max_iter=40)
    out: dict[str, float] = {}
    for (var, sign), e in result.extremes.items():
        if e.x is None:
            continue
        r2 = extreme_search(result.family, result.tau_max + d_tau, None, plane, (var,), (sign,), result.base,
                            tau_rate_max=result.tau_rate_max, no_slip=result.no_slip, starts=e.x[None],
                            options=opt, energy=False)  # fmt: skip
        out[e.name] = (r2.side(var, sign) - e.reach) / (d_tau / 1e-3)
    return out


def width_vs_tau(
    family: Any,
    taus: Sequence[float],
    seeds: Any = None,
    plane: str = "horizontal",
    variables: Sequence[str] = ("v", "direction_deg"),
    no_slip: bool = False,
    options: ExtremeOptions | None = None,
    seed: int = 0,
    progress: Any = None,
) -> list[ExtremeResult]:
    """Extreme search at several peak-torque limits (N m); each run also starts from the previous ends."""
    rows: list[ExtremeResult] = []
    starts: np.ndarray | None = None
    for i, tau in enumerate(sorted(float(t) for t in taus)):
        if progress is not None:
            progress(i, len(taus), f"tau_max = {tau:g} N m")
        r = extreme_search(family, tau, seeds, plane, variables, no_slip=no_slip, starts=starts,
                           options=options, seed=seed, energy=False)  # fmt: skip
        rows.append(r)
        ends = [e.x for e in r.extremes.values() if e.x is not None]
        starts = np.array(ends) if ends else starts
    if progress is not None:
        progress(len(taus), len(taus), "done")
    return rows


# ----------------------------------------------------------------------------- figure
def extremes_figure(
    results: Sequence[ExtremeResult],
    continuation: dict[str, dict[str, float]] | None = None,
    sweep: Sequence[ExtremeResult] = (),
    path: Any = None,
) -> Any:
    """Full widths by extreme search per family (bars, minus below plus), the continuation widths and the
    paper's changes marked; with ``sweep``, the width against tau_max (bottom row).

    Parameters
    ----------
    results : sequence of ExtremeResult
    continuation : dict label -> {variable: full width}, optional
    sweep : sequence of ExtremeResult of one family at several tau_max
    path : str or Path, optional
    """
    from matplotlib.figure import Figure

    from pitchbot.plots import shown
    from pitchbot.studies import PAPER_CHANGES

    variables = list(dict.fromkeys(v for r in results for v in r.variables)) or ["v"]
    rows = 2 if sweep else 1
    fig = Figure(figsize=(5.5 * len(variables), 4.2 * rows), layout="constrained")
    axes = fig.subplots(rows, len(variables), squeeze=False)
    labels = [f"{r.label}\nmu {r.mu:g}{' no-slip' if r.no_slip else ''}" for r in results]
    for j, var in enumerate(variables):
        ax = axes[0, j]
        for i, r in enumerate(results):
            m, p = r.side(var, -1), r.side(var, +1)
            ax.bar(i, m, color="tab:blue", label="minus" if i == 0 else None)
            ax.bar(i, p, bottom=m, color="tab:orange", label="plus" if i == 0 else None)
            c = (continuation or {}).get(r.label, {}).get(var)
            if c is not None:
                ax.plot([i - 0.4, i + 0.4], [c, c], "k-", lw=2, label="continuation" if i == 0 else None)
        if var in PAPER_CHANGES:
            ax.axhline(PAPER_CHANGES[var], color="r", ls="--", lw=1, label="paper's change")
        ax.set_xticks(range(len(results)), labels, fontsize=7, rotation=20)
        ax.set_ylabel(f"full width [{_UNIT[var]}]")
        ax.set_title(f"{var}: extreme search" + (f" at tau_max {results[0].tau_max:.4g} N m"
                                                 if results and results[0].tau_max else ""))  # fmt: skip
        ax.legend(fontsize=7)
        if sweep:
            ax = axes[1, j]
            s = sorted(sweep, key=lambda r: r.tau_max or 0.0)
            ax.plot([r.tau_max for r in s], [r.full(var) for r in s], "o-", label=s[0].label)
            if var in PAPER_CHANGES:
                ax.axhline(PAPER_CHANGES[var], color="r", ls="--", lw=1, label="paper's change")
            ax.set_xlabel("tau_max [N m]")
            ax.set_ylabel(f"full width [{_UNIT[var]}]")
            ax.set_title(f"{var}: width against the peak-torque limit")
            ax.legend(fontsize=7)
    return shown(fig, path)


# ----------------------------------------------------------------------------- the reachable set
def dense_sample(
    family: Any,
    tau_max: float | None,
    n: int,
    seed: int | np.random.Generator = 0,
    plane: str = "horizontal",
    no_slip: bool = False,
) -> Any:
    """A dense random sample of a family within ``tau_max``: Seeds of released, clean throws.

    Vectors are drawn uniformly from the family's box; with a limit, each command's weights are then
    scaled so its peak is a uniform fraction in [0.3, 1) of ``tau_max`` (most raw draws of a rich family
    exceed the limit, and a sample that keeps only those below it would be thin near the boundary that
    matters).  With ``no_slip`` (finite mu) throws that slide before their last millisecond are dropped.
    """
    from pitchbot.engine import core
    from pitchbot.plan import Seeds
    from pitchbot.simulate import slipped

    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    X = family.sample(rng, int(n))
    if tau_max is not None and len(X):
        pk = family.peaks_many(X)[:, 0]
        f = tau_max * rng.uniform(0.3, 1.0, len(X)) / np.maximum(pk, 1e-300)
        X[:, : family.n_basis] *= f[:, None] * 0.999
        X = np.clip(X, family.lower, family.upper)
    prob = _Problem(family, plane, None, None, False, np.zeros(3), np.ones(3), ExtremeOptions())
    out = prob.rows(X) if len(X) else np.zeros((0, core.N_OUT))
    vals, valid, _ratio = prob.values(out)
    if no_slip and math.isfinite(family.base.mu):
        valid &= ~np.asarray(slipped(out[:, core.O_T_SLIDE], out[:, core.O_T_RELEASE],
                                     out[:, core.O_STATUS].astype(int), family.base), dtype=bool)  # fmt: skip
    if tau_max is not None:
        valid &= family.peaks_many(X)[:, 0] <= tau_max
    return Seeds(X[valid], vals[valid], np.zeros(int(valid.sum()), dtype=int))


def reachable_with_extremes(
    seeds: Any,
    family: Any,
    tau_max: float | None,
    result: ExtremeResult | None = None,
    label: str | None = None,
) -> Any:
    """:func:`pitchbot.reach.reachable_set` of a dense sample within ``tau_max`` plus every constrained
    throw the extreme search met (the points on the lines through the base point where two variables
    are held: the boundary the slices of Fig. 7 (b)-(d) are cut along)."""
    from pitchbot.plan import Seeds
    from pitchbot.reach import reachable_set

    pts = np.zeros((0, 3)) if result is None else np.asarray(result.points, dtype=float).reshape(-1, 3)
    fam_seeds = seeds
    if len(pts):
        W = np.zeros((len(pts), family.size))
        extra = Seeds(W, pts, np.zeros(len(pts), dtype=int))
        rs_extra = reachable_set(extra, family.robot0, None, label="", family=family)
        name = label or family_label(family)
        rs = reachable_set(fam_seeds, family.robot0, tau_max, label=name, family=family)
        allp = np.vstack([rs.points, rs_extra.points])
        c = rs.cell
        n_cells = len(np.unique(np.floor(allp / c).astype(np.int64), axis=0)) if len(allp) else 0
        rs.points, rs.n_cells, rs.volume = allp, int(n_cells), float(n_cells * np.prod(c))
        return rs
    return reachable_set(fam_seeds, family.robot0, tau_max, label=label or family_label(family),
                         family=family)  # fmt: skip
