"""`thinwall validate`: a case checked without computing (with ``--refine``, the kept modes
on a twice finer mesh)."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from thinwall_cli.cli.common import (
    CASE,
    input_errors,
    warn,
)
from thinwall_cli.part.files import load_case


@click.command()
@CASE
@click.option("--refine", is_flag=True,
              help="Also compare the kept modes with a mesh twice as fine axially and circumferentially "
                   "(and through the wall for hex8); computes modes.")
@input_errors
def validate(case, refine):
    """Check a case file without running anything (with --refine: also whether the mesh is
    converged for the modes the case keeps).

    Example: thinwall validate configs/paper/table_3_2.yaml --refine
    """
    from thinwall_cli.case.checks import plausibility_warnings
    from thinwall_cli.part.build import build_mesh
    from thinwall_cli.part.fem.mesh import coarseness_warnings, size_warnings

    loaded = load_case(case)
    c = loaded.case
    warn(plausibility_warnings(c))
    if c.workpiece.source == "mesh":
        from thinwall_cli.part.build import mesh_part
        from thinwall_cli.part.mesh_file import aspect_warnings

        mesh, fixed, hits = mesh_part(c)
        warn(aspect_warnings(mesh))
        z0, z1 = mesh.axial_extent
        r_tool, r_arm = (np.hypot(*np.array([h[k][2][:2] for h in hits]).T) for k in (1, 2))
        click.echo(f"{case}: valid. Mesh {Path(mesh.file).name}: {mesh.skfem_mesh.t.shape[1]} {mesh.element} elements, "
                   f"{mesh.n_nodes} nodes ({fixed.size} clamped), {3 * (mesh.n_nodes - fixed.size)} DOF, axial extent "
                   f"{z0:g} to {z1:g} m; {len(hits)} contact positions, tool at radius {r_tool.min():.4g}-"
                   f"{r_tool.max():.4g} m, arm at {r_arm.min():.4g}-{r_arm.max():.4g} m."
                   + (f" Flexible tool: {len(c.tool.modes)} mode(s)." if c.tool else ""))
        if refine:
            warn(["--refine: an imported mesh is refined in the mesher that made it; compare the modes of two "
                   "meshes with `thinwall modes`"])
        return
    if c.has_part and not c.generated:
        from thinwall_cli.part.build import build_workpiece

        work = build_workpiece(c)
        warn(work.warnings)
        part = work.part
        f = part.omega / (2 * np.pi)
        click.echo(f"{case}: valid. {part.source}: {part.n_modes} modes ({f[0]:.5g}-{f[-1]:.5g} Hz, "
                   f"{c.modes.keep} kept), {part.positions} contact positions, "
                   f"{'tool and arm' if part.arm is not None else 'tool only (no arm)'}."
                   + (f" Flexible tool: {len(c.tool.modes)} mode(s)." if c.tool else ""))
        if refine:
            warn([f"--refine: a part from a {c.workpiece.source} file has no mesh of ours to refine; check its "
                   "convergence where it was made"])
        return
    if not c.has_part:
        if c.sdof is not None:
            click.echo(f"{case}: valid. 1-DOF case: m = {c.sdof.mass:g} kg, k = {c.sdof.stiffness:g} N/m, "
                       f"zeta = {c.sdof.damping_ratio:g}.")
        else:
            t = c.tune
            click.echo(f"{case}: valid. Tuning case: {t.model.domain} model with {len(t.model.A)} states, "
                       f"{len(t.sweeps)} regulator and {len(t.estimator_sweeps)} estimator sweeps.")
        return
    if c.mesh is None:
        click.echo(f"{case}: valid. Tube L = {c.tube.length:g} m; mesh chosen by convergence of the {c.modes.keep} "
                   "kept modes when the case runs (hex27 4x18x1, 8x36x1, ... until estimated within 1 %)."
                   + (f" Flexible tool: {len(c.tool.modes)} mode(s)." if c.tool else ""))
        if refine:
            click.echo("--refine: the mesh's convergence is what chooses it; the run stores the meshes it compared "
                       "in /mesh_choice")
        return
    mesh, fixed = build_mesh(c)
    warn(size_warnings(mesh) + coarseness_warnings(mesh))
    click.echo(f"{case}: valid. Tube L = {c.tube.length:g} m, mesh {c.mesh.axial}x"
               f"{c.mesh.circumferential}x{c.mesh.radial} {c.mesh.element}, "
               f"{mesh.n_nodes} nodes ({fixed.size} clamped), "
               f"{3 * (mesh.n_nodes - fixed.size)} DOF."
               + (f" Flexible tool: {len(c.tool.modes)} mode(s) at "
                  f"{', '.join(f'{t.frequency_hz:g}' for t in c.tool.modes)} Hz." if c.tool else ""))
    if refine:
        mesh_convergence(c)


REFINE_TOLERANCE = 0.02  # a kept mode moving by more than 2 % on refinement is not converged


def mesh_convergence(c) -> None:
    """`validate --refine`: the kept modes on the case's mesh against a twice finer one."""
    from thinwall_cli.part.build import build_mesh, kept_frequencies, refined_case

    finer = refined_case(c)
    m = finer.mesh
    fine_mesh, fine_fixed = build_mesh(finer)
    click.echo(f"mesh convergence: the {c.modes.keep} kept modes on {c.mesh.axial}x{c.mesh.circumferential}x"
               f"{c.mesh.radial} and on {m.axial}x{m.circumferential}x{m.radial} {m.element} "
               f"({3 * (fine_mesh.n_nodes - fine_fixed.size)} DOF) ...", err=True)
    f, fine = kept_frequencies(c), kept_frequencies(finer)
    change = f / fine - 1.0
    click.echo(f"{'mode':>6} {'f case (Hz)':>13} {'f refined (Hz)':>15} {'change':>9}")
    for j, (a, b, d) in enumerate(zip(f, fine, change), 1):
        click.echo(f"{j:>6} {a:>13.5g} {b:>15.5g} {100 * d:>8.2f}%")
    worst = int(np.argmax(np.abs(change)))
    if abs(change[worst]) > REFINE_TOLERANCE:
        warn([f"the mesh is not converged for the kept modes: mode {worst + 1} moves by {100 * change[worst]:+.1f} % "
               f"on refinement (more than {100 * REFINE_TOLERANCE:g} %); lobes and controllers follow these "
               "frequencies: refine mesh.axial / mesh.circumferential"
               + (" or use element: hex27" if c.mesh.element == "hex8" else "")])
    else:
        click.echo(f"converged to {100 * abs(change[worst]):.2f} % (within {100 * REFINE_TOLERANCE:g} %)")
