"""Settings of a reach task: control, action design, reward, episodes.

The defaults come from measurements on this kind of machine (see ``docs/learning.md``):
bounded increments of the joint targets reach sub-millimetre precision where absolute
targets plateau at 4-8 mm, and a precision-shaped reward keeps improving where a
constant success bonus makes precision worse as training goes on.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..._yaml import line_of
from ...assembly.outputs.mjcf import SimOptions
from ...errors import LearningError
from ..settings_kinds import checked

ACTION_MODES = ("delta", "relative", "absolute")
GRAVITY_COMPENSATION = ("passive", "actuators", "none")
REWARD_SHAPES = ("precision", "seed")


@dataclass(frozen=True)
class RewardConfig:
    """The reward of a reach task, from the end effector's distance ``d`` to the target [m].

    ``precision`` (default): ``r = -distance_weight * d - log_weight * log(d + log_eps)``
    plus ``success_bonus`` when ``d < success_threshold``; the log term keeps a strong
    gradient down to ``log_eps``, so the policy keeps improving below a millimetre.

    ``seed``: the original environment's shape: ``r = -rmse(ee - target)`` plus ``1`` when
    that RMSE is below 0.005 (8.66 mm Euclidean).

    Either shape subtracts ``action_penalty * |a|^2`` (``a`` the normalized action).

    Attributes:
        shape: ``"precision"`` or ``"seed"``.
        distance_weight: Weight of the linear distance term [1/m].
        log_weight: Weight of the logarithmic precision term.
        log_eps: Distance below which the log term flattens [m].
        success_bonus: Constant added inside ``success_threshold`` (0 by default: a
            constant bonus dwarfs the distance gradient and made precision worse).
        action_penalty: Weight of the squared normalized action.
    """

    shape: str = "precision"
    distance_weight: float = 1.0
    log_weight: float = 0.1
    log_eps: float = 1e-4
    success_bonus: float = 0.0
    action_penalty: float = 0.0

    def __post_init__(self) -> None:
        if self.shape not in REWARD_SHAPES:
            raise LearningError(
                f"reward.shape: expected one of {REWARD_SHAPES}, got {self.shape!r}"
            )
        if self.log_eps <= 0:
            raise LearningError(f"reward.log_eps: expected a positive number, got {self.log_eps}")


@dataclass(frozen=True)
class ReachConfig:
    """Settings of a :class:`~modrobot.learning.ReachTask`.

    Attributes:
        substeps: Physics steps per control step (``timestep * substeps`` is the control
            period: 0.002 s x 20 = 0.04 s).
        action_mode: ``"delta"``: each action moves the joint targets by at most
            ``max_delta`` (radians) or ``max_delta_linear`` (metres) per control step;
            ``"relative"``: each action sets the joint targets at most as far from the
            joints' positions at the time of the action (the servo's own position plus
            the step; a late action moves from where the joint was, not from the targets
            still in flight, so a step of latency does not add up, see
            docs/learning.md, "The reality gap");
            ``"absolute"``: each action is the joint targets, mapped from [-1, 1] onto the
            joint range.
        max_delta: Largest change of a revolute joint's target per control step [rad].
        max_delta_linear: Largest change of a prismatic joint's target per step [m].
        max_steps: Control steps per episode (truncation).
        success_threshold: Distance counted as reached [m] (``info["is_success"]``).
        terminate_on_success: End the episode when the target is reached. Off by default:
            with a precision reward, reaching should not end the reward stream.
        init: Initial joint state of an episode: ``"random"`` (uniform, see
            ``init_range``) or ``"home"``.
        init_range: For random starts: half-width of the uniform range around the home
            pose [rad or m], clipped to the limits; ``None``: the whole joint range. The
            default, 0.5, is what every task set of the examples uses, so that
            ``gym.make("modrobot/Reach-v0", spec=..., target=...)`` starts its episodes
            where the policies trained on them start.
        action_curve: ``"linear"``: increment = ``max_delta * a``; ``"square"``:
            ``max_delta * a * |a|``, finer near zero for the same exploration noise.
        ee_frame: End-effector frame to steer (default: the assembly's first).
        joint_features: Add per-joint features to the observation: the column of the
            end effector's linear Jacobian of each joint (``jacobian``, how the end
            effector moves per unit of that joint), ``error_gradient``, that column dotted
            with the end-effector error (the gradient of half the squared distance with
            respect to the joint), ``servo_error``, the servo target minus the joint
            position, and ``ik_step``, the joint's share of the damped least-squares step
            that would bring the end effector onto the target,
            ``-Jᵀ(JJᵀ + λ²I)⁻¹ error`` with ``λ = ik_damping``. They let a policy that acts
            joint by joint (``sharing: joint``) carry over to other joint counts.
        joint_frames: With ``joint_features``: each joint's Jacobian column in a frame
            attached to the joint (its axis, the direction it moves the end effector),
            and two more per-joint fields, ``frame_error`` and ``frame_velocity``, the
            end-effector error and velocity in that frame
            (:mod:`~modrobot.learning.envs.frames`): per-joint features that do not
            depend on the world axes, so that a joint means the same on a planar SCARA
            and on a spatial arm. The joint-by-joint sub-policies (``sharing: joint``)
            then read those instead of the world-frame ``ee_error`` and ``ee_velocity``.
        observe_targets: Compute the end effector's error and the joint features
            (``ee_error``, ``jacobian``, ``error_gradient``, ``ik_step``, the joint frames
            and ``frame_error``) at the servo targets instead of the measured joint
            positions: where the arm goes, once the servos hold their targets, rather
            than where it is. The targets are the controller's own numbers, so these
            inputs do not see the servos' lag, a late step, the gains or the noise of the
            measurements; ``q``, ``qdot``, ``servo_error`` and ``ee_velocity`` stay
            measured, and the reward and the distances are the real end effector's.
        ik_damping: Damping ``λ`` of ``ik_step`` [m]: the step stays below
            ``|error| / (2λ)`` near singular poses.
        gravity_compensation: How gravity is held: ``"passive"`` (default): cancelled on
            every link outside the actuators (MuJoCo ``gravcomp``), so the servos only
            move the arm; ``"actuators"``: the actuators produce the compensation, within
            their effort limits (servo and compensation together stay within each joint's
            ``actuatorfrcrange``), as a real arm's controller sending gravity torques as
            feed-forward (HEBI's arm API); ``"none"``: the position servos alone hold the
            arm, which sags by gravity torque / kp.
        reward: The reward.
    """

    substeps: int = 20
    action_mode: str = "delta"
    max_delta: float = 0.05
    max_delta_linear: float = 0.01
    max_steps: int = 200
    success_threshold: float = 0.005
    terminate_on_success: bool = False
    init: str = "random"
    init_range: float | None = 0.5
    action_curve: str = "linear"
    ee_frame: str | None = None
    joint_features: bool = False
    joint_frames: bool = False
    observe_targets: bool = False
    ik_damping: float = 0.01
    gravity_compensation: str = "passive"
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        if self.action_mode not in ACTION_MODES:
            raise LearningError(
                f"action_mode: expected one of {ACTION_MODES}, got {self.action_mode!r}"
            )
        if self.gravity_compensation not in GRAVITY_COMPENSATION:
            raise LearningError(
                f"gravity_compensation: expected one of {GRAVITY_COMPENSATION}, "
                f"got {self.gravity_compensation!r}"
            )
        if self.joint_frames and not self.joint_features:
            raise LearningError(
                "joint_frames: expected joint_features: true too (the frames are those of "
                "the joint features), got joint_features: false"
            )
        if self.init not in ("random", "home"):
            raise LearningError(f"init: expected 'random' or 'home', got {self.init!r}")
        if self.action_curve not in ("linear", "square"):
            raise LearningError(
                f"action_curve: expected 'linear' or 'square', got {self.action_curve!r}"
            )
        if self.init_range is not None and not self.init_range > 0:
            raise LearningError(f"init_range: expected a positive number, got {self.init_range}")
        for name in ("substeps", "max_steps"):
            if int(getattr(self, name)) < 1:
                raise LearningError(
                    f"{name}: expected a positive integer, got {getattr(self, name)}"
                )
        for name in ("max_delta", "max_delta_linear", "success_threshold", "ik_damping"):
            if not getattr(self, name) > 0:
                raise LearningError(
                    f"{name}: expected a positive number, got {getattr(self, name)}"
                )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, where: str = "env") -> ReachConfig:
        """A config from plain data (YAML); unknown keys are errors naming the key."""
        from ...errors import did_you_mean

        lines = data
        data = dict(data or {})
        fields = {f.name: str(f.type) for f in dataclasses.fields(cls)}
        names = set(fields)
        for key in data:
            if key not in names:
                raise LearningError(
                    f"{where}.{key}: unknown setting{did_you_mean(key, names)} "
                    f"(settings: {', '.join(sorted(names))})"
                )
            line = line_of(lines, key)
            label = f"{where}.{key}" + (f" (line {line})" if line else "")
            data[key] = checked(fields[key], data[key], label)
        reward = data.pop("reward", None)
        if reward is not None and not isinstance(reward, RewardConfig):
            rnames = {f.name for f in dataclasses.fields(RewardConfig)}
            if not isinstance(reward, Mapping):
                raise LearningError(f"{where}.reward: expected a mapping")
            for key in reward:
                if key not in rnames:
                    raise LearningError(
                        f"{where}.reward.{key}: unknown setting{did_you_mean(key, rnames)}"
                    )
            reward = RewardConfig(**dict(reward))
        try:
            return cls(**data, **({"reward": reward} if reward is not None else {}))
        except TypeError as e:
            raise LearningError(f"{where}: {e}") from None

    def sim_options(self) -> SimOptions:
        """The MuJoCo model options these settings ask for (gravity compensation)."""
        return SimOptions(
            gravity_compensation=self.gravity_compensation != "none",
            compensation_by_actuators=self.gravity_compensation == "actuators",
        )

    def to_dict(self) -> dict[str, Any]:
        """This config as plain data. ``gravity_compensation``, ``joint_frames`` and
        ``observe_targets`` at their defaults are left out: task sets recorded before the
        settings existed keep their fingerprints."""
        data = dataclasses.asdict(self)
        if data["gravity_compensation"] == "passive":
            del data["gravity_compensation"]
        for name in ("joint_frames", "observe_targets"):
            if not data[name]:
                del data[name]
        return data
