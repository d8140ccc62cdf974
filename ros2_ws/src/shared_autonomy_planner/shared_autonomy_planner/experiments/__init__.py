"""Seeded studies over random worlds and their summaries."""
