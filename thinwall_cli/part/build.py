"""The part: case → the part's modes at the contacts (`PartModes`), and for a
meshed part the FE model behind them and its checks.

The sources (``workpiece.source``): the generated tube (here), a mesh file (mesh_file.py),
a modal file (modal_file.py) and measured FRFs (frf.py). A validated `Case` in, frozen
dataclasses and arrays out; the part files are read here, nothing is printed or written.
"""
from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from thinwall_cli.case import Case
from thinwall_cli.errors import CaseError
from thinwall_cli.part.fem.calibrate import CalibrationResult, calibrate_length
from thinwall_cli.part.fem.mesh import (
    TubeGeometry,
    TubeMesh,
    clamped_nodes,
    clamped_points,
    coarseness_warnings,
    size_warnings,
    tube_mesh,
)
from thinwall_cli.part.fem.modal import (
    Material,
    ModalModel,
    StructuralModel,
    modal_model,
    natural_modes,
    static_full,
    static_modal,
    structural_model,
)
from thinwall_cli.part.fem.shape import (
    Contact,
    contact_positions,
    mapped_point,
    rotation,
    shape_matrix,
)
from thinwall_cli.part.frf import FrfFileError, Identification, identify, read_uff, unseen_partners
from thinwall_cli.part.mesh_file import (
    MeshFileError,
    aspect_warnings,
    boundary_faces,
    group_nodes,
    read_mesh,
    surface_points,
)
from thinwall_cli.part.modal_file import read_modal_file
from thinwall_cli.part.modes import PartModes, ToolModes


@dataclass(frozen=True)
class Workpiece:
    """Everything the plant needs of the part, for one case: its modes at the contacts
    (``part``, every source) and, for a meshed part (generated or imported), the FE model
    behind them; for measured FRFs, the identification."""

    part: PartModes
    keep: int
    warnings: tuple[str, ...] = ()
    mesh: TubeMesh | None = None
    material: Material | None = None
    fixed_nodes: np.ndarray | None = None
    structure: StructuralModel | None = None
    modes: ModalModel | None = None
    contacts: tuple[Contact, ...] = ()
    identification: Identification | None = None  # the frf source's fit

    @property
    def kept_modes(self) -> PartModes:
        return self.part.truncate(self.keep)


def geometry_of(case: Case) -> TubeGeometry:
    return TubeGeometry(**case.tube.model_dump())


def material_of(case: Case) -> Material:
    return Material(**case.material.model_dump())


def with_mesh(case: Case) -> Case:
    """A generated tube without a ``mesh`` on the mesh chosen by convergence
    (part/mesh_choice.py; the commands choose it once and store it, studies/convergence.py);
    any other case as it is."""
    if not (case.generated and case.tube is not None and case.mesh is None):
        return case
    key = _part_key(case)
    if key not in _CHOSEN:
        from thinwall_cli.part.mesh_choice import choose_mesh

        _CHOSEN[key] = choose_mesh(case, build_workpiece).mesh
    return case.model_copy(update={"mesh": _CHOSEN[key]})


_CHOSEN: dict = {}  # the meshes chosen in this process, by `_part_key` of the case without one


def build_mesh(case: Case, geometry: TubeGeometry | None = None) -> tuple[TubeMesh, np.ndarray]:
    """Tube mesh and clamped node indices for a case."""
    g = geometry or geometry_of(case)
    ms = with_mesh(case).mesh
    mesh = tube_mesh(
        g, ms.axial, ms.circumferential, ms.radial, ms.element, np.deg2rad(ms.first_element_deg)
    )
    c = case.clamp
    fixed = clamped_nodes(
        mesh, c.jaws, np.deg2rad(c.jaw_width_deg), np.deg2rad(c.first_jaw_deg),
        c.length_fraction * g.length,
    )
    return mesh, fixed


def kept_frequencies(case: Case) -> np.ndarray:
    """Natural frequencies (Hz) of the modes the case keeps, on the case's own mesh."""
    mesh, fixed = build_mesh(case)
    structure = structural_model(mesh.skfem_mesh, mesh.element, material_of(case), fixed)
    return np.sqrt(modal_model(structure, case.modes.compute, 0.0).omega2[:case.modes.keep]) / (2 * np.pi)


def refined_case(case: Case, factor: int = 2) -> Case:
    """The case on a mesh ``factor`` times finer axially and circumferentially, and through
    the wall too for hex8 (linear bricks lock in bending; a quadratic hex27 already
    represents the through-wall strain); same element, clamp and material."""
    ms = with_mesh(case).mesh
    div = {"axial": factor * ms.axial, "circumferential": factor * ms.circumferential,
           "radial": factor * ms.radial if ms.element == "hex8" else ms.radial}
    return case.model_copy(update={"mesh": ms.model_copy(update=div)})


