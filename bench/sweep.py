"""Benchmark: the traced lobe curve against independent speeds, for the absolute limit.

fig 4.1's tube (configs/paper/fig_4_1.yaml), both variants, exact method, first loss of stability,
over a speed window (default 300-600 rpm, where its absolute limit lies), BLAS on one thread,
one process, warm-up excluded.

- traced: the case's 30 rpm grid (independent certified searches) plus the trace between its
  speeds (methods/trace.py); its absolute limit is the lowest traced lobe minimum.
- independent: the straightforward way to the same curve, a uniform grid of independent
  certified searches, halved in spacing (from 30 rpm) until every traced lobe minimum is
  matched to ``--tol`` (0.1 %) by the grid's lowest κ_crit within one spacing of it (the
  lowest one alone can be hit by luck: a grid point 0.1 rpm from it); its time is that of
  the final grid (every speed in it computed once).

Prints per variant the three absolute limits (30 rpm grid, traced, final dense grid) and
times; the last line is ``traced speedup: <independent/traced>`` (both variants).

Run:  .venv/bin/python bench/sweep.py [--start 300] [--stop 600] [--tol 1e-3]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from thinwall_cli import Exact, KappaScan, build_part, build_plant, load_case
from thinwall_cli.methods.boundary import speed_result
from thinwall_cli.methods.trace import Characteristic, trace_interval

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--start", type=float, default=300.0)
    ap.add_argument("--stop", type=float, default=600.0)
    ap.add_argument("--tol", type=float, default=1e-3)
    args = ap.parse_args()
    pin = threadpool_limits(limits=1)
    case = load_case(ROOT / "configs" / "paper" / "fig_4_1.yaml").case
    work = build_part(case)
    k = case.lobes.kappa
    scan = KappaScan(k.max, k.min, k.scan_points, k.rtol, crossings="first")
    n = int(round((args.stop - args.start) / 30.0)) + 1
    totals = {"traced": 0.0, "independent": 0.0}
    for variant in ("no_arm", "passive_arm"):
        model = Exact(build_plant(case, work, variant), case.cutting.overlap)
        ch = Characteristic.of(model.plant, model.overlap)
        speed_result(model, 1450.0, scan)  # warm-up
        trace_interval(ch, 1450.0, 1460.0, (speed_result(model, 1450.0, scan).kappa_crit,
                                            speed_result(model, 1450.0, scan).theta_crit), scan)

        t0 = time.perf_counter()
        grid = np.linspace(args.start, args.stop, n)
        res = [speed_result(model, r, scan) for r in grid]
        k_grid = min(r.kappa_crit for r in res)
        minima, points = [], []
        for i in range(n - 1):
            tr = trace_interval(ch, grid[i], grid[i + 1], (res[i].kappa_crit, res[i].theta_crit), scan)
            minima += [(m[0], m[1]) for m in tr.minima]
            points += [c for c, ok in zip(tr.kappa, tr.certified) if ok]
        k_traced = min([k_grid] + points + [m[1] for m in minima])
        t_traced = time.perf_counter() - t0

        times, values = {}, {}
        spacing = 30.0
        while True:
            speeds = np.round(np.arange(args.start, args.stop + 1e-9, spacing), 9)
            for r in speeds:
                if r not in values:
                    t1 = time.perf_counter()
                    values[r] = speed_result(model, r, scan).kappa_crit
                    times[r] = time.perf_counter() - t1
            k_dense = min(values[r] for r in speeds)
            matched = all(min(values[r] for r in speeds if abs(r - rm) <= spacing) <= km * (1 + args.tol)
                          for rm, km in minima)
            if matched or spacing < 0.05:
                break
            spacing /= 2
        t_dense = sum(times[r] for r in speeds)
        totals["traced"] += t_traced
        totals["independent"] += t_dense
        print(f"{variant:12s} absolute limit: grid 30 rpm {k_grid:.6g} N/m ({100 * (k_grid / k_traced - 1):.1f} % above), "
              f"traced {k_traced:.8g} N/m ({len(minima)} lobe minima) in {t_traced:.1f} s; independent "
              f"{len(speeds)} speeds at {spacing:g} rpm (every minimum to {args.tol:g}): {k_dense:.8g} N/m "
              f"({100 * (k_dense / k_traced - 1):.3f} % above) in {t_dense:.1f} s",
              flush=True)
    pin.unregister()
    print(f"traced speedup: {totals['independent'] / totals['traced']:.1f}")


if __name__ == "__main__":
    main()
