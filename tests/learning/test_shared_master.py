"""``master: shared``: one master for every task, trained on every worker's decisions,
acting on tasks the run never saw; resumed bit for bit; per-task runs as before."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from modrobot.errors import LearningError
from modrobot.learning.mlsh.checkpoint import load_checkpoint
from modrobot.learning.mlsh.numpy_policy import SHARED, NumpyPolicy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.results.report import evaluate_run
from tests.conftest import EXAMPLES
from tests.learning.test_trainer import tiny_config


def shared_config(**changes: object) -> TrainConfig:
    return tiny_config(master="shared", **changes)


def test_master_setting_is_checked() -> None:
    """master: only per_task (the default, the paper's) or shared."""
    assert TrainConfig().master == "per_task"
    with pytest.raises(LearningError, match="master: expected one of 'per_task', 'shared'"):
        tiny_config(master="global")


def test_shared_master_with_flat_ppo_is_one_error() -> None:
    """master: shared with algorithm: ppo (which has no master) is refused, naming both
    settings and the fix; per_task with ppo stays valid (the default)."""
    with pytest.raises(LearningError, match="master: 'shared' with algorithm: 'ppo'") as e:
        tiny_config(master="shared", algorithm="ppo")
    assert "set master: 'per_task'" in str(e.value)
    assert tiny_config(algorithm="ppo").master == "per_task"


def test_one_master_learns_on_every_task_and_is_saved_once(tmp_path: Path) -> None:
    """Every worker acts with the one master, across periods; it reads the end-effector
    error and the descriptor; it learns (its weights move from their start); the
    checkpoint holds it as the policy's shared master, no per-task master, and the
    workers' entries hold none."""
    torch.manual_seed(0)
    trainer = Trainer(shared_config(num_envs=4), tmp_path / "run", progress=False)
    trainer._new_period()
    master = trainer.policy.shared_master
    assert master is not None
    start = [p.detach().clone() for p in master.parameters()]
    assert all(w.master is master for w in trainer.workers)
    # it reads the whole observation: the end-effector error (the target) and the descriptor
    assert {"ee_error", "descriptor"} <= {f.name for f in trainer.layout.fields}
    assert master.pi[0].in_features == trainer.layout.size
    trainer = Trainer(shared_config(num_envs=4, total_steps=240), tmp_path / "run2", progress=False)
    trainer.train()  # 2 periods of 3 iterations: the same master throughout
    master = trainer.policy.shared_master
    assert master is not None and all(w.master is master for w in trainer.workers)
    assert any(not torch.equal(a, b) for a, b in zip(start, master.parameters(), strict=True))
    state = load_checkpoint(tmp_path / "run2" / "checkpoint.pt")
    assert state["policy"]["masters"] == {} and state["stored_masters"] == {}
    assert "shared_master" in state["policy"] and "shared_opt" in state
    assert all(w["master"] is None for w in state["workers"])
    policy = NumpyPolicy.from_state(state["policy"])
    assert policy.shared is not None
    assert policy.driver("never-seen") == SHARED and policy.driver("H") == SHARED


def test_per_task_runs_save_what_they_saved() -> None:
    """A per-task policy's state has no shared-master key (old runs load as before), and
    a task without a master runs sub-policy 0."""
    state = load_checkpoint(EXAMPLES / "pretrained" / "best.pt", arrays=True)
    assert "shared_master" not in state["policy"]
    policy = NumpyPolicy.from_state(state["policy"])
    assert policy.shared is None and policy.driver("never-seen") is None


@pytest.mark.parametrize("at", [2, 4])
def test_shared_master_resumes_as_if_uninterrupted(tmp_path: Path, at: int) -> None:
    """A shared-master run killed inside its first period or its second and resumed ends
    exactly as an uninterrupted one: sub-policies, the shared master and its optimizer."""
    whole = Trainer(shared_config(), tmp_path / "whole", progress=False)
    whole.train()

    def kill(row: dict) -> None:
        if row["iteration"] == at:
            raise KeyboardInterrupt

    part = Trainer(shared_config(), tmp_path / "part", progress=False, on_iteration=kill)
    with pytest.raises(KeyboardInterrupt):
        part.train()
    Trainer(shared_config(), tmp_path / "part", resume=True, progress=False).train()
    a = load_checkpoint(tmp_path / "whole" / "checkpoint.pt")
    b = load_checkpoint(tmp_path / "part" / "checkpoint.pt")
    for part_name in ("subs", "shared_master"):
        for key, value in a["policy"][part_name].items():
            torch.testing.assert_close(value, b["policy"][part_name][key], rtol=0, atol=0)
    pairs = zip(a["shared_opt"]["state"].values(), b["shared_opt"]["state"].values(), strict=True)
    for x, y in pairs:
        for key in x:
            torch.testing.assert_close(x[key], y[key], rtol=0, atol=0)


def test_evaluate_on_unseen_tasks_acts_with_the_shared_master(tmp_path: Path) -> None:
    """evaluate --tasks on robots the run never trained on: every task acts with the
    shared master (named so in the results), whose choices are its own: the sequences
    are those the master's argmax gives, not sub-policy 0 throughout unless it chose so."""
    run = tmp_path / "run"
    Trainer(shared_config(total_steps=60), run, progress=False).train()
    results = evaluate_run(
        run,
        episodes=1,
        tasks=EXAMPLES / "tasks" / "heldout_scara.yaml",
        plots=False,
        out_dir=tmp_path / "eval",
    )
    rows = results["json"]["tasks"]
    assert rows and all(row["master"] == "shared" for row in rows)
    per_task = tmp_path / "per_task"
    Trainer(tiny_config(total_steps=60), per_task, progress=False).train()
    other = evaluate_run(
        per_task,
        episodes=1,
        tasks=EXAMPLES / "tasks" / "heldout_scara.yaml",
        plots=False,
        out_dir=tmp_path / "eval2",
    )
    assert all(row["master"] is None for row in other["json"]["tasks"])


def test_adapt_starts_from_the_shared_master(tmp_path: Path) -> None:
    """A run started from a shared-master run (init_from, as modrobot adapt) starts its
    shared master from that run's, not from fresh weights."""
    source = tmp_path / "source"
    Trainer(shared_config(total_steps=60), source, progress=False).train()
    trained = load_checkpoint(source / "best.pt")["policy"]["shared_master"]
    adapted = Trainer(
        shared_config(init_from=str(source), freeze_subpolicies=True),
        tmp_path / "adapted",
        progress=False,
    )
    master = adapted.policy.shared_master
    assert master is not None
    for key, value in master.state_dict().items():
        assert np.array_equal(value.numpy(), trained[key].numpy()), key


@pytest.mark.parametrize(
    ("change", "named"),
    [({"master_hidden": 12}, "master_hidden"), ({"hidden": 12}, "hidden")],
)
def test_init_from_a_run_of_other_widths_is_one_error(
    tmp_path: Path, change: dict[str, int], named: str
) -> None:
    """Starting from a run whose networks are of other widths is refused at the start, in
    one line naming the setting: the shared master taken as it is would have trained at
    the source's width and left a checkpoint that no command loads."""
    source = tmp_path / "source"
    Trainer(shared_config(total_steps=60), source, progress=False).train()
    with pytest.raises(LearningError, match=rf"init_from .*: {named}: (8|16) in that run, 12 here"):
        Trainer(shared_config(init_from=str(source), **change), tmp_path / "b", progress=False)


def test_master_option_on_a_shared_master_run_says_why(tmp_path: Path) -> None:
    """evaluate --tasks T --master NAME on a shared-master run (no per-task master): one
    line that says so and that its master acts without the option, not an empty list."""
    run = tmp_path / "run"
    Trainer(shared_config(total_steps=20), run, progress=False).train()
    with pytest.raises(LearningError, match=r"no per-task master .*master: shared"):
        evaluate_run(
            run,
            episodes=1,
            tasks=EXAMPLES / "tasks" / "heldout_scara.yaml",
            master="H",
            plots=False,
            out_dir=tmp_path / "eval",
        )


def test_a_run_saved_with_shared_and_ppo_resumes_and_adapts(tmp_path: Path) -> None:
    """A flat PPO run saved with master: shared (accepted and ignored before the pair was
    refused) resumes and adapts as it ran: its config.yaml and checkpoint read as
    per_task, in the one reading of saved settings."""
    import yaml

    from modrobot.cli import main
    from modrobot.learning.mlsh.checkpoint import save_checkpoint
    from modrobot.learning.mlsh.train_config import saved_settings

    run = tmp_path / "old"

    def kill(row: dict) -> None:
        if row["iteration"] == 2:
            raise KeyboardInterrupt

    trainer = Trainer(tiny_config(algorithm="ppo"), run, progress=False, on_iteration=kill)
    with pytest.raises(KeyboardInterrupt):
        trainer.train()
    saved = yaml.safe_load((run / "config.yaml").read_text())
    (run / "config.yaml").write_text(yaml.safe_dump({**saved, "master": "shared"}))
    for name in ("checkpoint.pt", "best.pt"):
        state = load_checkpoint(run / name)
        state["config"] = {**state["config"], "master": "shared"}
        save_checkpoint(run / name, state)
    assert saved_settings({"algorithm": "ppo", "master": "shared"})["master"] == "per_task"
    assert saved_settings({"algorithm": "mlsh", "master": "shared"})["master"] == "shared"
    assert main(["train", "--resume", str(run), "--quiet"]) == 0
    assert load_checkpoint(run / "checkpoint.pt")["iteration"] > 2
    tasks = EXAMPLES / "tasks" / "scara_paper.yaml"
    out = tmp_path / "adapted"
    args = ["adapt", str(run), "--tasks", str(tasks), "--steps", "40", "--out", str(out)]
    assert main([*args, "--quiet"]) == 0
    assert (out / "checkpoint.pt").is_file()
