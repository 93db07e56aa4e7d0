"""The planning criterion (paper eq. 9), tolerances, targets, seeds and the release evaluator.

Everything the two planners share lives here, so that :mod:`pitchbot.plan.anneal`
and :mod:`pitchbot.plan.exact` only hold their own search logic:

* :class:`Target`: the wanted release state (v m/s, d_b deg, omega deg/s); a
  variable set to ``None`` is left free (the paper's two-variable throws A-E
  ignore the spin).
* :class:`Gains` and :func:`criterion`: J = K_v |v_d - v| + K_d |d_d - d_b|
  + K_omega |omega_d - omega| with the paper's K_v = 100 per m/s, K_d = 10 per
  deg and K_omega = 0.1 per deg/s.  The direction error is taken on the circle
  (|195 - 194| and |1 - 359| are both small).
* :class:`Tolerance`: when a throw counts as planned (defaults |dv| <= 1e-4 m/s,
  |d d_b| <= 0.01 deg, |d omega| <= 0.1 deg/s).
* :class:`Seeds`: start points as plain arrays (weights and their release
  values), so the planners do not depend on the atlas type.
* :class:`Evaluator`: weights -> release values and validity through
  :func:`pitchbot.simulate_batch` (recontact and slip rejected unless allowed).
* :class:`PlanResult`: the answer of either planner, verified by simulating its
  weights again from scratch with :func:`pitchbot.simulate`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.engine import core
from pitchbot.families import Limits, TorqueFamily, family_of
from pitchbot.hybrid import Status
from pitchbot.params import ParameterError, RobotParams, check_plane
from pitchbot.simulate import (
    BatchSimulator,
    EngineOptions,
    ThrowResult,
    release_values,
    simulate,
    simulate_batch,
    slipped,
)
from pitchbot.torque import peak_torque

__all__ = [
    "Bounds",
    "Evaluator",
    "Gains",
    "family_seeds",
    "PlanResult",
    "Seeds",
    "Target",
    "Tolerance",
    "angle_diff",
    "criterion",
    "release_errors",
    "seeds_from_batch",
    "grid_seeds",
    "verify_plan",
]

VARIABLES = ("v", "direction_deg", "omega_deg_s")
UNITS = {"v": "m/s", "direction_deg": "deg", "omega_deg_s": "deg/s"}


def angle_diff(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray | float:
    """Signed difference a - b of two directions on the circle, deg in [-180, 180)."""
    return (np.asarray(a, dtype=float) - b + 180.0) % 360.0 - 180.0


@dataclass(frozen=True)
class Target:
    """Wanted release state of the disk.

    Parameters
    ----------
    v : float or None, m/s
        Speed; None leaves it free.
    direction_deg : float or None, deg
        Direction d_b of the disk's velocity (MODEL.md section 1); None leaves it free.
    omega_deg_s : float or None, deg/s
        Angular velocity, positive clockwise; None leaves it free.
    """

    v: float | None = None
    direction_deg: float | None = None
    omega_deg_s: float | None = None

    def __post_init__(self) -> None:
        if all(x is None for x in self.values()):
            raise ParameterError("target has no variable set; allowed: at least one of v, direction, omega")
        if self.v is not None and not (math.isfinite(self.v) and self.v > 0):
            raise ParameterError(f"target speed v = {self.v!r} is not allowed; allowed: a number > 0 (m/s)")
        if self.direction_deg is not None:
            if not math.isfinite(self.direction_deg):
                raise ParameterError(
                    f"target direction = {self.direction_deg!r} is not allowed; allowed: a finite angle (deg)"
                )
            object.__setattr__(self, "direction_deg", float(self.direction_deg) % 360.0)
        if self.omega_deg_s is not None and not math.isfinite(self.omega_deg_s):
            raise ParameterError(
                f"target omega = {self.omega_deg_s!r} is not allowed; allowed: a finite number (deg/s)"
            )

    def values(self) -> tuple[float | None, float | None, float | None]:
        """(v, direction_deg, omega_deg_s), None where free."""
        return (self.v, self.direction_deg, self.omega_deg_s)

    @property
    def mask(self) -> np.ndarray:
        """(3,) bool: which variables are set."""
        return np.array([x is not None for x in self.values()])

    def as_array(self) -> np.ndarray:
        """(3,) float with NaN for free variables."""
        return np.array([math.nan if x is None else float(x) for x in self.values()])

    def to_dict(self) -> dict[str, float | None]:
        return dict(zip(VARIABLES, self.values(), strict=True))


@dataclass(frozen=True)
class Gains:
    """Weights of the criterion J (paper eq. 9).

    Parameters
    ----------
    K_v : float, per m/s
    K_d : float, per deg
    K_omega : float, per deg/s
    """

    K_v: float = 100.0
    K_d: float = 10.0
    K_omega: float = 0.1

    def as_array(self) -> np.ndarray:
        return np.array([self.K_v, self.K_d, self.K_omega])


@dataclass(frozen=True)
class Tolerance:
    """When a planned throw counts as hitting its target.

    Parameters
    ----------
    v : float, m/s
    direction_deg : float, deg
    omega_deg_s : float, deg/s
    """

    v: float = 1e-4
    direction_deg: float = 0.01
    omega_deg_s: float = 0.1

    def __post_init__(self) -> None:
        for name in VARIABLES:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"tolerance {name} = {value!r} is not allowed; allowed: a number > 0")

    def as_array(self) -> np.ndarray:
        return np.array([self.v, self.direction_deg, self.omega_deg_s])


@dataclass(frozen=True)
class Bounds:
    """Box bounds on the weights (default: the paper's grid, 0 <= w1 <= 1, -1 <= w2..wn <= 1).

    Parameters
    ----------
    lower, upper : tuple of float
        One value per weight (dimensionless).
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @classmethod
    def paper(cls, n_weights: int = 4) -> Bounds:
        return cls((0.0,) + (-1.0,) * (n_weights - 1), (1.0,) * n_weights)

    @classmethod
    def parse(cls, text: str, n_weights: int) -> Bounds:
        """From ``"lo:hi,lo:hi,..."`` (one pair per weight) or one ``"lo:hi"`` for all."""
        parts = [p for p in text.split(",") if p.strip()]
        if len(parts) == 1:
            parts = parts * n_weights
        if len(parts) != n_weights:
            raise ParameterError(
                f"bounds {text!r} give {len(parts)} pairs; allowed: one lo:hi pair, or {n_weights} pairs"
            )
        from pitchbot.validate import WEIGHT_RANGE

        lo, hi = [], []
        for p in parts:
            pair = p.split(":")
            if len(pair) != 2:
                raise ParameterError(f"bounds pair {p[:40]!r} is not allowed; allowed: lo:hi, e.g. -1:1")
            try:
                a, b = (WEIGHT_RANGE.check("bound", x) for x in pair)
            except ParameterError:
                raise ParameterError(
                    f"bounds pair {p[:40]!r} is not allowed; allowed: lo:hi with numbers from -1000 to 1000, "
                    "e.g. -1:1"
                ) from None
            lo.append(a)
            hi.append(b)
        return cls(tuple(lo), tuple(hi))

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.lower, float), np.asarray(self.upper, float)
        if lo.shape != hi.shape or not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
            raise ParameterError("weight bounds must be finite, one lower and one upper value per weight")
        if np.any(lo >= hi):
            i = int(np.argmax(lo >= hi))
            raise ParameterError(
                f"weight bound w{i + 1}: lower {float(lo[i])!r} >= upper {float(hi[i])!r}; "
                "allowed: lower < upper"
            )

    @property
    def lo(self) -> np.ndarray:
        return np.asarray(self.lower, dtype=float)

    @property
    def hi(self) -> np.ndarray:
        return np.asarray(self.upper, dtype=float)

    def clip(self, w: np.ndarray) -> np.ndarray:
        return np.clip(w, self.lo, self.hi)

    def contains(self, w: np.ndarray) -> np.ndarray:
        return np.all((w >= self.lo - 1e-12) & (w <= self.hi + 1e-12), axis=-1)


