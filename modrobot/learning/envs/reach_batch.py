"""``ReachBatch``: reach tasks of one robot stepped together, one MuJoCo call per control
period.

:meth:`ReachTask.step` costs a few MuJoCo calls and some fifty small NumPy operations per
environment and step. A batch advances all its tasks in one call of ``mujoco.batch``
(MuJoCo's batched simulation: one state row per simulation, stepped on a thread pool with
the GIL released) and computes observations, rewards and episode ends for all of them at
once, from the fields the batch copies out (``site_xpos``, ``cvel``, ``subtree_com``,
``cdof``).

Same numbers as :meth:`ReachTask.step`, to the bit:

- the physics: ``mujoco.batch`` is bit-identical to ``mj_step`` on one ``MjData`` per
  simulation at any thread count; every simulation runs on its task's own ``MjModel``
  (``set_models``), so a :class:`~modrobot.learning.Perturbation`'s draw on it is
  simulated;
- the end-effector velocity and the Jacobian are ``mj_objectVelocity`` and ``mj_jac``
  written in NumPy: the same products and sums in the same order (``libmujoco`` is built
  without fused multiply-adds, so each is one IEEE operation there as here);
- the joint features run NumPy's kernels on stacks of the matrices :meth:`ReachTask.step`
  hands them one at a time (``matmul`` and ``linalg.inv`` loop over the stack with the
  same BLAS and LAPACK calls), so no row depends on the others or on how many there are;
- distances, rewards and observation noise are computed per task, as there (a BLAS
  ``dot`` of three numbers, and each task's own random generator).

``tests/learning/test_reach_batch.py`` compares whole rollouts with :meth:`ReachTask.step`.

With ``compiled=True`` that NumPy runs as compiled kernels instead (numba, loaded on first
use, :mod:`._step_kernel`): one call before the physics and one after it per step (for
joint features, LAPACK's inverse of the damped matrices and a third call), each releasing
the GIL, so that environments stepped on two threads overlap. The same numbers again, to
the bit (``tests/learning/test_step_kernel.py``).

Needs ``mujoco.batch`` (MuJoCo 4.1); :func:`available` says whether it is there.
"""

from __future__ import annotations

import math
import weakref
from collections import deque
from collections.abc import Hashable, Sequence

import mujoco
import numpy as np

from ...errors import LearningError
from .frames import DEGENERATE, columns_in_frames, frames, in_frames, joint_axes
from .reach import ReachTask, reward_of

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_STAGE = mujoco.mjtStage.mjSTAGE_VEL  # positions and velocities of every body, as _refresh


def available() -> bool:
    """Whether this MuJoCo has batched simulation (``mujoco.batch``, MuJoCo 4.1)."""
    try:
        from mujoco import batch  # noqa: F401
    except ImportError:
        return False
    return True


_SIZES: weakref.WeakKeyDictionary[mujoco.MjModel, tuple[tuple[str, int], ...]] = (
    weakref.WeakKeyDictionary()
)
"""The sizes of each model seen (a compiled model's sizes never change): an evaluation
groups 80 tasks of a few shared models."""


def _sizes(model: mujoco.MjModel) -> tuple[tuple[str, int], ...]:
    """Every size of a model (``nq``, ``nv``, ``nbody``, ...): equal sizes, equal MjData."""
    sizes = _SIZES.get(model)
    if sizes is None:
        names = sorted(a for a in dir(model) if a.startswith("n") and not a.startswith("name"))
        sizes = tuple((a, v) for a in names if isinstance(v := getattr(model, a), int))
        _SIZES[model] = sizes
    return sizes


def _indices(index: slice | np.ndarray) -> tuple[int, ...]:
    if isinstance(index, slice):
        return tuple(range(index.start, index.stop))
    return tuple(int(i) for i in index)


