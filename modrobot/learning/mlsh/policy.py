"""The hierarchical policy as one object: normalizer, sub-policies, masters, and the
acting logic shared by training, evaluation and export."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from ...errors import LearningError
from ..envs.layout import ObservationLayout
from .networks import (
    JOINT_INPUTS,
    Critic,
    JointSubPolicies,
    Master,
    ObsNormalizer,
    SubPolicies,
    joint_indices,
)
from .normalizer import floor_groups
from .train_config import TrainConfig


@dataclass
class Hierarchy:
    """Everything needed to act: the shared parts and one master per task.

    Attributes:
        obs_dim: Padded observation size.
        act_dim: Padded action size.
        k: Number of sub-policies.
        macro: Steps between master decisions.
        subs: The sub-policies.
        critic: Low-level critic.
        normalizer: Observation normalizer.
        masters: The latest master trained on each task, by task name (MLSH only).
        master_hidden: Width of the masters' hidden layers.
        shared_master: The one master of every task (``master: shared``), which acts
            on any task without a master of its own; ``None``: per-task masters only.
    """

    obs_dim: int
    act_dim: int
    k: int
    macro: int
    subs: SubPolicies | JointSubPolicies
    critic: Critic
    normalizer: ObsNormalizer
    masters: dict[str, Master] = field(default_factory=dict)
    master_hidden: int = 32
    shared_master: Master | None = None

    @classmethod
    def create(
        cls,
        obs_dim: int,
        act_dim: int,
        k: int,
        macro: int,
        hidden: int,
        master_hidden: int,
        log_std: float,
        sharing: str = "none",
        layout: ObservationLayout | None = None,
        joint: Mapping[str, Any] | None = None,
        std_floor: float = 0.0,
    ) -> Hierarchy:
        """Fresh networks (initialized from torch's current random state).

        ``sharing="joint"`` needs the padded observation ``layout``: the joint-by-joint
        sub-policies find each slot's features in it, and the normalizer shares the
        statistics of a feature across slots. (``joint``: those inputs as
        :func:`joint_indices` gives them, or as :meth:`state` keeps them, instead.)
        ``std_floor`` (with ``layout``): the normalizer's standard deviation floor
        (:class:`ObsNormalizer`; 0: none).
        """
        subs: SubPolicies | JointSubPolicies
        if sharing == "joint":
            if joint is None:
                if layout is None:
                    raise LearningError("sharing: joint needs the observation layout")
                joint = joint_indices(layout, act_dim)
            subs = JointSubPolicies(
                obs_dim,
                act_dim,
                k,
                np.asarray(joint["joint_index"]),
                np.asarray(joint["global_index"]),
                np.asarray(joint["sign"]),
                np.asarray(joint["scaled"]),
                np.asarray(joint["error_inputs"]),
                hidden,
                log_std,
            )
            normalizer = ObsNormalizer(
                obs_dim,
                joint.get("clip", 10.0),
                groups=joint.get("groups"),
                center=joint.get("center"),
            )
        else:
            subs = SubPolicies(obs_dim, act_dim, k, hidden, log_std, sharing)
            normalizer = ObsNormalizer(obs_dim)
        if std_floor > 0 and layout is not None:
            normalizer.set_floor(std_floor, *floor_groups(layout))
        return cls(
            obs_dim=obs_dim,
            act_dim=act_dim,
            k=k,
            macro=macro,
            subs=subs,
            critic=Critic(obs_dim, hidden),
            normalizer=normalizer,
            master_hidden=master_hidden,
        )

    @classmethod
    def for_config(
        cls, cfg: TrainConfig, obs_dim: int, act_dim: int, layout: ObservationLayout | None
    ) -> Hierarchy:
        """Fresh networks with a training config's sizes and sharing."""
        return cls.create(
            obs_dim,
            act_dim,
            cfg.k,
            cfg.macro_duration,
            cfg.hidden,
            cfg.master_hidden,
            cfg.log_std_init,
            cfg.sharing,
            layout,
            std_floor=cfg.obs_std_floor,
        )

    def new_master(self) -> Master:
        """A freshly initialized master."""
        return Master(self.obs_dim, self.k, self.master_hidden)

    @torch.no_grad()
    def act(
        self,
        obs: np.ndarray,
        mask_obs: np.ndarray,
        mask_act: np.ndarray,
        masters: list[Master | None],
        current: np.ndarray,
        step: int,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Actions for a batch of environments at control step ``step`` of their episode.

        Args:
            obs: Raw observations, (n, obs_dim).
            mask_obs: Observation masks, (n, obs_dim).
            mask_act: Action masks, (n, act_dim).
            masters: The master of each environment (``None``: sub-policy 0).
            current: The sub-policy each environment runs now (updated at macro steps).
            step: Control step within the episode (masters decide when ``step % macro``
                is 0).
            deterministic: Mean actions and the master's most likely choice.

        Returns:
            ``(actions, current)``.
        """
        x = torch.as_tensor(self.normalizer(obs, mask_obs))
        if step % self.macro == 0:
            current = current.copy()
            for i, master in enumerate(masters):
                if master is None:
                    current[i] = 0
                    continue
                logits = master.logits(x[i : i + 1])[0]
                if deterministic:
                    current[i] = int(torch.argmax(logits))
                else:
                    current[i] = int(torch.distributions.Categorical(logits=logits).sample())
        which = torch.as_tensor(current, dtype=torch.long)
        mask = torch.as_tensor(mask_act, dtype=torch.float32)
        if deterministic:
            action = self.subs.mean(x, which, mask) * mask
        else:
            action, _ = self.subs.sample(x, which, mask)
        return action.numpy(), current

    def state(self) -> dict[str, Any]:
        """Plain state for checkpoints."""
        return {
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "k": self.k,
            "macro": self.macro,
            "master_hidden": self.master_hidden,
            "hidden": self.subs.w1.shape[2],
            "sharing": self.subs.sharing,
            **(
                {name: getattr(self.subs, name).tolist() for name in JOINT_INPUTS}
                if isinstance(self.subs, JointSubPolicies)
                else {}
            ),
            "subs": self.subs.state_dict(),
            "critic": self.critic.state_dict(),
            "normalizer": self.normalizer.state(),
            "masters": {name: m.state_dict() for name, m in self.masters.items()},
            # only when there is one: the state of a run without it is as it was
            **(
                {"shared_master": self.shared_master.state_dict()}
                if self.shared_master is not None
                else {}
            ),
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> Hierarchy:
        """Rebuild from :meth:`state`."""
        sharing = str(state.get("sharing", "none"))
        h = cls.create(
            state["obs_dim"],
            state["act_dim"],
            state["k"],
            state["macro"],
            state["hidden"],
            state["master_hidden"],
            0.0,
            sharing,
            joint=state if sharing == "joint" else None,
        )
        h.subs.load_state_dict(state["subs"])
        h.critic.load_state_dict(state["critic"])
        h.normalizer.load(state["normalizer"])
        for name, sd in state["masters"].items():
            m = h.new_master()
            m.load_state_dict(sd)
            h.masters[name] = m
        if state.get("shared_master") is not None:
            h.shared_master = h.new_master()
            h.shared_master.load_state_dict(state["shared_master"])
        return h

    def master_of(self, task: str) -> Master | None:
        """The master acting on ``task``: its own, else the shared one, else ``None``
        (sub-policy 0)."""
        return self.masters.get(task, self.shared_master)

    def clone_master(self, master: Master) -> Master:
        """An independent copy of ``master``."""
        return copy.deepcopy(master)
