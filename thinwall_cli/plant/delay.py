"""The problem: a linear time-periodic DDE whose delay equals its period.

    Ẋ(t) = A(t) X(t) + E(t) F(t)ᵀ X(t − T) + B(t) u(t),    A, E, F, B T-periodic,

with A, E, F, B constant on each of k equal steps Δt = T/k (2.20, 2.21). The delayed term
has rank r (the columns of E, F): Q_i = E_i F_iᵀ (2.19). For the tube r = 1: the radial
cutting force reads the radial displacement under the tool one revolution ago.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PeriodicDelaySystem:
    """Per-step matrices of one period.

    Attributes
    ----------
    A : ndarray (k, n, n)
    E, F : ndarray (k, n, r)
        Q_i = E_i F_iᵀ.
    B : ndarray (k, n, p)
        Inputs held constant over each step (may have p = 0).
    period : float
        T (s); the step is Δt = T / k.
    segment : ndarray (k,) of int, optional
        Steps with equal segment numbers have equal matrices (the sub-steps of one element
        pass), so their step maps are computed once. Default: every step its own segment.
    """

    A: np.ndarray
    E: np.ndarray
    F: np.ndarray
    B: np.ndarray
    period: float
    segment: np.ndarray | None = None

    def __post_init__(self):
        k, n, _ = self.A.shape
        if self.E.shape[:2] != (k, n) or self.F.shape != self.E.shape or self.B.shape[:2] != (k, n):
            raise ValueError("A (k,n,n), E and F (k,n,r), B (k,n,p) must agree")
        if k < 2:
            raise ValueError("at least two steps per period are needed")

    @property
    def steps(self) -> int:
        return self.A.shape[0]

    @property
    def n(self) -> int:
        return self.A.shape[1]

    @property
    def rank(self) -> int:
        return self.E.shape[2]

    @property
    def dt(self) -> float:
        return self.period / self.steps

    @classmethod
    def from_segments(cls, A, E, F, B=None, period=1.0, substeps=1) -> "PeriodicDelaySystem":
        """Repeat each of P segments ``substeps`` times: k = P · substeps steps (k = 18·m)."""
        A, E, F = (np.asarray(x, dtype=float) for x in (A, E, F))
        if B is None:
            B = np.zeros(A.shape[:2] + (0,))
        B = np.asarray(B, dtype=float)
        rep = lambda x: np.repeat(x, substeps, axis=0)  # noqa: E731
        segment = np.repeat(np.arange(A.shape[0]), substeps)
        return cls(rep(A), rep(E), rep(F), rep(B), float(period), segment)
