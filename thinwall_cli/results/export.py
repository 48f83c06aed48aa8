"""Export of a result file (`thinwall export`): its tables as CSV for spreadsheets, and its
part's modal model as a modal file (`export_modal`) that a `workpiece.source: modal` case reads.

One CSV per lobe table (`lobes_<variant>.csv`: one row per speed, the per-speed columns of
docs/result-file.md with the crossings spread over numbered columns), per traced lobe table
(`lobes_<variant>_traced.csv`: one row per traced point, minimum and cusp, with its kind) and
per tuning sweep
(`tune_<sweeps|estimator_sweeps>_<name>.csv`: one row per swept value with its metrics).
A lobe CSV starts with ``#`` lines: the case file and its SHA-256, whether every speed was
computed, what each status code means, K_c and the material behind b_lim. The header then
names each column with its unit in brackets; files are written atomically.
"""
from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np

from thinwall_cli.results.store import ResultFileError, read_result

UNITS = {"speed_rpm": "rpm", "kappa_crit": "N/m", "b_lim_mm": "mm", "chatter_frequency_hz": "Hz",
         "certified": "bool", "error_estimate": "relative", "crossings_checked_to": "N/m",
         "rho_at_zero": "-", "status": "code", "substeps": "-", "crossing": "N/m", "direction": "+1 loss/-1 gain",
         "values": "weight", "overshoot": "fraction", "undershoot": "fraction", "rise_time": "s",
         "settling_time": "s", "ripple": "fraction", "peak": "state units", "duration": "s", "max_slope": "1/s",
         "kappa": "N/m", "theta": "rad", "kind": "point/minimum/cusp", "interval": "-", "branch": "-"}
LOBE_COLUMNS = ("speed_rpm", "kappa_crit", "b_lim_mm", "chatter_frequency_hz", "certified", "error_estimate",
                "crossings_checked_to", "rho_at_zero", "status", "substeps")
METRICS = ("overshoot", "undershoot", "rise_time", "settling_time", "ripple", "peak", "duration", "max_slope")


def _header(name: str) -> str:
    base = name.rsplit("_", 1)[0] if name.startswith(("crossing_", "direction_")) else name
    return f"{name} [{UNITS.get(base, '-')}]"


def lobe_notes(variant: str, table: dict, root: dict) -> list[str]:
    """The ``#`` lines above a lobe table's header: where it came from, whether it is
    complete, what the status codes mean, and what b_lim was computed with."""
    a = table.get("@attrs", {})
    status = np.asarray(table["status"])
    done = int(np.sum(status >= 0))
    inputs = json.loads(a["inputs"]) if "inputs" in a else {}
    lines = [f"thinwall lobe table {variant} (method {a.get('method', '?')}) from {root.get('case_file', '?')}, "
             f"case sha256 {a.get('case_sha256', root.get('case_sha256', '?'))}, thinwall {root.get('thinwall_version', '?')}",
             "complete: all speeds computed" if done == len(status) and a.get("complete", True)
             else f"INCOMPLETE: {done} of {len(status)} speeds computed (status -1: not computed); rerun the case to resume",
             "status: " + a.get("status_legend", ""),
             "certified: 1 = the search certified this speed's crossings; 0 = not certified (do not use the row)"]
    if a.get("specific_force"):
        lines.append(f"b_lim_mm = kappa_crit / K_c with K_c = {a['specific_force'] / 1e6:g} N/mm^2")
    if inputs.get("material"):
        m = inputs["material"]
        lines.append(f"material: density {m['density']:g} kg/m^3, Young's modulus {m['youngs_modulus']:g} Pa, "
                     f"Poisson ratio {m['poisson_ratio']:g}")
    return lines


def lobe_rows(table: dict) -> tuple[list[str], list[list]]:
    cols = [c for c in LOBE_COLUMNS if c in table]
    width = table["crossings"].shape[1]
    names = cols + [f"crossing_{j + 1}" for j in range(width)] + [f"direction_{j + 1}" for j in range(width)]
    rows = []
    for i in range(len(table["speed_rpm"])):
        row = [table[c][i] for c in cols]
        c, d = table["crossings"][i], table["crossing_direction"][i]
        row += [x if np.isfinite(x) else "" for x in c] + [int(x) if x else "" for x in d]
        rows.append(row)
    return names, rows


def traced_rows(table: dict) -> tuple[list[str], list[list]]:
    """The traced curve's points, then its lobe minima, cusps and folds (the fold's κ; the
    curve jumps down to it), one row each."""
    b = table["branches"]
    names = ["kind", "speed_rpm", "kappa", "theta", "interval", "branch", "certified"]
    rows = [["point", *vals] for vals in zip(b["speed_rpm"], b["kappa"], b["theta"], b["interval"], b["branch"],
                                             b["certified"])]
    for kind, key in (("minimum", "minima"), ("cusp", "cusps"), ("fold", "folds")):
        g = table.get(key, {})
        rows += [[kind, r, k, "", i, "", ""] for r, k, i in zip(g.get("speed_rpm", ()), g.get("kappa", ()),
                                                                g.get("interval", ()))]
    return names, rows


