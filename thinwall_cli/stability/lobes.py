"""Stability models and the critical κ at one spindle speed.

Three methods, one interface (`search.StabilityModel`):

* `Exact` (default): the Floquet multipliers of the delay = period DDE (floquet/exact.py),
  no discretization error. The certified search of search.py runs on a semi-discretized
  predictor; every predicted crossing and every near miss is corrected by Newton on the
  exact problem, and the first loss of stability is confirmed by the exact count of
  unstable multipliers (argument principle) just below and above it. If the exact count
  disagrees (the predictor ranked multipliers wrongly), the exact counts themselves are
  bisected.
* `SemiDiscretized` (ch. 2, "as published" with ``Fixed(1)``): the reduced-history
  monodromy; its own multipliers are the monitor, so its search is exact for the method.
* `Isolated` (ch. 5): the κ-isolated lifted closed loop, likewise.

Sub-steps are `Fixed(m)` or `Converged(tol)`: Richardson on m and 2m with the method's order
(2 for ch. 2, 1 for ch. 5), doubled until the estimated relative error of κ_crit is below
``tol``, starting from two steps per period of the plant's fastest mode.

Unstable at κ = 0 is a result: a stiff contact stepping around a non-axisymmetric tube is a
periodically switched stiffness and can resonate parametrically; κ_crit is 0 there.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from scipy.optimize import brentq

from ..floquet.exact import Crossing, FloquetProblem
from ..plant.periodic import PeriodicPlant, cutting_segments, delay_system
from ..sdm.isolated import isolated_monodromies, isolated_steps
from ..sdm.monodromy import literal_monodromy, reduced_monodromies
from ..sdm.steps import block_exponential
from .sdof import Sdof, closed_form_boundary, nyquist_kappa
from .search import Bracket, KappaScan, Monitor, NearMiss, SpeedResult, monitor_search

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


def steps_for(rate: float, period: float, positions: int, per_period: float = 2.0) -> int:
    """Sub-steps per element pass giving ``per_period`` steps per period 2π/rate."""
    return max(1, int(np.ceil(per_period * period * rate / (2 * np.pi * positions))))


# --- the semi-discretized speed models (their own multipliers are the monitor) ----------

class _OwnMonitor:
    """Shared by sdm and isolated: brackets refined by Brent on the order statistic."""

    def resolve(self, brackets, near_misses, monitor: Monitor, scan: KappaScan) -> SpeedResult:
        found = []
        for b in brackets:
            self._refine(b.kappa_lo, b.kappa_hi, b.count_lo, b.count_hi, scan, found, 0)
        found.sort()
        n0 = int(monitor.counts()[0])  # the monitor starts at κ = 0
        return SpeedResult(np.array([f[0] for f in found]), np.array([f[2] for f in found], dtype=int),
                           np.array([f[3] for f in found], dtype=int), n0,
                           np.array([f[1] for f in found]), True, float("nan"), len(monitor.kappas))

    def _count(self, kappa):
        return int(np.sum(np.abs(self.multipliers(np.array([kappa]))[0]) > 1.0))

    def _refine(self, lo, hi, nlo, nhi, scan, found, depth):
        if nlo == nhi or depth > 10 or hi <= lo * (1 + scan.rtol):
            return
        idx = nlo if nhi > nlo else nlo - 1

        def g(k):
            return np.sort(np.abs(self.multipliers(np.array([k]))[0]))[::-1][idx] - 1.0

        ga, gb = g(lo), g(hi)
        if ga * gb > 0:  # several crossings: bisect on the count
            mid = np.sqrt(lo * hi) if lo > 0 else 0.5 * hi
            nm = self._count(mid)
            self._refine(lo, mid, nlo, nm, scan, found, depth + 1)
            self._refine(mid, hi, nm, nhi, scan, found, depth + 1)
            return
        k = brentq(g, lo, hi, rtol=scan.rtol / 4, xtol=1e-12 * scan.kappa_max)
        z = self.multipliers(np.array([k]))[0]
        theta = float(abs(np.angle(z[np.argmin(np.abs(np.abs(z) - 1.0))])))
        d = scan.rtol / 2
        below, above = self._count(k * (1 - d)), self._count(k * (1 + d))
        if above != below:
            found.append((k, theta, 1 if above > below else -1, above))
        self._refine(lo, k * (1 - d), nlo, below, scan, found, depth + 1)
        self._refine(k * (1 + d), hi, above, nhi, scan, found, depth + 1)


@dataclass(frozen=True)
class _SdmSpeed(_OwnMonitor):
    plant: PeriodicPlant
    overlap: float
    period: float
    m: int
    weights: tuple[float, float]
    literal: bool = False
    max_elements: float = 2e7

    def multipliers(self, kappas: np.ndarray) -> list[np.ndarray]:
        p, m = self.plant, self.m
        wa, wb = self.weights
        kappas = np.asarray(kappas, dtype=float)
        if self.literal:
            return [np.linalg.eigvals(literal_monodromy(delay_system(p, k, self.overlap, self.period, m, inputs=False),
                                                        wa, wb)) for k in kappas]
        owner = np.repeat(np.arange(p.positions), m)
        F = np.repeat(p.f[:, :, None], m, axis=0)
        D = p.n + 2 * len(owner) - 1
        chunk = max(1, int(self.max_elements // (D * D)))
        out = []
        for s in range(0, len(kappas), chunk):
            kk = kappas[s:s + chunk]
            A, E, _ = cutting_segments(p.A0, p.e, p.f, kk, self.overlap)
            Pk, VE = block_exponential(A.reshape(-1, p.n, p.n), E.reshape(-1, p.n, 1), self.period / len(owner))
            Pk = Pk.reshape(len(kk), p.positions, p.n, p.n)[:, owner]
            VE = VE.reshape(len(kk), p.positions, p.n, 1)[:, owner]
            out.extend(np.linalg.eigvals(reduced_monodromies(Pk, VE, F, wa, wb)))
        return out


@dataclass(frozen=True)
class _IsolatedSpeed(_OwnMonitor):
    plant: PeriodicPlant
    overlap: float
    period: float
    m: int
    max_elements: float = 2e7

    @cached_property
    def steps(self):
        """The κ-free step maps, once per speed."""
        p, m = self.plant, self.m
        rep = lambda x: np.repeat(x, m, axis=0)  # noqa: E731
        return isolated_steps(rep(p.A0), p.b_actuator, rep(p.e), rep(p.f), self.period)

    def multipliers(self, kappas: np.ndarray) -> list[np.ndarray]:
        p, m, steps = self.plant, self.m, self.steps
        D = p.n + p.positions * m
        chunk = max(1, int(self.max_elements // (D * D)))
        kappas = np.asarray(kappas, dtype=float)
        out = []
        for s in range(0, len(kappas), chunk):
            out.extend(np.linalg.eigvals(isolated_monodromies(steps, kappas[s:s + chunk], self.overlap)))
        return out


@dataclass(frozen=True)
class _Discretized:
    plant: PeriodicPlant
    overlap: float = 1.0
    substeps: Fixed | Converged = Fixed(1)

    def __post_init__(self):
        if not isinstance(self.substeps, (Fixed, Converged)):  # a plain m
            object.__setattr__(self, "substeps", Fixed(int(self.substeps)))

    def substeps_at(self, rpm: float) -> int:
        """The fixed m, or the starting m of the convergence loop (2 steps per period of
        the plant's fastest mode, the actuator's included)."""
        if isinstance(self.substeps, Fixed):
            return int(self.substeps.m)
        return steps_for(self.plant.fastest_rate(), 60.0 / rpm, self.plant.positions)


@dataclass(frozen=True)
class SemiDiscretized(_Discretized):
    """Ch. 2 semi-discretization (κ in the exponent, reduced-history monodromy, order 2);
    ``literal`` switches to the (2.25) reference (for tests and benchmarks)."""

    weights: tuple[float, float] = (0.5, 0.5)
    literal: bool = False
    method = "sdm"
    order = 2

    def at_speed(self, rpm: float, m: int | None = None) -> _SdmSpeed:
        return _SdmSpeed(self.plant, self.overlap, 60.0 / rpm, m or self.substeps_at(rpm),
                         tuple(self.weights), self.literal)


@dataclass(frozen=True)
class Isolated(_Discretized):
    """Ch. 5 κ-isolated discretization (κ-free lifting, κ closed in the loop; order 1)."""

    method = "isolated"
    order = 1

    def at_speed(self, rpm: float, m: int | None = None) -> _IsolatedSpeed:
        return _IsolatedSpeed(self.plant, self.overlap, 60.0 / rpm, m or self.substeps_at(rpm))


# --- the exact method ---------------------------------------------------------------------

@dataclass(frozen=True)
class _ExactSpeed:
    problem: FloquetProblem
    predictor: _SdmSpeed

    def multipliers(self, kappas):
        return self.predictor.multipliers(kappas)

    def resolve(self, brackets: list[Bracket], near_misses: list[NearMiss], monitor: Monitor,
                scan: KappaScan) -> SpeedResult:
        fp = self.problem
        found = []
        loose = replace(scan, rtol=1e-2)  # a seed for Newton needs no more
        for b in brackets:
            # Newton on the exact problem from the bracket (at most 5 % wide); if that fails,
            # from the predictor's own crossings in it
            c = fp.crossing(np.sqrt(b.kappa_lo * b.kappa_hi) if b.kappa_lo > 0 else b.kappa_hi, b.theta,
                            classify=False)
            if c is not None and b.kappa_lo / 1.5 <= c.kappa <= 1.5 * b.kappa_hi:
                found.append(c)
                continue
            pred = self.predictor.resolve([b], [], monitor, loose)
            for k, th in zip(pred.crossings, pred.thetas):
                c = fp.crossing(k, th, classify=False)
                if c is not None:
                    found.append(c)
        for nm in near_misses:
            z = fp.multiplier(nm.kappa, nm.multiplier)
            if abs(z) >= 1.0:
                for f in (0.97, 1.03):
                    c = fp.crossing(nm.kappa * f, abs(np.angle(z)), classify=False)
                    if c is not None:
                        found.append(c)
        found = [fp.classify(c) for c in _unique(found, scan.rtol)]
        n0 = int(np.sum(np.abs(fp.multipliers_at_zero()) > 1.0))
        result = _assemble(found, n0, len(monitor.kappas))
        return self._certify(result, scan)

    def _certify(self, result: SpeedResult, scan: KappaScan, attempts: int = 3) -> SpeedResult:
        """Confirm the first loss of stability with exact counts just below (0) and above
        (> 0) it — or, without a predicted one, that κ_max is stable; where a count
        disagrees, bisect the exact counts for the true first crossing."""
        count = self.problem.unstable_count
        d = 10 * scan.rtol
        for _ in range(attempts):
            kc = result.kappa_crit
            if kc == 0.0:
                return result
            try:
                if kc == np.inf:
                    if count(scan.kappa_max).count == 0:
                        return result
                    upper = scan.kappa_max
                else:
                    if count(kc * (1 - d)).count == 0 and count(kc * (1 + d)).count > 0:
                        return result
                    upper = kc * (1 - d)
                c = self._first_by_count(upper, scan)
            except ArithmeticError:  # a count the double-precision monodromy cannot resolve
                return replace(result, certified=False)
            if c is None:
                return replace(result, certified=False)
            found = _unique(list(_crossings_of(result)) + [c], scan.rtol)
            result = _assemble(found, result.count_at_zero, result.evaluations)
        return replace(result, certified=False)

    def _first_by_count(self, upper: float, scan: KappaScan):
        fp = self.problem
        grid = np.geomspace(scan.kappa_min, upper, 16)
        lo, count = 0.0, None
        for k in grid:
            c = fp.unstable_count(k)
            if c.count > 0:
                hi, count = k, c
                break
            lo = k
        if count is None:
            return None
        while hi - lo > scan.rtol * hi:
            mid = np.sqrt(lo * hi) if lo > 0 else 0.5 * hi
            c = fp.unstable_count(mid)
            if c.count > 0:
                hi, count = mid, c
            else:
                lo = mid
        exact = fp.crossing(hi, count.closest_theta)
        if exact is not None and lo <= exact.kappa <= hi * (1 + scan.rtol):
            return exact
        return Crossing(hi, count.closest_theta, 1, count.count)


def _crossings_of(result: SpeedResult):
    prev = result.count_at_zero
    for k, th, d, n in zip(result.crossings, result.thetas, result.directions, result.counts_after):
        yield Crossing(float(k), float(th), int(d), abs(int(n) - prev))
        prev = int(n)


def _unique(found, rtol):
    found = sorted(found, key=lambda c: c.kappa)
    out = []
    for c in found:
        if out and abs(c.kappa / out[-1].kappa - 1) < 10 * rtol and abs(c.theta - out[-1].theta) < 1e-3:
            continue
        out.append(c)
    return out


def _assemble(found, n0, evaluations) -> SpeedResult:
    counts, n = [], n0
    for c in found:
        n = max(0, n + c.direction * c.multiplicity)
        counts.append(n)
    return SpeedResult(np.array([c.kappa for c in found]), np.array([c.direction for c in found], dtype=int),
                       np.array(counts, dtype=int), n0, np.array([c.theta for c in found]), True,
                       float("nan"), evaluations)


@dataclass(frozen=True)
class Exact:
    """Exact Floquet stability (delay = period, piecewise-constant coefficients).

    ``predictor_steps`` is the predictor's steps per period of the fastest structural mode."""

    plant: PeriodicPlant
    overlap: float = 1.0
    weights: tuple[float, float] = (0.5, 0.5)
    predictor_steps: float = 3.0
    method = "exact"

    def substeps_at(self, rpm: float) -> int:
        """Sub-steps of the predictor (the structural modes, not the actuator: the predictor
        only has to place the crossings; the exact correction sees every mode)."""
        return steps_for(self.plant.fastest_rate(structural=True), 60.0 / rpm, self.plant.positions,
                         self.predictor_steps)

    def at_speed(self, rpm: float) -> _ExactSpeed:
        T = 60.0 / rpm
        pred = _SdmSpeed(self.plant, self.overlap, T, self.substeps_at(rpm), tuple(self.weights))
        return _ExactSpeed(FloquetProblem.from_plant(self.plant, T, self.overlap), pred)


def _boundary(result: SpeedResult, substeps: int, rho0: float, chatter: float = float("nan")) -> Boundary:
    kc = result.kappa_crit
    status = UNSTABLE_AT_ZERO if result.count_at_zero > 0 else (NO_CROSSING if kc == np.inf else STABLE_TO_UNSTABLE)
    return Boundary(kc, np.asarray(result.crossings, dtype=float), rho0, status, substeps,
                    np.asarray(result.directions, dtype=int), chatter, result.certified, result.error_estimate)


def speed_result(model, rpm: float, scan: KappaScan, m: int | None = None) -> SpeedResult:
    """The certified search of ``model`` at one speed (``m`` overrides the sub-steps)."""
    speed = model.at_speed(rpm) if m is None else model.at_speed(rpm, m)
    brackets, near, mon = monitor_search(speed, scan)
    res = speed.resolve(brackets, near, mon, scan)
    return res if mon.resolved else replace(res, certified=False)


def boundary_at_speed(model, rpm: float, scan: KappaScan) -> Boundary:
    """The stability boundary of a `StabilityModel` at one speed: every crossing up to
    κ_max with its direction, the lowest loss of stability, the chatter frequency there."""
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
