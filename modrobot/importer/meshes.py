"""Mesh files of an imported robot: finding them (``package://``, ``file://``, relative
paths) and converting them to files MuJoCo reads (binary STL), with trimesh.

``package://<package>/<path>`` is resolved, in order, against: the folders given
(``--package-dir``), ``$ROS_PACKAGE_PATH``, ``$AMENT_PREFIX_PATH/share``, and the folders
above the URDF file (a folder named ``<package>``, or holding one). That finds the meshes of
installed description packages such as example-robot-data without ROS.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .urdf_model import UrdfImportError

MESH_SUFFIX = ".stl"
"""Format of the converted meshes (binary STL: MuJoCo reads it, trimesh writes it)."""


def package_roots(package_dirs: Sequence[str | Path] = ()) -> list[Path]:
    """Folders searched for ``package://`` URIs, in order."""
    roots = [Path(p) for p in package_dirs]
    for var in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH"):
        for entry in os.environ.get(var, "").split(os.pathsep):
            if entry:
                roots.append(Path(entry) / "share" if var == "AMENT_PREFIX_PATH" else Path(entry))
    return roots


def resolve_uri(
    uri: str, urdf: Path, package_dirs: Sequence[str | Path] = (), line: int | None = None
) -> Path:
    """The file a mesh URI of ``urdf`` names.

    Raises:
        UrdfImportError: The file cannot be found; the message says where it looked.
    """
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://") :].partition("/")
        roots = package_roots(package_dirs)
        for folder in [*roots, *urdf.resolve().parents]:
            for base in (folder, folder / package):
                if base.name == package and (base / rest).is_file():
                    return (base / rest).resolve()
        tried = [str(r) for r in roots]
        raise UrdfImportError(
            str(urdf),
            f"mesh {uri!r}: package {package!r} not found (searched the folders above the "
            f"URDF{', ' + ', '.join(tried) if tried else ''}); give --package-dir DIR, the "
            "folder that holds it",
            line,
        )
    path = Path(uri[len("file://") :]) if uri.startswith("file://") else Path(uri)
    if not path.is_absolute():
        path = urdf.parent / path
    if not path.is_file():
        raise UrdfImportError(str(urdf), f"mesh {uri!r}: no such file {path}", line)
    return path.resolve()


def convert_mesh(source: Path, target: Path, urdf: Path, line: int | None = None) -> Any:
    """Write ``source`` (any format trimesh reads: STL, OBJ, COLLADA, ...) to ``target`` as
    binary STL; returns the mean colour of the source's faces (RGBA in [0, 1]) or ``None``.

    Raises:
        UrdfImportError: trimesh cannot read it, or it holds no triangles.
    """
    import numpy as np
    import trimesh

    try:
        mesh = trimesh.load(str(source), force="mesh", process=False)
    except Exception as e:  # trimesh raises many kinds
        detail = " ".join(str(e).split()) or type(e).__name__
        raise UrdfImportError(str(urdf), f"cannot read mesh {source}: {detail}", line) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise UrdfImportError(str(urdf), f"mesh {source} holds no triangles", line)
    target.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(str(target), file_type="stl")
    try:
        visual: Any = mesh.visual
        if getattr(visual, "kind", None) in ("face", "vertex"):
            colors = np.asarray(visual.face_colors, dtype=float) / 255.0
            return tuple(float(c) for c in colors.mean(axis=0))
        material = getattr(visual, "material", None)
        main = getattr(material, "main_color", None)
        if main is not None:
            return tuple(float(c) / 255.0 for c in main)
    except Exception:  # colours are a nicety
        return None
    return None
