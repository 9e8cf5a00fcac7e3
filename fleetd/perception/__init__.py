"""Perception on drone frames (pure): what is an obstacle on the ground, and where the robots are."""

LAYER = "algorithm"
