"""Benchmark: the exact method's cost on a stiff part against the soft tube.

The same search (exact lobes, first loss of stability, the case's κ settings) on the soft
tube of fig 4.1 (configs/paper/fig_4_1.yaml, modes 46-119 Hz) and on the aluminium tube of
configs/examples/alu_tube.yaml (modes 2.2-7.5 kHz), seconds per speed at 500, 1000, 3000 and 6000 rpm,
both variants, BLAS on one thread, warm-up excluded. The reference is the search it replaced:
a semi-discretized predictor at 3 steps per period of the fastest mode, whose sub-steps (and
a monodromy of dimension n + 2·18·m) grow with f_max·T; its sub-step count is printed, not
run (m = 132 at 500 rpm took 1186 s for one speed).

The last line is ``stiffness cost ratio: <stiff/soft>`` (total seconds).

Run:  .venv/bin/python bench/stiff.py [--rpm 500 1000 3000 6000] [--crossings first|edges|all]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

from thinwall_cli import Exact, KappaScan, build_part, build_plant, load_case
from thinwall_cli.methods.boundary import speed_result, steps_for

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rpm", type=float, nargs="+", default=[500, 1000, 3000, 6000])
    ap.add_argument("--crossings", default="first", choices=["first", "edges", "all"])
    args = ap.parse_args()
    pin = threadpool_limits(limits=1)
    totals = {}
    for name in ("fig_4_1", "alu_tube"):
        case = load_case(next((ROOT / "configs").glob(f"*/{name}.yaml"))).case
        work = build_part(case)
        k = case.lobes.kappa
        scan = KappaScan(k.max, k.min, k.scan_points, k.rtol, crossings=args.crossings)
        totals[name] = 0.0
        for variant in ("no_arm", "passive_arm"):
            plant = build_plant(case, work, variant)
            model = Exact(plant, case.cutting.overlap)
            speed_result(model, 1450.0, scan)  # warm-up
            fmax = plant.fastest_rate(structural=True) / (2 * 3.141592653589793)
            for rpm in args.rpm:
                t0 = time.perf_counter()
                r = speed_result(model, rpm, scan)
                dt = time.perf_counter() - t0
                totals[name] += dt
                m_old = steps_for(plant.fastest_rate(structural=True), 60.0 / rpm, plant.positions, 3.0)
                print(f"{name:9s} {variant:12s} f_max {fmax:7.0f} Hz {rpm:6.0f} rpm  kappa_crit {r.kappa_crit:12.6g} "
                      f"certified {r.certified!s:5s} counts {r.evaluations:4d}  {dt:7.2f} s  "
                      f"(old predictor: m = {m_old})", flush=True)
    pin.unregister()
    print(f"\ntotal: soft {totals['fig_4_1']:.2f} s, stiff {totals['alu_tube']:.2f} s over "
          f"{2 * len(args.rpm)} speeds each")
    print(f"stiffness cost ratio: {totals['alu_tube'] / totals['fig_4_1']:.1f}")


if __name__ == "__main__":
    main()
