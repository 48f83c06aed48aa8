"""The generated tube's mesh chosen by convergence (``mesh`` omitted, or ``mesh: auto``).

The sequence M_k is 4·2^k axial × 18·2^k circumferential × 1 hex27 elements through the
wall (k = 0, 1, 2, …), solved in turn. Each mesh is compared with the one before on the kept
modes: their frequencies f_i and their mean compliance over the tool positions
s_i = mean_p φ_i(p)²/ω_i² (mean over the equally spaced positions: invariant to how a mode
pair is turned, which the jaws fix a little differently on every mesh; κ_crit of a mode
scales with 1/s_i), the change

    d_k = max_i max(|Δf_i| / f_i, |Δs_i| / max_j s_j).

A jaw clamp is a patch of fixed nodes whose edges are singular, so the changes fall
geometrically but slowly (a ratio of about 3 per refinement on the aluminium tube, the
sleeve and the dissertation's tube, not hex27's 16 of a smooth problem). From three meshes
the observed ratio r = d_{k−1}/d_k gives M_k's own error by Richardson extrapolation,
e_k = d_k/(r − 1); the first M_k with e_k ≤ ``tolerance`` is chosen (at k ≥ 2: one change
alone does not tell the rate). Where the changes stop falling (r < 1.5) or the next mesh
would pass ``max_dofs``, the last mesh is taken and its estimate (d_k where the rate is
unknown) is warned about. The lobes' own discretisation error is then estimated from the
previous mesh of the sequence with the same ratio (studies/convergence.py).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from thinwall_cli.case import Case
from thinwall_cli.case.schema import MeshSection

TOLERANCE = 0.01  # the estimated relative error of the kept modes at which a mesh is taken
MAX_DOFS = 250_000  # 32 x 144 x 1 hex27 is 160 677 DOF (26-39 s, 3.1 GB peak); the next, 640 k DOF, is not tried
SLOWEST_RATIO = 1.5  # changes falling by less than this per refinement: no extrapolation is trusted


@dataclass(frozen=True)
class MeshChoice:
    """The meshes solved (``meshes``, their DOF counts and seconds), the change from each
    to the one before (``changes``, NaN for the first), the error estimates (``estimates``,
    NaN where the rate is unknown), the chosen index, the observed ratio there and why."""

    meshes: tuple[MeshSection, ...]
    dofs: np.ndarray
    seconds: np.ndarray
    changes: np.ndarray
    estimates: np.ndarray
    chosen: int
    ratio: float
    converged: bool

    @property
    def mesh(self) -> MeshSection:
        return self.meshes[self.chosen]

    @property
    def coarser(self) -> MeshSection | None:
        return self.meshes[self.chosen - 1] if self.chosen > 0 else None

    @property
    def estimate(self) -> float:
        e = self.estimates[self.chosen]
        return float(e if np.isfinite(e) else self.changes[self.chosen])


def sequence_mesh(k: int, first_element_deg: float = -90.0) -> MeshSection:
    """M_k of the sequence (module docstring)."""
    return MeshSection(axial=4 * 2 ** k, circumferential=18 * 2 ** k, radial=1, element="hex27",
                       first_element_deg=first_element_deg)


def hex27_dofs(mesh: MeshSection) -> int:
    """Nodes × 3 of a hex27 tube mesh (before the clamp)."""
    return 3 * (2 * mesh.axial + 1) * (2 * mesh.circumferential) * (2 * mesh.radial + 1)


def kept_measures(work, keep: int) -> tuple[np.ndarray, np.ndarray]:
    """(f_i in Hz, s_i = mean over the tool positions of φ_i²/ω_i²) of the kept modes."""
    omega2 = np.asarray(work.part.omega2[:keep])
    tool = np.asarray(work.part.tool)[:, :keep]
    return np.sqrt(omega2) / (2 * np.pi), np.mean(tool ** 2, axis=0) / omega2


def choose_mesh(case: Case, solve, note=None, tolerance: float = TOLERANCE, max_dofs: int | None = None) -> MeshChoice:
    """The sequence solved (``solve``: case → `part.build.Workpiece`) until a mesh's kept
    modes are estimated within ``tolerance`` (module docstring); ``note`` receives a line
    per mesh."""
    keep = case.modes.keep
    max_dofs = MAX_DOFS if max_dofs is None else max_dofs
    meshes, dofs, seconds, changes, estimates = [], [], [], [], []
    prev = None
    k = 0
    while True:
        ms = sequence_mesh(k)
        if k > 0 and hex27_dofs(ms) > max_dofs:
            break
        if note:
            note(f"mesh: solving {ms.axial} x {ms.circumferential} x {ms.radial} hex27 (about {hex27_dofs(ms)} DOF) "
                 "for the convergence of the kept modes")
        t0 = time.perf_counter()
        work = solve(case.model_copy(update={"mesh": ms}))
        seconds.append(time.perf_counter() - t0)
        meshes.append(ms)
        dofs.append(work.structure.n_dofs)
        f, s = kept_measures(work, keep)
        d = np.nan if prev is None else float(max(np.max(np.abs(f / prev[0] - 1)),
                                                  np.max(np.abs(s - prev[1])) / np.max(prev[1])))
        changes.append(d)
        ratio = changes[-2] / d if k >= 2 and d > 0 else np.nan
        estimates.append(d / (ratio - 1) if ratio >= SLOWEST_RATIO else np.nan)
        prev = (f, s)
        if k >= 2 and (estimates[-1] <= tolerance or not ratio >= SLOWEST_RATIO):
            break
        k += 1
    chosen = len(meshes) - 1
    ratio = changes[-2] / changes[-1] if chosen >= 2 and changes[-1] > 0 else np.nan
    converged = bool(np.isfinite(estimates[-1]) and estimates[-1] <= tolerance)
    return MeshChoice(tuple(meshes), np.array(dofs), np.array(seconds), np.array(changes), np.array(estimates),
                      chosen, float(ratio), converged)


def choice_warning(choice: MeshChoice) -> str | None:
    """What to say when the chosen mesh is not estimated within the tolerance."""
    if choice.converged:
        return None
    ms = choice.mesh
    words = f"{ms.axial} x {ms.circumferential} x {ms.radial} hex27"
    if np.isfinite(choice.estimates[choice.chosen]):
        return (f"mesh: the kept modes on {words} (the finest within {MAX_DOFS} DOF) are estimated "
                f"{100 * choice.estimate:.1f} % from the converged part (the changes fall by {choice.ratio:.2f}x per "
                "refinement); give mesh: {axial: ..., circumferential: ...} explicitly to go finer")
    rate = f"by only {choice.ratio:.2f}x per refinement" if np.isfinite(choice.ratio) else "at a rate not known"
    return (f"mesh: the kept modes on {words} still change by {100 * choice.changes[choice.chosen]:.1f} % from the "
            f"previous mesh and the changes fall {rate}: the rate of convergence is unknown and the error may be "
            "several times that; give mesh: {axial: ..., circumferential: ...} explicitly and compare two meshes "
            "(`thinwall validate --refine`)")
