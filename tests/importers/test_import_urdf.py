"""Importing URDFs: example-robot-data's UR5 and Panda, and small URDFs of our own, become
specs whose reassembly reproduces the original's forward kinematics at every link."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import fk_error as fk_error_against

from modrobot import Assembly
from modrobot.assembly.outputs.validate import cross_check, validate_assembly
from modrobot.cli import main
from modrobot.importers import ImportResult, UrdfImportError, import_urdf


def fk_error(result: ImportResult, samples: int = 50, seed: int = 1) -> float:
    """Largest distance [m] (or rotation-matrix entry difference) between each original link,
    relative to the base, and its frame in the reassembled spec, at random q: computed here
    from the files, independently of the importer's own check."""
    return fk_error_against(
        result.report["source"], result.spec_path, result.report, samples=samples, seed=seed
    )


def test_ur5_reassembles_with_its_forward_kinematics(ur5: ImportResult) -> None:
    """UR5 (world -> tool0): six bare revolute joints with the original's names and limits,
    and every link's pose (base_link, shoulder_link, ..., tool0, and the folded ee_link and
    base frames) equal to the original's to 1e-9 at 50 random configurations."""
    rep = ur5.report
    assert rep["dof"] == 6 and rep["tip"] == "tool0"
    assert list(rep["joints"].values()) == [
        "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
        "wrist_1_joint", "wrist_2_joint", "wrist_3_joint",
    ]  # fmt: skip
    assert {"ee_link", "base", "tool0", "upper_arm_link"} <= set(rep["links"])
    assert rep["meshes"] == 14 and rep["fk_error"] <= 1e-9
    assert fk_error(ur5) <= 1e-9
    asm = ur5.assembly()
    assert asm.limits[0].tolist() == [-6.28318530718, 6.28318530718]
    assert asm.joints[0].limits.effort == 150.0


def test_panda_arm_reassembles_with_its_forward_kinematics(panda: ImportResult) -> None:
    """Panda (link0 -> hand_tcp): seven joints, FK of every link to 1e-9; the fingers,
    below movable joints off the chain, are left out with a note."""
    assert panda.report["dof"] == 7
    assert fk_error(panda) <= 1e-9
    assert any("panda_leftfinger" in w for w in panda.report["warnings"])


def test_a_prismatic_finger_in_the_chain(panda_urdf: Path, tmp_path: Path) -> None:
    """Importing through the Panda's (non-mimic) left finger gives a bare prismatic joint
    with the original's travel, and exact FK."""
    result = import_urdf(panda_urdf, tmp_path / "p", tip="panda_leftfinger")
    asm = result.assembly()
    finger = asm.joints[-1]
    assert finger.type == "prismatic" and asm.instances[-2].module.name == "bare_prismatic"
    assert (finger.limits.lower, finger.limits.upper) == (0.0, 0.04)
    assert fk_error(result) <= 1e-9


def test_robot_xml_of_an_imported_arm_agrees_with_pinocchio(
    ur5: ImportResult, tmp_path: Path
) -> None:
    """The built robot.xml (mesh geoms written at full precision) puts the end effector where
    Pinocchio does (1e-9 m), its mesh geoms where the compiled model has them (1e-12), and
    the build folder is self-contained: moved elsewhere, its scene loads."""
    asm = ur5.assembly()
    asm.build(tmp_path / "build")
    moved = tmp_path / "elsewhere" / "ur5"
    shutil.copytree(tmp_path / "build", moved)
    shutil.rmtree(tmp_path / "build")
    text = (moved / "robot.xml").read_text()
    assert str(ur5.out_dir) not in text and 'file="assets/' in text
    assert 'filename="assets/' in (moved / "robot.urdf").read_text()
    written = mujoco.MjModel.from_xml_path(str(moved / "robot.xml"))
    assert cross_check(asm, written, samples=30) < 1e-9
    compiled = asm.compile().mj_model
    meshes = compiled.geom_type == mujoco.mjtGeom.mjGEOM_MESH
    assert meshes.sum() == 14
    np.testing.assert_allclose(written.geom_pos[meshes], compiled.geom_pos[meshes], atol=1e-12)
    np.testing.assert_allclose(written.geom_quat[meshes], compiled.geom_quat[meshes], atol=1e-12)
    scene = mujoco.MjModel.from_xml_path(str(moved / "scene.xml"))
    assert scene.nmesh == 14


