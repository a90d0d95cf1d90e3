"""Review checks of task entries with their own perturbation: a bad setting is the
entry's error; results.json names the perturbation an entry acted under; the task set's
fingerprint, which a resume compares, reads every task's perturbation."""

from __future__ import annotations

from pathlib import Path

import pytest

from modrobot.errors import LearningError
from modrobot.learning.envs.perturb import Perturbation
from modrobot.learning.envs.taskset import TaskSet
from modrobot.learning.results.report import evaluate_run, taskset_of
from tests.conftest import EXAMPLES
from tests.learning.test_perturb_per_task import ROBOT, TARGET, task_file


def test_the_fingerprint_tells_a_perturbed_entry_from_a_nominal_one(tmp_path: Path) -> None:
    """The same task nominal and under the default model are different task sets: a
    resume given a config whose task file perturbs an entry the run's did not must see
    the change (``modrobot train CONFIG --resume RUN``). A nominal set's hash is what it
    was before perturbations were read."""
    entry = f"{{name: a, robot: {ROBOT}, target: {TARGET}"
    for sub in ("n", "p", "l"):
        (tmp_path / sub).mkdir()
    nominal = TaskSet.from_yaml(task_file(tmp_path / "n", [entry + "}"]))
    perturbed = TaskSet.from_yaml(task_file(tmp_path / "p", [entry + ", perturbation: true}"]))
    latency = TaskSet.from_yaml(task_file(tmp_path / "l", [entry + ", perturbation: latency}"]))
    assert nominal.tasks[0].perturbation != perturbed.tasks[0].perturbation
    assert len({nominal.fingerprint(), perturbed.fingerprint(), latency.fingerprint()}) == 3
    assert nominal.fingerprint() == nominal.fingerprint(perturbations=False)
    assert perturbed.fingerprint(perturbations=False) == nominal.fingerprint()


def test_a_resume_under_another_perturbation_is_refused_an_older_run_resumes(
    tmp_path: Path,
) -> None:
    """A nominal run resumed on the same tasks under the perturbation model is made on
    another task set; a run recorded before perturbations were in the hash (its hash
    without them, no marker) still resumes on its own tasks."""
    from modrobot.learning.mlsh.checkpoint import load_checkpoint, save_checkpoint
    from modrobot.learning.mlsh.trainer import Trainer
    from tests.learning.test_trainer import tiny_config

    entry = f"{{name: a, robot: {ROBOT}, target: {TARGET}"
    for sub in ("n", "p"):
        (tmp_path / sub).mkdir()
    nominal = task_file(tmp_path / "n", [entry + "}"])
    perturbed = task_file(tmp_path / "p", [entry + ", perturbation: true}"])
    plain = tmp_path / "plain"
    Trainer(tiny_config(tasks=str(nominal), total_steps=20), plain, progress=False).train()
    with pytest.raises(LearningError, match="another task set"):
        Trainer(
            tiny_config(tasks=str(perturbed), total_steps=40), plain, resume=True, progress=False
        )
    run = tmp_path / "run"
    Trainer(tiny_config(tasks=str(perturbed), total_steps=20), run, progress=False).train()
    state = load_checkpoint(run / "checkpoint.pt")
    assert state["fingerprint_perturbations"] is True
    del state["fingerprint_perturbations"]  # as a run made before recorded it
    own = taskset_of(tiny_config(tasks=str(perturbed)))
    assert state["fingerprint"] == own.fingerprint() != own.fingerprint(perturbations=False)
    state["fingerprint"] = own.fingerprint(perturbations=False)
    save_checkpoint(run / "checkpoint.pt", state)
    resumed = Trainer(
        tiny_config(tasks=str(perturbed), total_steps=40), run, resume=True, progress=False
    )
    resumed.train()
    assert resumed.steps >= 40


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("{obs_noise: abc}", r"perturbation.obs_noise: expected a number >= 0 \[m\], got 'abc'"),
        ("{kp_scale: [1]}", r"perturbation.kp_scale: expected \[low, high\].*got \(1,\)"),
        ("{mass_scale: ab}", r"perturbation.mass_scale: expected \[low, high\].*got 'ab'"),
        ("{action_latency: 1.5}", r"perturbation.action_latency: expected .* >= 0, got 1.5"),
        ("{action_latency: -1}", r"perturbation.action_latency: expected .* >= 0, got -1"),
    ],
)
def test_a_bad_setting_of_an_entry_s_perturbation_says_where_and_what(
    tmp_path: Path, value: str, message: str
) -> None:
    """A mapping's setting of the wrong kind is the entry's error (its file and index,
    the setting, what was expected, what was found; the set's: its file), not a TypeError
    or a latency of 1.5 steps that fails later in the batch's buffers."""
    path = task_file(tmp_path, [f"{{robot: {ROBOT}, target: {TARGET}, perturbation: {value}}}"])
    with pytest.raises(LearningError, match=message) as info:
        TaskSet.from_yaml(path)
    assert f"{path}: tasks[0]" in str(info.value)
    path = task_file(
        tmp_path, [f"{{robot: {ROBOT}, target: {TARGET}}}"], f"perturbation: {value}\n"
    )
    with pytest.raises(LearningError, match=message) as info:
        TaskSet.from_yaml(path)  # the set's own: its file too
    assert str(info.value).startswith(f"{path}: perturbation.")


