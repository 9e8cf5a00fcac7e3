"""Formations: slot offsets in the leader's frame (the shape library and assignment come later)."""
