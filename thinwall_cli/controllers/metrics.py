"""Time-response metrics for the tuning sweeps (ch. 7): overshoot, undershoot, ripple, rise, settling."""
from __future__ import annotations

import numpy as np


def step_metrics(t, y, final: float = 1.0, band: float = 0.02) -> dict[str, float]:
    """Metrics of a step response y(t) towards ``final`` (all relative to |final|):

    * ``overshoot``: how far the response goes beyond the final value, max(0, max u − 1);
    * ``undershoot``: how far it first goes the wrong way, max(0, −min u) (a
      non-minimum-phase dip);
    * ``ripple``: the total variation after the first peak, Σ|Δu| from the first local
      maximum that follows a rise (0 for a response that rises monotonically, an initial
      dip included; a single overshoot that then settles monotonically counts it once);
    * ``rise_time``: 10 % to 90 % of the final value, the crossings interpolated linearly;
    * ``settling_time``: the last time |u − 1| crosses ``band``, interpolated (inf if the
      response ends outside the band);

    with u = y / final."""
    t, u = np.asarray(t, dtype=float), np.asarray(y, dtype=float) / final
    over = max(0.0, u.max() - 1.0)
    under = max(0.0, -u.min())
    du = np.diff(u)
    rose = np.cumsum(du > 0) > 0
    peaks = np.flatnonzero((du < 0) & np.concatenate([[False], rose[:-1]]))  # falls after a rise
    ripple = float(np.sum(np.abs(du[peaks[0]:]))) if peaks.size else 0.0
    t10, t90 = _first_crossing(t, u, 0.1), _first_crossing(t, u, 0.9)
    rise = t90 - t10 if np.isfinite(t10) and np.isfinite(t90) else np.inf
    dev = np.abs(u - 1.0)
    outside = np.flatnonzero(dev > band)
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] + 1 < len(t):
        i = outside[-1]
        settle = t[i] + (dev[i] - band) / (dev[i] - dev[i + 1]) * (t[i + 1] - t[i])
    else:
        settle = np.inf
    return {"overshoot": over, "undershoot": under, "ripple": ripple, "rise_time": rise, "settling_time": settle}


def _first_crossing(t, u, level: float) -> float:
    """The first time u reaches ``level`` from below, interpolated; inf if never."""
    above = np.flatnonzero(u >= level)
    if not above.size:
        return np.inf
    i = above[0]
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - u[i - 1]) / (u[i] - u[i - 1]) * (t[i] - t[i - 1]))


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
