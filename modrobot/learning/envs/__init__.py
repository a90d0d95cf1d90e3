"""Reach tasks on any assembly, task sets across configurations, targets,
perturbations and robot families."""