def build_workpiece(case: Case, warn=None) -> Workpiece:
    """The case's part: mesh, assemble, solve the modes and place the contact positions (a
    generated tube, or `mesh_workpiece`), or read them (`modal_workpiece`), or identify
    them (`frf_workpiece`).

    Parameters
    ----------
    case : Case
        A validated case with a part (SI units: m, kg/m³, Pa).
    warn : callable, optional
        Receives the mesh-size warning before assembly; without it the warning is kept in
        ``Workpiece.warnings`` with the coarseness warnings.

    Returns
    -------
    Workpiece
        The modes at the contacts and the number kept; for a meshed part also the mesh,
        material, clamped nodes, K and M, mass-normalised modes (ω² in rad²/s²) and the
        contact positions with their shape functions.

    Raises
    ------
    CaseError
        A part file that does not fit the case (an imported mesh's clamp or contact path,
        fewer identified modes than asked).
    """
    case = with_mesh(case)
    key = _part_key(case)
    if key in _SOLVED:  # the stages of one command share the part: a mesh is solved once per run
        _SOLVED[key] = _SOLVED.pop(key)  # the most recent last
        return _SOLVED[key]
    work = _build_workpiece(case, warn)
    _SOLVED[key] = work
    while len(_SOLVED) > 2:  # the part and its one-step refinement (studies/convergence.py)
        _SOLVED.pop(next(iter(_SOLVED)))
    return work


_SOLVED: dict = {}  # the last parts built in this process, by `_part_key`, oldest first


def _part_key(case: Case) -> str:
    """What a part depends on: the part sections and a part file's content."""
    import json

    sections = ("workpiece", "tube", "material", "mesh", "clamp", "contact", "modes", "damping")
    data = case.model_dump(mode="json", include=set(sections))
    data["workpiece"] = workpiece_inputs(case)
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _build_workpiece(case: Case, warn=None) -> Workpiece:
    if case.workpiece.source == "modal":
        return modal_workpiece(case)
    if case.workpiece.source == "mesh":
        return mesh_workpiece(case)
    if case.workpiece.source == "frf":
        return frf_workpiece(case)
    mesh, fixed = build_mesh(case)
    early = size_warnings(mesh)
    for w in early if warn else ():
        warn(w)
    material = material_of(case)
    structure = structural_model(mesh.skfem_mesh, mesh.element, material, fixed)
    modes = modal_model(structure, case.modes.compute, case.damping.ratio)
    ct = case.contact
    contacts = tuple(contact_positions(
        mesh, structure, ct.positions, np.deg2rad(ct.first_deg), ct.distance_from_free_end
    ))
    return Workpiece(part_modes(modes, contacts, "generated"), case.modes.keep,
                     tuple(coarseness_warnings(mesh)) + (() if warn else tuple(early)),
                     mesh, material, fixed, structure, modes, contacts)


def part_warnings(work: Workpiece) -> list[str]:
    """The computed part checked against what machined parts are: its first mode (a part a
    machine shop cuts has it between about 1 Hz and 100 kHz) and its static compliance under
    the tool (Σ φ²/ω² of the kept modes: above 1e-4 m/N a 100 N cut would move the wall 10 mm),
    as warnings naming what to check (the units of the tube, the material, the mesh)."""
    km = work.kept_modes
    f1 = float(np.sqrt(km.omega2[0]) / (2 * np.pi))
    compliance = float(np.max(np.sum(km.tool ** 2 / km.omega2[None, :], axis=1)))
    out = []
    if not 1.0 <= f1 <= 1e5:
        out.append(f"the part's first mode is at {f1:.4g} Hz, outside the 1 Hz-100 kHz of machined parts: check the "
                   "units of its dimensions (m), Young's modulus (Pa) and density (kg/m^3)")
    if compliance > 1e-4:
        out.append(f"the part's static compliance under the tool is {compliance:.3g} m/N (a 100 N cut would move the "
                   f"wall {100 * compliance:.3g} m): check the units of its dimensions, Young's modulus and density")
    return out


def part_modes(modes: ModalModel, contacts, source: str) -> PartModes:
    return PartModes(modes.omega2, modes.damping_ratio, np.array([c.tool_row() @ modes.phi for c in contacts]),
                     np.array([c.arm_row() @ modes.phi for c in contacts]),
                     np.rad2deg([c.angle for c in contacts]), source)


