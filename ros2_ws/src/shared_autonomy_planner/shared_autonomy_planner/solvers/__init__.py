"""Solver set-up and normalised statistics shared by every problem."""
