"""The `thinwall` command line: the only place that reads argv, prints and sets exit codes.

Exit codes: 0 success, 2 bad usage or bad input (nothing written), 1 unexpected failure.
"""
from __future__ import annotations

import contextlib
import functools
import os
import signal
import sys
import tempfile
from dataclasses import dataclass
from typing import Callable
from pathlib import Path

import click
import numpy as np

from thinwall_cli.case import CaseError, LoadedCase, load_case
from thinwall_cli.results.store import ResultFileError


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
        except (CaseError, ResultFileError) as exc:
            _fail(str(exc))

    return wrapper


def _tube_case(path) -> LoadedCase:
    """Load a case that must describe a part: a tube or a workpiece source (modes, calibrate)."""
    loaded = load_case(path)
    if not loaded.case.has_part:
        _fail(f"{path}: tube: expected tube, material and damping sections (or a workpiece source); found a "
              f"{'1-DOF' if loaded.case.sdof else 'tuning'} case")
    return loaded


def _result_path(loaded: LoadedCase, out: str | None) -> Path:
    out_dir = Path(out) if out else Path("results") / loaded.name
    return out_dir / f"{loaded.name}.h5"


@contextlib.contextmanager
def _writing(loaded: LoadedCase, out: str | None):
    """The result path, checked before any computation (its directory can be created and
    written, the result is not a directory) and locked against a second writer."""
    from thinwall_cli.results.store import ResultLocked, check_result, result_lock

    path = _result_path(loaded, out)
    where = f"--out {out}" if out else f"output directory {path.parent}"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test.", dir=path.parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        _fail(f"{where}: expected a directory that can be created and written; found {exc.strerror or exc}")
    if path.exists() and not path.is_file():
        _fail(f"{path}: expected a result file; found a directory")
    if path.exists():  # this run adds to it: it must be ours and readable
        try:
            check_result(path, hint="move it away to start a new one (nothing was computed)")
        except ResultFileError as exc:
            _fail(str(exc))
    try:
        with result_lock(path):
            yield path
    except ResultLocked as exc:
        _fail(str(exc))


class Interrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP while a command computes (joblib treats it as a
    KeyboardInterrupt: the workers are stopped)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum
        self.name = signal.Signals(signum).name


@contextlib.contextmanager
def _stoppable():
    """SIGINT, SIGTERM and SIGHUP raise `Interrupted` in the main thread (once: a second
    signal during the clean-up, which flushes and releases the lock, is ignored), also where
    a shell started us with SIGINT ignored (a background job): a stop must be clean."""
    raised = []

    def handler(signum, frame):
        if not raised:
            raised.append(signum)
            raise Interrupted(signum)

    names = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    before = {s: signal.signal(s, handler) for s in names}
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)


def _warn(messages) -> None:
    for m in messages:
        if m:
            click.echo(f"warning: {m}", err=True)


def _write_plots(result_file: Path, out_dir: Path | None = None) -> list[Path]:
    from thinwall_cli.plots import figures_for
    from thinwall_cli.results.store import read_result

    result = read_result(result_file)
    figs = figures_for(result)
    out_dir = out_dir or result_file.parent
    if figs:
        out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figs.items():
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
@click.option("--refine", is_flag=True,
              help="Also compare the kept modes with a mesh twice as fine axially and circumferentially "
                   "(and through the wall for hex8); computes modes.")
