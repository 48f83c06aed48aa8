"""The mesh source: a user's volume mesh (Gmsh ``.msh``, Abaqus ``.inp``, VTK ``.vtu`` …,
anything meshio reads), its clamp and its contact path.

The part is a body of revolution's kind (a tube, a sleeve with a flange or a ring) about
the case's ``workpiece.axis``; the chuck end is the mesh's lowest axial coordinate, the free
end its highest. The ``clamp`` section selects nodes as for the generated tube (within
``length_fraction`` of the axial extent from the chuck end, within the jaws' angles); the
``contact`` section places the P positions at ``distance_from_free_end`` (default an eighth
of the extent) and angles ``first_deg + 360 i/P``. The tool point of position i is where the
ray from the axis at that height and angle first meets the mesh's boundary (the bore), the
arm point where it last leaves it (the outer surface); each lies on a boundary face of one
element, found by Newton on the face's own isoparametric map, so γ is that element's shape
functions at the point's reference coordinates (any point, not only face centres).

20-node bricks (Abaqus C3D20/C3D20R, Gmsh's 20-node hexahedron) get the face and centre
nodes of the 27-node brick from their own serendipity map (a face centre is −1/4 of its
corners plus 1/2 of its mid-edges; the centre −1/4 of the 8 corners plus 1/4 of the 12
mid-edges), so the triquadratic geometry reproduces the serendipity one exactly, and the
field is the 20-node serendipity element (scikit-fem's ElementHexS2) on it. An Abaqus input
as the CAE writes it is read without what is not the part's volume: the assembly's own nodes
(reference points), the sets on them and surfaces are left out before meshio reads it.
"""
from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import skfem

from thinwall_cli.errors import MeshFileError
from thinwall_cli.part.fem.modal import SCALAR_ELEMENTS

# meshio cell type → our element name
ELEMENTS = {"hexahedron": "hex8", "hexahedron20": "hex20", "hexahedron27": "hex27", "tetra10": "tet10"}
REFUSED = {
    "tetra": "linear tetrahedra lock in bending on a thin wall: the modes come out several times too "
             "stiff and the lobes too high (the unsafe side)",
    "wedge": "wedges are not supported",
    "wedge15": "wedges are not supported",
    "pyramid": "pyramids are not supported",
}
# each cell type in the words of the tool that wrote the file
_NAMES = {".inp": {"hexahedron": "C3D8/C3D8R", "hexahedron20": "C3D20/C3D20R", "hexahedron27": "C3D27",
                   "tetra": "C3D4/C3D4H", "tetra10": "C3D10", "wedge": "C3D6", "wedge15": "C3D15",
                   "pyramid": "C3D5"},
          ".msh": {"hexahedron": "8-node hexahedra", "hexahedron20": "20-node hexahedra",
                   "hexahedron27": "27-node hexahedra", "tetra": "4-node tetrahedra", "tetra10": "10-node tetrahedra",
                   "wedge": "6-node prisms", "wedge15": "15-node prisms", "pyramid": "pyramids"}}


def _name(path: Path, kind: str) -> str:
    """A meshio cell type in the words of the file's own tool (Abaqus, Gmsh), else meshio's."""
    return _NAMES.get(path.suffix.lower(), {}).get(kind, kind)


def _supported(path: Path) -> str:
    """The element kinds read from this kind of file (meshio reads no Abaqus C3D27)."""
    return ", ".join(_name(path, k) for k in ELEMENTS if not (k == "hexahedron27" and path.suffix.lower() == ".inp"))
UNITS = {"m": 1.0, "mm": 1e-3}
_AXES = {"z": (0, 1, 2), "x": (1, 2, 0), "y": (2, 0, 1)}  # new (x, y, z) = old columns: the axis becomes z


