"""Neural networks of the pipeline (S2ONet, O2VNet) and their losses."""
