"""The in-process part at each station of a pass (``pass`` section).

A pass moves the tool along the bore from ``pass.start`` to ``pass.stop`` (distances from
the free end). At a station the bore has been machined ``pass.depth`` deeper from the start
to the tool, so the part the tool meets there is not the finished one:

- generated tube: the mesh is rebuilt with that zone machined (`fem.mesh.tube_mesh`'s
  ``cut``: the removed inner layer's elements deleted, node planes at the zone's ends), its
  modes solved, the tool on the machined bore at the station; with ``depth`` 0 the one part
  is solved once and only the contact moves;
- imported mesh: one in-process mesh per station (``pass.parts``), or the one part with only
  the contact moving;
- modal file: one in-process modal file per station (``pass.parts``), each with its own
  contact rows.

The arm follows the tool (at ``pass.arm_offset`` behind it) or stays at the contact
section's distance (``pass.arm: fixed``).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from thinwall_cli.case import Case
from thinwall_cli.part.build import (
    Workpiece,
    build_workpiece,
    file_sha256,
    geometry_of,
    material_of,
    mesh_part,
    part_modes,
    with_mesh,
)
from thinwall_cli.part.fem.mesh import clamped_nodes, tube_mesh
from thinwall_cli.part.fem.modal import modal_model, structural_model
from thinwall_cli.part.fem.shape import Contact, contact_positions, rotation, shape_matrix
from thinwall_cli.part.modes import PartModes


@dataclass(frozen=True)
class Station:
    """One station of a pass: the tool's and the arm's distance from the free end (m), the
    machined zone of the bore as distances from the free end (``cut_from`` to the tool;
    None: nothing machined) and its depth (m), and the in-process part file, if any."""

    index: int
    distance: float
    arm_distance: float
    depth: float = 0.0
    cut_from: float | None = None
    part_file: str | None = None

    @property
    def toward_free_end(self) -> bool:
        """The machined bore is on the free-end side of the tool (a pass from the free end)."""
        return self.cut_from is None or self.cut_from <= self.distance


def pass_stations(case: Case) -> list[Station]:
    """The stations of the case's pass, in pass order."""
    ps = case.machining_pass
    d = ps.distances
    fixed = case.contact.distance_from_free_end
    if fixed is None:
        fixed = _length(case) / 8.0
    out = []
    for i, x in enumerate(d):
        arm = x + ps.arm_offset if ps.arm == "follow" else fixed
        out.append(Station(i, float(x), float(arm), ps.depth, d[0] if ps.depth > 0 else None,
                           None if ps.parts is None else ps.parts[i]))
    return out


def _length(case: Case) -> float:
    if case.generated:
        return case.tube.length
    if case.workpiece.source == "mesh":
        from thinwall_cli.part.mesh_file import read_mesh

        z0, z1 = read_mesh(case.workpiece.file, case.workpiece.units, case.workpiece.axis, case.workpiece.origin).axial_extent
        return z1 - z0
    return float("nan")  # a modal part: its files hold the contacts


def station_inputs(case: Case, station: Station) -> dict:
    """What a station's modes depend on (JSON-able): the part sections or file content and
    the station; its digest keys the cache of station modes in the result file."""
    from thinwall_cli.part.build import workpiece_inputs

    sections = ("tube", "material", "mesh", "clamp", "modes", "damping")
    out = case.model_dump(mode="json", include=set(sections))
    out["contact"] = case.contact.model_dump(mode="json", exclude={"distance_from_free_end"})
    if not case.generated:
        out["workpiece"] = workpiece_inputs(case)
    out["station"] = {"distance": station.distance, "arm_distance": station.arm_distance, "depth": station.depth,
                      "cut_from": station.cut_from,
                      "file_sha256": None if station.part_file is None else file_sha256(station.part_file)}
    return out


def station_case(case: Case, station: Station) -> Case:
    """The case of one station: the contact at the station, and its in-process part file."""
    update = {"contact": case.contact.model_copy(update={"distance_from_free_end": station.distance}),
              "machining_pass": None}
    if station.part_file is not None:
        update["workpiece"] = case.workpiece.model_copy(update={"file": station.part_file})
    if case.workpiece.source == "modal":
        update.pop("contact")  # a modal file holds its contacts
    return case.model_copy(update=update)


def station_workpiece(case: Case, station: Station, nominal: Workpiece | None = None) -> Workpiece:
    """The in-process part at ``station`` (module docstring). ``nominal``: the solved part
    of the case, reused where only the contact moves (no depth, no station file)."""
    sc = station_case(case, station)
    if station.part_file is not None:
        work = build_workpiece(sc)
        if case.workpiece.source == "mesh" and station.arm_distance != station.distance:
            return _moved_mesh_contacts(sc, work, station)
        return work
    if case.generated and station.depth > 0:
        return _machined_tube(sc, station)
    work = nominal or build_workpiece(nominal_case(case))
    if case.generated:
        ct = case.contact
        contacts = tuple(contact_positions(work.mesh, work.structure, ct.positions, np.deg2rad(ct.first_deg),
                                           station.distance, station.arm_distance))
        return replace(work, part=part_modes(work.modes, contacts, "generated"), contacts=contacts)
    return _moved_mesh_contacts(sc, work, station)


def nominal_case(case: Case) -> Case:
    """The case without its pass (the nominal part the stations share)."""
    return case.model_copy(update={"machining_pass": None})


def _moved_mesh_contacts(sc: Case, work: Workpiece, station: Station) -> Workpiece:
    """An imported mesh's solved part with its contacts at the station (tool and arm)."""
    mesh, _, hits = mesh_part(sc, station.arm_distance)
    contacts = tuple(Contact(theta, e_in, shape_matrix(mesh, work.structure, e_in, X_in),
                             shape_matrix(mesh, work.structure, e_out, X_out), rotation(theta), p_in, p_out)
                     for theta, (e_in, X_in, p_in), (e_out, X_out, p_out) in hits)
    return replace(work, part=part_modes(work.modes, contacts, work.part.source), contacts=contacts)


def _machined_tube(sc: Case, station: Station) -> Workpiece:
    """The generated tube with its bore machined ``station.depth`` deeper from
    ``station.cut_from`` to the tool, solved, the tool on the machined bore."""
    g = geometry_of(sc)
    ms, c, ct = with_mesh(sc).mesh, sc.clamp, sc.contact
    a, b = sorted((g.length - station.cut_from, g.length - station.distance))
    mesh = tube_mesh(g, ms.axial, ms.circumferential, ms.radial, ms.element, np.deg2rad(ms.first_element_deg),
                     cut=(station.depth, a, b))
    fixed = clamped_nodes(mesh, c.jaws, np.deg2rad(c.jaw_width_deg), np.deg2rad(c.first_jaw_deg),
                          c.length_fraction * g.length)
    material = material_of(sc)
    structure = structural_model(mesh.skfem_mesh, mesh.element, material, fixed)
    modes = modal_model(structure, sc.modes.compute, sc.damping.ratio)
    contacts = tuple(contact_positions(mesh, structure, ct.positions, np.deg2rad(ct.first_deg), station.distance,
                                       station.arm_distance, station.toward_free_end))
    return Workpiece(part_modes(modes, contacts, "generated, in process"), sc.modes.keep, (), mesh, material, fixed,
                     structure, modes, contacts)


def cached_workpiece(part: PartModes, keep: int) -> Workpiece:
    """A station's part read back from the result file's cache (its modes at the contacts)."""
    return Workpiece(part, keep)
