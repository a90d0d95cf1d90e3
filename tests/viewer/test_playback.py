"""A trained run's policy playing episodes in the viewer (examples/pretrained, NumPy)."""

from __future__ import annotations

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.errors import ViewerError
from modrobot.viewer import Viewer
from tests.conftest import EXAMPLES

pytest.importorskip("gymnasium")

RUN = EXAMPLES / "pretrained"


@pytest.fixture(scope="module")
def viewer():
    v = Viewer(Assembly.from_yaml(EXAMPLES / "scara_4dof.yaml"), port=0, run=RUN)
    yield v
    v.stop()


def test_the_tasks_on_the_viewed_robot_can_be_played(viewer: Viewer) -> None:
    """Of the run's four tasks, the two on the 4 DoF SCARA are offered, in order."""
    assert viewer.playback is not None
    assert viewer.playback.tasks == ("4dof_O", "4dof_H")
    assert viewer.task_choice.options == ("4dof_O", "4dof_H")


def test_an_episode_reaches_the_task_target_and_is_drawn(viewer: Viewer) -> None:
    """From home toward the task's own target, the policy ends within 5 mm; every step is
    drawn (one pose per control step) and the last pose is the one shown."""
    assert viewer.playback is not None
    viewer.set_q(viewer.asm.home)
    target = viewer.playback.target_of("4dof_H")
    viewer.move_target(target, solve=False)
    drawn = viewer.updates
    distance = viewer.play("4dof_H", realtime=False)
    assert distance < 0.005
    assert viewer.updates - drawn == viewer.playback.horizon
    assert np.linalg.norm(viewer.ee_pose()[:3, 3] - target) == pytest.approx(distance, abs=1e-3)
    assert "4dof_H: step 200" in viewer.policy_status.content


def test_a_run_on_other_robots_is_refused_naming_them() -> None:
    """Viewing a robot the run has no task on is a ViewerError naming the run's robots."""
    asm = Assembly.from_yaml(EXAMPLES / "arm_6dof.yaml")
    with pytest.raises(ViewerError, match="expected one of its robots: scara_3dof, scara_4dof"):
        Viewer(asm, port=0, run=RUN)


def test_a_missing_run_is_refused_naming_it(tmp_path) -> None:
    """A run folder that does not exist is a ViewerError naming it."""
    asm = Assembly.from_yaml(EXAMPLES / "scara_4dof.yaml")
    with pytest.raises(ViewerError, match="no such run folder"):
        Viewer(asm, port=0, run=tmp_path / "missing")