@dataclass(frozen=True)
class ImportedMesh:
    """A user's mesh in the tube frame (axis z, SI), as scikit-fem holds it.

    ``points`` (N, 3) and ``cells`` (E, k) are the scalar basis' DOF locations and element
    DOFs (for hex27 and tet10 the mid-side nodes too), in scikit-fem's local order.
    """

    element: str
    skfem_mesh: object
    points: np.ndarray
    cells: np.ndarray
    file: str
    units: str
    axis: str
    groups: dict  # name → (K, 3) coordinates (tube frame) of the nodes of each named set of the file

    @property
    def n_nodes(self) -> int:
        return self.points.shape[0]

    @property
    def axial_extent(self) -> tuple[float, float]:
        return float(self.points[:, 2].min()), float(self.points[:, 2].max())

    @property
    def scalar_element(self):
        return SCALAR_ELEMENTS[self.element]()


def placement_problems(mesh: ImportedMesh, origin) -> list[tuple[str, str, str]]:
    """A mesh almost surely in the wrong units or off its axis, as (key, expected, found):
    larger than any part a machine shop cuts in metres (did you mean mm?), or the centre of
    its extent across the axis (a body of revolution's axis) away from x = y = 0 by more than
    2 % of its radius (the contact rays start on the axis)."""
    from thinwall_cli.case.checks import LARGEST_PART_M

    out = []
    size = float(np.ptp(mesh.points, axis=0).max())
    if mesh.units == "m" and size > LARGEST_PART_M:
        out.append(("units", f"metres (no part a machine shop cuts is over {LARGEST_PART_M:g} m)",
                    f"a part {size:g} m across: did you mean `units: mm`?"))
    def off_axis(points):
        centre = 0.5 * (points[:, :2].min(axis=0) + points[:, :2].max(axis=0))  # a body of revolution's axis
        return centre, bool(np.hypot(*centre) > 0.02 * np.hypot(points[:, 0], points[:, 1]).max())

    centre, off = off_axis(mesh.points)
    file_frame = np.empty_like(mesh.points)
    file_frame[:, list(_AXES[mesh.axis])] = mesh.points
    other = [a for a in _AXES if a != mesh.axis and not off_axis(file_frame[:, list(_AXES[a])])[1]]
    if off and other:
        out.append(("axis", f"the part's axis of revolution ({mesh.axis}: its extent is not centred on it)",
                    f"a part centred on the {other[0]} axis: did you mean `axis: {other[0]}`?"))
    elif off:
        back = np.zeros(3)
        back[list(_AXES[mesh.axis])] = [centre[0], centre[1], 0.0]  # the tube frame's (x, y) in the file's axes
        fix = np.asarray(origin, dtype=float) + back / UNITS[mesh.units]
        out.append(("origin", "the part's axis at x = y = 0 (the contact rays start on the axis)",
                    f"its extent centred {1e3 * np.hypot(*centre):.4g} mm off it: did you mean `origin: "
                    f"[{fix[0]:.6g}, {fix[1]:.6g}, {fix[2]:.6g}]`?"))
    return out


def _fail(path, expected, found):
    raise MeshFileError(f"{path}: expected {expected}; found {found}")


