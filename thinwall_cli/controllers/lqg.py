"""LQG control of the lifted tube (ch. 4): LQR state feedback (4.4, 4.5) on a steady-state
Kalman filter (4.1–4.3), designed on the scaled, minimally realised lifted model at one
speed and a target κ, and the κ range over which the fixed controller keeps the closed loop
stable — on the design model, on a plant with more modes (spillover, 4.2) and on finer
semi-discretizations of the plant with the same 18 samples per revolution.

The controller is an input–output object (discrete, dt = one revolution): at the start of a
revolution it reads the 18 scaled tool-sensor readings of the revolution just completed and
returns the 18 scaled actuator forces of this one (ch. 4: "after each revolution … the
sensor readings are fed back to the controller who generates the control outputs for the
next revolution"). So it uses the filtered estimate x̂(i|i) = x̂(i|i−1) + M(y − C x̂(i|i−1)),
M = P Cᵀ (C P Cᵀ + V)⁻¹, not the one-step predictor (which would add a revolution of delay):

    u = −K x̂(i|i),   x̂(i+1|i) = A x̂(i|i) + B u,

i.e. state ξ = x̂(i|i−1), A_c = (A − BK)(I − MC), B_c = (A − BK)M, C_c = −K(I − MC),
D_c = −KM. It can be closed around any realisation of any plant with the same signals and
scaling. Riccati solutions are checked: the closed-loop spectral radius of the design and the DARE
residual, since python-control's dare/dlqr can return without error on a pair that is not
stabilisable.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import control
import numpy as np
import scipy.linalg as sla

from thinwall_cli.controllers.lifted import (
    ControlModel,
    control_model,
    lifted_control_model,
)
from thinwall_cli.errors import DesignFailed, NoSteadyState
from thinwall_cli.methods.exact.search import ExactSpeed
from thinwall_cli.methods.monitored import OwnMonitor
from thinwall_cli.methods.search import KappaScan
from thinwall_cli.plant.periodic import PeriodicPlant


@dataclass(frozen=True)
class Weights:
    """LQR: Q = q_y CᵀC + q_x I on the model state, R = r I on the scaled forces. Kalman:
    process noise on the inputs (G = B) with covariance w I, sensor noise v I."""

    q_y: float = 1.0
    q_x: float = 1e-6
    r: float = 1e-2
    w: float = 1.0
    v: float = 1e-2
    q_i: float = 1.0  # on the integrator states (integral action only)


@dataclass(frozen=True)
class Controller:
    """The LQG controller (scaled signals) and its design data."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    K: np.ndarray
    M: np.ndarray              # Kalman filter gain (the predictor gain is A M)
    design_rho: float          # closed-loop spectral radius on the design model
    riccati_residual: float    # max relative DARE residual of the two solves
    model: ControlModel

    @property
    def states(self) -> int:
        return self.A.shape[0]

    def system(self) -> control.StateSpace:
        return control.ss(self.A, self.B, self.C, self.D, dt=self.dt)


def _dare(A, B, Q, R):
    """Stabilising DARE solution and its gain, with the relative residual."""
    Q, R = 0.5 * (Q + Q.T), 0.5 * (R + R.T)  # exactly symmetric
    P = sla.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    res = _dare_residual(A, B, Q, P, K)
    for _ in range(3):  # Newton (Hewer) steps where the Schur solve is inaccurate (fine design models)
        if res <= 1e-10:
            break
        Ak = A - B @ K
        P1 = sla.solve_discrete_lyapunov(Ak.T, Q + K.T @ R @ K)
        P1 = 0.5 * (P1 + P1.T)
        K1 = np.linalg.solve(R + B.T @ P1 @ B, B.T @ P1 @ A)
        r1 = _dare_residual(A, B, Q, P1, K1)
        if not r1 < res:
            break
        P, K, res = P1, K1, r1
    return P, K, res


def _dare_residual(A, B, Q, P, K) -> float:
    res = A.T @ P @ A - P - A.T @ P @ B @ K + Q
    return float(np.abs(res).max() / max(np.abs(P).max(), 1e-300))


