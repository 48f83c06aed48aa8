"""Semi-discretization (ch. 2.6, 3.2, 5.1): step maps, monodromies, lifting over one
revolution, the kappa-isolated form, the time-invariant step characteristic."""
