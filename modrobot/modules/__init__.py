"""The module catalog: module folders, their metadata, connectors and parameters."""

from .catalog import Catalog, builtin_catalog_path
from .module_info import ActuatorGains, Connector, JointInfo, JointLimits, ModuleInfo
from .parameters import Parameter

__all__ = [
    "ActuatorGains",
    "Catalog",
    "Connector",
    "JointInfo",
    "JointLimits",
    "ModuleInfo",
    "Parameter",
    "builtin_catalog_path",
]
