"""Interactive matplotlib front ends for a person at the screen."""
