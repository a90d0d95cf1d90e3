"""Meshes in modules: found beside the module, exact in robot.xml (also when MuJoCo fuses
their link into its parent), copied into the build folder under unique names."""

from __future__ import annotations

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from modrobot import Assembly, BuildError, Catalog

MODULE = """name: {name}
kind: link
description: A link drawn with a mesh, and a fixed child link drawn with the same mesh.
connectors:
  in: {{role: input, link: a, type: iso_flange, size: 63, gender: female}}
  out: {{role: output, link: b, type: iso_flange, size: 63, gender: male}}
"""

XACRO = """<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
<xacro:macro name="{name}" params="">
  <link name="a">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="0.01 0.02 0.03" rpy="0.1 0.2 0.3"/>
      <geometry><mesh filename="meshes/body.stl" scale="1.1 0.9 1.3"/></geometry>
      <material name="m"><color rgba="1 0 0 1"/></material></visual>
  </link>
  <link name="b">
    <inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="0.05 -0.02 0.01" rpy="-0.3 0.5 0.1"/>
      <geometry><mesh filename="meshes/body.stl"/></geometry></visual>
    <collision><origin xyz="0.05 -0.02 0.01" rpy="-0.3 0.5 0.1"/>
      <geometry><mesh filename="meshes/body.stl"/></geometry></collision>
  </link>
  <joint name="ab" type="fixed"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.4" rpy="0.2 0 0.4"/></joint>
</xacro:macro>
</robot>
"""


@pytest.fixture(scope="module")
def catalog(tmp_path_factory: pytest.TempPathFactory) -> Catalog:
    """Two mesh modules whose mesh files have the same name (an off-centre, rotated box
    and a sphere: the compiler recentres both)."""
    import trimesh

    root = tmp_path_factory.mktemp("mesh_catalog")
    shapes = {
        "boxy": trimesh.creation.box((0.1, 0.05, 0.3)),
        "ball": trimesh.creation.icosphere(radius=0.05),
    }
    for name, mesh in shapes.items():
        mesh.apply_transform(trimesh.transformations.rotation_matrix(0.4, [1, 1, 0]))
        mesh.apply_translation([0.03, 0.01, 0.2])
        folder = root / name
        (folder / "meshes").mkdir(parents=True)
        mesh.export(str(folder / "meshes" / "body.stl"))
        (folder / "module.yaml").write_text(MODULE.format(name=name))
        (folder / f"{name}.urdf.xacro").write_text(XACRO.format(name=name))
    return Catalog([root])


@pytest.fixture(scope="module")
def meshy(catalog: Catalog) -> Assembly:
    return Assembly.from_modules(
        ["fixed_base", "revolute", "boxy", {"module": "revolute", "axis": [1, 0, 0]}, "ball",
         "tool_flange"],
        catalog=catalog,
        name="meshy",
    )  # fmt: skip


def test_mesh_files_are_found_beside_their_module(meshy: Assembly, catalog: Catalog) -> None:
    """A module's relative mesh file name becomes the file in its own folder."""
    files = {m.file for m in meshy.compile().mj_spec.meshes}
    assert files == {
        str(catalog.get("boxy").path / "meshes" / "body.stl"),
        str(catalog.get("ball").path / "meshes" / "body.stl"),
    }


def test_mesh_geoms_are_exact_in_robot_xml(meshy: Assembly) -> None:
    """robot.xml gives every mesh geom (also those of a link fused into its parent) the
    pose the compiled model has, to 1e-12, and the same world poses at random q."""
    compiled = meshy.compile().mj_model
    written = mujoco.MjModel.from_xml_string(meshy.to_mjcf())
    meshes = compiled.geom_type == mujoco.mjtGeom.mjGEOM_MESH
    assert meshes.sum() == 6
    np.testing.assert_allclose(written.geom_pos, compiled.geom_pos, atol=1e-12)
    np.testing.assert_allclose(written.geom_quat, compiled.geom_quat, atol=1e-12)
    np.testing.assert_allclose(written.mesh_scale, compiled.mesh_scale, atol=0)
    a, b = mujoco.MjData(compiled), mujoco.MjData(written)
    a.qpos[:] = b.qpos[:] = [0.7, -1.1]
    mujoco.mj_kinematics(compiled, a)
    mujoco.mj_kinematics(written, b)
    np.testing.assert_allclose(a.geom_xpos, b.geom_xpos, atol=1e-12)


def test_the_build_folder_holds_its_meshes(meshy: Assembly, tmp_path: Path) -> None:
    """Meshes are copied into assets/ under unique names; robot.urdf and robot.xml point
    there; the folder, moved, still loads."""
    meshy.build(tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out" / "assets").iterdir()) == [
        "ball_body.stl",
        "boxy_body.stl",
    ]
    moved = tmp_path / "moved"
    shutil.move(tmp_path / "out", moved)
    scene = mujoco.MjModel.from_xml_path(str(moved / "scene.xml"))
    assert scene.nmesh == 4  # each file drawn at two scales
    assert "assets/boxy_body.stl" in (moved / "robot.urdf").read_text()


def test_a_missing_mesh_is_a_build_error(catalog: Catalog, tmp_path: Path) -> None:
    """A module whose mesh file is gone cannot be built, and says which file."""
    broken = tmp_path / "cat" / "gone"
    shutil.copytree(catalog.get("boxy").path, broken)
    (broken / "module.yaml").write_text(MODULE.format(name="gone"))
    (broken / "gone.urdf.xacro").write_text(XACRO.format(name="gone"))
    (broken / "boxy.urdf.xacro").unlink()
    (broken / "meshes" / "body.stl").unlink()
    asm = Assembly.from_modules(
        ["fixed_base", "revolute", "gone", "tool_flange"], catalog=Catalog([tmp_path / "cat"])
    )
    with pytest.raises(BuildError, match=r"body\.stl"):
        asm.build(tmp_path / "out")


def test_assets_are_relocated_in_an_mjcf_nested_deeper_than_256(meshy: Assembly) -> None:
    """robot.xml is MuJoCo's own output, nested as deep as the robot's bodies: lxml's
    default parser stops at 256 levels ('Excessive depth'), the build's must not. (With
    MAX_DOF moving bodies and static links fused, a build nests about 70 levels; the
    depth is made here by wrapping the robot in 300 static bodies.)"""
    from lxml import etree

    from modrobot.assembly.outputs.build import relocate_assets, render_outputs

    outputs = render_outputs(meshy)
    root = etree.fromstring(outputs["robot.xml"].encode())
    world = root.find("worldbody")
    holder = world
    for k in range(300):
        holder = etree.SubElement(holder, "body", name=f"deep{k}")
    for child in [c for c in world if c.get("name") != "deep0"]:
        holder.append(child)
    outputs["robot.xml"] = etree.tostring(root, encoding="unicode")
    files = relocate_assets(meshy, outputs)
    assert sorted(files) == ["assets/ball_body.stl", "assets/boxy_body.stl"]
    model = mujoco.MjModel.from_xml_string(outputs["robot.xml"], assets=files)
    assert model.nbody > 300
