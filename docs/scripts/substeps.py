"""How the ch. 2 SDM lobe approaches the exact one with the sub-steps m (k = 18·m).

Critical κ of the no-arm tube of configs/paper/fig_4_1.yaml at a few speeds for m = 1, 2, 4, 8, 16,
against the exact Floquet value (the default method), in % above exact.

Run: .venv/bin/python docs/scripts/substeps.py
"""
from pathlib import Path

from thinwall_cli.methods.boundary import boundary_at_speed
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.methods.sdm.lobes import SemiDiscretized
from thinwall_cli.part.build import build_workpiece
from thinwall_cli.part.files import load_case
from thinwall_cli.plant.adapters import plant_variant
from thinwall_cli.studies.lobes import kappa_scan

case = load_case(Path(__file__).resolve().parents[2] / "configs" / "paper" / "fig_4_1.yaml").case
plant = plant_variant(build_workpiece(case), "no_arm", None)
scan = kappa_scan(case)
ms = (1, 2, 4, 8, 16)
print(f"{'rpm':>6} {'exact':>10} " + " ".join(f"{'m=' + str(m):>9}" for m in ms))
for rpm in (300, 600, 900, 1450, 2400):
    exact = boundary_at_speed(Exact(plant), rpm, scan).kappa_crit
    row = [boundary_at_speed(SemiDiscretized(plant, 1.0, m), rpm, scan).kappa_crit / exact - 1 for m in ms]
    print(f"{rpm:6.0f} {exact:10.5g} " + " ".join(f"{100 * e:8.2f}%" for e in row))
