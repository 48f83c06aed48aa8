"""`thinwall export`: lobe tables and tuning sweeps as CSV; a result's part as a modal
or mesh file."""
from __future__ import annotations

from pathlib import Path

import click

from thinwall_cli.cli.common import (
    fail,
    input_errors,
)
from thinwall_cli.errors import InputError


@click.command()
@click.argument("result", type=click.Path(exists=True, dir_okay=False))
@click.option("--csv", "csv_dir", type=click.Path(file_okay=False),
              help="Directory for the CSV files (default: <result dir>/csv).")
@click.option("--modal", "modal_file", type=click.Path(dir_okay=False),
              help="Instead: write the part's modal model as a modal file (.npz, .h5, .csv) for "
                   "workpiece.source: modal.")
@click.option("--mesh", "mesh_file", type=click.Path(dir_okay=False),
              help="Instead: write the part's mesh (.msh, .vtu, ...; meshio) for workpiece.source: mesh.")
@input_errors
def export(result, csv_dir, modal_file, mesh_file):
    """Every lobe table (one row per speed) and tuning sweep (one row per value) as CSV,
    units in the header, for a spreadsheet; with --modal, the part's modes at the contacts
    as a modal file that another case reads (workpiece.source: modal).

    Examples: thinwall export results/fig_4_1/fig_4_1.h5 --csv results/fig_4_1/csv;
    thinwall export results/fig_4_1/fig_4_1.h5 --modal tube_modes.npz;
    thinwall export results/fig_4_1/fig_4_1.h5 --mesh tube.msh
    """
    from thinwall_cli.results.export import export_csv, export_mesh, export_modal

    for option, target, write in (("--modal", modal_file, export_modal), ("--mesh", mesh_file, export_mesh)):
        if not target:
            continue
        try:
            click.echo(f"wrote {write(result, target)}")
        except InputError:
            raise
        except (OSError, KeyError, ValueError) as exc:  # KeyError: meshio has no such cell type in that format
            fail(f"{option} {target}: expected {exc}" if isinstance(exc, ValueError)
                  else f"{option} {target}: expected a file of a format that can be written; found {exc}")
        return
    target = Path(csv_dir) if csv_dir else Path(result).parent / "csv"
    try:
        paths = export_csv(result, target)
    except OSError as exc:
        fail(f"--csv {target}: expected a directory that can be created and written; found {exc.strerror or exc}")
    if not paths:
        click.echo(f"{result}: no lobe tables or tuning sweeps to export", err=True)
    for p in paths:
        click.echo(f"wrote {p}")
