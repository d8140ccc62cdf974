"""The science, one subpackage per task: dynamics, costs, constraints, verification."""
