"""Stability: critical cutting stiffness per spindle speed (lobes), 1-DOF references, PBH.

Parallel sweeps over speeds: `thinwall_cli.stability.sweep.sweep`."""
from __future__ import annotations

from .lobes import (Exact, SemiDiscretized, Isolated, Fixed, Converged, Boundary, boundary_at_speed,
                    speed_result, SdofExact, sdof_boundary)
from .search import KappaScan, SpeedResult, StabilityModel, SpeedModel, monitor_search
from .pbh import PBHResult, pbh_stabilizable
from .sdof import Sdof, closed_form_boundary, closed_form_lobes, nyquist_curve, nyquist_kappa

__all__ = ["Exact", "SemiDiscretized", "Isolated", "Fixed", "Converged", "Boundary", "boundary_at_speed",
           "speed_result", "SdofExact", "sdof_boundary", "KappaScan", "SpeedResult", "StabilityModel",
           "SpeedModel", "monitor_search", "PBHResult", "pbh_stabilizable", "Sdof",
           "closed_form_boundary", "closed_form_lobes", "nyquist_curve", "nyquist_kappa"]
