"""Torque families behind one interface (issue 12, beyond the paper's four fixed Gaussians).

A *family* maps a parameter vector ``x`` (names, units and box bounds known) to a robot
(:class:`~pitchbot.params.RobotParams`, which carries the basis: ``torque_family``,
``rbf_centers``, ``rbf_widths``, ``spline_n``) and the weights the engine multiplies
with that basis.  The engine evaluates every family through its ``w``/``basis``
arrays (:func:`pitchbot.torque.make_basis`), so a robot and weights are all a throw needs:
the plan file of ``pitchbot plan --export`` records them, and ``pitchbot simulate --plan``
reproduces the throw from the file alone.

Families
--------
``RBFFamily(n_basis, free_centers=False, free_widths=False)``
    tau(t) = torque_gain * sum_i w_i exp(-(t - c_i)^2 / (2 sigma_i^2)), 0 <= t <= t_end.
    ``x = (w_1..w_N [, c_1..c_N s] [, sigma_1..sigma_N s])``.  With the base robot's own
    count (4 by default) the fixed centres and widths are the base robot's (the paper's
    2/7..5/7 s, 0.08 s: bit for bit today's command); for another N they are
    c_i = (i + 1) t_end / (N + 3), sigma = 0.56 t_end / (N + 3) (the paper's layout, scaled).
    Bounds: w_1 in [0, 1], w_2..w_N in [-1, 1] (the paper's grid); centres in
    [0, t_end]; widths in [0.02, 0.3] t_end.
``SplineFamily(n_basis)``
    tau(t) = torque_gain * sum_i c_i B_i(t), B_i the N cubic B-splines of the clamped
    knot vector with N - 3 uniform intervals on [0, t_end] (breakpoints ``knots_s``), so
    tau(0) = torque_gain c_1 and tau(t_end) = torque_gain c_N.  ``x = (c_1..c_N)``, bounds
    c_1 in [0, 2] (the first push goes into the disk, as the paper's w_1 >= 0), c_2..c_N in
    [-2, 2] (weight units, as the RBF weights: N m per torque_gain).  N from 4 to 32.
    (A command that starts at exactly 0 N m is a degenerate start: the disk sits at rest
    with zero contact force, and the engine takes that as a candidate release; the family
    starts at torque_gain c_1 instead, a switch-on step like the RBF command's.)

Every family gives :meth:`~TorqueFamily.peaks` (largest abs(tau) N m and abs(dtau/dt) N m/s over
[0, t_end]): exact for the spline (piecewise cubic: end points and the roots of the
derivative), for Gaussians a grid maximum plus a rigorous bound on what lies between grid
points (so ``peaks(x)[0] <= tau_max`` guarantees the true peak is within the limit).
The steps at t = 0 and t_end (where the RBF command switches on and off; the spline has
none) are not counted as rates.

Using a family in a planner
---------------------------
>>> from pitchbot.families import family_from_options, Limits
>>> fam = family_from_options("spline", n_basis=8)          # or RBFFamily(4, free_centers=True)
>>> robot, w = fam.split(fam.initial())                      # robot with the basis, weights
>>> from pitchbot.plan import plan, Target
>>> # res = plan(Target(1.23, 195.0, 868.4), seeds, family=fam, limits=Limits(tau_max=0.05))
>>> # res.params (the robot of the planned command) and res.weights reproduce it;
>>> # res.x is the family's parameter vector, res.family the family.

Seeds for a family that has no atlas: :func:`pitchbot.plan.family_seeds` (random samples
of the box, seeded, simulated, released kept).  :func:`family_of` gives the fixed-basis
family of a robot (``family_of(RobotParams())`` is the paper's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pitchbot.params import RBF_COUNT, SPLINE_COUNT, ParameterError, RobotParams

__all__ = [
    "FAMILIES",
    "N_BASIS_MAX",
    "Limits",
    "RBFFamily",
    "SplineFamily",
    "TorqueFamily",
    "bspline_design",
    "family_from_options",
    "family_of",
]

FAMILIES = ("rbf", "spline")
#: Largest number of basis functions of any family.
N_BASIS_MAX = int(RBF_COUNT.hi)
#: Widths of free-width Gaussians, as fractions of t_end.
WIDTH_BOUNDS = (0.02, 0.3)
#: Coefficient bound of the spline family (weight units).
SPLINE_BOUND = 2.0
#: Largest coefficient bound a spline family may be given (``--spline-bound``).
SPLINE_BOUND_MAX = 100.0
#: Grid points per smallest width (RBF peaks): spacing sigma_min / PEAK_GRID.
PEAK_GRID = 40


@dataclass(frozen=True)
class Limits:
    """Limits on a torque command, enforced as constraints by the planners.

    Parameters
    ----------
    tau_max : float or None, N m
        Largest allowed peak abs(tau) over [0, t_end] (None: no limit).
    tau_rate_max : float or None, N m/s
        Largest allowed peak abs(dtau/dt) over [0, t_end] (None: no limit).
    """

    tau_max: float | None = None
    tau_rate_max: float | None = None

    def __post_init__(self) -> None:
        for name in ("tau_max", "tau_rate_max"):
            x = getattr(self, name)
            if x is not None and not (math.isfinite(x) and x > 0):
                unit = "N m" if name == "tau_max" else "N m/s"
                raise ParameterError(f"{name} = {x!r} is not allowed; allowed: a number > 0 ({unit})")

    @property
    def active(self) -> bool:
        return self.tau_max is not None or self.tau_rate_max is not None

    def ok(self, peak: float, rate: float) -> bool:
        """True when the peaks (N m, N m/s) are within the limits."""
        return (self.tau_max is None or peak <= self.tau_max) and (
            self.tau_rate_max is None or rate <= self.tau_rate_max
        )

    def to_dict(self) -> dict[str, float | None]:
        return {"tau_max_Nm": self.tau_max, "tau_rate_max_Nm_s": self.tau_rate_max}


class TorqueFamily:
    """A torque family: parameter vector, bounds, robot and weights of a vector, peaks.

    Attributes
    ----------
    name : str
        "rbf" or "spline".
    n_basis : int
        Number of basis functions (= number of weights).
    base : RobotParams
        The robot the family is built on (its basis fields are replaced by the family's).
    names, units : tuple of str
        One per entry of the parameter vector.
    lower, upper : ndarray
        Box bounds of the parameter vector.
    fixed_basis : bool
        True when only weights vary (every vector gives the same robot :attr:`robot0`).
    """

    name: str = ""

    def __init__(self, base: RobotParams | None, n_basis: int) -> None:
        self.base = base or RobotParams()
        self.n_basis = int(n_basis)
        self.names: tuple[str, ...] = ()
        self.units: tuple[str, ...] = ()
        self.lower = np.zeros(0)
        self.upper = np.zeros(0)
        self.fixed_basis = True
        self.robot0 = self.base

    # ----------------------------------------------------------- interface
    @property
    def size(self) -> int:
        """Length of the parameter vector."""
        return len(self.names)

    def robot(self, x: np.ndarray) -> RobotParams:
        """The robot (with this family's basis) of parameter vector ``x``."""
        raise NotImplementedError

    def weights(self, x: np.ndarray) -> np.ndarray:
        """The weights of ``x`` (its first ``n_basis`` entries); works on (k, size) too."""
        return np.asarray(x, dtype=float)[..., : self.n_basis]

    def split(self, x: np.ndarray) -> tuple[RobotParams, np.ndarray]:
        """(robot, weights) of one parameter vector."""
        x = self.check(x)
        return self.robot(x), self.weights(x).copy()

    def initial(self) -> np.ndarray:
        """A parameter vector inside the bounds (weights 0.5 / 0, basis at its default)."""
        raise NotImplementedError

    def vector(self, robot: RobotParams, weights: np.ndarray) -> np.ndarray:
        """The parameter vector of a robot of this family and its weights (inverse of :meth:`split`)."""
        raise NotImplementedError

    def peaks(self, x: np.ndarray) -> tuple[float, float]:
        """(peak abs(tau) N m, peak abs(dtau/dt) N m/s) of the command of ``x`` over [0, t_end]."""
        robot, w = self.split(x)
        return command_peaks(robot, w)

    def peaks_many(self, X: np.ndarray) -> np.ndarray:
        """Peaks of many parameter vectors (k, size): (k, 2) of (N m, N m/s); vectorised for a fixed basis."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if self.fixed_basis:
            return np.column_stack(command_peaks_many(self.robot0, self.weights(X)))
        return np.array([self.peaks(x) for x in X]).reshape(-1, 2)

    def feasible(self, X: np.ndarray, limits: Limits | None) -> np.ndarray:
        """(k,) bool: the commands of X (k, size) are within ``limits`` (all True without limits)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if limits is None or not limits.active:
            return np.ones(len(X), dtype=bool)
        pk = self.peaks_many(X)
        ok = np.ones(len(X), dtype=bool)
        if limits.tau_max is not None:
            ok &= pk[:, 0] <= limits.tau_max
        if limits.tau_rate_max is not None:
            ok &= pk[:, 1] <= limits.tau_rate_max
        return ok

    def describe(self, x: np.ndarray) -> dict[str, Any]:
        """The whole command as JSON: family, gain and its own keys (issue 12's ``torque`` object)."""
        robot, w = self.split(x)
        return command_dict(robot, w)

    def check(self, x: Any) -> np.ndarray:
        """``x`` as a finite float vector of the right length (the robot checks the basis values)."""
        a = np.asarray(x, dtype=float)
        if a.shape != (self.size,):
            raise ParameterError(
                f"{self.name} parameter vector has shape {a.shape}; allowed: {self.size} numbers "
                f"({', '.join(self.names[:6])}{', ...' if self.size > 6 else ''})"
            )
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.argmax(bad))
            raise ParameterError(f"{self.names[i]} = {float(a[i])!r}; allowed: a finite number")
        return a

    def bounds_with(self, lower: Any, upper: Any) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Box bounds of the whole vector with the weights' part replaced by ``lower``/``upper``.

        For the CLI's ``--bounds`` (one pair per weight): the basis parameters keep the family's bounds.
        """
        lo, hi = self.lower.copy(), self.upper.copy()
        lo[: self.n_basis] = np.asarray(lower, dtype=float)
        hi[: self.n_basis] = np.asarray(upper, dtype=float)
        return tuple(lo), tuple(hi)

    def sample(self, rng: np.random.Generator, k: int) -> np.ndarray:
        """``k`` parameter vectors drawn uniformly from the box (seeded), shape (k, size)."""
        return self.lower + (self.upper - self.lower) * rng.random((int(k), self.size))

    def to_dict(self) -> dict[str, Any]:
        """The family's settings (JSON)."""
        return {"family": self.name, "n_basis": self.n_basis}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self.to_dict().items())})"


