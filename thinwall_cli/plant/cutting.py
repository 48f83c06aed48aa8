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

from dataclasses import dataclass

# Specific cutting force K_c (N/m² = force per chip area) of a few common materials, so a
# case can give `cutting.specific_force: steel_1045`. They are typical orthogonal-cutting
# handbook magnitudes (sharp tool, ~0.1 mm chip); a user's own measured K_c is better.
# κ = K_c · b (b: chip width, here the axial width of cut), so b_lim = κ_crit / K_c.
SPECIFIC_FORCE = {
    "aluminium_6061": 0.8e9,
    "aluminium_7075": 0.85e9,
    "steel_1045": 2.0e9,
    "stainless_304": 2.5e9,
    "cast_iron": 1.1e9,
    "titanium_ti6al4v": 2.1e9,
}


@dataclass(frozen=True)
class Cutting:
    """Cutting stiffness κ (N/m), overlap μ ∈ [0, 1] and the static force F_c0 (N)."""

    kappa: float
    overlap: float = 1.0
    static_force: float = 0.0
