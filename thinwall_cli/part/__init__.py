"""The part: where its modes come from (generated tube, mesh file, modal file, tap test), its
FEM, and the tool's modes."""
