"""Studies: one module per study, case -> result tree, no printing; the resumable sweep they
share."""
