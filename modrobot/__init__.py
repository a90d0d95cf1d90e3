"""modrobot: compose modular robots from a catalog, and learn to control them.

The public API::

    from modrobot import Assembly, Catalog

    asm = Assembly.from_yaml("examples/scara_4dof.yaml")
    kin = asm.kinematics()
    kin.fk(asm.home)          # 4x4 pose of the end effector in the base frame
    asm.build("build/scara")  # robot.urdf, robot.xml, scene.xml, report.json, report.md
"""

from __future__ import annotations

__version__ = "0.1.0"

from .assembly.assembly import Assembly, Compiled
from .assembly.build import BuildResult
from .assembly.ik import IKResult
from .assembly.kinematics import Kinematics
from .assembly.mjcf import SimOptions
from .assembly.render import RenderError
from .assembly.workspace import TargetCheck, Workspace, check_targets, sample_workspace
from .errors import (
    AssemblyError,
    BuildError,
    CatalogError,
    ConfigurationError,
    ConnectorError,
    FrameNotFound,
    ModrobotError,
    ParameterError,
    SpecError,
    UnknownModuleError,
    XacroError,
)
from .importer import ImportResult, UrdfImportError, import_urdf
from .modules.catalog import Catalog
from .modules.module_info import ModuleInfo
from .spec import ModuleItem, Spec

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
    "FrameNotFound",
    "IKResult",
    "ImportResult",
    "Kinematics",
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
    "Workspace",
    "XacroError",
    "__version__",
    "check_targets",
    "import_urdf",
    "sample_workspace",
]
