"""The machining plant: robot arm, cutting law and the time-periodic delayed state space."""
