"""The machining plant: robot arm, cutting law and the time-periodic delayed state space."""
from __future__ import annotations

from .arm import ArmParameters
from .cutting import Cutting, SPECIFIC_FORCE
from .periodic import PeriodicPlant, cutting_segments, tube_plant, sdof_plant, delay_system

__all__ = ["ArmParameters", "Cutting", "SPECIFIC_FORCE", "PeriodicPlant", "cutting_segments", "tube_plant",
           "sdof_plant", "delay_system"]
