"""``pitchbot calibrate --throws``: robot parameters from measured throws by weighted least squares.

Evidence: one measured throw a row, the weights it was thrown with and what was measured after
release (``pitchbot measure --json`` gives these names): speed ``v`` (m/s), direction
``direction_deg`` (deg, atan2 of the velocity in [0, 360)) and spin ``omega_deg_s`` (deg/s,
positive clockwise), optionally with their standard errors ``v_se``, ``direction_se_deg``,
``omega_se_deg_s`` (also accepted: ``direction_se``, ``omega_se``); without them the errors of
:data:`DEFAULT_SE` are assumed.

Model: each throw simulated by the fast engine (one batch a parameter vector) on the robot with
the fitted parameters set.  Residuals, one triple a throw, are (simulated - measured) / se; the
direction difference is wrapped into [-180, 180) deg.  A throw the candidate robot does not
release (or releases only after the end of the command) gets the residual :data:`MISS` (in
standard errors) in each of its three entries, finite, so that the optimiser is pushed back
rather than stopped; a throw whose release *mode* flips (finger-link to fingertip, say) between
two candidates is only a kink in the residuals, and the Jacobian at the optimum is taken on the
side of the optimum's own modes (one-sided where a central difference would straddle a flip).

Fit: :func:`scipy.optimize.least_squares` (trust-region reflective) in variables scaled to the
bounds ([0, 1] each), from several starts: the robot's own values (clipped into the bounds) and
``starts - 1`` points drawn uniformly in the bounds from ``numpy.random.default_rng(seed)``; the
best cost wins.  Bounds default to :func:`default_bounds` (a factor 3 either side of the start,
``0 .. 0.05`` for the joint's friction, within ``pitchbot.params.PARAM_RANGES``).

Uncertainty: the measured standard errors are taken as true (absolute), so the covariance of
the fitted values is (J^T J)^-1 with J the Jacobian of the weighted residuals in SI units (central
differences at the optimum, step 1e-6 of each bound width); standard errors are the square roots
of its diagonal and correlations its normalised entries.  *Identifiable* means: at least as many
measured numbers as parameters, a Jacobian of full rank (condition number of the columns scaled to
the fitted values below :data:`MAX_CONDITION`), and no pair of parameters correlated beyond
:data:`MAX_CORRELATION`; otherwise ``identifiable`` is false and the message names what cannot be
told apart (the fitted values are then one of many that fit equally well).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pitchbot.params import (
    CANONICAL_NAMES,
    PARAM_RANGES,
    ParameterError,
    RobotParams,
    check_plane,
    params_to_toml,
)

__all__ = [
    "DEFAULT_SE",
    "FIT_NAMES",
    "MISS",
    "CalibrationResult",
    "Throws",
    "calibrate_throws",
    "default_bounds",
    "read_throws_csv",
]

#: Parameters ``--fit`` may name (the scalar physical ones; the torque basis and g, t_end not).
FIT_NAMES: tuple[str, ...] = (
    "L", "torque_gain", "I1", "I2", "joint_damping", "joint_friction", "m1", "m2", "d", "r_g1", "r",
    "theta0", "l0", "mu", "mu_static",
)  # fmt: skip
#: Standard errors assumed when the file has none: v m/s, direction deg, omega deg/s.
DEFAULT_SE: dict[str, float] = {"v": 1e-3, "direction_deg": 0.05, "omega_deg_s": 1.0}
#: Residual, in standard errors, of each variable of a throw the candidate robot does not release.
MISS = 1e3
#: Largest condition number of the scaled Jacobian of an identifiable fit.
MAX_CONDITION = 1e6
#: Largest |correlation| of two parameters of an identifiable fit.
MAX_CORRELATION = 0.995
#: Largest number of throws in one file.
MAX_THROWS = 100_000

VARIABLES = ("v", "direction_deg", "omega_deg_s")
UNITS = {"v": "m/s", "direction_deg": "deg", "omega_deg_s": "deg/s"}
_SE_NAMES = {
    "v": ("v_se",),
    "direction_deg": ("direction_se_deg", "direction_se"),
    "omega_deg_s": ("omega_se_deg_s", "omega_se"),
}
# bounds of parameters that start at zero (no natural factor), SI
_ZERO_START_HI = {"joint_damping": 0.05, "joint_friction": 0.05, "theta0": 0.5, "torque_gain": 1.0}


@dataclass(frozen=True)
class Throws:
    """Measured throws: weights (n, n_weights) and per-throw values and standard errors.

    Attributes
    ----------
    weights : (n, n_weights) float
    v, v_se : (n,) float, m/s
    direction_deg, direction_se : (n,) float, deg
    omega_deg_s, omega_se : (n,) float, deg/s (clockwise positive)
    """

    weights: np.ndarray
    v: np.ndarray
    direction_deg: np.ndarray
    omega_deg_s: np.ndarray
    v_se: np.ndarray
    direction_se: np.ndarray
    omega_se: np.ndarray

    def __post_init__(self) -> None:
        n = self.weights.shape[0]
        for name in ("v", "direction_deg", "omega_deg_s", "v_se", "direction_se", "omega_se"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n,):
                raise ParameterError(
                    f"throws: {name} has {a.size} values for {n} throws; allowed: one a throw"
                )
            if not np.all(np.isfinite(a)):
                raise ParameterError(
                    f"throws: {name} has a value that is not a finite number; allowed: finite numbers"
                )
            if name.endswith("_se") and np.any(a <= 0):
                raise ParameterError(f"throws: {name} has a value <= 0; allowed: standard errors > 0")
            object.__setattr__(self, name, a)
        if n == 0:
            raise ParameterError("throws: no throws; allowed: at least one measured throw")

    @property
    def n(self) -> int:
        """Number of throws."""
        return int(self.weights.shape[0])

    @classmethod
    def from_arrays(
        cls,
        weights: np.ndarray,
        v: Sequence[float],
        direction_deg: Sequence[float],
        omega_deg_s: Sequence[float],
        v_se: Sequence[float] | float | None = None,
        direction_se: Sequence[float] | float | None = None,
        omega_se: Sequence[float] | float | None = None,
    ) -> Throws:
        """Throws from arrays; a standard error left out (None) is :data:`DEFAULT_SE`'s."""
        w = np.atleast_2d(np.asarray(weights, dtype=float))
        n = w.shape[0]

        def se(x: Any, key: str) -> np.ndarray:
            return np.broadcast_to(np.asarray(DEFAULT_SE[key] if x is None else x, dtype=float), (n,)).copy()

        return cls(
            w, np.asarray(v, float), np.asarray(direction_deg, float), np.asarray(omega_deg_s, float),
            se(v_se, "v"), se(direction_se, "direction_deg"), se(omega_se, "omega_deg_s"),
        )  # fmt: skip


