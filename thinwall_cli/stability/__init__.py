"""Stability: critical cutting stiffness per spindle speed (lobes), 1-DOF references, PBH."""
