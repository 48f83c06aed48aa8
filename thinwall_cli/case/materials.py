"""Named materials a case may give instead of a number."""
from __future__ import annotations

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