def design_lqg(plant: PeriodicPlant, kappa: float, overlap: float, rpm: float,
               weights: Weights = Weights(), substeps: int = 1, integral: bool = False) -> Controller:
    """LQR on a steady-state Kalman filter for the lifted model at the target κ (N/m) and
    ``rpm``, with the LQG weights of `Weights` (scaled model).

    ``integral``: integral action in the lifted domain (ch. 4.3): one integrator per reading,
    x_i⁺ = x_i + y, held by the controller (so not estimated); the LQR runs on the model
    augmented with them, Q += q_i I on x_i, giving u = −K_x x̂(i|i) − K_i x_i. In steady state
    the integrators force every reading, i.e. the cut surface, to zero offset.

    Raises
    ------
    DesignFailed
        If the designed closed loop is not stable (ρ ≥ 1) or a Riccati residual is large.
    """
    cm = control_model(plant, kappa, overlap, rpm, substeps)
    M = cm.minimal
    A, B, C = np.asarray(M.A), np.asarray(M.B), np.asarray(M.C)
    n, q = A.shape[0], C.shape[0]
    Q = weights.q_y * C.T @ C + weights.q_x * np.eye(n)
    if integral:
        Aa = np.block([[A, np.zeros((n, q))], [C, np.eye(q)]])
        Ba = np.vstack([B, np.zeros((q, B.shape[1]))])
        _, Ka, r1 = _dare(Aa, Ba, sla.block_diag(Q, weights.q_i * np.eye(q)), weights.r * np.eye(B.shape[1]))
        K, Ki = Ka[:, :n], Ka[:, n:]
    else:
        _, K, r1 = _dare(A, B, Q, weights.r * np.eye(B.shape[1]))
    Mk, r2 = _kalman(A, B, C, weights)
    ABK, IMC = A - B @ K, np.eye(n) - Mk @ C
    if integral:  # controller state [ξ; x_i]
        Ac = np.block([[ABK @ IMC, -B @ Ki], [np.zeros((q, n)), np.eye(q)]])
        ctrl = Controller(Ac, np.vstack([ABK @ Mk, np.eye(q)]), np.hstack([-K @ IMC, -Ki]), -K @ Mk, M.dt,
                          np.hstack([K, Ki]), Mk, np.nan, max(r1, r2), cm)
    else:
        ctrl = Controller(ABK @ IMC, ABK @ Mk, -K @ IMC, -K @ Mk, M.dt, K, Mk, np.nan, max(r1, r2), cm)
    return _checked(ctrl, "LQG", rpm, kappa, r1, r2)


def _kalman(A, B, C, weights: Weights):
    """Steady-state Kalman filter gain M = P Cᵀ (C P Cᵀ + V)⁻¹ (input noise w B Bᵀ + q_x I,
    sensor noise v I) and the DARE residual."""
    n, q = A.shape[0], C.shape[0]
    V = weights.v * np.eye(q)
    P, _, res = _dare(A.T, C.T, weights.w * B @ B.T + weights.q_x * np.eye(n), V)  # a priori covariance
    return np.linalg.solve(C @ P @ C.T + V, C @ P).T, res


def _checked(ctrl: Controller, what: str, rpm: float, kappa: float, r1: float, r2: float) -> Controller:
    rho = float(np.abs(np.linalg.eigvals(closed_loop(ctrl.model.minimal, ctrl))).max())
    if rho >= 1.0 or max(r1, r2) > 1e-6:
        raise DesignFailed(f"{what} design at {rpm:g} rpm, kappa = {kappa:g}: closed-loop rho = {rho:.6f}, "
                              f"Riccati residuals {r1:.1e}, {r2:.1e}")
    return replace(ctrl, design_rho=rho, riccati_residual=max(r1, r2))


@dataclass(frozen=True)
class SettlingWeights:
    """The output-derivative weights of (4.6) / table 4.1, for the unscaled signals (y in m,
    u in N, the integrator state in m·s): W1 on y, W2 on dy/dt, W3 on d²y/dt², R on u, R_d on
    du/dt, q_i on the integrator of y; derivatives in the delta domain of the lift (Δ = one
    revolution)."""

    W1: float = 6e5
    W2: float = 2e-2
    W3: float = 2e-3
    R: float = 1e-4
    R_d: float = 1e-4
    q_i: float = 2.1e9