def _paper_layout(n: int, t_end: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    centers = tuple((i + 1) * t_end / (n + 3) for i in range(1, n + 1))
    widths = (0.56 * t_end / (n + 3),) * n
    return centers, widths


class RBFFamily(TorqueFamily):
    """The paper's Gaussian family, any N, centres and widths fixed or free (module docstring).

    Parameters
    ----------
    n_basis : int, optional
        Number of Gaussians (1 to 32; default: the base robot's, 4).
    base : RobotParams, optional
        Robot (default the built-in one); its ``rbf_centers``/``rbf_widths`` are the fixed
        basis when ``n_basis`` equals their count.
    free_centers, free_widths : bool
        Centres (s) / widths (s) join the parameter vector.
    centers, widths : sequence of float, s, optional
        Fixed (or starting) basis instead of the default layout.
    """

    name = "rbf"

    def __init__(
        self,
        n_basis: int | None = None,
        base: RobotParams | None = None,
        free_centers: bool = False,
        free_widths: bool = False,
        centers: Any = None,
        widths: Any = None,
    ) -> None:
        base = base or RobotParams()
        n = len(base.rbf_centers) if n_basis is None else int(n_basis)
        if not RBF_COUNT.lo <= n <= RBF_COUNT.hi:
            raise ParameterError(f"--n-basis {n} is not allowed for rbf; allowed: {RBF_COUNT.text}")
        super().__init__(base, n)
        t_end = base.t_end
        if centers is None or widths is None:
            if base.torque_family == "rbf" and len(base.rbf_centers) == n:
                c0, s0 = base.rbf_centers, base.rbf_widths
            else:
                c0, s0 = _paper_layout(n, t_end)
            centers = c0 if centers is None else centers
            widths = s0 if widths is None else widths
        self.centers = tuple(float(c) for c in centers)
        self.widths = tuple(float(s) for s in widths)
        if len(self.centers) != n or len(self.widths) != n:
            raise ParameterError(
                f"rbf family: {n} centres and widths needed; allowed: one per basis function"
            )
        self.free_centers = bool(free_centers)
        self.free_widths = bool(free_widths)
        wlo, whi = WIDTH_BOUNDS[0] * t_end, WIDTH_BOUNDS[1] * t_end
        if self.free_centers:
            for c in self.centers:
                if not 0.0 <= c <= t_end:
                    raise ParameterError(
                        f"rbf centre {c!r} s is outside the command window; allowed: 0 to t_end = {t_end:g} s"
                    )
        if self.free_widths:
            for s in self.widths:
                if not wlo <= s <= whi:
                    raise ParameterError(
                        f"rbf width {s!r} s is not allowed with free widths; allowed: {wlo:g} to {whi:g} s"
                    )
        self.robot0 = base.replace(torque_family="rbf", rbf_centers=self.centers, rbf_widths=self.widths)
        names = [f"w{i + 1}" for i in range(n)]
        units = ["-"] * n
        lo = [0.0] + [-1.0] * (n - 1)
        hi = [1.0] * n
        if self.free_centers:
            names += [f"c{i + 1}" for i in range(n)]
            units += ["s"] * n
            lo += [0.0] * n
            hi += [t_end] * n
        if self.free_widths:
            names += [f"sigma{i + 1}" for i in range(n)]
            units += ["s"] * n
            lo += [wlo] * n
            hi += [whi] * n
        self.names, self.units = tuple(names), tuple(units)
        self.lower, self.upper = np.array(lo), np.array(hi)
        self.fixed_basis = not (self.free_centers or self.free_widths)

    def robot(self, x: np.ndarray) -> RobotParams:
        if self.fixed_basis:
            return self.robot0
        n = self.n_basis
        x = np.asarray(x, dtype=float)
        k = n
        centers, widths = self.centers, self.widths
        if self.free_centers:
            centers = tuple(float(c) for c in x[k : k + n])
            k += n
        if self.free_widths:
            widths = tuple(float(s) for s in x[k : k + n])
        return self.robot0.replace(rbf_centers=centers, rbf_widths=widths)

    def initial(self) -> np.ndarray:
        n = self.n_basis
        parts = [np.array([0.5] + [0.0] * (n - 1))]
        if self.free_centers:
            parts.append(np.array(self.centers))
        if self.free_widths:
            parts.append(np.array(self.widths))
        return np.concatenate(parts)

    def vector(self, robot: RobotParams, weights: np.ndarray) -> np.ndarray:
        parts = [np.asarray(weights, dtype=float)]
        if self.free_centers:
            parts.append(np.array(robot.rbf_centers))
        if self.free_widths:
            parts.append(np.array(robot.rbf_widths))
        return np.concatenate(parts)

    def to_dict(self) -> dict[str, Any]:
        return {
            "family": "rbf",
            "n_basis": self.n_basis,
            "free_centers": self.free_centers,
            "free_widths": self.free_widths,
        }


class SplineFamily(TorqueFamily):
    """Clamped cubic B-spline with N coefficients on uniform knots over [0, t_end] (module docstring).

    Parameters
    ----------
    n_basis : int
        Number of coefficients (4 to 32; default 8).
    base : RobotParams, optional
    bound : float, optional
        Coefficient bound B (weight units): c_1 in [0, B], c_2..c_N in [-B, B]
        (default :data:`SPLINE_BOUND`, 2; up to :data:`SPLINE_BOUND_MAX`).

    Notes
    -----
    With few coefficients the knots are far apart (N = 8: 0.2 s on t_end = 1 s), and the
    paper's 0.08 s pulses are made only by large coefficients of alternating sign: of 12
    targets thrown by perturbed paper-family commands, spline8 misses 4 within +-2 (no
    projected atlas seed near them is valid: they re-contact; the solver stops at the box or
    at the re-contact boundary, and a local random seed search next to the target did not
    help).  Two of them plan with ``bound=4``, one only with re-contact allowed; all plan with
    N = 12 or 16 within +-2.
    """

    name = "spline"

    def __init__(self, n_basis: int = 8, base: RobotParams | None = None, bound: float | None = None) -> None:
        n = int(n_basis)
        if not SPLINE_COUNT.lo <= n <= SPLINE_COUNT.hi:
            raise ParameterError(f"--n-basis {n} is not allowed for spline; allowed: {SPLINE_COUNT.text}")
        b = SPLINE_BOUND if bound is None else float(bound)
        if not (math.isfinite(b) and 0.0 < b <= SPLINE_BOUND_MAX):
            raise ParameterError(
                f"--spline-bound {bound!r} is not allowed; allowed: a number > 0 and <= {SPLINE_BOUND_MAX:g}"
            )
        super().__init__(base, n)
        self.bound = b
        self.robot0 = self.base.replace(torque_family="spline", spline_n=n)
        self.names = tuple(f"c{i + 1}" for i in range(n))
        self.units = ("-",) * n
        self.lower = np.full(n, -b)
        self.lower[0] = 0.0
        self.upper = np.full(n, b)
        self.fixed_basis = True

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        if self.bound != SPLINE_BOUND:  # the default bound is left out (the dicts of before)
            d["bound"] = self.bound
        return d

    def robot(self, x: np.ndarray) -> RobotParams:
        return self.robot0

    def initial(self) -> np.ndarray:
        x = np.zeros(self.n_basis)
        x[0] = 0.5
        return x

    def vector(self, robot: RobotParams, weights: np.ndarray) -> np.ndarray:
        return np.asarray(weights, dtype=float).copy()


def family_of(robot: RobotParams) -> TorqueFamily:
    """The fixed-basis family of a robot: its own command, only the weights vary."""
    if robot.torque_family == "spline":
        return SplineFamily(robot.spline_n, robot)
    return RBFFamily(len(robot.rbf_centers), robot)


def family_from_options(
    name: str = "rbf",
    n_basis: int | None = None,
    free_centers: bool = False,
    free_widths: bool = False,
    base: RobotParams | None = None,
    spline_bound: float | None = None,
) -> TorqueFamily:
    """A family from the command-line options ``--family --n-basis --free-centers --free-widths
    --spline-bound``.

    Raises
    ------
    ParameterError
        An unknown family, N out of range, or free centres/widths asked of the spline.
    """
    base = base or RobotParams()
    if name not in FAMILIES:
        raise ParameterError(f"--family {name!r} is not allowed; allowed: {', '.join(FAMILIES)}")
    if name == "spline":
        if free_centers or free_widths:
            raise ParameterError(
                "--free-centers/--free-widths are not allowed with --family spline; "
                "allowed: with --family rbf "
                "(the spline's knots are uniform)"
            )
        n = base.spline_n if n_basis is None and base.torque_family == "spline" else (n_basis or 8)
        return SplineFamily(n, base, spline_bound)
    if spline_bound is not None:
        raise ParameterError("--spline-bound is not allowed with --family rbf; allowed: with --family spline")
    return RBFFamily(n_basis, base, free_centers, free_widths)


# --------------------------------------------------------------------------- evaluation
def bspline_design(n: int, t_end: float, t: np.ndarray, deriv: int = 0) -> np.ndarray:
    """Values (or derivatives) of the N cubic B-splines at ``t``, shape (len(t), N).

    Cox-de Boor on the clamped knot vector with N - 3 uniform intervals on [0, t_end]
    (knots 0, 0, 0, 0, H, 2H, ..., t_end, t_end, t_end, t_end with H = t_end / (N - 3)).
    Plain numpy, for the tables of :mod:`pitchbot.torque`; tests check it against scipy.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    k = 3
    m = n - 3
    inner = np.linspace(0.0, t_end, m + 1)
    knots = np.concatenate([[0.0] * k, inner, [t_end] * k])
    nb = len(knots) - k - 1  # = n + 2
    tc = np.clip(t, 0.0, t_end)
    # degree-0 basis: the interval [knots[j], knots[j+1]) holding t (the last closed)
    B = np.zeros((t.size, len(knots) - 1))
    idx = np.clip(np.searchsorted(knots, tc, side="right") - 1, k, k + m - 1)
    B[np.arange(t.size), idx] = 1.0
    degree_tables = [B]
    for p in range(1, k + 1):
        Bn = np.zeros((t.size, len(knots) - 1 - p))
        for j in range(len(knots) - 1 - p):
            d1 = knots[j + p] - knots[j]
            d2 = knots[j + p + 1] - knots[j + 1]
            a = (tc - knots[j]) / d1 * B[:, j] if d1 > 0 else 0.0
            b = (knots[j + p + 1] - tc) / d2 * B[:, j + 1] if d2 > 0 else 0.0
            Bn[:, j] = a + b
        B = Bn
        degree_tables.append(B)
    if deriv == 0:
        full = B
    else:
        # derivative of a B-spline of degree p: p (B_{j,p-1}/(u_{j+p}-u_j) - B_{j+1,p-1}/(u_{j+p+1}-u_{j+1}))
        def d(p: int, j: int, order: int) -> np.ndarray:
            if order == 0:
                return degree_tables[p][:, j]
            d1 = knots[j + p] - knots[j]
            d2 = knots[j + p + 1] - knots[j + 1]
            out = np.zeros(t.size)
            if d1 > 0:
                out += p / d1 * d(p - 1, j, order - 1)
            if d2 > 0:
                out -= p / d2 * d(p - 1, j + 1, order - 1)
            return out

        full = np.column_stack([d(k, j, deriv) for j in range(nb)])
    return full


#: Recent basis tables of :func:`rbf_values` (the planners ask for the same ones thousands of times).
_RBF_TABLES: dict[tuple, np.ndarray] = {}


def rbf_values(centers, widths, t: np.ndarray, deriv: int = 0) -> np.ndarray:
    """Gaussians psi_i(t) (deriv 0), psi_i' (1) or psi_i'' (2), shape (len(t), N) (read-only; the
    last 32 tables are kept)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    key = (tuple(np.asarray(centers, dtype=float).ravel()), tuple(np.asarray(widths, dtype=float).ravel()),
           int(deriv), t.tobytes())  # fmt: skip
    hit = _RBF_TABLES.get(key)
    if hit is not None:
        return hit
    out = _rbf_values(centers, widths, t, deriv)
    out.setflags(write=False)
    if len(_RBF_TABLES) >= 32:
        _RBF_TABLES.pop(next(iter(_RBF_TABLES)))
    _RBF_TABLES[key] = out
    return out


