"""A trained run's policy playing episodes in the viewer (examples/pretrained, NumPy)."""

from __future__ import annotations

import re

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
    assert r"4dof\_H: step 200" in viewer.policy_status.content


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


def test_a_task_name_with_markup_is_shown_as_text(viewer: Viewer) -> None:
    """A task named with markdown and HTML (a run folder from elsewhere) reaches the page's
    status line escaped: shown as written, never an image, a link or an element."""
    assert viewer.playback is not None
    name = "<img src=x onerror=alert(1)> ![t](http://example.com/t.png) [a](javascript:x)"
    envs = viewer.playback._envs
    envs[name] = envs["4dof_H"]
    try:
        viewer.play(name, realtime=False)
    finally:
        del envs[name]
    shown, _, rest = viewer.policy_status.content.partition(": step ")
    assert rest and re.search(r"(?<!\\)[<>!\[\]()]", shown) is None  # each one escaped
    assert re.sub(r"\\(.)", r"\1", shown) == name  # and shown as written
