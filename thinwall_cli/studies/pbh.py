"""The PBH study (``pbh`` section): stabilisability of the lifted passive-arm model over
a speed × κ grid (/pbh/passive_arm)."""
from __future__ import annotations

import numpy as np

from thinwall_cli.case import Case
from thinwall_cli.part.build import (
    Workpiece,
    build_workpiece,
)
from thinwall_cli.plant.adapters import (
    arm_of,
    plant_variant,
    tool_of,
)


def pbh_tree(case: Case, work: Workpiece | None = None, progress=None) -> dict:
    """/pbh/passive_arm: the stabilisability map of the case's `pbh` section (controllers/lifted.py)
    and, per speed, the realisation sizes at the highest κ of the grid."""
    from thinwall_cli.controllers.lifted import PBH_TOL, control_model, pbh_map

    pb = case.pbh
    plant = plant_variant(work or build_workpiece(case), "passive_arm", arm_of(case), tool_of(case))
    rpm = np.linspace(pb.speed.start, pb.speed.stop, pb.speed.count)
    k = pb.kappa
    kappas = (np.geomspace if k.spacing == "log" else np.linspace)(k.start, k.stop, k.count)
    rows = []
    for i, r in enumerate(rpm):
        rows.append(pbh_map(plant, case.cutting.overlap, [r], kappas, pb.substeps))
        if progress:
            progress("passive_arm", i + 1, len(rpm))
    cm = [control_model(plant, kappas[-1], case.cutting.overlap, r, pb.substeps) for r in rpm]
    return {"pbh/passive_arm": {
        "speed_rpm": rpm, "kappa": kappas,
        **{key: np.concatenate([row[key] for row in rows]) for key in ("status", "unstable", "margin")},
        "minimal_states": np.array([c.minimal_states for c in cm]),
        "response_error": np.array([c.response_error for c in cm]),
        "@attrs": {"tolerance": PBH_TOL, "substeps": pb.substeps, "k": plant.positions * pb.substeps,
                   "literal_states": cm[0].literal_states, "reduced_states": cm[0].reduced_states,
                   "force_scale_N": cm[0].force_scale, "output_scale_m": cm[0].output_scale,
                   "status_legend": "0: stable; 1: every unstable eigenspace reachable from the actuator; "
                                    "2: not stabilisable"}}}
