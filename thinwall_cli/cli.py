"""The `thinwall` command line: the only place that reads argv, prints and sets exit codes.

Exit codes: 0 success, 2 bad usage or bad input (nothing written), 1 unexpected failure.
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path

import click
import numpy as np

from .case import CaseError, LoadedCase, load_case

INPUT_ERROR = 2


def _fail(message: str) -> None:
    click.echo(f"error: {message}", err=True)
    sys.exit(INPUT_ERROR)


def input_errors(fn):
    """Turn `CaseError` into a message on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except CaseError as exc:
            _fail(str(exc))

    return wrapper


def _tube_case(path) -> LoadedCase:
    """Load a case that must describe a tube (modes, calibrate)."""
    loaded = load_case(path)
    if not loaded.case.has_tube:
        _fail(f"{path}: tube: expected tube, material and damping sections; found a "
              f"{'1-DOF' if loaded.case.sdof else 'tuning'} case")
    return loaded


def _result_path(loaded: LoadedCase, out: str | None) -> Path:
    out_dir = Path(out) if out else Path("results") / loaded.name
    return out_dir / f"{loaded.name}.h5"


def _warn(messages) -> None:
    for m in messages:
        if m:
            click.echo(f"warning: {m}", err=True)


def _write_plots(result_file: Path, out_dir: Path | None = None) -> list[Path]:
    from .plots import figures_for
    from .store import read_result

    result = read_result(result_file)
    out_dir = out_dir or result_file.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures_for(result).items():
        target = out_dir / f"{result_file.stem}_{name}.png"
        tmp = target.with_name(f".{target.name}.tmp.png")
        fig.savefig(tmp, dpi=130)
        tmp.replace(target)
        written.append(target)
    return written


CASE = click.argument("case", type=click.Path(exists=True, dir_okay=False))
PLOTS = click.option("--plots/--no-plots", default=True, show_default=True, help="Also write the PNG figures.")
OUT = click.option("--out", type=click.Path(file_okay=False),
                   help="Output directory (default: results/<case name>).")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="thinwall")
def main():
    """thinwall: chatter stability and active control for machining thin-walled parts.

    Each command reads one YAML case file and writes an HDF5 result file (plus PNG plots)
    under results/<case name>/. See README.md for the case-file reference.
    """


@main.command()
@CASE
@input_errors
def validate(case):
    """Check a case file without running anything.

    Example: thinwall validate configs/table_3_2.yaml
    """
    from .fem.mesh import coarseness_warnings
    from .workpiece import build_mesh

    loaded = load_case(case)
    c = loaded.case
    if not c.has_tube:
        if c.sdof is not None:
            click.echo(f"{case}: valid. 1-DOF case: m = {c.sdof.mass:g} kg, k = {c.sdof.stiffness:g} N/m, "
                       f"zeta = {c.sdof.damping_ratio:g}.")
        else:
            t = c.tune
            click.echo(f"{case}: valid. Tuning case: {t.model.domain} model with {len(t.model.A)} states, "
                       f"{len(t.sweeps)} regulator and {len(t.estimator_sweeps)} estimator sweeps.")
        return
    mesh, fixed = build_mesh(c)
    _warn(coarseness_warnings(mesh))
    click.echo(f"{case}: valid. Tube L = {c.tube.length:g} m, mesh {c.mesh.axial}x"
               f"{c.mesh.circumferential}x{c.mesh.radial} {c.mesh.element}, "
               f"{mesh.n_nodes} nodes ({fixed.size} clamped), "
               f"{3 * (mesh.n_nodes - fixed.size)} DOF.")


@main.command()
@CASE
@OUT
@PLOTS
@input_errors
def modes(case, out, plots):
    """FEM modal model of the tube: mesh, mass-normalised modes, shape functions, checks.

    Writes /mesh, /modes, /contacts and /checks to results/<name>/<name>.h5 and the figures
    fig 3.3 (mode shapes), table 3.2 (eigenvalues) and table 3.3 (static check).

    Example: thinwall modes configs/table_3_2.yaml --out results/table_3_2
    """
    from .records import modes_tree
    from .store import write_result
    from .workpiece import build_workpiece

    loaded = _tube_case(case)
    work = build_workpiece(loaded.case)
    _warn(work.warnings)
    path = write_result(_result_path(loaded, out), modes_tree(work, loaded.case),
                        loaded.text, str(loaded.path))
    _print_modes_summary(path)
    click.echo(f"wrote {path}")
    if plots:
        for p in _write_plots(path):
            click.echo(f"wrote {p}")


def _print_modes_summary(path: Path) -> None:
    from .store import read_result

    res = read_result(path)
    modes_, checks = res["modes"], res["checks"]
    ev = checks.get("eigenvalues")
    click.echo(f"{'mode':>4} {'omega^2':>12} {'f (Hz)':>9}" + (f" {'target':>12} {'error':>8}" if ev else ""))
    for i, w2 in enumerate(modes_["omega2"]):
        line = f"{i + 1:>4} {w2:12.6g} {modes_['frequency_hz'][i]:9.3f}"
        if ev is not None and i < len(ev["target_omega2"]):
            line += f" {ev['target_omega2'][i]:12.6g} {100 * ev['relative_error'][i]:7.2f}%"
        click.echo(line)
    orth = checks["orthonormality"]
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


