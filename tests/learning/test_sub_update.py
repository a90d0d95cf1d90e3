"""The sub-policy and critic update on hand-written gradients is the autograd update, up
to float rounding: on one iteration's batch for every network kind, and over a short
training."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from modrobot.learning.mlsh import trainer as trainer_module
from modrobot.learning.mlsh.checkpoint import load_checkpoint
from modrobot.learning.mlsh.metrics import read_metrics
from modrobot.learning.mlsh.ppo import gae
from modrobot.learning.mlsh.sub_update import UpdateSettings, update_subpolicies
from modrobot.learning.mlsh.trainer import Trainer
from tests.learning.autograd_update import autograd_update
from tests.learning.test_trainer import tiny_config

KINDS = {
    "ppo": {"algorithm": "ppo"},
    "residual": {},
    "none": {"sharing": "none"},
    "joint": {"sharing": "joint", "env": {"max_steps": 10, "joint_features": True}},
    # 40 samples in minibatches of 20 (the other joint kind: 40 in 16, 16 and 8)
    "joint, even": {
        "sharing": "joint",
        "env": {"max_steps": 10, "joint_features": True},
        "minibatch_size": 20,
    },
}


def _batch(tmp_path: Path, **changes: Any) -> tuple[Trainer, tuple[torch.Tensor, ...]]:
    settings = {"num_envs": 4, "envs_per_task": 1, "minibatch_size": 16, "epochs": 3}
    cfg = tiny_config(**{**settings, **changes})
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    trainer._new_period()
    b = trainer._rollout().steps
    adv, ret = gae(b.rewards, b.values, b.dones, b.last_value, cfg.gamma, cfg.gae_lambda)
    n = adv.size
    mask = np.broadcast_to(b.action_mask, b.actions.shape).reshape(n, -1).copy()
    return trainer, (
        torch.as_tensor(b.obs.reshape(n, -1)),
        torch.as_tensor(b.actions.reshape(n, -1)),
        torch.as_tensor(b.logprobs.reshape(n), dtype=torch.float32),
        torch.as_tensor(b.subpolicy.reshape(n)),
        torch.as_tensor(mask),
        torch.as_tensor(adv.reshape(n), dtype=torch.float32),
        torch.as_tensor(ret.reshape(n), dtype=torch.float32),
    )


@pytest.mark.parametrize("train_policy", [True, False])
@pytest.mark.parametrize("kind", list(KINDS))
def test_update_is_the_autograd_update(tmp_path: Path, kind: str, train_policy: bool) -> None:
    """Twice in a row (Adam's moments carried): the same weights, moments, step counts and
    losses as autograd, clip_grad_norm_ and Adam per minibatch, to float32 rounding."""
    trainer, data = _batch(tmp_path, **KINDS[kind])
    cfg = trainer.cfg
    settings = UpdateSettings(
        cfg.epochs, cfg.minibatch_size, cfg.clip, cfg.ent_coef, cfg.max_grad_norm
    )
    pol = trainer.policy
    nets = (pol.subs, pol.critic, trainer.sub_opt, trainer.critic_opt)
    twins = copy.deepcopy(nets)
    for seed in (1, 2):
        ours = update_subpolicies(
            *nets, *data, settings, torch.Generator().manual_seed(seed), train_policy
        )
        ref = autograd_update(
            *twins, *data, settings, torch.Generator().manual_seed(seed), train_policy
        )
        for key, value in ref.items():
            assert ours[key] == pytest.approx(value, rel=1e-4, abs=1e-7), key
    for net, twin in ((nets[0], twins[0]), (nets[1], twins[1])):
        for (name, p), q in zip(net.named_parameters(), twin.parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-6, msg=name)
    for opt, twin_opt in ((nets[2], twins[2]), (nets[3], twins[3])):
        ours_state, ref_state = opt.state_dict()["state"], twin_opt.state_dict()["state"]
        assert ours_state.keys() == ref_state.keys()
        for i, st in ref_state.items():
            assert float(ours_state[i]["step"]) == float(st["step"])
            for key in ("exp_avg", "exp_avg_sq"):
                torch.testing.assert_close(ours_state[i][key], st[key], rtol=1e-3, atol=1e-8)


def test_training_follows_the_autograd_curve(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A short MLSH run (warm-up, then joint updates) trained with either update: the
    same training distances and losses, weights close at the end."""
    cfg = tiny_config(total_steps=200, eval_every=100)
    Trainer(cfg, tmp_path / "ours", progress=False).train()
    monkeypatch.setattr(trainer_module, "update_subpolicies", autograd_update)
    Trainer(cfg, tmp_path / "ref", progress=False).train()
    rows = [read_metrics(tmp_path / run / "metrics.csv") for run in ("ours", "ref")]
    assert len(rows[0]) == len(rows[1]) == 10
    for ours, ref in zip(*rows, strict=True):
        for key in ("train_distance_mm", "policy_loss", "value_loss", "eval_worst_mm"):
            if ref[key] != "":
                assert float(ours[key]) == pytest.approx(float(ref[key]), rel=1e-3, abs=1e-5)
    states = [load_checkpoint(tmp_path / run / "checkpoint.pt") for run in ("ours", "ref")]
    for part in ("subs", "critic"):
        for key, value in states[1]["policy"][part].items():
            torch.testing.assert_close(states[0]["policy"][part][key], value, rtol=1e-3, atol=1e-5)
