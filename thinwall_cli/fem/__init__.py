"""Finite element model of the workpiece: mesh, modal model, shape functions, calibration."""
from __future__ import annotations

from .mesh import TubeGeometry, TubeMesh, tube_mesh, clamped_nodes, coarseness_warnings, size_warnings
from .modal import (Material, StructuralModel, structural_model, ModalModel, modal_model, static_full,
                    static_modal)
from .shape import Contact, contact_positions, shape_matrix
from .calibrate import CalibrationResult, calibrate_length

__all__ = ["TubeGeometry", "TubeMesh", "tube_mesh", "clamped_nodes", "coarseness_warnings", "size_warnings",
           "Material", "StructuralModel", "structural_model", "ModalModel", "modal_model", "static_full",
           "static_modal", "Contact", "contact_positions", "shape_matrix", "CalibrationResult",
           "calibrate_length"]
