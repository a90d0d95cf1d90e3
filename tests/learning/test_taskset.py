"""TaskSet: common padded spaces, masks, switching, carry-over, vector envs."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from modrobot.errors import LearningError
from modrobot.learning import ReachTask, TaskSet
from tests.conftest import EXAMPLES

PAPER = EXAMPLES / "tasks" / "scara_paper.yaml"


@pytest.fixture(scope="module")
def paper() -> TaskSet:
    return TaskSet.from_yaml(PAPER)


def test_paper_tasks_share_padded_spaces(paper: TaskSet) -> None:
    """Four tasks (3 and 4 DoF, H and O), spaces padded to 6 joints plus a descriptor."""
    assert paper.task_names == ["3dof_O", "3dof_H", "4dof_O", "4dof_H"]
    assert paper.max_dof == 6
    assert paper.action_space.shape == (6,)
    assert paper.observation_space.shape == (3 * 6 + 6 + 6,)
    check_env(paper, skip_render_check=True)


def test_masks_and_padding(paper: TaskSet) -> None:
    """For the 3 DoF tasks the fourth joint slot is padding: zero, masked, ignored."""
    obs, info = paper.reset(seed=0, options={"task": "3dof_O"})
    lay = paper.layout
    assert paper.action_mask().tolist() == [True, True, True, False, False, False]
    assert info["action_mask"].tolist() == [True, True, True, False, False, False]
    parts = lay.split(obs)
    assert parts["q"][3] == 0 and parts["qdot"][3] == 0 and parts["ctrl"][3] == 0
    assert parts["descriptor"].tolist() == [1, 1, 1, 0, 0, 0]
    mask = paper.obs_mask()
    assert mask.sum() == 3 * 3 + 6 + 6 and not mask[lay["q"].slice][3]
    a = np.array([0.5, 0.5, 0.5, 0.0, 0.0, 0.0])
    b = np.array([0.5, 0.5, 0.5, 1.0, -1.0, 1.0])
    paper.reset(seed=1, options={"task": 0})
    out_a = paper.step(a)[0]
    paper.reset(seed=1, options={"task": 0})
    out_b = paper.step(b)[0]
    np.testing.assert_array_equal(out_a, out_b)


def test_random_schedule_visits_every_task_reproducibly() -> None:
    """The random schedule is seeded: the same seed gives the same task sequence."""

    def sequence(seed: int) -> list[int]:
        ts = TaskSet.from_yaml(PAPER)
        ts.reset(seed=seed)
        out = [ts.active]
        for _ in range(30):
            ts.reset()
            out.append(ts.active)
        return out

    assert sequence(3) == sequence(3)
    assert set(sequence(3)) == {0, 1, 2, 3}


def test_fixed_and_cycle_schedules() -> None:
    """'fixed' stays on the chosen task; 'cycle' goes round."""
    fixed = TaskSet.from_yaml(PAPER, schedule="fixed")
    fixed.set_task(2)
    for _ in range(3):
        fixed.reset()
        assert fixed.active == 2
    cycle = TaskSet.from_yaml(PAPER, schedule="cycle")
    seen = []
    for _ in range(5):
        cycle.reset()
        seen.append(cycle.active)
    assert seen == [0, 1, 2, 3, 0]


def test_joint_states_carry_over_by_instance_id(paper: TaskSet) -> None:
    """Switching 4 DoF -> 3 DoF with carry_over keeps j1..j3 where they were."""
    paper.reset(seed=0, options={"task": "4dof_O"})
    for _ in range(10):
        paper.step(np.array([0.8, -0.6, 0.4, 1.0, 0.0, 0.0]))
    before = paper.task.joint_state()
    paper.reset(options={"task": "3dof_O", "carry_over": True})
    after = paper.task.joint_state()
    for name in ("j1_joint", "j2_joint", "j3_joint"):
        assert after[name][0] == pytest.approx(before[name][0], abs=1e-9)


@pytest.mark.parametrize("vector", ["sync", "async"])
def test_works_in_vector_envs(vector: str) -> None:
    """Sync and async vector envs step task sets, and all can be sent to one task."""
    make = [lambda: TaskSet.from_yaml(PAPER) for _ in range(2)]
    venv = (
        gym.vector.SyncVectorEnv(make)
        if vector == "sync"
        else gym.vector.AsyncVectorEnv(make, context="spawn")
    )
    try:
        obs, infos = venv.reset(seed=0, options={"task": 1})
        assert obs.shape == (2, 30)
        assert list(infos["task_index"]) == [1, 1]
        obs, rew, _, _, infos = venv.step(np.zeros((2, 6), dtype=np.float32))
        assert rew.shape == (2,) and np.all(np.isfinite(rew))
    finally:
        venv.close()


def test_taskset_from_a_family() -> None:
    """A task set can be built over generated robots."""
    ts = TaskSet.from_data(
        {"tasks": [{"family": "families/scara.yaml", "n": 3, "seed": 1}]}, base_dir=EXAMPLES
    )
    assert len(ts.tasks) == 3 and ts.max_dof == max(t.dof for t in ts.tasks)
    assert ts.task_names == ["scara_0", "scara_1", "scara_2"]


def test_bad_task_sets_are_clear_errors() -> None:
    """Unknown keys, empty sets and duplicate names are refused with the reason."""
    with pytest.raises(LearningError, match="did you mean 'tasks'"):
        TaskSet.from_data({"taks": []})
    with pytest.raises(LearningError, match="non-empty"):
        TaskSet.from_data({"tasks": []})
    task = ReachTask(EXAMPLES / "scara_3dof.yaml", name="same")
    with pytest.raises(LearningError, match="repeated: same"):
        TaskSet([task, task])


def test_joint_features_are_padded_joint_by_joint() -> None:
    """A task set with ``joint_features`` pads the Jacobian columns and error gradients
    slot by slot; the padded slots are masked and zero."""
    ts = TaskSet.from_yaml(EXAMPLES / "tasks" / "scara_paper.yaml", env={"joint_features": True})
    lay = ts.layout
    assert lay["jacobian"].size == 3 * ts.max_dof and lay["error_gradient"].size == ts.max_dof
    obs, info = ts.reset(seed=0, options={"task": "3dof_O"})
    task = ts.task
    raw = task._observation()
    jac = obs[lay["jacobian"].slice].reshape(ts.max_dof, 3)
    np.testing.assert_allclose(jac[:3].ravel(), raw[task.layout["jacobian"].slice], atol=1e-6)
    assert np.all(jac[3:] == 0.0) and np.all(obs[lay["error_gradient"].slice][3:] == 0.0)
    mask = info["obs_mask"]
    assert list(mask[lay["jacobian"].slice].reshape(ts.max_dof, 3).all(1)) == [True] * 3 + [
        False
    ] * (ts.max_dof - 3)
    np.testing.assert_array_equal(obs[lay["descriptor"].slice], info["action_mask"])
    steps = obs[lay["ik_step"].slice]
    np.testing.assert_allclose(steps[:3], raw[task.layout["ik_step"].slice], atol=1e-6)
    assert np.all(steps[3:] == 0.0) and list(mask[lay["ik_step"].slice]) == list(
        info["action_mask"]
    )


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "target: [0.3325683, 0.0657366, 0.3746]",
            "target: [abc, 0, 0]",
            r":\d+: tasks\[0\]\.target: expected 'random'",
        ),
        (
            "target: [0.3325683, 0.0657366, 0.3746]",
            "target: [true, 0, 0]",
            r":\d+: tasks\[0\]\.target: expected",
        ),
        ("max_dof: 6 ", "max_dof: 2.5 ", r":14: max_dof: expected an integer or null, got 2\.5"),
        ("max_dof: 6 ", "max_dof: 2 ", r":14: max_dof: 2 is below the largest task's DoF"),
        ("descriptor: true", "descriptor: 3", r":13: descriptor: expected true or false, got 3"),
        ("schedule: random", "schedule: cycel", r":12: schedule: .*did you mean 'cycle'"),
        ("robot: ../scara_3dof.yaml", "robot: [1]", r":18: tasks\[0\]\.robot: expected a string"),
    ],
)
def test_task_set_values_of_the_wrong_kind_name_the_line(
    tmp_path: Path, old: str, new: str, message: str
) -> None:
    """A task set's value of the wrong kind is an error naming the file, the line and the
    key (was a ValueError from a conversion, or silently truncated or accepted)."""
    text = PAPER.read_text()
    assert old in text
    path = tmp_path / "tasks.yaml"
    path.write_text(text.replace(old, new, 1).replace("../", f"{EXAMPLES}/"))
    with pytest.raises(LearningError, match=re.escape(str(path)) + message):
        TaskSet.from_yaml(path)


def test_a_twin_set_starts_and_steps_as_a_set_of_twins_built_anew(paper: TaskSet) -> None:
    """TaskSet.twin: twins of the tasks, the layout, masks and spaces of the set (its
    spaces copies with their own random generator), its own schedule state: the episodes
    of a set built anew from twins of the tasks, to the bit; the original untouched."""
    paper.reset(seed=11, options={"task": 2})
    before = [t.data.qpos.copy() for t in paper.tasks]
    twin = paper.twin()
    fresh = TaskSet(
        [t.twin() for t in paper.tasks],
        descriptor=paper.descriptor,
        schedule=paper.schedule,
        name=paper.name,
        max_dof=paper.max_dof,
    )
    assert twin.active == 0 and twin.next_task is None
    for mine, theirs in zip(twin.tasks, paper.tasks, strict=True):
        assert mine.model is theirs.model and mine.data is not theirs.data
    for space in ("observation_space", "action_space"):
        mine, theirs = getattr(twin, space), getattr(fresh, space)
        assert mine is not getattr(paper, space) and mine == theirs
        assert mine._np_random is None
    for i in range(len(paper.tasks)):
        assert np.array_equal(twin.obs_mask(i), fresh.obs_mask(i))
        assert np.array_equal(twin.action_mask(i), fresh.action_mask(i))
    rng = np.random.default_rng(4)
    actions = rng.uniform(-1, 1, (12, paper.max_dof)).astype(np.float32)
    for seed in (0, 1):  # the random schedule: drawn from each set's own generator
        runs = []
        for env in (twin, fresh):
            obs, info = env.reset(seed=seed)
            steps = [obs, info["obs_mask"], np.array(info["task_index"])]
            for a in actions:
                obs, reward, _, _, info = env.step(a)
                steps += [obs, np.array(reward), info["ee_position"]]
            runs.append(steps)
        for a, b in zip(*runs, strict=True):
            assert np.array_equal(a, b)
    assert paper.active == 2
    assert all(np.array_equal(t.data.qpos, q) for t, q in zip(paper.tasks, before, strict=True))


def test_a_set_of_perturbed_tasks_has_no_twin() -> None:
    perturbed = TaskSet.from_yaml(PAPER, perturbation=True)
    with pytest.raises(LearningError, match="perturbed"):
        perturbed.twin()
