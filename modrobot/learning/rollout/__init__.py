"""Collecting experience: the NumPy actor, local collectors and the Ray backend."""
