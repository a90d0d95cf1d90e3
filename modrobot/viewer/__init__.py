"""A browser viewer of an assembly on viser: sliders, a target inverse kinematics follows,
the workspace cloud, the end-effector readout, and a trained policy's episodes."""

from .viewer import HOST, PORT, Viewer

__all__ = ["HOST", "PORT", "Viewer"]
