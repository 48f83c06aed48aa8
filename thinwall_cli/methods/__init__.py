"""Stability methods: the certified kappa search and its building blocks, the exact Floquet
method, semi-discretization, continuation of lobe curves, the 1-DOF references and PBH."""