def design_settling(plant: PeriodicPlant, kappa: float, overlap: float, rpm: float,
                    tuning: SettlingWeights = SettlingWeights(), weights: Weights = Weights(),
                    substeps: int = 1, force_scale: float = 1.0) -> Controller:
    """The fast-settling controller of ch. 4.3 (fig 4.5): the output-derivative LQR of ch. 6
    (`tuning.output_derivative_lqr`, delta domain, Δ = one revolution) on the lifted model
    with an integrator on the readings (ρx_i = −y) and the force as a state (v = ρu the new
    input), cost (4.6); the state from the Kalman filter of `design_lqg` (``weights``).

    The weights are for unscaled signals and are mapped to the scaled model exactly
    (W_j s_y², R s_u², q_i s_y²). The law is v = −K̃ [x̂(i|i); x_i; u], u⁺ = u + Δv: the force
    of a revolution is fixed one revolution ahead (u is a state of (4.6)), so the controller
    has D = 0 and state [ξ = x̂(i|i−1); x_i; u]."""
    from thinwall_cli.controllers.tuning import (
        delta_from_z,
        output_derivative_lqr,
        with_integrator,
    )

    cm = control_model(plant, kappa, overlap, rpm, substeps, force_scale)
    G = cm.minimal
    A, B, C, dt = np.asarray(G.A), np.asarray(G.B), np.asarray(G.C), float(G.dt)
    n, m, q = A.shape[0], B.shape[1], C.shape[0]
    sy, su = cm.output_scale, cm.force_scale
    Ad, Bd = delta_from_z(A, B, dt)
    Aa, Ba, Ca, _ = with_integrator(Ad, Bd, C)
    Q0 = sla.block_diag(np.zeros((n, n)), tuning.q_i * sy**2 * np.eye(q))
    gain = output_derivative_lqr(Aa, Ba, Ca, Q0, [tuning.R * su**2], tuning.R_d * su**2,
                                 np.array([tuning.W1, tuning.W2, tuning.W3]) * sy**2, output_order=2,
                                 input_order=1, dt=dt)
    Kx, Ki, Ku = gain.K[:, :n], gain.K[:, n:n + q], gain.K[:, n + q:]
    Mk, r2 = _kalman(A, B, C, weights)
    IMC = np.eye(n) - Mk @ C
    Ac = np.block([[A @ IMC, np.zeros((n, q)), B],
                   [np.zeros((q, n)), np.eye(q), np.zeros((q, m))],
                   [-dt * Kx @ IMC, -dt * Ki, np.eye(m) - dt * Ku]])
    Bc = np.vstack([A @ Mk, -dt * np.eye(q), -dt * Kx @ Mk])
    Cc = np.hstack([np.zeros((m, n + q)), np.eye(m)])
    ctrl = Controller(Ac, Bc, Cc, np.zeros((m, q)), dt, gain.K, Mk, np.nan, np.nan, cm)
    return _checked(ctrl, "settling", rpm, kappa, gain.residual, r2)


def closed_loop(plant_lift: control.StateSpace, ctrl: Controller) -> np.ndarray:
    """The closed-loop state matrix of a lifted plant (scaled signals) and the controller:
    u = C_c ξ + D_c y, y = C x."""
    A, B, C = (np.asarray(x) for x in (plant_lift.A, plant_lift.B, plant_lift.C))
    B = B[:, :ctrl.C.shape[0]]  # the actuator inputs (a disturbance block, if any, is open)
    return np.block([[A + B @ ctrl.D @ C, B @ ctrl.C], [ctrl.B @ C, ctrl.A]])


@dataclass(frozen=True)
class _ClosedLoopSpeed(OwnMonitor):
    """The closed loop at one speed as a `search.SpeedModel`: its own monodromy (the
    closed-loop map over a revolution) is the monitor, refined like the SDM's."""

    plant: PeriodicPlant
    ctrl: Controller
    overlap: float
    rpm: float
    substeps: int

    def multipliers(self, kappas):
        ys = self.ctrl.model.output_scale
        return [np.linalg.eigvals(closed_loop(lifted_control_model(self.plant, k, self.overlap, self.rpm,
                                                                   self.substeps, y_scale=ys), self.ctrl))
                for k in np.asarray(kappas, dtype=float)]