@main.command()
@CASE
@OUT
@input_errors
def calibrate(case, out):
    """Fit the tube length (and optionally E) to the case's target eigenvalues.

    Uses calibration.target_omega2 and calibration.fit; writes /calibration to the case's
    result file and prints the residual per mode.

    Example: thinwall calibrate configs/table_3_2.yaml
    """
    from .records import calibration_tree
    from .store import write_result
    from .workpiece import calibrate_case

    loaded = _tube_case(case)
    if loaded.case.calibration is None:
        _fail(f"{case}: calibration: expected a calibration section with target_omega2; found none")
    result = calibrate_case(loaded.case)
    E = result.modulus_scale * loaded.case.material.youngs_modulus
    click.echo(f"fitted length = {result.length:.6g} m"
               + (f", Young's modulus = {E:.6g} Pa" if "youngs_modulus" in loaded.case.calibration.fit else ""))
    click.echo(f"{'mode':>4} {'target':>12} {'fitted':>12} {'error':>8}")
    for i, (t, w) in enumerate(zip(result.target_omega2, result.omega2)):
        click.echo(f"{i + 1:>4} {t:12.6g} {w:12.6g} {100 * (w / t - 1):7.2f}%")
    click.echo(f"rms log error = {result.rms_log_error:.4f}")
    path = write_result(_result_path(loaded, out), calibration_tree(result, loaded.case),
                        loaded.text, str(loaded.path))
    click.echo(f"wrote {path}")


class _Progress:
    """Per-variant progress on stderr: a rewritten line with rate and ETA on a terminal;
    off a terminal (make, a pipe) a line every ``every`` seconds and the final one."""

    def __init__(self, quiet: bool, every: float = 5.0):
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self.start = {}
        self.every = every
        self.last = {}

    def __call__(self, variant: str, done: int, total: int) -> None:
        if self.quiet:
            return
        import time

        now = time.monotonic()
        t0, first = self.start.setdefault(variant, (now, done))
        elapsed = now - t0
        line = f"lobes {variant}: {done}/{total} speeds, {elapsed:.1f} s"
        if done > first and done < total:
            rate = (done - first) / elapsed
            line += f", {rate:.2f} speeds/s, ETA {(total - done) / rate:.0f} s"
        if self.tty:
            click.echo("\r" + line + "   ", err=True, nl=done == total)
        elif done == total or now - self.last.get(variant, t0) >= self.every:
            self.last[variant] = now
            click.echo(line, err=True)


def _lobes(loaded: LoadedCase, out, jobs, backend, scheduler, resume, quiet) -> Path:
    from .runner import run_lobes

    if loaded.case.lobes is None:
        _fail(f"{loaded.path}: lobes: expected a lobes section (speed grid, variants); found none")
    path = _result_path(loaded, out)
    tables = run_lobes(loaded, path, jobs, backend, scheduler, resume, _Progress(quiet),
                       warn=lambda m: _warn([m]))
    for variant, t in tables.items():
        k = t["kappa_crit"]
        i = int(np.argmin(k))
        low = f"lowest {k[i]:.4g} N/m at {t['speed_rpm'][i]:.0f} rpm" if np.isfinite(k[i]) else "no boundary in range"
        zeros = int(np.sum(t["status"] == 1))
        uncertified = int(np.sum(~np.asarray(t["certified"], dtype=bool)))
        click.echo(f"{variant} ({t['@attrs']['method']}): {len(k)} speeds, {low}"
                   + (f", unstable at kappa = 0 at {zeros} speeds" if zeros else "")
                   + (f", NOT certified at {uncertified} speeds" if uncertified else ""))
    return path


JOBS = click.option("--jobs", "-j", type=click.IntRange(min=1), default=1, show_default=True,
                    help="Worker processes (one speed per task, BLAS pinned to one thread).")
BACKEND = click.option("--backend", type=click.Choice(["loky", "dask"]), default="loky", show_default=True,
                       help="joblib backend: loky (local processes) or dask (dask.distributed).")
SCHEDULER = click.option("--scheduler", default=None, metavar="ADDR",
                         help="dask scheduler address (tcp://host:8786); default: a LocalCluster of --jobs workers.")
RESUME = click.option("--resume/--no-resume", default=True, show_default=True,
                      help="Reuse speeds already in the result file (same case text and speed grid).")
QUIET = click.option("--quiet", "-q", is_flag=True, help="No progress on stderr.")


def sweep_options(fn):
    """CASE, --out and the sweep options shared by `lobes` and `run`."""
    for option in reversed((CASE, OUT, JOBS, BACKEND, SCHEDULER, RESUME, QUIET)):
        fn = option(fn)
    return fn


