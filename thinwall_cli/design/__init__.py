"""Controller and estimator design (ch. 4–7)."""
