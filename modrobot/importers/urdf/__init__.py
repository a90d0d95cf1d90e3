"""URDF arms and trees as specs over generated link modules."""
