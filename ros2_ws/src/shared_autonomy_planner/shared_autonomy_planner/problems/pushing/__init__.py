"""Planar pushing of a box with switching contacts (the paper's second experiment)."""