def modal_workpiece(case: Case) -> Workpiece:
    """The part of a ``workpiece.source: modal`` case: its modal file (checked when the case
    was loaded), the first ``modes.compute`` modes (default: all of the file)."""
    part = read_modal_file(case.workpiece.file, None if case.damping is None else case.damping.ratio)
    return Workpiece(part.truncate(case.modes_used(part.n_modes)), case.modes.keep)


def frf_workpiece(case: Case) -> Workpiece:
    """The part of a ``workpiece.source: frf`` case: the modes identified from its UFF file
    (frf.py), the first ``modes.compute`` of them (default: all)."""
    from thinwall_cli.part.files import frf_nodes

    wp = case.workpiece
    nodes = frf_nodes(case)
    try:
        ident = identify(read_uff(wp.file, nodes, wp.arm_nodes), wp.band, len(nodes), wp.max_order)
    except FrfFileError as exc:
        raise CaseError(str(exc)) from None
    part = ident.part
    compute = case.modes_used(part.n_modes)
    for key, value in (("compute", compute), ("keep", case.modes.keep)):
        if value > part.n_modes:
            raise CaseError(f"{wp.file}: modes.{key}: expected at most the {part.n_modes} modes identified in "
                            f"{wp.band[0]:g}-{wp.band[1]:g} Hz; found {value}")
    return Workpiece(part.truncate(compute), case.modes.keep, tuple(pair_warnings(ident)), identification=ident)


def pair_warnings(ident: Identification) -> list[str]:
    """A warning per identified mode whose axisymmetric partner the references cannot see
    (`frf.unseen_partners`): the model may lack a mode there."""
    out = []
    angles = ident.part.angle_deg
    for u in unseen_partners(ident):
        blind = ", ".join(str(n) for n in u.blind_waves)
        out.append(f"the {u.frequency_hz:.5g} Hz mode ({u.waves} waves around: its shape is cos({u.waves}θ) to "
                   f"{100 * u.fit:.0f} %) was seen once; the other mode of its pair has nodes near every reference "
                   f"(tool positions {', '.join(str(r + 1) for r in u.references)}), so the model may lack a mode at "
                   f"or near {u.frequency_hz:.5g} Hz. A reference at tool position "
                   + " or ".join(f"{k + 1} ({angles[k]:g}°)" for k in u.positions[:2]) + " would see it. References "
                   "whose angles differ by multiples of 180°/n see one mode only of each pair of n waves"
                   + (f" (these: n = {blind})" if blind else "") + "; docs/your-own-part.md, References")
    return out


@functools.lru_cache(maxsize=8)  # every plant variant of a case asks for its tool
def tool_from_frf(tf) -> ToolModes:
    """A flexible tool's modes from its tool-tip FRF (``tool.frf``): identified as a part's
    (frf.py) at one position with one reference; k_j = ω_j²/φ_j² (the modal stiffness at
    the tip of the mass-normalised mode)."""
    try:
        part = identify(read_uff(tf.file, [tf.node]), tf.band, 1, tf.max_order).part
    except FrfFileError as exc:
        raise CaseError(str(exc)) from None
    return ToolModes(part.omega / (2 * np.pi), part.damping_ratio, part.omega2 / part.tool[0] ** 2)


