"""Discovery of module folders: the built-in catalog plus user folders."""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from functools import cache
from pathlib import Path

from ..errors import CatalogError, UnknownModuleError, Where
from .module_info import ModuleInfo

CATALOG_PATH_ENV = "MODROBOT_CATALOG_PATH"
"""Environment variable: extra module folders, separated by ``os.pathsep``."""


def builtin_catalog_path() -> Path:
    """The catalog shipped with modrobot (inside the wheel, or at the source tree's root)."""
    here = Path(__file__).resolve().parent.parent
    packaged = here / "module_catalog"
    if packaged.is_dir():
        return packaged
    return here.parent / "module_catalog"


class Catalog:
    """A set of modules found in one or more folders.

    A module is any folder holding a ``module.yaml`` (folders may be grouped in family
    folders). Module names are unique across the catalog's folders.

    Args:
        paths: Extra folders to search, after the built-in catalog.
        builtin: Whether to include the built-in catalog.
    """

    def __init__(self, paths: Sequence[str | Path] = (), *, builtin: bool = True) -> None:
        roots = [builtin_catalog_path()] if builtin else []
        roots += [Path(p) for p in paths]
        self.roots: tuple[Path, ...] = tuple(dict.fromkeys(r.resolve() for r in roots))
        self._folders: dict[str, Path] = {}
        for root in self.roots:
            if root.exists() and not root.is_dir():
                raise CatalogError(
                    str(root),
                    "is a file, not a catalog folder (a catalog is a folder of module "
                    "folders, each holding a module.yaml)",
                )
            if not root.is_dir():
                raise CatalogError(str(root), "catalog folder does not exist")
            for folder in _module_folders(root):
                _ROOTS[folder.resolve()] = root
                name = folder.name
                if name in self._folders and self._folders[name] != folder:
                    raise CatalogError(
                        str(folder), f"module {name!r} is also defined in {self._folders[name]}"
                    )
                self._folders[name] = folder
        self._loaded: dict[str, ModuleInfo] = {}

    @classmethod
    def default(cls) -> Catalog:
        """The built-in catalog plus the folders in ``$MODROBOT_CATALOG_PATH``."""
        extra = tuple(p for p in os.environ.get(CATALOG_PATH_ENV, "").split(os.pathsep) if p)
        return _default(extra)

    def with_paths(self, paths: Sequence[str | Path]) -> Catalog:
        """A catalog with ``paths`` searched too (``self`` if there are none)."""
        if not paths:
            return self
        extra = [r for r in self.roots if r != builtin_catalog_path().resolve()]
        builtin = builtin_catalog_path().resolve() in self.roots
        return Catalog([*extra, *paths], builtin=builtin)

    def names(self) -> list[str]:
        """All module names, sorted."""
        return sorted(self._folders)

    def __contains__(self, name: object) -> bool:
        return name in self._folders

    def __iter__(self) -> Iterator[ModuleInfo]:
        return (self[name] for name in self.names())

    def __len__(self) -> int:
        return len(self._folders)

    def get(self, name: str, where: Where | None = None) -> ModuleInfo:
        """The module ``name``; a near-miss name gets a suggestion in the error.

        Raises:
            UnknownModuleError: No such module.
            CatalogError: The module's metadata is malformed.
        """
        info = self._loaded.get(name)
        if info is not None:
            return info
        folder = self._folders.get(name)
        if folder is None:
            raise UnknownModuleError(name, self._folders, where)
        info = ModuleInfo.load(folder)
        self._loaded[name] = info
        return info

    def __getitem__(self, name: str) -> ModuleInfo:
        return self.get(name)

    def __repr__(self) -> str:
        return f"Catalog({len(self)} modules from {', '.join(map(str, self.roots))})"


_ROOTS: dict[Path, Path] = {}
"""The catalog folder each module folder was found in."""


def catalog_root(folder: Path) -> Path | None:
    """The catalog folder a module folder was found in (``None`` if unknown)."""
    return _ROOTS.get(Path(folder).resolve())


@cache
def _default(extra: tuple[str, ...]) -> Catalog:
    return Catalog(extra)


def _module_folders(root: Path, depth: int = 0) -> Iterator[Path]:
    if (root / "module.yaml").is_file():
        yield root
        return
    if depth >= 3:
        return
    try:
        entries = sorted(os.scandir(root), key=lambda e: e.name)
    except OSError:
        return
    for entry in entries:
        if entry.is_dir() and not entry.name.startswith((".", "_")):
            yield from _module_folders(Path(entry.path), depth + 1)
