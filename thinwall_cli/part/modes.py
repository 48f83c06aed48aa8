"""What every workpiece source yields: the modal model seen at the contacts.

The plant (2.18) needs, of the structure, only the squared natural frequencies, the modal
damping ratios and the radial mode-shape values at the tool (inner face) and the arm (outer
face) at the P contact positions of one revolution. A generated tube, a modal file from
another FE code (and later an imported mesh or measured FRFs) all end in a `PartModes`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thinwall_cli.part.fem.modal import Damped


@dataclass(frozen=True)
class PartModes(Damped):
    """Mass-normalised modes at the contacts (SI).

    Attributes
    ----------
    omega2 : ndarray (m,)
        Squared natural frequencies (rad²/s²), ascending.
    damping_ratio : ndarray (m,)
        Modal damping ratios ξ_i (modal damping 2ξ_iω_i, ch. 3.1).
    tool : ndarray (P, m)
        Radial (outward) displacement at the tool contact of position i per unit modal
        coordinate of mode j, with φᵀMφ = 1 (1/√kg).
    arm : ndarray (P, m) or None
        The same at the arm contact (outer face); None when the source has none.
    angle_deg : ndarray (P,)
        Angle of each position (informative: the plant takes the positions as equally
        spaced in time over one revolution, in this order).
    source : str
        Where the modes came from (``generated``, ``modal file <name>``).
    """

    omega2: np.ndarray
    damping_ratio: np.ndarray
    tool: np.ndarray
    arm: np.ndarray | None
    angle_deg: np.ndarray
    source: str = "generated"

    @property
    def positions(self) -> int:
        return self.tool.shape[0]

    def truncate(self, m: int) -> "PartModes":
        """The first m modes (2.12)."""
        if not 1 <= m <= self.n_modes:
            raise ValueError(f"cannot keep {m} of {self.n_modes} modes")
        return PartModes(self.omega2[:m], self.damping_ratio[:m], self.tool[:, :m],
                         None if self.arm is None else self.arm[:, :m], self.angle_deg, self.source)

    def tool_receptance(self, frequency_hz: np.ndarray, position: int = 0) -> np.ndarray:
        """Radial driving-point receptance at the tool contact of ``position`` (m/N):
        Σ_j φ_ij² / (ω_j² − ω² + 2iξ_jω_jω)."""
        w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)[:, None]
        phi2 = self.tool[position] ** 2
        return (phi2 / (self.omega2 - w ** 2 + 1j * self.modal_damping * w)).sum(axis=1)


@dataclass(frozen=True)
class ToolModes:
    """A flexible tool's radial tool-tip modes (a boring bar): natural frequencies (Hz),
    damping ratios and modal stiffnesses k_j (N/m), receptance Σ 1/(k_j(1 − r_j² + 2iζ_j r_j)),
    r_j = ω/ω_j. Each is a mass m_j = k_j/ω_j² in series with the wall at the cutting point."""

    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    stiffness: np.ndarray

    @property
    def count(self) -> int:
        return len(self.stiffness)

    def receptance(self, frequency_hz: np.ndarray) -> np.ndarray:
        """The tool tip's radial receptance (m/N) at ``frequency_hz``."""
        r = np.asarray(frequency_hz, dtype=float)[:, None] / self.frequency_hz[None, :]
        return (1.0 / (self.stiffness * (1 - r ** 2 + 2j * self.damping_ratio * r))).sum(axis=1)