def release_errors(values: np.ndarray, target: Target) -> np.ndarray:
    """Achieved minus wanted, (..., 3): dv m/s, d d_b deg (on the circle), d omega deg/s; 0 where free."""
    values = np.asarray(values, dtype=float)
    t = target.as_array()
    err = values - np.where(target.mask, t, 0.0)
    err[..., 1] = angle_diff(values[..., 1], np.where(target.mask[1], t[1], 0.0))
    return np.where(target.mask, err, 0.0)


def criterion(values: np.ndarray, target: Target, gains: Gains | None = None) -> np.ndarray:
    """J of paper eq. 9 for release values (..., 3); inf where the values are NaN (no release)."""
    gains = gains or Gains()
    err = release_errors(values, target)
    J = np.sum(np.abs(err) * gains.as_array(), axis=-1)
    bad = np.any(np.isnan(np.asarray(values, dtype=float)[..., target.mask]), axis=-1)
    return np.where(bad | np.isnan(J), np.inf, J)


@dataclass
class Seeds:
    """Start points for the planners: weights and the release values they throw.

    Attributes
    ----------
    weights : (k, n_weights)
    values : (k, 3) release (v m/s, direction deg, omega deg/s)
    status : (k,) int, :class:`~pitchbot.Status` of each seed throw (-1 unknown)
    """

    weights: np.ndarray
    values: np.ndarray
    status: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.weights = np.atleast_2d(np.asarray(self.weights, dtype=float))
        self.values = np.atleast_2d(np.asarray(self.values, dtype=float))
        if self.status is None:
            self.status = np.full(len(self.weights), -1, dtype=int)
        if self.values.shape != (len(self.weights), 3):
            raise ParameterError(
                "seed values must be (k, 3): v, direction, omega for each seed weight vector"
            )

    def __len__(self) -> int:
        return int(self.weights.shape[0])

    def only_status(self, status: int) -> Seeds:
        """The seeds released from one contact mode (a :class:`~pitchbot.Status` value 0-2)."""
        keep = self.status == int(status)
        return Seeds(self.weights[keep], self.values[keep], self.status[keep])

    @classmethod
    def from_results(cls, results: Sequence[PlanResult]) -> Seeds:
        """Seeds from planned throws (their weights and re-simulated release values)."""
        good = [r for r in results if r.throw is not None and r.throw.release is not None]
        if not good:
            return cls(np.zeros((0, 0)), np.zeros((0, 3)))
        return cls(
            np.array([r.weights for r in good]),
            np.array([r.achieved for r in good]),
            np.array([int(r.throw.status) for r in good]),
        )

    def __add__(self, other: Seeds) -> Seeds:
        if len(other) == 0:
            return self
        return Seeds(
            np.vstack([self.weights, other.weights]),
            np.vstack([self.values, other.values]),
            np.concatenate([self.status, other.status]),
        )

    def nearest(self, target: Target, k: int, gains: Gains | None = None, min_distance: float = 0.0) -> Seeds:
        """The k seeds of smallest J to the target, optionally at least ``min_distance`` apart in weights."""
        J = criterion(self.values, target, gains)
        order = np.argsort(J, kind="stable")
        order = order[np.isfinite(J[order])]
        chosen: list[int] = []
        for i in order:
            if len(chosen) >= k:
                break
            if min_distance > 0 and chosen:
                dist = np.linalg.norm(self.weights[chosen] - self.weights[i], axis=1)
                if np.min(dist) < min_distance:
                    continue
            chosen.append(int(i))
        idx = np.array(chosen, dtype=int)
        return Seeds(self.weights[idx], self.values[idx], self.status[idx])


