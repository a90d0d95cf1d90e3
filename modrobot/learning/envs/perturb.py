"""A stand-in for the reality gap: seeded perturbations of actuators, masses, sensing and
timing, applied to any reach task.

Each episode draws new factors from the task's random generator, so a seeded evaluation
is reproducible. The nominal model is kept; every draw starts from it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from ...errors import LearningError, did_you_mean


@dataclass(frozen=True)
class Perturbation:
    """How far the simulated robot may differ from the nominal one.

    Attributes:
        kp_scale: Range of the factor on every actuator's position gain.
        damping_scale: Range of the factor on every joint's damping.
        mass_scale: Range of the factor on every link's mass and inertia (drawn per link).
        obs_noise: Standard deviation of Gaussian noise on measured positions: joint
            positions [rad or m] and the end-effector error [m]; velocities get ten times
            this.
        action_latency: Control steps between an action and its effect on the actuators.
    """

    kp_scale: tuple[float, float] = (0.8, 1.2)
    damping_scale: tuple[float, float] = (0.8, 1.2)
    mass_scale: tuple[float, float] = (0.8, 1.2)
    obs_noise: float = 2e-4
    action_latency: int = 1

    def __post_init__(self) -> None:
        for name in ("kp_scale", "damping_scale", "mass_scale"):
            low, high = getattr(self, name)
            if not 0 < low <= high:
                raise LearningError(
                    f"perturbation.{name}: expected 0 < low <= high, got {(low, high)}"
                )
        if self.obs_noise < 0 or self.action_latency < 0:
            raise LearningError("perturbation: obs_noise and action_latency must be >= 0")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Perturbation:
        """A perturbation from plain data; unknown keys are errors."""
        names = {f.name for f in dataclasses.fields(cls)}
        for key in data:
            if key not in names:
                raise LearningError(
                    f"perturbation.{key}: unknown setting{did_you_mean(key, names)}"
                )
        values: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in data.items()
        }
        return cls(**values)


class Perturber:
    """Applies draws of a :class:`Perturbation` to one MuJoCo model.

    Args:
        model: The model to perturb in place (a task's private copy).
        perturbation: The ranges.
    """

    def __init__(self, model: mujoco.MjModel, perturbation: Perturbation) -> None:
        self.model = model
        self.p = perturbation
        self._gain = model.actuator_gainprm[:, 0].copy()
        self._bias = model.actuator_biasprm[:, 1].copy()
        self._damping = model.dof_damping.copy()
        self._mass = model.body_mass.copy()
        self._inertia = model.body_inertia.copy()
        self.factors: dict[str, np.ndarray] = {}

    def draw(self, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Set new random factors on the model; returns them."""
        m, p = self.model, self.p
        kp = rng.uniform(*p.kp_scale, size=m.nu)
        damping = rng.uniform(*p.damping_scale, size=m.nv)
        mass = rng.uniform(*p.mass_scale, size=m.nbody)
        mass[0] = 1.0
        m.actuator_gainprm[:, 0] = self._gain * kp
        m.actuator_biasprm[:, 1] = self._bias * kp
        m.dof_damping[:] = self._damping * damping
        m.body_mass[:] = self._mass * mass
        m.body_inertia[:] = self._inertia * mass[:, None]
        self.factors = {"kp": kp, "damping": damping, "mass": mass}
        return self.factors
