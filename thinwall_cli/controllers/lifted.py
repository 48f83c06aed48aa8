"""The control-oriented model of ch. 3.2 / 4.1: the tube with the robot arm, lifted over one
revolution to an LTI system from the k lifted actuator forces to the k lifted tool-sensor
readings, scaled, minimally realised, and its stabilisability (PBH) over speed and κ.

The sampling is the dissertation's: the sensor is read once per element pass and the
actuator force held over it (k = positions · substeps steps per revolution, substeps = 1 →
k = 18). The lift is `sdm.lifting.lifted_matrices`, whose state is the reduced history
(n + 2k − 1 = 53 for the passive-arm tube at k = 18) instead of the (k + 1)n = 342 of (3.5).

Scaling (before any Riccati solve or rank decision): forces in units of ``force_scale``
(N), displacements in units of ``force_scale`` × the largest static compliance under the
tool, max_j |f_jᵀ A0_j⁻¹ e_j| (m/N), so a unit input gives outputs of order one.
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from thinwall_cli.errors import DesignFailed
from thinwall_cli.methods.pbh import pbh_stabilizable
from thinwall_cli.methods.sdm.lifting import lifted_matrices
from thinwall_cli.plant.periodic import PeriodicPlant, delay_system

# minimal realisation: SLICOT TB01PD with its own balancing (equil="S": A, B and C of the lift
# differ by 1e9 in size even after scaling the inputs and outputs, because the states are
# modal) and this rank tolerance (a lower bound on the reciprocal condition numbers of its
# staircase steps). Measured on the passive-arm tube at 600–2000 rpm: 1e-12 … 1e-8 all give
# 52 (or 51) states with a frequency-response change below 3e-11; without balancing, 1e-8
# already removed coupled modes (response error 0.3).
MINREAL_TOL = 1e-10
# PBH: an eigenspace is reachable when σ_min(WᴴB) ≥ PBH_TOL · ‖B‖ on the scaled model.
# The eigenvectors themselves are known to about √ε ≈ 1.5e-8 (near-degenerate tube pairs),
# so a smaller threshold would call round-off reachability; 1e-6 leaves two decades.
PBH_TOL = 1e-6


@dataclass(frozen=True)
class ControlModel:
    """The scaled lifted model at one speed and κ, and what its realisation did.

    ``lifted``: the reduced-history lift (dt = one revolution, s), inputs F_a / force_scale
    at each of the k element passes, outputs y / output_scale at each pass; ``minimal``: its
    minimal realisation; state counts of the literal lift (3.5), ours and the minimal one;
    ``removed``: the eigenvalues the realisation removed (all inside the unit circle, or it
    raises); ``response_error``: max over 64 frequencies of ‖G − G_min‖ / ‖G‖."""

    lifted: control.StateSpace
    minimal: control.StateSpace
    force_scale: float
    output_scale: float
    literal_states: int
    removed: np.ndarray
    response_error: float

    @property
    def reduced_states(self) -> int:
        return self.lifted.nstates

    @property
    def minimal_states(self) -> int:
        return self.minimal.nstates


def output_scale(plant: PeriodicPlant, force_scale: float = 1.0) -> float:
    """force_scale × the largest static compliance under the tool, max_j |f_jᵀ A0_j⁻¹ e_j| (m)."""
    c = [abs(plant.f[j] @ np.linalg.solve(plant.A0[j], plant.e[j])) for j in range(plant.positions)]
    return force_scale * float(max(c))


def lifted_control_model(plant: PeriodicPlant, kappa: float, overlap: float, rpm: float,
                         substeps: int = 1, force_scale: float = 1.0, y_scale: float | None = None,
                         disturbance: bool = False) -> control.StateSpace:
    """The scaled lift from the actuator forces to the tool-sensor readings at κ (N/m), one
    of each per element pass: with ``substeps`` m > 1 the plant is semi-discretized m times
    finer, the force is held over the m sub-steps of a pass and the sensor read at the start
    of each pass (the same sampled-data controller on a better-resolved plant).
    ``y_scale`` (m) overrides the output scale (a controller designed on another plant's
    scaling); ``disturbance`` appends the static cutting force F_c0 of each pass as k more
    inputs, in N / force_scale (the cut-surface simulation)."""
    if not np.any(plant.b_actuator):
        raise ValueError("the control model needs the robot arm's actuator (variant passive_arm)")
    s = delay_system(plant, kappa, overlap, 60.0 / rpm, substeps)
    A, B, C = lifted_matrices(s)
    p = s.B.shape[2]  # inputs per step: F_a, F_c0, pre-load

    def per_pass(column):
        steps = B[:, column::p]
        return steps.reshape(A.shape[0], -1, substeps).sum(axis=2)

    Bu = per_pass(0)
    if disturbance:
        Bu = np.hstack([Bu, per_pass(1)])
    ys = output_scale(plant, force_scale) if y_scale is None else y_scale
    Cy = C[0::substeps]
    return control.ss(A, Bu * force_scale, Cy / ys, np.zeros((Cy.shape[0], Bu.shape[1])), dt=60.0 / rpm)


def control_model(plant: PeriodicPlant, kappa: float, overlap: float, rpm: float, substeps: int = 1,
                  force_scale: float = 1.0, tol: float = MINREAL_TOL) -> ControlModel:
    """`lifted_control_model` and its checked minimal realisation (module docstring).

    Raises
    ------
    DesignFailed
        If the realisation removed an eigenvalue on or outside the unit circle.
    """
    G = lifted_control_model(plant, kappa, overlap, rpm, substeps, force_scale)
    M = minimal_realisation(G, tol)
    removed = _removed(np.linalg.eigvals(G.A), np.linalg.eigvals(M.A))
    if removed.size and np.abs(removed).max() >= 1.0:
        raise DesignFailed(f"the minimal realisation removed unstable eigenvalues {removed[np.abs(removed) >= 1]}")
    k = G.ninputs
    return ControlModel(G, M, force_scale, output_scale(plant, force_scale), (k + 1) * plant.n, removed,
                        _response_error(G, M))


def minimal_realisation(G: control.StateSpace, tol: float = MINREAL_TOL) -> control.StateSpace:
    """Controllable and observable part of a discrete StateSpace (SLICOT TB01PD, balanced)."""
    from slycot import tb01pd

    n, m, p = G.nstates, G.ninputs, G.noutputs
    B = np.zeros((n, max(m, p)))
    B[:, :m] = G.B
    C = np.zeros((max(m, p), n))
    C[:p] = G.C
    A, B, C, nr = tb01pd(n, m, p, np.array(G.A), B, C, job="M", equil="S", tol=tol)
    return control.ss(A[:nr, :nr], B[:nr, :m], C[:p, :nr], G.D, dt=G.dt)


def _removed(full: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """The eigenvalues of ``full`` not matched (nearest first) by one of ``kept``."""
    left = list(full)
    for z in kept:
        left.pop(int(np.argmin(np.abs(np.array(left) - z))))
    return np.array(left)


def _response_error(G: control.StateSpace, M: control.StateSpace, points: int = 64) -> float:
    err = 0.0
    for w in np.linspace(0.01, np.pi - 0.01, points):
        z = np.exp(1j * w)
        a = G.C @ np.linalg.solve(z * np.eye(G.nstates) - G.A, G.B)
        b = M.C @ np.linalg.solve(z * np.eye(M.nstates) - M.A, M.B)
        err = max(err, np.linalg.norm(a - b, 2) / max(np.linalg.norm(a, 2), 1e-300))
    return float(err)


STABLE, STABILISABLE, NOT_STABILISABLE = 0, 1, 2


def pbh_map(plant: PeriodicPlant, overlap: float, rpms, kappas, substeps: int = 1,
            tol: float = PBH_TOL) -> dict[str, np.ndarray]:
    """Stabilisability of the lifted model through the actuator over speed × κ (ch. 4.1).

    Returns ``status`` (S, K): 0 stable (no eigenvalue of A_rev on or outside the circle),
    1 every unstable eigenspace reachable (PBH on the whole eigenspace), 2 not; ``unstable``
    (S, K) the count of unstable eigenvalues; ``margin`` (S, K) the smallest σ_min(WᴴB)/‖B‖
    over the unstable eigenspaces (inf where stable)."""
    rpms, kappas = np.asarray(rpms, dtype=float), np.asarray(kappas, dtype=float)
    status = np.zeros((len(rpms), len(kappas)), dtype=np.int8)
    unstable = np.zeros_like(status, dtype=np.int32)
    margin = np.full(status.shape, np.inf)
    for i, rpm in enumerate(rpms):
        for j, kappa in enumerate(kappas):
            G = lifted_control_model(plant, kappa, overlap, rpm, substeps)
            res = pbh_stabilizable(G.A, G.B, tolerance=tol)
            unstable[i, j] = res.unstable_eigenvalues.size
            if res.unstable_eigenvalues.size:
                margin[i, j] = float(np.min(res.controllability))
                status[i, j] = STABILISABLE if res.stabilizable else NOT_STABILISABLE
    return {"status": status, "unstable": unstable, "margin": margin}
