"""`thinwall lobes`: the lobe tables of a case and what a user reads off them (absolute limit,
best speeds, traced curve, counts of uncertified speeds)."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from thinwall_cli.case import LoadedCase
from thinwall_cli.cli.common import (
    Progress,
    Stage,
    input_errors,
    plural,
    run_stages,
    sweep_options,
    warn,
)
from thinwall_cli.part.files import load_case


def stage_lobes(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.studies.lobes import run_lobes

    progress = Progress(options["quiet"])
    tables = run_lobes(loaded, path, options["jobs"], options["backend"], options["scheduler"],
                       options["resume"], progress, warn=lambda m: warn([m]), note=progress.note, busy=progress.busy)
    if loaded.case.has_part:  # what the part's build found (a coarse mesh, a pair a tap test saw once)
        from thinwall_cli.part.build import build_workpiece

        warn(build_workpiece(loaded.case).warnings)
    kappa_max = loaded.case.lobes.kappa.max
    for variant, t in tables.items():
        for line in lobe_summary(variant, t, kappa_max):
            click.echo(line)
    for line in process_damping_summary(tables):
        click.echo(line)
    from thinwall_cli.part.build import band_warnings
    from thinwall_cli.studies.convergence import TOLERANCE

    warn(band_warnings(loaded.case, tables))
    warn([mesh_error_warning(v, t["@attrs"], loaded.case) for v, t in tables.items()
          if abs(t.get("@attrs", {}).get("mesh_error_estimate", 0.0)) > TOLERANCE])


def mesh_error_words(attrs: dict) -> str:
    """How the discretisation error estimate was made, for the summary and the warning."""
    if attrs.get("mesh_error_method") == "richardson":
        return (f"extrapolated from the previous mesh of the convergence sequence ({attrs['mesh_refined']}, "
                f"ratio {attrs['mesh_ratio']:.2f} per refinement)")
    return f"against a mesh one refinement finer ({attrs['mesh_refined']})"


def mesh_error_warning(variant: str, attrs: dict, case) -> str:
    e = attrs["mesh_error_estimate"]
    mesh = case.mesh
    if not case.generated:
        hint = "mesh the part finer in the mesher that made the file (or with quadratic elements)"
    elif attrs.get("mesh_error_method") == "richardson":
        hint = "the chosen mesh is the finest within the DOF budget; give mesh: {axial: ..., circumferential: ...} to go finer"
    else:
        hex8 = mesh is not None and mesh.element == "hex8"
        hint = ("refine it (mesh.axial, mesh.circumferential" + (", or mesh.element: hex27" if hex8 else "")
                + "; omit mesh to have it chosen by convergence; `thinwall validate --refine` compares the modes)")
    return (f"lobes {variant}: the absolute limit is estimated {100 * e:+.1f} % off the converged part's, "
            f"{mesh_error_words(attrs)}: the mesh does not resolve the part; {hint}"
            + (" - on the unsafe side, the reported limit is the higher" if e > 0 else ""))


def lobe_summary(variant: str, t: dict, kappa_max: float, best: int = 5) -> list[str]:
    """What a user reads off a lobe table: the absolute limit (lowest κ_crit, with b_lim and
    the chatter frequency there), the best speeds (the highest lobe peaks), the counts of
    speeds unstable at κ = 0 or not certified, and a hint when nothing was found."""
    from thinwall_cli.plots.lobes import known
    from thinwall_cli.results.queries import limit_at_range_end, lobe_highlights, rising_at_ends

    rpm, done, ok = t["speed_rpm"], np.asarray(t["status"]) >= 0, known(t)
    k = np.where(ok, np.asarray(t["kappa_crit"], dtype=float), np.nan)  # only what was computed and certified
    has_b = "b_lim_mm" in t
    zeros = int(np.sum(ok & (t["status"] == 1)))
    uncertified = int(np.sum(done & ~ok))
    flags = ((f", unstable at kappa = 0 at {plural(zeros, 'speed', 'speeds')}" if zeros else "")
             + (f", NOT certified at {plural(uncertified, 'speed', 'speeds')} (left out)" if uncertified else ""))
    head = f"{variant} ({t['@attrs']['method']}): {plural(len(k), 'speed', 'speeds')}"
    if not done.all():
        head = (f"{variant} ({t['@attrs']['method']}): INCOMPLETE, over {int(done.sum())} of {len(k)} speeds "
                "(the rest not computed: rerun the command to resume)")
    finite = np.isfinite(k)
    if not finite.any():
        if not ok.any():
            return [f"{head}: no speed computed and certified{flags}"]
        every = "every certified" if not ok.all() else "every"
        return [f"{head}: no loss of stability found up to the search's limit, lobes.kappa.max = {kappa_max:g} N/m, "
                f"at {every} speed{flags}: the boundary is above it (or the part is not what was meant: check its "
                "units); raise lobes.kappa.max to find it"]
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
                     + f" at {rt:.1f} rpm"
                     + (f" (the grid's is {100 * (k[i] / kt - 1):.1f} % higher)" if k[i] > 0 and kt > 0 else "")
                     + "; "
                     f"{plural(len(t['minima']['kappa']), 'lobe minimum', 'lobe minima')}, "
                     f"{plural(len(t['cusps']['kappa']), 'cusp', 'cusps')}"
                     + (f", {plural(folds, 'fold', 'folds')} (an unstable island opens below the curve, which "
                        "jumps down there)" if folds else "")
                     + (f", {plural(gaps, 'span', 'spans')} not traced" if gaps else ""))

    def peak(j):
        return f"{rpm[j]:.0f} rpm: {k[j]:.4g} N/m" + (f" = {t['b_lim_mm'][j]:.3g} mm" if has_b else "")

    if peaks:
        lines.append("  best speeds (highest lobe peaks): " + "; ".join(peak(j) for j in peaks))
    for j in rising_at_ends(k):
        lines.append(f"  still rising at the {'start' if j == 0 else 'end'} of the speed range ({peak(j)}), above every "
                     f"peak inside it: extend lobes.speed.{'start' if j == 0 else 'stop'} to find the best speed")
    traced = attrs.get("traced_absolute_limit_rpm", np.nan)
    end = limit_at_range_end(k, rpm, traced if np.isfinite(traced) else None)  # a traced limit: where it lies
    if end is not None:
        lines.append(f"  the absolute limit sits at the {'first' if end == 0 else 'last'} grid speed: the limit may be "
                     f"lower {'below' if end == 0 else 'above'} the range "
                     f"(extend lobes.speed.{'start' if end == 0 else 'stop'})")
    if "mesh_error_estimate" in attrs:
        e = attrs["mesh_error_estimate"]
        lines.append(f"  mesh: the absolute limit is estimated {100 * e:+.1f} % off the converged part's, "
                     f"{mesh_error_words(attrs)}: there {attrs['mesh_refined_kappa']:.4g} N/m near "
                     f"{attrs['mesh_refined_rpm']:.0f} rpm")
    if "identification_band_kappa" in attrs:
        lo, hi = attrs["identification_band_kappa"]
        c = attrs["identification_conservative_kappa"]
        kc = attrs.get("specific_force")
        lines.append(f"  tap test: over {attrs['identification_samples']} bootstrap identifications (the FRFs' noise "
                     f"only) the absolute limit is {lo:.4g}-{hi:.4g} N/m; conservative {c:.4g} N/m"
                     + (f" (b_lim {1e3 * c / kc:.3g} mm)" if kc else ""))
    stable = int(np.sum(ok & np.isinf(t["kappa_crit"])))
    if stable:
        lines.append(f"  no loss of stability up to the search's limit (lobes.kappa.max = {kappa_max:g} N/m) at "
                     f"{plural(stable, 'speed', 'speeds')}")
    return lines


def process_damping_summary(tables: dict) -> list[str]:
    """With ``cutting.process_damping``: what the field is (its case-file description) and,
    per table and its regenerative-only twin, the speed below which process damping matters
    (the highest speed where κ_crit with it exceeds the twin's by more than 1 %,
    `results.queries.process_damping_speed`)."""
    from thinwall_cli.case.schema import Cutting, ProcessDamping
    from thinwall_cli.results.queries import process_damping_speed
    from thinwall_cli.studies.lobes import REGENERATIVE

    pairs = [(v, v + REGENERATIVE) for v in tables if v + REGENERATIVE in tables]
    if not pairs:
        return []
    c = ProcessDamping.model_fields["coefficient"].description
    lines = [f"process damping (cutting.process_damping: {Cutting.model_fields['process_damping'].description} "
             f"coefficient: {c})"]
    for v, r in pairs:
        a = tables[v]["@attrs"]
        head = (f"  {v}: C_i = {a['process_damping_coefficient']:g} N/m, R = {a['process_damping_radius']:g} m, "
                f"nu = {a['process_damping_nu_per_period']:.4g} T")
        rpm = process_damping_speed(tables[v], tables[r])
        if rpm is None:
            lines.append(f"{head}: within 1 % of the regenerative-only lobes ({r}) at every certified speed")
        else:
            lines.append(f"{head}: matters up to {rpm:.0f} rpm (the highest speed where kappa_crit exceeds the "
                         f"regenerative-only {r} by more than 1 %)")
    return lines


LOBES = Stage("lobes", lambda c: c.lobes is not None, stage_lobes, "a lobes section (speed grid, variants)",
              resumable=True)


@click.command()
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
    run_stages(load_case(case), [LOBES], out, plots, **options)
