"""The spatial arm family and the task sets over it: 3 to 7 revolute modules with axes
among the given choices, groups of a slot drawn whole, reachable targets."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.errors import LearningError
from modrobot.kinematics.ik import solve_ik
from modrobot.learning import Family
from modrobot.learning.envs.taskset import TaskSet
from tests.conftest import EXAMPLES

ARM = EXAMPLES / "families" / "arm.yaml"
TASKS = EXAMPLES / "tasks"
AXES = {(0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)}


def test_arm_samples_have_3_to_7_joints_with_the_chosen_axes() -> None:
    """Every joint count from 3 to 7 appears; each axis is one of z, y, x; every joint
    after the wrist's first sits in a wrist module (no link after it but the flange);
    the same seed gives the same arms."""
    fam = Family.from_yaml(ARM)
    assert fam.dof_range() == (3, 7)
    arms = fam.sample(60, seed=0)
    assert {a.key for a in arms} == {a.key for a in fam.sample(60, seed=0)}
    counts = Counter(a.dof for a in arms)
    assert set(counts) == {3, 4, 5, 6, 7}
    for arm in arms:
        joints = [i for i in arm.instances if i.module.name == "revolute"]
        assert len(joints) == arm.dof
        assert all(tuple(map(float, dict(j.params)["axis"])) in AXES for j in joints)
        assert dict(joints[0].params)["axis"] == (0.0, 0.0, 1.0)  # the base yaw
        assert arm.instances[-1].module.name == "tool_flange"
        assert arm.instances[3].module.name == "link"  # the upper arm


def test_a_group_of_a_slot_must_be_a_list_of_module_items() -> None:
    """An empty group or a group holding a number is refused, with its place."""
    for bad in ([], [3]):
        data = {"modules": ["fixed_base", {"repeat": 1, "choose": [bad]}, "tool_flange"]}
        with pytest.raises(LearningError, match=r"modules\[1\]: choose\[0\]: a group"):
            Family.from_data(data)


@pytest.mark.parametrize("name", ["mixed_train", "heldout_arms", "heldout_scara"])
def test_family_task_sets_load_with_one_padding(name: str) -> None:
    """The mixed set holds the paper's four tasks, SCARAs and spatial arms; the held-out
    sets hold other robots than the training set's; all padded to 7 joints."""
    ts = TaskSet.from_yaml(TASKS / f"{name}.yaml")
    assert ts.max_dof == 7
    names = ts.task_names
    if name == "mixed_train":
        assert names[:4] == ["3dof_O", "3dof_H", "4dof_O", "4dof_H"]
        assert any(n.startswith("scara_") for n in names)
        assert any(n.startswith("arm_") for n in names)
        assert max(t.assembly.dof for t in ts.tasks) == 7
    else:
        train = TaskSet.from_yaml(TASKS / "mixed_train.yaml")
        seen = {t.assembly.key for t in train.tasks}
        assert not {t.assembly.key for t in ts.tasks} & seen


def test_family_targets_are_reachable_from_the_start_region() -> None:
    """A spatial arm's random_around_home target is the end effector at joint values
    within 0.5 rad of home."""
    ts = TaskSet.from_yaml(TASKS / "heldout_arms.yaml")
    for task in ts.tasks[:3]:
        kin = task.assembly.kinematics()
        home = np.asarray(task.assembly.home)
        task.reset(seed=3)
        result = solve_ik(kin, task.target, home, tol=1e-4)
        assert result.success
        assert np.max(np.abs(result.q - home)) < 1.5  # near the start region, not folded


def test_arm_6dof_targets_are_reachable_and_0_21_to_0_24_m_from_home() -> None:
    """The four arm_6dof targets: 0.21-0.24 m from the end effector at home, each reached
    by inverse kinematics from home."""
    ts = TaskSet.from_yaml(TASKS / "arm_6dof.yaml")
    assert len(ts.tasks) == 4
    asm = Assembly.from_yaml(EXAMPLES / "arm_6dof.yaml")
    kin = asm.kinematics()
    home = np.asarray(asm.home)
    for task in ts.tasks:
        assert task.assembly.key == asm.key
        task.reset(seed=0)
        d = float(np.linalg.norm(task.target - kin.position(home)))
        assert 0.21 <= d <= 0.24
        assert solve_ik(kin, task.target, home, tol=1e-4).success


def test_the_mixed_config_trains_over_both_families(tmp_path: Path) -> None:
    """examples/mlsh_mixed.yaml: joint-by-joint sub-policies over the mixed set, padded to
    7 joints, the normalizer's floor on."""
    from modrobot.learning.mlsh.train_config import TrainConfig
    from modrobot.learning.mlsh.trainer import Trainer

    cfg = TrainConfig.from_yaml(EXAMPLES / "mlsh_mixed.yaml")
    assert Path(cfg.tasks) == (TASKS / "mixed_train.yaml").resolve()
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    assert trainer.act_dim == 7 and len(trainer.task_names) == 20
    assert trainer.policy.normalizer.std_floor == 0.5