def test_an_imported_arm_reconfigures(ur5: ImportResult, tmp_path: Path) -> None:
    """Dropping a joint, appending a gripper on the last link and swapping a link for a
    generic tube all give valid robots; frames before the swapped link keep their poses;
    a reconfigured robot saved as YAML beside its module folder reads back the same (its
    catalog named relative to the spec, which a spec may: inside its folder tree)."""
    asm = ur5.assembly()
    fewer = asm.remove("wrist_2")
    assert fewer.dof == 5 and "wrist_2_joint" not in fewer.joint_names
    fewer.compile()
    shutil.copytree(ur5.out_dir, tmp_path / "ur5")  # a folder of the user's
    mine = Assembly.from_yaml(tmp_path / "ur5" / ur5.spec_path.name).remove("wrist_2")
    saved = mine.save(tmp_path / "ur5" / "ur5_5dof.yaml")
    assert Assembly.from_yaml(saved) == mine
    assert mine.spec.modules == fewer.spec.modules
    gripped = asm.insert(len(asm.instances), "gripper")
    assert gripped.instance("grip").parent == "tool0"
    assert "grip_tcp" in gripped.ee_frames and gripped.dof == 8
    swapped = asm.replace("forearm", {"module": "link", "length": 0.3})
    q = asm.kinematics().random_configuration(2)
    for frame in ("upper_arm_link", "elbow_out"):
        np.testing.assert_allclose(
            swapped.kinematics().fk(q, frame), asm.kinematics().fk(q, frame), atol=1e-12
        )
    assert np.linalg.norm(swapped.kinematics().position(q) - asm.kinematics().position(q)) > 1e-3
    assert cross_check(swapped, swapped.compile().mj_model, samples=5) < 1e-9


def test_a_saved_spec_names_its_catalogs_relative_to_its_folder(
    ur5: ImportResult, tmp_path: Path
) -> None:
    """Specs modrobot writes name a catalog inside the spec's folder relatively (so the
    folder can be moved and still builds, and passes the rule that a spec's catalogs stay
    in its folder tree); a catalog elsewhere is written as it is (and must then be given
    with --catalog, the rule is not loosened)."""
    import yaml

    folder = tmp_path / "moved"
    shutil.copytree(ur5.out_dir, folder)
    asm = Assembly.from_yaml(folder / ur5.spec_path.name).remove("wrist_2")
    text = asm.to_yaml(folder)
    assert yaml.safe_load(text)["catalogs"] == ["modules"]
    saved = asm.save(folder / "ur5_5dof.yaml")
    assert yaml.safe_load(saved.read_text())["catalogs"] == ["modules"]
    shutil.move(folder, tmp_path / "again")
    back = Assembly.from_yaml(tmp_path / "again" / "ur5_5dof.yaml")
    assert back.dof == 5 and back.spec.modules == asm.spec.modules
    elsewhere = asm.save(tmp_path / "elsewhere" / "ur5_5dof.yaml")
    assert yaml.safe_load(elsewhere.read_text())["catalogs"] == [str(folder / "modules")]
    assert (
        main(["build", str(tmp_path / "again" / "ur5_5dof.yaml"), "-o", str(tmp_path / "b")]) == 0
    )


MIXED = """<?xml version="1.0"?>
<robot name="mixed">
  <material name="blue"><color rgba="0.1 0.2 0.9 1"/></material>
  <link name="base">
    <inertial><mass value="2"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="blue"/></visual>
  </link>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit velocity="4" effort="20"/>
  </joint>
  <link name="turret">
    <inertial><origin xyz="0 0 0.05"/><mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.01"/></inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <joint name="lift" type="prismatic">
    <parent link="turret"/><child link="carriage"/>
    <origin xyz="0.05 0 0.1" rpy="0.1 -0.2 0"/><axis xyz="0 0 2"/>
    <limit lower="-0.1" upper="0.2" velocity="0.5" effort="100"/>
    <dynamics damping="3" friction="0.5"/>
  </joint>
  <link name="carriage"/>
  <joint name="tilt" type="revolute">
    <parent link="carriage"/><child link="arm"/>
    <origin xyz="0 0.02 0.03" rpy="1.5707963267948966 0 0"/><axis xyz="1 1 0"/>
    <limit lower="-2" upper="2" velocity="2" effort="30"/>
  </joint>
  <link name="arm">
    <inertial><mass value="0.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="0 0 0.1"/><geometry><sphere radius="0.03"/></geometry></visual>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="arm"/><child link="camera"/><origin xyz="0 0 0.2" rpy="0 1 0"/>
  </joint>
  <link name="camera"/>
  <joint name="tool_joint" type="fixed">
    <parent link="arm"/><child link="tool"/><origin xyz="0 0.1 0.25"/>
  </joint>
  <link name="tool"/>
</robot>
"""


def test_continuous_prismatic_revolute_and_repairs(tmp_path: Path) -> None:
    """A URDF with a continuous, a prismatic and a revolute joint (unnormalized axes,
    rotated origins), a massless moving link, a non-physical inertia and two fixed frames
    imports with exact FK at every link; the repairs are noted, and the result validates
    end to end (MuJoCo loads it and simulates it without warning)."""
    urdf = tmp_path / "mixed.urdf"
    urdf.write_text(MIXED)
    result = import_urdf(urdf, tmp_path / "out", tip="tool")
    rep = result.report
    assert rep["dof"] == 3
    assert [j.type for j in result.assembly().joints] == ["continuous", "prismatic", "revolute"]
    assert set(rep["links"]) == {"base", "turret", "carriage", "arm", "camera", "tool"}
    notes = " ".join(rep["warnings"])
    assert "'carriage' moves but has no mass" in notes
    assert "'arm': inertia not physical" in notes
    assert fk_error(result) <= 1e-9
    checks = {c["check"]: c["result"] for c in validate_assembly(result.assembly())}
    assert checks["1 s of simulation, random controls"] == "500 steps, no warning"
    lift = result.assembly().joints[1]
    assert lift.actuator.damping == 3.0 and lift.actuator.frictionloss == 0.5


