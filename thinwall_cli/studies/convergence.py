"""The discretisation error of a generated tube's lobes: the absolute limit on the mesh one
refinement finer (`part.build.refined_case`: twice the elements axially and around, and
through the wall for hex8), stored with the table and printed, with a warning above 1 %.

A lobe's flank magnifies a frequency error (on the aluminium sleeve a 0.1 % frequency change
moved κ at 2500 rpm by 3 %), so the finer part is not compared at one speed: its lobe
minimum moves in speed with its frequencies, by about the largest relative change δ of the
kept modes' frequencies. The finer part's limit is the lowest of its κ_crit at 9 speeds over
Ω_min (1 ± 2δ) within the table's speed range around the reported minimum (the traced one where the table is traced, else
the grid's; δ taken in [0.1 %, 10 %]: a mesh whose modes move by more is far from converged
anyway), an upper bound of its lobe minimum there, and the estimate is
κ_reported / κ_finer − 1 (positive: the reported limit is above the finer mesh's, the
unsafe side).
"""
from __future__ import annotations

import numpy as np

from thinwall_cli.case import Case
from thinwall_cli.methods.boundary import KappaScan, speed_boundary
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.part.build import build_workpiece, refined_case
from thinwall_cli.plant.adapters import arm_of, plant_variant, process_damping_of, tool_of
from thinwall_cli.results.queries import reported_limit
from thinwall_cli.results.store import ATTRS

TOLERANCE = 0.01  # a discretisation error estimate above this is warned about


def mesh_error(case: Case, tables: dict[str, dict], scan: KappaScan) -> dict[str, dict]:
    """Per exact table of a generated tube, the attributes of its discretisation error
    estimate (module docstring): ``mesh_error_estimate``, ``mesh_refined_kappa``,
    ``mesh_refined_rpm``, ``mesh_refined`` (the finer mesh), ``mesh_frequency_change``."""
    if not case.generated:
        return {}
    todo = {v: reported_limit(t, positive=True) for v, t in tables.items()
            if t.get(ATTRS, {}).get("method") == "exact" and v.removesuffix("_regenerative") in ("no_arm", "passive_arm")}
    todo = {v: m for v, m in todo.items() if m is not None}
    if not todo:
        return {}
    coarse = build_workpiece(case)
    fine_case = refined_case(case)
    fine = build_workpiece(fine_case)
    keep = case.modes.keep
    delta = float(np.max(np.abs(np.sqrt(fine.part.omega2[:keep] / coarse.part.omega2[:keep]) - 1)))
    ms = fine_case.mesh
    words = f"{ms.axial} x {ms.circumferential} x {ms.radial} {ms.element}"
    out = {}
    for v, (rpm, kappa) in todo.items():
        variant = v.removesuffix("_regenerative")  # a process-damping case's regenerative twin
        damping = 0.0 if v != variant else process_damping_of(case, fine)
        model = Exact(plant_variant(fine, variant, arm_of(case), tool_of(case), damping), case.cutting.overlap)
        grid = np.asarray(tables[v]["speed_rpm"], dtype=float)
        speeds = rpm * (1 + np.linspace(-2, 2, 9) * min(max(delta, 1e-3), 0.1))  # within ±20 % of the minimum
        speeds = np.unique(np.clip(speeds, grid.min(), grid.max()))  # the table's range: no limit beyond it
        found = [speed_boundary(model, float(r), scan) for r in speeds]
        values = [(b.kappa_crit, r) for b, r in zip(found, speeds) if b.certified and 0 < b.kappa_crit < np.inf]
        if not values:
            continue
        k_fine, r_fine = min(values)
        out[v] = {"mesh_error_estimate": kappa / k_fine - 1, "mesh_refined_kappa": k_fine, "mesh_refined_rpm": r_fine,
                  "mesh_refined": words, "mesh_frequency_change": delta}
    return out
