"""Exact Floquet stability of periodic DDEs whose delay equals the period (issue 7)."""
from .exact import Count, Crossing, FloquetProblem, multiplier_near, smooth_psi

__all__ = ["Count", "Crossing", "FloquetProblem", "multiplier_near", "smooth_psi"]
