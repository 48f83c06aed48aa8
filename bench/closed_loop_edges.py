"""Benchmark of accuracy: the exact closed loop's κ edges against the sampled
closed loop on plants m = 8 and m = 16 times finer per pass, extrapolated (Richardson,
order 2), for the controllers we ship: fig 4.3's LQG (arm set 1, 7e4 N/m) at 900, 1500,
2100 rpm, fig 4.2's (set 2, 2e5 N/m) at 1500 and 2400 rpm, and fig 5.9's two μ controllers
at 1450 rpm (D-K as `thinwall robust`, configs/paper/fig_5_9.yaml). Every finite edge above 0 of
the range around the target (LQG) or κ0 (μ) is compared. Not timed.

Printed per controller: the exact range, the m = 8 and 16 ranges, the extrapolated edges
and their relative gap to the exact ones; last line ``max relative gap: <g>`` (the target:
≤ 1e-4).

Run:  .venv/bin/python bench/closed_loop_edges.py   (about 10 min on one core)
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from thinwall_cli import KappaScan, build_part, build_plant, load_case
from thinwall_cli.controllers.lqg import Weights, design_lqg, kappa_range, plant_range
from thinwall_cli.controllers.robust import (
    RobustWeights,
    certified_interval,
    dk_iteration,
    generalized_plant,
    reduce,
)

ROOT = Path(__file__).resolve().parents[1]


def _setup(name):
    case = load_case(next((ROOT / "configs").glob(f"*/{name}.yaml"))).case
    return case, build_plant(case, build_part(case), "passive_arm")


def _lqg(name, speeds):
    case, plant = _setup(name)
    d, mu = case.design, case.cutting.overlap
    scan = KappaScan(d.kappa.max, d.kappa.min, d.kappa.scan_points, d.kappa.rtol)
    w = Weights(**d.weights.model_dump())
    for rpm in speeds:
        ctrl = design_lqg(plant, d.target_kappa, mu, rpm, w)
        yield (f"{name} LQG {d.target_kappa:g} at {rpm:g} rpm",
               lambda m, ctrl=ctrl, rpm=rpm: (plant_range(plant, ctrl, d.target_kappa, mu, rpm, scan) if m == "exact"
                                              else kappa_range(plant, ctrl, d.target_kappa, mu, rpm, scan, m)))


def _mu():
    case, plant = _setup("fig_5_9")
    rb, mu = case.robust, case.cutting.overlap
    scan = KappaScan(rb.kappa.max, rb.kappa.min, rb.kappa.scan_points, rb.kappa.rtol)
    for lo, hi in rb.ranges:
        gp = generalized_plant(plant, rb.speed, lo, hi, mu, RobustWeights(**rb.weights.model_dump()), rb.design_substeps)
        dk = dk_iteration(dataclasses.replace(gp, P=reduce(gp.P, 1e-9).G), rb.iterations)
        yield (f"fig_5_9 mu [{lo:g}, {hi:g}] at {rb.speed:g} rpm",
               lambda m, K=dk.K, k0=gp.kappa0: certified_interval(plant, rb.speed, K, k0, scan, mu, m))


def main():
    pin = threadpool_limits(limits=1)
    worst = 0.0
    for label, rng in [*_lqg("fig_4_3", (900, 1500, 2100)), *_lqg("fig_4_2", (1500, 2400)), *_mu()]:
        ex, r8, r16 = rng("exact"), rng(8), rng(16)
        gaps = []
        for side in ("low", "high"):
            e, a, b = (getattr(r, side) for r in (ex, r8, r16))
            if all(np.isfinite(v) and v > 0 for v in (e, a, b)):
                rich = b + (b - a) / 3
                gaps.append(f"{side} {rich:.8g} ({rich / e - 1:+.1e})")
                worst = max(worst, abs(rich / e - 1))
        print(f"{label}: exact [{ex.low:.8g}, {ex.high:.8g}]  m = 8 [{r8.low:.7g}, {r8.high:.7g}]  "
              f"m = 16 [{r16.low:.7g}, {r16.high:.7g}]  Richardson " + ("; ".join(gaps) or "no edge above 0"),
              flush=True)
    pin.unregister()
    print(f"max relative gap: {worst:.1e}")


if __name__ == "__main__":
    main()
