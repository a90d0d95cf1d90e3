"""Trees: modules with several outputs, attach to named connectors, several end effectors."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from modrobot import Assembly, AssemblyError, ConnectorError, SpecError
from modrobot.assembly.outputs.validate import cross_check

DUAL_ARM = Path(__file__).resolve().parents[1] / "data" / "dual_arm.yaml"
"""A tree: a torso on a waist carrying two arms, a gripper on the right one."""


@pytest.fixture(scope="module")
def dual() -> Assembly:
    return Assembly.from_yaml(DUAL_ARM)


def test_a_torso_carries_two_arms_on_its_named_connectors(dual: Assembly) -> None:
    """The left arm takes the torso's first free output (left); `attach: torso.right`
    mounts the right arm there; every hand and fingertip is an end-effector frame."""
    mounts = {i.id: (i.parent, i.connector) for i in dual.instances}
    assert mounts["l_shoulder"] == ("torso", "left")
    assert mounts["r_shoulder"] == ("torso", "right")
    assert mounts["r_grip"] == ("r_hand", "tool")
    assert dual.ee_frames == (
        "l_hand_tcp",
        "r_hand_tcp",
        "r_grip_tcp",
        "r_grip_left_tip",
        "r_grip_right_tip",
    )
    assert dual.dof == 7 and dual.joint_names[-2:] == ("r_grip_left", "r_grip_right")


def test_the_arms_sit_on_either_side_of_the_torso(dual: Assembly) -> None:
    """At home the hands are mirror images through the torso's x-z plane."""
    kin = dual.kinematics()
    left, right = kin.position(dual.home, "l_hand_tcp"), kin.position(dual.home, "r_hand_tcp")
    np.testing.assert_allclose(left, right * [1, -1, 1], atol=1e-12)
    assert left[1] > 0.15


def test_each_frame_depends_on_its_own_branch_only(dual: Assembly) -> None:
    """The Jacobian of the left hand has zero columns for the right arm's and the gripper's
    joints, and the waist moves both hands."""
    kin = dual.kinematics()
    q = kin.random_configuration(0)
    names = dual.joint_names
    jl, jr = kin.jacobian(q, "l_hand_tcp"), kin.jacobian(q, "r_grip_tcp")
    for i, name in enumerate(names):
        on_left = name.startswith(("waist", "l_"))
        assert np.any(jl[:, i] != 0) == on_left, name
    assert np.any(jr[:, names.index("waist_joint")] != 0)
    assert np.all(jr[:, names.index("r_grip_left")] == 0)  # fingers do not move the tcp


def test_gripper_fingers_open_symmetrically(dual: Assembly) -> None:
    """Opening both finger joints by d moves the fingertips 2 d apart, the tcp midway."""
    kin = dual.kinematics()
    q = dual.home.copy()
    tips = [kin.position(q, f"r_grip_{s}_tip") for s in ("left", "right")]
    q[-2:] = 0.03
    open_tips = [kin.position(q, f"r_grip_{s}_tip") for s in ("left", "right")]
    gap0, gap = (np.linalg.norm(a - b) for a, b in (tips, open_tips))
    assert gap - gap0 == pytest.approx(0.06, abs=1e-12)
    np.testing.assert_allclose(kin.position(q, "r_grip_tcp"), sum(open_tips) / 2, atol=1e-12)


def test_the_three_backends_agree_on_every_end_effector(dual: Assembly) -> None:
    """URDF -> MuJoCo (compiled and robot.xml) and Pinocchio agree on every frame (1e-9 m)."""
    assert cross_check(dual, dual.compile().mj_model, samples=20) < 1e-9
    assert cross_check(dual, mujoco.MjModel.from_xml_string(dual.to_mjcf()), samples=20) < 1e-9


def test_a_tree_round_trips_through_its_spec(dual: Assembly) -> None:
    """assembly.spec keeps the explicit attach; rebuilt from YAML it is the same robot."""
    text = dual.to_yaml()
    assert "attach: torso.right" in text
    from modrobot import Spec

    again = Assembly.from_spec(Spec.from_text(text, "again.yaml"))
    assert again == dual


def test_a_tree_builds_with_a_site_per_end_effector(dual: Assembly, tmp_path: Path) -> None:
    """robot.xml has a site at each end-effector frame; the report lists them all."""
    dual.build(tmp_path / "out")
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "out" / "robot.xml"))
    assert {model.site(i).name for i in range(model.nsite)} == set(dual.ee_frames)
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["ee_frames"] == list(dual.ee_frames)


def test_tree_spec_mistakes_are_clear_errors() -> None:
    """A connector used twice, a connector that does not exist, and a branch without an
    end effector are each reported where they occur."""
    base = ["fixed_base", {"module": "torso", "id": "torso"}, "tool_flange"]
    with pytest.raises(ConnectorError, match=r"connector torso\.left is already in use"):
        Assembly.from_modules(
            [*base, {"module": "tool_flange", "id": "t2", "attach": "torso.left"}]
        )
    with pytest.raises(SpecError, match="no output connector 'lft'; did you mean 'left'"):
        Assembly.from_modules([*base, {"module": "tool_flange", "id": "t2", "attach": "torso.lft"}])
    with pytest.raises(AssemblyError, match=r"'j1' .* has no end-effector frame"):
        Assembly.from_modules([*base, {"module": "revolute", "attach": "torso.right"}])
