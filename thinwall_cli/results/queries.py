"""What a user reads off a stored lobe table: the absolute limit and the best speeds."""
from __future__ import annotations

import numpy as np


def lobe_highlights(kappa_crit, best: int = 5) -> tuple[int, list[int]]:
    """Index of the absolute limit (the lowest finite κ_crit) and of the ``best`` highest
    lobe peaks (local maxima of the finite κ_crit over the speed grid), highest first."""
    k = np.asarray(kappa_crit, dtype=float)
    finite = np.isfinite(k)
    kk = np.where(finite, k, np.inf)
    last = len(k) - 1
    peaks = [j for j in range(len(k)) if finite[j] and kk[j] >= kk[max(j - 1, 0)] and kk[j] >= kk[min(j + 1, last)]]
    return int(np.argmin(np.where(finite, k, np.inf))), sorted(peaks, key=lambda j: -k[j])[:best]


def absolute_limit(kappa) -> int | None:
    """Index of the absolute stability limit, the lowest κ over the speeds (NaN entries, not
    computed or not certified, left out); None when every entry is NaN."""
    k = np.asarray(kappa, dtype=float)
    return None if np.isnan(k).all() else int(np.nanargmin(k))
