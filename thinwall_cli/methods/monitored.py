"""The search of a model whose own multipliers are its monitor (`OwnMonitor`): the
semi-discretized and κ-isolated speed models and the sampled closed loops of a controller.
Brackets from `search.monitor_search` are refined by Brent on the order statistic of the
multipliers' moduli, and their gaps checked by counts; a time-invariant plant is counted on
its step characteristic instead (`exact.search.count_search`)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.optimize import brentq

from thinwall_cli.methods.exact.search import (
    count_search,
    recheck_gaps,
)
from thinwall_cli.methods.search import (
    Bracket,
    KappaScan,
    Monitor,
    SpeedResult,
    monitor_search,
)


class OwnMonitor:
    """Shared by sdm and isolated: brackets refined by Brent on the order statistic. The
    refinement bisects counts only where a bracket's end counts differ, so a window inside
    a wide bracket can escape it: every bracket is narrowed to 5 % (on fig 4.3's tables,
    25 % lost 14 and 12 of 485 and 471 crossings, windows about 1 % wide)."""

    later_width = 0.05
    invariant = None  # an `InvariantProblem` where the plant is time-invariant

    def search(self, scan: KappaScan) -> SpeedResult:
        """A time-invariant plant: `count_search` on the method's own step characteristic
        (methods/sdm/invariant.py; the same multipliers, counted instead of computed). Else
        `monitored_search`."""
        inv = self.invariant
        if inv is None:
            return self.monitored_search(scan)
        res = count_search(inv, scan)
        return replace(res, thetas=inv.z_angle(res.thetas))

    def monitored_search(self, scan: KappaScan) -> SpeedResult:
        """`search.monitor_search` on the model's own multipliers, then `resolve`; not
        certified when the monitor ran out of evaluations."""
        brackets, near, mon = monitor_search(self, scan)
        res = self.resolve(brackets, near, mon, scan)
        return res if mon.resolved else replace(res, certified=False)

    def resolve(self, brackets, near_misses, monitor: Monitor, scan: KappaScan) -> SpeedResult:
        found = []
        if scan.first_only:
            brackets = brackets[:1]
        for b in brackets:
            inside = []
            self._refine(b.kappa_lo, b.kappa_hi, b.count_lo, b.count_hi, scan, inside, 0)
            found += self._verify(b, inside, scan)
        found.sort()
        n0 = int(monitor.counts()[0])  # the monitor starts at κ = 0
        top = brackets[0].kappa_hi if scan.first_only and brackets else scan.kappa_max
        return SpeedResult(np.array([f[0] for f in found]), np.array([f[2] for f in found], dtype=int),
                           np.array([f[3] for f in found], dtype=int), n0,
                           np.array([f[1] for f in found]), True, float("nan"), len(monitor.kappas), top)

    def _count(self, kappa):
        return int(np.sum(np.abs(self.multipliers(np.array([kappa]))[0]) > 1.0))

    def _verify(self, b: Bracket, found: list, scan: KappaScan, rounds: int = 3) -> list:
        """Step control does not reach into a bracket: its gaps between crossings are
        checked by counts (`recheck_gaps`) and refined again where they disagree — a
        window inside the bracket, or two crossings whose changes cancel."""
        for _ in range(rounds):
            found.sort()
            extra = []
            recheck_gaps([b.kappa_lo] + [f[0] for f in found] + [b.kappa_hi], [b.count_lo] + [f[3] for f in found],
                          b.count_hi, self._count,
                          lambda lo, hi, nlo, nhi: self._refine(lo, hi, nlo, nhi, scan, extra, 0), 10 * scan.rtol)
            extra = [e for e in extra if all(abs(e[0] / f[0] - 1) > scan.rtol for f in found)]
            if not extra:
                break
            found = found + extra
        return found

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
