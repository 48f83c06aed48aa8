"""Result-file trees shared by the studies (docs/result-file.md): /mesh, /modes, /contacts,
/checks and /calibration, a controller's datasets and the titles of tuning sweeps. The
studies of studies/ build their own groups from these pieces; no I/O here."""
from __future__ import annotations

import numpy as np

from thinwall_cli.case import Case
from thinwall_cli.part.build import Workpiece, orthonormality_check, static_check
from thinwall_cli.part.fem.calibrate import CalibrationResult
from thinwall_cli.results.store import ATTRS

DOF_ORDER = ("free DOFs of the mesh, ascending node index, components x, y, z per node; "
             "row j is node dof_node[j], component dof_component[j]")


def modes_tree(work: Workpiece, case: Case) -> dict:
    """/mesh, /modes, /contacts and /checks for `thinwall modes` (a modal-file part: /modes,
    /contacts and /checks/frf; it has no mesh)."""
    if work.mesh is None:
        return _part_tree(work, case)
    mesh, mat = work.mesh, work.material
    modes = work.modes
    contacts = work.contacts
    phi = modes.phi
    g = getattr(mesh, "geometry", None)  # the generated tube's; an imported mesh has its file instead
    shape = ({"axial": mesh.n_axial, "circumferential": mesh.n_circumferential, "radial": mesh.n_radial,
              "theta_start_deg": np.rad2deg(mesh.theta_start), "inner_radius": g.inner_radius,
              "thickness": g.thickness, "length": g.length} if g is not None
             else {"file": mesh.file, "units": mesh.units, "axis": mesh.axis})
    tree = {
        "mesh": {
            "points": mesh.points,
            "cells": mesh.cells,
            "fixed_nodes": work.fixed_nodes,
            ATTRS: {
                "element": mesh.element,
                **shape,
                "density": mat.density,
                "youngs_modulus": mat.youngs_modulus,
                "poisson_ratio": mat.poisson_ratio,
                "n_dofs": work.structure.n_dofs,
                "warnings": "\n".join(work.warnings),
            },
        },
        "modes": {
            "omega2": modes.omega2,
            "frequency_hz": modes.omega / (2 * np.pi),
            "phi": phi,
            "damping_ratio": modes.damping_ratio,
            "dof_node": work.structure.dof_node,
            "dof_component": work.structure.dof_component,
            ATTRS: {"keep": work.keep, "count": modes.n_modes, "dof_order": DOF_ORDER},
        },
        "contacts": {
            "angle_deg": np.rad2deg([c.angle for c in contacts]),
            "element": np.array([c.element for c in contacts]),
            "tool_point": np.array([c.tool_point for c in contacts]),
            "arm_point": np.array([c.arm_point for c in contacts]),
            "rotation": np.array([c.rotation for c in contacts]),
            "gamma_tool": np.array([c.gamma_tool.toarray() for c in contacts]),
            "gamma_arm": np.array([c.gamma_arm.toarray() for c in contacts]),
            "tool_radial_modal": work.part.tool,
            "arm_radial_modal": work.part.arm,
        },
        "checks": {"orthonormality": orthonormality_check(work), "frf": frf_check(work, case)},
    }
    static = static_check(work, case)
    if static is not None:
        tree["checks"]["static"] = static
        tree["checks"]["static"][ATTRS] = {
            "force": case.checks.static.force,
            "position": case.checks.static.position,
            "face": case.checks.static.face,
            "modes_in_sum": work.keep,
        }
    if case.calibration is not None:
        n = min(len(case.calibration.target_omega2), modes.n_modes)
        target = np.asarray(case.calibration.target_omega2[:n])
        tree["checks"]["eigenvalues"] = {
            "target_omega2": target,
            "omega2": modes.omega2[:n],
            "relative_error": modes.omega2[:n] / target - 1.0,
        }
    return tree


