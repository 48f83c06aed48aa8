"""An independent check of the exact search below κ_crit: the exact argument-principle count
on a dense geometric κ grid (200 points from 1e3 N/m to 0.999 κ_crit) must be 0 everywhere,
i.e. no unstable window below the reported boundary that the search skipped. Low speeds of
the fig 4.1 passive-arm case, where the lobes are narrow and k = 18 was far off.

Run: .venv/bin/python docs/scripts/dense_count.py
"""
from pathlib import Path

import numpy as np

from thinwall_cli.methods.boundary import boundary_at_speed
from thinwall_cli.methods.exact.problem import FloquetProblem
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.part.build import build_workpiece
from thinwall_cli.part.files import load_case
from thinwall_cli.plant.adapters import arm_of, plant_variant
from thinwall_cli.studies.lobes import kappa_scan

case = load_case(Path(__file__).resolve().parents[2] / "configs" / "paper" / "fig_4_1.yaml").case
plant = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
scan = kappa_scan(case)
for rpm in (300, 370, 450, 800):
    kc = boundary_at_speed(Exact(plant), rpm, scan).kappa_crit
    fp = FloquetProblem.from_plant(plant, 60 / rpm, 1.0)
    counts = [fp.unstable_count(k).count for k in np.geomspace(1e3, 0.999 * kc, 200)]
    print(f"{rpm:5.0f} rpm: kappa_crit {kc:10.6g}; exact count > 0 at {sum(c > 0 for c in counts)} of 200 points "
          f"below it; count at 1.001 kappa_crit {fp.unstable_count(1.001 * kc).count}")