def _rbf_values(centers, widths, t: np.ndarray, deriv: int = 0) -> np.ndarray:
    t = t[:, None]
    c = np.asarray(centers, dtype=float)
    s = np.asarray(widths, dtype=float)
    u = (t - c) / s
    psi = np.exp(-0.5 * u * u)
    if deriv == 0:
        return psi
    if deriv == 1:
        return -u / s * psi
    return (u * u - 1.0) / s**2 * psi


def command_peaks(robot: RobotParams, weights: np.ndarray) -> tuple[float, float]:
    """(peak abs(tau) N m, peak abs(dtau/dt) N m/s) over [0, t_end], hold torque left out.

    Spline: exact (per knot interval, the end points and the roots of the derivative of the
    piecewise cubic, and the vertex of its quadratic derivative for the rate).  RBF: the
    maximum on a grid of spacing h <= sigma_min / 40 plus the bound M h^2 / 8 on how far a
    smooth function can rise above its grid values (M = gain sum abs(w_i) max abs(d^2 psi_i / dt^2)
    for the torque, the third derivative for the rate): an upper bound, within about 1e-4
    relative of the true peak, so a command that passes ``peak <= tau_max`` is truly within it.
    """
    pk, rt = command_peaks_many(robot, np.asarray(weights, dtype=float)[None, :])
    return float(pk[0]), float(rt[0])