@main.command()
@sweep_options
@PLOTS
@input_errors
def lobes(case, out, jobs, backend, scheduler, resume, quiet, plots):
    """Stability lobes: critical cutting stiffness against spindle speed, per variant.

    For a tube case: the variants (no_arm, passive_arm) x methods (exact: Floquet, the
    default; sdm: ch. 2 discretization; isolated: ch. 5) of the lobes section, each by the
    certified search: every crossing up to kappa.max with its direction, the lowest as
    kappa_crit, the chatter frequency there. For a 1-DOF case (sdof section): the closed-form,
    Nyquist and exact lobes and the semi-discretized ones for every k in sdof.steps. Finished
    speeds are flushed to the result file as they complete; rerunning resumes.

    Example: thinwall lobes configs/fig_4_1.yaml --jobs 2
    """
    loaded = load_case(case)
    path = _lobes(loaded, out, jobs, backend, scheduler, resume, quiet)
    click.echo(f"wrote {path}")
    if plots:
        for p in _write_plots(path):
            click.echo(f"wrote {p}")


@main.command()
@sweep_options
@input_errors
def run(case, out, jobs, backend, scheduler, resume, quiet):
    """Every stage the case asks for: modes (tube cases), calibration, lobes, then the figures.

    Example: thinwall run configs/fig_5_6.yaml
    """
    from .records import calibration_tree, modes_tree
    from .store import write_result
    from .workpiece import build_workpiece, calibrate_case

    loaded = load_case(case)
    c = loaded.case
    path = _result_path(loaded, out)
    if not c.has_tube and c.lobes is None and c.tune is None:
        _fail(f"{case}: lobes: expected a lobes or tune section; found none")
    if c.has_tube:
        work = build_workpiece(c)
        _warn(work.warnings)
        write_result(path, modes_tree(work, c), loaded.text, str(loaded.path))
        click.echo(f"modes: {work.modes.n_modes} computed, {work.keep} kept")
        if c.calibration is not None:
            result = calibrate_case(c)
            write_result(path, calibration_tree(result, c), loaded.text, str(loaded.path))
            click.echo(f"calibration: length {result.length:.6g} m, rms log error {result.rms_log_error:.4f}")
    if c.lobes is not None:
        _lobes(loaded, out, jobs, backend, scheduler, resume, quiet)
    if c.tune is not None:
        from .tuning_stage import tune_tree

        write_result(path, tune_tree(c.tune), loaded.text, str(loaded.path))
        click.echo("tune: gains, sweeps and metrics written")
    click.echo(f"wrote {path}")
    for p in _write_plots(path):
        click.echo(f"wrote {p}")


@main.command()
@CASE
@OUT
@PLOTS
@input_errors
def tune(case, out, plots):
    """Output-derivative LQR and Kalman tuning (ch. 6, 7) for the model in the case's tune section.

    Designs the base regulator, runs every sweep (step responses with overshoot, rise time,
    settling time and ripple) and every estimator sweep (estimation-error impulse responses),
    and writes /tune to the result file.

    Example: thinwall tune configs/fig_7_3.yaml
    """
    from .store import write_result
    from .tuning_stage import tune_tree

    loaded = load_case(case)
    if loaded.case.tune is None:
        _fail(f"{case}: tune: expected a tune section (model, weights); found none")
    tree = tune_tree(loaded.case.tune)
    path = write_result(_result_path(loaded, out), tree, loaded.text, str(loaded.path))
    for key, group in tree.items():
        if "/sweeps/" in key or "/estimator_sweeps/" in key:
            metrics = [m for m in ("overshoot", "rise_time", "settling_time", "ripple", "peak", "max_slope") if m in group]
            click.echo(f"{key.rsplit('/', 1)[1]} ({group['@attrs']['parameter']}):")
            click.echo("  " + f"{'value':>10} " + " ".join(f"{m:>13}" for m in metrics))
            for i, v in enumerate(group["values"]):
                click.echo("  " + f"{v:10.3g} " + " ".join(f"{group[m][i]:13.4g}" for m in metrics))
    click.echo(f"wrote {path}")
    if plots:
        for p in _write_plots(path):
            click.echo(f"wrote {p}")


@main.command()
@click.argument("result", type=click.Path(exists=True, dir_okay=False))
@click.option("--out", type=click.Path(file_okay=False), help="Directory for the PNGs (default: beside the result).")
def plot(result, out):
    """Re-draw every figure a result file has data for (reads HDF5, never recomputes).

    Example: thinwall plot results/table_3_2/table_3_2.h5
    """
    import h5py

    try:
        paths = _write_plots(Path(result), Path(out) if out else None)
    except (OSError, KeyError) as exc:
        if isinstance(exc, OSError) and not h5py.is_hdf5(result):
            _fail(f"{result}: expected a thinwall HDF5 result file; found something else")
        raise
    if not paths:
        click.echo(f"{result}: nothing to plot", err=True)
    for p in paths:
        click.echo(f"wrote {p}")
