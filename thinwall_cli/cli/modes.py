"""`thinwall modes`, `identify` and `calibrate`: the part's modes and checks, a tap test's
identification, the tube's calibration; their printed tables."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from thinwall_cli.case import LoadedCase
from thinwall_cli.cli.common import (
    CASE,
    OUT,
    PLOTS,
    Stage,
    fail,
    input_errors,
    run_stages,
    tube_case,
    warn,
)
from thinwall_cli.part.files import load_case


def stage_modes(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.part.build import build_workpiece
    from thinwall_cli.results.layout import modes_tree
    from thinwall_cli.results.store import write_result

    work = build_workpiece(loaded.case, warn=lambda m: warn([m]))
    warn(work.warnings)
    tree = modes_tree(work, loaded.case)
    write_result(path, tree, loaded.text, str(loaded.path))
    print_modes_summary(tree)


def print_identification(g: dict) -> None:
    """The identified modes (frequency, damping, multiplicity of the pole, modal mass at the
    first reference) and the fit per FRF."""
    click.echo(f"identified from {Path(g['@attrs']['file']).name}: {len(g['frequency_hz'])} modes "
               f"({len(g['multiplicity'])} poles, multiplicities {', '.join(str(m) for m in g['multiplicity'] if m)})")
    click.echo(f"{'mode':>4} {'f (Hz)':>10} {'zeta':>8} {'modal mass (kg)':>16}")
    for i, (f, z, m) in enumerate(zip(g["frequency_hz"], g["damping_ratio"], g["modal_mass"]), 1):
        click.echo(f"{i:>4} {f:10.4f} {z:8.5f} {m:16.5g}")
    lines = g["band_frequency_hz"]  # beyond 1.5 times the band's edges an outside pole is a residual term, not a mode
    outside = [f for f in g.get("outside_frequency_hz", ()) if lines.min() / 1.5 <= f <= 1.5 * lines.max()]
    if outside:
        click.echo("poles the fit needed outside the band: " + ", ".join(f"{f:.4g}" for f in outside)
                   + " Hz (modes beyond it that show in its FRFs; not in the model: widen workpiece.band to keep them)")
    err = g["fit_error"]
    worst = np.argsort(err)[::-1][:5]
    click.echo(f"fit: relative rms misfit per FRF (all {len(err)} in /identification/fit_error): median "
               f"{100 * np.median(err):.2f} %; largest: " + ", ".join(
                   f"{'arm' if g['frf_face'][k] else 'tool'} {g['frf_position'][k]} / tool {g['frf_reference'][k]} "
                   f"{100 * err[k]:.2f} %" for k in worst))


def print_modes_summary(res: dict) -> None:
    modes_, checks = res["modes"], res["checks"]
    if "identification" in res:
        print_identification(res["identification"])
    ev = checks.get("eigenvalues")
    click.echo(f"{'mode':>4} {'omega^2':>12} {'f (Hz)':>9}" + (f" {'target':>12} {'error':>8}" if ev else ""))
    for i, w2 in enumerate(modes_["omega2"]):
        line = f"{i + 1:>4} {w2:12.6g} {modes_['frequency_hz'][i]:9.3f}"
        if ev is not None and i < len(ev["target_omega2"]):
            line += f" {ev['target_omega2'][i]:12.6g} {100 * ev['relative_error'][i]:7.2f}%"
        click.echo(line)
    orth = checks.get("orthonormality")
    if orth is None:
        return
    click.echo(f"max |phi'M phi - 1| = {np.abs(orth['mass_diagonal_error']).max():.2e}, "
               f"max |phi'K phi / w2 - 1| = {np.abs(orth['stiffness_diagonal_error']).max():.2e}")
    st = checks.get("static")
    if st is not None:
        m = st["@attrs"]["modes_in_sum"]
        head = f"{'elem':>4} {'FEM y (mm)':>12} {f'{m}-mode y':>12} {'rel err':>9}"
        has_ref = "fem_y_reference" in st
        if has_ref:
            head += f" {'paper FEM':>12} {'paper modal':>12}"
        click.echo(f"static radial {st['@attrs']['force']:g} N at position {st['@attrs']['position']}:")
        click.echo(head)
        for i in range(len(st["fem_y"])):
            line = (f"{i + 1:>4} {1e3 * st['fem_y'][i]:12.6f} {1e3 * st['modal_y'][i]:12.6f} "
                    f"{st['relative_error'][i]:9.4f}")
            if has_ref:
                line += f" {1e3 * st['fem_y_reference'][i]:12.6f}"
                if "modal_y_reference" in st:
                    line += f" {1e3 * st['modal_y_reference'][i]:12.6f}"
            click.echo(line)


def stage_calibration(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.part.build import calibrate_case
    from thinwall_cli.results.layout import calibration_tree
    from thinwall_cli.results.store import write_result

    result = calibrate_case(loaded.case)
    E = result.modulus_scale * loaded.case.material.youngs_modulus
    click.echo(f"fitted length = {result.length:.6g} m"
               + (f", Young's modulus = {E:.6g} Pa" if "youngs_modulus" in loaded.case.calibration.fit else ""))
    click.echo(f"{'mode':>4} {'target':>12} {'fitted':>12} {'error':>8}")
    for i, (t, w) in enumerate(zip(result.target_omega2, result.omega2)):
        click.echo(f"{i + 1:>4} {t:12.6g} {w:12.6g} {100 * (w / t - 1):7.2f}%")
    click.echo(f"rms log error = {result.rms_log_error:.4f}")
    write_result(path, calibration_tree(result, loaded.case), loaded.text, str(loaded.path))


MODES = Stage("modes", lambda c: c.has_part, stage_modes, "tube, material and damping sections")


CALIBRATION = Stage("calibration", lambda c: c.generated and c.calibration is not None, stage_calibration,
                    "a calibration section with target_omega2")


@click.command()
@CASE
@OUT
@PLOTS
@input_errors
def modes(case, out, plots):
    """FEM modal model of the tube: mesh, mass-normalised modes, shape functions, checks.

    Writes /mesh, /modes, /contacts and /checks to results/<name>/<name>.h5 and the figures
    fig 3.3 (mode shapes), table 3.2 (eigenvalues), table 3.3 (static check) and the tool
    receptance. For an imported mesh the same without the tube's figures; for a modal file
    or measured FRFs /modes, /contacts, /checks/frf (and /identification).

    Example: thinwall modes configs/paper/table_3_2.yaml --out results/table_3_2
    """
    run_stages(tube_case(case), [MODES], out, plots)


@click.command()
@CASE
@OUT
@PLOTS
@input_errors
def identify(case, out, plots):
    """Identify a measured part's modes from its FRFs (workpiece.source: frf): LSCF poles
    (sdypy-EMA), refined by least squares over every FRF, mass-normalised shapes at the tool
    and arm positions; prints the modes (f, zeta, modal mass) and the fit per FRF.

    Writes /modes, /contacts, /checks/frf and /identification, and the figures: the
    stabilisation chart, measured against fitted FRFs, the tool receptance.

    Example: thinwall identify configs/examples/tap_test.yaml
    """
    loaded = load_case(case)
    if loaded.case.workpiece.source != "frf":
        fail(f"{case}: workpiece.source: expected frf (measured FRFs to identify); found {loaded.case.workpiece.source}")
    run_stages(loaded, [MODES], out, plots)


@click.command()
@CASE
@OUT
@input_errors
def calibrate(case, out):
    """Fit the tube length (and optionally E) to the case's target eigenvalues.

    Uses calibration.target_omega2 and calibration.fit; writes /calibration to the case's
    result file and prints the residual per mode.

    Example: thinwall calibrate configs/paper/table_3_2.yaml
    """
    loaded = tube_case(case)
    run_stages(loaded, [CALIBRATION], out, False)
