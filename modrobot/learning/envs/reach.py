"""``ReachTask``: a gymnasium environment derived from an assembly.

The end effector must reach a target. The observation and action spaces follow from the
assembly (its joint count and limits); :attr:`ReachTask.layout` names every slice.

Observation (``float32``):

============== ====================================================== ============
field          entries                                                unit
============== ====================================================== ============
q              joint positions                                        rad, m
qdot           joint velocities                                       rad/s, m/s
ctrl           the position servos' current targets                   rad, m
ee_error       end effector minus target, base frame                  m
ee_velocity    end effector's linear velocity, base frame (real, from
               MuJoCo; not J·q)                                       m/s
============== ====================================================== ============

With ``joint_features`` (:class:`ReachConfig`), per joint after those:

============== ====================================================== ============
field          entries                                                unit
============== ====================================================== ============
jacobian       the joint's column of the end effector's linear
               Jacobian (x, y, z per joint)                           m/rad, 1
error_gradient that column dotted with ``ee_error``                   m²/rad, m
servo_error    servo target minus joint position                      rad, m
ik_step        the joint's share of the damped least-squares step
               onto the target                                        rad, m
============== ====================================================== ============

With ``joint_frames`` too, ``jacobian`` holds each column in its joint's frame and two
per-joint fields follow (:mod:`~modrobot.learning.envs.frames`):

============== ====================================================== ============
field          entries                                                unit
============== ====================================================== ============
frame_error    ``ee_error`` in the joint's frame (x, y, z per joint)  m
frame_velocity ``ee_velocity`` in the joint's frame                   m/s
============== ====================================================== ============

Action (``float32`` in [-1, 1], one per joint): in ``delta`` mode (default) a bounded
increment of each joint's target (``max_delta`` rad or ``max_delta_linear`` m per control
step, clipped to the limits); in ``absolute`` mode the targets themselves, mapped onto
the joint ranges.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from ..._memo import Memo
from ...assembly.assembly import Assembly
from ...assembly.outputs.mjcf import SimOptions
from ...assembly.xacro.expansion import cache_enabled
from ...errors import LearningError
from ...spec import Spec
from .config import ReachConfig
from .frames import columns_in_frames, frames, in_frames, joint_axes
from .layout import ObservationLayout, observation_parts
from .perturb import Perturbation, Perturber
from .sim import scene_model
from .targets import make_target

OBS_FIELDS = ("q", "qdot", "ctrl", "ee_error", "ee_velocity")


_REACH: Memo[float] = Memo(64)
"""The reach estimate of each robot, by its assembly's content key (deterministic: every
task of the robot shares it, whichever assembly object it was built from)."""


def as_assembly(robot: Any) -> Assembly:
    """An assembly from an Assembly, a Spec, or a spec file path."""
    if isinstance(robot, Assembly):
        return robot
    if isinstance(robot, Spec):
        return Assembly.from_spec(robot)
    if isinstance(robot, (str, Path)):
        return Assembly.from_yaml(robot)
    raise LearningError(f"spec: expected a spec path, a Spec or an Assembly, got {robot!r}")


def _index(indices: list[int]) -> slice | np.ndarray:
    """A slice when the indices are contiguous (fast views), else an index array."""
    if indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return np.array(indices)


def reward_of(distance: float, action: np.ndarray, error: np.ndarray, cfg: ReachConfig) -> float:
    """The reward of one control step (see :class:`~modrobot.learning.RewardConfig`)."""
    r = cfg.reward
    if r.shape == "seed":
        rmse = float(np.sqrt(np.mean(error * error)))
        value = -rmse + (1.0 if rmse < 0.005 else 0.0)
    else:
        value = -r.distance_weight * distance - r.log_weight * math.log(distance + r.log_eps)
        if distance < cfg.success_threshold:
            value += r.success_bonus
    if r.action_penalty:
        value -= r.action_penalty * float(np.dot(action, action))
    return value


class ReachTask(gym.Env[np.ndarray, np.ndarray]):
    """Reach a target with an assembly's end effector, in MuJoCo.

    Args:
        spec: The robot: a spec path, a :class:`~modrobot.Spec` or an
            :class:`~modrobot.Assembly`.
        target: ``"random"`` (default: a reachable point, new each episode), ``[x, y, z]``
            in metres in the base frame, or a callable ``rng -> position``.
        config: A :class:`ReachConfig`, or a mapping of its fields.
        perturbation: Optional :class:`~modrobot.learning.Perturbation`, drawn anew each
            episode (the reality-gap stand-in).
        sim: MuJoCo model options (default: those of ``config``, its gravity compensation).
        render_mode: ``"rgb_array"`` or ``None`` (never rendered: the scene compiled
            without its sky, which only shows in images).
        name: Name of the task (for tables and logs).
        model: A compiled scene of ``spec`` to simulate as it is, shared with its owner
            (``sim`` is then unused); only for an unperturbed task (nothing writes it).
            Default: a private copy of the scene compiled from ``spec`` and ``sim``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}  # noqa: RUF012

    def __init__(
        self,
        spec: Any,
        target: Any = "random",
        *,
        config: ReachConfig | dict[str, Any] | None = None,
        perturbation: Perturbation | None = None,
        sim: SimOptions | None = None,
        render_mode: str | None = None,
        name: str | None = None,
        model: mujoco.MjModel | None = None,
    ) -> None:
        self.assembly = as_assembly(spec)
        self.config = config if isinstance(config, ReachConfig) else ReachConfig.from_dict(config)
        cfg = self.config
        asm = self.assembly
        if asm.dof == 0:
            raise LearningError(f"{asm.name}: a reach task needs at least one actuated joint")
        self.kinematics = asm.kinematics()
        self.ee_frame = cfg.ee_frame or asm.ee_frame
        if self.ee_frame not in asm.ee_frames:
            from ...errors import FrameNotFound

            raise FrameNotFound(self.ee_frame, asm.ee_frames)
        self.name = name or asm.name
        self.target_fn = make_target(target, self.kinematics, self.ee_frame)
        if model is not None and perturbation is not None:
            raise LearningError("a perturbed task writes its model: it needs its own")
        self.model = (
            model
            if model is not None
            else scene_model(  # a task that never renders: no sky to generate
                asm, sim if sim is not None else cfg.sim_options(), sky=render_mode is not None
            )
        )
        self.data = mujoco.MjData(self.model)
        self.render_mode = render_mode
        if render_mode not in (None, "rgb_array"):
            raise LearningError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        m = self.model
        names = asm.joint_names
        self.dof = len(names)
        jids = [m.joint(n).id for n in names]
        self._qadr = _index([int(m.jnt_qposadr[j]) for j in jids])
        self._vadr = _index([int(m.jnt_dofadr[j]) for j in jids])
        self._act = _index([int(m.actuator(n).id) for n in names])
        self._site = m.site(self.ee_frame).id
        self._mocap = m.body("target").mocapid[0]
        limits = asm.limits
        self.lower = np.where(np.isfinite(limits[:, 0]), limits[:, 0], -np.pi)
        self.upper = np.where(np.isfinite(limits[:, 1]), limits[:, 1], np.pi)
        linear = np.array([j.type == "prismatic" for j in asm.joints])
        self._step_size = np.where(linear, cfg.max_delta_linear, cfg.max_delta)
        self._delta = cfg.action_mode in ("delta", "relative")
        self._relative = cfg.action_mode == "relative"
        self._square = cfg.action_curve == "square"
        self._half_range = 0.5 * (self.upper - self.lower)
        self._features = cfg.joint_features
        self._frames = cfg.joint_frames
        self._at_targets = cfg.observe_targets
        self._tdata: mujoco.MjData | None = None  # observe_targets: the arm at its targets
        self._jac = np.zeros((3, m.nv))
        self._damping = np.eye(3) * cfg.ik_damping**2
        self.layout = ObservationLayout.build(
            observation_parts(names, self._features, joint_frames=self._frames)
        )
        self._obs_low, self._obs_high = self._bounds(linear)
        self.observation_space = gym.spaces.Box(
            self._obs_low.astype(np.float32), self._obs_high.astype(np.float32), dtype=np.float32
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(self.dof,), dtype=np.float32)
        self.reference: dict[str, float] = {}
        """Published results for this task, by source (e.g. the paper's, in mm)."""
        self.perturbation = perturbation
        self._perturber = Perturber(m, perturbation) if perturbation else None
        self._latency: deque[np.ndarray] = deque()
        self._ctrl = np.zeros(self.dof)
        self._target = np.zeros(3)
        self._vel = np.zeros(6)
        self._steps = 0
        self._resets = 0  # episodes started: a batch stepping the task reloads on change
        self._renderer: Any = None

    def twin(self, *, share_data: bool = False) -> ReachTask:
        """A task equal to this one in everything but its state: the same robot, target,
        configuration, spaces and compiled model (shared: only for an unperturbed task,
        which never writes it), its own simulation data, random generator and episode
        state, as a new :class:`ReachTask` of the same arguments would be (without
        building it again: an evaluation holds 80 of them).

        ``share_data``: the twin simulates in this task's :class:`mujoco.MjData` instead
        of its own (MuJoCo makes one in about half a millisecond). Only where the tasks
        sharing it are stepped elsewhere and each one's reset is taken there before
        another one resets: :class:`~modrobot.learning.results.evaluate.Evaluator`'s
        batches, which take every episode's start as it is reset
        (:meth:`~modrobot.learning.envs.taskset_batch.TaskSetBatch.take`).

        Raises:
            LearningError: A perturbed task (it writes its model on every reset).
        """
        if self.perturbation is not None:
            raise LearningError(f"{self.name}: a perturbed task writes its model: no twin")
        twin = copy.copy(self)
        twin.data = self.data if share_data else mujoco.MjData(self.model)
        twin.reference = dict(self.reference)
        twin._np_random = None
        twin._np_random_seed = None
        twin._latency = deque()
        twin._ctrl = np.zeros(self.dof)
        twin._target = np.zeros(3)
        twin._vel = np.zeros(6)
        twin._jac = np.zeros_like(self._jac)
        twin._tdata = None
        twin._steps = 0
        twin._resets = 0
        twin._renderer = None
        return twin

    def _bounds(self, linear: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Observation bounds: joint ranges widened by 10 %, velocities 4x their limits,
        positions and speeds from the arm's reach. Only unphysical states exceed them;
        observations are clipped into them."""
        from ...kinematics.workspace import estimate_reach

        lay = self.layout
        span = self.upper - self.lower
        vel = np.array([j.limits.velocity for j in self.assembly.joints])
        reach = _REACH.get(
            self.assembly.key,  # equal keys, equal kinematics: the same estimate
            lambda: estimate_reach(self.kinematics, samples=128),
            store=cache_enabled(),
        )
        axis = float(np.linalg.norm(self.kinematics.first_axis()[0]))
        extent = 4.0 * (reach + axis + 1.0)
        speed = 4.0 * float(np.sum(vel * np.where(linear, 1.0, max(reach, 0.1))))
        low = np.empty(lay.size)
        high = np.empty(lay.size)
        for name, lo, hi in (
            ("q", self.lower - 0.1 * span, self.upper + 0.1 * span),
            ("qdot", -4.0 * vel, 4.0 * vel),
            ("ctrl", self.lower, self.upper),
            ("ee_error", -extent, extent),
            ("ee_velocity", -speed, speed),
        ):
            low[lay[name].slice] = lo
            high[lay[name].slice] = hi
        if self._features:
            low[lay["jacobian"].slice], high[lay["jacobian"].slice] = -extent, extent
            g = extent * extent
            low[lay["error_gradient"].slice], high[lay["error_gradient"].slice] = -g, g
            low[lay["servo_error"].slice] = self.lower - self.upper - 0.1 * span
            high[lay["servo_error"].slice] = self.upper - self.lower + 0.1 * span
            step = extent / (2.0 * self.config.ik_damping)  # |DLS step| <= |error| / 2λ
            low[lay["ik_step"].slice], high[lay["ik_step"].slice] = -step, step
        if self._frames:
            low[lay["frame_error"].slice], high[lay["frame_error"].slice] = -extent, extent
            low[lay["frame_velocity"].slice], high[lay["frame_velocity"].slice] = -speed, speed
        return low, high

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: a new target and initial joint state.

        Options:
            ``q``: initial joint positions (default: random within the limits, or home);
            ``target``: this episode's target position [m].
        """
        super().reset(seed=seed)
        options = options or {}
        rng = self.np_random
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        if "q" in options:
            q0 = np.clip(np.asarray(options["q"], dtype=float), self.lower, self.upper)
            if q0.shape != (self.dof,):
                raise LearningError(f"reset: q must have {self.dof} values, got {q0.size}")
        elif self.config.init == "home":
            q0 = self.assembly.home.copy()
        elif self.config.init_range is not None:
            home = self.assembly.home
            low = np.maximum(self.lower, home - self.config.init_range)
            high = np.minimum(self.upper, home + self.config.init_range)
            q0 = rng.uniform(low, high)
        else:
            q0 = rng.uniform(self.lower, self.upper)
        self._target = (
            np.asarray(options["target"], dtype=float).reshape(3)
            if "target" in options
            else np.asarray(self.target_fn(rng), dtype=float)
        )
        if self._perturber is not None:  # drawn after the start and target: a seed's
            self._perturber.draw(rng)  # perturbed episode is its nominal one, perturbed
        d.qpos[self._qadr] = q0
        d.mocap_pos[self._mocap] = self._target
        self._ctrl = q0.copy()
        d.ctrl[self._act] = self._ctrl
        self._latency.clear()
        if self.perturbation is not None:
            for _ in range(self.perturbation.action_latency):
                self._latency.append(self._ctrl)
        self._steps = 0
        self._resets += 1
        self._refresh()
        return self._observation(), self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply one action for one control period (``substeps`` physics steps)."""
        cfg = self.config
        a = np.minimum(np.maximum(np.asarray(action, dtype=np.float64), -1.0), 1.0)
        if a.shape != (self.dof,):
            a = a.reshape(self.dof)
        if self._delta:
            base = self.data.qpos[self._qadr] if self._relative else self._ctrl
            ctrl = base + (a * np.abs(a) if self._square else a) * self._step_size
            self._ctrl = np.minimum(np.maximum(ctrl, self.lower), self.upper)
        else:
            self._ctrl = self.lower + (a + 1.0) * self._half_range
        applied = self._ctrl
        if self._latency:
            self._latency.append(self._ctrl)
            applied = self._latency.popleft()
        data = self.data
        data.ctrl[self._act] = applied
        mujoco.mj_step(self.model, data, nstep=cfg.substeps)
        self._refresh()
        self._steps += 1
        ee = data.site_xpos[self._site]
        error = ee - self._target
        distance = math.sqrt(error.dot(error))
        reward = reward_of(distance, a, error, cfg)
        terminated = cfg.terminate_on_success and distance < cfg.success_threshold
        truncated = self._steps >= cfg.max_steps
        return self._observation(error), reward, terminated, truncated, self._info(distance, ee)

    def _refresh(self) -> None:
        """Bring positions and velocities of every body up to the current state."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._site, self._vel, 0)

    def _observation(self, error: np.ndarray | None = None) -> np.ndarray:
        obs = self._measure(error)
        return np.minimum(np.maximum(obs, self._obs_low), self._obs_high).astype(np.float32)

    def _at_servo_targets(self) -> mujoco.MjData:
        """The simulation state with the joints at their servo targets, its positions and
        frames computed (``observe_targets``), in a data of its own."""
        m, t = self.model, self._tdata
        if t is None:  # made on first use (a twin starts without one)
            t = self._tdata = mujoco.MjData(m)
        t.qpos[:] = self.data.qpos
        t.qpos[self._qadr] = self._ctrl
        mujoco.mj_fwdPosition(m, t)  # as mujoco.batch's forward to the position stage
        return t

    def _measure(self, error: np.ndarray | None = None) -> np.ndarray:
        """The observation in float64, noise included, before clipping."""
        d = self.data
        kin = d
        if self._at_targets:
            kin = self._at_servo_targets()
            error = kin.site_xpos[self._site] - self._target
        elif error is None:
            error = d.site_xpos[self._site] - self._target
        parts = [d.qpos[self._qadr], d.qvel[self._vadr], self._ctrl, error, self._vel[3:]]
        if self._features:
            mujoco.mj_jacSite(self.model, kin, self._jac, None, self._site)
            columns = self._jac[:, self._vadr]
            dls = columns.T @ np.linalg.inv(columns @ columns.T + self._damping)
            jac = columns.T.ravel()
            if self._frames:  # (mj_comPos has run: cdof is current)
                t_columns = np.ascontiguousarray(columns.T)
                frame = frames(joint_axes(kin.cdof[self._vadr], t_columns), t_columns)
                jac = columns_in_frames(frame, t_columns).ravel()
            parts += [jac, error @ columns, self._ctrl - parts[0], -dls @ error]
            if self._frames:
                parts += [in_frames(frame, error).ravel(), in_frames(frame, parts[4]).ravel()]
        obs = np.concatenate(parts)
        if self.perturbation is not None and self.perturbation.obs_noise > 0:
            obs += self._noise(obs.size)
            if self._features:  # derived from the noisy measurements
                lay = self.layout
                noisy = obs[lay["ee_error"].slice]
                obs[lay["error_gradient"].slice] = noisy @ columns
                obs[lay["servo_error"].slice] = self._ctrl - obs[lay["q"].slice]
                obs[lay["ik_step"].slice] = -dls @ noisy
                if self._frames:
                    velocity = obs[lay["ee_velocity"].slice]
                    obs[lay["frame_error"].slice] = in_frames(frame, noisy).ravel()
                    obs[lay["frame_velocity"].slice] = in_frames(frame, velocity).ravel()
        return obs

    def _noise(self, size: int) -> np.ndarray:
        return np.asarray(self.np_random.normal(0.0, 1.0, size)) * self._noise_scale()

    def _noise_scale(self) -> np.ndarray:
        """Standard deviation of the observation noise, per entry."""
        std = np.full(self.layout.size, self.perturbation.obs_noise if self.perturbation else 0.0)
        lay = self.layout
        std[lay["qdot"].slice] *= 10.0
        std[lay["ee_velocity"].slice] *= 10.0
        std[lay["ctrl"].slice] = 0.0
        if self._features:  # computed from the model, not measured
            std[lay["jacobian"].slice] = 0.0
        if self._frames:  # derived from the noisy error and velocity
            std[lay["frame_error"].slice] = 0.0
            std[lay["frame_velocity"].slice] = 0.0
        return std

    def _info(self, distance: float | None = None, ee: np.ndarray | None = None) -> dict[str, Any]:
        ee = (self.data.site_xpos[self._site] if ee is None else ee).copy()
        if distance is None:
            distance = float(np.linalg.norm(ee - self._target))
        return {
            "distance": distance,
            "ee_position": ee,
            "target": self._target.copy(),
            "is_success": distance < self.config.success_threshold,
            "task": self.name,
        }

    # ------------------------------------------------------------------ extras
    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the observation."""
        return self._obs_low, self._obs_high

    @property
    def step_size(self) -> np.ndarray:
        """How far a unit delta action moves each joint's target per control step:
        ``max_delta`` [rad] for revolute joints, ``max_delta_linear`` [m] for prismatic."""
        return self._step_size.copy()

    @property
    def target(self) -> np.ndarray:
        """The current episode's target [m]."""
        return self._target.copy()

    @property
    def q(self) -> np.ndarray:
        """Current joint positions."""
        return np.array(self.data.qpos[self._qadr])

    def joint_state(self) -> dict[str, tuple[float, float, float]]:
        """Position, velocity and servo target of each joint, by joint name."""
        d = self.data
        q, qd = d.qpos[self._qadr], d.qvel[self._vadr]
        return {
            name: (float(q[i]), float(qd[i]), float(self._ctrl[i]))
            for i, name in enumerate(self.assembly.joint_names)
        }

    def render(self) -> np.ndarray | None:
        """An RGB image of the scene from the ``overview`` camera (``rgb_array`` mode)."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, 480, 640)
        self._renderer.update_scene(self.data, camera="overview")
        return np.asarray(self._renderer.render())

    def close(self) -> None:
        """Release the renderer, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