@dataclass(frozen=True)
class KappaRange:
    """The κ interval (N/m) over which the closed loop is stable: the one that contains the
    target (``stable_at_target``), or else the highest stable one below it (a controller that
    does not stabilise this plant at the target: the user still learns where it works).
    ``low`` is 0 when stable down to κ = 0, ``high`` inf when stable to κ_max, both NaN when
    the closed loop is stable nowhere below the target; ``certified`` as the search's."""

    low: float
    high: float
    stable_at_target: bool
    crossings: np.ndarray
    directions: np.ndarray
    certified: bool = True
    stable: tuple = ()  # the whole stable set on [0, κ_max] searched: (low, high) intervals

    def covers(self, lo: float, hi: float) -> bool:
        """Stable at the target and over all of [lo, hi] (N/m)."""
        return bool(self.stable_at_target and self.low <= lo and self.high >= hi)

    def group(self, **attrs) -> dict:
        """The result-file group of the range (docs/result-file.md)."""
        return {"low": self.low, "high": self.high, "crossings": self.crossings, "directions": self.directions,
                "stable_set": np.array(self.stable, dtype=float).reshape(-1, 2),
                "@attrs": {"stable_at_target": self.stable_at_target, "certified": self.certified, **attrs}}


def kappa_range(plant: PeriodicPlant, ctrl: Controller, target: float, overlap: float, rpm: float,
                scan: KappaScan, substeps: int = 1) -> KappaRange:
    """The stable κ interval of the fixed controller on ``plant`` around ``target``, by the
    certified search (search.py) on the closed loop's multipliers over [0, κ_max]."""
    return stable_interval(_ClosedLoopSpeed(plant, ctrl, overlap, rpm, substeps), target, scan)


def plant_range(plant: PeriodicPlant, ctrl, target: float, overlap: float, rpm: float,
                scan: KappaScan) -> KappaRange:
    """The stable κ interval of the fixed controller on the plant itself: the exact closed
    loop of the DDE and the sampled lifted controller (methods/exact/closed_loop.py: no
    discretization of the plant; the readings at the start of each pass and the forces held
    over it, as in the design model), by the exact method's certified count search.
    ``ctrl`` has A, B, C, D in scaled signals and ``model`` (or y_scale, force_scale)."""
    from thinwall_cli.methods.exact.closed_loop import ClosedLoopProblem

    speed = ExactSpeed(ClosedLoopProblem.from_plant(plant, 60.0 / rpm, overlap, ctrl))  # the exact lobes' count search
    if scan.crossings == "first" or not 0 < target < scan.kappa_max:
        return stable_interval(speed, target, scan)
    # A count here is ~4x an open-loop one (methods/exact/closed_loop.py), so the search covers only what the range needs:
    # stable from 0 to a first loss of stability above the target (the common case: the
    # first-crossing search certifies it); else the stable set up to the target, which fixes
    # the range when the loop is unstable at the target (the highest stable interval below
    # it); only a loop stable at the target but not from 0 needs the search above it.
    first = stable_interval(speed, target, replace(scan, crossings="first"))
    if first.stable_at_target and first.low == 0.0:
        return first
    below = stable_interval(speed, target, replace(scan, kappa_max=target))
    if not below.stable_at_target and not (below.high >= target):  # unstable at the target
        return below
    return stable_interval(speed, target, scan)


def stable_interval(speed, target: float, scan: KappaScan) -> KappaRange:
    """`KappaRange` around ``target`` from the certified search on any closed loop offering
    `search.SpeedModel` with its own monitor (`monitored.OwnMonitor`, which
    narrows every bracket to 5 %: either edge of the range can be any crossing)."""
    res = speed.search(scan)
    ks, counts = np.asarray(res.crossings, dtype=float), np.asarray(res.counts_after, dtype=int)
    edges = np.concatenate([[0.0], ks, [np.inf]])
    level = np.concatenate([[res.count_at_zero], counts])  # count on (edges[i], edges[i + 1])
    stable = [(edges[i], edges[i + 1]) for i in range(len(level)) if level[i] == 0]
    hit = [iv for iv in stable if iv[0] <= target < iv[1]]
    below = [iv for iv in stable if iv[1] <= target]
    low, high = hit[0] if hit else (below[-1] if below else (np.nan, np.nan))
    return KappaRange(float(low), float(high), bool(hit), ks, np.asarray(res.directions, dtype=int),
                      bool(res.certified), tuple((float(a), float(b)) for a, b in stable))