def sweep_rows(group: dict) -> tuple[list[str], list[list]]:
    cols = ["values"] + [m for m in METRICS if m in group]
    return cols, [[group[c][i] for c in cols] for i in range(len(group["values"]))]


def _write(path: Path, names, rows, notes=()) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    for line in notes:  # comment lines (pandas: read_csv(..., comment="#"))
        buf.write(f"# {line}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([_header(n) for n in names])
    for row in rows:
        w.writerow([_cell(x) for x in row])
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(buf.getvalue(), encoding="utf-8")
    os.replace(tmp, path)
    return path


def _cell(x):
    if isinstance(x, (bool, np.bool_)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return repr(float(x)) if np.isfinite(x) else ("inf" if x > 0 else "-inf" if x < 0 else "nan")
    return x


def export_csv(result_file, out_dir) -> list[Path]:
    """Every lobe table and tuning sweep of a result file as CSV.

    Parameters
    ----------
    result_file : path
        A thinwall HDF5 result.
    out_dir : path
        Created if missing; files ``lobes_<variant>.csv``, ``lobes_<variant>_traced.csv``,
        ``tune_<kind>_<name>.csv``.

    Returns
    -------
    list of Path
        The files written (each atomically), header ``name [unit]`` per column.
    """
    res = read_result(result_file)
    out_dir = Path(out_dir)
    written = []
    root = res.get("@attrs", {})
    for variant, table in sorted(res.get("lobes", {}).items()):
        if isinstance(table, dict) and "kappa_crit" in table and "crossings" in table:
            notes = lobe_notes(variant, table, root)
            written.append(_write(out_dir / f"lobes_{variant}.csv", *lobe_rows(table), notes=notes))
            if isinstance(table.get("branches"), dict) and len(table["branches"].get("kappa", ())):
                written.append(_write(out_dir / f"lobes_{variant}_traced.csv", *traced_rows(table), notes=notes))
    for kind in ("sweeps", "estimator_sweeps"):
        for name, group in sorted(res.get("tune", {}).get(kind, {}).items()):
            if isinstance(group, dict) and "values" in group:
                written.append(_write(out_dir / f"tune_{kind}_{name}.csv", *sweep_rows(group)))
    return written


def export_modal(result_file, target) -> Path:
    """The part of a `thinwall modes` result as a modal file (docs/result-file.md, "Modal
    file"): every computed mode, its damping ratio and the tool and arm radial rows.

    Parameters
    ----------
    result_file : path
        A thinwall HDF5 result with /modes and /contacts.
    target : path
        ``.npz``, ``.h5``/``.hdf5`` or ``.csv``; written atomically.
    """
    from thinwall_cli.part.modal_file import write_modal_file
    from thinwall_cli.part.modes import PartModes

    modes, contacts = read_result(result_file, "modes"), read_result(result_file, "contacts")
    if modes is None or contacts is None:
        raise ResultFileError(f"{result_file}: expected /modes and /contacts (a `thinwall modes` or `run` result of a "
                              "case with a part); found none")
    arm = contacts.get("arm_radial_modal")
    part = PartModes(np.asarray(modes["omega2"]), np.asarray(modes["damping_ratio"]),
                     np.asarray(contacts["tool_radial_modal"]), None if arm is None else np.asarray(arm),
                     np.asarray(contacts["angle_deg"]), f"thinwall result {Path(result_file).name}")
    return write_modal_file(target, part)


def export_mesh(result_file, target) -> Path:
    """The mesh of a `thinwall modes` result (/mesh: points, cells in scikit-fem's order) as a
    mesh file meshio writes (``.msh``: Gmsh 4.1, ``.vtu``, ``.inp`` …, by the suffix), for a
    ``workpiece.source: mesh`` case; atomically."""
    import meshio
    import skfem
    from skfem.io.meshio import to_meshio

    mesh = read_result(result_file, "mesh")
    if mesh is None:
        raise ResultFileError(f"{result_file}: expected /mesh (a `thinwall modes` or `run` result of a meshed part); "
                              "found none")
    kind = {"hex8": skfem.MeshHex1, "hex27": skfem.MeshHex2, "tet10": skfem.MeshTet2}[mesh["@attrs"]["element"]]
    points, cells = np.asarray(mesh["points"], dtype=float), np.asarray(mesh["cells"])
    corners = 4 if kind is skfem.MeshTet2 else 8
    skm = kind(points.T.copy(), cells[:, :corners].T.copy())
    if not np.allclose(skm.doflocs.T, points, rtol=0, atol=1e-12 * np.abs(points).max()):
        raise ResultFileError(f"{result_file}: /mesh: expected nodes in scikit-fem's DOF order; found another order")
    target = Path(target)
    if target.suffix not in meshio.extension_to_filetypes:
        raise ValueError(f"a mesh file name meshio writes (.msh, .vtu, .inp, ...); found '{target.suffix}'")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp{target.suffix}")
    meshio.write(tmp, to_meshio(skm, encode_cell_data=False), file_format="gmsh" if target.suffix == ".msh" else None)
    os.replace(tmp, target)
    return target
