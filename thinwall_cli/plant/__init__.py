"""The machining plant: robot arm, cutting law, the time-periodic delayed state space, and the
case -> plant adapters."""
