"""The discretisation error of a generated tube's lobes: the absolute limit on the mesh one
refinement finer (`part.build.refined_case`: twice the elements axially and around, and
through the wall for hex8), stored with the table and printed, with a warning above 1 %.

A lobe's flank magnifies a frequency error (on the aluminium sleeve a 0.1 % frequency change
moved κ at 2500 rpm by 3 %), so the finer part is not compared at one speed: its lobe
minimum moves in speed with its frequencies, by about the largest relative change δ of the
kept modes' frequencies. The finer part's limit is the lowest of its κ_crit at 9 speeds over
Ω_min (1 ± 2δ) within the table's speed range around the reported minimum (the traced one where the table is traced, else
the grid's; δ taken in [0.1 %, 10 %]: a mesh whose modes move by more is far from converged
anyway), an upper bound of its lobe minimum there, and the estimate is
κ_reported / κ_finer − 1 (positive: the reported limit is above the finer mesh's, the
unsafe side).

A mesh chosen by convergence (part/mesh_choice.py: ``mesh`` omitted) is already as fine as
the DOF budget allows, so its estimate comes from the previous mesh of its sequence instead:
the lowest κ_crit there the same way, and Richardson with the kept modes' observed ratio r,
κ_∞ = κ_reported + (κ_reported − κ_coarser)/(r − 1), the estimate κ_reported / κ_∞ − 1. The
choice itself is stored in ``/mesh_choice`` and reused by a rerun from the same part inputs.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from thinwall_cli.case import Case, LoadedCase
from thinwall_cli.case.schema import MeshSection
from thinwall_cli.methods.boundary import KappaScan, speed_boundary
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.part.build import build_workpiece, file_sha256, mesh_workpiece, refined_case
from thinwall_cli.part.mesh_choice import MAX_DOFS, SLOWEST_RATIO, MeshChoice, choice_warning, choose_mesh
from thinwall_cli.part.mesh_choice import TOLERANCE as MODES_TOLERANCE
from thinwall_cli.part.mesh_file import read_mesh, refined_mesh
from thinwall_cli.plant.adapters import arm_of, plant_variant, process_damping_of, tool_of
from thinwall_cli.results.queries import reported_limit
from thinwall_cli.results.store import ATTRS, read_result, write_result
from thinwall_cli.studies.resume import digest

TOLERANCE = 0.01  # a discretisation error estimate above this is warned about


def extrapolating(choice: MeshChoice | None, case: Case) -> MeshChoice | None:
    """The stored ``choice`` where the case runs on its chosen mesh and the estimate can be
    extrapolated from the previous one (a previous mesh, and changes that fall); else None
    (the estimate then refines once)."""
    if choice is None or choice.mesh != case.mesh or choice.coarser is None or not choice.ratio >= SLOWEST_RATIO:
        return None
    return choice


def mesh_error(case: Case, tables: dict[str, dict], scan: KappaScan, choice: MeshChoice | None = None) -> dict[str, dict]:
    """Per exact table of a generated tube, the attributes of its discretisation error
    estimate (module docstring): ``mesh_error_estimate``, ``mesh_refined_kappa``,
    ``mesh_refined_rpm``, ``mesh_refined`` (the mesh compared with), ``mesh_frequency_change``,
    ``mesh_error_method`` (``finer``, or ``richardson`` with ``mesh_ratio`` with a ``choice``
    to extrapolate from, `extrapolating`)."""
    if not case.meshed or (not case.generated and refined_part(case)[0] is None):
        return {}
    todo = {v: reported_limit(t, positive=True) for v, t in tables.items()
            if t.get(ATTRS, {}).get("method") == "exact" and v.removesuffix("_regenerative") in ("no_arm", "passive_arm")}
    todo = {v: m for v, m in todo.items() if m is not None}
    if not todo:
        return {}
    coarse = build_workpiece(case)
    richardson = choice is not None
    if case.generated:
        other_case = case.model_copy(update={"mesh": choice.coarser}) if richardson else refined_case(case)
        other = build_workpiece(other_case)
        ms = other_case.mesh
        words = f"{ms.axial} x {ms.circumferential} x {ms.radial} {ms.element}"
    else:
        other, words = refined_part(case)
    keep = case.modes.keep
    delta = float(np.max(np.abs(np.sqrt(other.part.omega2[:keep] / coarse.part.omega2[:keep]) - 1)))
    out = {}
    for v, (rpm, kappa) in todo.items():
        variant = v.removesuffix("_regenerative")  # a process-damping case's regenerative twin
        damping = 0.0 if v != variant else process_damping_of(case, other)
        model = Exact(plant_variant(other, variant, arm_of(case), tool_of(case), damping), case.cutting.overlap)
        lowest = lowest_near(model, rpm, delta, tables[v]["speed_rpm"], scan)
        if lowest is None:
            continue
        k_other, r_other = lowest
        if richardson:
            estimate = kappa / (kappa + (kappa - k_other) / (choice.ratio - 1)) - 1
            method = {"mesh_error_method": "richardson", "mesh_ratio": choice.ratio}
        else:
            estimate, method = kappa / k_other - 1, {"mesh_error_method": "finer"}
        out[v] = {"mesh_error_estimate": estimate, "mesh_refined_kappa": k_other, "mesh_refined_rpm": r_other,
                  "mesh_refined": words, "mesh_frequency_change": delta, **method}
    return out


def lowest_near(model, rpm: float, delta: float, grid, scan: KappaScan, points: int = 9) -> tuple[float, float] | None:
    """(κ, rpm) of the lowest certified κ_crit of ``model`` at ``points`` speeds over
    Ω(1 ± 2δ) (δ in [0.1 %, 10 %]: a lobe minimum moves in speed with the frequencies, by
    about their relative change δ) within the speed ``grid``'s range (no limit beyond it);
    an upper bound of its lobe minimum there. None where no speed gives one."""
    grid = np.asarray(grid, dtype=float)
    speeds = rpm * (1 + np.linspace(-2, 2, points) * min(max(delta, 1e-3), 0.1))
    speeds = np.unique(np.clip(speeds, grid.min(), grid.max()))
    found = [speed_boundary(model, float(r), scan) for r in speeds]
    values = [(b.kappa_crit, float(r)) for b, r in zip(found, speeds) if b.certified and 0 < b.kappa_crit < np.inf]
    return min(values) if values else None


IMPORTED_MAX_DOFS = 300_000  # the refined ringed tube (tet10, 276 576 DOF): 146 s and 5.2 GB


def refined_part(case: Case):
    """An imported mesh's part on its one-step refinement (`part.mesh_file.refined_mesh`:
    every element split into 8 on the file's geometry) and the words for it; (None, why not)
    for a clamp by a named set (the refined set is not known) or beyond IMPORTED_MAX_DOFS.
    Kept for the process: the lobes stage asks for it twice."""
    wp = case.workpiece
    key = (file_sha256(wp.file), json.dumps(case.model_dump(mode="json", include={"workpiece", "material", "clamp",
                                                                                   "contact", "modes", "damping"}),
                                           sort_keys=True))
    if key not in _REFINED:
        _REFINED.clear()
        if case.clamp.group is not None:
            _REFINED[key] = (None, "the clamp is a named set of the file, whose nodes on the refined mesh are not known")
        else:
            fine = refined_mesh(read_mesh(wp.file, wp.units, wp.axis, wp.origin))
            if 3 * fine.n_nodes > IMPORTED_MAX_DOFS:
                _REFINED[key] = (None, f"its one-step refinement would have about {3 * fine.n_nodes} DOF, over "
                                       f"{IMPORTED_MAX_DOFS}")
            else:
                work = mesh_workpiece(case, fine)
                _REFINED[key] = (work, f"every element of {Path(wp.file).name} split into 8 ({work.structure.n_dofs} DOF)")
    return _REFINED[key]


_REFINED: dict = {}


# --- the mesh chosen by convergence ---------------------------------------------------------

CHOICE = "mesh_choice"


def _choice_inputs(case: Case) -> dict:
    """What the chosen mesh depends on: the part without its mesh, and the rule's constants."""
    data = case.model_dump(mode="json", include={"tube", "material", "clamp", "contact", "modes", "damping"})
    return {**data, "tolerance": MODES_TOLERANCE, "max_dofs": MAX_DOFS, "slowest_ratio": SLOWEST_RATIO}


