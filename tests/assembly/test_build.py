"""Build folders: the files of the contract, the report, and atomic replacement."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import pytest

from modrobot import Assembly, BuildError, ModrobotError
from modrobot.assembly.outputs.build import FILES, MARKER

REPORT_KEYS = {
    "name",
    "dof",
    "joints",
    "base_frame",
    "ee_frame",
    "ee_site",
    "modules",
    "home_ee_position",
    "reach",
    "mass",
}


def test_build_writes_the_contract_files(scara4: Assembly, tmp_path: Path) -> None:
    """robot.urdf, robot.xml, scene.xml, report.json and report.md, self-contained."""
    result = scara4.build(tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted([*FILES, MARKER])
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert set(report) >= REPORT_KEYS
    assert report == result.report
    assert report["dof"] == 4 and report["ee_frame"] == "ee_link"
    assert report["home_ee_position"] == pytest.approx(
        [0.635265571, -0.035150311, 0.4868], abs=1e-9
    )
    assert report["reach"] == pytest.approx(3 * 0.2251 + 0.245, abs=1e-4)
    assert [j["name"] for j in report["joints"]] == list(scara4.joint_names)


def test_robot_xml_has_actuators_and_the_ee_site(scara4: Assembly, tmp_path: Path) -> None:
    """One position actuator per joint, named after it, ctrlrange = joint range; the
    end-effector frame survives MuJoCo's fusion of fixed links as a site."""
    scara4.build(tmp_path / "out")
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "out" / "robot.xml"))
    assert [model.actuator(i).name for i in range(model.nu)] == list(scara4.joint_names)
    for i, name in enumerate(scara4.joint_names):
        assert model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
        assert model.joint(model.actuator_trnid[i, 0]).name == name
        assert (
            model.actuator_ctrlrange[i].tolist() == model.jnt_range[model.joint(name).id].tolist()
        )
        assert model.actuator_gainprm[i, 0] == 50.0
    assert model.site("ee_link").id >= 0
    scene = mujoco.MjModel.from_xml_path(str(tmp_path / "out" / "scene.xml"))
    assert scene.body("target").mocapid[0] == 0 and scene.geom("floor").id >= 0


def test_failed_build_leaves_the_earlier_build_untouched(scara4: Assembly, tmp_path: Path) -> None:
    """A build that fails during generation (here: a module with a negative mass, which
    MuJoCo would accept once fused) writes nothing over a good earlier build."""
    out = tmp_path / "out"
    scara4.build(out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    broken = tmp_path / "cat" / "bad_joint"
    broken.mkdir(parents=True)
    (broken / "module.yaml").write_text(
        (Path(scara4.catalog.get("scara_joint").path) / "module.yaml")
        .read_text()
        .replace("name: scara_joint", "name: bad_joint")
    )
    (broken / "bad_joint.urdf.xacro").write_text(
        scara4.catalog.get("scara_joint")
        .xacro_path.read_text()
        .replace('name="scara_joint"', 'name="bad_joint"')
        .replace('<mass value="0.22652"/>', '<mass value="-1"/>')
    )
    from modrobot import Catalog

    bad = Assembly.from_modules(
        ["scara_base", "bad_joint", "scara_ee"],
        catalog=Catalog([tmp_path / "cat"]),
        name="scara_4dof",
    )
    with pytest.raises(ModrobotError, match="mass must be positive"):
        bad.build(out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_build_refuses_to_replace_a_folder_that_is_not_a_build(
    scara4: Assembly, tmp_path: Path
) -> None:
    """A non-empty folder that is not an earlier build is not overwritten."""
    (tmp_path / "notes.txt").write_text("keep me")
    with pytest.raises(BuildError, match=r"not a modrobot build folder: it holds notes\.txt"):
        scara4.build(tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "keep me"


def test_rebuild_replaces_the_folder_as_a_whole(
    scara3: Assembly, scara4: Assembly, tmp_path: Path
) -> None:
    """Building another robot into the same folder leaves only the new files (an edited
    or deleted file of the earlier build included); a file the build did not write makes
    it refuse (tests/hostile/test_builds.py)."""
    out = tmp_path / "out"
    scara4.build(out)
    (out / "robot.urdf").write_text("edited")
    (out / "report.md").unlink()
    scara3.build(out)
    assert json.loads((out / "report.json").read_text())["dof"] == 3
    assert sorted(p.name for p in out.iterdir()) == sorted([*FILES, MARKER])
    assert "edited" not in (out / "robot.urdf").read_text()


def test_bare_joints_next_to_each_other_are_named(tmp_path: Path) -> None:
    """Two bare joints in a row leave a body without mass between them: the error names
    both instances and says to put a link between them (not MuJoCo's mjMINVAL)."""

    asm = Assembly.from_modules(
        [
            "fixed_base",
            "bare_revolute",
            {"module": "bare_revolute", "id": "b"},
            "link",
            "tool_flange",
        ]
    )
    with pytest.raises(BuildError) as info:
        asm.compile()
    text = str(info.value)
    assert "'j1' (bare_revolute) and 'b' (bare_revolute)" in text
    assert "link module between them" in text and "mjMINVAL" not in text


def test_mujoco_writes_no_log_file_into_the_working_folder(
    scara4: Assembly,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capfd: pytest.CaptureFixture[str],
) -> None:
    """A MuJoCo warning (here a NaN velocity) goes to stderr, not into MUJOCO_LOG.TXT."""
    import mujoco

    monkeypatch.chdir(tmp_path)
    model = scara4.mj_model()
    data = mujoco.MjData(model)
    data.qvel[:] = float("nan")
    mujoco.mj_step(model, data)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert "MuJoCo warning: Nan, Inf or huge value in QVEL" in capfd.readouterr().err
