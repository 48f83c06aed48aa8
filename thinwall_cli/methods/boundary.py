"""The stability boundary at one spindle speed, whatever the method.

Three methods share one interface (`search.StabilityModel`): `exact.search.Exact` (the
default: Floquet multipliers of the delay = period DDE, no discretization error),
`sdm.lobes.SemiDiscretized` (ch. 2) and `sdm.lobes.Isolated` (ch. 5). `speed_result` runs a
model's certified search; `boundary_at_speed` adds the sub-step loop (`Fixed(m)`, or
`Converged(tol)`: Richardson on m and 2m with the method's order, doubled until the
estimated relative error of κ_crit is below ``tol``, starting from two steps per period of
the plant's fastest mode), ρ at κ = 0 and the chatter frequency, as a `Boundary` row.

Unstable at κ = 0 is a result: a stiff contact stepping around a non-axisymmetric tube is a
periodically switched stiffness and can resonate parametrically; κ_crit is 0 there.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from threadpoolctl import threadpool_limits

from thinwall_cli.methods.exact.problem import FloquetProblem
from thinwall_cli.methods.sdof import Sdof, closed_form_boundary, nyquist_kappa
from thinwall_cli.methods.search import (
    KappaScan,
    SpeedResult,
)

STABLE_TO_UNSTABLE, UNSTABLE_AT_ZERO, NO_CROSSING = 0, 1, 2
STATUS_TEXT = {
    STABLE_TO_UNSTABLE: "boundary found",
    UNSTABLE_AT_ZERO: "unstable at kappa = 0 (parametric resonance of the moving contact)",
    NO_CROSSING: "stable over the whole kappa range",
}


@dataclass(frozen=True)
class Fixed:
    """m sub-steps per element pass (k = P·m steps per revolution)."""

    m: int

    def __post_init__(self):
        if int(self.m) < 1:
            raise ValueError(f"substeps must be >= 1, got {self.m}")


@dataclass(frozen=True)
class Converged:
    """Sub-steps doubled until the Richardson estimate of κ_crit's relative error < tol."""

    tol: float = 1e-3
    max_substeps: int = 64


@dataclass(frozen=True)
class Boundary:
    kappa_crit: float
    crossings: np.ndarray
    rho_at_zero: float
    status: int
    substeps: int = 1
    directions: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    chatter_hz: float = float("nan")
    certified: bool = True
    error_estimate: float = float("nan")
    checked_to: float = float("nan")
    theta_crit: float = float("nan")  # angle (rad) of the multiplier crossing at kappa_crit


def steps_for(rate: float, period: float, positions: int, per_period: float = 2.0) -> int:
    """Sub-steps per element pass giving ``per_period`` steps per period 2π/rate."""
    return max(1, int(np.ceil(per_period * period * rate / (2 * np.pi * positions))))


# --- the semi-discretized speed models (their own multipliers are the monitor) ----------


# --- the exact method ---------------------------------------------------------------------


def _boundary(result: SpeedResult, substeps: int, rho0: float, chatter: float = float("nan")) -> Boundary:
    kc = result.kappa_crit
    status = UNSTABLE_AT_ZERO if result.count_at_zero > 0 else (NO_CROSSING if kc == np.inf else STABLE_TO_UNSTABLE)
    return Boundary(kc, np.asarray(result.crossings, dtype=float), rho0, status, substeps,
                    np.asarray(result.directions, dtype=int), chatter, result.certified, result.error_estimate,
                    result.checked_to, result.theta_crit)


def speed_result(model, rpm: float, scan: KappaScan, m: int | None = None) -> SpeedResult:
    """The certified search of ``model`` at one speed.

    Parameters
    ----------
    model : StabilityModel
        `Exact`, `SemiDiscretized` or `Isolated`.
    rpm : float
        Spindle speed (rev/min); the delay is one revolution, 60/rpm s.
    scan : KappaScan
        κ range (N/m) and search settings.
    m : int, optional
        Sub-steps per element pass, overriding the model's.

    Returns
    -------
    SpeedResult
        Every crossing in [0, κ_max] (N/m, ascending) with its direction, the count of
        unstable multipliers after it, its angle θ (rad), ``certified`` and ``checked_to``.
    """
    speed = model.at_speed(rpm) if m is None else model.at_speed(rpm, m)
    return speed.search(scan)


def boundary_at_speed(model, rpm: float, scan: KappaScan) -> Boundary:
    """The stability boundary of a `StabilityModel` at one speed.

    Parameters
    ----------
    model : StabilityModel
        `Exact` (default method), `SemiDiscretized` or `Isolated`; a `Converged` sub-step
        rule runs the Richardson loop.
    rpm : float
        Spindle speed (rev/min).
    scan : KappaScan
        κ range (N/m) and search settings.

    Returns
    -------
    Boundary
        ``kappa_crit`` (N/m; 0 if unstable without cutting, inf if stable to κ_max), every
        crossing (N/m) with its direction, ``rho_at_zero``, ``status``, ``substeps``,
        ``chatter_hz`` (Hz), ``certified``, ``error_estimate`` (relative) and
        ``checked_to`` (N/m).
    """
    T = 60.0 / rpm
    fp = FloquetProblem.from_plant(model.plant, T, model.overlap)
    rho0 = float(np.max(np.abs(fp.multipliers_at_zero())))
    m = model.substeps_at(rpm)
    if not isinstance(getattr(model, "substeps", None), Converged):  # exact, or fixed sub-steps
        res = speed_result(model, rpm, scan)
    else:
        prev = speed_result(model, rpm, scan, m)
        while True:
            res = speed_result(model, rpm, scan, 2 * m)
            a, b = prev.kappa_crit, res.kappa_crit
            err = abs(b - a) / (2 ** model.order - 1) / b if 0 < b < np.inf else (0.0 if a == b else np.inf)
            res = replace(res, error_estimate=float(err), evaluations=res.evaluations + prev.evaluations)
            m *= 2
            if err <= model.substeps.tol or 2 * m > model.substeps.max_substeps:
                res = replace(res, certified=res.certified and err <= model.substeps.tol)
                break
            prev = res
    chatter = float("nan")
    if 0 < res.kappa_crit < np.inf:
        chatter = fp.chatter_frequency(res.kappa_crit, res.theta_crit)
    return _boundary(res, m, rho0, chatter)


@dataclass(frozen=True)
class SdofExact:
    """Closed-form (μ = 1) or Nyquist critical κ of the 1-DOF model; no search needed."""

    sdof: Sdof
    method: str = "closed_form"
    overlap: float = 1.0


def sdof_boundary(model: SdofExact, rpm: float) -> Boundary:
    T = 60.0 / rpm
    chatter = float("nan")
    if model.method == "closed_form":
        kappa, omega = closed_form_boundary(model.sdof, T)
        chatter = omega / (2 * np.pi)
    else:
        kappa = nyquist_kappa(model.sdof, T, model.overlap)
    status = STABLE_TO_UNSTABLE if np.isfinite(kappa) else NO_CROSSING
    return Boundary(kappa, np.array([kappa]) if np.isfinite(kappa) else np.zeros(0), 0.0, status,
                    directions=np.array([1] if np.isfinite(kappa) else [], dtype=int), chatter_hz=chatter)


def speed_boundary(model, rpm: float, scan: KappaScan) -> Boundary:
    """One speed, single-threaded BLAS (top-level, so workers can unpickle it)."""
    with threadpool_limits(limits=1):
        if isinstance(model, SdofExact):
            return sdof_boundary(model, rpm)
        return boundary_at_speed(model, rpm, scan)
