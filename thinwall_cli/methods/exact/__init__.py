"""The exact Floquet method for delay = period: the characteristic, its counts and search, and
the exact closed loop with a sampled controller."""
