"""Finite element model of the workpiece: mesh, modal model, shape functions, calibration."""
