"""Command-line entry points: ``sa-plan`` and ``sa-experiment``."""
