"""Time responses: closed-loop steps and estimation-error impulse responses (ch. 7)."""
from __future__ import annotations

from .responses import regulator_step, observer_step, estimation_error_impulse

__all__ = ["regulator_step", "observer_step", "estimation_error_impulse"]
