"""The regenerative cutting law (2.15), with its sign derived physically.

The tool cuts the inner surface and pushes the wall outward. Let y(t) be the radial
displacement of the wall under the tool, outward positive (away from the tool). The chip is
what the tool removes: the nominal depth, plus the material left by the previous pass at the
same angle, minus what the wall has moved away now:

    h(t) = h0 − y(t) + μ y(t − T),

so the radial force on the workpiece (outward) is

    F(t) = F_c0 − κ (y(t) − μ y(t − T)).

The instantaneous part acts as an added stiffness κ, the delayed part is the regenerative
feedback; with a single mode this gives the classical lobes κ_lim = −1/(2 Re G(iω)) and
κ_min = 2kζ(1+ζ) (tests/test_sdof.py). The dissertation prints (2.15) with a plus sign,
F = F_c0 + κ(x − μ x(t − T)), i.e. x measured toward the tool; with x in the FEM's outward
coordinate that sign would make cutting a negative stiffness (static divergence at κ equal to
the wall stiffness), which is not the physics, so thinwall uses the form above.
"""
from __future__ import annotations

from thinwall_cli.case.materials import SPECIFIC_FORCE


def specific_force(value: float | str | None) -> float | None:
    """K_c (N/m², force per chip area) of ``cutting.specific_force``: a number, a material
    name of `case.materials.SPECIFIC_FORCE`, or None."""
    return SPECIFIC_FORCE[value] if isinstance(value, str) else value