def choice_tree(choice: MeshChoice, sha: str) -> dict:
    """``/mesh_choice``: one row per mesh solved, the chosen one and its estimate."""
    return {"axial": np.array([m.axial for m in choice.meshes]),
            "circumferential": np.array([m.circumferential for m in choice.meshes]),
            "radial": np.array([m.radial for m in choice.meshes]),
            "dofs": choice.dofs, "seconds": choice.seconds, "change": choice.changes, "estimate": choice.estimates,
            ATTRS: {"chosen": choice.chosen, "ratio": choice.ratio, "converged": choice.converged,
                    "element": "hex27", "tolerance": MODES_TOLERANCE, "inputs_sha256": sha}}


def choice_of(tree: dict) -> MeshChoice:
    a = tree[ATTRS]
    meshes = tuple(MeshSection(axial=int(x), circumferential=int(c), radial=int(r), element=a["element"])
                   for x, c, r in zip(tree["axial"], tree["circumferential"], tree["radial"]))
    return MeshChoice(meshes, tree["dofs"], tree["seconds"], tree["change"], tree["estimate"], int(a["chosen"]),
                      float(a["ratio"]), bool(a["converged"]))


def stored_choice(path, case: Case) -> MeshChoice | None:
    """The choice stored in the result file from the same part inputs, if any."""
    if not path.exists():
        return None
    tree = read_result(path, CHOICE)
    if tree is None or tree.get(ATTRS, {}).get("inputs_sha256") != digest(_choice_inputs(case)):
        return None
    return choice_of(tree)


def resolve_mesh(loaded: LoadedCase, path, note, warn) -> LoadedCase:
    """A generated tube without a ``mesh``: its mesh chosen by convergence (or read back from
    ``/mesh_choice``), the choice stored and said; any other case as it is."""
    case = loaded.case
    if not (case.generated and case.tube is not None and case.mesh is None):
        return loaded
    choice = stored_choice(path, case)
    if choice is None:
        choice = choose_mesh(case, build_workpiece, note)
        write_result(path, {CHOICE: choice_tree(choice, digest(_choice_inputs(case)))}, loaded.text, str(loaded.path))
    ms = choice.mesh
    est = choice.estimates[choice.chosen]
    note(f"mesh: {ms.axial} x {ms.circumferential} x {ms.radial} hex27 ({choice.dofs[choice.chosen]} DOF), chosen by "
         f"convergence: the kept modes estimated within {100 * est:.2f} % of the converged part"
         if choice.converged else f"mesh: {ms.axial} x {ms.circumferential} x {ms.radial} hex27, the finest tried")
    message = choice_warning(choice)
    if message:
        warn([message])
    return LoadedCase(case.model_copy(update={"mesh": ms}), loaded.path, loaded.text)
