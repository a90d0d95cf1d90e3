"""Names of a package imported on first use (PEP 562's module ``__getattr__``)."""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from collections.abc import Callable, Mapping
from typing import Any


def lazy_names(
    package: str, table: Mapping[str, str], namespace: dict[str, Any]
) -> Callable[[str], Any]:
    """The ``__getattr__`` of ``package``: a name of ``table`` (name -> module, relative to
    the package) is imported from its module on first use and kept in ``namespace`` (the
    package's globals); any other name is an AttributeError."""

    def getattr_(name: str) -> Any:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value
        return value

    return getattr_


class _Deferred(types.ModuleType):
    """A module loaded by its first attribute look-up (:func:`defer_import`), then a view
    of the loaded module: the names bound to this one read and set the loaded module's
    attributes (what was set before it loaded is set on it when it loads)."""

    def _loaded(self) -> types.ModuleType:
        real: types.ModuleType | None = self.__dict__.get("_deferred_real")
        if real is None:
            name = self.__name__
            if sys.modules.get(name) is self:
                del sys.modules[name]
            real = importlib.import_module(name)  # its own module, in sys.modules from now on
            for key, value in self.__dict__.pop("_deferred_set", {}).items():
                setattr(real, key, value)
            self.__dict__["_deferred_real"] = real
        return real

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("_deferred_"):
            raise AttributeError(attr)
        return getattr(self._loaded(), attr)

    def __setattr__(self, attr: str, value: Any) -> None:
        real = self.__dict__.get("_deferred_real")
        if real is not None:
            setattr(real, attr, value)
        else:
            self.__dict__.setdefault("_deferred_set", {})[attr] = value

    def __dir__(self) -> list[str]:
        return dir(self._loaded())


def defer_import(name: str) -> None:
    """Import module ``name`` when one of its attributes is first used rather than when
    it is imported, unless it is loaded already or not installed.

    MuJoCo imports ``glfw`` when it is imported (for its GLFW context class), and
    ``glfw`` loads its shared library then (~0.1 s), although only rendering through GLFW
    uses it: deferred, the library loads when a GLFW context is first made, and a missing
    library is an ``ImportError`` there rather than MuJoCo's placeholder context class.
    (Not :class:`importlib.util.LazyLoader`: an ``import`` statement of its module reads
    ``__spec__``, which loads it.)"""
    if name in sys.modules:
        return
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return
    if spec is None:
        return
    module = _Deferred(name)
    module.__dict__.update(__spec__=spec, __file__=spec.origin)  # its own, not set on glfw
    sys.modules[name] = module


defer_import("glfw")  # when modrobot is imported, before anything imports MuJoCo
