"""Joint frames (env.joint_frames): per-joint features that do not depend on the world
axes, in the single-task path and in the layout."""

from __future__ import annotations

import numpy as np
import pytest

from modrobot.errors import LearningError
from modrobot.learning import ReachTask
from modrobot.learning.envs.config import ReachConfig
from modrobot.learning.envs.frames import columns_in_frames, frames, in_frames, joint_axes
from tests.conftest import EXAMPLES

FRAMES = {"joint_features": True, "joint_frames": True}


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _features(cdof: np.ndarray, columns: np.ndarray, error: np.ndarray) -> np.ndarray:
    frame = frames(joint_axes(cdof, columns), columns)
    return np.concatenate((columns_in_frames(frame, columns), in_frames(frame, error)), -1)


def test_frame_features_do_not_change_when_the_world_turns() -> None:
    """Axes, Jacobian columns and the error turned by any rotation: the columns and the
    error in the joint frames stay the same (revolute joints, a prismatic one, and a
    revolute joint with the end effector on its axis)."""
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(5, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    lever = rng.normal(size=(5, 3))
    columns = np.cross(axes, lever)
    columns[3] = 0.0  # the end effector on this joint's axis
    cdof = np.concatenate((axes, rng.normal(size=(5, 3))), 1)
    cdof[4, :3] = 0.0  # a prismatic joint: its cdof and its column are its axis
    cdof[4, 3:] = axes[4]
    columns[4] = axes[4]
    error = rng.normal(size=3)
    want = _features(cdof, columns, error)
    assert np.allclose(want[:3, :3][:, [0, 2]], 0.0, atol=1e-12)  # revolute: (0, r, 0)
    assert np.allclose(want[:3, 1], np.linalg.norm(columns[:3], axis=1))
    assert np.allclose(want[4, :3], [0.0, 0.0, 1.0])  # prismatic: along its axis
    assert np.allclose(np.linalg.norm(want[:, 3:], axis=1), np.linalg.norm(error))
    for _ in range(5):
        rot = _rotation(rng)
        turned = np.concatenate((cdof[:, :3] @ rot.T, cdof[:, 3:] @ rot.T), 1)
        got = _features(turned, columns @ rot.T, rot @ error)
        # the fallback frames (prismatic, on-axis) follow the world axes: the columns
        # stay, the error's components across the axis may turn about it
        assert np.allclose(got[:3], want[:3], atol=1e-10)
        assert np.allclose(got[3:, :3], want[3:, :3], atol=1e-10)
        assert np.allclose(got[3:, 5], want[3:, 5], atol=1e-10)  # along the axis


def test_a_joint_reads_its_error_along_its_motion() -> None:
    """On a SCARA and on the spatial arm: each joint's frame_error along y times its lever
    arm is its error_gradient, and frame_error has the length of ee_error."""
    for robot in ("scara_4dof.yaml", "arm_6dof.yaml"):
        task = ReachTask(EXAMPLES / robot, config=FRAMES)
        obs, _ = task.reset(seed=3)
        lay = task.layout
        jac = obs[lay["jacobian"].slice].reshape(-1, 3)
        err = obs[lay["frame_error"].slice].reshape(-1, 3)
        assert np.allclose(err[:, 1] * jac[:, 1], obs[lay["error_gradient"].slice], atol=1e-5)
        length = np.linalg.norm(obs[lay["ee_error"].slice])
        assert np.allclose(np.linalg.norm(err, axis=1), length, rtol=1e-5)
        vel = obs[lay["frame_velocity"].slice].reshape(-1, 3)
        assert vel.shape == (task.dof, 3)


def test_joint_frames_need_joint_features() -> None:
    """joint_frames without joint_features is refused, naming both."""
    with pytest.raises(LearningError, match="joint_frames: expected joint_features: true"):
        ReachConfig(joint_frames=True)


def test_joint_frames_off_keeps_old_fingerprints() -> None:
    """A config without joint_frames writes no joint_frames key (task-set hashes stay)."""
    assert "joint_frames" not in ReachConfig().to_dict()
    assert ReachConfig(**FRAMES).to_dict()["joint_frames"] is True
    assert "observe_targets" not in ReachConfig().to_dict()
    assert ReachConfig(observe_targets=True).to_dict()["observe_targets"] is True


def test_a_prismatic_joint_off_the_end_effectors_branch_keeps_its_axis() -> None:
    """A prismatic joint that does not move the end effector (another branch of a tree)
    has a zero Jacobian column: its frame's z is still its axis (MuJoCo's cdof), and the
    frame is a rotation, so that the error keeps its length in it."""
    axis = np.array([[0.0, 0.6, 0.8]])
    cdof = np.concatenate((np.zeros((1, 3)), axis), 1)
    columns = np.zeros((1, 3))
    frame = frames(joint_axes(cdof, columns), columns)[0]
    assert np.allclose(frame[2], axis[0])
    assert np.allclose(frame @ frame.T, np.eye(3))
    error = np.array([0.3, -0.2, 0.5])
    assert np.isclose(np.linalg.norm(in_frames(frame[None], error)), np.linalg.norm(error))