def _urdf(tmp_path: Path, text: str, name: str = "r.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_unsupported_features_are_rejected(panda_urdf: Path, tmp_path: Path) -> None:
    """Mimic joints on the chain, closed loops, floating joints and branches without --tip
    are refused with what to do, naming the file and the joint's line."""
    with pytest.raises(
        UrdfImportError, match=r"panda\.urdf:\d+: joint 'panda_finger_joint2' mimics"
    ):
        import_urdf(panda_urdf, tmp_path / "a", tip="panda_rightfinger")
    with pytest.raises(UrdfImportError, match=r"branches at link 'panda_hand'.*--tip.*leaves"):
        import_urdf(panda_urdf, tmp_path / "b")
    loop = MIXED.replace(
        '<link name="tool"/>',
        '<link name="tool"/><joint name="back" type="fixed"><parent link="tool"/>'
        '<child link="arm"/></joint>',
    )
    with pytest.raises(UrdfImportError, match="closed kinematic loops are not supported"):
        import_urdf(_urdf(tmp_path, loop), tmp_path / "c")
    floating = MIXED.replace('name="spin" type="continuous"', 'name="spin" type="floating"')
    with pytest.raises(UrdfImportError, match=r"type 'floating'.*choose --base below"):
        import_urdf(_urdf(tmp_path, floating), tmp_path / "d")
    assert not any(p.name in "abcd" for p in tmp_path.iterdir())


def test_wrong_links_and_missing_meshes_are_clear_errors(ur5_urdf: Path, tmp_path: Path) -> None:
    """An unknown --tip suggests the nearest link; a tip above the base, and a mesh whose
    package cannot be found, say so."""
    with pytest.raises(UrdfImportError, match="did you mean 'tool0'"):
        import_urdf(ur5_urdf, tmp_path / "a", tip="tool1")
    with pytest.raises(UrdfImportError, match="is not below --base"):
        import_urdf(ur5_urdf, tmp_path / "a", base="wrist_1_link", tip="shoulder_link")
    copy = _urdf(tmp_path, ur5_urdf.read_text(), "ur5_copy.urdf")
    with pytest.raises(
        UrdfImportError, match=r"package 'example-robot-data' not found.*--package-dir"
    ):
        import_urdf(copy, tmp_path / "a")


def test_package_uris_resolve_through_package_dirs(tmp_path: Path) -> None:
    """A package:// mesh is found in a folder given as a package dir, converted to STL in
    the link's module, and drawn in MuJoCo."""
    import trimesh

    mesh = tmp_path / "pkgs" / "my_robot" / "meshes" / "body.obj"
    mesh.parent.mkdir(parents=True)
    trimesh.creation.box((0.1, 0.2, 0.3)).export(str(mesh))
    text = MIXED.replace(
        '<sphere radius="0.03"/>', '<mesh filename="package://my_robot/meshes/body.obj"/>'
    )
    (tmp_path / "elsewhere").mkdir()
    urdf = _urdf(tmp_path / "elsewhere", text)
    result = import_urdf(urdf, tmp_path / "out", package_dirs=[tmp_path / "pkgs"], tip="tool")
    assert result.report["meshes"] == 1
    stl = next(result.modules_dir.rglob("*.stl"))
    assert stl.parent.name == "meshes" and stl.read_bytes()[:5] != b"solid"  # binary STL
    model = result.assembly().compile().mj_model
    assert (model.geom_type == mujoco.mjtGeom.mjGEOM_MESH).sum() == 1


def test_an_import_does_not_clobber_another_folder(ur5_urdf: Path, tmp_path: Path) -> None:
    """A non-empty folder that holds no earlier import is refused and left as it was."""
    (tmp_path / "notes.txt").write_text("keep")
    with pytest.raises(UrdfImportError, match=r"not a modrobot import folder: it holds notes\.txt"):
        import_urdf(ur5_urdf, tmp_path, tip="tool0")
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_cli_import_urdf(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`modrobot import-urdf` writes the spec, the modules and import.json and says how
    exact it is; errors exit 2 with one line."""
    urdf = _urdf(tmp_path, MIXED)
    assert main(["import-urdf", str(urdf), "--tip", "tool", "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "imported mixed: base -> tool, 3 joints" in out and "note:" in out
    report = json.loads((tmp_path / "out" / "import.json").read_text())
    assert report["fk_error"] <= 1e-9
    assert (tmp_path / "out" / "mixed.yaml").is_file()
    assert main(["build", str(tmp_path / "out" / "mixed.yaml"), "-o", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    assert main(["import-urdf", str(urdf), "--tip", "nowhere"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no link 'nowhere'" in err[0]