def edge_disagreement(model: KappaRange, exact: KappaRange, target: float) -> float:
    """How far a controller's range on its design model is from its range on the exact
    closed loop: the larger difference of the two edges nearest the target (low, high),
    relative to the exact upper edge (the target where the loop is stable nowhere). 0 when
    both are stable nowhere; inf when one is and the other is not."""
    a, b = np.array([model.low, model.high]), np.array([exact.low, exact.high])
    if np.isnan(a).all() and np.isnan(b).all():
        return 0.0
    if np.isnan(a).any() or np.isnan(b).any():
        return float("inf")
    scale = b[1] if np.isfinite(b[1]) and b[1] > 0 else target
    return float(np.where(a == b, 0.0, np.abs(a - b)).max() / scale)


@dataclass(frozen=True)
class ResolvedDesign:
    """`resolved_design`'s answer: the design model's steps per pass chosen, its controller,
    the controller's range on that design model and on the exact closed loop, whether they
    agreed to the tolerance, and every resolution tried as rows (m, design-model low, high,
    exact low, high, disagreement; NaN and inf where the design failed), and the tolerance."""

    substeps: int
    controller: Controller
    design_range: KappaRange
    plant_range: KappaRange
    agreed: bool
    trials: np.ndarray
    tolerance: float = 0.01

    @property
    def disagreement(self) -> float:
        """`edge_disagreement` of the chosen resolution (its row of ``trials``)."""
        return float(self.trials[self.trials[:, 0] == self.substeps, 5][0])


def resolved_design(plant: PeriodicPlant, target: float, overlap: float, rpm: float, scan: KappaScan,
                    weights: Weights = Weights(), tol: float = 0.01, ladder=(1, 2, 4, 8),
                    known: dict | None = None, design=None) -> ResolvedDesign:
    """``design_substeps: auto``: the LQG designed on the lifted model resolved m = 1, 2, 4, 8
    steps per pass (the controller's 18 samples unchanged), the smallest m whose controller's
    range on its own design model agrees with its range on the exact closed loop of the
    plant to ``tol`` at the edges nearest the target (`edge_disagreement`): the design model
    then predicts the loop it was designed for, so the design is the plant's answer, not
    the discretization's. A design that fails (ρ ≥ 1, Riccati) is skipped; when none agrees
    the closest is returned with ``agreed`` False. ``known`` maps m to an already computed
    (controller, design-model range, exact range) (the published m = 1 of `thinwall design`);
    ``design(m)`` designs at m steps per pass (default: `design_lqg` with ``weights``; the
    settling design passes its own)."""
    known, rows, best = known or {}, [], None
    for m in ladder:
        if m in known:
            ctrl, model, exact = known[m]
        else:
            try:
                ctrl = (design or (lambda k: design_lqg(plant, target, overlap, rpm, weights, substeps=k)))(m)
            except ArithmeticError:
                rows.append((m, np.nan, np.nan, np.nan, np.nan, np.inf))
                continue
            model = kappa_range(plant, ctrl, target, overlap, rpm, scan, m)
            exact = plant_range(plant, ctrl, target, overlap, rpm, scan)
        dis = edge_disagreement(model, exact, target)
        rows.append((m, model.low, model.high, exact.low, exact.high, dis))
        if best is None or dis < best[0]:
            best = (dis, m, ctrl, model, exact)
        if dis <= tol:
            break
    if best is None:
        raise DesignFailed(f"LQG design at {rpm:g} rpm, kappa = {target:g}: no resolution {list(ladder)} gives a design")
    dis, m, ctrl, model, exact = best
    return ResolvedDesign(m, ctrl, model, exact, bool(dis <= tol), np.array(rows, dtype=float), tol)