def read_mesh(path, units: str = "m", axis: str = "z", origin=(0.0, 0.0, 0.0)) -> ImportedMesh:
    """Read a volume mesh with meshio into scikit-fem, shifted by −``origin`` (a point on
    the part's axis, file coordinates and units), scaled to m and turned so that the part's
    ``axis`` is z (x → (y, z, x), y → (z, x, y): a cyclic turn, so angles keep their sense
    about the axis)."""
    import meshio

    path = Path(path)
    if not path.is_file():
        _fail(path, "a readable mesh file", "no such file")
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshio prints each format it tried and failed (.msh)
            m = _read_abaqus(path) if path.suffix.lower() == ".inp" else meshio.read(path)
    except Exception as exc:  # meshio raises many kinds; say what it said
        _fail(path, "a mesh file meshio can read (.msh, .inp, .vtu, ...)", f"{type(exc).__name__}: {exc}")
    blocks = [b for b in m.cells if b.type in ELEMENTS or b.type in REFUSED]
    refused = sorted({b.type for b in blocks if b.type in REFUSED})
    if refused:
        _fail(path, f"volume elements of the kinds {_supported(path)}",
              f"{_name(path, refused[0])}: {REFUSED[refused[0]]}; mesh with one of the kinds supported")
    kinds = sorted({b.type for b in blocks})
    if len(kinds) != 1:
        _fail(path, f"volume elements of one kind ({_supported(path)})",
              ", ".join(_name(path, k) for k in kinds) if kinds else
              "none (" + ", ".join(sorted({_name(path, b.type) for b in m.cells})) + ")")
    kind = kinds[0]
    cells = np.vstack([b.data for b in blocks if b.type == kind])
    used = np.unique(cells)
    points = (np.asarray(m.points, dtype=float)[:, :3] - np.asarray(origin, dtype=float)) * UNITS[units]
    points = points[:, list(_AXES[axis])]
    remap = -np.ones(len(points), dtype=int)  # drop nodes no volume cell uses (geometry points of the mesher)
    remap[used] = np.arange(used.size)
    volume_points, volume_cells, geometry = points[used], remap[cells], kind
    if kind == "hexahedron20":
        volume_points, volume_cells = _with_face_nodes(volume_points, volume_cells)
        geometry = "hexahedron27"
    from skfem.io.meshio import from_meshio

    skm = from_meshio(meshio.Mesh(volume_points, [(geometry, volume_cells)]))
    name = ELEMENTS[kind]
    basis = skfem.Basis(skm, SCALAR_ELEMENTS[name]())
    return ImportedMesh(name, skm, basis.doflocs.T.copy(), basis.element_dofs.T.copy(), str(path), units, axis,
                        _groups(m, points))


def refined_mesh(mesh: ImportedMesh) -> ImportedMesh:
    """Every element split into 8 on the file's own geometry (the one-step refinement of the
    discretisation error estimate, studies/convergence.py): the vertices' mesh is refined,
    and every node of the refined quadratic mesh is placed by its parent element's map (the
    parent found from the child's centre), so a curved bore stays the same curve. (skfem's
    own refinement of a quadratic mesh puts the new nodes on straight-sided elements: it
    changes the part.) The named sets are not carried over (their new nodes are unknown)."""
    skm = mesh.skfem_mesh
    if isinstance(skm, (skfem.MeshTet2, skfem.MeshHex2)):
        tet = isinstance(skm, skfem.MeshTet2)
        corners, t = np.unique(skm.t, return_inverse=True)  # the vertices only (p may hold every node)
        linear = (skfem.MeshTet if tet else skfem.MeshHex)(np.ascontiguousarray(skm.p[:, corners]), t.reshape(skm.t.shape))
        fine_linear = linear.refined()
        parent = _parents(linear, fine_linear)
        fine = type(skm).from_mesh(fine_linear)
        geometry = skfem.Basis(fine, skfem.ElementTetP2() if tet else skfem.ElementHex2())
        dofs = geometry.element_dofs  # (nb, E): the geometry's nodes, in the mesh's own DOF order
        straight = geometry.doflocs[:, dofs]  # (3, nb, E)
        X = linear.mapping().invF(np.transpose(straight, (0, 2, 1)), tind=parent)  # (3, E, nb) in the parent
        curved = skm.mapping().F(X, tind=parent)
        doflocs = np.empty_like(geometry.doflocs)
        doflocs[:, dofs] = np.transpose(curved, (0, 2, 1))
        fine = replace(fine, doflocs=doflocs)
    else:  # hex8: straight-sided already
        fine = skm.refined()
    basis = skfem.Basis(fine, SCALAR_ELEMENTS[mesh.element]())
    return ImportedMesh(mesh.element, fine, basis.doflocs.T.copy(), basis.element_dofs.T.copy(), mesh.file, mesh.units,
                        mesh.axis, {})