_NEXT, _PREV = np.array([1, 2, 0]), np.array([2, 0, 1])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``mju_cross`` row by row: ``a1 b2 - a2 b1``, ``a2 b0 - a0 b2``, ``a0 b1 - a1 b0``,
    the same products and differences."""
    out: np.ndarray = a[..., _NEXT] * b[..., _PREV] - a[..., _PREV] * b[..., _NEXT]
    return out


class ReachBatch:
    """Reach tasks of one robot and one configuration, stepped together.

    The tasks keep their own state between episodes: after a task's :meth:`ReachTask.reset`
    (its own code, its own random generator), :meth:`load` takes its state into the
    batch; :meth:`step` then advances every task; :meth:`store` writes a task's state back
    (only needed to use its gymnasium API again before its next reset).

    Args:
        tasks: The tasks, all with equal :meth:`key`.
        threads: MuJoCo threads, the caller's included (the numbers do not depend on it).
        compiled: Step with the compiled kernels of :mod:`._step_kernel` (numba, loaded on
            first use; the GIL released while they run), the same numbers to the bit.

    Raises:
        LearningError: Tasks that cannot share a batch; a MuJoCo without batches.
    """

    def __init__(
        self, tasks: Sequence[ReachTask], threads: int = 1, *, compiled: bool = False
    ) -> None:
        if not available():
            raise LearningError(
                f"batched stepping needs mujoco.batch (MuJoCo 4.1 or later), this is MuJoCo "
                f"{mujoco.__version__}: pip install 'mujoco>=4.1'"
            )
        from mujoco import batch

        if not tasks or len({self.key(t) for t in tasks}) != 1:
            raise LearningError("a reach batch needs tasks of one robot and one configuration")
        self.tasks = list(tasks)
        first = self.tasks[0]
        self.n = n = len(self.tasks)
        self.dof = first.dof
        self.config = cfg = first.config
        m = first.model
        self.threads = max(1, min(threads, n))
        """MuJoCo threads stepping the batch, the caller's included."""
        self._sim = batch.Batch(m, nsim=n, nthread=self.threads)
        self._models = [t.model for t in self.tasks]
        # the end effectors after whole episodes (rollout/episodes.py), which step the
        # state rows without the batch: its derived fields are then those of before
        self.ee_after: np.ndarray | None = None
        self._sim.set_models(self._models)
        self._qadr, self._vadr, self._act = first._qadr, first._vadr, first._act
        self._site = first._site
        self._body = int(m.site_bodyid[self._site])
        self._root = int(m.body_rootid[self._body])
        self._chain = self._dof_chain(m, self._body)
        joints = list(_indices(self._vadr))
        self._joints_moved = np.array(joints) if set(joints) <= set(self._chain) else None
        self._features = first._features
        self._frames = first._frames
        self._at_targets = first._at_targets
        self._delta, self._square = first._delta, first._square
        self._relative = first._relative
        self._substeps = cfg.substeps
        self.layout = first.layout
        self._size = first.layout.size
        self._slices = {f.name: f.slice for f in first.layout.fields}
        per_task = ("lower", "upper", "_step_size", "_half_range", "_obs_low", "_obs_high")
        self._limits = {a: np.stack([getattr(t, a) for t in self.tasks]) for a in per_task}
        self._damping = first._damping
        p = first.perturbation
        self._noise = p is not None and p.obs_noise > 0
        self._latency = np.zeros((n, p.action_latency if p else 0, self.dof))
        if self._noise:
            self._std = first._noise_scale()
        self.ctrl = np.zeros((n, self.dof))
        self.target = np.zeros((n, 3))
        self.steps = np.zeros(n, dtype=np.int64)
        self._rows = self._sim.state
        self._ctrl_rows = self._sim.bind("ctrl")
        self._qpos = self._sim.bind("qpos")
        self._qvel = self._sim.bind("qvel")
        self._site_xpos = self._sim.bind("site_xpos")
        self._cvel = self._sim.bind("cvel")
        self._com = self._sim.bind("subtree_com")
        self._cdof = self._sim.bind("cdof")
        # observe_targets: the arm at its servo targets, a batch of its own (positions only)
        self._kin: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        if self._at_targets:
            self._tsim = batch.Batch(m, nsim=n, nthread=max(1, min(threads, n)))
            self._tsim.set_models(self._models)
            self._t_qpos = self._tsim.bind("qpos")
            self._kin = tuple(self._tsim.bind(f) for f in ("site_xpos", "subtree_com", "cdof"))
        self._compiled = compiled
        if compiled:
            self._prepare_kernels()

    @staticmethod
    def key(task: ReachTask) -> Hashable:
        """Tasks with equal keys can share a batch: one robot (equal model sizes, joints
        and end effector), one configuration, one perturbation model."""
        return (
            task.assembly.key,
            _sizes(task.model),
            _indices(task._qadr),
            _indices(task._vadr),
            _indices(task._act),
            task._site,
            task._mocap,
            task.config,
            task.perturbation,
        )

    @staticmethod
    def _dof_chain(m: mujoco.MjModel, body: int) -> list[int]:
        """The dofs that move ``body``, as ``mj_jac`` walks them."""
        while body and not m.body_dofnum[body]:
            body = int(m.body_parentid[body])
        if not body:
            return []
        chain, i = [], int(m.body_dofadr[body] + m.body_dofnum[body] - 1)
        while i >= 0:
            chain.append(i)
            i = int(m.dof_parentid[i])
        return chain

    # ------------------------------------------------------------------ state
    def load(self, i: int) -> None:
        """Take task ``i``'s current state (after its reset, say) into the batch."""
        t = self.tasks[i]
        mujoco.mj_getState(t.model, t.data, self._rows[i], _STATE)
        self.ctrl[i] = t._ctrl
        self.target[i] = t._target
        self.steps[i] = t._steps
        if self._latency.shape[1]:
            self._latency[i] = np.stack(list(t._latency))
        self._sim.set_models(self._models)  # a perturbed reset edits the task's model
        if self._at_targets:
            self._tsim.set_models(self._models)

    def store(self, i: int) -> None:
        """Write the batch's state of task ``i`` back into the task."""
        t = self.tasks[i]
        mujoco.mj_setState(t.model, t.data, self._rows[i], _STATE)
        t._ctrl = self.ctrl[i].copy()
        t._steps = int(self.steps[i])
        t._latency = deque(row.copy() for row in self._latency[i])
        t._refresh()

    # ------------------------------------------------------------------ step
    def step(
        self, actions: np.ndarray, *, outcomes: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control period of every task: :meth:`ReachTask.step` of each.

        Args:
            actions: (n, dof), in [-1, 1] (clipped).
            outcomes: Work out the rewards, distances and successes. ``False`` where
                only the observations are read (an evaluation's episodes, which end at
                the horizon): rewards and distances are then NaN and no episode is
                terminated (the compiled path works them out anyway, at no cost).

        Returns:
            ``(obs, reward, terminated, truncated, distance)``, obs (n, obs_dim) float32.
        """
        if self._compiled:
            n = self.n
            out = np.empty((n, self._size), dtype=np.float32)
            reward, distance = np.empty(n), np.empty(n)
            terminated, truncated = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
            every, none = self._every, self._no_descriptor
            self.step_into(
                actions,
                self._all,
                out,
                (reward, terminated, truncated, distance),
                every,
                every,
                none,
                -1,
            )
            return out, reward, terminated, truncated, distance
        self.ee_after = None
        cfg, lim = self.config, self._limits
        a = np.minimum(np.maximum(np.asarray(actions, dtype=np.float64), -1.0), 1.0)
        if self._delta:
            base = self._qpos[:, self._qadr] if self._relative else self.ctrl
            ctrl = base + (a * np.abs(a) if self._square else a) * lim["_step_size"]
            self.ctrl = np.minimum(np.maximum(ctrl, lim["lower"]), lim["upper"])
        else:
            self.ctrl = lim["lower"] + (a + 1.0) * lim["_half_range"]
        applied = self.ctrl
        if self._latency.shape[1]:
            applied = self._latency[:, 0].copy()
            self._latency[:, :-1] = self._latency[:, 1:].copy()
            self._latency[:, -1] = self.ctrl
        self._ctrl_rows[:, self._act] = applied
        self._sim.step(nstep=self._substeps, stage=_STAGE)
        self.steps += 1
        ee = self._site_xpos[:, self._site]
        error = ee - self.target
        truncated = self.steps >= cfg.max_steps
        if not outcomes:  # the loop over the tasks below, left out: nothing reads it
            nan = np.full(self.n, np.nan)
            return self._observation(ee, error), nan, np.zeros(self.n, bool), truncated, nan
        distance = np.empty(self.n)
        reward = np.empty(self.n)
        for i in range(self.n):  # a BLAS dot of 3 and a libm log, as ReachTask.step
            e = error[i]
            distance[i] = d = math.sqrt(e.dot(e))
            reward[i] = reward_of(d, a[i], e, cfg)
        terminated = (distance < cfg.success_threshold) & cfg.terminate_on_success
        return self._observation(ee, error), reward, terminated, truncated, distance

    def _kinematics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where the observation's error, Jacobian and frames are computed: the measured
        ``site_xpos``, ``subtree_com`` and ``cdof``, or with ``observe_targets`` those of
        the arm at its servo targets (``ReachTask._at_servo_targets``: the state with the
        joints at ``ctrl``, MuJoCo's position stage)."""
        if self._kin is None:
            return self._site_xpos, self._com, self._cdof
        self._tsim.state[:] = self._rows
        self._t_qpos[:, self._qadr] = self.ctrl
        self._tsim.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
        return self._kin

    def step_into(
        self,
        actions: np.ndarray,
        rows: np.ndarray,
        out: np.ndarray,
        results: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        source: np.ndarray,
        target: np.ndarray,
        descriptor: np.ndarray,
        start: int,
    ) -> None:
        """:meth:`step` on the compiled path, its results written into the caller's rows.

        Args:
            actions: Task ``i``'s action is ``actions[rows[i], :dof]`` (float32 or float64).
            rows: (n,) int64, each task's row in ``actions``, ``out`` and ``results``.
            out: float32 observations: task ``i``'s entries ``source`` land in
                ``out[rows[i], target]`` (int64 index arrays).
            results: ``(reward, terminated, truncated, distance)`` arrays, written at ``rows``.
            descriptor: (n, d) float32, written at ``out[rows[i], start:start + d]``, unless
                ``start`` is -1.
        """
        self.ee_after = None
        k = self._kernels
        actions = np.asarray(actions)  # float32 or float64, C order: the kernels' types
        dtype = np.float32 if actions.dtype == np.float32 else np.float64
        actions = np.ascontiguousarray(actions, dtype=dtype)
        k.control(
            actions, rows, self._ints, self._idx, self._lim, self.ctrl, self._latency,
            self._clipped, self._rows,
        )  # fmt: skip
        self._sim.step(nstep=self._substeps, stage=_STAGE)
        noise = self._no_noise
        if self._noise:
            noise = np.stack([t.np_random.normal(0.0, 1.0, self._size) for t in self.tasks])
        reward, terminated, truncated, distance = results
        k_xpos, k_com, k_cdof = self._kinematics()
        k.observe(
            self._site_xpos, self._cvel, self._com, k_xpos, k_com, k_cdof, self._rows,
            self.target,
            self.ctrl, self._clipped, self.steps, self._ints, self._floats, self._idx, noise,
            self._std_row, self._obs, self._error, self._columns_rows, self._frame,
            self._gram, self._bounds, rows, out, source, target, descriptor, start,
            reward, terminated, truncated, distance,
        )  # fmt: skip
        if self._penalty_dot:  # BLAS's blocked dot of many joints' actions, as reward_of
            penalty = self.config.reward.action_penalty
            for i, r in enumerate(rows.tolist()):
                a = self._clipped[i]
                reward[r] -= penalty * float(np.dot(a, a))
        if self._ints[k.PRODUCTS]:  # the damped Gram matrices' inverses, LAPACK's
            inverse = np.linalg.inv(self._gram)
            k.finish(
                self._obs, self._columns_rows, inverse, self._ints, self._bounds, rows, out,
                source, target, descriptor, start,
            )  # fmt: skip
        elif self._features:  # the damped least-squares step, in NumPy (BLAS, LAPACK)
            columns = self._columns_rows
            t_columns = columns.transpose(0, 2, 1)
            dls = t_columns @ np.linalg.inv(columns @ t_columns + self._damping)
            sl = self._slices
            error = self._obs[:, sl["ee_error"]] if self._noise else self._error
            self._obs[:, sl["ik_step"]] = (-dls @ error[:, :, None])[..., 0]
            k.emit(self._obs, self._bounds, rows, out, source, target, descriptor, start)

    def _prepare_kernels(self) -> None:
        """The packed parameters and buffers of the compiled kernels."""
        from . import _step_kernel as k

        k.warm()  # numba's import and the kernels' load (a compile without a cache), here
        self._kernels = k
        n, dof, size, cfg = self.n, self.dof, self._size, self.config
        ints = np.full(k.INTS, -1, dtype=np.int64)
        ints[k.SITE], ints[k.BODY], ints[k.ROOT] = self._site, self._body, self._root
        ints[k.DELTA] = (2 if self._relative else 1) if self._delta else 0
        ints[k.SQUARE] = self._square
        ints[k.FEATURES], ints[k.FRAMES], ints[k.NOISE] = self._features, self._frames, self._noise
        ints[k.SEED] = cfg.reward.shape == "seed"
        ints[k.TERMINATE], ints[k.MAX_STEPS] = cfg.terminate_on_success, cfg.max_steps
        penalty = bool(cfg.reward.action_penalty)
        ints[k.PENALTY] = penalty and k.dot_matches(dof)
        self._penalty_dot = penalty and not ints[k.PENALTY]  # NumPy's dot, after observe
        ints[k.EMIT] = not self._features
        damping = float(self._damping[0, 0])
        ints[k.PRODUCTS] = self._features and k.products_match(dof, damping)
        fields = {
            "q": k.Q, "qdot": k.QDOT, "ctrl": k.CTRL, "ee_error": k.ERROR,
            "ee_velocity": k.VELOCITY, "jacobian": k.JACOBIAN, "error_gradient": k.GRADIENT,
            "servo_error": k.SERVO, "ik_step": k.IK, "frame_error": k.FRAME_ERROR,
            "frame_velocity": k.FRAME_VELOCITY,
        }  # fmt: skip
        for name, at in fields.items():
            if name in self._slices:
                ints[at] = self._slices[name].start
        self._ints = ints
        r = cfg.reward
        floats = np.zeros(k.FLOATS)
        floats[k.THRESHOLD], floats[k.DISTANCE_WEIGHT] = cfg.success_threshold, r.distance_weight
        floats[k.LOG_WEIGHT], floats[k.LOG_EPS] = r.log_weight, r.log_eps
        floats[k.BONUS], floats[k.ACTION_PENALTY] = r.success_bonus, r.action_penalty
        floats[k.DEGENERATE], floats[k.DAMPING] = DEGENERATE, damping
        self._floats = floats
        chain = set(self._chain)
        vadr = np.array(_indices(self._vadr), dtype=np.int64)
        idx = np.zeros((5, dof), dtype=np.int64)
        idx[k.QPOS] = self._column(self._qpos) + np.array(_indices(self._qadr))
        idx[k.QVEL] = self._column(self._qvel) + vadr
        idx[k.ACT] = self._column(self._ctrl_rows) + np.array(_indices(self._act))
        idx[k.VADR] = vadr
        idx[k.MOVED] = [int(v) in chain for v in vadr]
        self._idx = idx
        lim = self._limits
        self._lim = np.ascontiguousarray(
            np.stack([lim["lower"], lim["upper"], lim["_step_size"], lim["_half_range"]], axis=1),
            dtype=np.float64,
        )
        self._bounds = np.ascontiguousarray(
            np.stack([lim["_obs_low"], lim["_obs_high"]], axis=1), dtype=np.float64
        )
        self._std_row = np.array(self._std, dtype=np.float64) if self._noise else np.zeros(1)
        self._no_noise = np.zeros((1, 1))
        self._clipped = np.zeros((n, dof))
        self._obs = np.zeros((n, size))
        self._error = np.zeros((n, 3))
        self._columns_rows = np.zeros((n, 3, dof))
        self._frame = np.zeros((n, dof, 3, 3))
        self._gram = np.zeros((n, 3, 3))
        self._all = np.arange(n, dtype=np.int64)
        self._every = np.arange(size, dtype=np.int64)
        self._no_descriptor = np.zeros((n, 0), dtype=np.float32)

    def _column(self, view: np.ndarray) -> int:
        """The first column of the state rows that a bound state field ``view`` covers."""
        start = view.__array_interface__["data"][0] - self._rows.__array_interface__["data"][0]
        rows, size = self._rows, self._rows.itemsize
        moved = view.shape[0] > 1 and view.strides[0] != rows.strides[0]
        if moved or view.strides[-1] != size or start % size:
            raise LearningError("mujoco.batch's state fields are not views of its state rows")
        return start // size

    def ee_positions(self) -> np.ndarray:
        """The end effectors' positions after the last step, (n, 3) [m] (evaluation)."""
        if self.ee_after is not None:
            return self.ee_after.copy()
        return np.array(self._site_xpos[:, self._site])

    def _velocity(self, offset: np.ndarray) -> np.ndarray:
        """``mj_objectVelocity`` of the end-effector site, linear part, world frame
        (``offset``: the site's position minus its root's subtree centre of mass)."""
        cvel = self._cvel[:, self._body]
        out: np.ndarray = cvel[:, 3:] - _cross(offset, cvel[:, :3])
        return out

    def _columns(self, offset: np.ndarray, cdofs: np.ndarray) -> np.ndarray:
        """The joints' columns of ``mj_jacSite``'s translational Jacobian, (n, 3, dof):
        ``cdof_lin + cdof_ang x offset`` for the dofs that move the site, else 0
        (``cdofs``: the batch's ``cdof``)."""
        if self._joints_moved is not None:  # every joint moves the site (a serial arm)
            cdof = cdofs[:, self._joints_moved]  # (n, dof, 6)
            rows = cdof[..., 3:] + _cross(cdof[..., :3], offset[:, None])
            return np.ascontiguousarray(rows.swapaxes(1, 2))
        jac = np.zeros((self.n, 3, self._qvel.shape[1]))
        cdof = cdofs[:, self._chain]  # (n, chain, 6)
        rows = cdof[..., 3:] + _cross(cdof[..., :3], offset[:, None])
        jac[:, :, self._chain] = rows.swapaxes(1, 2)
        return np.ascontiguousarray(jac[:, :, self._vadr])

    def _observation(self, ee: np.ndarray, error: np.ndarray) -> np.ndarray:
        """:meth:`ReachTask._observation` of every task."""
        obs = self._measure(ee, error)
        lim = self._limits
        return np.minimum(np.maximum(obs, lim["_obs_low"]), lim["_obs_high"]).astype(np.float32)

    def _measure(self, ee: np.ndarray, error: np.ndarray) -> np.ndarray:
        """:meth:`ReachTask._measure` of every task: float64, before clipping."""
        sl, n = self._slices, self.n
        offset = ee - self._com[:, self._root]
        velocity = self._velocity(offset)  # measured
        k_xpos, k_com, k_cdof = self._kinematics()
        if self._kin is not None:  # the error, columns and frames at the servo targets
            error = k_xpos[:, self._site] - self.target
            offset = k_xpos[:, self._site] - k_com[:, self._root]
        q = self._qpos[:, self._qadr]
        obs = np.empty((n, self._size))
        obs[:, sl["q"]] = q
        obs[:, sl["qdot"]] = self._qvel[:, self._vadr]
        obs[:, sl["ctrl"]] = self.ctrl
        obs[:, sl["ee_error"]] = error
        obs[:, sl["ee_velocity"]] = velocity
        if self._features:
            columns = self._columns(offset, k_cdof)
            t_columns = columns.transpose(0, 2, 1)
            dls = t_columns @ np.linalg.inv(columns @ t_columns + self._damping)
            obs[:, sl["jacobian"]] = t_columns.reshape(n, -1)
            obs[:, sl["error_gradient"]] = (error[:, None, :] @ columns)[:, 0]
            obs[:, sl["servo_error"]] = self.ctrl - q
            obs[:, sl["ik_step"]] = (-dls @ error[:, :, None])[..., 0]
            if self._frames:  # as ReachTask._measure, row by row (envs/frames.py)
                t_columns = np.ascontiguousarray(t_columns)
                frame = frames(joint_axes(k_cdof[:, self._vadr], t_columns), t_columns)
                obs[:, sl["jacobian"]] = columns_in_frames(frame, t_columns).reshape(n, -1)
                obs[:, sl["frame_error"]] = in_frames(frame, error).reshape(n, -1)
                velocity = obs[:, sl["ee_velocity"]]
                obs[:, sl["frame_velocity"]] = in_frames(frame, velocity).reshape(n, -1)
        if self._noise:
            obs += (
                np.stack([t.np_random.normal(0.0, 1.0, self._size) for t in self.tasks]) * self._std
            )
            if self._features:  # derived from the noisy measurements
                noisy = obs[:, sl["ee_error"]]
                obs[:, sl["error_gradient"]] = (noisy[:, None, :] @ columns)[:, 0]
                obs[:, sl["servo_error"]] = self.ctrl - obs[:, sl["q"]]
                obs[:, sl["ik_step"]] = (-dls @ noisy[:, :, None])[..., 0]
                if self._frames:
                    velocity = obs[:, sl["ee_velocity"]]
                    obs[:, sl["frame_error"]] = in_frames(frame, noisy).reshape(n, -1)
                    obs[:, sl["frame_velocity"]] = in_frames(frame, velocity).reshape(n, -1)
        return obs

    def close(self) -> None:
        """Stop the batch's threads."""
        self._sim = None
        self._tsim = None
