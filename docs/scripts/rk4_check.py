"""Exact κ_crit against an independent RK4 simulation of the DDE at 6 points.

For each (variant, speed) of configs/paper/fig_4_1.yaml: the exact κ_crit, then the growth per
revolution of a direct RK4 time simulation (tests/test_tube_dde.py; no semi-discretization)
at 0.99 and 1.01 κ_crit, beside the exact spectral radius there.

Run: .venv/bin/python docs/scripts/rk4_check.py
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tests.test_tube_dde import simulated_growth  # noqa: E402
from thinwall_cli.methods.boundary import speed_result  # noqa: E402
from thinwall_cli.methods.exact.problem import FloquetProblem  # noqa: E402
from thinwall_cli.methods.exact.search import Exact  # noqa: E402
from thinwall_cli.part.build import build_workpiece  # noqa: E402
from thinwall_cli.part.files import load_case  # noqa: E402
from thinwall_cli.plant.adapters import arm_of, plant_variant  # noqa: E402
from thinwall_cli.studies.lobes import kappa_scan  # noqa: E402

case = load_case(ROOT / "configs" / "paper" / "fig_4_1.yaml").case
work = build_workpiece(case)
scan = kappa_scan(case)
print(f"{'variant':>12} {'rpm':>5} {'kappa_crit':>11} {'f_chatter':>9}   {'rho/RK4 at 0.99':>20}   {'rho/RK4 at 1.01':>20}")
for variant, rpm in (("no_arm", 400), ("no_arm", 1000), ("no_arm", 2500),
                     ("passive_arm", 600), ("passive_arm", 1450), ("passive_arm", 2100)):
    plant = plant_variant(work, variant, arm_of(case))
    res = speed_result(Exact(plant), rpm, scan)
    fp = FloquetProblem.from_plant(plant, 60 / rpm, 1.0)
    cells = []
    for f in (0.99, 1.01):
        k = f * res.kappa_crit
        rho = abs(fp.multiplier(k, np.exp(1j * res.theta_crit)))  # the critical multiplier
        sim = simulated_growth(plant, k, 60 / rpm, per_segment=40, revolutions=160, skip=80)
        cells.append(f"{rho:.5f} / {sim:.5f}")
    hz = fp.chatter_frequency(res.kappa_crit, res.theta_crit)
    print(f"{variant:>12} {rpm:5.0f} {res.kappa_crit:11.6g} {hz:8.2f}Hz   {cells[0]:>20}   {cells[1]:>20}")