def seeds_from_batch(batch: Any, allow_recontact: bool = False, allow_slip: bool = True) -> Seeds:
    """Seeds from a :class:`~pitchbot.BatchResult` (released throws only)."""
    ok = np.asarray(batch.released, dtype=bool) & (np.asarray(batch.v) > 0)
    if not allow_recontact:
        ok &= ~np.asarray(batch.recontact, dtype=bool)
    if not allow_slip:
        ok &= ~np.asarray(batch.slip, dtype=bool)
    vals = np.column_stack([batch.v, batch.direction_deg, batch.omega_deg_s])[ok]
    return Seeds(np.asarray(batch.weights)[ok], vals, np.asarray(batch.status)[ok].astype(int))


def grid_seeds(
    params: RobotParams | None = None,
    plane: str = "horizontal",
    step: float = 0.25,
    bounds: Bounds | None = None,
    options: EngineOptions | None = None,
) -> Seeds:
    """Simulate a regular grid over the bounds (step in weight units) and keep its released throws.

    A small stand-in for an atlas (step 0.25: 5 x 9^3 = 3,645 throws for the paper's bounds).
    """
    params = params or RobotParams()
    bounds = bounds or Bounds.paper(params.n_weights)
    axes = [np.arange(lo, hi + 1e-9, step) for lo, hi in zip(bounds.lo, bounds.hi, strict=True)]
    W = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    return seeds_from_batch(simulate_batch(W, params, plane, options))


