"""The ringed tube of configs/examples/mesh_part.yaml: an aluminium sleeve (bore 80 mm, wall 3 mm,
length 120 mm, the configs/examples/alu_tube.yaml tube) with an outer stiffening ring (to radius 50 mm,
10 mm wide, centred 55 mm from the chuck end), a part the generated tube cannot make.
Meshed with the gmsh Python API in quadratic tetrahedra (tetra10), written as Gmsh 4.1,
with the physical groups "part" (the volume) and "chuck" (the end face at z = 0, for
``clamp.group: chuck``).

Run (gmsh is not a thinwall dependency: ``.venv/bin/pip install gmsh``):

    .venv/bin/python docs/scripts/ringed_tube_mesh.py 0.004 configs/examples/parts/ringed_tube.msh

The first argument is the target element size (m); the shipped mesh is 4 mm. docs/methods/parts.md
gives the modes at 6, 4 and 3 mm (`thinwall modes` on a copy of the case).
"""
import sys

import gmsh

R_IN, WALL, LENGTH = 0.040, 0.003, 0.120
RING_OUT, RING_Z, RING_WIDTH = 0.050, 0.050, 0.010


def mesh(size: float, path: str) -> None:
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("ringed_tube")
    occ = gmsh.model.occ
    tube = occ.addCylinder(0, 0, 0, 0, 0, LENGTH, R_IN + WALL)
    ring = occ.addCylinder(0, 0, RING_Z, 0, 0, RING_WIDTH, RING_OUT)
    bore = occ.addCylinder(0, 0, -0.01, 0, 0, LENGTH + 0.02, R_IN)
    body, _ = occ.fuse([(3, tube)], [(3, ring)])
    part, _ = occ.cut(body, [(3, bore)])
    occ.synchronize()
    gmsh.model.addPhysicalGroup(3, [v for _, v in part], name="part")
    chuck = gmsh.model.getEntitiesInBoundingBox(-1, -1, -1e-6, 1, 1, 1e-6, 2)  # the end face at z = 0
    gmsh.model.addPhysicalGroup(2, [s for _, s in chuck], name="chuck")  # for clamp.group: chuck
    gmsh.option.setNumber("Mesh.MeshSizeMin", size)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.option.setNumber("Mesh.ElementOrder", 2)
    gmsh.option.setNumber("Mesh.HighOrderOptimize", 1)  # curved mid-side nodes on the cylinders, valid Jacobians
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.option.setNumber("Mesh.Binary", 1)
    gmsh.model.mesh.generate(3)
    gmsh.write(path)
    gmsh.finalize()


if __name__ == "__main__":
    mesh(float(sys.argv[1]), sys.argv[2])
