"""Model updating: fit the tube length (and optionally Young's modulus) to target ω².

The dissertation gives the tube's eigenvalues (table 3.2) but not its length. Natural
frequencies of a linear elastic model scale exactly with E at fixed ρ and ν (K ∝ E), so
fitting E as well is a closed-form scale factor inside the length search:
log E* = log E + mean(log ω²_target − log ω²(L)).

The objective is the sum of squared log ratios Σ (log ω²_i(L) − log ω²_target,i)², i.e.
relative errors weighted alike for low and high modes. Modes are matched in ascending
order. A coarse logarithmic scan over the bounds finds the basin (the objective has several
local minima as mode families cross), then bounded Brent refines it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.optimize import minimize_scalar


@dataclass(frozen=True)
class CalibrationResult:
    """Fitted length (m), modulus scale (1 when E is not fitted) and per-mode residuals."""

    length: float
    modulus_scale: float
    omega2: np.ndarray
    target_omega2: np.ndarray
    scan_length: np.ndarray
    scan_cost: np.ndarray

    @property
    def relative_error(self) -> np.ndarray:
        """(ω²_fit − ω²_target) / ω²_target per mode."""
        return self.omega2 / self.target_omega2 - 1.0

    @property
    def rms_log_error(self) -> float:
        return float(np.sqrt(np.mean(np.log(self.omega2 / self.target_omega2) ** 2)))


def calibrate_length(
    eigenvalues: Callable[[float], np.ndarray],
    target_omega2,
    bounds: tuple[float, float],
    fit_modulus: bool = False,
    scan_points: int = 25,
    xtol: float = 1e-6,
) -> CalibrationResult:
    """Fit the length so that ``eigenvalues(length)[:n]`` matches ``target_omega2``.

    Parameters
    ----------
    eigenvalues : callable
        length (m) → ascending ω² of the model with that length (at the nominal E).
    target_omega2 : array_like (n,)
    bounds : (low, high)
        Search interval for the length (m).
    fit_modulus : bool
        Also fit E (as a scale factor on the nominal value).
    scan_points : int
        Logarithmic scan points before refinement.
    xtol : float
        Relative tolerance of the refined length.
    """
    target = np.asarray(target_omega2, dtype=float)
    n = target.size
    log_t = np.log(target)

    def cost_and_scale(length):
        w = np.asarray(eigenvalues(length))[:n]
        r = np.log(w) - log_t
        shift = -r.mean() if fit_modulus else 0.0
        return float(np.sum((r + shift) ** 2)), float(np.exp(shift)), w

    lo, hi = bounds
    grid = np.geomspace(lo, hi, scan_points)
    costs = np.array([cost_and_scale(L)[0] for L in grid])
    i = int(np.argmin(costs))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, scan_points - 1)]
    res = minimize_scalar(
        lambda s: cost_and_scale(np.exp(s))[0],
        bounds=(np.log(a), np.log(b)),
        method="bounded",
        options={"xatol": xtol},
    )
    length = float(np.exp(res.x))
    if costs[i] < res.fun:  # Brent never does worse than the scan point it started from
        length = float(grid[i])
    _, scale, w = cost_and_scale(length)
    return CalibrationResult(length, scale, w * scale, target, grid, costs)
