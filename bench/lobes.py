"""Benchmark: the default exact method against the ch. 2 semi-discretization at equal accuracy.

Case: the tube with the passive arm of fig 4.1 (configs/paper/fig_4_1.yaml), its κ range.

1. Per speed: the exact Floquet method (certified search on a predictor, Newton on the exact
   problem, exact counts) against the ch. 2 SDM at the smallest sub-step count m whose
   κ_crit is within 0.1 % of the exact one (any integer: its cheapest run at equal accuracy),
   both through the same certified search; warm-up excluded (one speed is run first and not
   timed), BLAS pinned to one thread.
   Then (unless ``--crossings all``) the same with every crossing to κ_max, the count
   function, at the same m: a second line.
2. The old literal (2.25) reference against the reduced-history map at k = 18, same search.
3. ``--sweep``: the wall time of the demo sweep (both variants, the case's speeds, 2 workers).

The last line is ``speedup: <ratio>`` (SDM time at equal accuracy / exact time, item 1).

Both searches resolve the same thing: the edges of the stable set (default), every crossing
(``--crossings all``, the count function) or the first loss of stability.

Run:  .venv/bin/python bench/lobes.py [--quick] [--sweep] [--tol 1e-4] [--rpm 1500 ...] [--crossings all]
"""
from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq
from threadpoolctl import threadpool_limits

from thinwall_cli import Exact, boundary_at_speed, build_part, build_plant, kappa_scan, load_case
from thinwall_cli.methods.boundary import speed_boundary
from thinwall_cli.methods.sdm.lobes import SemiDiscretized
from thinwall_cli.parallel.sweep import sweep
from thinwall_cli.studies.lobes import speeds

ROOT = Path(__file__).resolve().parents[1]


def timed(model, rpm, scan):
    t0 = time.perf_counter()
    b = boundary_at_speed(model, rpm, scan)
    return b, time.perf_counter() - t0


def sdm_kappa(plant, mu, rpm, m, guess):
    """SDM κ_crit near ``guess`` (the branch that crosses there), by Brent on ρ − 1."""
    speed = SemiDiscretized(plant, mu, m).at_speed(rpm)
    g = lambda k: np.max(np.abs(speed.multipliers(np.array([k]))[0])) - 1  # noqa: E731
    lo, hi = 0.5 * guess, 2.0 * guess
    if g(lo) > 0 or g(hi) < 0:
        return np.inf
    return brentq(g, lo, hi, rtol=1e-8)


