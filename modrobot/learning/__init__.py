"""Learning on assemblies: reach tasks derived from any assembly, task sets across
configurations, generated robot families, perturbations, and the MLSH trainer.

Needs the ``learning`` extra (gymnasium; torch for training); :class:`Family` (sampling
robots, ``modrobot generate``) needs neither. Importing this package registers the
gymnasium environment ``modrobot/Reach-v0`` when gymnasium is installed::

    import gymnasium as gym
    import modrobot.learning

    env = gym.make("modrobot/Reach-v0", spec="examples/scara_4dof.yaml", target="random")
"""

from __future__ import annotations

from typing import Any

from .envs.config import ReachConfig, RewardConfig
from .envs.family import Family
from .envs.layout import Field, ObservationLayout
from .envs.perturb import Perturbation
from .envs.targets import FixedTarget, ReachableTarget

ENV_ID = "modrobot/Reach-v0"

_NEED_GYMNASIUM = {"ReachTask": ".envs.reach", "TaskSet": ".envs.taskset"}
"""Names imported on first use: they need gymnasium."""

try:
    import gymnasium as gym
except ImportError:  # without the learning extra: the environment is not registered
    pass
else:
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="modrobot.learning.envs.reach:ReachTask",
            disable_env_checker=False,
        )


def __getattr__(name: str) -> Any:
    if name in _NEED_GYMNASIUM:
        import importlib

        from ..errors import MissingExtraError

        try:
            module = importlib.import_module(_NEED_GYMNASIUM[name], __name__)
        except ModuleNotFoundError as e:
            if e.name not in ("gymnasium", "torch"):
                raise
            raise MissingExtraError("learning", e.name, f"modrobot.learning.{name}") from None
        return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
