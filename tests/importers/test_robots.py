"""example-robot-data's robots whose imports once claimed success and did not build: each
now imports, its spec builds with `modrobot build`, and every imported link is where
Pinocchio puts it in the original file, at random configurations."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import fk_error, robot_urdf

from modrobot.cli import main

ROBOTS = [
    # (file in example-robot-data, --tip, what made it fail before)
    ("so_arm_description/urdf/so101.urdf", "gripper_frame_link", "1e-9 kg point-mass tip"),
    ("talos_data/robots/talos_left_arm.urdf", None, "zero-inertia F/T sensor links"),
    ("tiago_description/robots/tiago.urdf", "arm_tool_link", "zero-inertia tool and F/T links"),
    ("baxter_description/urdf/baxter.urdf", "right_gripper", "zero-inertia gripper frame"),
    ("anymal_b_simple_description/robots/anymal.urdf", "LF_FOOT", "foot mesh's missing texture"),
    ("double_pendulum_description/urdf/double_pendulum.urdf", None, "revolute limits 0 0"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("file", "tip", "why"), ROBOTS, ids=[r[0].split("/")[0] for r in ROBOTS])
def test_robot_imports_builds_and_keeps_its_kinematics(
    file: str, tip: str | None, why: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`modrobot import-urdf` exits 0, `modrobot build` of the written spec exits 0, and
    every link agrees with the original to 1e-9."""
    import json

    urdf = robot_urdf(file)
    out = tmp_path / "imported"
    args = ["import-urdf", str(urdf), "-o", str(out)] + (["--tip", tip] if tip else [])
    assert main(args) == 0, capsys.readouterr().err
    capsys.readouterr()
    report = json.loads((out / "import.json").read_text())
    spec = out / f"{report['name']}.yaml"
    assert main(["build", str(spec), "-o", str(tmp_path / "build")]) == 0, capsys.readouterr().err
    assert report["fk_error"] <= 1e-9
    assert fk_error(urdf, spec, report) <= 1e-9