def smallest_m(plant, mu, rpm, exact, tol=1e-3, limit=64):
    """The smallest sub-step count m whose SDM κ_crit is within ``tol`` of the exact one
    (the SDM's cheapest run at equal accuracy): doubled until within, then bisected between
    the last two (the error falls monotonically in m, ~1/m²). Found cheaply by Brent on ρ."""
    ok = lambda m: abs(sdm_kappa(plant, mu, rpm, m, exact) / exact - 1) <= tol  # noqa: E731
    hi = 1
    while hi < limit and not ok(hi):
        hi *= 2
    lo = hi // 2  # not within (or 0)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="3 speeds instead of 4 (skips the slowest)")
    ap.add_argument("--sweep", action="store_true", help="also time the demo's whole sweep on 2 workers")
    ap.add_argument("--tol", type=float, default=1e-3, help="the equal accuracy in kappa_crit (default 0.1 %%)")
    ap.add_argument("--rpm", type=float, nargs="+", help="the speeds (default 1000 1500 2100 2700)")
    ap.add_argument("--crossings", default="edges", choices=["edges", "all", "first"],
                    help="what both searches resolve (default: the stable set's edges)")
    args = ap.parse_args()
    case = load_case(ROOT / "configs" / "paper" / "fig_4_1.yaml").case
    work = build_part(case)
    plant = build_plant(case, work, "passive_arm")
    scan = dataclasses.replace(kappa_scan(case), crossings=args.crossings)  # whatever the case says
    mu = case.cutting.overlap
    rpms = args.rpm or ([1500, 2100, 2700] if args.quick else [1000, 1500, 2100, 2700])
    exact = Exact(plant, mu)
    pin = threadpool_limits(limits=1)
    timed(exact, 1450, scan)  # warm-up
    timed(SemiDiscretized(plant, mu, 2), 1450, scan)

    print(f"1. exact method vs ch. 2 SDM at the sub-steps that reach {100 * args.tol:g} % in kappa_crit (same search)")
    print(f"{'rpm':>6} {'exact (N/m)':>12} {'t exact':>8} {'m':>3} {'k':>4} {'SDM (N/m)':>12} {'error':>8} "
          f"{'t SDM':>8} {'ratio':>7}")
    t_exact = t_sdm = 0.0
    steps = {}
    for rpm in rpms:
        e, te = timed(exact, rpm, scan)
        m = steps[rpm] = smallest_m(plant, mu, rpm, e.kappa_crit, args.tol, limit=256)
        s, ts = timed(SemiDiscretized(plant, mu, m), rpm, scan)
        err = s.kappa_crit / e.kappa_crit - 1
        t_exact += te
        t_sdm += ts
        print(f"{rpm:6.0f} {e.kappa_crit:12.6g} {te:8.2f} {m:3d} {18 * m:4d} {s.kappa_crit:12.6g} "
              f"{100 * err:7.3f}% {ts:8.2f} {ts / te:7.1f}")
    if scan.crossings != "all":
        every = dataclasses.replace(scan, crossings="all")
        timed(exact, 1450, every)  # warm-up
        print("\n1b. the same with every crossing to kappa.max (the count function), the same m")
        print(f"{'rpm':>6} {'crossings':>9} {'t exact':>8} {'m':>3} {'crossings':>9} {'t SDM':>8} {'ratio':>7}")
        ta = tb = 0.0
        for rpm in rpms:
            (e, te), (s, ts) = timed(exact, rpm, every), timed(SemiDiscretized(plant, mu, steps[rpm]), rpm, every)
            ta, tb = ta + te, tb + ts
            print(f"{rpm:6.0f} {len(e.crossings):9d} {te:8.2f} {steps[rpm]:3d} {len(s.crossings):9d} {ts:8.2f} "
                  f"{ts / te:7.1f}")
        print(f"count function: exact {ta:.2f} s, SDM {tb:.2f} s, ratio {tb / ta:.1f}")

    print("\n2. reduced-history map vs the literal (2.25) reference, k = 18, same search")
    print(f"{'rpm':>6} {'kappa_crit (N/m)':>17} {'reduced (s)':>12} {'literal (s)':>12} {'ratio':>7}")
    for rpm in rpms[:2]:
        a, ta = timed(SemiDiscretized(plant, mu, 1), rpm, scan)
        b, tb = timed(SemiDiscretized(plant, mu, 1, literal=True), rpm, scan)
        assert abs(a.kappa_crit / b.kappa_crit - 1) < 1e-6, (rpm, a.kappa_crit, b.kappa_crit)
        print(f"{rpm:6.0f} {a.kappa_crit:17.6g} {ta:12.2f} {tb:12.2f} {tb / ta:7.1f}")
    pin.unregister()

    if args.sweep:
        rpm_all = speeds(case)
        t0 = time.perf_counter()
        for variant in case.lobes.variants:
            model = Exact(build_plant(case, work, variant), mu)
            dict(sweep(model, rpm_all, range(len(rpm_all)), scan, jobs=2, fn=speed_boundary))
        print(f"\n3. demo sweep (exact, {len(case.lobes.variants)} variants x {len(rpm_all)} speeds, 2 workers): "
              f"{time.perf_counter() - t0:.0f} s")
    print(f"\ntotal over {len(rpms)} speeds: exact {t_exact:.2f} s, SDM at equal accuracy {t_sdm:.2f} s")
    print(f"speedup: {t_sdm / t_exact:.1f}")


if __name__ == "__main__":
    main()