def mesh_part(case: Case, arm_distance: float | None = None, mesh=None):
    """The imported mesh of a ``workpiece.source: mesh`` case, its clamped nodes and, per
    contact position, the angle and the (element, reference point, point) of the tool
    (first boundary the ray from the axis meets) and of the arm (last); relative to the
    mesh's axial extent (the chuck end its lowest axial coordinate, the free end its highest).
    ``arm_distance``: the arm's distance from the free end (m; default the tool's); ``mesh``:
    an `ImportedMesh` to use instead of the file's (its one-step refinement).

    Raises
    ------
    CaseError
        The clamp selects no node (with jaws), or a contact ray meets no surface of the part.
    """
    wp = case.workpiece
    mesh = read_mesh(wp.file, wp.units, wp.axis, wp.origin) if mesh is None else mesh
    z0, z1 = mesh.axial_extent
    length = z1 - z0
    c = case.clamp
    if c.group is not None:
        try:
            fixed = group_nodes(mesh, c.group)
        except MeshFileError as exc:
            raise CaseError(f"{exc} (clamp.group)") from None
    else:
        fixed = clamped_points(mesh.points, z0, c.length_fraction * length, c.jaws, np.deg2rad(c.jaw_width_deg),
                               np.deg2rad(c.first_jaw_deg), 1e-9 * float(np.abs(mesh.points).max()))
    if fixed.size == 0:
        if c.group is not None:
            raise CaseError(f"{wp.file}: clamp.group: expected nodes of the mesh in the set '{c.group}'; found none")
        if not c.jaws:
            raise CaseError(f"{wp.file}: clamp: expected a clamp (jaws or a group) for an imported mesh; found none "
                            "(clamp.jaws: 0): a free part has rigid-body modes at 0 Hz, and the cut needs a held part")
        raise CaseError(f"{wp.file}: clamp: expected nodes within {c.length_fraction:g} of the axial extent "
                        f"({c.length_fraction * length:g} m) of the chuck end (z = {z0:g} m) and in the jaws' "
                        "angles; found none (check workpiece.axis, units and the clamp section)")
    ct = case.contact
    z = z1 - (length / 8.0 if ct.distance_from_free_end is None else ct.distance_from_free_end)
    path = ([(np.arctan2(y, x), zp) for x, y, zp in ct.points] if ct.points is not None else
            [(np.deg2rad(ct.first_deg) + 2.0 * np.pi * i / ct.positions, z) for i in range(ct.positions)])
    faces = boundary_faces(mesh)
    hits = []
    for i, (theta, z) in enumerate(path):
        heights = (z,) if arm_distance is None else (z, z1 - arm_distance)
        found = []
        for zh in heights:
            hit = surface_points(mesh, theta, zh, faces)
            if hit is None:
                raise CaseError(f"{wp.file}: contact: expected the ray from the axis at z = {zh:g} m, "
                                f"{np.rad2deg(theta):g} deg (position {i + 1}) to meet the part; found no surface "
                                "(check contact.distance_from_free_end, pass, workpiece.axis and units)")
            found.append(hit)
        hits.append((theta, found[0][0], found[-1][1]))
    return mesh, fixed, hits


def mesh_workpiece(case: Case, mesh=None) -> Workpiece:
    """The part of a ``workpiece.source: mesh`` case (`mesh_part`; ``mesh``: an
    `ImportedMesh` instead of the file's), assembled and solved as the generated tube is; γ
    of each contact from its element's shape functions."""
    mesh, fixed, hits = mesh_part(case, mesh=mesh)
    material = material_of(case)
    structure = structural_model(mesh.skfem_mesh, mesh.element, material, fixed)
    modes = modal_model(structure, case.modes.compute, case.damping.ratio)
    contacts = tuple(Contact(theta, e_in, shape_matrix(mesh, structure, e_in, X_in),
                             shape_matrix(mesh, structure, e_out, X_out), rotation(theta), p_in, p_out)
                     for theta, (e_in, X_in, p_in), (e_out, X_out, p_out) in hits)
    return Workpiece(part_modes(modes, contacts, f"mesh {Path(case.workpiece.file).name}"), case.modes.keep,
                     tuple(aspect_warnings(mesh)), mesh, material, fixed, structure, modes, contacts)


def file_sha256(path) -> str:
    """SHA-256 of a part file's content (what a result depends on, not its path)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def workpiece_inputs(case: Case) -> dict:
    """What a result computed from the case's part depends on beyond the case text: a part
    file's content (its SHA-256), not its path."""
    if case.generated:
        return {"source": "generated"}
    wp = case.workpiece
    return {**wp.model_dump(mode="json", exclude={"file"}), "sha256": file_sha256(wp.file)}


def tool_inputs(case: Case) -> dict | None:
    """The tool section as a result depends on it: a tool-tip FRF file by its content."""
    if case.tool is None:
        return None
    out = case.tool.model_dump(mode="json")
    if case.tool.frf is not None:
        out["frf"]["file"] = file_sha256(case.tool.frf.file)
    return out


def band_warnings(case: Case, tables: dict, margin: float = 0.9) -> list[str]:
    """A part imported with a limited band (a tap test's, a modal file's highest mode): a
    warning when the lobe tables chatter near or above its top, where modes the model lacks
    would matter."""
    if case.workpiece.source == "frf":
        top, what = case.workpiece.band[1], "the identification band workpiece.band"
    elif case.workpiece.source == "modal":
        top, what = float(read_modal_file(case.workpiece.file, 0.0).omega[-1] / (2 * np.pi)), "the modal file's highest mode"
    else:
        return []
    worst = None
    for variant, t in tables.items():
        f = np.asarray(t.get("chatter_frequency_hz", []), dtype=float)
        if f.size and np.any(np.isfinite(f)):
            i = int(np.nanargmax(f))
            if worst is None or f[i] > worst[0]:
                worst = (float(f[i]), float(t["speed_rpm"][i]), variant)
    if worst is None or worst[0] < margin * top:
        return []
    return [f"lobes {worst[2]}: chatter at {worst[0]:.4g} Hz ({worst[1]:g} rpm) is within {100 * (1 - margin):g} % of, or "
            f"above, the top of {what} ({top:.4g} Hz): modes above it are not in the model; widen the band"]


