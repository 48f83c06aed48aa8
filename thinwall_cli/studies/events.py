"""What the controller studies report while they run: one frozen dataclass per event,
passed to the ``progress`` callback a command gives (the command line prints them)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DesignStarted:
    """A design speed starts; the uncontrolled limit there is known (N/m; inf: stable to
    the section's kappa.max, NaN: not certified)."""

    rpm: float
    done: int
    total: int
    uncontrolled_kappa: float


@dataclass(frozen=True)
class DesignDone:
    """A design speed is done: its κ ranges by name (`controllers.lqg.KappaRange`), the design
    time (s), the cut-surface offsets (m) and the resolved design's group (or None)."""

    rpm: float
    done: int
    total: int
    ranges: dict
    seconds: float
    surface: dict
    resolved: dict | None


@dataclass(frozen=True)
class LimitDone:
    """A speed of the controlled lobe diagram is done: ``result`` is
    `studies.limit.limit_at_speed`'s (the uncontrolled limit and one entry per curve)."""

    rpm: float
    done: int
    total: int
    result: dict


@dataclass(frozen=True)
class RobustUncontrolled:
    """The uncontrolled limit at the robust speed (N/m)."""

    kappa: float


@dataclass(frozen=True)
class DkIteration:
    """One D-K iteration of a κ range: γ and the μ upper bound reached."""

    range_index: object
    iteration: int
    iterations: int
    gamma: float
    mu: float


@dataclass(frozen=True)
class RobustRangeDone:
    """A κ range's μ controller: its certified intervals by name, the design time (s), the
    D-K result, the reduced controller and the converged-plant edge error estimate."""

    index: int
    intervals: dict
    seconds: float
    dk: object
    reduced: object
    error: float


@dataclass(frozen=True)
class RobustPublishedDone:
    """The as-published (one step per pass) μ controller of a κ range beside it."""

    index: int
    intervals: dict
    seconds: float
    dk: object


@dataclass(frozen=True)
class RobustLqgDone:
    """The LQG beside the μ controllers: its target (N/m), intervals on the plant (or None),
    the design model and the converged plant, its states and design time (s)."""

    target: float
    plant: object
    design: object
    converged: object
    states: int
    seconds: float
