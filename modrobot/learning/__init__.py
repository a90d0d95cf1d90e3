"""Learning on assemblies: reach tasks derived from any assembly, task sets across
configurations, generated robot families, perturbations, and the MLSH trainer.

Needs the ``learning`` extra (gymnasium; torch for training). Importing this package
registers the gymnasium environment ``modrobot/Reach-v0``::

    import gymnasium as gym
    import modrobot.learning

    env = gym.make("modrobot/Reach-v0", spec="examples/scara_4dof.yaml", target="random")
"""

from __future__ import annotations

import gymnasium as gym

from .config import ReachConfig, RewardConfig
from .family import Family
from .layout import Field, ObservationLayout
from .perturb import Perturbation
from .reach import ReachTask
from .targets import FixedTarget, ReachableTarget
from .taskset import TaskSet

ENV_ID = "modrobot/Reach-v0"

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID, entry_point="modrobot.learning.reach:ReachTask", disable_env_checker=False
    )

__all__ = [
    "ENV_ID",
    "Family",
    "Field",
    "FixedTarget",
    "ObservationLayout",
    "Perturbation",
    "ReachConfig",
    "ReachTask",
    "ReachableTarget",
    "RewardConfig",
    "TaskSet",
]
