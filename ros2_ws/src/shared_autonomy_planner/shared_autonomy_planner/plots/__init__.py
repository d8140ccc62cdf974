"""Figures written as PNG (matplotlib, Agg backend)."""
