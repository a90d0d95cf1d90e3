"""Import existing robot descriptions (URDF; HRDF next) as specs over catalog modules."""

from ..errors import UrdfImportError
from .urdf.importer import ImportResult, import_urdf
from .urdf.model import UrdfRobot

__all__ = ["ImportResult", "UrdfImportError", "UrdfRobot", "import_urdf"]