def orthonormality_check(work: Workpiece) -> dict[str, np.ndarray]:
    """Tables 2.2, 2.3: φᵢᵀMφᵢ − 1 and (φᵢᵀKφᵢ − ω²ᵢ)/ω²ᵢ, and the largest off-diagonal terms."""
    phi = work.modes.phi
    mm = phi.T @ (work.structure.M @ phi)
    kk = phi.T @ (work.structure.K @ phi)
    w2 = work.modes.omega2
    off = ~np.eye(len(w2), dtype=bool)
    return {
        "mass_diagonal_error": np.diag(mm) - 1.0,
        "stiffness_diagonal_error": np.diag(kk) / w2 - 1.0,
        "mass_offdiagonal_max": np.array(np.abs(mm[off]).max() if off.any() else 0.0),
        "stiffness_offdiagonal_max_relative": np.array(
            (np.abs(kk[off]) / w2.max()).max() if off.any() else 0.0
        ),
    }


def static_check(work: Workpiece, case: Case) -> dict[str, np.ndarray] | None:
    """Table 3.3: radial load at a contact position, full FEM against the kept-mode modal sum.

    Reports the global-y displacement of the outer free-end edge half-way between contact
    angles (on the paper's mesh the node between elements j and j+1, the paper's "element j"),
    and the energy-norm error of the modal sum as modes are added (1 … computed).
    """
    sc = case.checks.static
    if sc is None:
        return None
    n_pos = len(work.contacts)
    contact = work.contacts[sc.position - 1]
    gamma = contact.gamma_tool if sc.face == "inner" else contact.gamma_arm
    force = np.asarray(gamma.T @ (contact.radial * sc.force)).ravel()
    u_full = static_full(work.structure, force)
    u_modal = static_modal(work.modes, force, work.keep)

    g = work.mesh.geometry
    angles = np.array([c.angle for c in work.contacts]) + np.pi / n_pos
    y_rows = []
    points = []
    for a in angles:  # the outer free-end edge, interpolated (a node on the paper's mesh)
        element, X = work.mesh.locate(a, g.length, 1.0)
        y_rows.append(shape_matrix(work.mesh, work.structure, element, X)[1])
        points.append(mapped_point(work.mesh, element, X))
    y_rows = sp.vstack(y_rows).tocsr()
    full_y = y_rows @ u_full
    modal_y = y_rows @ u_modal

    K = work.structure.K
    energy = float(u_full @ (K @ u_full))
    conv = []
    for m in range(1, work.modes.n_modes + 1):
        e = u_full - static_modal(work.modes, force, m)
        conv.append(np.sqrt(max(float(e @ (K @ e)), 0.0) / energy))
    out = {
        "angle_deg": np.rad2deg(angles),
        "point": np.array(points),
        "fem_y": full_y,
        "modal_y": modal_y,
        "relative_error": (modal_y - full_y) / full_y,
        "energy_error_by_modes": np.array(conv),
        "force_vector_norm": np.array(np.linalg.norm(force)),
    }
    for key in ("reference_fem_y", "reference_modal_y"):
        ref = getattr(sc, key)
        if ref is not None:
            out[key.removeprefix("reference_") + "_reference"] = np.asarray(ref)
    return out


def calibrate_case(case: Case) -> CalibrationResult:
    """Fit the tube length (and E if asked) of ``case`` to ``calibration.target_omega2``."""
    cal = case.calibration
    if cal is None:
        raise ValueError("the case has no calibration section")
    n = len(cal.target_omega2)
    base = geometry_of(case)
    material = material_of(case)

    def eigenvalues(length):
        mesh, fixed = build_mesh(case, replace(base, length=length))
        model = structural_model(mesh.skfem_mesh, mesh.element, material, fixed)
        return natural_modes(model, n)[0]

    return calibrate_length(eigenvalues, cal.target_omega2, tuple(cal.length_bounds),
                            fit_modulus="youngs_modulus" in cal.fit)
