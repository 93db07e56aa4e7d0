"""Joint torque commands (paper eqs. 7-8).

tau(t) = torque_gain * sum_i w_i exp(-(t - c_i)^2 / (2 sigma_i^2)) for
0 <= t <= t_end, zero after; in the vertical plane a constant holding torque
is added (MODEL.md section 3).  The basis (centres c_i and widths sigma_i)
comes from :class:`pitchbot.params.RobotParams`; only the weights W vary.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from pitchbot.params import ParameterError, RobotParams

__all__ = ["RBFBasis", "check_weights", "torque", "torque_profile"]


@njit(cache=True, error_model="numpy", inline="always")
def torque(t, w, basis, gain, t_end, hold):
    """Joint torque at time t, N m (compiled).

    ``basis`` rows: 0 centres c_i (s), 1 the factors 1 / (2 sigma_i^2)
    (1/s^2), 2 the recurrence factors of a uniform basis (see
    :class:`RBFBasis`); ``basis[2, 0]`` is 1 for a uniform basis, else 0.
    ``hold`` is the constant holding torque, N m.
    """
    tau = 0.0
    if 0.0 <= t <= t_end:
        n = w.shape[0]
        if basis[2, 0] == 1.0:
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


class RBFBasis:
    """The Gaussian basis of a torque command, as arrays for the engine.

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
        table = np.zeros((3, n))
        table[0] = self.centers
        table[1] = self.inv2s2
        if self.uniform:
            k = self.inv2s2[0]
            delta = spacing[0]
            # q_i = exp(-k delta^2 (2 i - 1)), i = 1..n-1; slot 0 flags uniformity
            i = np.arange(1, n)
            table[2, 1:] = np.exp(-k * delta**2 * (2 * i - 1))
            table[2, 0] = 1.0
        self.table = table

    @property
    def size(self) -> int:
        return int(self.centers.size)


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
    """Torque command sampled at times ``t`` (s), N m, hold torque included."""
    basis = RBFBasis(params)
    w = check_weights(weights, basis.size)
    t = np.asarray(t, dtype=np.float64)
    dt = t[..., None] - basis.centers
    tau = basis.gain * np.sum(w * np.exp(-dt * dt * basis.inv2s2), axis=-1)
    tau = np.where((t >= 0.0) & (t <= basis.t_end), tau, 0.0)
    return tau + params.hold_torque_value(plane)


def peak_torque(weights: Sequence[float] | np.ndarray, params: RobotParams, n: int = 2001) -> float:
    """Largest |tau| of the command over [0, t_end], N m (sampled on n points)."""
    t = np.linspace(0.0, params.t_end, n)
    return float(np.max(np.abs(torque_profile(weights, params, t))))
