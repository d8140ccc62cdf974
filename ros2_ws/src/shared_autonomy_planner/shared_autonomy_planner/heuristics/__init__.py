"""Heuristic models H(h): the human's input mapped into decision-variable space."""
