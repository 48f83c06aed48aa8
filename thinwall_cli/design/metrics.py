"""Time-response metrics for the tuning sweeps (ch. 7): overshoot, rise, settling, ripple."""
from __future__ import annotations

import numpy as np


def step_metrics(t, y, final: float = 1.0, band: float = 0.02) -> dict[str, float]:
    """Overshoot (fraction of the final value), 10–90 % rise time, settling time into ±band,
    and ripple: the total variation in excess of a monotone rise, |Σ|Δy|| − |y_end − y_0|,
    divided by |final| (0 for a monotone response; grows with every oscillation)."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    over = max(0.0, (y.max() - final) / abs(final))
    reached10 = np.flatnonzero(y >= 0.1 * final)
    reached90 = np.flatnonzero(y >= 0.9 * final)
    rise = t[reached90[0]] - t[reached10[0]] if reached90.size and reached10.size else np.inf
    outside = np.flatnonzero(np.abs(y - final) > band * abs(final))
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] + 1 < len(t):
        settle = t[outside[-1] + 1]
    else:
        settle = np.inf
    ripple = (np.sum(np.abs(np.diff(y))) - abs(y[-1] - y[0])) / abs(final)
    return {"overshoot": over, "rise_time": rise, "settling_time": settle, "ripple": ripple}


def decay_metrics(t, e, band: float = 0.02) -> dict[str, float]:
    """For an impulse response of the estimation error: peak |e|, settling time (last time
    |e| exceeds ``band`` of the peak), ripple (total variation / peak − 2, zero for a single
    hump), the integral of |e| divided by the peak (an effective duration) and the steepest
    slope divided by the peak (``max_slope``, 1/s: lower is smoother)."""
    t, e = np.asarray(t, dtype=float), np.asarray(e, dtype=float)
    peak = np.abs(e).max()
    if peak == 0:
        return {"peak": 0.0, "settling_time": 0.0, "ripple": 0.0, "duration": 0.0, "max_slope": 0.0}
    above = np.flatnonzero(np.abs(e) > band * peak)
    settle = t[min(above[-1] + 1, len(t) - 1)] - t[0]
    ripple = np.sum(np.abs(np.diff(e))) / peak - 2.0
    duration = np.sum(np.abs(e)) * (t[1] - t[0]) / peak
    slope = np.abs(np.diff(e)).max() / (t[1] - t[0]) / peak
    return {"peak": peak, "settling_time": settle, "ripple": max(ripple, 0.0), "duration": duration,
            "max_slope": slope}