def read_throws_csv(path: str | Path, n_weights: int) -> Throws:
    """Measured throws from a CSV file with a header row.

    Columns (any order, others ignored): ``w1 .. wN`` (N = ``n_weights``), ``v`` m/s,
    ``direction_deg`` deg, ``omega_deg_s`` deg/s, and optionally ``v_se``,
    ``direction_se_deg`` (or ``direction_se``), ``omega_se_deg_s`` (or ``omega_se``).

    Raises
    ------
    ParameterError
        A missing column, a value that is not a finite number, a standard error <= 0, no rows.
    """
    path = str(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError:
        raise ParameterError(f"--throws file {path!r} is not UTF-8 text; allowed: a CSV file") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise ParameterError(f"--throws file {path!r} is empty; allowed: a CSV file with a header row")
    header = [c.strip() for c in rows[0]]
    wanted = [f"w{i + 1}" for i in range(n_weights)] + list(VARIABLES)
    missing = [c for c in wanted if c not in header]
    if missing:
        raise ParameterError(
            f"--throws file {path!r} has no column {', '.join(missing)}; allowed: a header with "
            f"{', '.join(wanted)} (and optionally v_se, direction_se_deg, omega_se_deg_s)"
        )
    body = rows[1:]
    if not body:
        raise ParameterError(f"--throws file {path!r} has a header but no throws; allowed: one throw a row")
    if len(body) > MAX_THROWS:
        raise ParameterError(f"--throws file {path!r} has {len(body)} throws; allowed: at most {MAX_THROWS}")
    col = {name: header.index(name) for name in header}

    def column(name: str) -> np.ndarray:
        j = col[name]
        out = np.empty(len(body))
        for i, row in enumerate(body):
            text = row[j].strip() if j < len(row) else ""
            try:
                x = float(text)
            except ValueError:
                x = math.nan
            if not math.isfinite(x):
                raise ParameterError(
                    f"--throws file {path!r} row {i + 2} column {name} = {text!r} is not a finite number; "
                    "allowed: finite numbers"
                )
            out[i] = x
        return out

    w = np.column_stack([column(f"w{i + 1}") for i in range(n_weights)])
    values = {k: column(k) for k in VARIABLES}
    ses: dict[str, np.ndarray | None] = {}
    for key, names in _SE_NAMES.items():
        name = next((c for c in names if c in col), None)
        ses[key] = None if name is None else column(name)
        if name is not None and np.any(ses[key] <= 0):  # type: ignore[operator]
            i = int(np.argmax(ses[key] <= 0))  # type: ignore[operator]
            raise ParameterError(
                f"--throws file {path!r} row {i + 2} column {name} = {ses[key][i]:g} is not > 0; "  # type: ignore[index]
                "allowed: standard errors > 0"
            )
    return Throws.from_arrays(
        w, values["v"], values["direction_deg"], values["omega_deg_s"],
        ses["v"], ses["direction_deg"], ses["omega_deg_s"],
    )  # fmt: skip


def _start_value(params: RobotParams, name: str) -> float:
    if name == "I1":
        return params.I1_value
    if name == "I2":
        return params.I2_value
    if name == "mu_static":
        return params.mu_static_value
    return float(getattr(params, name))


def default_bounds(params: RobotParams, name: str) -> tuple[float, float]:
    """Default search bounds of a parameter, SI: a factor 3 either side of the robot's value,
    0 .. 0.05 for joint_damping / joint_friction at 0, within ``PARAM_RANGES``."""
    x = _start_value(params, name)
    rng = PARAM_RANGES[name]
    if name == "theta0":
        lo, hi = x - 0.5, x + 0.5
    elif x == 0.0:
        lo, hi = (0.0, _ZERO_START_HI.get(name, 1.0))
    elif not math.isfinite(x):
        raise ParameterError(
            f"--fit {name}: the robot's {name} is {x}; allowed: a finite start (--set {name}=...)"
        )
    else:
        lo, hi = sorted((x / 3.0, x * 3.0))
    if rng.lo is not None:
        lo = max(lo, rng.lo)
    if rng.hi is not None:
        hi = min(hi, rng.hi)
    return float(lo), float(hi)


def check_bounds(name: str, lo: float, hi: float) -> tuple[float, float]:
    """``(lo, hi)`` if a valid bound of ``name`` (finite, lo < hi, inside PARAM_RANGES).

    Raises ParameterError otherwise."""
    rng = PARAM_RANGES[name]
    if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
        raise ParameterError(f"--bounds {name}={lo:g}:{hi:g}; allowed: finite LO < HI")
    if (rng.lo is not None and lo < rng.lo) or (rng.hi is not None and hi > rng.hi):
        raise ParameterError(
            f"--bounds {name}={lo:g}:{hi:g} is outside the range of {name}; allowed: {rng.text}"
        )
    return lo, hi


@dataclass
class CalibrationResult:
    """The outcome of :func:`calibrate_throws` (SI units throughout).

    Attributes
    ----------
    names : tuple of str
        The fitted parameters.
    fitted, standard_errors : dict of str to float
    correlations : dict of str to dict of str to float
    residuals : list of dict
        One a throw: measured, fitted, residual (fitted - measured) and normalised residual of
        each variable, the release status and mode on the fitted robot.
    identifiable : bool
    message : str
    params : RobotParams
        The robot with the fitted values set.
    plane : str
    cost : float
        Half the sum of squared normalised residuals at the optimum.
    starts : list of dict
        Each start: its values and the cost it converged to.
    bounds : dict of str to (float, float)
    """

    names: tuple[str, ...]
    fitted: dict[str, float]
    standard_errors: dict[str, float]
    correlations: dict[str, dict[str, float]]
    residuals: list[dict[str, Any]]
    identifiable: bool
    message: str
    params: RobotParams
    plane: str
    cost: float
    starts: list[dict[str, Any]] = field(default_factory=list)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    n_evaluations: int = 0

    @property
    def config(self) -> str:
        """The fitted robot as a ``--config`` TOML text."""
        head = (
            "# calibrated by `pitchbot calibrate --throws` from "
            f"{len(self.residuals)} throws: "
            + ", ".join(f"{k} = {v:.6g} +- {self.standard_errors[k]:.2g}" for k, v in self.fitted.items())
            + ("" if self.identifiable else " (NOT identifiable: " + self.message + ")")
            + "\n"
        )
        return head + params_to_toml(self.params, self.plane)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``calibrate --throws --json``."""
        return {
            "fitted": dict(self.fitted),
            "standard_errors": dict(self.standard_errors),
            "correlations": {k: dict(v) for k, v in self.correlations.items()},
            "residuals": [dict(r) for r in self.residuals],
            "identifiable": bool(self.identifiable),
            "message": self.message,
            "config": self.config,
            "cost": self.cost,
            "chi2_per_dof": self.chi2_per_dof,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "starts": self.starts,
            "plane": self.plane,
            "n_evaluations": self.n_evaluations,
        }

    @property
    def chi2_per_dof(self) -> float | None:
        """Sum of squared normalised residuals over (3 n - k); None without degrees of freedom."""
        dof = 3 * len(self.residuals) - len(self.names)
        return None if dof <= 0 else 2.0 * self.cost / dof

    def figure(self) -> Any:
        """Measured against fitted, one panel a variable, with error bars (a bare figure)."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11, 3.8), layout="constrained")
        axes = fig.subplots(1, 3)
        for ax, key in zip(axes, VARIABLES, strict=True):
            meas = np.array([r[key] for r in self.residuals], dtype=float)
            fit = np.array([np.nan if r[key + "_fit"] is None else r[key + "_fit"] for r in self.residuals])
            se = np.array([r[key + "_se"] for r in self.residuals], dtype=float)
            ax.errorbar(meas, fit, xerr=se, fmt="o", ms=4, capsize=2, label="throws")
            finite = np.concatenate([meas, fit[np.isfinite(fit)]])
            lo, hi = float(np.min(finite)), float(np.max(finite))
            pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi) * 0.01, 1e-3)
            ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=0.8, label="fitted = measured")
            ax.set_xlabel(f"measured {key} [{UNITS[key]}]")
            ax.set_ylabel(f"fitted robot {key} [{UNITS[key]}]")
            ax.set_title(key)
        axes[0].legend(fontsize=8)
        fitted = ", ".join(f"{k} = {v:.4g} ± {self.standard_errors[k]:.1g}" for k, v in self.fitted.items())
        fig.suptitle(("" if self.identifiable else "NOT identifiable: ") + fitted, fontsize=9)
        return fig

    def plot(self, path: str | Path | None = None) -> Any:
        """The figure of :meth:`figure`, saved to ``path`` (png, svg, pdf) when given."""
        from pitchbot.plots import shown

        return shown(self.figure(), path, dpi=110)


