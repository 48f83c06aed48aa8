"""How often the old fixed 80-point κ scan (before the certified search) was wrong.

For the k = 18 SDM lobes of configs/paper/fig_4_1.yaml (both variants, 271 speeds 300–3000 rpm):
the old search — ρ(κ) − 1 at κ = 0 and 80 geometric points from 1e2 to 1e7 N/m, Brent on
each sign change, the first stable → unstable one reported — against the certified search
of methods/search.py on the same model. Prints the speeds where they differ by more than
0.1 % and the worst case.

Run: .venv/bin/python docs/scripts/old_scan.py
"""
from pathlib import Path

import numpy as np
from scipy.optimize import brentq
from threadpoolctl import threadpool_limits

from thinwall_cli.methods.boundary import boundary_at_speed
from thinwall_cli.methods.sdm.lobes import SemiDiscretized
from thinwall_cli.part.build import build_workpiece
from thinwall_cli.part.files import load_case
from thinwall_cli.plant.adapters import arm_of, plant_variant
from thinwall_cli.studies.lobes import kappa_scan

case = load_case(Path(__file__).resolve().parents[2] / "configs" / "paper" / "fig_4_1.yaml").case
work = build_workpiece(case)
scan = kappa_scan(case)
grid = np.concatenate([[0.0], np.geomspace(1e2, 1e7, 80)])
speeds = np.linspace(300, 3000, 271)
with threadpool_limits(1):
    for variant in case.lobes.variants:
        model = SemiDiscretized(plant_variant(work, variant, arm_of(case)), 1.0, 1)
        wrong = []
        for rpm in speeds:
            speed = model.at_speed(rpm)
            rho = lambda k: np.max(np.abs(speed.multipliers(np.array([k]))[0])) - 1  # noqa: E731
            g = np.array([np.max(np.abs(z)) for z in speed.multipliers(grid)]) - 1
            up = np.flatnonzero((g[:-1] < 0) & (g[1:] >= 0))
            old = 0.0 if g[0] >= 0 else (brentq(rho, grid[up[0]], grid[up[0] + 1], rtol=1e-6) if up.size else np.inf)
            new = boundary_at_speed(model, rpm, scan).kappa_crit
            if not (old == new or abs(old / new - 1) < 1e-3):
                wrong.append((rpm, old, new))
        print(f"{variant}: old scan wrong (> 0.1 %) at {len(wrong)} of {len(speeds)} speeds")
        for rpm, old, new in sorted(wrong, key=lambda w: -abs(w[1] / w[2] - 1))[:8]:
            print(f"   {rpm:6.0f} rpm: old {old:10.5g}  certified {new:10.5g}  ({100 * (old / new - 1):+.1f} %)")