def _forced_loop(plant, ctrl, kappa, overlap, rpm, static_force, substeps):
    """The closed loop x⁺ = A x + b under F_c0 on every pass, and the lift G it closes."""
    G = lifted_control_model(plant, kappa, overlap, rpm, substeps, y_scale=ctrl.model.output_scale,
                             disturbance=True)
    k = ctrl.C.shape[0]
    Bd = np.vstack([np.asarray(G.B)[:, k:], np.zeros((ctrl.states, k))])
    return G, closed_loop(G, ctrl), Bd @ np.full(k, static_force / ctrl.model.force_scale)


def cut_surface(plant: PeriodicPlant, ctrl: Controller, kappa: float, overlap: float, rpm: float,
                static_force: float, substeps: int = 1) -> np.ndarray:
    """Steady offset (m) of the cut surface at the k element positions (fig 4.4): the wall's
    displacement under the tool as it cuts each element, once the closed loop has settled
    under the constant cutting force F_c0 = ``static_force`` (N) on every pass, at κ (N/m).
    Positive: the wall pushed away from the tool (material left)."""
    G, A, b = _forced_loop(plant, ctrl, kappa, overlap, rpm, static_force, substeps)
    rho = np.abs(np.linalg.eigvals(A)).max()
    if rho >= 1:
        raise NoSteadyState(f"the closed loop is unstable at kappa = {kappa:g} (rho = {rho:.4f}): no steady cut")
    z = np.linalg.solve(np.eye(A.shape[0]) - A, b)
    return np.asarray(G.C) @ z[:G.nstates] * ctrl.model.output_scale


