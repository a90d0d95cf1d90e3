"""Collection beside the update (overlap_collect): each batch collected by the policy one
update old, deterministic, resumed to the bit, refused as a change on resume."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from modrobot.errors import LearningError
from modrobot.learning.mlsh.checkpoint import load_checkpoint, save_checkpoint
from modrobot.learning.mlsh.trainer import Trainer
from tests.learning.test_trainer import tiny_config, weights


def _same_weights(a: Path, b: Path) -> bool:
    wa, wb = weights(a), weights(b)
    return all(torch.equal(wa[k], wb[k]) for k in wa)


def _column(run: Path, column: str) -> list[str]:
    lines = (run / "metrics.csv").read_text().splitlines()
    index = lines[0].split(",").index(column)
    return [line.split(",")[index] for line in lines[1:]]


def test_batches_are_collected_on_a_thread_during_the_update(tmp_path: Path) -> None:
    """With the option, every batch but a period's first is collected on another thread
    while the previous iteration updates; the run is deterministic and differs from the
    run without it (the batches come from the policy one update old)."""
    cfg = tiny_config(overlap_collect=True)
    trainer = Trainer(cfg, tmp_path / "a", progress=False)
    threads: list[tuple[int, bool]] = []
    collect = trainer.collector.collect

    def counted(*args: Any) -> dict[str, np.ndarray]:
        threads.append((args[-1], threading.current_thread() is threading.main_thread()))
        return collect(*args)

    trainer.collector.collect = counted  # type: ignore[method-assign]
    trainer.train()
    # 3 iterations a period (warm-up 1, 2 joint): a period's first is collected in place
    assert [it for it, main in threads] == list(range(6))
    assert [it for it, main in threads if main] == [0, 3]
    Trainer(cfg, tmp_path / "b", progress=False).train()
    assert _same_weights(tmp_path / "a", tmp_path / "b")
    assert _column(tmp_path / "a", "policy_loss") == _column(tmp_path / "b", "policy_loss")
    Trainer(tiny_config(), tmp_path / "plain", progress=False).train()
    assert not _same_weights(tmp_path / "a", tmp_path / "plain")


@pytest.mark.parametrize("at", [2, 3])
def test_a_resumed_run_ends_as_the_uninterrupted_one(tmp_path: Path, at: int) -> None:
    """Killed after iteration 2 (the next batch collected ahead, saved in the checkpoint)
    or 3 (before a new period: none ahead) and resumed, a run with the option ends with
    the uninterrupted run's weights and metrics."""
    cfg = tiny_config(overlap_collect=True)
    Trainer(cfg, tmp_path / "whole", progress=False).train()

    def kill(row: dict[str, Any]) -> None:
        if row["iteration"] == at:
            raise KeyboardInterrupt

    part = Trainer(cfg, tmp_path / "part", progress=False, on_iteration=kill)
    with pytest.raises(KeyboardInterrupt):
        part.train()
    saved = load_checkpoint(tmp_path / "part" / "checkpoint.pt")
    assert ("pending" in saved) == (at == 2)
    Trainer(cfg, tmp_path / "part", resume=True, progress=False).train()
    assert _same_weights(tmp_path / "whole", tmp_path / "part")
    for column in ("train_distance_mm", "policy_loss", "value_loss", "eval_worst_mm"):
        assert _column(tmp_path / "whole", column) == _column(tmp_path / "part", column)


def test_the_setting_is_no_change_of_a_resumed_run(tmp_path: Path) -> None:
    """A run from before the setting resumes as one without it; turning it on (or off)
    on resume is refused with the setting named."""
    run = tmp_path / "run"
    Trainer(tiny_config(total_steps=40), run, progress=False).train()
    state = load_checkpoint(run / "checkpoint.pt")
    del state["config"]["overlap_collect"]
    save_checkpoint(run / "checkpoint.pt", state)
    resumed = Trainer(tiny_config(total_steps=80), run, resume=True, progress=False)
    assert resumed.resumes[-1]["changed"] == {"total_steps": [40, 80]}
    with pytest.raises(LearningError, match="overlap_collect: False -> True"):
        Trainer(tiny_config(total_steps=80, overlap_collect=True), run, resume=True)


def test_a_batch_collected_ahead_bootstraps_from_the_current_networks(tmp_path: Path) -> None:
    """The episodes collected by the policy one update old are trained on with every value
    of the current networks, the bootstrap values after their last step too (the critic's
    and each master's): else their last steps' advantages mix two critics."""
    trainer = Trainer(tiny_config(overlap_collect=True), tmp_path / "a", progress=False)
    checked: list[int] = []
    refresh = trainer._refresh_old_policy

    def checking(raw: dict[str, np.ndarray]) -> None:
        refresh(raw)
        pol = trainer.policy
        with torch.no_grad():
            xf = torch.as_tensor(raw["last_x"])
            np.testing.assert_allclose(raw["last_value"], pol.critic(xf).double().numpy())
            for w, worker in enumerate(trainer.workers):
                assert worker.master is not None
                want = worker.master.value(xf[w : w + 1]).double().numpy()
                np.testing.assert_allclose(raw["last_mvalue"][w : w + 1], want)
        checked.append(trainer.iteration)

    trainer._refresh_old_policy = checking  # type: ignore[method-assign]
    trainer.train()
    assert checked == [1, 2, 4, 5]