def _parents(coarse, fine) -> np.ndarray:
    """The element of ``coarse`` each element of its uniform refinement ``fine`` lies in:
    a brick's eight children are numbered parent + k·E; a tetrahedron's are found by their
    centre's barycentric coordinates among the ten coarse elements of the nearest centres."""
    E = coarse.t.shape[1]
    if isinstance(coarse, skfem.MeshHex):
        return np.arange(fine.t.shape[1]) % E
    from scipy.spatial import cKDTree

    centres = fine.p[:, fine.t].mean(axis=1).T  # (F, 3)
    _, near = cKDTree(coarse.p[:, coarse.t].mean(axis=1).T).query(centres, k=min(10, E))
    near = near.reshape(len(centres), -1)
    v = coarse.p[:, coarse.t]  # (3, 4, E)
    J = np.transpose(v[:, 1:] - v[:, :1], (2, 0, 1))  # (E, 3, 3): columns the edges from vertex 0
    lam = np.einsum("fkij,fkj->fki", np.linalg.inv(J)[near], centres[:, None, :] - v[:, 0].T[near])
    inside = np.minimum(lam.min(axis=2), 1.0 - lam.sum(axis=2))  # the smallest barycentric coordinate
    return near[np.arange(len(near)), np.argmax(inside, axis=1)]


# VTK (meshio) order of the 20-node brick: corners 0-7, mid-edges 8-19; the 27-node brick adds
# the face centres of x-, x+, y-, y+, z-, z+ (20-25) and the centre (26)
_FACES = (((0, 3, 7, 4), (11, 15, 16, 19)), ((1, 2, 6, 5), (9, 13, 17, 18)), ((0, 1, 5, 4), (8, 12, 16, 17)),
          ((3, 2, 6, 7), (10, 14, 19, 18)), ((0, 1, 2, 3), (8, 9, 10, 11)), ((4, 5, 6, 7), (12, 13, 14, 15)))


