"""Benchmark: the production lobe search against the literal reference, in the same run.

Case: the tube with the passive arm of fig 4.1 (configs/fig_4_1.yaml), k = 18.

1. Per speed: our method (reduced-history monodromy, one block exponential per element
   pass, the κ scan evaluated as one vectorised batch) against the literal reference (the (k+1)n = 342-dimensional monodromy of (2.25)
   and its dense eigenvalues), driven by the same κ search to the same tolerance; the
   boundaries must agree. Both run with BLAS pinned to one thread, as in the sweep workers
   (small matrices on a multi-threaded BLAS are dominated by thread wake-ups, and
   timings then depend on what else the machine runs).
2. What the boundary search saves over a dense κ grid of equal accuracy (evaluation counts;
   the dense grid's time is projected from the measured cost of one evaluation).
3. The speed-up of 2 workers over 1 (loky) on a sweep of more speeds.

The last line is ``speedup: <ratio>`` (reference time / our time, item 1).

Run:  .venv/bin/python bench/lobes.py [--quick]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from thinwall_cli.case import load_case
from thinwall_cli.machining import arm_of, kappa_scan, plant_variant
from thinwall_cli.stability.lobes import SemiDiscretized, boundary_at_speed
from thinwall_cli.stability.sweep import sweep
from thinwall_cli.workpiece import build_workpiece

ROOT = Path(__file__).resolve().parents[1]


class Counting:
    """Wraps a model to count ρ(κ) evaluations."""

    def __init__(self, model):
        self.model, self.count = model, 0

    def substeps_at(self, rpm):
        return self.model.substeps_at(rpm)

    def rho(self, rpm):
        f = self.model.rho(rpm)

        def counted(k):
            self.count += 1
            return f(k)

        return counted

    def rho_many(self, rpm):
        f = self.model.rho_many(rpm)
        if f is None:
            return None

        def counted(ks):
            self.count += len(ks)
            return f(ks)

        return counted


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="few speeds (about a minute)")
    args = ap.parse_args()
    case = load_case(ROOT / "configs" / "fig_4_1.yaml").case
    work = build_workpiece(case)
    plant = plant_variant(work, "passive_arm", arm_of(case))
    scan = kappa_scan(case)
    ours = SemiDiscretized(plant, case.cutting.overlap, 1)
    reference = SemiDiscretized(plant, case.cutting.overlap, 1, literal=True)
    speeds = np.linspace(600, 2400, 4 if args.quick else 12)

    print("1. boundary search per speed, ours vs literal (2.25) reference")
    print(f"{'rpm':>7} {'kappa_crit (N/m)':>17} {'evals':>6} {'ours (s)':>9} {'reference (s)':>14} {'ratio':>7}")
    t_ours = t_ref = 0.0
    evals = []
    pin = threadpool_limits(limits=1)
    for rpm in speeds:
        c = Counting(ours)
        t0 = time.perf_counter()
        a = boundary_at_speed(c, rpm, scan)
        t1 = time.perf_counter()
        b = boundary_at_speed(reference, rpm, scan)
        t2 = time.perf_counter()
        assert a.kappa_crit == b.kappa_crit or abs(a.kappa_crit / b.kappa_crit - 1) < 1e-6, (rpm, a, b)
        t_ours += t1 - t0
        t_ref += t2 - t1
        evals.append(c.count)
        print(f"{rpm:7.0f} {a.kappa_crit:17.6g} {c.count:6d} {t1 - t0:9.3f} {t2 - t1:14.3f} {(t2 - t1) / (t1 - t0):7.1f}")

    pin.unregister()
    per_eval = t_ours / sum(evals)
    dense = int(np.ceil(np.log(scan.kappa_max / scan.kappa_min) / np.log1p(scan.rtol)))
    print("\n2. boundary search against a dense kappa grid of equal accuracy (rtol "
          f"{scan.rtol:g} over [{scan.kappa_min:g}, {scan.kappa_max:g}] N/m)")
    print(f"   boundary search: {np.mean(evals):.0f} evaluations per speed (measured)")
    print(f"   dense grid:      {dense} evaluations per speed (geometric spacing 1 + rtol)")
    print(f"   saving: {dense / np.mean(evals):.0f}x fewer evaluations; projected dense time "
          f"{dense * per_eval:.1f} s per speed at the measured {per_eval * 1e3:.2f} ms per evaluation")

    many = np.linspace(600, 2400, 16 if args.quick else 48)
    todo = range(len(many))
    list(sweep(ours, many[:2], range(2), scan, jobs=2))  # start the worker pool once
    t0 = time.perf_counter()
    r1 = dict(sweep(ours, many, todo, scan, jobs=1))
    t1 = time.perf_counter()
    r2 = dict(sweep(ours, many, todo, scan, jobs=2))
    t2 = time.perf_counter()
    assert all(r1[i].kappa_crit == r2[i].kappa_crit for i in todo)
    print(f"\n3. workers: {len(many)} speeds, 1 worker {t1 - t0:.2f} s, 2 workers {t2 - t1:.2f} s, "
          f"speed-up {(t1 - t0) / (t2 - t1):.2f}x (identical results)")
    print(f"\ntotal over {len(speeds)} speeds: ours {t_ours:.2f} s, reference {t_ref:.2f} s")
    print(f"speedup: {t_ref / t_ours:.1f}")


if __name__ == "__main__":
    main()
