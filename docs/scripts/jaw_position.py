"""How the jaw position of configs/paper/table_3_2.yaml was chosen (docs/assumptions.md).

The dissertation does not say which elements the three jaws hold relative to element 1.
Rotating the clamp leaves the eigenvalues unchanged (the mesh is 18-fold symmetric), but it
changes the static response of table 3.3. For each of the six distinct jaw offsets this
prints the correlation of our full-FEM y displacements with the dissertation's Abaqus
column (a shape measure, independent of the overall stiffness, which the coarse mesh and
the unknown length set) and the amplitude ratio at element 1.

Run: .venv/bin/python docs/scripts/jaw_position.py
"""
from pathlib import Path

import numpy as np

from thinwall_cli.part.build import build_workpiece, static_check
from thinwall_cli.part.files import load_case

case = load_case(Path(__file__).resolve().parents[2] / "configs" / "paper" / "table_3_2.yaml").case
print(f"{'offset':>6} {'first_jaw_deg':>13} {'jaw elements':>14} {'correlation':>11} {'y1 ours/paper':>14}")
for offset in range(6):
    angle = case.mesh.first_element_deg + 20.0 * offset
    c = case.model_copy(update={"clamp": case.clamp.model_copy(update={"first_jaw_deg": angle})})
    s = static_check(build_workpiece(c), c)
    ref = s["fem_y_reference"]
    corr = np.corrcoef(s["fem_y"], ref)[0, 1]
    elems = ", ".join(str(1 + offset + 6 * j) for j in range(3))
    print(f"{offset:>6} {angle:>13g} {elems:>14} {corr:>11.4f} {s['fem_y'][0] / ref[0]:>14.3f}")
