"""Joint torque commands (paper eqs. 7-8, and the families of :mod:`pitchbot.families`).

tau(t) = torque_gain * sum_i w_i psi_i(t) for 0 <= t <= t_end, zero after; in the
vertical plane a constant holding torque is added (MODEL.md section 3).  The basis
comes from :class:`pitchbot.params.RobotParams`: ``torque_family`` "rbf" (the paper's
Gaussians, centres c_i and widths sigma_i from ``rbf_centers``/``rbf_widths``) or
"spline" (``spline_n`` clamped cubic B-splines on uniform knots); only the weights W vary.
:func:`make_basis` builds the engine's table for either; the engine evaluates any family
through the ``w``/``basis`` arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from pitchbot.engine import announce_compiles
from pitchbot.params import ParameterError, RobotParams

announce_compiles()

__all__ = [
    "RBFBasis",
    "SplineBasis",
    "make_basis",
    "peak_torque",
    "check_weights",
    "poly_layout",
    "rbf_poly_sum",
    "combine_pieces",
    "combine_poly",
    "poly_eval",
    "torque",
    "torque_profile",
]

# Piecewise Taylor representation of the basis, used by the compiled engine
# for the link's closed-form motion after release (where it replaces four
# erf and four exp calls by one Horner scheme): each Gaussian (and its first
# and second antiderivative) is expanded about
# the midpoints of uniform pieces of [0, t_end] no wider than a quarter of the
# narrowest sigma, to degree POLY_DEGREE; the truncation error is below 1e-15
# of the Gaussian's peak (checked when the basis is built).
POLY_DEGREE = 12
POLY_ROWS = POLY_DEGREE + 1
POLY_HEADER = 3  # rows 0-2 of the table: centres, 1/(2 sigma^2), recurrence factors


@njit(cache=True, error_model="numpy", inline="always")
def torque(t, w, basis, gain, t_end, hold):
    """Joint torque at time t, N m (compiled).

    ``basis`` rows: 0 centres c_i (s), 1 the factors 1 / (2 sigma_i^2)
    (1/s^2), 2 the recurrence factors of a uniform basis (see
    :class:`RBFBasis`); ``basis[2, 0]`` is 1 for a uniform basis, else 0.
    ``hold`` is the constant holding torque, N m.
    ``basis[2, 0]`` = 2 marks a piecewise-polynomial family (the spline,
    :class:`SplineBasis`): ``basis[0, 0]`` pieces, ``basis[1, 0]`` 1 / piece
    width, ``basis[2, 1]`` polynomial rows used; the value is read from the
    kind-0 table.
    """
    tau = 0.0
    if 0.0 <= t <= t_end:
        n = w.shape[0]
        if basis[2, 0] == 2.0:
            tau = _pp_sum(t, w, basis, int(basis[2, 1]), int(basis[0, 0]), basis[1, 0])
        elif basis[2, 0] == 1.0:
            # equal widths, equally spaced centres: two exponentials in all,
            # E_{i+1} = E_i * R * q_i with R = exp(2 k delta u)
            k = basis[1, 0]
            u = t - basis[0, 0]
            e = math.exp(-k * u * u)
            tau = w[0] * e
            if n > 1:
                ratio = math.exp(2.0 * k * (basis[0, 1] - basis[0, 0]) * u)
                for i in range(1, n):
                    e *= ratio * basis[2, i]
                    tau += w[i] * e
        else:
            for i in range(n):
                dt = t - basis[0, i]
                tau += w[i] * math.exp(-dt * dt * basis[1, i])
        tau *= gain
    return tau + hold


@njit(cache=True, error_model="numpy", inline="always")
def _pp_sum(t, w, basis, rows, n_pieces, inv_h):
    """sum_i w_i f_i(t) from the kind-0 table, the first ``rows`` coefficients (compiled)."""
    j = int(t * inv_h)
    if j < 0:
        j = 0
    elif j >= n_pieces:
        j = n_pieces - 1
    s = t - (j + 0.5) / inv_h
    base = POLY_HEADER + j * POLY_ROWS
    n = w.shape[0]
    acc = 0.0
    for m in range(rows - 1, -1, -1):
        c = 0.0
        for i in range(n):
            c += w[i] * basis[base + m, i]
        acc = acc * s + c
    return acc


def poly_layout(params: RobotParams) -> tuple[int, float]:
    """(number of pieces, 1 / piece width in 1/s) of the engine's basis expansion.

    RBF: uniform pieces no wider than a quarter of the narrowest width (at least 16);
    spline: one piece per knot interval (N - 3), where each piece is one cubic.
    """
    if params.torque_family == "spline":
        n = params.spline_n - 3
        return n, n / params.t_end
    sig_min = min(params.rbf_widths)
    n = max(16, math.ceil(params.t_end / (0.25 * sig_min)))
    return n, n / params.t_end


def _taylor_tables(center: float, sigma: float, mids: np.ndarray) -> np.ndarray:
    """Taylor coefficients about ``mids`` of the Gaussian and two antiderivatives.

    Returns an array (3, len(mids), POLY_ROWS): kind 0 the Gaussian
    psi(t) = exp(-(t - c)^2 / (2 sigma^2)), kind 1 F1 = sigma sqrt(pi/2) erf(z),
    kind 2 F2 = sigma sqrt(pi/2) (t - c) erf(z) + sigma^2 exp(-z^2) with
    z = (t - c) / (sigma sqrt 2).  psi^(m) / m! = psi (-1)^m g_m with
    g_m = He_m(x) / (m! sigma^m), x = (t - c) / sigma, from the Hermite recurrence
    g_{m+1} = (x g_m / sigma - g_{m-1} / sigma^2) / (m + 1).
    """
    x = (mids - center) / sigma
    psi = np.exp(-0.5 * x * x)
    n_ext = POLY_ROWS + 1
    g = np.zeros((n_ext, mids.size))
    g[0] = 1.0
    g[1] = x / sigma
    for m in range(1, n_ext - 1):
        g[m + 1] = (x * g[m] / sigma - g[m - 1] / sigma**2) / (m + 1)
    a = psi * g * ((-1.0) ** np.arange(n_ext))[:, None]  # a[m] = psi^(m)(mid) / m!
    z = (mids - center) / (sigma * math.sqrt(2.0))
    erf = np.vectorize(math.erf, otypes=[float])  # math, not scipy.special: no scipy on the simulate path
    f1 = sigma * math.sqrt(math.pi / 2) * erf(z)
    f2 = sigma * math.sqrt(math.pi / 2) * (mids - center) * erf(z) + sigma**2 * np.exp(-z * z)
    out = np.zeros((3, mids.size, POLY_ROWS))
    out[0] = a[:POLY_ROWS].T
    out[1, :, 0] = f1
    out[2, :, 0] = f2
    out[2, :, 1] = f1
    for m in range(1, POLY_ROWS):
        out[1, :, m] = a[m - 1] / m
    for m in range(2, POLY_ROWS):
        out[2, :, m] = a[m - 2] / (m * (m - 1))
    return out


class RBFBasis:
    """The Gaussian basis of a torque command, as arrays for the engine.

    ``table`` rows 0-2 hold the centres, 1 / (2 sigma^2) and the recurrence
    factors of :func:`torque`; the rows after them hold the piecewise Taylor
    expansion read by :func:`rbf_poly_sum` and :func:`combine_poly`: row
    ``3 + (kind * n_pieces + j) * POLY_ROWS + m``, column i, is coefficient m
    of basis function i on piece j (kind 0 the Gaussian, 1 and 2 its first and
    second antiderivative).

    Parameters
    ----------
    params : RobotParams
        Supplies ``rbf_centers`` (s), ``rbf_widths`` (s), ``torque_gain``
        (N m per unit weight) and ``t_end`` (s).
    """

    def __init__(self, params: RobotParams) -> None:
        self.centers = np.asarray(params.rbf_centers, dtype=np.float64)
        widths = np.asarray(params.rbf_widths, dtype=np.float64)
        self.inv2s2 = 1.0 / (2.0 * widths**2)
        self.gain = float(params.torque_gain)
        self.t_end = float(params.t_end)
        n = self.centers.size
        spacing = np.diff(self.centers)
        self.uniform = bool(
            n >= 2
            and np.allclose(widths, widths[0], rtol=1e-13, atol=0.0)
            and np.allclose(spacing, spacing[0], rtol=1e-12, atol=0.0)
            and spacing[0] != 0.0
        )
        self.n_pieces, self.inv_h = poly_layout(params)
        table = np.zeros((POLY_HEADER + 3 * self.n_pieces * POLY_ROWS, n))
        table[0] = self.centers
        table[1] = self.inv2s2
        if self.uniform:
            k = self.inv2s2[0]
            delta = spacing[0]
            # q_i = exp(-k delta^2 (2 i - 1)), i = 1..n-1; slot 0 flags uniformity
            i = np.arange(1, n)
            table[2, 1:] = np.exp(-k * delta**2 * (2 * i - 1))
            table[2, 0] = 1.0
        mids = (np.arange(self.n_pieces) + 0.5) / self.inv_h
        for i in range(n):
            coef = _taylor_tables(self.centers[i], widths[i], mids)
            table[POLY_HEADER:, i] = coef.reshape(-1)
        self.table = table

    @property
    def size(self) -> int:
        return int(self.centers.size)


SPLINE_ROWS = 4  # a cubic: 4 Taylor rows of the torque (5, 6 for its antiderivatives)


def spline_tables(n: int, t_end: float) -> np.ndarray:
    """Piecewise Taylor tables of the N interior cubic B-splines and their antiderivatives.

    Returns (3, N - 3, POLY_ROWS, N): kind, piece (one per knot interval), coefficient m of
    (t - mid_j)^m, basis function.  Kind 0 is B_i, kind 1 F1_i(t) = int_0^t B_i, kind 2
    F2_i(t) = int_0^t F1_i; exact (to rounding): each piece of B_i is one cubic, found from
    four values (:func:`pitchbot.families.bspline_design`), integrated term by term with the
    constants that make F1 and F2 continuous from 0.
    """
    from pitchbot.families import bspline_design

    m = n - 3
    H = t_end / m
    out = np.zeros((3, m, POLY_ROWS, n))
    s4 = np.array([-0.5, -1.0 / 6.0, 1.0 / 6.0, 0.5]) * H
    V = np.vander(s4, 4, increasing=True)
    f1_left = np.zeros(n)
    f2_left = np.zeros(n)
    for j in range(m):
        mid = (j + 0.5) * H
        vals = bspline_design(n, t_end, mid + s4)  # (4, n)
        a = np.linalg.solve(V, vals)  # (4, n): coefficients of s^0..s^3
        out[0, j, :4] = a
        # F1 = C1 + sum a_k s^(k+1) / (k+1), C1 so that F1(-H/2) = f1_left
        p1 = np.zeros((5, n))
        for k in range(4):
            p1[k + 1] = a[k] / (k + 1)
        left = sum(p1[k] * (-0.5 * H) ** k for k in range(5))
        p1[0] = f1_left - left
        out[1, j, :5] = p1
        p2 = np.zeros((6, n))
        for k in range(5):
            p2[k + 1] = p1[k] / (k + 1)
        left2 = sum(p2[k] * (-0.5 * H) ** k for k in range(6))
        p2[0] = f2_left - left2
        out[2, j, :6] = p2
        f1_left = sum(p1[k] * (0.5 * H) ** k for k in range(5))
        f2_left = sum(p2[k] * (0.5 * H) ** k for k in range(6))
    return out


class SplineBasis:
    """The spline family's table for the engine (same layout as :class:`RBFBasis`).

    Header: ``table[2, 0] = 2`` (the piecewise-polynomial flag of :func:`torque`),
    ``table[0, 0]`` pieces, ``table[1, 0]`` 1 / piece width (1/s), ``table[2, 1]``
    the Taylor rows of the torque (4); then the kind 0/1/2 tables of
    :func:`spline_tables` in the rows :func:`rbf_poly_sum` and :func:`combine_poly` read.

    Parameters
    ----------
    params : RobotParams
        ``torque_family = "spline"``; supplies ``spline_n``, ``torque_gain``, ``t_end``.
    """

    def __init__(self, params: RobotParams) -> None:
        n = int(params.spline_n)
        self.gain = float(params.torque_gain)
        self.t_end = float(params.t_end)
        self.n_pieces, self.inv_h = poly_layout(params)
        tabs = spline_tables(n, self.t_end)
        table = np.zeros((POLY_HEADER + 3 * self.n_pieces * POLY_ROWS, n))
        table[0, 0] = self.n_pieces
        table[1, 0] = self.inv_h
        table[2, 0] = 2.0
        table[2, 1] = SPLINE_ROWS
        table[POLY_HEADER:] = tabs.reshape(3 * self.n_pieces * POLY_ROWS, n)
        self.table = table
        self.n = n

    @property
    def size(self) -> int:
        return self.n


def make_basis(params: RobotParams) -> RBFBasis | SplineBasis:
    """The engine's basis table for the robot's torque family.

    Has ``table``, ``size``, ``n_pieces`` and ``inv_h`` (:class:`RBFBasis` or :class:`SplineBasis`).
    """
    if params.torque_family == "spline":
        return SplineBasis(params)
    return RBFBasis(params)


@njit(cache=True, error_model="numpy", inline="always")
def rbf_poly_sum(t, w, basis, kind, n_pieces, inv_h):
    """sum_i w_i f_i(t) from the piecewise Taylor tables (compiled).

    kind 0: f_i = psi_i (the Gaussians); 1, 2: their first and second
    antiderivatives (see :class:`RBFBasis`).  Valid for 0 <= t <= t_end.
    """
    j = int(t * inv_h)
    if j < 0:
        j = 0
    elif j >= n_pieces:
        j = n_pieces - 1
    s = t - (j + 0.5) / inv_h
    base = POLY_HEADER + (kind * n_pieces + j) * POLY_ROWS
    n = w.shape[0]
    acc = 0.0
    for m in range(POLY_ROWS - 1, -1, -1):
        c = 0.0
        for i in range(n):
            c += w[i] * basis[base + m, i]
        acc = acc * s + c
    return acc


@njit(cache=True, error_model="numpy")
def combine_poly(w, basis, kind, n_pieces, first, out):
    """Weighted sum of the kind-``kind`` tables over pieces ``first..n_pieces-1``.

    ``out[j, m]`` becomes sum_i w_i * coefficient m of f_i on piece j, so that
    :func:`poly_eval` evaluates sum_i w_i f_i(t) with one Horner scheme.
    """
    combine_pieces(w, basis, kind, n_pieces, first, n_pieces, out)


@njit(cache=True, error_model="numpy")
def combine_pieces(w, basis, kind, n_pieces, first, stop, out):
    """:func:`combine_poly` over pieces ``first..stop-1`` only (of ``n_pieces``)."""
    n = w.shape[0]
    for j in range(first, stop):
        base = POLY_HEADER + (kind * n_pieces + j) * POLY_ROWS
        for m in range(POLY_ROWS):
            c = 0.0
            for i in range(n):
                c += w[i] * basis[base + m, i]
            out[j, m] = c


@njit(cache=True, error_model="numpy", inline="always")
def poly_eval(t, coef, n_pieces, inv_h):
    """Evaluate a combined piecewise table (from :func:`combine_poly`) at t (compiled)."""
    j = int(t * inv_h)
    if j < 0:
        j = 0
    elif j >= n_pieces:
        j = n_pieces - 1
    s = t - (j + 0.5) / inv_h
    acc = coef[j, POLY_ROWS - 1]
    for m in range(POLY_ROWS - 2, -1, -1):
        acc = acc * s + coef[j, m]
    return acc


def check_weights(weights: Sequence[float] | np.ndarray, n_weights: int) -> np.ndarray:
    """Validate weight vectors: shape (n_weights,) or (N, n_weights), all finite.

    Raises
    ------
    ParameterError
        With the offending value, its row, and what is allowed.
    """
    try:
        w = np.asarray(weights, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"weights {weights!r} are not numbers; allowed: finite numbers") from None
    single = w.ndim == 1
    w2 = np.atleast_2d(w)
    if w2.ndim != 2 or w2.shape[1] != n_weights:
        got = w2.shape[-1] if w2.ndim >= 1 else 0
        raise ParameterError(
            f"got {got} weights per throw; allowed: exactly {n_weights} "
            f"(one per basis function in rbf_centers)"
        )
    bad = ~np.isfinite(w2)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        where = f"w{col + 1}" if single else f"row {row + 1}, w{col + 1}"
        raise ParameterError(f"weight {where} = {float(w2[row, col])}; allowed: finite numbers")
    return w if single else w2


def torque_profile(
    weights: Sequence[float] | np.ndarray,
    params: RobotParams,
    t: np.ndarray,
    plane: str = "horizontal",
) -> np.ndarray:
    """Torque command sampled at times ``t`` (s), N m, hold torque included.

    Plain numpy (the spline by :func:`pitchbot.families.bspline_design`), independent of the
    engine's tables.
    """
    t = np.asarray(t, dtype=np.float64)
    if params.torque_family == "spline":
        from pitchbot.families import bspline_design

        w = check_weights(weights, params.n_weights)
        flat = t.reshape(-1)
        tau = (bspline_design(params.spline_n, params.t_end, flat) @ w.T).reshape(t.shape + w.shape[:-1])
        tau = params.torque_gain * tau
        inside = (t >= 0.0) & (t <= params.t_end)
        tau = np.where(inside.reshape(inside.shape + (1,) * (tau.ndim - t.ndim)), tau, 0.0)
        return tau + params.hold_torque_value(plane)
    basis = RBFBasis(params)
    w = check_weights(weights, basis.size)
    dt = t[..., None] - basis.centers
    tau = basis.gain * np.sum(w * np.exp(-dt * dt * basis.inv2s2), axis=-1)
    tau = np.where((t >= 0.0) & (t <= basis.t_end), tau, 0.0)
    return tau + params.hold_torque_value(plane)


def peak_torque(weights: Sequence[float] | np.ndarray, params: RobotParams, n: int = 2001) -> float:
    """Largest |tau| of the command over [0, t_end], N m (sampled on n points; hold included).

    For the constraint the planners enforce, see :func:`pitchbot.families.command_peaks`
    (exact for the spline, a rigorous upper bound for Gaussians).
    """
    t = np.linspace(0.0, params.t_end, n)
    return float(np.max(np.abs(torque_profile(weights, params, t))))
