"""Semi-discretization of periodic systems with delay = period (ch. 2.6, 3.2, 5.1)."""
from __future__ import annotations

from .steps import expm_batched, block_exponential, step_maps
from .monodromy import literal_monodromy, reduced_monodromy, reduced_monodromies, spectral_radius
from .isolated import isolated_lift, isolated_monodromy, isolated_monodromies
from .lifting import lifted_matrices, lifted_system

__all__ = ["expm_batched", "block_exponential", "step_maps", "literal_monodromy", "reduced_monodromy",
           "reduced_monodromies", "spectral_radius", "isolated_lift", "isolated_monodromy",
           "isolated_monodromies", "lifted_matrices", "lifted_system"]