def _part_tree(work: Workpiece, case: Case) -> dict:
    part = work.part
    return {
        "modes": {"omega2": part.omega2, "frequency_hz": part.omega / (2 * np.pi),
                  "damping_ratio": part.damping_ratio,
                  ATTRS: {"keep": work.keep, "count": part.n_modes, "source": part.source}},
        "contacts": {"angle_deg": part.angle_deg, "tool_radial_modal": part.tool,
                     **({} if part.arm is None else {"arm_radial_modal": part.arm})},
        "checks": {"frf": frf_check(work, case)},
        **({} if work.identification is None else {"identification": identification_tree(work.identification)}),
    }


def identification_tree(ident) -> dict:
    """/identification: the identified modes, the fit per FRF and the stabilisation chart."""
    frfs, part = ident.frfs, ident.part
    return {
        "frequency_hz": part.omega / (2 * np.pi), "damping_ratio": part.damping_ratio,
        "modal_mass": ident.modal_mass, "multiplicity": ident.multiplicity, "outside_frequency_hz": ident.outside_hz,
        "frf_face": np.array([f == "arm" for f in frfs.face], dtype=np.int8),
        "frf_position": frfs.position + 1, "frf_reference": frfs.reference + 1, "fit_error": ident.fit_error,
        "band_frequency_hz": ident.band_hz,
        "measured_real": ident.measured.real, "measured_imag": ident.measured.imag,
        "fitted_real": ident.fitted.real, "fitted_imag": ident.fitted.imag,
        "chart_frequency_hz": ident.chart_frequency_hz, "chart_order": ident.chart_order,
        "chart_stable": ident.chart_stable.astype(np.int8),
        ATTRS: {"file": frfs.file, "source": part.source, "frf_face_legend": "0: tool, 1: arm",
                "positions_and_references": "1-based contact positions"},
    }


def frf_check(work: Workpiece, case: Case, points: int = 2000) -> dict:
    """/checks/frf: the kept modes' radial receptance at the tool of position 1, to twice
    the highest kept mode (the chatter frequencies of the lobes lie near the kept modes);
    with a flexible tool also the tool's own and the relative one the chip sees (their sum),
    to twice the highest of all modes."""
    from thinwall_cli.plant.adapters import tool_of

    part, tool = work.kept_modes, tool_of(case)
    top = part.omega[-1] / (2 * np.pi) if tool is None else max(part.omega[-1] / (2 * np.pi), tool.frequency_hz.max())
    f = np.linspace(0.0, 2.0 * top, points)
    G = part.tool_receptance(f)
    out = {"frequency_hz": f, "receptance_real": G.real, "receptance_imag": G.imag,
           ATTRS: {"position": 1, "modes": work.keep, "source": part.source}}
    if tool is not None:
        Gt = tool.receptance(f)
        out.update(tool_receptance_real=Gt.real, tool_receptance_imag=Gt.imag)
    return out


def calibration_tree(result: CalibrationResult, case: Case) -> dict:
    """/calibration for `thinwall calibrate`."""
    return {
        "calibration": {
            "length": np.array(result.length),
            "modulus_scale": np.array(result.modulus_scale),
            "youngs_modulus": np.array(result.modulus_scale * case.material.youngs_modulus),
            "omega2": result.omega2,
            "target_omega2": result.target_omega2,
            "relative_error": result.relative_error,
            "scan_length": result.scan_length,
            "scan_cost": result.scan_cost,
            ATTRS: {"fit": ",".join(case.calibration.fit), "rms_log_error": result.rms_log_error},
        }
    }


def sweep_title(name: str) -> str:
    """fig_7_15_Wp → "fig 7.15: Wp sweep" (a name not of that form is kept, spaced)."""
    parts = name.split("_")
    if len(parts) >= 4 and parts[0] == "fig" and parts[1].isdigit() and parts[2].isdigit():
        return f"fig {parts[1]}.{parts[2]}: {' '.join(parts[3:])} sweep"
    return name.replace("_", " ")


def controller_datasets(c, gains: bool = True) -> dict:
    """The datasets of a sampled controller (`controllers.lqg.Controller`, or any object
    with A, B, C, D): A, B, C, D, and with ``gains`` the LQR gain K and the Kalman gain M."""
    out = {name: np.asarray(getattr(c, name)) for name in "ABCD"}
    if gains:
        out |= {"K": c.K, "M": c.M}
    return out