def response(plant: PeriodicPlant, ctrl: Controller, kappa: float, overlap: float, rpm: float,
             static_force: float, revolutions: int, substeps: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The closed loop from rest after F_c0 = ``static_force`` (N) is applied on every pass
    from revolution 0 (fig 4.5): the tool-sensor readings y (m), shape (revolutions + 1, k),
    row i read during revolution i − 1 (row 0: at rest), and the actuator forces (N),
    shape (revolutions, k)."""
    G, A, b = _forced_loop(plant, ctrl, kappa, overlap, rpm, static_force, substeps)
    n, C = G.nstates, np.asarray(G.C)
    z = np.zeros(A.shape[0])
    ys, us = [C @ z[:n]], []
    for _ in range(revolutions):
        us.append(ctrl.C @ z[n:] + ctrl.D @ ys[-1])
        z = A @ z + b
        ys.append(C @ z[:n])
    return np.array(ys) * ctrl.model.output_scale, np.array(us) * ctrl.model.force_scale


def plant_response(plant: PeriodicPlant, ctrl: Controller, kappa: float, overlap: float, rpm: float,
                   static_force: float, revolutions: int, start: int = 4, tol: float = 0.01,
                   max_substeps: int = 16) -> tuple[np.ndarray, np.ndarray, int, float]:
    """`response` on the plant resolved until it stops changing: m = ``start``, 2 ``start``, …
    sub-steps per pass (the controller's samples unchanged) until the readings change by less
    than ``tol`` × their largest value from m/2 to m, or ``max_substeps``. Returns y, u, the m
    used and the last relative change (≥ ``tol`` where it never stopped changing, as a
    diverging response does; inf where it overflows)."""
    y, u = response(plant, ctrl, kappa, overlap, rpm, static_force, revolutions, start)
    m, change = start, float("inf")
    while m < max_substeps:
        y2, u2 = response(plant, ctrl, kappa, overlap, rpm, static_force, revolutions, 2 * m)
        with np.errstate(over="ignore", invalid="ignore"):
            peak = np.abs(y2).max()
            change = float(np.abs(y2 - y).max() / peak) if np.isfinite(peak) and peak > 0 else float("inf")
        y, u, m = y2, u2, 2 * m
        if change < tol:
            break
    return y, u, m, change


@dataclass(frozen=True)
class SettlingTuning:
    """`tune_settling`'s answer: the weights reached, their settling time on the plant (s),
    whether it meets the target, and every trial as (knob index into ``KNOBS``, value, settling
    time; inf where it does not settle or the design fails)."""

    weights: SettlingWeights
    settling_s: float
    met: bool
    trials: np.ndarray

    KNOBS = ("R", "R_d", "W1", "W2", "W3")


def tune_settling(plant: PeriodicPlant, kappa: float, overlap: float, rpm: float, start: SettlingWeights,
                  weights: Weights, target_s: float, static_force: float, revolutions: int, band: float,
                  substeps: int = 1, plant_substeps: int = 8,
                  factors=(0.1, 0.01, 1e-3, 1e-4, 10.0, 100.0)) -> SettlingTuning:
    """``settling.target_s``: the ch. 6 output-derivative knobs tuned until the settling time
    on the plant (the response on the plant with ``plant_substeps`` sub-steps per pass, the
    controller designed on ``substeps``) meets ``target_s``. One knob at a time in the order
    R, R_d, W1, W2, W3 (cheaper force first: on our arm the slow mode is the force building up,
    docs/methods/lqg.md), each tried at ``factors`` × its current value and set to the best;
    stops as soon as the target is met, else returns the best reached."""
    T = 60.0 / rpm
    t = np.arange(revolutions + 1) * T

    def settle(w: SettlingWeights) -> float:
        try:
            c = design_settling(plant, kappa, overlap, rpm, w, weights, substeps)
        except (ArithmeticError, np.linalg.LinAlgError, ValueError):
            return float("inf")
        y, _ = response(plant, c, kappa, overlap, rpm, static_force, revolutions, plant_substeps)
        with np.errstate(over="ignore", invalid="ignore"):
            return settling_time(t, y, band) if np.isfinite(y).all() else float("inf")

    best, best_s, rows = start, settle(start), []
    for knob, name in enumerate(SettlingTuning.KNOBS):
        if best_s <= target_s:
            break
        base = getattr(best, name)
        for f in factors:
            w = replace(best, **{name: base * f})
            s = settle(w)
            rows.append((knob, base * f, s))
            if s < best_s:
                best, best_s = w, s
            if best_s <= target_s:
                break
    return SettlingTuning(best, best_s, bool(best_s <= target_s), np.array(rows, dtype=float).reshape(-1, 3))


def settling_time(t: np.ndarray, y: np.ndarray, band: float = 0.02) -> float:
    """The last time (interpolated) any of the signals y (len(t), …) is farther from zero
    than ``band`` × its largest value over the record; inf if the record ends outside."""
    dev = np.abs(np.asarray(y, dtype=float)).reshape(len(t), -1).max(axis=1)
    limit = band * dev.max()
    out = np.flatnonzero(dev > limit)
    if out.size == 0:
        return float(t[0])
    i = out[-1]
    if i + 1 == len(t):
        return float("inf")
    return float(t[i] + (dev[i] - limit) / (dev[i] - dev[i + 1]) * (t[i + 1] - t[i]))


@dataclass(frozen=True)
class ControlledLimit:
    """`controlled_limit`'s answer at one speed: ``kappa`` the deepest cut (N/m) found, i.e.
    the highest E such that an LQG of the family is stable on all of [0, E] on the exact
    closed loop (inf: stable to the scan's κ_max; NaN: no design tried is stable near 0);
    ``target`` the κ_t that controller was designed for; ``bracket`` the targets either side
    of it at which the search stopped (their edges are lower); ``controller`` and ``range``
    (its whole stable set on the plant, windows above included) of the best design;
    ``tried`` every (κ_t, E) in the order evaluated; ``bounded`` the targets whose E was
    shown below the best so far by one certified count (unstable at that best): their E in
    ``tried`` is that best, an upper bound."""

    kappa: float
    target: float
    bracket: tuple
    controller: Controller | None
    range: KappaRange | None
    tried: tuple
    bounded: tuple = ()


def controlled_limit(plant: PeriodicPlant, overlap: float, rpm: float, scan: KappaScan, start: float,
                     weights: Weights = Weights(), substeps: int = 1, rtol: float = 0.01,
                     factor: float = 1.5, whole: bool = True) -> ControlledLimit:
    """The controlled lobe at one speed: how deep the LQG family (``weights``,
    design model ``substeps`` steps per pass, one controller per target κ_t) lets a user cut
    with the controller switched on before the tool touches the part. Each target tried
    gives E(κ_t), the first loss of stability from κ = 0 of its controller on the exact
    closed loop of the plant (`stable_interval`'s certified first-crossing search; 0 when
    unstable near 0 or not certified); the answer is the largest E found.

    E is not monotone in κ_t, and "E(κ_t) ≥ κ_t" (a design that holds its own target) is a
    knife edge: on the tube at 2400 rpm E(κ_t) ≈ 0.99-0.997 κ_t from 6.3e4 to 9.4e4 N/m,
    with holding targets at 6.24e4 and 8.32e4 and none between. So E itself is maximised:
    from ``start`` (the uncontrolled κ_crit) a ladder of targets ×``factor`` upward while E
    improves (downward when the first step up does not), then golden-section search in log
    κ_t between the ladder neighbours of the best target until they are within 1 + rtol. A
    local maximum of the targets tried: a lower bound of what the family can do, each value
    certified, not a proof that no other target does better."""
    from thinwall_cli.methods.exact.closed_loop import ClosedLoopProblem
    from thinwall_cli.methods.exact.search import ExactSpeed

    tried, designs, bounded = {}, {}, []
    first = replace(scan, crossings="first")

    def unstable_at(problem, kappa: float) -> bool:
        try:
            return problem.unstable_count(kappa).count > 0
        except ArithmeticError:  # unresolved: decide by the search
            return False

    def edge(kt: float) -> float:
        if kt not in tried:
            try:
                ctrl = design_lqg(plant, kt, overlap, rpm, weights, substeps)
            except (ArithmeticError, np.linalg.LinAlgError, ValueError):  # no stabilising design at κ_t
                tried[kt] = 0.0
                return 0.0
            problem = ClosedLoopProblem.from_plant(plant, 60.0 / rpm, overlap, ctrl)
            best = max(tried.values(), default=0.0)
            if best > 0.0 and unstable_at(problem, best):
                # E(κ_t) < best: one count decides every comparison the search makes (a target
                # is kept only when its E beats the best), so the first crossing is not needed
                tried[kt] = best
                bounded.append(kt)
                return best
            if unstable_at(problem, 0.0):  # unstable in free air: no cut is safe to start
                tried[kt] = 0.0
                return 0.0
            speed = ExactSpeed(problem)
            r = stable_interval(speed, 0.0, first)
            tried[kt] = float(r.high) if r.certified and r.low == 0.0 and r.stable_at_target else 0.0
            designs[kt] = (ctrl, speed)
        return tried[kt]

    lo_k, hi_k = scan.kappa_min, scan.kappa_max
    b = float(np.clip(start, lo_k, hi_k)) if np.isfinite(start) and start > 0 else hi_k
    ends = {}  # the ladder rung above (1) / below (-1) the best at which E stopped improving
    for side, step in ((1, factor), (-1, 1.0 / factor)):  # up while E improves; down if not up
        while np.isfinite(edge(b)):
            nxt = float(np.clip(b * step, lo_k, hi_k))
            if nxt == b:
                break
            if edge(nxt) <= edge(b) and (side > 0 or edge(b) > 0):  # (down: on while none holds near 0)
                ends[side] = nxt
                break
            b = nxt
        if len(tried) > 2 or not np.isfinite(edge(b)):
            break
    a, c = ends.get(-1, max(b / factor, lo_k)), ends.get(1, min(b * factor, hi_k))
    g = (np.sqrt(5.0) - 1.0) / 2.0
    la, lb, lc = np.log(a), np.log(b), np.log(c)
    while np.isfinite(edge(b)) and lc - la > np.log1p(rtol) and edge(b) > 0:
        # golden section on log κ_t: probe the larger side of b
        x = lb + (1 - g) * (lc - lb) if lc - lb > lb - la else lb - (1 - g) * (lb - la)
        if edge(float(np.exp(x))) > edge(b):
            la, lc = (lb, lc) if x > lb else (la, lb)
            lb, b = x, float(np.exp(x))
        else:
            la, lc = (la, x) if x > lb else (x, lc)
    if edge(b) <= 0.0:
        return ControlledLimit(float("nan"), float("nan"), (a, c), None, None, tuple(tried.items()), tuple(bounded))
    ctrl, speed = designs[b]
    stable = stable_interval(speed, 0.0, replace(scan, crossings="edges")) if whole else None
    return ControlledLimit(edge(b), b, (float(np.exp(la)), float(np.exp(lc))), ctrl, stable, tuple(tried.items()),
                           tuple(bounded))
