"""The robot description of a ROS 2 package: ``urdf/<name>.urdf.xacro``, the assembly's
URDF with a ``prefix`` argument before every name, its meshes as ``package://`` paths into
the package's ``meshes/`` folder, and the ``ros2_control`` block included from
``urdf/<name>.ros2_control.xacro``.

Expanded with default arguments (``xacro urdf/<name>.urdf.xacro``), it is the assembly's
``robot.urdf`` with the mesh paths changed and the ``ros2_control`` element added.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from lxml import etree as ET

from ....modules.parameters import escape_xacro_text
from ...urdf import mesh_files

if TYPE_CHECKING:
    from ...assembly import Assembly

XACRO_NS = "http://www.ros.org/wiki/xacro"
"""The xacro namespace."""

MESHES = "meshes"
"""Folder of the package that holds the mesh files."""

ARGUMENTS = (
    ("prefix", "", "text put before every link and joint name (several robots in one scene)"),
    ("use_mock_hardware", "true", "drive the joints with mock_components/GenericSystem"),
    ("hardware_plugin", "mock_components/GenericSystem", "the ros2_control hardware plugin "
     "used when use_mock_hardware is false"),
)  # fmt: skip
"""The xacro arguments of the description: name, default and meaning."""


@dataclass(frozen=True)
class Description:
    """The description files of a package.

    Attributes:
        xacro: The text of ``urdf/<name>.urdf.xacro``.
        meshes: The source file of each mesh, by its path in the package
            (``meshes/<module>_<file name>``).
    """

    xacro: str
    meshes: dict[str, Path]


def mesh_names(asm: Assembly, sources: list[Path]) -> dict[Path, str]:
    """A unique package path (``meshes/<module>_<file name>``) for each mesh file, as a
    build names its assets."""
    folders = {inst.module.name: inst.module.path.resolve() for inst in asm.instances}
    placed: dict[Path, str] = {}
    taken: set[str] = set()
    for src in sources:
        owner = next((m for m, d in folders.items() if src.resolve().is_relative_to(d)), None)
        flat = src.name if owner is None else f"{owner}_{src.stem}{src.suffix}"
        name, n = f"{MESHES}/{flat}", 1
        while name in taken:
            n += 1
            name = f"{MESHES}/{Path(flat).stem}_{n}{src.suffix}"
        taken.add(name)
        placed[src] = name
    return placed


def description(asm: Assembly, package: str, urdf: str | None = None) -> Description:
    """The ``urdf/<package>.urdf.xacro`` of ``asm`` and the meshes it names.

    Args:
        asm: The robot.
        package: The package name (of the ``package://`` paths).
        urdf: The assembly's URDF, if already composed.
    """
    text = asm.to_urdf() if urdf is None else urdf
    sources = [Path(f) for f in mesh_files(text)]
    placed = mesh_names(asm, sources)
    by_text = {str(src): name for src, name in placed.items()}
    old = ET.fromstring(text.encode(), ET.XMLParser(huge_tree=True))
    for el in old.iter("mesh"):
        name = by_text.get(el.get("filename", ""))
        if name is not None:
            el.set("filename", f"package://{package}/{name}")
    for el in old.iter():  # everything literal to xacro first: ${ and $( escaped
        if not isinstance(el.tag, str):  # comments, processing instructions
            continue
        for key, value in el.attrib.items():
            el.set(key, escape_xacro_text(value))
        if el.text and el.text.strip():
            el.text = escape_xacro_text(el.text)
    for tag, attr in (("link", "name"), ("joint", "name"), ("parent", "link"),
                      ("child", "link"), ("material", "name"), ("visual", "name"),
                      ("collision", "name")):  # fmt: skip
        for el in old.iter(tag):
            if el.get(attr) is not None:
                el.set(attr, "${prefix}" + str(el.get(attr)))
    root = ET.Element("robot", {"name": old.get("name", asm.name)}, nsmap={"xacro": XACRO_NS})
    root.text = "\n  "
    comment = ET.Comment(
        f" {asm.name}, composed by modrobot; expand with: xacro {package}.urdf.xacro "
        "[prefix:=left_] [use_mock_hardware:=false hardware_plugin:=PLUGIN] "
    )
    root.append(comment)
    for name, default, meaning in ARGUMENTS:
        root.append(ET.Comment(f" {name}: {meaning} "))
        ET.SubElement(root, f"{{{XACRO_NS}}}arg", {"name": name, "default": default})
    ET.SubElement(root, f"{{{XACRO_NS}}}property", {"name": "prefix", "value": "$(arg prefix)"})
    ET.SubElement(root, f"{{{XACRO_NS}}}include", {"filename": f"{package}.ros2_control.xacro"})
    for child in old:
        root.append(child)
    ET.SubElement(
        root,
        f"{{{XACRO_NS}}}{package}_ros2_control",
        {
            "name": asm.name,
            "prefix": "${prefix}",
            "use_mock_hardware": "$(arg use_mock_hardware)",
            "hardware_plugin": "$(arg hardware_plugin)",
        },
    )
    ET.indent(root, "  ")
    xacro = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    return Description(xacro, {name: src for src, name in placed.items()})
