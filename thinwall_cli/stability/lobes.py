"""Boundary search: the critical κ at one spindle speed (DESIGN §3 "Boundaries, not grids").

A coarse scan of ρ(κ) − 1 over [0, κ_min … κ_max] (κ = 0 and a geometric grid) brackets every
crossing of the spectral radius through 1; Brent's method refines each to ``rtol``. All
crossings are kept (stability pockets exist); the lobe value is the first stable → unstable
crossing. If the system is unstable at κ = 0 — a stiff contact stepping around a
non-axisymmetric tube is a periodically switched stiffness and can resonate parametrically —
the lobe value is 0 and the status says so; if no crossing lies in range it is ∞.

Evaluators (the ``model`` of `boundary_at_speed`) are small picklable objects: ``rho(rpm)``
returns κ ↦ ρ for that speed, so per-speed work (a κ-free lifting) is done once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..plant.periodic import PeriodicPlant, auto_substeps, delay_system
from ..sdm.isolated import isolated_monodromies, isolated_monodromy, isolated_steps
from ..sdm.monodromy import literal_monodromy, reduced_monodromies, reduced_monodromy, spectral_radius
from ..sdm.steps import block_exponential
from .sdof import Sdof, closed_form_kappa, nyquist_kappa

STABLE_TO_UNSTABLE, UNSTABLE_AT_ZERO, NO_CROSSING = 0, 1, 2
STATUS_TEXT = {
    STABLE_TO_UNSTABLE: "boundary found",
    UNSTABLE_AT_ZERO: "unstable at kappa = 0 (parametric resonance of the moving contact)",
    NO_CROSSING: "stable over the whole kappa range",
}


@dataclass(frozen=True)
class KappaScan:
    """κ scan: 0, then ``points`` geometric values from ``kappa_min`` to ``kappa_max``."""

    kappa_max: float
    kappa_min: float
    points: int = 60
    rtol: float = 1e-4

    def grid(self) -> np.ndarray:
        return np.concatenate([[0.0], np.geomspace(self.kappa_min, self.kappa_max, self.points)])


@dataclass(frozen=True)
class Boundary:
    kappa_crit: float
    crossings: np.ndarray
    rho_at_zero: float
    status: int
    substeps: int = 1


def find_boundary(rho, scan: KappaScan, substeps: int = 1, rho_many=None) -> Boundary:
    """All crossings of ρ(κ) = 1 in the scan range and the lowest stability limit.

    ``rho_many`` (optional) evaluates the whole scan grid at once (vectorised over κ).
    """
    grid = scan.grid()
    g = (np.asarray(rho_many(grid)) if rho_many is not None else np.array([rho(k) for k in grid])) - 1.0
    crossings = []
    for i in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
        a, b = grid[i], grid[i + 1]
        if g[i] == 0.0:
            crossings.append(a)
            continue
        crossings.append(brentq(lambda k: rho(k) - 1.0, a, b, rtol=scan.rtol, xtol=1e-12 * scan.kappa_max))
    crossings = np.unique(np.array(crossings, dtype=float))
    if g[0] >= 0:
        return Boundary(0.0, crossings, g[0] + 1.0, UNSTABLE_AT_ZERO, substeps)
    if crossings.size == 0:
        return Boundary(np.inf, crossings, g[0] + 1.0, NO_CROSSING, substeps)
    return Boundary(float(crossings[0]), crossings, g[0] + 1.0, STABLE_TO_UNSTABLE, substeps)


@dataclass(frozen=True)
class _Substeps:
    """m sub-steps per element pass (k = P·m), or 0 for the rule
    m = ⌈steps_per_mode_period · T / (P · T_min)⌉, T_min the shortest kept modal period."""

    plant: PeriodicPlant
    overlap: float = 1.0
    substeps: int = 1
    omega_max: float = 0.0
    steps_per_mode_period: float = 8.0

    def substeps_at(self, rpm: float) -> int:
        if self.substeps:
            return self.substeps
        return auto_substeps(self.omega_max, 60.0 / rpm, self.plant.positions, self.steps_per_mode_period)


@dataclass(frozen=True)
class SemiDiscretized(_Substeps):
    """Ch. 2 discretization: κ in the exponent, reduced-history monodromy.

    ``literal`` switches to the (2.25) reference (for tests and benchmarks).
    """

    weights: tuple[float, float] = (0.5, 0.5)
    literal: bool = False

    def rho(self, rpm: float):
        T, m = 60.0 / rpm, self.substeps_at(rpm)
        wa, wb = self.weights
        mono = literal_monodromy if self.literal else reduced_monodromy

        def rho(kappa):
            system = delay_system(self.plant, kappa, self.overlap, T, m, inputs=False)
            return spectral_radius(mono(system, wa, wb))

        return rho

    def rho_many(self, rpm: float, max_elements: float = 2e7):
        """κ-array ↦ ρ-array: the scan's monodromies built and solved as batches (the
        literal reference has none, it is evaluated one κ at a time)."""
        if self.literal:
            return None
        p, T, m = self.plant, 60.0 / rpm, self.substeps_at(rpm)
        wa, wb = self.weights
        owner = np.repeat(np.arange(p.positions), m)
        F = np.repeat(p.f[:, :, None], m, axis=0)
        ef = np.einsum("pi,pj->pij", p.e, p.f)
        D = p.n + (2 * len(owner) - 1)

        def many(kappas):
            kappas = np.asarray(kappas, dtype=float)
            out = np.empty(len(kappas))
            chunk = max(1, int(max_elements // (D * D)))
            for s in range(0, len(kappas), chunk):
                kk = kappas[s:s + chunk]
                A = p.A0[None] - kk[:, None, None, None] * ef[None]
                E = (kk * self.overlap)[:, None, None, None] * p.e[None, :, :, None]
                Pk, VE = block_exponential(A.reshape(-1, p.n, p.n), E.reshape(-1, p.n, 1), T / len(owner))
                Pk = Pk.reshape(len(kk), p.positions, p.n, p.n)[:, owner]
                VE = VE.reshape(len(kk), p.positions, p.n, 1)[:, owner]
                mono = reduced_monodromies(Pk, VE, F, wa, wb)
                out[s:s + chunk] = np.abs(np.linalg.eigvals(mono)).max(axis=1)
            return out

        return many


@dataclass(frozen=True)
class Isolated(_Substeps):
    """Ch. 5 discretization: κ-free lifting once per speed, κ closed in the loop of fig 5.7."""

    def rho(self, rpm: float):
        p, m = self.plant, self.substeps_at(rpm)
        rep = lambda x: np.repeat(x, m, axis=0)  # noqa: E731
        steps = isolated_steps(rep(p.A0), p.b_actuator, rep(p.e), rep(p.f), 60.0 / rpm)
        return lambda kappa: spectral_radius(isolated_monodromy(steps, kappa, self.overlap))

    def rho_many(self, rpm: float, max_elements: float = 2e7):
        """κ-array ↦ ρ-array, the closed loops of the scan built and solved as batches."""
        p, m = self.plant, self.substeps_at(rpm)
        rep = lambda x: np.repeat(x, m, axis=0)  # noqa: E731
        steps = isolated_steps(rep(p.A0), p.b_actuator, rep(p.e), rep(p.f), 60.0 / rpm)
        D = p.n + p.positions * m
        chunk = max(1, int(max_elements // (D * D)))

        def many(kappas):
            kappas = np.asarray(kappas, dtype=float)
            out = np.empty(len(kappas))
            for s in range(0, len(kappas), chunk):
                W = isolated_monodromies(steps, kappas[s:s + chunk], self.overlap)
                out[s:s + chunk] = np.abs(np.linalg.eigvals(W)).max(axis=1)
            return out

        return many


def boundary_at_speed(model, rpm: float, scan: KappaScan) -> Boundary:
    """The stability boundary of ``model`` (SemiDiscretized or Isolated) at one speed."""
    many = model.rho_many(rpm) if hasattr(model, "rho_many") else None
    return find_boundary(model.rho(rpm), scan, model.substeps_at(rpm), many)


@dataclass(frozen=True)
class SdofExact:
    """Closed-form (μ = 1) or Nyquist critical κ of the 1-DOF model; no scan needed."""

    sdof: Sdof
    method: str = "closed_form"
    overlap: float = 1.0


def sdof_boundary(model: SdofExact, rpm: float) -> Boundary:
    T = 60.0 / rpm
    if model.method == "closed_form":
        kappa = closed_form_kappa(model.sdof, T)
    else:
        kappa = nyquist_kappa(model.sdof, T, model.overlap)
    status = STABLE_TO_UNSTABLE if np.isfinite(kappa) else NO_CROSSING
    return Boundary(kappa, np.array([kappa]) if np.isfinite(kappa) else np.zeros(0), 0.0, status)