@input_errors
def validate(case, refine):
    """Check a case file without running anything (with --refine: also whether the mesh is
    converged for the modes the case keeps).

    Example: thinwall validate configs/paper/table_3_2.yaml --refine
    """
    from thinwall_cli.part.fem.mesh import coarseness_warnings, size_warnings
    from thinwall_cli.part.build import build_mesh

    loaded = load_case(case)
    c = loaded.case
    if c.workpiece.source == "mesh":
        from thinwall_cli.part.build import mesh_part
        from thinwall_cli.part.mesh_file import aspect_warnings

        mesh, fixed, hits = mesh_part(c)
        _warn(aspect_warnings(mesh))
        z0, z1 = mesh.axial_extent
        r_tool, r_arm = (np.hypot(*np.array([h[k][2][:2] for h in hits]).T) for k in (1, 2))
        click.echo(f"{case}: valid. Mesh {Path(mesh.file).name}: {mesh.skfem_mesh.t.shape[1]} {mesh.element} elements, "
                   f"{mesh.n_nodes} nodes ({fixed.size} clamped), {3 * (mesh.n_nodes - fixed.size)} DOF, axial extent "
                   f"{z0:g} to {z1:g} m; {len(hits)} contact positions, tool at radius {r_tool.min():.4g}-"
                   f"{r_tool.max():.4g} m, arm at {r_arm.min():.4g}-{r_arm.max():.4g} m."
                   + (f" Flexible tool: {len(c.tool.modes)} mode(s)." if c.tool else ""))
        if refine:
            _warn(["--refine: an imported mesh is refined in the mesher that made it; compare the modes of two "
                   "meshes with `thinwall modes`"])
        return
    if c.has_part and not c.generated:
        from thinwall_cli.part.build import build_workpiece

        part = build_workpiece(c).part
        f = part.omega / (2 * np.pi)
        click.echo(f"{case}: valid. {part.source}: {part.n_modes} modes ({f[0]:.5g}-{f[-1]:.5g} Hz, "
                   f"{c.modes.keep} kept), {part.positions} contact positions, "
                   f"{'tool and arm' if part.arm is not None else 'tool only (no arm)'}."
                   + (f" Flexible tool: {len(c.tool.modes)} mode(s)." if c.tool else ""))
        if refine:
            _warn([f"--refine: a part from a {c.workpiece.source} file has no mesh of ours to refine; check its "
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
    mesh, fixed = build_mesh(c)
    _warn(size_warnings(mesh) + coarseness_warnings(mesh))
    click.echo(f"{case}: valid. Tube L = {c.tube.length:g} m, mesh {c.mesh.axial}x"
               f"{c.mesh.circumferential}x{c.mesh.radial} {c.mesh.element}, "
               f"{mesh.n_nodes} nodes ({fixed.size} clamped), "
               f"{3 * (mesh.n_nodes - fixed.size)} DOF."
               + (f" Flexible tool: {len(c.tool.modes)} mode(s) at "
                  f"{', '.join(f'{t.frequency_hz:g}' for t in c.tool.modes)} Hz." if c.tool else ""))
    if refine:
        _mesh_convergence(c)


REFINE_TOLERANCE = 0.02  # a kept mode moving by more than 2 % on refinement is not converged


def _mesh_convergence(c) -> None:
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
        _warn([f"the mesh is not converged for the kept modes: mode {worst + 1} moves by {100 * change[worst]:+.1f} % "
               f"on refinement (more than {100 * REFINE_TOLERANCE:g} %); lobes and controllers follow these "
               "frequencies: refine mesh.axial / mesh.circumferential"
               + (" or use element: hex27" if c.mesh.element == "hex8" else "")])
    else:
        click.echo(f"converged to {100 * abs(change[worst]):.2f} % (within {100 * REFINE_TOLERANCE:g} %)")


# --- stages: each computes, writes its groups and prints a summary from what it computed ---

@dataclass(frozen=True)
class Stage:
    """One stage of a case: ``applies`` to the case, ``run(loaded, path, options)``."""

    name: str
    applies: Callable
    run: Callable


def _stage_modes(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.results.layout import modes_tree
    from thinwall_cli.results.store import write_result
    from thinwall_cli.part.build import build_workpiece

    work = build_workpiece(loaded.case, warn=lambda m: _warn([m]))
    _warn(work.warnings)
    tree = modes_tree(work, loaded.case)
    write_result(path, tree, loaded.text, str(loaded.path))
    _print_modes_summary(tree)


def _print_identification(g: dict) -> None:
    """The identified modes (frequency, damping, multiplicity of the pole, modal mass at the
    first reference) and the fit per FRF."""
    click.echo(f"identified from {Path(g['@attrs']['file']).name}: {len(g['frequency_hz'])} modes "
               f"({len(g['multiplicity'])} poles, multiplicities {', '.join(str(m) for m in g['multiplicity'] if m)})")
    click.echo(f"{'mode':>4} {'f (Hz)':>10} {'zeta':>8} {'modal mass (kg)':>16}")
    for i, (f, z, m) in enumerate(zip(g["frequency_hz"], g["damping_ratio"], g["modal_mass"]), 1):
        click.echo(f"{i:>4} {f:10.4f} {z:8.5f} {m:16.5g}")
    err = g["fit_error"]
    worst = np.argsort(err)[::-1][:5]
    click.echo(f"fit: relative rms misfit per FRF (all {len(err)} in /identification/fit_error): median "
               f"{100 * np.median(err):.2f} %; largest: " + ", ".join(
                   f"{'arm' if g['frf_face'][k] else 'tool'} {g['frf_position'][k]} / tool {g['frf_reference'][k]} "
                   f"{100 * err[k]:.2f} %" for k in worst))


def _print_modes_summary(res: dict) -> None:
    modes_, checks = res["modes"], res["checks"]
    if "identification" in res:
        _print_identification(res["identification"])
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


def _stage_calibration(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.results.layout import calibration_tree
    from thinwall_cli.results.store import write_result
    from thinwall_cli.part.build import calibrate_case

    result = calibrate_case(loaded.case)
    E = result.modulus_scale * loaded.case.material.youngs_modulus
    click.echo(f"fitted length = {result.length:.6g} m"
               + (f", Young's modulus = {E:.6g} Pa" if "youngs_modulus" in loaded.case.calibration.fit else ""))
    click.echo(f"{'mode':>4} {'target':>12} {'fitted':>12} {'error':>8}")
    for i, (t, w) in enumerate(zip(result.target_omega2, result.omega2)):
        click.echo(f"{i + 1:>4} {t:12.6g} {w:12.6g} {100 * (w / t - 1):7.2f}%")
    click.echo(f"rms log error = {result.rms_log_error:.4f}")
    write_result(path, calibration_tree(result, loaded.case), loaded.text, str(loaded.path))


class _Progress:
    """Progress on stderr: a rewritten line with rate and ETA on a terminal; off a terminal
    (make, a pipe) a line every ``every`` seconds and the final one. ``note`` prints a
    one-off message (resume, work estimate) the same way."""

    def __init__(self, quiet: bool, every: float = 5.0, stage: str = "lobes"):
        self.quiet = quiet
        self.stage = stage
        self.tty = sys.stderr.isatty()
        self.start = {}
        self.every = every
        self.last = {}
        self.line = {}

    def note(self, message: str) -> None:
        if not self.quiet:
            click.echo(message, err=True)

    def __call__(self, variant: str, done: int, total: int) -> None:
        if self.quiet:
            return
        import time

        now = time.monotonic()
        t0, first = self.start.setdefault(variant, (now, done))
        elapsed = now - t0
        unit = "intervals" if variant.endswith(" trace") else "speeds"
        line = f"{self.stage} {variant}: {done}/{total} {unit}, {elapsed:.1f} s"
        if done > first and done < total:
            rate = (done - first) / elapsed
            line += f", {rate:.2f} {unit}/s, ETA {(total - done) / rate:.0f} s"
        self.line[variant] = line
        if self.tty:
            click.echo("\r" + line + "   ", err=True, nl=done == total)
        elif done == total or now - self.last.get(variant, t0) >= self.every:
            self.last[variant] = now
            click.echo(line, err=True)

    def busy(self, variant: str, items) -> None:
        """Every few seconds from the sweep's heartbeat: what the workers are doing now,
        after the last count line (the rewritten line on a terminal, a new line off one;
        nothing when a count line was printed within ``every`` seconds)."""
        import time

        items = [it for it in items if it[1] >= 2.0]  # only the speeds that take long
        if self.quiet or not items:
            return
        now = time.monotonic()
        if not self.tty and now - self.last.get(variant, 0.0) < self.every:
            return
        self.last[variant] = now
        shown = "; ".join(f"{label} for {seconds:.0f} s: {text}" for label, seconds, text in items[:2])
        more = f" (+{len(items) - 2} more)" if len(items) > 2 else ""
        line = f"{self.line.get(variant, f'{self.stage} {variant}')}; in flight: {shown}{more}"
        click.echo(("\r" + line[:200] + "   ") if self.tty else line, err=True, nl=not self.tty)


def _stage_lobes(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.studies.lobes import run_lobes

    progress = _Progress(options["quiet"])
    tables = run_lobes(loaded, path, options["jobs"], options["backend"], options["scheduler"],
                       options["resume"], progress, warn=lambda m: _warn([m]), note=progress.note, busy=progress.busy)
    kappa_max = loaded.case.lobes.kappa.max
    for variant, t in tables.items():
        for line in lobe_summary(variant, t, kappa_max):
            click.echo(line)
    from thinwall_cli.part.build import band_warnings

    _warn(band_warnings(loaded.case, tables))


def _count(n: int, one: str, many: str) -> str:
    return f"{n} {one if n == 1 else many}"


def lobe_summary(variant: str, t: dict, kappa_max: float, best: int = 5) -> list[str]:
    """What a user reads off a lobe table: the absolute limit (lowest κ_crit, with b_lim and
    the chatter frequency there), the best speeds (the highest lobe peaks), the counts of
    speeds unstable at κ = 0 or not certified, and a hint when nothing was found."""
    from thinwall_cli.plots.lobes import known
    from thinwall_cli.studies.lobes import lobe_highlights

    rpm, done, ok = t["speed_rpm"], np.asarray(t["status"]) >= 0, known(t)
    k = np.where(ok, np.asarray(t["kappa_crit"], dtype=float), np.nan)  # only what was computed and certified
    has_b = "b_lim_mm" in t
    zeros = int(np.sum(ok & (t["status"] == 1)))
    uncertified = int(np.sum(done & ~ok))
    flags = ((f", unstable at kappa = 0 at {zeros} speeds" if zeros else "")
             + (f", NOT certified at {uncertified} speeds (left out)" if uncertified else ""))
    head = f"{variant} ({t['@attrs']['method']}): {len(k)} speeds"
    if not done.all():
        head = (f"{variant} ({t['@attrs']['method']}): INCOMPLETE, over {int(done.sum())} of {len(k)} speeds "
                "(the rest not computed: rerun the command to resume)")
    finite = np.isfinite(k)
    if not finite.any():
        if not ok.any():
            return [f"{head}: no speed computed and certified{flags}"]
        return [f"{head}: stable up to kappa.max = {kappa_max:g} N/m at every {'certified ' if not ok.all() else ''}speed{flags}; "
                "raise lobes.kappa.max to find the boundary"]
    i, peaks = lobe_highlights(k, best)

    def value(j):
        text = f"{k[j]:.4g} N/m"
        if has_b:
            text += f" (b_lim {t['b_lim_mm'][j]:.3g} mm)"
        f = t["chatter_frequency_hz"][j]
        return text + (f", chatter {f:.1f} Hz" if np.isfinite(f) else "")

    lines = [f"{head}, absolute limit {value(i)} at {rpm[i]:.0f} rpm{flags}"]
    attrs = t["@attrs"]
    if "traced_absolute_limit_kappa" in attrs:  # the lobe curve between the grid speeds
        kt, rt = attrs["traced_absolute_limit_kappa"], attrs["traced_absolute_limit_rpm"]
        kc = attrs.get("specific_force")
        gaps = int(attrs.get("traced_gaps", 0))
        folds = len(t.get("folds", {}).get("kappa", ()))  # (none in a trace stored before folds)
        lines.append(f"  traced lobes: absolute limit {kt:.4g} N/m" + (f" (b_lim {1e3 * kt / kc:.3g} mm)" if kc else "")
                     + f" at {rt:.1f} rpm" + (f" (the grid's is {100 * (k[i] / kt - 1):.1f} % higher)" if k[i] > 0 and kt > 0 else "")
                     + "; "
                     f"{_count(len(t['minima']['kappa']), 'lobe minimum', 'lobe minima')}, "
                     f"{_count(len(t['cusps']['kappa']), 'cusp', 'cusps')}"
                     + (f", {_count(folds, 'fold', 'folds')} (an unstable island opens below the curve, which "
                        "jumps down there)" if folds else "")
                     + (f", {_count(gaps, 'span', 'spans')} not traced" if gaps else ""))

    def peak(j):
        return f"{rpm[j]:.0f} rpm: {k[j]:.4g} N/m" + (f" = {t['b_lim_mm'][j]:.3g} mm" if has_b else "")

    if peaks:
        lines.append("  best speeds (highest lobe peaks): " + "; ".join(peak(j) for j in peaks))
    stable = int(np.sum(ok & np.isinf(t["kappa_crit"])))
    if stable:
        lines.append(f"  stable to kappa.max = {kappa_max:g} N/m at {stable} speeds")
    return lines


def _stage_pbh(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.studies.machining import pbh_tree
    from thinwall_cli.results.store import write_result

    tree = pbh_tree(loaded.case, progress=_Progress(options.get("quiet", False), stage="pbh"))
    write_result(path, tree, loaded.text, str(loaded.path))
    t = tree["pbh/passive_arm"]
    st, a = t["status"], t["@attrs"]
    finite = t["margin"][np.isfinite(t["margin"])]
    click.echo(f"pbh passive_arm: {st.shape[0]} speeds x {st.shape[1]} kappa, k = {a['k']}: {int(np.sum(st == 0))} stable, "
               f"{int(np.sum(st == 1))} stabilisable, {int(np.sum(st == 2))} NOT stabilisable"
               + (f"; smallest PBH measure {finite.min():.2e} (tolerance {a['tolerance']:g})" if finite.size else ""))
    click.echo(f"  lifted model: {a['literal_states']} states literal (3.5), {a['reduced_states']} reduced, "
               f"{int(t['minimal_states'].min())}-{int(t['minimal_states'].max())} minimal "
               f"(frequency response within {t['response_error'].max():.1e}); inputs in {a['force_scale_N']:g} N, "
               f"outputs in {a['output_scale_m']:.3g} m")


def _limit(kappa: float) -> str:
    """An uncontrolled κ_crit as text."""
    if np.isnan(kappa):
        return "kappa_crit not certified"
    return "stable to the section's kappa.max" if np.isinf(kappa) else f"kappa_crit {kappa:.4g} N/m"


def _stage_limit(loaded: LoadedCase, path: Path, options: dict) -> None:
    """``design.target_kappa: max``: the controlled lobe diagram (machining.limit_tree)."""
    from thinwall_cli.studies.machining import limit_tree
    from thinwall_cli.results.store import write_result

    d = loaded.case.design
    m0 = d.published_substeps
    names = [f"r = {r:g}" + (f", m = {m}" if d.limit_substeps else "") for r, m in d.limit_curves]

    def report(rpm, done, total, res):
        def curve(name, c):
            if np.isnan(c["kappa"]):
                return f"{name}: no design tried is stable near kappa = 0"
            return (f"{name}: {c['kappa']:.4g} N/m ({c['kappa'] / res['free']:.2f}x, the LQG designed for "
                    f"{c['target']:.4g} N/m, {len(c['tried'])} designs tried)")

        click.echo(f"controlled limit {rpm:g} rpm ({done}/{total}): without control {_limit(res['free'])}; with "
                   f"the LQG switched on before the cut, stable from 0 on the plant (exact closed loop) up to "
                   + "; ".join(curve(name, c) for name, c in zip(names, res["curves"])), err=True)

    n = len(d.speeds) if d.speeds is not None else loaded.case.lobes.speed.count
    click.echo(f"design: the controlled limit (target_kappa: max) at {n} speeds, LQR control weight r = "
               + ", ".join(f"{r:g}" for r in [d.weights.r, *d.limit_r]) + f" (design model {m0} step(s) per pass)"
               + (f", and r = {d.weights.r:g} on design models of " + ", ".join(map(str, d.limit_substeps))
                  + " steps per pass" if d.limit_substeps else "") + f", bracket {100 * d.limit_rtol:g} %")
    from thinwall_cli.results.store import read_result

    stored = read_result(path) if options.get("resume", True) and path.exists() else None
    tree = limit_tree(loaded.case, progress=report, jobs=options.get("jobs", 1),
                      backend=options.get("backend", "loky"), scheduler=options.get("scheduler"), stored=stored,
                      flush=lambda t: write_result(path, t, loaded.text, str(loaded.path)),
                      note=lambda m: click.echo(m, err=True))
    write_result(path, tree, loaded.text, str(loaded.path))
    t = tree["lobes/controlled_limit"]
    free, rpm = t["uncontrolled_kappa_crit"], t["speed_rpm"]
    i0 = int(np.nanargmin(np.where(np.isfinite(free), free, np.nan)))
    click.echo(f"absolute limit without control: {free[i0]:.4g} N/m at {rpm[i0]:g} rpm")
    for j, name in enumerate(names):
        k = t["kappa_limit"][j]
        if np.isnan(k).all():
            click.echo(f"with control ({name}): no target holds at any speed")
            continue
        i1, g = int(np.nanargmin(k)), int(np.nanargmax(t["ratio"][j]))
        click.echo(f"with control ({name}): absolute limit {k[i1]:.4g} N/m at {rpm[i1]:g} rpm; control gains "
                   f"most at {rpm[g]:g} rpm ({t['ratio'][j][g]:.2f}x: {free[g]:.4g} -> {k[g]:.4g} N/m)")
    if len(names) > 1:
        e = t["envelope_kappa"]
        click.echo(f"envelope over {'; '.join(names)}: absolute limit {np.nanmin(e):.4g} N/m "
                   f"at {rpm[int(np.nanargmin(e))]:g} rpm")


def _stage_design(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.studies.machining import check_plant_warnings, design_tree
    from thinwall_cli.results.store import write_result
    from thinwall_cli.part.build import build_workpiece

    d = loaded.case.design
    if d.limit:
        return _stage_limit(loaded, path, options)

    def report(rpm, done, total, ranges, seconds, surface, resolved=None):
        if ranges is None:  # a speed starts: `seconds` is the uncontrolled limit
            click.echo(f"design {rpm:g} rpm ({done}/{total}): without control (passive arm, exact) "
                       f"{_limit(seconds)}; designing the LQG and its kappa ranges ...", err=True)
            return

        def show(r):
            if np.isnan(r.low):
                return "stable nowhere below the target"
            text = f"[{r.low:.4g}, {r.high:.4g}]"
            return text if r.stable_at_target else text + " (NOT stable at the target)"
        published = " as published (k = 18)" if d.design_substeps == "auto" else ""
        click.echo(f"design {rpm:g} rpm ({done}/{total}, designed in {seconds:.2f} s):{published} controlled, stable for kappa in "
                   + (f"{show(ranges['plant'])} on the plant (exact closed loop; with integral action "
                      f"{show(ranges['plant_integral'])}), " if "plant" in ranges else "")
                   + f"{show(ranges['converged'])} on the converged plant (m = {d.check_substeps}), "
                   f"{show(ranges['modes'])} on the {d.check_modes or loaded.case.modes.compute}-mode plant, "
                   f"{show(ranges['design'])} on the design model"
                   + (f" ({d.published_substeps} steps per pass)" if d.published_substeps > 1 else "") + " N/m")
        if resolved is not None:
            a = resolved["@attrs"]
            why = (f"its design model and the plant agree to {100 * a['disagreement']:.2g} %" if a["agreed"] else
                   f"WARNING: no m of 1, 2, 4, 8 agrees to {100 * a['tolerance']:g} %; the closest, "
                   f"{100 * a['disagreement']:.2g} %")
            click.echo(f"  resolved design (design model {a['design_substeps']} steps per pass; {why}): stable for "
                       f"kappa in {show(ranges['resolved_plant'])} on the plant (exact closed loop), "
                       f"{show(ranges['resolved_design'])} on its design model N/m")

        def offset(key):
            s = surface[key]
            return "no steady cut (unstable)" if np.isnan(s).any() else f"{1e3 * s.min():.3g} to {1e3 * s.max():.3g} mm"
        click.echo(f"  cut surface at the target, F_c0 = {loaded.case.cutting.static_force:g} N: design model "
                   f"{offset('surface_offset_m')}, with integral action {offset('surface_offset_integral_m')}; "
                   f"converged plant {offset('surface_offset_converged_m')}, with integral action "
                   f"{offset('surface_offset_integral_converged_m')}")

    click.echo(f"design: LQG for kappa = {d.target_kappa:g} N/m at {len(d.speeds)} speeds")
    work = build_workpiece(loaded.case)
    _warn(check_plant_warnings(loaded.case, work))
    tree = design_tree(loaded.case, work, progress=report)
    write_result(path, tree, loaded.text, str(loaded.path))
    ctl = tree["lobes/controlled"]
    held = [(name, int(np.sum(ctl[f"stable_at_target_{key}"]))) for key, name in
            (("plant", "as published (k = 18)" if d.design_substeps == "auto" else "the design"),
             ("resolved_plant", "resolved")) if f"stable_at_target_{key}" in ctl]
    if held:
        click.echo(f"  holds the target {d.target_kappa:g} N/m on the plant (exact closed loop) at: "
                   + ", ".join(f"{name} {n}/{len(d.speeds)} speeds" for name, n in held))
    a = tree[f"design/{d.speeds[0]:g}"]["@attrs"]
    click.echo(f"  lifted model {a['literal_states']} states literal (3.5), {a['reduced_states']} reduced, "
               f"{a['minimal_states']} minimal; controller {a['controller_states']} states, inputs in "
               f"{a['force_scale_N']:g} N, outputs in {a['output_scale_m']:.3g} m")
    for key in (k for k in tree if k.startswith("settling/")):
        g = tree[key]
        s = g["@attrs"]

        def settle(name):
            v = s[f"settling_time{name}_s"]
            return f"{v:.3g} s" if np.isfinite(v) else f"not within {g['time_s'][-1]:.3g} s"
        click.echo(f"settling (ch. 4.3, cost (4.6)) at {s['speed_rpm']:g} rpm, kappa = {s['kappa']:g} N/m: "
                   f"designed in {s['design_time_s']:.2f} s, slowest closed-loop time constant "
                   f"{s['slowest_time_constant_s']:.3g} s; settles (within {100 * s['band']:g} % of the peak) in "
                   f"{settle('')} on the design model, {settle('_converged')} on the converged plant "
                   f"(m = {s['check_substeps']}); the integral-action LQG: {settle('_lqg_integral')} and "
                   f"{settle('_lqg_integral_converged')}; kappa range "
                   + (f"on the plant (exact closed loop) [{g['range_plant']['low']:.4g}, "
                      f"{g['range_plant']['high']:.4g}], " if "range_plant" in g else "")
                   + "design model "
                   f"[{g['range_design']['low']:.4g}, {g['range_design']['high']:.4g}], converged plant "
                   f"[{g['range_converged']['low']:.4g}, {g['range_converged']['high']:.4g}] N/m")

        def on_plant(name):
            m, change = s[f"plant_substeps{name}"], s[f"plant_response_change{name}"]
            resolved = (f"resolved at m = {m}, {100 * change:.2g} % change" if change < 0.01 else
                        f"NOT resolved: still {100 * change:.2g} % change at m = {m}, "
                        + ("it diverges: unstable on the plant" if np.abs(g[f"sensor{name}_plant_m"][-1]).max()
                           > np.abs(g[f"sensor{name}_plant_m"]).max() * 0.5 else "see the stored response"))
            return f"{settle(name + '_plant')} ({resolved})"
        click.echo(f"  on the plant (the response resolved until it changes < 1 %): settles in {on_plant('')}; "
                   f"the integral-action LQG {on_plant('_lqg_integral')}")
        for sub, what in (("resolved", "resolved settling design"), ("tuned", "tuned to settling.target_s")):
            if sub not in g:
                continue
            a, r = g[sub]["@attrs"], g[sub]["range_plant"]
            v = a["settling_time_plant_s"]
            extra = (f"; target {a['target_s']:g} s {'met' if a['met'] else 'NOT met (the best reached)'}, "
                     + ", ".join(f"{k} {a['weight_' + k]:.3g}" for k in ("R", "R_d", "W1", "W2", "W3"))
                     + f", {len(g[sub]['trials'])} designs tried" if sub == "tuned" else
                     f"; design model and plant agree to {100 * a['disagreement']:.2g} %"
                     + ("" if a["agreed"] else " (no m of 1, 2, 4, 8 agrees to 1 %)"))
            click.echo(f"  {what} (design model {a['design_substeps']} steps per pass{extra}): on the plant "
                       f"settles in {f'{v:.3g} s' if np.isfinite(v) else 'not within ' + format(g['time_s'][-1], '.3g') + ' s'} "
                       f"(m = {a['plant_substeps']}, {100 * a['plant_response_change']:.2g} % change), kappa range "
                       f"[{r['low']:.4g}, {r['high']:.4g}] N/m on the plant")


def _stage_robust(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.studies.machining import check_plant_warnings, robust_tree
    from thinwall_cli.results.store import write_result
    from thinwall_cli.part.build import build_workpiece

    rb = loaded.case.robust

    def show(r):
        if np.isnan(r.low):
            return "stable nowhere below the range's centre"
        text = f"[{r.low:.4g}, {r.high:.4g}]"
        return text if r.stable_at_target else text + " (NOT stable at the centre)"

    def report(kind, *a):
        if kind == "uncontrolled":
            click.echo(f"robust {rb.speed:g} rpm: without control (passive arm, exact) {_limit(a[0])}")
        elif kind == "iteration":
            i, it, n, gamma, mu = a
            click.echo(f"  range {i}: D-K iteration {it}/{n}: gamma {gamma:.4g}, mu upper bound {mu:.4g}")
        elif kind == "range":
            i, iv, seconds, dk, red, err = a
            lo, hi = rb.ranges[i]
            click.echo(f"robust {rb.speed:g} rpm, range [{lo:g}, {hi:g}] N/m: designed in {seconds:.1f} s, "
                       f"{dk.K.nstates} states (reduced {red.states_after}); mu {min(dk.mu):.4g} "
                       f"(uncertainty channel alone: complex {dk.mu_rs:.4g}, real {dk.mu_real_rs:.4g})")
            for name, label in (("plant", "plant (exact closed loop)"),
                                ("converged", f"converged plant (m = {rb.check_substeps}, edges within an estimated "
                                              f"{100 * err:.2g} %: Richardson on m/2 and m)"),
                                ("design", f"design model (kappa-isolated, {rb.design_substeps} step(s) per pass)"),
                                ("reduced_plant", "reduced controller, plant (exact closed loop)"),
                                ("reduced_converged", "reduced controller, converged plant"),
                                ("reduced_design", "reduced controller, design model")):
                if name not in iv:
                    continue
                r = iv[name]
                click.echo(f"  {label}: stable for {show(r)} N/m: "
                           f"{'covers' if r.covers(lo, hi) else 'does NOT cover'} the range")
        elif kind == "published":
            i, iv, seconds, dk = a
            lo, hi = rb.ranges[i]
            click.echo(f"  as published (design model 1 step per pass, k = 18), designed in {seconds:.1f} s, "
                       f"{dk.K.nstates} states, mu {min(dk.mu):.4g}:")
            for name, label in (("plant", "plant (exact closed loop)"), ("design", "its design model")):
                r = iv[name]
                click.echo(f"    {label}: stable for {show(r)} N/m: "
                           f"{'covers' if r.covers(lo, hi) else 'does NOT cover'} the range")
        else:
            target, r0, r1, r2, states, seconds = a
            click.echo(f"LQG for {target:g} N/m at {rb.speed:g} rpm ({states} states, designed in {seconds:.2f} s): "
                       + (f"plant (exact closed loop) {show(r0)}, " if r0 else "")
                       + f"converged plant {show(r2)}, design model {show(r1)} N/m")

    click.echo(f"robust: mu-synthesis at {rb.speed:g} rpm for {len(rb.ranges)} kappa range(s)")
    work = build_workpiece(loaded.case)
    _warn(check_plant_warnings(loaded.case, work))
    tree = robust_tree(loaded.case, work, progress=report)
    write_result(path, tree, loaded.text, str(loaded.path))


def _stage_tune(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.results.store import write_result
    from thinwall_cli.studies.tune import tune_tree

    tree = tune_tree(loaded.case.tune)
    write_result(path, tree, loaded.text, str(loaded.path))
    for key, group in tree.items():
        if "/sweeps/" in key or "/estimator_sweeps/" in key:
            metrics = [m for m in ("overshoot", "rise_time", "settling_time", "ripple", "peak", "max_slope") if m in group]
            click.echo(f"{key.rsplit('/', 1)[1]} ({group['@attrs']['parameter']}):")
            click.echo("  " + f"{'value':>10} " + " ".join(f"{m:>13}" for m in metrics))
            for i, v in enumerate(group["values"]):
                click.echo("  " + f"{v:10.3g} " + " ".join(f"{group[m][i]:13.4g}" for m in metrics))


STAGES = (
    Stage("modes", lambda c: c.has_part, _stage_modes),
    Stage("calibration", lambda c: c.generated and c.calibration is not None, _stage_calibration),
    Stage("lobes", lambda c: c.lobes is not None, _stage_lobes),
    Stage("pbh", lambda c: c.pbh is not None, _stage_pbh),
    Stage("design", lambda c: c.design is not None, _stage_design),
    Stage("robust", lambda c: c.robust is not None, _stage_robust),
    Stage("tune", lambda c: c.tune is not None, _stage_tune),
)
_MISSING = {"modes": "tube, material and damping sections", "calibration": "a calibration section with target_omega2",
            "lobes": "a lobes section (speed grid, variants)", "tune": "a tune section (model, weights)",
            "pbh": "a pbh section (speed and kappa grids)",
            "design": "a design section (target_kappa, speeds)", "robust": "a robust section (speed, ranges)"}


def _run_stages(loaded: LoadedCase, names, out, plots: bool, **options) -> None:
    """The named stages (those that apply to the case) into one locked result file, then
    the figures; a named stage that does not apply is an input error."""
    chosen = [s for s in STAGES if s.name in names]
    if len(names) == 1 and not chosen[0].applies(loaded.case):
        _fail(f"{loaded.path}: {names[0]}: expected {_MISSING[names[0]]}; found none")
    chosen = [s for s in chosen if s.applies(loaded.case)]
    if not chosen:
        _fail(f"{loaded.path}: lobes: expected a lobes or tune section; found none")
    from thinwall_cli.parallel.sweep import WorkerDied

    running = [None]
    try:
        with _stoppable(), _writing(loaded, out) as path, contextlib.ExitStack() as stack:
            if options.get("backend") == "dask" and not options.get("scheduler"):
                from thinwall_cli.parallel.sweep import local_dask  # one local cluster for the whole command

                options = {**options, "scheduler": stack.enter_context(local_dask(options["jobs"]))}
            for stage in chosen:
                running[0] = stage.name
                stage.run(loaded, path, options)
            click.echo(f"wrote {path}")
            if plots:
                running[0] = "plots"
                for p in _write_plots(path):
                    click.echo(f"wrote {p}")
    except Interrupted as exc:
        import shlex

        command = shlex.join(["thinwall", *(a for a in sys.argv[1:] if a != "--no-resume")])  # the rerun resumes
        path = _result_path(loaded, out)
        if not path.exists():
            kept = "nothing was written; rerun: "
        elif running[0] == "lobes" or running[0] == "design" and loaded.case.design.limit:
            kept = f"the speeds finished so far are in {path}; rerun the same command to resume: "
        else:
            kept = f"the stages before it are in {path}; rerun: "
        click.echo(f"\nstopped by {exc.name} during {running[0] or 'setup'}: {kept}{command}", err=True)
        sys.exit(128 + exc.signum)
    except WorkerDied as exc:
        click.echo(f"error: {exc}; rerunning resumes", err=True)
        sys.exit(1)


@main.command()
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
    _run_stages(_tube_case(case), ["modes"], out, plots)


@main.command()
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
        _fail(f"{case}: workpiece.source: expected frf (measured FRFs to identify); found {loaded.case.workpiece.source}")
    _run_stages(loaded, ["modes"], out, plots)


@main.command()
@CASE
@OUT
@input_errors
def calibrate(case, out):
    """Fit the tube length (and optionally E) to the case's target eigenvalues.

    Uses calibration.target_omega2 and calibration.fit; writes /calibration to the case's
    result file and prints the residual per mode.

    Example: thinwall calibrate configs/paper/table_3_2.yaml
    """
    loaded = _tube_case(case)
    _run_stages(loaded, ["calibration"], out, False)


JOBS = click.option("--jobs", "-j", type=click.IntRange(min=1), default=1, show_default=True,
                    help="Worker processes (one speed per task, BLAS pinned to one thread).")
BACKEND = click.option("--backend", type=click.Choice(["loky", "dask"]), default="loky", show_default=True,
                       help="joblib backend: loky (local processes) or dask (dask.distributed).")
SCHEDULER = click.option("--scheduler", default=None, metavar="ADDR",
                         help="dask scheduler address (tcp://host:8786); default: a LocalCluster of --jobs workers.")
RESUME = click.option("--resume/--no-resume", default=True, show_default=True,
                      help="Reuse speeds already computed from the same inputs (comments and descriptions do not count).")
QUIET = click.option("--quiet", "-q", is_flag=True, help="No progress on stderr.")


def sweep_options(fn):
    """CASE, --out, --plots and the sweep options shared by `lobes` and `run`."""
    for option in reversed((CASE, OUT, PLOTS, JOBS, BACKEND, SCHEDULER, RESUME, QUIET)):
        fn = option(fn)
    return fn


@main.command()
@sweep_options
@input_errors
def lobes(case, out, plots, **options):
    """Stability lobes: critical cutting stiffness against spindle speed, per variant.

    For a tube case: the variants (no_arm, passive_arm) x methods (exact: Floquet, the
    default; sdm: ch. 2 discretization; isolated: ch. 5) of the lobes section, each by the
    certified search: every crossing up to kappa.max with its direction, the lowest as
    kappa_crit, the chatter frequency there. For a 1-DOF case (sdof section): the closed-form,
    Nyquist and exact lobes and the semi-discretized ones for every k in sdof.steps. Finished
    speeds are flushed to the result file as they complete; rerunning resumes. Prints the
    absolute limit and the best speeds per variant.

    Example: thinwall lobes configs/paper/fig_4_1.yaml --jobs 2
    """
    _run_stages(load_case(case), ["lobes"], out, plots, **options)


@main.command()
@sweep_options
@input_errors
def run(case, out, plots, **options):
    """Every stage the case asks for: modes (tube cases), calibration, lobes, tuning, then the figures.

    Example: thinwall run configs/paper/fig_5_6.yaml --no-plots
    """
    _run_stages(load_case(case), [s.name for s in STAGES], out, plots, **options)


@main.command()
@CASE
@OUT
@PLOTS
@QUIET
@input_errors
def pbh(case, out, plots, quiet):
    """Stabilisability (PBH, ch. 4.1) of the lifted passive-arm model through the actuator
    over the speed x kappa grid of the case's pbh section: stable / stabilisable / not,
    the PBH measure, and the lifted model's realisation sizes; writes /pbh and a PNG map.

    Example: thinwall pbh configs/paper/fig_4_2.yaml
    """
    _run_stages(load_case(case), ["pbh"], out, plots, quiet=quiet)


@main.command()
@CASE
@OUT
@PLOTS
@JOBS
@input_errors
def design(case, out, plots, jobs):
    """LQG controllers (ch. 4) for the case's design section: per design speed an LQR on a
    Kalman filter for the target kappa on the lifted passive-arm model, and the kappa
    range each keeps stable on the design model, on a plant with more modes and on the
    converged plant (the same 18 samples per revolution); writes /design/<rpm> and
    /lobes/controlled, and the lobe figure gains the controlled ranges.

    With target_kappa: max, the controlled lobe diagram instead: per speed the highest
    target whose LQG holds [0, target] on the exact closed loop (/lobes/controlled_limit,
    /design/limit/<rpm>); its speeds run on --jobs workers.

    Example: thinwall design configs/paper/fig_4_3.yaml
    """
    _run_stages(load_case(case), ["design"], out, plots, jobs=jobs)


@main.command()
@CASE
@OUT
@PLOTS
@input_errors
def robust(case, out, plots):
    """Robust controllers (ch. 5) for the case's robust section: per kappa range a
    mu-synthesis (D-K iteration) on the kappa-isolated lifted model, the kappa interval
    each stabilises, certified by the kappa sweep on the design model and on the converged
    plant, before and after order reduction, beside the LQG controller; writes
    /robust/<rpm> and the lobe figure gains the ranges.

    Example: thinwall robust configs/paper/fig_5_9.yaml
    """
    _run_stages(load_case(case), ["robust"], out, plots)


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

    Example: thinwall tune configs/paper/fig_7_3.yaml
    """
    _run_stages(load_case(case), ["tune"], out, plots)


@main.command()
@click.argument("result", type=click.Path(exists=True, dir_okay=False))
@click.option("--out", type=click.Path(file_okay=False), help="Directory for the PNGs (default: beside the result).")
def plot(result, out):
    """Re-draw every figure a result file has data for (reads HDF5, never recomputes).

    Example: thinwall plot results/table_3_2/table_3_2.h5
    """
    try:
        paths = _write_plots(Path(result), Path(out) if out else None)
    except ResultFileError as exc:
        _fail(str(exc))
    if not paths:
        click.echo(f"{result}: nothing to plot", err=True)
    for p in paths:
        click.echo(f"wrote {p}")


@main.command()
@click.argument("result", type=click.Path(exists=True, dir_okay=False))
@click.option("--csv", "csv_dir", type=click.Path(file_okay=False),
              help="Directory for the CSV files (default: <result dir>/csv).")
@click.option("--modal", "modal_file", type=click.Path(dir_okay=False),
              help="Instead: write the part's modal model as a modal file (.npz, .h5, .csv) for "
                   "workpiece.source: modal.")
@click.option("--mesh", "mesh_file", type=click.Path(dir_okay=False),
              help="Instead: write the part's mesh (.msh, .vtu, ...; meshio) for workpiece.source: mesh.")
def export(result, csv_dir, modal_file, mesh_file):
    """Every lobe table (one row per speed) and tuning sweep (one row per value) as CSV,
    units in the header, for a spreadsheet; with --modal, the part's modes at the contacts
    as a modal file that another case reads (workpiece.source: modal).

    Examples: thinwall export results/fig_4_1/fig_4_1.h5 --csv results/fig_4_1/csv;
    thinwall export results/fig_4_1/fig_4_1.h5 --modal tube_modes.npz;
    thinwall export results/fig_4_1/fig_4_1.h5 --mesh tube.msh
    """
    from thinwall_cli.results.export import export_csv, export_mesh, export_modal

    from thinwall_cli.part.modal_file import ModalFileError

    for option, target, write in (("--modal", modal_file, export_modal), ("--mesh", mesh_file, export_mesh)):
        if not target:
            continue
        try:
            click.echo(f"wrote {write(result, target)}")
        except (ResultFileError, ModalFileError) as exc:
            _fail(str(exc))
        except (OSError, KeyError, ValueError) as exc:  # KeyError: meshio has no such cell type in that format
            _fail(f"{option} {target}: expected {exc}" if isinstance(exc, ValueError)
                  else f"{option} {target}: expected a file of a format that can be written; found {exc}")
        return
    target = Path(csv_dir) if csv_dir else Path(result).parent / "csv"
    try:
        paths = export_csv(result, target)
    except ResultFileError as exc:
        _fail(str(exc))
    except OSError as exc:
        _fail(f"--csv {target}: expected a directory that can be created and written; found {exc.strerror or exc}")
    if not paths:
        click.echo(f"{result}: no lobe tables or tuning sweeps to export", err=True)
    for p in paths:
        click.echo(f"wrote {p}")


# The command list of `thinwall --help`: whole phrases (click's default cuts a docstring at
# its first ". ", which is mid-phrase at "ch. 4").
SHORT_HELP = {
    "validate": "Check a case file without running anything.",
    "modes": "FEM modal model of the tube: mesh, modes, shape functions, checks.",
    "calibrate": "Fit the tube length (and E) to the case's target eigenvalues.",
    "identify": "Modes of a measured part from its FRFs (UFF), with the fit.",
    "lobes": "Stability lobes: critical cutting stiffness against spindle speed.",
    "run": "Every stage the case asks for, then the figures.",
    "pbh": "Stabilisability (PBH, ch. 4.1) of the lifted passive-arm model.",
    "design": "LQG controllers (ch. 4) and the kappa range each keeps stable.",
    "robust": "Robust mu-synthesis controllers (ch. 5) for kappa ranges.",
    "tune": "Output-derivative LQR and Kalman tuning (ch. 6, 7).",
    "plot": "Re-draw the figures of a result file (never recomputes).",
    "export": "Lobe tables and tuning sweeps as CSV; the part as a modal or mesh file.",
}
for _name, _text in SHORT_HELP.items():
    main.commands[_name].short_help = _text
