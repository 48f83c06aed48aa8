"""Certified boundary search in κ at one spindle speed.

The semi-discretized methods and the controllers' closed loops offer, at a speed, a
*monitor*: the multipliers of their own monodromy for a batch of κ (the exact method has its
own monitor of exact counts, `exact.search.count_search`). The search walks
κ ∈ [0, κ_max] in the parameter t = asinh(κ/κ_min) (linear near 0, logarithmic above κ_min)
and keeps an interval [t_a, t_b] only when

* the number of monitor multipliers outside the unit circle is the same at both ends, and
* no multiplier can reach the circle inside it to first order: for every multiplier at
  either end, the distance ||z| − 1| exceeds twice its speed |d|z|/dt| times the interval
  length (the speed from the multiplier's own sensitivity: the monitor is evaluated at κ and
  κ(1 + η) in the same batch and each eigenvalue matched to its perturbed copy).

Any other interval is halved until it is resolved or shorter than ``rtol`` in relative κ.
For the stable set (``crossings: edges``, the default) an interval unstable at both ends
needs only a reason its count cannot return to 0: the test above, or at each end some
multiplier outside the circle that cannot reach it inside (the same first-order test);
brackets between unstable counts are not edges and are neither narrowed nor resolved.
So a multiplier cannot cross the circle and return between two evaluations unless its
speed changes by more than a factor two inside an interval it was measured on — the stated
reason no window is skipped. Intervals whose counts differ are brackets; each holds at
least one crossing, which the model refines (by counts inside it: step control does not
reach into a bracket, so the first one, which holds κ_crit, is narrowed to 5 % in κ and
the later ones as far as the model's resolver needs: 5 % for the semi-discretized methods,
25 % for the exact one, which checks every gap between crossings by exact counts). Closest approaches (a multiplier within
``near_miss`` of the circle at a local minimum of its distance, with no count change) are
handed to the model too: the exact method checks each against the exact multipliers.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from thinwall_cli.parallel import activity


@dataclass(frozen=True)
class KappaScan:
    """κ range (N/m) and the search settings.

    ``points`` is the initial number of evaluations (the search refines from there);
    ``rtol`` the relative tolerance of each crossing; ``crossings``: ``"edges"`` (default)
    the edges of the stable set {κ : no multiplier outside the unit circle} up to
    ``kappa_max`` — inside an unstable interval the search only needs a reason the count
    cannot return to 0, not its crossings; ``"all"`` every crossing (the count function);
    ``"first"`` only the first loss of stability (the lobe)."""

    kappa_max: float
    kappa_min: float
    points: int = 40
    rtol: float = 1e-4
    near_miss: float = 0.05
    crossings: str = "edges"

    def __post_init__(self):
        if self.crossings not in ("edges", "all", "first"):
            raise ValueError(f"crossings must be 'edges', 'all' or 'first', got {self.crossings!r}")

    @property
    def first_only(self) -> bool:
        return self.crossings == "first"

    @property
    def every(self) -> bool:
        return self.crossings == "all"

    def parameter(self, kappa):
        return np.arcsinh(np.asarray(kappa, dtype=float) / self.kappa_min)

    def kappa(self, t):
        return self.kappa_min * np.sinh(np.asarray(t, dtype=float))


@dataclass(frozen=True)
class Bracket:
    """An interval of κ whose ends have ``count_lo`` and ``count_hi`` unstable monitor
    multipliers; ``theta`` the angle of the multiplier that crossed (from the monitor)."""

    kappa_lo: float
    kappa_hi: float
    count_lo: int
    count_hi: int
    theta: float


@dataclass(frozen=True)
class NearMiss:
    kappa: float
    multiplier: complex
    count: int


@dataclass
class Monitor:
    """Monitor multipliers at the evaluated κ (kept sorted by κ)."""

    kappas: list = field(default_factory=list)
    z: list = field(default_factory=list)
    speed: list = field(default_factory=list)  # d|z|/dt per multiplier
    resolved: bool = True  # False when the evaluation budget ran out before step control was met

    def counts(self) -> np.ndarray:
        return np.array([int(np.sum(np.abs(z) > 1.0)) for z in self.z])


class SpeedModel(Protocol):
    """What a stability model offers at one spindle speed (`StabilityModel.at_speed`): its
    certified search over [0, κ_max]."""

    def search(self, scan: KappaScan) -> "SpeedResult":
        """The crossings the scan asks for (`KappaScan.crossings`), certified."""


class MonitoredSpeed(SpeedModel, Protocol):
    """A speed model whose own multipliers are the monitor of `monitor_search`: its
    multipliers, how wide a bracket after the first its ``resolve`` can take
    (``later_width``, relative κ), and ``resolve``."""

    later_width: float

    def multipliers(self, kappas: np.ndarray) -> list[np.ndarray]:
        """Monitor multipliers for each κ of a batch."""

    def resolve(self, brackets: list[Bracket], near_misses: list[NearMiss], monitor: Monitor,
                scan: KappaScan) -> "SpeedResult":
        """The model's crossings from the monitor's brackets and near misses."""


class StabilityModel(Protocol):
    """A stability model of the cutting process: its ``method`` name and, per speed, a
    `SpeedModel`. Implemented by `Exact`, `SemiDiscretized` and `Isolated`."""

    method: str

    def at_speed(self, rpm: float) -> SpeedModel:
        ...


@dataclass(frozen=True)
class SpeedResult:
    """Crossings at one speed, ascending in κ, with the count of unstable multipliers at
    κ = 0 and after each crossing; ``certified`` when an exact count confirmed the first
    loss of stability; ``error_estimate`` the relative error of κ_crit where the method
    has one (NaN otherwise)."""

    crossings: np.ndarray
    directions: np.ndarray
    counts_after: np.ndarray
    count_at_zero: int
    thetas: np.ndarray
    certified: bool = True
    error_estimate: float = float("nan")
    evaluations: int = 0
    checked_to: float = float("nan")  # κ up to which the crossings are complete by exact counts

    @property
    def kappa_crit(self) -> float:
        if self.count_at_zero > 0:
            return 0.0
        lost = np.flatnonzero(self.counts_after > 0)
        return float(self.crossings[lost[0]]) if lost.size else float("inf")

    @property
    def theta_crit(self) -> float:
        lost = np.flatnonzero(self.counts_after > 0)
        return float(self.thetas[lost[0]]) if (self.count_at_zero == 0 and lost.size) else float("nan")


def _matched_speed(z: np.ndarray, z_pert: np.ndarray, dt: float) -> np.ndarray:
    """d|z|/dt of each multiplier from its nearest perturbed copy."""
    j = np.argmin(np.abs(z[:, None] - z_pert[None, :]), axis=1)
    return (np.abs(z_pert[j]) - np.abs(z)) / dt


def _held(z: np.ndarray, v: np.ndarray, L: float) -> bool:
    """Some multiplier outside the unit circle cannot reach it within L to first order (its
    distance exceeds twice its speed times L): the count stays above 0 there."""
    out = np.abs(z) > 1.0
    return bool(np.any(np.abs(z[out]) - 1.0 > 2.0 * np.abs(v[out]) * L))


def monitor_search(model: MonitoredSpeed, scan: KappaScan, max_rounds: int = 60,
                   eta: float = 1e-4, relevant: float = 0.3,
                   bracket_width: float = 0.05, max_evaluations: int = 800) -> tuple[list[Bracket], list[NearMiss], Monitor]:
    """Brackets and near misses of the monitor over [0, κ_max] (module docstring): the
    first bracket (the first loss of stability) is narrowed to ``bracket_width`` in
    relative κ, the later ones to the model's ``later_width``."""
    later_width = model.later_width
    mon = Monitor()
    t_max = float(scan.parameter(scan.kappa_max))

    def evaluate(ts):
        ts = np.asarray(ts, dtype=float)
        k = scan.kappa(ts)
        activity.report(f"monitor multipliers at {len(ts)} kappa in [{k.min():.4g}, {k.max():.4g}] N/m "
                        f"({len(mon.kappas)} evaluated so far)")
        dt = eta * np.maximum(1.0, ts)
        kp = scan.kappa(ts + dt)
        zs = model.multipliers(np.concatenate([k, kp]))
        for i, t in enumerate(ts):
            z, zp = zs[i], zs[len(ts) + i]
            keep = np.abs(z) > relevant
            mon.kappas.append(t)
            mon.z.append(z[keep])
            mon.speed.append(_matched_speed(z[keep], zp, dt[i]))

    evaluate(np.linspace(0.0, t_max, max(scan.points, 2)))  # starts at κ = 0 (resolvers read counts()[0])
    for _ in range(max_rounds):
        order = np.argsort(mon.kappas)
        ts = np.array(mon.kappas)[order]
        zs = [mon.z[i] for i in order]
        vs = [mon.speed[i] for i in order]
        counts = np.array([int(np.sum(np.abs(z) > 1.0)) for z in zs])
        # first_only: nothing above the first count change needs resolving
        change = np.flatnonzero(counts[1:] != counts[0])
        last = change[0] + 1 if scan.first_only and change.size else len(ts) - 1
        split = []
        for i in range(last):
            L = ts[i + 1] - ts[i]
            rel = L / np.tanh(max(ts[i + 1], 1e-12))  # relative κ width
            if rel < scan.rtol:
                continue
            steady = counts[i] == counts[i + 1] and not any(
                np.any(np.abs(np.abs(z) - 1.0) < 2.0 * np.abs(v) * L) for z, v in ((zs[i], vs[i]), (zs[i + 1], vs[i + 1])))
            if not scan.every and counts[i] > 0 and counts[i + 1] > 0:
                # unstable at both ends: only a return to 0 matters
                unsafe = not (steady or _held(zs[i], vs[i], L) and _held(zs[i + 1], vs[i + 1], L))
            elif counts[i] != counts[i + 1]:  # a bracket: the model refines it
                unsafe = rel > (bracket_width if i == change[0] else later_width)
            else:
                unsafe = not steady
            if unsafe:
                split.append(0.5 * (ts[i] + ts[i + 1]))
        if not split:
            break
        if len(mon.kappas) + len(split) > max_evaluations:
            mon.resolved = False
            break
        evaluate(split)
    order = np.argsort(mon.kappas)
    mon.kappas = [float(scan.kappa(mon.kappas[i])) for i in order]
    mon.z = [mon.z[i] for i in order]
    mon.speed = [mon.speed[i] for i in order]
    counts = mon.counts()
    brackets = []
    for i in np.flatnonzero(counts[:-1] != counts[1:]):
        if not scan.every and counts[i] > 0 and counts[i + 1] > 0:
            continue  # between unstable states: not an edge of the stable set
        a, b = mon.z[i], mon.z[i + 1]
        # the multiplier that crossed: the one nearest the circle at the upper end
        cand = b if b.size else a
        zc = cand[np.argmin(np.abs(np.abs(cand) - 1.0))]
        brackets.append(Bracket(mon.kappas[i], mon.kappas[i + 1], int(counts[i]), int(counts[i + 1]),
                                float(abs(np.angle(zc)))))
    dist = np.array([np.min(np.abs(np.abs(z) - 1.0)) if z.size else np.inf for z in mon.z])
    near = []
    for i in range(1, len(dist) - 1):
        if (dist[i] < scan.near_miss and dist[i] <= dist[i - 1] and dist[i] <= dist[i + 1]
                and counts[i - 1] == counts[i] == counts[i + 1] and (scan.every or counts[i] == 0)):
            z = mon.z[i]
            near.append(NearMiss(mon.kappas[i], complex(z[np.argmin(np.abs(np.abs(z) - 1.0))]), int(counts[i])))
    return brackets, near, mon
