"""Benchmark (not named control.py: the script's folder comes first on sys.path and would
shadow python-control): one controller's certified κ range on the plant, exact against today's check.

The LQG of configs/paper/fig_4_3.yaml (arm set 1, 7e4 N/m) at each speed; its stable range on
the exact closed loop of the plant (methods/exact/closed_loop.py, `controllers.lqg.plant_range`)
against the check `thinwall design` runs by default: the sampled loop on the plant with
m = 4 sub-steps per pass plus m = 2 for its Richardson error estimate (`kappa_range`), the
same certified search settings, BLAS on one thread, warm-up excluded. Printed per speed:
the edges, the m = 4 edge's error against the exact one, and the times.

The m = 4 check is 1-2 % high (the unsafe side), so it is not a reference at equal
accuracy. That is the sampled loop at m = 8 and m = 16 with their Richardson limit (order
2; 1e-6 to 1e-4 from the exact edge), timed too. The last line is ``speedup: <equal-accuracy
reference / exact>`` (total seconds; > 1: the exact check is faster); the line before it
the ratio against today's m = 4 + m = 2 check.

On a stiff part (``--case alu_tube``, modes 2.2-7.5 kHz; no design section there: the
target is ``--factor`` × the uncontrolled exact κ_crit at each speed) the same comparison.

Run:  .venv/bin/python bench/controllers.py [--rpm 900 1500 2100] [--case alu_tube]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

from thinwall_cli import KappaScan, build_part, build_plant, load_case
from thinwall_cli.controllers.lqg import design_lqg, kappa_range, plant_range
from thinwall_cli.studies.common import uncontrolled_limit

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rpm", type=float, nargs="+", default=[900, 1500, 2100])
    ap.add_argument("--case", default="fig_4_3", help="a case in configs/paper or configs/examples (alu_tube: the stiff part)")
    ap.add_argument("--factor", type=float, default=1.2,
                    help="a case without a design section: the target is this times the uncontrolled exact kappa_crit")
    args = ap.parse_args()
    pin = threadpool_limits(limits=1)
    case = load_case(next((ROOT / "configs").glob(f"*/{args.case}.yaml"))).case
    d, mu = case.design, case.cutting.overlap
    plant = build_plant(case, build_part(case), "passive_arm")
    if d is not None:
        scan = KappaScan(d.kappa.max, d.kappa.min, d.kappa.scan_points, d.kappa.rtol)
        targets = {rpm: d.target_kappa for rpm in [1200, *args.rpm]}
    else:  # (the stiff part: no design section; the lobes' κ settings at the ranges' rtol)
        k = case.lobes.kappa
        scan = KappaScan(k.max, k.min, k.scan_points, 1e-3)
        targets = {rpm: args.factor * uncontrolled_limit(plant, mu, rpm, k) for rpm in [1200, *args.rpm]}
    warm = design_lqg(plant, targets[1200], mu, 1200)
    plant_range(plant, warm, targets[1200], mu, 1200, scan)
    kappa_range(plant, warm, targets[1200], mu, 1200, scan, 2)
    t_exact = t_ref = t_eq = 0.0
    for rpm in args.rpm:
        target = targets[rpm]
        ctrl = design_lqg(plant, target, mu, rpm)
        t0 = time.perf_counter()
        ex = plant_range(plant, ctrl, target, mu, rpm, scan)
        t1 = time.perf_counter()
        r4 = kappa_range(plant, ctrl, target, mu, rpm, scan, 4)
        r2 = kappa_range(plant, ctrl, target, mu, rpm, scan, 2)
        t2 = time.perf_counter()
        r8 = kappa_range(plant, ctrl, target, mu, rpm, scan, 8)
        r16 = kappa_range(plant, ctrl, target, mu, rpm, scan, 16)
        t3 = time.perf_counter()
        rich = r16.high + (r16.high - r8.high) / 3
        t_exact, t_ref, t_eq = t_exact + (t1 - t0), t_ref + (t2 - t1), t_eq + (t3 - t2)
        print(f"{rpm:6.0f} rpm  exact [{ex.low:.6g}, {ex.high:.6g}] at target {ex.stable_at_target!s:5s} "
              f"{t1 - t0:7.1f} s   m = 4 [{r4.low:.6g}, {r4.high:.6g}] (upper edge {100 * (r4.high / ex.high - 1):+.2f} %), "
              f"m = 2 [{r2.low:.6g}, {r2.high:.6g}]  {t2 - t1:7.1f} s   m = 8, 16 Richardson {rich:.6g} "
              f"({rich / ex.high - 1:+.1e})  {t3 - t2:7.1f} s", flush=True)
    pin.unregister()
    print(f"\ntotal over {len(args.rpm)} speeds: exact {t_exact:.1f} s, m = 4 + m = 2 {t_ref:.1f} s, "
          f"m = 8 + m = 16 {t_eq:.1f} s")
    print(f"against today's m = 4 + m = 2 check (1-2 % high): {t_ref / t_exact:.2f}")
    print(f"speedup: {t_eq / t_exact:.2f}")


if __name__ == "__main__":
    main()
