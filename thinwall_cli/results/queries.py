"""What a user reads off a stored lobe table: the absolute limit and the best speeds."""
from __future__ import annotations

import numpy as np

from thinwall_cli.results.store import ATTRS


def lobe_highlights(kappa_crit, best: int = 5) -> tuple[int, list[int]]:
    """Index of the absolute limit (the lowest finite κ_crit) and of the ``best`` highest
    lobe peaks, highest first: interior local maxima of the finite κ_crit over the speed grid
    (a grid end is no peak: the curve may go on rising beyond it, `rising_at_ends`)."""
    k = np.asarray(kappa_crit, dtype=float)
    finite = np.isfinite(k)
    kk = np.where(finite, k, np.inf)
    peaks = [j for j in range(1, len(k) - 1) if finite[j] and kk[j] >= kk[j - 1] and kk[j] >= kk[j + 1]]
    return int(np.argmin(np.where(finite, k, np.inf))), sorted(peaks, key=lambda j: -k[j])[:best]


def rising_at_ends(kappa_crit) -> list[int]:
    """The grid ends (0 and/or the last index) where the finite κ_crit rises toward the end
    and is higher than every interior peak: the best speed may lie beyond the range."""
    k = np.asarray(kappa_crit, dtype=float)
    if len(k) < 3:
        return []
    _, peaks = lobe_highlights(k, len(k))
    top = max((k[j] for j in peaks), default=-np.inf)
    out = []
    for end, nxt in ((0, 1), (len(k) - 1, len(k) - 2)):
        if np.isfinite(k[end]) and np.isfinite(k[nxt]) and k[end] > k[nxt] and k[end] > top:
            out.append(end)
    return out


def limit_at_range_end(kappa_crit, speed_rpm=None, at_rpm: float | None = None) -> int | None:
    """The grid end (0 or the last index) where the absolute limit (`lobe_highlights`) sits,
    on a grid of three or more speeds: the limit may be lower beyond the range. Given the
    speed the limit was found at between the grid speeds (``at_rpm``, a traced limit, on the
    grid ``speed_rpm``), only where that lies in the end's grid interval. None where the
    limit lies inside the range or no κ_crit is finite."""
    k = np.asarray(kappa_crit, dtype=float)
    if len(k) < 3 or not np.isfinite(k).any():
        return None
    i, _ = lobe_highlights(k, 0)
    if i not in (0, len(k) - 1):
        return None
    if at_rpm is not None:
        rpm = np.asarray(speed_rpm, dtype=float)
        lo, hi = sorted((rpm[i], rpm[1 if i == 0 else i - 1]))
        tol = 1e-9 * hi  # a traced limit at the grid speed itself is found there to rounding
        if not lo - tol <= at_rpm <= hi + tol:
            return None
    return i


def absolute_limit(kappa) -> int | None:
    """Index of the absolute stability limit, the lowest κ over the speeds (NaN entries, not
    computed or not certified, left out); None when every entry is NaN."""
    k = np.asarray(kappa, dtype=float)
    return None if np.isnan(k).all() else int(np.nanargmin(k))


def reported_limit(table: dict, positive: bool = False) -> tuple[float, float] | None:
    """(rpm, κ) of a lobe table's absolute limit as reported: the traced minimum where the
    table was traced, else the lowest computed and certified grid κ_crit (`absolute_limit`),
    with ``positive`` leaving out κ = 0 (unstable without cutting); None without a finite one."""
    attrs = table.get(ATTRS, {})
    if np.isfinite(attrs.get("traced_absolute_limit_kappa", np.nan)):
        return float(attrs["traced_absolute_limit_rpm"]), float(attrs["traced_absolute_limit_kappa"])
    k = np.where(_certified(table), np.asarray(table["kappa_crit"], dtype=float), np.nan)
    k = np.where(np.isfinite(k) & ((k > 0) if positive else True), k, np.nan)
    i = absolute_limit(k)
    return None if i is None else (float(table["speed_rpm"][i]), float(k[i]))


def _certified(table: dict) -> np.ndarray:
    """The speeds whose κ_crit was computed and certified."""
    return (np.asarray(table["status"]) >= 0) & np.asarray(table["certified"], dtype=bool)


def process_damping_speed(damped: dict, regenerative: dict, threshold: float = 0.01) -> float | None:
    """The speed (rpm) below which process damping matters, measured from a lobe table with
    it and its regenerative-only twin on the same grid: the highest speed where both are
    computed and certified and κ_crit with process damping exceeds the regenerative one by
    more than ``threshold`` (relative; stable to κ_max with it and not without counts as
    more). None where no speed differs that much (or the grids differ)."""
    rpm = np.asarray(damped["speed_rpm"], dtype=float)
    if not np.array_equal(rpm, np.asarray(regenerative["speed_rpm"], dtype=float)):
        return None
    ok = _certified(damped) & _certified(regenerative)
    a = np.asarray(damped["kappa_crit"], dtype=float)
    b = np.asarray(regenerative["kappa_crit"], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        more = np.where(np.isfinite(b) & (b > 0), a / b - 1.0 > threshold, np.isposinf(a) & ~np.isposinf(b))
    hits = np.flatnonzero(ok & more)
    return float(rpm[hits.max()]) if hits.size else None
