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

from .._files import read_bounded
from ..errors import ModrobotError, UrdfImportError

MESH_SUFFIX = ".stl"
"""Format of the converted meshes (binary STL: MuJoCo reads it, trimesh writes it)."""

MESH_LIMIT = 100_000_000
"""Largest mesh file read, and largest file a mesh refers to (texture, material) [bytes]."""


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


def convert_mesh(
    source: Path, target: Path, urdf: Path, line: int | None = None, notes: list[str] | None = None
) -> Any:
    """Write ``source`` (any format trimesh reads: STL, OBJ, COLLADA, ...) to ``target`` as
    binary STL; returns the mean colour of the source's faces (RGBA in [0, 1]) or ``None``.

    The file, and any file it refers to, is read at most :data:`MESH_LIMIT` bytes. A
    COLLADA file whose materials pycollada cannot load (a missing texture) is read again
    without them (noted in ``notes``).

    Raises:
        UrdfImportError: trimesh cannot read it, or it holds no triangles (with what failed).
    """
    import numpy as np

    try:
        data = read_bounded(source, MESH_LIMIT, "mesh")
    except ModrobotError as e:
        raise UrdfImportError(str(urdf), f"mesh: {e}", line) from None
    mesh = _load(data, source, urdf, line)
    if _triangles(mesh) == 0 and source.suffix.lower() == ".dae":
        problems = _collada_errors(data)
        if problems:
            bare = _load(_without_materials(data), source, urdf, line)
            if _triangles(bare) == 0:
                raise UrdfImportError(
                    str(urdf),
                    f"mesh {source} holds no triangles that pycollada could read "
                    f"(pycollada: {'; '.join(problems)})",
                    line,
                )
            mesh = bare
            if notes is not None:
                notes.append(
                    f"mesh {source.name}: pycollada could not load its materials "
                    f"({'; '.join(problems)}); imported its geometry without them"
                )
    if _triangles(mesh) == 0:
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


def _triangles(mesh: Any) -> int:
    import trimesh

    return len(mesh.faces) if isinstance(mesh, trimesh.Trimesh) else 0


def _load(data: bytes, source: Path, urdf: Path, line: int | None) -> Any:
    """The mesh in ``data`` (the bytes of ``source``), one Trimesh."""
    import io

    import trimesh

    try:
        return trimesh.load(
            io.BytesIO(data),
            file_type=source.suffix.lstrip(".").lower(),
            resolver=_resolver(source.parent),
            force="mesh",
            process=False,
        )
    except Exception as e:  # trimesh raises many kinds
        detail = " ".join(str(e).split()) or type(e).__name__
        raise UrdfImportError(str(urdf), f"cannot read mesh {source}: {detail}", line) from None


def _resolver(folder: Path) -> Any:
    """A trimesh resolver for the files a mesh refers to (textures, materials), reading
    each at most :data:`MESH_LIMIT` bytes."""
    import trimesh.resolvers

    class Bounded(trimesh.resolvers.FilePathResolver):
        def get(self, name: str) -> bytes:
            for candidate in (name.strip(), name.strip().lstrip("/"), os.path.split(name)[-1]):
                try:
                    path = self.absolute(candidate)
                except ValueError:
                    continue
                if path.is_file():
                    return read_bounded(path, MESH_LIMIT, "mesh asset")
            raise FileNotFoundError(name)

    return Bounded(str(folder))


def _collada_errors(data: bytes) -> list[str]:
    """What pycollada reports for a COLLADA document (broken references, ...)."""
    import io

    try:
        import collada
    except ImportError:
        return []
    try:
        doc = collada.Collada(io.BytesIO(data), ignore=[collada.common.DaeError])
    except Exception as e:
        return [" ".join(str(e).split()) or type(e).__name__]
    return [" ".join(str(e).split()) or type(e).__name__ for e in doc.errors]


def _without_materials(data: bytes) -> bytes:
    """A COLLADA document with its material bindings removed (the geometry unchanged)."""
    from lxml import etree as ET

    parser = ET.XMLParser(resolve_entities=False, no_network=True)
    try:
        root = ET.fromstring(data, parser)
    except ET.XMLSyntaxError:
        return data
    for el in list(root.iter("{*}bind_material")):
        el.getparent().remove(el)
    return bytes(ET.tostring(root))
