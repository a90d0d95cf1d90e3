"""Import existing robot descriptions (URDF) as specs over catalog modules."""

from .import_urdf import ImportResult, import_urdf
from .urdf_model import UrdfImportError, UrdfRobot

__all__ = ["ImportResult", "UrdfImportError", "UrdfRobot", "import_urdf"]
