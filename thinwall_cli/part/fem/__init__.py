"""Finite element model of the generated tube and of meshes: mesh, modal model, shape
functions, calibration."""
