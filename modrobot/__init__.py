"""modrobot: compose modular robots from a catalog, and learn to control them.

The public API::

    from modrobot import Assembly, Catalog

    asm = Assembly.from_yaml("examples/scara_4dof.yaml")
    kin = asm.kinematics()
    kin.fk(asm.home)          # 4x4 pose of the end effector in the base frame
    asm.build("build/scara")  # robot.urdf, robot.xml, scene.xml, report.json, report.md
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ._lazy import lazy_names  # first: it defers glfw's import before MuJoCo's
from ._version import __version__
from .assembly.assembly import Assembly, Compiled
from .assembly.outputs.build import BuildResult
from .assembly.outputs.mjcf import SimOptions
from .errors import (
    AssemblyError,
    BuildError,
    CatalogError,
    ConfigurationError,
    ConnectorError,
    FileTooLargeError,
    FrameNotFound,
    HrdfError,
    InputFileError,
    LearningError,
    MissingExtraError,
    ModrobotError,
    ParameterError,
    RenderError,
    SpecError,
    UnknownModuleError,
    UrdfImportError,
    UsageError,
    XacroError,
)
from .kinematics.model import Kinematics
from .modules.catalog import Catalog
from .modules.module_info import ModuleInfo
from .spec import ModuleItem, Spec

if TYPE_CHECKING:
    from .importers.hrdf.importer import HrdfImportResult, import_hrdf
    from .importers.urdf.importer import ImportResult, import_urdf
    from .kinematics.ik import IKOptions, IKResult
    from .kinematics.workspace import TargetCheck, Workspace, check_targets, sample_workspace

_LAZY = {
    "HrdfImportResult": ".importers",
    "IKOptions": ".kinematics.ik",
    "IKResult": ".kinematics.ik",
    "ImportResult": ".importers",
    "TargetCheck": ".kinematics.workspace",
    "Workspace": ".kinematics.workspace",
    "check_targets": ".kinematics.workspace",
    "import_hrdf": ".importers",
    "import_urdf": ".importers",
    "sample_workspace": ".kinematics.workspace",
}
"""Names imported on first use, so that ``modrobot build`` does not load them."""


__getattr__ = lazy_names(__name__, _LAZY, globals())


__all__ = [
    "Assembly",
    "AssemblyError",
    "BuildError",
    "BuildResult",
    "Catalog",
    "CatalogError",
    "Compiled",
    "ConfigurationError",
    "ConnectorError",
    "FileTooLargeError",
    "FrameNotFound",
    "HrdfError",
    "HrdfImportResult",
    "IKOptions",
    "IKResult",
    "ImportResult",
    "InputFileError",
    "Kinematics",
    "LearningError",
    "MissingExtraError",
    "ModrobotError",
    "ModuleInfo",
    "ModuleItem",
    "ParameterError",
    "RenderError",
    "SimOptions",
    "Spec",
    "SpecError",
    "TargetCheck",
    "UnknownModuleError",
    "UrdfImportError",
    "UsageError",
    "Workspace",
    "XacroError",
    "__version__",
    "check_targets",
    "import_hrdf",
    "import_urdf",
    "sample_workspace",
]
