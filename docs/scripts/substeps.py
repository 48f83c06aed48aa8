"""How the tube's lobe moves with the sub-steps m (k = 18·m), DESIGN §3 "Convergence is a parameter".

Critical κ of the no-arm tube of configs/fig_4_1.yaml at a few speeds for m = 1, 2, 4, 8, 16
and the m the default rule picks (8 steps per shortest kept modal period).

Run: .venv/bin/python docs/scripts/substeps.py
"""
from pathlib import Path

import numpy as np

from thinwall_cli.case import load_case
from thinwall_cli.machining import kappa_scan, plant_variant
from thinwall_cli.stability.lobes import SemiDiscretized, boundary_at_speed
from thinwall_cli.workpiece import build_workpiece

case = load_case(Path(__file__).resolve().parents[2] / "configs" / "fig_4_1.yaml").case
work = build_workpiece(case)
plant = plant_variant(work, "no_arm", None)
scan = kappa_scan(case)
w_max = float(np.max(work.kept_modes.omega))
ms = (1, 2, 4, 8, 16)
print(f"{'rpm':>6} " + " ".join(f"{'m=' + str(m):>10}" for m in ms) + f" {'rule m':>7} {'rule κ':>10}")
for rpm in (300, 600, 900, 1450, 2400):
    row = [boundary_at_speed(SemiDiscretized(plant, 1.0, m), rpm, scan).kappa_crit for m in ms]
    auto = SemiDiscretized(plant, 1.0, 0, w_max, case.sdm.steps_per_mode_period)
    b = boundary_at_speed(auto, rpm, scan)
    print(f"{rpm:6.0f} " + " ".join(f"{k:10.4g}" for k in row) + f" {b.substeps:7d} {b.kappa_crit:10.4g}")