class Evaluator:
    """Release values of weight vectors, with the validity rule of a planned throw.

    A throw is *valid* when the disk is released with v > 0, has no
    re-contact (unless ``allow_recontact``) and does not need more friction
    than ``params.mu`` (unless ``allow_slip``).

    The planners call the simulator a few throws at a time, so the engine
    inputs are prepared once in a :class:`pitchbot.simulate.BatchSimulator`
    (small batches run on one numba thread there); the values are those of
    :func:`pitchbot.simulate_batch` (a test checks that they agree exactly).

    Parameters
    ----------
    params : RobotParams
    plane : str
    options : EngineOptions, optional
    allow_recontact, allow_slip : bool
        allow_slip (default true, as the CLI without ``--no-slip``): accept throws that slide
        (with a finite ``mu``) earlier than 1 ms before release; false asks for throws that
        never slide before their last millisecond.

    Attributes
    ----------
    n_throws : int
        Throws simulated so far.
    """

    def __init__(
        self,
        params: RobotParams,
        plane: str,
        options: EngineOptions | None = None,
        allow_recontact: bool = False,
        allow_slip: bool = True,
        family: TorqueFamily | None = None,
        limits: Limits | None = None,
    ) -> None:
        self.family = family
        self.limits = limits if limits is not None and limits.active else None
        if family is not None:
            params = family.robot0
        self.params = params
        self.plane = check_plane(plane)
        self.options = options or EngineOptions()
        self.allow_recontact = allow_recontact
        self.allow_slip = allow_slip
        self._sim = BatchSimulator(params, plane, self.options)
        self._free: dict[tuple, BatchSimulator] = {}
        self._n_free = 0

    @property
    def n_throws(self) -> int:
        return self._sim.n_throws + self._n_free

    def _run(self, X: np.ndarray) -> np.ndarray:
        fam = self.family
        if fam is None:
            return self._sim.run(X)[1]
        if fam.fixed_basis:
            return self._sim.run(fam.weights(X))[1]
        out = np.zeros((len(X), core.N_OUT))
        # rows of one basis (the basis part of the vector) run as one batch; a basis's simulator is
        # built once (the robot and its tables cost several throws) and kept for the next calls
        groups: dict[bytes, list[int]] = {}
        for i, x in enumerate(X):
            groups.setdefault(np.ascontiguousarray(x[fam.n_basis :]).tobytes(), []).append(i)
        for key, rows in groups.items():
            sim = self._free.get(key)
            if sim is None:
                if len(self._free) > 64:
                    self._free.clear()
                sim = self._free[key] = BatchSimulator(fam.robot(X[rows[0]]), self.plane, self.options)
            out[rows] = sim.run(fam.weights(X[rows]))[1]
            self._n_free += len(rows)
        return out

    def outputs(self, W: np.ndarray) -> np.ndarray:
        """The engine's output rows (N, ``core.N_OUT``) of parameter vectors (N, size), no validity rule."""
        return self._run(np.atleast_2d(np.asarray(W, dtype=float)))

    def __call__(self, W: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """values (N, 3), valid (N,) bool, status (N,) int for parameter vectors (N, size).

        Without a family the vectors are the robot's weights; with one, the family's
        parameter vectors.  With limits, a command outside them is invalid (the planners'
        constraint: never clipped).
        """
        W = np.atleast_2d(np.asarray(W, dtype=float))
        out = self._run(W)
        status = out[:, core.O_STATUS].astype(int)
        v, d, om = release_values(out[:, core.O_VX], out[:, core.O_VY], out[:, core.O_SPIN])
        values = np.column_stack([v, d, om])
        valid = (status <= int(Status.RELEASED_FINGERTIP)) & (v > 0)
        if not self.allow_recontact:
            valid &= out[:, core.O_RECONTACT] == 0.0
        if not self.allow_slip:
            valid &= ~slipped(out[:, core.O_T_SLIDE], out[:, core.O_T_RELEASE], status, self.params)
        if self.limits is not None:
            fam = self.family or family_of(self.params)
            valid &= fam.feasible(W, self.limits)
        return values, valid, status


@dataclass
class PlanResult:
    """A planned throw.

    Attributes
    ----------
    target : Target
    weights : (n_weights,) the torque command's weights
    achieved : (3,) v m/s, direction deg, omega deg/s of the re-simulated throw (NaN if not released)
    errors : (3,) achieved - target (0 for free variables)
    J : float, criterion of eq. 9 at ``achieved``
    method : "anneal" or "exact"
    iterations : int, iterations of the method (annealing steps, or solver iterations summed over seeds)
    status : "ok" (within tolerance, verified), "unreachable" (best throw found is outside tolerance)
    within_tolerance : bool
    throw : ThrowResult, the re-simulation from scratch (``simulate``) that ``achieved`` comes from
    history : J of the current state at every iteration: every annealing step, or every
        Gauss-Newton step of the chosen seed (exact)
    best_history : (iterations + 1,) best J so far (annealing)
    solutions : (m, n_weights) distinct solutions found (exact)
    n_solutions : int
    n_throws : int, simulated throws spent
    time_s : float, wall-clock time of the plan, s
    selection : str, the rule used to pick among solutions
    message : str
    family : TorqueFamily, the torque family planned over (:mod:`pitchbot.families`)
    x : (family.size,) the family's parameter vector of the answer (weights first; for free
        centres/widths the basis after them); ``params`` is the robot of ``x`` (its basis
        included) and ``weights`` its weights, so ``simulate(weights, params)`` is the throw
    limits : Limits or None, the torque limits the plan was made under
    """

    target: Target
    weights: np.ndarray
    achieved: np.ndarray
    errors: np.ndarray
    J: float
    method: str
    iterations: int
    status: str
    within_tolerance: bool
    throw: ThrowResult | None
    params: RobotParams
    plane: str
    tolerance: Tolerance = field(default_factory=Tolerance)
    history: np.ndarray | None = None
    best_history: np.ndarray | None = None
    solutions: np.ndarray | None = None
    n_solutions: int = 0
    n_throws: int = 0
    time_s: float = 0.0
    selection: str = ""
    message: str = ""
    seed_weights: np.ndarray | None = None
    family: TorqueFamily | None = None
    x: np.ndarray | None = None
    limits: Limits | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def peak_torque(self) -> float:
        """Largest |torque| of the command, N m."""
        return peak_torque(self.weights, self.params)

    @property
    def peaks(self) -> tuple[float, float]:
        """(peak |tau| N m, peak |dtau/dt| N m/s) of the command as the limits count them
        (:func:`pitchbot.families.command_peaks`, hold torque left out)."""
        from pitchbot.families import command_peaks

        return command_peaks(self.params, self.weights)

    @property
    def torque(self) -> dict[str, Any]:
        """The whole command as JSON (:func:`pitchbot.families.command_dict`)."""
        from pitchbot.families import command_dict

        return command_dict(self.params, self.weights)

    def plot(self, path: str | Path | None = None, title: str | None = None) -> Any:
        """The per-throw figure of ``pitchbot plan --plot`` (Figs. 10-14 (a), (c), (d)): snapshots
        in the x-y plane (m), J against iteration, the torque command (N m) against time (s).

        Parameters
        ----------
        path : str or Path, optional
            Also write the figure here (format from the extension: png, svg, pdf, ...).
        title : str, optional
            Title of the figure (default "planned throw").

        Returns
        -------
        matplotlib.figure.Figure
            A bare figure (not managed by pyplot); Jupyter shows it inline.
        """
        from pitchbot.plan.plots import plan_figure
        from pitchbot.plots import shown

        return shown(plan_figure(self, title), path)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``pitchbot plan --json``."""
        ach = dict(zip(VARIABLES, (_num(x) for x in self.achieved), strict=True))
        err = dict(zip(VARIABLES, (_num(x) for x in self.errors), strict=True))
        out: dict[str, Any] = {
            "weights": [float(x) for x in self.weights],
            "achieved": ach,
            "errors": err,
            "J": _num(self.J),
            "method": self.method,
            "iterations": int(self.iterations),
            "status": self.status,
            "within_tolerance": bool(self.within_tolerance),
            "message": self.message,
            "target": self.target.to_dict(),
            "tolerance": dict(zip(VARIABLES, map(float, self.tolerance.as_array()), strict=True)),
            "release_mode": None if self.throw is None else self.throw.status.label,
            "recontact": None if self.throw is None else bool(self.throw.recontact),
            "peak_friction_ratio": None if self.throw is None else _num(self.throw.peak_friction_ratio),
            "peak_torque_Nm": self.peak_torque,
            "torque": self.torque,
            "family": (self.family or family_of(self.params)).to_dict(),
            "peak_rate_Nm_s": self.peaks[1],
            "limits": (self.limits or Limits()).to_dict(),
            "n_throws": int(self.n_throws),
            "time_s": float(self.time_s),
            "plane": self.plane,
        }
        if self.method == "exact":
            out["n_solutions"] = int(self.n_solutions)
            out["selection"] = self.selection
            if self.solutions is not None:
                out["solutions"] = [[float(x) for x in s] for s in self.solutions]
        if self.history is not None:
            out["J_history"] = [_num(x) for x in self.history]
        return out


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def verify_plan(
    weights: Sequence[float] | np.ndarray,
    target: Target,
    params: RobotParams,
    plane: str,
    tolerance: Tolerance,
    gains: Gains | None = None,
    options: EngineOptions | None = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    limits: Limits | None = None,
) -> tuple[ThrowResult, np.ndarray, np.ndarray, float, bool]:
    """Simulate weights again from scratch and judge them (and the command against ``limits``).

    Returns
    -------
    throw : ThrowResult
    achieved : (3,) v m/s, direction deg, omega deg/s (NaN if not released)
    errors : (3,) achieved - target
    J : float
    ok : bool
        Released, within tolerance on every set variable, and no re-contact / slip unless allowed.
    """
    throw = simulate(np.asarray(weights, dtype=float), params, plane, options)
    if throw.release is None:
        achieved = np.full(3, math.nan)
    else:
        rel = throw.release
        achieved = np.array([rel.v, rel.direction_deg, rel.omega_deg_s])
    errors = release_errors(achieved, target)
    J = float(criterion(achieved, target, gains))
    ok = bool(
        throw.release is not None
        and np.all(np.abs(errors) <= tolerance.as_array())
        and (allow_recontact or not throw.recontact)
        and (allow_slip or not throw.slip)
        and (limits is None or family_of(params).feasible(np.asarray(weights, dtype=float)[None], limits)[0])
    )
    if throw.release is None:
        errors = np.full(3, math.nan)
    return throw, achieved, errors, J, ok


def project_weights(family: TorqueFamily, W: np.ndarray) -> np.ndarray | None:
    """Weights of the base robot's own command (``family.base``) projected into ``family``.

    The family's weights are fitted by least squares to each command's torque on 1,001 times
    over [0, t_end] (the basis at the family's default, :meth:`~TorqueFamily.initial`); a
    base-family command of the same N maps exactly.  Returns (k, family.size) parameter
    vectors clipped into the family's box, or None when ``W`` does not fit the base robot.
    """
    from pitchbot.torque import torque_profile

    W = np.atleast_2d(np.asarray(W, dtype=float))
    base_robot = family.base
    if base_robot.torque_gain == 0 or base_robot.n_weights != W.shape[1]:
        return None
    t = np.linspace(0.0, base_robot.t_end, 1001)
    x0 = family.initial()
    robot0 = family.robot(x0)
    B = np.column_stack([torque_profile(e, robot0, t) for e in np.eye(family.n_basis)])
    G = np.column_stack([torque_profile(e, base_robot, t) for e in np.eye(base_robot.n_weights)])
    fit = np.linalg.lstsq(B, G, rcond=None)[0]  # (n_family, n_base): weights of each base function
    Xp = np.tile(x0, (len(W), 1))
    Xp[:, : family.n_basis] = W @ fit.T
    return np.clip(Xp, family.lower, family.upper)


def scale_into_limits(family: TorqueFamily, X: np.ndarray, limits: Limits) -> np.ndarray:
    """The vectors of ``X`` whose command exceeds ``limits``, weights scaled by one factor each to
    0.999 of the limit (the basis kept): a start inside the constraint, (k', size)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    pk = family.peaks_many(X)
    f = np.ones(len(X))
    if limits.tau_max is not None:
        f = np.minimum(f, 0.999 * limits.tau_max / np.maximum(pk[:, 0], 1e-300))
    if limits.tau_rate_max is not None:
        f = np.minimum(f, 0.999 * limits.tau_rate_max / np.maximum(pk[:, 1], 1e-300))
    over = f < 1.0
    Xs = X[over].copy()
    Xs[:, : family.n_basis] *= f[over, None]
    return np.clip(Xs, family.lower, family.upper)


def family_seeds(
    family: TorqueFamily,
    plane: str = "horizontal",
    target: Target | None = None,
    base_seeds: Seeds | None = None,
    n_random: int = 2000,
    n_project: int = 200,
    seed: int | np.random.Generator | None = 0,
    options: EngineOptions | None = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    limits: Limits | None = None,
    gains: Gains | None = None,
) -> Seeds:
    """Seeds for a torque family without an atlas of its own: simulated, released ones kept.

    Two sources, all simulated with the family's evaluator (limits applied):

    * ``n_project`` throws of ``base_seeds`` (an atlas of the base robot's own family, e.g. the
      paper's grid) nearest to ``target``, each projected into the family: the family's
      weights fitted by least squares to the seed's torque command on 1,001 times over
      [0, t_end] (the basis at the family's default); a base-family throw of the same N
      maps exactly;
    * with ``limits``, the projected seeds above them scaled down (weights times one factor)
      to 0.999 of the limit;
    * ``n_random`` vectors drawn uniformly from the family's box (``seed``).

    Returns
    -------
    Seeds
        Parameter vectors of the family (k, family.size) with their release values.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    parts = []
    if base_seeds is not None and len(base_seeds) and n_project > 0:
        near = base_seeds.nearest(target, n_project, gains) if target is not None else base_seeds
        Xp = project_weights(family, near.weights)
        if Xp is not None:
            parts.append(Xp)
            if limits is not None and limits.active:
                # projected seeds above the limits, scaled down into them (a start for the constrained solve)
                Xs = scale_into_limits(family, Xp, limits)
                if len(Xs):
                    parts.append(Xs)
    if n_random > 0:
        parts.append(family.sample(rng, n_random))
    if not parts:
        return Seeds(np.zeros((0, family.size)), np.zeros((0, 3)))
    X = np.vstack(parts)
    ev = Evaluator(family.robot0, plane, options, allow_recontact, allow_slip, family=family, limits=limits)
    vals, valid, status = ev(X)
    return Seeds(X[valid], vals[valid], status[valid])
