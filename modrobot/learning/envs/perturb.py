"""A stand-in for the reality gap: seeded perturbations of actuators, masses, sensing and
timing, applied to any reach task.

Each episode draws new factors from the task's random generator, so a seeded evaluation
is reproducible. The nominal model is kept; every draw starts from it.
"""

from __future__ import annotations

import dataclasses
import numbers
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
            value = getattr(self, name)
            pair = isinstance(value, tuple) and len(value) == 2 and all(map(_number, value))
            if not pair or not 0 < value[0] <= value[1]:
                raise LearningError(
                    f"perturbation.{name}: expected [low, high] with 0 < low <= high, got {value!r}"
                )
        if not _number(self.obs_noise) or not self.obs_noise >= 0:
            raise LearningError(
                f"perturbation.obs_noise: expected a number >= 0 [m], got {self.obs_noise!r}"
            )
        latency: Any = self.action_latency  # as read: a file may give anything
        if isinstance(latency, bool) or not isinstance(latency, numbers.Integral) or latency < 0:
            raise LearningError(
                "perturbation.action_latency: expected a whole number of control steps >= 0, "
                f"got {latency!r}"
            )

    @classmethod
    def only(cls, *components: str) -> Perturbation:
        """The default model with only these components on (:data:`COMPONENTS`: ``gains``,
        ``damping``, ``masses``, ``noise``, ``latency``), the others off: how much each
        part of the gap costs a policy.

        Raises:
            LearningError: An unknown component name (naming the nearest).
        """
        default = cls()
        off: dict[str, Any] = {name: value for name, (_, value) in _COMPONENT_FIELDS.items()}
        for name in dict.fromkeys(components):  # a component named twice is on once
            if name not in _COMPONENT_FIELDS:
                raise LearningError(
                    f"perturbation component {name!r}: expected one of "
                    f"{', '.join(COMPONENTS)}{did_you_mean(name, COMPONENTS)}"
                )
            del off[name]
        values = {_COMPONENT_FIELDS[name][0]: value for name, value in off.items()}
        return dataclasses.replace(default, **values)

    @classmethod
    def parse(cls, text: str) -> Perturbation:
        """A perturbation from a command line's text: ``all`` (the default model) or
        components joined by commas (``noise,latency``: :meth:`only`).

        Raises:
            LearningError: An empty text or an unknown component.
        """
        names = [part.strip() for part in text.split(",") if part.strip()]
        if not names:
            raise LearningError(
                f"perturbation: expected 'all' or components among {', '.join(COMPONENTS)} "
                f"joined by commas, got {text!r}"
            )
        if names == ["all"]:
            return cls()
        return cls.only(*names)

    @property
    def components(self) -> tuple[str, ...]:
        """The components this model perturbs (:data:`COMPONENTS` that are not off)."""
        return tuple(
            name for name, (attr, off) in _COMPONENT_FIELDS.items() if getattr(self, attr) != off
        )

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


def _number(value: Any) -> bool:
    """A real number (not a bool, not a string)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


_COMPONENT_FIELDS: dict[str, tuple[str, Any]] = {
    "gains": ("kp_scale", (1.0, 1.0)),
    "damping": ("damping_scale", (1.0, 1.0)),
    "masses": ("mass_scale", (1.0, 1.0)),
    "noise": ("obs_noise", 0.0),
    "latency": ("action_latency", 0),
}
"""Each component of the model: its field and the value that turns it off."""

COMPONENTS = tuple(_COMPONENT_FIELDS)
"""The parts of the perturbation model, by name (:meth:`Perturbation.only`)."""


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


def perturbation_of(perturbed: bool | Perturbation) -> Perturbation | None:
    """What an evaluation's ``perturbed`` means: ``True`` the default model, a
    :class:`Perturbation` itself (e.g. :meth:`Perturbation.only`), ``False`` none."""
    if isinstance(perturbed, Perturbation):
        return perturbed
    return Perturbation() if perturbed else None
