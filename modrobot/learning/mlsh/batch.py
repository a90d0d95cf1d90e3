"""One iteration's experience, as the updates read it.

Arrays are indexed ``[step, env]`` (:class:`StepBatch`) or ``[decision, env]``
(:class:`MasterBatch`, one decision every ``macro_duration`` steps); per-environment
arrays are indexed ``[env]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepBatch:
    """Every control step: what the sub-policies and the low-level critic learn from.

    Attributes:
        obs: Normalized observations, (T, n, obs_dim) float32.
        actions: Actions taken, (T, n, act_dim) float32.
        logprobs: Their log-probabilities under the acting sub-policy, (T, n).
        values: Critic values, (T, n).
        rewards: Rewards, scaled (see ``scale_rewards``), (T, n).
        dones: 1.0 where the episode terminated at that step, (T, n).
        subpolicy: Index of the sub-policy that acted, (T, n) int64.
        action_mask: 1.0 for each environment's real joints, (n, act_dim).
        last_value: Critic value of the observation after the last step, (n,).
    """

    obs: np.ndarray
    actions: np.ndarray
    logprobs: np.ndarray
    values: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    subpolicy: np.ndarray
    action_mask: np.ndarray
    last_value: np.ndarray


@dataclass(frozen=True)
class MasterBatch:
    """Every master decision: what the masters learn from (zeros for flat PPO).

    Attributes:
        obs: Normalized observations at the decisions, (M, n, obs_dim) float32.
        choices: The sub-policy chosen, (M, n) int64.
        logprobs: Its log-probability under the master, (M, n).
        values: The master's values, (M, n).
        rewards: Scaled rewards summed over each macro step, (M, n).
        dones: 1.0 where the episode terminated within the macro step, (M, n).
        last_value: Master value of the observation after the last step, (n,).
    """

    obs: np.ndarray
    choices: np.ndarray
    logprobs: np.ndarray
    values: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    last_value: np.ndarray


@dataclass(frozen=True)
class Batch:
    """One episode of every environment.

    Attributes:
        steps: Per control step.
        master: Per master decision.
        final_distance: Mean end-effector distance over each episode's last steps [m], (n,).
    """

    steps: StepBatch
    master: MasterBatch
    final_distance: np.ndarray
