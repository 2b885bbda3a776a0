"""Study-level results: the long tables, run status, shear-rate curves and the trade-off tables."""
