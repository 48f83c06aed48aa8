"""Case -> plant: the arm, the flexible tool, the specific force, and the periodic plant
of a lobe variant built from a part's kept modes."""
from __future__ import annotations

import numpy as np

from thinwall_cli.case import Case
from thinwall_cli.part.build import (
    Workpiece,
    tool_from_frf,
)
from thinwall_cli.plant.arm import ArmParameters
from thinwall_cli.plant.cutting import specific_force
from thinwall_cli.plant.periodic import PeriodicPlant, ToolModes, tube_plant


def arm_of(case: Case) -> ArmParameters | None:
    return None if case.arm is None else ArmParameters(**case.arm.model_dump())


def tool_of(case: Case) -> ToolModes | None:
    """The case's flexible tool (``tool.modes``, or identified from ``tool.frf``), or None
    for a rigid tool."""
    if case.tool is None:
        return None
    if case.tool.frf is not None:
        return tool_from_frf(case.tool.frf)
    modes = case.tool.modes
    return ToolModes(np.array([t.frequency_hz for t in modes]), np.array([t.damping_ratio for t in modes]),
                     np.array([t.stiffness for t in modes]))


def plant_variant(work: Workpiece, variant: str, arm: ArmParameters | None,
                  tool: ToolModes | None = None) -> PeriodicPlant:
    """The periodic plant (2.18) of one lobe variant.

    Parameters
    ----------
    work : Workpiece
        From `build_workpiece`.
    variant : {"no_arm", "passive_arm"}
        Without the robot arm, or with it attached and the actuator force F_a = 0.
    arm : ArmParameters or None
        Masses (kg), stiffnesses (N/m), dampings (N s/m); needed by ``passive_arm``.
    tool : ToolModes, optional
        A flexible tool's modes (`tool_of`); None: a rigid tool.

    Returns
    -------
    PeriodicPlant
        Per contact position: A0 (κ-free state matrix, SI), the cutting-force input e and
        the tool displacement row f (m per state unit).
    """
    km = work.kept_modes
    return tube_plant(km, km.tool, km.arm, arm if variant == "passive_arm" else None, tool)


def specific_force_of(case: Case) -> float | None:
    """K_c (N/m²) of ``cutting.specific_force`` (a number or a material name), or None."""
    return specific_force(case.cutting.specific_force)


def case_plant(case: Case, work: Workpiece, variant: str = "passive_arm") -> PeriodicPlant:
    """The periodic plant of ``variant`` for a case and its part (`part.build.build_workpiece`)."""
    return plant_variant(work, variant, arm_of(case), tool_of(case))