def _robot(base: RobotParams, names: Sequence[str], x: np.ndarray) -> RobotParams:
    return base.replace(**{n: float(v) for n, v in zip(names, x, strict=True)})


def _wrap(d: np.ndarray) -> np.ndarray:
    return (d + 180.0) % 360.0 - 180.0


def calibrate_throws(
    throws: Throws,
    fit: Sequence[str],
    base: RobotParams | None = None,
    plane: str = "horizontal",
    bounds: Mapping[str, tuple[float, float]] | None = None,
    starts: int = 4,
    seed: int = 0,
    options: Any = None,
    progress: Callable[[int, int, str], None] | None = None,
    max_evaluations: int = 400,
) -> CalibrationResult:
    """Fit robot parameters to measured throws by weighted least squares.

    Parameters
    ----------
    throws : Throws
        The measured throws.
    fit : sequence of str
        Parameters to fit (:data:`FIT_NAMES`), SI units.
    base : RobotParams, optional
        The robot whose other values are kept and whose fitted values are the first start
        (default: the built-in robot of ``plane``).
    plane : {"horizontal", "vertical"}
    bounds : mapping of str to (lo, hi), optional
        Bounds of some fitted parameters, SI (default :func:`default_bounds`).
    starts : int
        Number of starts (the robot's own values, then seeded uniform draws in the bounds).
    seed : int
        Seed of ``numpy.random.default_rng`` for the starts.
    options : EngineOptions, optional
        Engine settings of the simulations.
    progress : callable(done, total, what), optional
        Called after each start.
    max_evaluations : int
        Largest number of residual evaluations (batches) per start.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ParameterError
        An unknown or repeated name, bounds outside the parameter's range, weights of the wrong size.
    """
    from scipy.optimize import least_squares

    from pitchbot.params import default_params
    from pitchbot.simulate import BatchSimulator, release_values

    check_plane(plane)
    base = base or default_params(plane)
    names = tuple(fit)
    if not names:
        raise ParameterError(f"--fit names no parameter; allowed: one or more of {', '.join(FIT_NAMES)}")
    for n in names:
        if n not in FIT_NAMES:
            extra = " (not fitted)" if n in CANONICAL_NAMES else ""
            raise ParameterError(f"--fit {n!r}{extra} is not allowed; allowed: {', '.join(FIT_NAMES)}")
    if len(set(names)) != len(names):
        raise ParameterError(f"--fit {' '.join(names)} names a parameter twice; allowed: each once")
    if throws.weights.shape[1] != base.n_weights:
        raise ParameterError(
            f"throws have {throws.weights.shape[1]} weights; allowed: {base.n_weights} (the robot's basis)"
        )
    bounds = dict(bounds or {})
    for n in bounds:
        if n not in names:
            raise ParameterError(
                f"--bounds {n}: not fitted; allowed: bounds of the --fit names {', '.join(names)}"
            )
    lo = np.empty(len(names))
    hi = np.empty(len(names))
    for i, n in enumerate(names):
        lo[i], hi[i] = check_bounds(n, *bounds[n]) if n in bounds else default_bounds(base, n)
    width = hi - lo
    meas = np.column_stack([throws.v, throws.direction_deg, throws.omega_deg_s])
    se = np.column_stack([throws.v_se, throws.direction_se, throws.omega_se])
    W = throws.weights
    n_eval = 0

    def simulate(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nonlocal n_eval
        n_eval += 1
        try:
            robot = _robot(base, names, x)
        except ParameterError:
            return np.full(meas.shape, np.nan), np.full(meas.shape[0], -1)
        _, out, _, _ = BatchSimulator(robot, plane, options).run(W)
        from pitchbot.engine import core

        v, d, om = release_values(out[:, core.O_VX], out[:, core.O_VY], out[:, core.O_SPIN])
        return np.column_stack([v, d, om]), out[:, core.O_STATUS].astype(int)

    def residual_matrix(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        sim, status = simulate(x)
        r = sim - meas
        r[:, 1] = _wrap(r[:, 1])
        r = r / se
        r[~np.isfinite(r)] = MISS
        return r, status

    def fun(z: np.ndarray) -> np.ndarray:
        return residual_matrix(lo + np.clip(z, 0.0, 1.0) * width)[0].ravel()

    rng = np.random.default_rng(seed)
    x0 = np.array([_start_value(base, n) for n in names])
    z_starts = [np.clip((x0 - lo) / width, 0.0, 1.0)]
    for _ in range(max(1, int(starts)) - 1):
        z_starts.append(rng.uniform(0.0, 1.0, len(names)))
    best = None
    records = []
    for k, z0 in enumerate(z_starts):
        res = least_squares(
            fun, z0, bounds=(0.0, 1.0), method="trf", diff_step=1e-7, x_scale=1.0,
            max_nfev=max_evaluations, xtol=1e-12, ftol=1e-12, gtol=1e-12,
        )  # fmt: skip
        x = lo + res.x * width
        records.append(
            {
                "start": dict(zip(names, map(float, lo + z0 * width), strict=True)),
                "fitted": dict(zip(names, map(float, x), strict=True)),
                "cost": float(res.cost),
            }
        )
        if best is None or res.cost < best.cost:
            best = res
        if progress is not None:
            progress(k + 1, len(z_starts), f"start {k + 1}")
    assert best is not None
    x_best = lo + best.x * width
    r_best, status_best = residual_matrix(x_best)
    J = _jacobian(residual_matrix, x_best, lo, hi, status_best)
    fitted = dict(zip(names, map(float, x_best), strict=True))
    ses, corr, ok, message = _uncertainty(
        J, names, x_best, n_released=int(np.sum(np.all(r_best != MISS, axis=1)))
    )
    robot = _robot(base, names, x_best)
    sim, _ = simulate(x_best)
    residuals = _residual_rows(W, meas, se, sim, r_best, status_best)
    at_bound = [n for n, z in zip(names, best.x, strict=True) if z <= 1e-9 or z >= 1 - 1e-9]
    if at_bound:
        message += f"; at a bound: {', '.join(at_bound)} (widen --bounds)"
    return CalibrationResult(
        names=names, fitted=fitted, standard_errors=dict(zip(names, map(float, ses), strict=True)),
        correlations=corr,
        residuals=residuals, identifiable=ok, message=message, params=robot, plane=plane,
        cost=float(0.5 * np.sum(r_best**2)), starts=records,
        bounds={n: (float(a), float(b)) for n, a, b in zip(names, lo, hi, strict=True)}, n_evaluations=n_eval,
    )  # fmt: skip


def _jacobian(
    residual_matrix, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, status: np.ndarray
) -> np.ndarray:
    """d(normalised residuals)/dx, SI, by central differences; one-sided where a throw's status
    (release mode) differs on one side or a bound is in the way."""
    r0, _ = residual_matrix(x)
    r0 = r0.ravel()
    cols = []
    for i in range(x.size):
        h = 1e-6 * (hi[i] - lo[i])
        xp = x.copy()
        xm = x.copy()
        xp[i] = min(x[i] + h, hi[i])
        xm[i] = max(x[i] - h, lo[i])
        rp, sp = residual_matrix(xp)
        rm, sm = residual_matrix(xm)
        rp, rm = rp.ravel(), rm.ravel()
        col = (rp - rm) / (xp[i] - xm[i])
        same_p = np.repeat(sp == status, 3)
        same_m = np.repeat(sm == status, 3)
        if xp[i] > x[i]:
            col = np.where(same_p & ~same_m, (rp - r0) / (xp[i] - x[i]), col)
        if xm[i] < x[i]:
            col = np.where(same_m & ~same_p, (r0 - rm) / (x[i] - xm[i]), col)
        col[np.abs(r0) >= MISS] = 0.0
        cols.append(col)
    return np.column_stack(cols)


def _uncertainty(J: np.ndarray, names: tuple[str, ...], x: np.ndarray, n_released: int):
    """(standard errors, correlations, identifiable, message) from the Jacobian at the optimum."""
    k = len(names)
    n_numbers = 3 * n_released
    scale = np.where(x != 0.0, np.abs(x), 1.0)
    Js = J * scale  # columns per relative change of each parameter
    s = np.linalg.svd(Js, compute_uv=False) if Js.size else np.zeros(0)
    cond = math.inf if s.size == 0 or s[-1] <= 0 else float(s[0] / s[-1])
    cov_s = np.linalg.pinv(Js.T @ Js) if Js.size else np.full((k, k), np.nan)
    cov = cov_s * np.outer(scale, scale)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    d = np.sqrt(np.clip(np.diag(cov_s), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        c = cov_s / np.outer(d, d)
    corr = {
        a: {b: (float(c[i, j]) if np.isfinite(c[i, j]) else None) for j, b in enumerate(names)}
        for i, a in enumerate(names)
    }
    problems = []
    if n_numbers < k:
        problems.append(
            f"{n_released} released throw{'s' if n_released != 1 else ''} "
            f"give{'s' if n_released == 1 else ''} {n_numbers} numbers for {k} parameters"
        )
    if not math.isfinite(cond) or cond > MAX_CONDITION:
        problems.append(
            f"the Jacobian is (nearly) rank deficient (condition number {cond:.3g} > {MAX_CONDITION:g})"
        )
    worst = None
    for i in range(k):
        for j in range(i + 1, k):
            if (
                np.isfinite(c[i, j])
                and abs(c[i, j]) > MAX_CORRELATION
                and (worst is None or abs(c[i, j]) > worst[2])
            ):
                worst = (names[i], names[j], abs(float(c[i, j])), float(c[i, j]))
    if worst is not None:
        problems.append(
            f"{worst[0]} and {worst[1]} are correlated {worst[3]:+.4f} (> {MAX_CORRELATION}): these throws "
            "determine only a combination of them"
        )
    if problems:
        message = (
            "not identifiable: "
            + "; ".join(problems)
            + "; add throws that differ more (other weights, other release modes) or fit fewer parameters"
        )
        return se, corr, False, message
    rel = ", ".join(
        f"{n} {100 * e / abs(v):.2g} %" if v != 0 else f"{n} +- {e:.2g}"
        for n, e, v in zip(names, se, x, strict=True)
    )
    return (
        se,
        corr,
        True,
        f"identifiable: {k} parameters from {n_numbers} numbers; relative standard errors {rel}",
    )


def _residual_rows(W, meas, se, sim, r, status) -> list[dict[str, Any]]:
    from pitchbot.hybrid import Status

    rows = []
    for i in range(W.shape[0]):
        row: dict[str, Any] = {"throw": i + 1, "weights": [float(x) for x in W[i]]}
        try:
            row["status"] = Status(int(status[i])).name.lower().replace("_", "-")
        except ValueError:
            row["status"] = "invalid-robot"
        for j, key in enumerate(VARIABLES):
            fit = float(sim[i, j])
            row[key] = float(meas[i, j])
            row[key + "_se"] = float(se[i, j])
            row[key + "_fit"] = fit if math.isfinite(fit) else None
            diff = fit - float(meas[i, j])
            if key == "direction_deg":
                diff = float(_wrap(np.array(diff)))
            row[key + "_residual"] = diff if math.isfinite(diff) else None
            row[key + "_normalised"] = float(r[i, j])
        rows.append(row)
    return rows
