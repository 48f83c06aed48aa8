"""Time responses: closed-loop steps and estimation-error impulse responses (ch. 7)."""