def test_results_json_names_the_perturbation_an_entry_acted_under(tmp_path: Path) -> None:
    """An entry's own perturbation acts in the nominal evaluation and instead of the
    evaluation's model (``taskset._tasks_of``): results.json says so per task (the
    nominal column's, and the perturbed column's where it is not the model named at the
    top), so that no row reads as nominal or as the model's when it was not."""
    arm = (EXAMPLES / "arm_6dof.yaml").resolve()
    head = (
        "env: {substeps: 20, action_mode: delta, max_delta: 0.05, max_steps: 30, "
        "init: random, init_range: 0.5, joint_features: true}\nmax_dof: 7\ntasks:\n"
    )
    target = "target: [0.2166, 0.0059, 1.1198]"
    entries = [
        f"  - {{name: a, robot: {arm}, {target}}}",
        f"  - {{name: b, robot: {arm}, {target}, perturbation: latency}}",
        f"  - {{name: c, robot: {arm}, {target}, perturbation: false}}",
    ]
    path = tmp_path / "mixed.yaml"
    path.write_text(head + "\n".join(entries) + "\n")
    data = evaluate_run(
        EXAMPLES / "pretrained_universal",
        episodes=1,
        tasks=path,
        plots=False,
        out_dir=tmp_path / "out",
        perturbed=Perturbation.only("noise"),
    )["json"]
    assert data["perturbation"] == ["noise"]
    rows = {row["task"]: row for row in data["tasks"]}
    assert "perturbation" not in rows["a"] and "perturbation" not in rows["a"]["perturbed"]
    assert rows["b"]["perturbation"] == ["latency"]
    assert rows["b"]["perturbed"]["perturbation"] == ["latency"]
    assert "perturbation" not in rows["c"] and rows["c"]["perturbed"]["perturbation"] == []
    assert rows["c"]["perturbed"]["distance_mm_mean"] == rows["c"]["distance_mm_mean"]


def test_a_run_trained_under_its_set_s_perturbation_evaluates_without_a_warning(
    tmp_path: Path,
) -> None:
    """A task set perturbed as a whole (``perturbation: true`` at its top) trains
    perturbed; evaluate reads the same tasks nominal (and perturbed on request): the
    run's own, unchanged, so no "fingerprint differs" warning."""
    from modrobot.learning.mlsh.trainer import Trainer
    from tests.learning.test_trainer import tiny_config

    tasks = task_file(
        tmp_path, [f"{{name: a, robot: {ROBOT}, target: {TARGET}}}"], "perturbation: true\n"
    )
    run = tmp_path / "run"
    Trainer(tiny_config(tasks=str(tasks), total_steps=20), run, progress=False).train()
    out = evaluate_run(run, episodes=1, plots=False, out_dir=tmp_path / "eval")
    assert out["warnings"] == []
    from modrobot.learning.mlsh.checkpoint import load_checkpoint, save_checkpoint

    for name in ("best.pt", "checkpoint.pt"):  # another hash recorded: the warning stays
        state = load_checkpoint(run / name)
        state["fingerprint"] = "0" * 16
        save_checkpoint(run / name, state)
    out = evaluate_run(run, episodes=1, plots=False, out_dir=tmp_path / "eval2")
    assert any("fingerprint differs" in w for w in out["warnings"])


def test_the_set_s_perturbation_is_read_as_an_entry_s(tmp_path: Path) -> None:
    """At the top of a task file, ``latency`` is that part alone (as in an entry), and a
    value of the wrong kind is an error naming the file."""
    entry = f"{{name: a, robot: {ROBOT}, target: {TARGET}}}"
    latency = TaskSet.from_yaml(task_file(tmp_path, [entry], head="perturbation: latency\n"))
    assert latency.tasks[0].perturbation == Perturbation.only("latency")
    bad = task_file(tmp_path, [entry], head="perturbation: 7\n")
    with pytest.raises(LearningError, match=rf"{bad.name}: perturbation: expected true, false"):
        TaskSet.from_yaml(bad)