def _spline_piece_matrices(n: int, t_end: float) -> np.ndarray:
    """(N - 3, 4, N): coefficients of each interval's cubic in s = (t - t_j) / H, per weight."""
    m = n - 3
    H = t_end / m
    s4 = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])
    Vinv = np.linalg.inv(np.vander(s4, 4, increasing=True))
    out = np.zeros((m, 4, n))
    for j in range(m):
        out[j] = Vinv @ bspline_design(n, t_end, j * H + s4 * H)
    return out


def command_peaks_many(robot: RobotParams, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`command_peaks` of many weight vectors (k, n_weights) of one robot: two (k,) arrays."""
    W = np.atleast_2d(np.asarray(W, dtype=float))
    gain = abs(float(robot.torque_gain))
    t_end = float(robot.t_end)
    if robot.torque_family == "spline":
        n = robot.spline_n
        H = t_end / (n - 3)
        A = np.einsum("jcn,kn->jck", _spline_piece_matrices(n, t_end), W)  # (m, 4, k)
        a0, a1, a2, a3 = A[:, 0], A[:, 1], A[:, 2], A[:, 3]

        def p(s: np.ndarray) -> np.ndarray:
            return np.abs(a0 + s * (a1 + s * (a2 + s * a3)))

        def dp(s: np.ndarray) -> np.ndarray:
            return np.abs(a1 + s * (2 * a2 + 3 * a3 * s)) / H

        peak = np.maximum(p(np.zeros_like(a0)), p(np.ones_like(a0)))
        # roots of p'(s) = 3 a3 s^2 + 2 a2 s + a1 inside [0, 1]
        qa, qb, qc = 3 * a3, 2 * a2, a1
        disc = qb * qb - 4 * qa * qc
        with np.errstate(divide="ignore", invalid="ignore"):
            sq = np.sqrt(np.maximum(disc, 0.0))
            quad = np.abs(qa) > 1e-14 * (np.abs(qb) + np.abs(qc) + 1e-300)
            r1 = np.where(quad, (-qb + sq) / (2 * qa), -qc / qb)
            r2 = np.where(quad, (-qb - sq) / (2 * qa), -qc / qb)
            for r in (r1, r2):
                good = np.isfinite(r) & (r >= 0.0) & (r <= 1.0) & (~quad | (disc >= 0))
                peak = np.maximum(peak, np.where(good, p(np.where(good, r, 0.0)), 0.0))
            rate = np.maximum(dp(np.zeros_like(a0)), dp(np.ones_like(a0)))
            sv = -a2 / (3 * a3)
            good = np.isfinite(sv) & (sv >= 0.0) & (sv <= 1.0)
            rate = np.maximum(rate, np.where(good, dp(np.where(good, sv, 0.0)), 0.0))
        return gain * peak.max(axis=0), gain * rate.max(axis=0)
    c = np.asarray(robot.rbf_centers)
    s = np.asarray(robot.rbf_widths)
    h = float(np.min(s)) / PEAK_GRID
    n_t = int(math.ceil(t_end / h)) + 1
    t = np.linspace(0.0, t_end, n_t)
    h = t_end / (n_t - 1)
    tau = W @ rbf_values(c, s, t).T  # (k, n_t)
    dtau = W @ rbf_values(c, s, t, 1).T
    aw = np.abs(W)
    m2 = aw @ (1.0 / s**2)  # max |psi''| = 1 / sigma^2 (at the centre)
    m3 = aw @ (1.3801 / s**3)  # max |psi'''| = 1.38 / sigma^3 (at x = sqrt(3 - sqrt 6))
    peak = np.max(np.abs(tau), axis=1) + m2 * h * h / 8.0
    rate = np.max(np.abs(dtau), axis=1) + m3 * h * h / 8.0
    return gain * peak, gain * rate


def command_values(robot: RobotParams, weights: np.ndarray, t: np.ndarray, deriv: int = 0) -> np.ndarray:
    """tau(t) (deriv 0, N m) or dtau/dt (deriv 1, N m/s) of the command, hold torque left out."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if robot.torque_family == "spline":
        B = bspline_design(robot.spline_n, robot.t_end, t, deriv)
    else:
        B = rbf_values(robot.rbf_centers, robot.rbf_widths, t, deriv)
    return float(robot.torque_gain) * (B @ np.asarray(weights, dtype=float))


def command_dict(robot: RobotParams, weights: np.ndarray) -> dict[str, Any]:
    """The whole command as JSON: ``{"family": "rbf", "gain_Nm", "centers_s", "widths_s", "weights"}``
    or ``{"family": "spline", "gain_Nm", "n_coefficients", "knots_s", "coefficients"}``."""
    w = [float(x) for x in np.asarray(weights, dtype=float)]
    if robot.torque_family == "spline":
        n = robot.spline_n
        return {
            "family": "spline",
            "gain_Nm": float(robot.torque_gain),
            "n_coefficients": n,
            "degree": 3,
            "knots_s": [float(x) for x in np.linspace(0.0, robot.t_end, n - 2)],
            "coefficients": w,
            "t_end_s": float(robot.t_end),
        }
    return {
        "family": "rbf",
        "gain_Nm": float(robot.torque_gain),
        "centers_s": list(robot.rbf_centers),
        "widths_s": list(robot.rbf_widths),
        "weights": w,
        "t_end_s": float(robot.t_end),
    }