def _with_face_nodes(points: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """20-node bricks as 27-node ones (module docstring): the face and centre nodes from the
    serendipity map, a face node shared by its two bricks."""
    from scipy.spatial import cKDTree

    P = points[cells]  # (E, 20, 3)
    new = [-0.25 * P[:, list(c)].sum(axis=1) + 0.5 * P[:, list(m)].sum(axis=1) for c, m in _FACES]
    new.append(-0.25 * P[:, :8].sum(axis=1) + 0.25 * P[:, 8:20].sum(axis=1))
    extra = np.stack(new, axis=1).reshape(-1, 3)  # (E·7, 3)
    tol = 1e-9 * float(np.abs(points).max())
    pairs = cKDTree(extra).query_pairs(tol, output_type="ndarray")
    owner = np.arange(len(extra))
    for a, b in sorted(map(tuple, pairs), key=lambda p: (max(p), min(p))):
        owner[max(a, b)] = owner[min(a, b)]
    keep, index = np.unique(owner, return_inverse=True)
    ids = len(points) + index.reshape(-1, 7)
    return np.vstack([points, extra[keep]]), np.hstack([cells, ids])


def _read_abaqus(path: Path):
    """An Abaqus input read by meshio without what is not the part's volume: between
    *Assembly and *End Assembly, outside the instances, the nodes (reference points), the
    sets without an instance (on those nodes), surfaces and constraints are left out (meshio
    would read the assembly's nodes over the part's); C3D4H is read as C3D4 (meshio knows
    only the latter), which the reader then refuses with its reason."""
    import os
    import re
    import tempfile

    import meshio

    keep, assembly, instance, skipping = [], False, False, False
    for line in path.read_text(errors="replace").splitlines():
        key = line.strip().lower()
        if key.startswith("*") and not key.startswith("**"):
            skipping = False
            word = key[1:].split(",")[0].strip()
            if word == "assembly":
                assembly = True
            elif word == "end assembly":
                assembly = False
            elif word == "instance":
                instance = True
            elif word == "end instance":
                instance = False
            elif assembly and not instance and (word in ("node", "surface", "coupling", "kinematic", "distributing",
                                                         "tie", "rigid body")
                                                or (word in ("nset", "elset") and "instance=" not in key)):
                skipping = True
                continue
            line = re.sub(r"(?i)(type\s*=\s*)C3D4H\b", r"\g<1>C3D4", line)
        if not skipping:
            keep.append(line)
    fd, tmp = tempfile.mkstemp(suffix=".inp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write("\n".join(keep) + "\n")
        return meshio.read(tmp, file_format="abaqus")
    finally:
        os.unlink(tmp)


def _groups(m, points) -> dict:
    """Named node sets (Abaqus NSET) and the nodes of named cell sets (Gmsh physical groups,
    Abaqus ELSET) as coordinates: our node numbering is scikit-fem's, not the file's. A
    Gmsh 2.2 file has no cell sets: its physical groups are the names of ``field_data``
    (tag, dimension) and the cells' ``gmsh:physical`` tags. A set that exists but holds no
    node is kept (empty), so that it can be named as such."""
    out = {name: np.asarray(idx, dtype=int).ravel() for name, idx in (m.point_sets or {}).items()}
    for name, per_block in (m.cell_sets or {}).items():
        if name.startswith("gmsh:"):
            continue
        nodes = [np.asarray(m.cells[b].data)[np.asarray(idx, dtype=int)].ravel()
                 for b, idx in enumerate(per_block) if idx is not None and len(idx)]
        out[name] = np.concatenate([out.get(name, np.zeros(0, int))] + nodes)
    physical = (m.cell_data or {}).get("gmsh:physical")
    if not m.cell_sets and physical is not None:
        for name, (tag, dim) in ((n, np.asarray(v).ravel()[:2]) for n, v in (m.field_data or {}).items()):
            nodes = [np.asarray(b.data)[np.asarray(tags) == tag].ravel() for b, tags in zip(m.cells, physical)
                     if b.dim == dim]
            out[name] = np.concatenate([np.zeros(0, int)] + nodes)
    return {name: points[np.unique(idx)] for name, idx in out.items()}


def group_nodes(mesh: ImportedMesh, name: str) -> np.ndarray:
    """Indices of ``mesh.points`` in the named set ``name`` (`MeshFileError` when the file
    has no such set)."""
    from scipy.spatial import cKDTree

    if name not in mesh.groups:
        # Abaqus set names are case-insensitive (the CAE writes them upper-case)
        same = [g for g in mesh.groups if g.lower() == name.lower()]
        if len(same) == 1 and Path(mesh.file).suffix.lower() == ".inp":
            name = same[0]
        else:
            _fail(mesh.file, f"a named set '{name}' (Gmsh physical group, Abaqus NSET or ELSET)",
                  "the sets " + (", ".join(sorted(mesh.groups)) or "none"))
    if not len(mesh.groups[name]):
        _fail(mesh.file, f"nodes in the named set '{name}'", "the set exists but is empty")
    scale = float(np.abs(mesh.points).max())
    dist, idx = cKDTree(mesh.points).query(mesh.groups[name], distance_upper_bound=1e-9 * scale)
    return np.unique(idx[np.isfinite(dist)])


def _corners(mesh: ImportedMesh) -> np.ndarray:
    """Reference coordinates of an element's vertices (skfem's local vertex order)."""
    return (skfem.ElementTetP1() if mesh.element == "tet10" else skfem.ElementHex1()).doflocs


def boundary_faces(mesh: ImportedMesh):
    """Boundary faces: (element, origin c0 and two edge vectors u, v in reference space,
    triangle?) and the physical vertex coordinates of each face."""
    skm = mesh.skfem_mesh
    facets = skm.boundary_facets()
    corners = _corners(mesh)
    out = []
    for f in facets:
        e = int(skm.f2t[0, f])
        local = [int(np.flatnonzero(skm.t[:, e] == v)[0]) for v in skm.facets[:, f]]
        X = corners[local]
        if mesh.element == "tet10":
            c0, u, v = X[0], X[1] - X[0], X[2] - X[0]
            tri = True
        else:
            fixed = int(np.flatnonzero(np.ptp(X, axis=0) == 0)[0])
            free = [i for i in range(3) if i != fixed]
            c0 = np.zeros(3)
            c0[fixed] = X[0, fixed]
            u, v = np.eye(3)[free[0]], np.eye(3)[free[1]]
            tri = False
        out.append((e, c0, u, v, tri))
    return out, skm.p[:, skm.facets[:, facets]].transpose(2, 1, 0)  # (F, vertices, 3)


def _map(mesh: ImportedMesh, e: int, X: np.ndarray):
    """x(X) and dx/dX (3 × 3) of element ``e`` at reference point X."""
    elem = mesh.scalar_element
    Xc = X.reshape(3, 1)
    P = mesh.points[mesh.cells[e]]
    x, J = np.zeros(3), np.zeros((3, 3))
    for k in range(P.shape[0]):
        val, grad = elem.lbasis(Xc, k)
        x += val[0] * P[k]
        J += np.outer(P[k], grad[:, 0])
    return x, J


def _hit(mesh, face, origin, d):
    """Newton on x(c0 + s u + t v) = origin + r d; the ray parameter r and the reference
    point, or None when the ray misses the face."""
    e, c0, u, v, tri = face
    s = np.array([1 / 3, 1 / 3]) if tri else np.array([0.5, 0.5])
    x0, _ = _map(mesh, e, c0 + s[0] * u + s[1] * v)
    r = float((x0 - origin) @ d)
    for _ in range(40):
        X = c0 + s[0] * u + s[1] * v
        x, J = _map(mesh, e, X)
        G = x - origin - r * d
        if np.linalg.norm(G) < 1e-13 * max(1.0, np.linalg.norm(x)):
            break
        step = np.linalg.solve(np.column_stack([J @ u, J @ v, -d]), -G)
        s, r = s + step[:2], r + step[2]
        if np.abs(s).max() > 10:
            return None
    else:
        return None
    tol = 1e-9
    inside = (s.min() >= -tol and s.sum() <= 1 + tol) if tri else (s.min() >= -tol and s.max() <= 1 + tol)
    return (r, e, c0 + s[0] * u + s[1] * v) if inside and r > 0 else None


def surface_points(mesh: ImportedMesh, theta: float, z: float, faces=None):
    """The ray from the axis at height z and angle θ: (element, reference point, point) where
    it first meets the boundary (inner surface) and where it last leaves it (outer); None
    when it meets no boundary face. ``faces``: `boundary_faces` (computed when not given)."""
    faces, verts = faces or boundary_faces(mesh)
    d = np.array([np.cos(theta), np.sin(theta), 0.0])
    origin = np.array([0.0, 0.0, z])
    lo, hi = verts.min(axis=1), verts.max(axis=1)
    pad = 0.25 * (hi - lo).max(axis=1, keepdims=True) + 1e-12  # curved faces bulge out of their vertices' box
    lo, hi = lo - pad, hi + pad
    with np.errstate(divide="ignore", invalid="ignore"):  # slab test of the ray r >= 0 against each box
        t1, t2 = (lo - origin) / d, (hi - origin) / d
    flat = d == 0
    t1[:, flat], t2[:, flat] = -np.inf, np.inf
    ok_flat = np.all((origin[flat] >= lo[:, flat]) & (origin[flat] <= hi[:, flat]), axis=1)
    tmin, tmax = np.minimum(t1, t2).max(axis=1), np.maximum(t1, t2).min(axis=1)
    candidates = np.flatnonzero(ok_flat & (tmax >= np.maximum(tmin, 0.0)))
    hits = sorted((h for h in (_hit(mesh, faces[i], origin, d) for i in candidates) if h is not None),
                  key=lambda h: h[0])
    if not hits:
        return None
    return [(e, X, origin + r * d) for r, e, X in (hits[0], hits[-1])]


def aspect_warnings(mesh: ImportedMesh, max_aspect: float = 3.0) -> list[str]:
    """The generated tube's locking warning for any hex8 mesh: an element whose longest
    edge exceeds ``max_aspect`` times its shortest (fully integrated bricks lock in bending)."""
    if mesh.element != "hex8":
        return []
    skm = mesh.skfem_mesh
    edges = skm.p[:, skm.edges]
    length = np.linalg.norm(edges[:, 0] - edges[:, 1], axis=0)
    per_element = length[skm.t2e]
    aspect = (per_element.max(axis=0) / per_element.min(axis=0)).max()
    if aspect <= max_aspect:
        return []
    return [f"{Path(mesh.file).name}: hex8 elements with edge ratio up to {aspect:.1f} > {max_aspect:g}: fully "
            "integrated bricks lock in bending and overestimate stiffness (lobes on the unsafe side); use "
            "hexahedron27 or tetra10, or refine through the wall"]
