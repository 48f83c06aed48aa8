"""Semi-discretization of periodic systems with delay = period (ch. 2.6, 3.2, 5.1)."""
