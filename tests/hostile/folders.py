"""Helpers of the hostile tests: apply a table's changes to a folder, take a byte-for-byte
snapshot of it, and write a spec over a catalog module drawn with a mesh."""

from __future__ import annotations

from pathlib import Path


def apply_changes(folder: Path, changes: dict[str, str | None]) -> None:
    """Apply ``changes`` to ``folder``: None deletes the file, a name ending in "/" makes a
    folder, text writes a file (its parents made)."""
    for name, text in changes.items():
        path = folder / name
        if text is None:
            path.unlink()
        elif name.endswith("/"):
            path.mkdir()
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every path below ``folder`` with its bytes (None for a folder)."""
    return {
        str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(folder.rglob("*"))
    }


MESH_MODULE = """name: meshlink
kind: link
description: A link drawn with a mesh.
connectors:
  in: {role: input, link: body, type: iso_flange, size: 63, gender: female}
  out: {role: output, link: body, type: iso_flange, size: 63, gender: male}
"""

MESH_XACRO = """<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
<xacro:macro name="meshlink" params="">
  <link name="body">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><geometry><mesh filename="meshes/{file}"/></geometry></visual>
  </link>
</xacro:macro>
</robot>
"""


def mesh_spec(root: Path, file: str = "body.stl") -> tuple[Path, Path]:
    """A spec ``root/odd.yaml`` over ``root/catalog/meshlink``, a link drawn with the mesh
    ``meshes/<file>`` (``file`` as the xacro writes it: ``$$`` for a ``$``); returns the
    spec and the mesh's path (not created: the caller makes it a file, a pipe, ...)."""
    folder = root / "catalog" / "meshlink"
    (folder / "meshes").mkdir(parents=True)
    (folder / "module.yaml").write_text(MESH_MODULE)
    (folder / "meshlink.urdf.xacro").write_text(MESH_XACRO.format(file=file))
    spec = root / "odd.yaml"
    spec.write_text(
        "name: odd\ncatalogs: [catalog]\nmodules:\n  - fixed_base\n  - revolute\n"
        "  - meshlink\n  - tool_flange\n"
    )
    return spec, folder / "meshes" / file.replace("$$", "$")
