"""The hierarchy acting in NumPy, from a snapshot of its weights: evaluation without torch.

:class:`NumpyPolicy` holds what acting deterministically needs (the normalizer, the
sub-policies' means, each task's master) as float64 arrays, the way the rollouts' NumPy
actor holds them (:mod:`~modrobot.learning.rollout.numpy_actor`), and acts on any batch
of environments at once, each with its own master. It is made from a checkpoint's
policy state (:meth:`from_state`: torch tensors or the arrays
:func:`~modrobot.learning.mlsh.ptfile.read_arrays` gives) or from a live
:class:`~modrobot.learning.mlsh.policy.Hierarchy` (:meth:`from_hierarchy`), and never
imports torch itself.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .forward import NUMPY, joint_mean
from .normalizer import ObsNormalizer

if TYPE_CHECKING:
    from .policy import Hierarchy

JOINT_BUFFERS = ("joint_index", "global_index", "sign", "scaled", "error_inputs")

SHARED = "\x00shared"
"""The driver name of the shared master in :meth:`NumpyPolicy.act` (no task is called
that: a NUL character)."""

UNSEEN = "\x00unseen"
"""The driver name of :attr:`NumpyPolicy.unseen`'s rule in :meth:`NumpyPolicy.act`."""

UNSEEN_RULES = ("first", "ik", "screened")
"""How a task with no master to act on it (none of its own, no shared master) chooses its
sub-policies: ``first``, sub-policy 0 throughout (the default); ``ik``, at each macro step
the sub-policy whose mean action is nearest the damped least-squares step onto the target
(:func:`ik_choice`); ``screened``, the first of the sub-policies that reach the run's own
tasks held alone (:attr:`NumpyPolicy.screened`), the next of them whenever the end
effector stops closing on the target (:func:`screened_choice`)."""

STUCK_MM = 1.0
"""The rule ``screened`` keeps its sub-policy within this distance of the target [mm]."""

STUCK_RATE = 0.3
"""The rule ``screened`` switches when the end effector closes on the target at less than
this fraction of the distance per second [1/s] (-(e . v) / |e|^2, e the end-effector
error, v its velocity): stopped, moving away, or too slow to arrive."""


def _f32(x: Any) -> np.ndarray:
    """A tensor or array as float32 (the dtype the networks train in)."""
    return np.asarray(x.detach().numpy() if hasattr(x, "detach") else x, dtype=np.float32)


def _f64(x: Any) -> np.ndarray:
    return _f32(x).astype(np.float64)


Layers = list[tuple[np.ndarray, np.ndarray]]


def _mlp(state: Mapping[str, Any], prefix: str) -> Layers:
    """The three Linear layers of ``networks.mlp`` under ``prefix``: (weight.T, bias)."""
    return [
        (_f64(state[f"{prefix}.{i}.weight"]).T, _f64(state[f"{prefix}.{i}.bias"]))
        for i in (0, 2, 4)
    ]


def mlp_forward(layers: Layers, x: np.ndarray) -> np.ndarray:
    """The 2-hidden-layer tanh MLP of the masters, critic and standard sub-policies."""
    (w1, b1), (w2, b2), (w3, b3) = layers
    h = np.tanh(x @ w1 + b1)
    h = np.tanh(h @ w2 + b2)
    out: np.ndarray = h @ w3 + b3
    return out


@dataclass
class JointWeights:
    """The joint-by-joint sub-policies' weights, as :func:`joint_mean` reads them (the
    evaluation's policy and the rollouts' actor hold them alike)."""

    joint_index: np.ndarray
    global_index: np.ndarray
    sign: np.ndarray
    scaled: np.ndarray
    error_inputs: np.ndarray
    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    w3: np.ndarray
    b3: np.ndarray

    def heads(self) -> tuple[np.ndarray, np.ndarray]:
        return self.w3, self.b3


@dataclass
class NumpyPolicy:
    """Normalizer, sub-policy means and masters, acting deterministically in NumPy.

    Attributes:
        obs_dim: Padded observation size.
        act_dim: Padded action size.
        k: Number of sub-policies.
        macro: Steps between master decisions.
        normalizer: The observation normalizer.
        w1, b1, w2, b2, w3, b3: The sub-policies' layers (``w3``, ``b3``: each
            sub-policy's effective output layer).
        joint: The joint-by-joint sub-policies' inputs and weights (``None``: an MLP).
        masters: Each task's master: its policy network's layers, by task name.
        shared: The shared master's layers (``master: shared``): it acts on every task
            without a master of its own; ``None``: none.
        unseen: The rule of the tasks no master acts on (:data:`UNSEEN_RULES`).
        ik_inputs: Where the rule ``ik`` reads each slot's ``ik_step`` and
            ``servo_error`` in the padded observation (:meth:`with_unseen`).
        screened: The rule ``screened``'s sub-policies, in the order it tries them (those
            that, held alone, bring every own task of the run within
            :data:`~modrobot.learning.results.report.SCREEN_MM`).
        progress_inputs: Where the rule ``screened`` reads ``ee_error`` and
            ``ee_velocity`` in the padded observation.
        compiled: The sub-policies' means as the compiled rollouts compute them
            (:class:`~modrobot.learning.rollout.numpy_actor.NumpyActor`'s ``compiled``:
            numba kernels, float32 joint by joint, without the GIL; loaded on first use)
            instead of NumPy's float64: their numbers to rounding, those of the run's
            rollouts when it trained with ``compiled_policy`` (training's evaluations
            and ``modrobot evaluate`` then act so, :func:`~modrobot.learning.results.
            report.load_run_numpy`).
    """

    obs_dim: int
    act_dim: int
    k: int
    macro: int
    normalizer: ObsNormalizer
    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    w3: np.ndarray
    b3: np.ndarray
    joint: JointWeights | None = None
    masters: dict[str, Layers] = field(default_factory=dict)
    shared: Layers | None = None
    unseen: str = "first"
    ik_inputs: tuple[slice, slice] | None = None
    screened: tuple[int, ...] | None = None
    progress_inputs: tuple[slice, slice] | None = None
    compiled: bool = False
    _kernel_args: tuple[np.ndarray, ...] | None = field(
        default=None, init=False, repr=False, compare=False
    )

    @classmethod
    def from_state(
        cls, state: Mapping[str, Any], masters: Mapping[str, Mapping[str, Any]] | None = None
    ) -> NumpyPolicy:
        """From :meth:`Hierarchy.state` (tensors or arrays); ``masters``: state dicts
        by task name, instead of the state's own."""
        subs = state["subs"]
        w3, b3 = _f32(subs["w3"]), _f32(subs["b3"])
        if "w3_base" in subs:  # residual heads, summed in float32 as torch sums them
            w3, b3 = w3 + _f32(subs["w3_base"]), b3 + _f32(subs["b3_base"])
        normalizer = ObsNormalizer(int(state["obs_dim"]))
        normalizer.load(state["normalizer"])
        policy = cls(
            obs_dim=int(state["obs_dim"]),
            act_dim=int(state["act_dim"]),
            k=int(state["k"]),
            macro=int(state["macro"]),
            normalizer=normalizer,
            w1=_f64(subs["w1"]),
            b1=_f64(subs["b1"]),
            w2=_f64(subs["w2"]),
            b2=_f64(subs["b2"]),
            w3=w3.astype(np.float64),
            b3=b3.astype(np.float64),
        )
        if str(state.get("sharing", "none")) == "joint":
            buffers = {n: np.asarray(state[n]) for n in JOINT_BUFFERS}
            policy.joint = JointWeights(
                joint_index=buffers["joint_index"].astype(np.int64),
                global_index=buffers["global_index"].astype(np.int64),
                sign=buffers["sign"].astype(np.float64),
                scaled=buffers["scaled"].astype(np.float64),
                error_inputs=buffers["error_inputs"].astype(np.int64),
                w1=policy.w1,
                b1=policy.b1,
                w2=policy.w2,
                b2=policy.b2,
                w3=policy.w3,
                b3=policy.b3,
            )
        chosen = state["masters"] if masters is None else masters
        policy.masters = {name: _mlp(sd, "pi") for name, sd in chosen.items()}
        if state.get("shared_master") is not None:
            policy.shared = _mlp(state["shared_master"], "pi")
        return policy

    @classmethod
    def from_hierarchy(
        cls, policy: Hierarchy, masters: Mapping[str, Any] | None = None
    ) -> NumpyPolicy:
        """A snapshot of a live hierarchy (``masters``: modules by task name, instead of
        its own)."""
        state = policy.state()
        if masters is not None:
            state["masters"] = {name: m.state_dict() for name, m in masters.items()}
        return cls.from_state(state)

    def fingerprint(self) -> str:
        """A hash of everything acting reads: equal fingerprints, equal actions."""
        h = hashlib.sha256()
        arrays = [self.w1, self.b1, self.w2, self.b2, self.w3, self.b3]
        arrays += [self.normalizer.mean, self.normalizer.std(), np.asarray(self.normalizer.clip)]
        for name in sorted(self.masters):
            h.update(name.encode())
            arrays += [a for layer in self.masters[name] for a in layer]
        if self.shared is not None:
            h.update(b"shared master")
            arrays += [a for layer in self.shared for a in layer]
        for a in arrays:
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(repr((self.k, self.macro, self.joint is not None, self.compiled)).encode())
        if self.unseen == "ik":
            h.update(f"unseen {self.unseen} {self.ik_inputs}".encode())
        elif self.unseen == "screened":
            h.update(f"unseen {self.unseen} {self.screened} {self.progress_inputs}".encode())
        return h.hexdigest()

    def with_unseen(
        self,
        rule: str,
        layout: Any,
        where: str = "--unseen",
        screened: Sequence[int] | None = None,
    ) -> NumpyPolicy:
        """This policy with ``rule`` for the tasks no master acts on, reading the padded
        observation ``layout`` (an :class:`~modrobot.learning.envs.layout.
        ObservationLayout`) the policy acts on; ``screened``: the rule ``screened``'s
        sub-policies (:func:`~modrobot.learning.results.report.screen_subpolicies`).

        Raises:
            LearningError: An unknown rule (nearest name), ``ik`` on an observation
                without ``ik_step`` and ``servo_error`` (``joint_features: false``),
                ``screened`` without its sub-policies or on an observation without
                ``ee_error`` and ``ee_velocity``.
        """
        from ...errors import LearningError, did_you_mean

        if rule not in UNSEEN_RULES:
            raise LearningError(
                f"{where} {rule}: expected one of {', '.join(UNSEEN_RULES)}"
                f"{did_you_mean(rule, UNSEEN_RULES)}"
            )
        if rule == "first":
            return replace(self, unseen=rule, ik_inputs=None, screened=None, progress_inputs=None)
        names = {f.name for f in layout.fields}
        if rule == "screened":
            if not {"ee_error", "ee_velocity"} <= names:
                raise LearningError(
                    f"{where} screened: the run's observation has no ee_error and "
                    "ee_velocity; expected --unseen first"
                )
            chosen = tuple(int(k) for k in screened or ())
            if not chosen or any(not 0 <= k < self.k for k in chosen):
                raise LearningError(
                    f"{where} screened: expected sub-policies among 0 to {self.k - 1} to "
                    f"try, got {list(chosen)}"
                )
            progress = (layout["ee_error"].slice, layout["ee_velocity"].slice)
            return replace(
                self, unseen=rule, ik_inputs=None, screened=chosen, progress_inputs=progress
            )
        if not {"ik_step", "servo_error"} <= names:
            raise LearningError(
                f"{where} ik: the run's observation has no ik_step and servo_error (it "
                "was trained with joint_features: false); expected --unseen first"
            )
        inputs = (layout["ik_step"].slice, layout["servo_error"].slice)
        return replace(self, unseen=rule, ik_inputs=inputs, screened=None, progress_inputs=None)

    def driver(self, task: str) -> str | None:
        """The master that acts on ``task`` in :meth:`act`: the task's own, else the
        shared master (:data:`SHARED`), else :attr:`unseen`'s rule (:data:`UNSEEN`;
        ``None`` for ``first``: sub-policy 0; flat PPO)."""
        if self.k == 1:
            return None
        if task in self.masters:
            return task
        if self.shared is not None:
            return SHARED
        return UNSEEN if self.unseen != "first" else None

    def mean(self, x: np.ndarray, which: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Mean action of sub-policy ``which[i]`` at normalized ``x[i]``, (n, act_dim)."""
        if self.compiled:
            return self._compiled_mean(x, which, mask)
        if self.joint is not None:
            out: np.ndarray = joint_mean(NUMPY, self.joint, x, which, mask)
            return out
        if self.w1.shape[0] == 1:  # shared trunk
            h = np.tanh(x @ self.w1[0] + self.b1[0])
            h = np.tanh(h @ self.w2[0] + self.b2[0])
        else:
            h = np.tanh(np.einsum("bi,bih->bh", x, self.w1[which]) + self.b1[which])
            h = np.tanh(np.einsum("bi,bih->bh", h, self.w2[which]) + self.b2[which])
        out = np.einsum("bi,bih->bh", h, self.w3[which]) + self.b3[which]
        return out

    def _compiled_mean(self, x: np.ndarray, which: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """:meth:`mean` by the compiled rollouts' kernels, on the arguments
        ``NumpyActor(..., compiled=True)`` passes them (the float64 copies here hold
        float32 values)."""
        from . import _forward_kernel

        k: Any = _forward_kernel
        args = self.kernel_arguments()
        if self.joint is not None:
            mu: np.ndarray = k.joint_means(args, x, which, mask)
            return mu
        which = np.ascontiguousarray(which, dtype=np.int64)
        trunk = np.zeros(len(x), dtype=np.int64) if self.w1.shape[0] == 1 else which
        out: np.ndarray = k.mlp(np.ascontiguousarray(x), *args, trunk, which)
        return out

    def act(
        self,
        obs: np.ndarray,
        obs_mask: np.ndarray,
        action_mask: np.ndarray,
        masters: Sequence[str | None],
        current: np.ndarray,
        step: int,
        step_size: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Deterministic actions of a batch at control step ``step`` of its episodes.

        Args:
            obs: Raw observations, (n, obs_dim).
            obs_mask: Observation masks, (n, obs_dim).
            action_mask: Action masks, (n, act_dim).
            masters: The task whose master drives each environment (``None``: sub-policy
                0; :data:`SHARED`: the shared master, as :meth:`driver` names it); at
                macro steps each master takes its most likely choice.
            current: The sub-policy each environment runs (updated at macro steps; the
                rule ``screened`` reads the one it ran until then).
            step_size: Each environment's joint step per unit action, (n, act_dim) [rad
                or m] (``delta`` actions: ``max_delta``, ``max_delta_linear``); needed by
                the rule ``ik`` only (:data:`UNSEEN`).

        Returns:
            ``(actions, current)``: actions float32, zero where masked.
        """
        x = self.normalizer(obs, obs_mask)
        mask = action_mask.astype(np.float32)
        if step % self.macro == 0:
            current = self.choose(obs, x, mask, masters, current, step, step_size)
        action = self.mean(x, current, mask) * mask  # x float32, as the rollouts pass it
        return action.astype(np.float32), current

    def choose(
        self,
        obs: np.ndarray,
        x: np.ndarray,
        mask: np.ndarray,
        masters: Sequence[str | None],
        previous: np.ndarray,
        step: int,
        step_size: np.ndarray | None = None,
    ) -> np.ndarray:
        """The sub-policies :meth:`act` runs from the macro step ``step`` on (raw
        observations ``obs``, normalized ``x``, float32 action masks ``mask``; the ones run
        until then ``previous``): each master's most likely choice, the unseen rule's."""
        current = np.zeros(len(x), dtype=np.int64)
        names = np.array([m if m is not None else "" for m in masters], dtype=object)
        for name in dict.fromkeys(m for m in masters if m is not None):
            rows = np.flatnonzero(names == name)
            if name == UNSEEN and self.unseen == "screened":
                current[rows] = self.screened_choice(obs[rows], previous[rows], step)
                continue
            if name == UNSEEN:
                current[rows] = self.unseen_choice(obs, x, mask, step_size, rows)
                continue
            shared = self.shared if name == SHARED else None
            layers = shared if shared is not None else self.masters[name]
            logits = mlp_forward(layers, x[rows])
            current[rows] = logits.argmax(-1)
        return current

    def kernel_arguments(self) -> tuple[np.ndarray, ...]:
        """The compiled means' weights (:meth:`_compiled_mean`'s), made on first use."""
        if self._kernel_args is None:
            from . import _forward_kernel

            k: Any = _forward_kernel
            k.warm()  # numba's import and the kernels' load, once
            layers = (self.w1, self.b1, self.w2, self.b2, self.w3, self.b3)
            self._kernel_args = (
                k.joint_arguments(self.joint)
                if self.joint is not None
                else tuple(np.ascontiguousarray(a) for a in layers)
            )
        return self._kernel_args

    def unseen_choice(
        self,
        obs: np.ndarray,
        x: np.ndarray,
        mask: np.ndarray,
        step_size: np.ndarray | None,
        rows: np.ndarray,
    ) -> np.ndarray:
        """:attr:`unseen`'s choice for the environments ``rows`` of a batch (raw
        observations ``obs``, normalized ``x``, action masks ``mask``)."""
        from ...errors import LearningError

        if self.ik_inputs is None or step_size is None:
            raise LearningError(
                f"unseen rule {self.unseen}: needs the observation's ik_step and "
                "servo_error (NumpyPolicy.with_unseen) and the joints' step sizes"
            )
        ik, servo = self.ik_inputs
        return ik_choice(
            self, obs[rows, ik], obs[rows, servo], x[rows], mask[rows], step_size[rows]
        )

    def screened_choice(self, obs: np.ndarray, previous: np.ndarray, step: int) -> np.ndarray:
        """The rule ``screened`` at a macro step (raw observations ``obs``, the sub-policy
        each ran until now ``previous``; :func:`screened_choice`)."""
        from ...errors import LearningError

        if self.screened is None or self.progress_inputs is None:
            raise LearningError(
                "unseen rule screened: needs its sub-policies and the observation's "
                "ee_error and ee_velocity (NumpyPolicy.with_unseen)"
            )
        error, velocity = self.progress_inputs
        return screened_choice(self.screened, obs[:, error], obs[:, velocity], previous, step)


def screened_choice(
    order: Sequence[int],
    ee_error: np.ndarray,
    ee_velocity: np.ndarray,
    previous: np.ndarray,
    step: int,
) -> np.ndarray:
    """The rule ``screened``: at the first step of an episode the first sub-policy of
    ``order``; later, for each environment, the sub-policy it ran (``previous``) while the
    end effector is within :data:`STUCK_MM` of the target or closes on it at
    :data:`STUCK_RATE` or more, else the next of ``order`` (cyclically; one sub-policy in
    ``order``: held throughout). ``ee_error`` (end effector minus target [m]) and
    ``ee_velocity`` [m/s]: (n, 3); returns (n,) ints.

    It needs no training on the task: the order comes from the run's own tasks
    (:func:`~modrobot.learning.results.report.screen_subpolicies`), the progress from the
    observation.
    """
    first = np.full(len(previous), order[0], dtype=np.int64)
    if step == 0:
        return first
    distance = np.linalg.norm(ee_error, axis=-1)
    closing = -(ee_error * ee_velocity).sum(-1) / np.maximum(distance, 1e-12) ** 2
    stuck = (distance > STUCK_MM / 1000) & (closing < STUCK_RATE)
    position = {k: i for i, k in enumerate(order)}
    at = np.array([position.get(int(k), -1) for k in previous], dtype=np.int64)
    following = np.asarray(order, dtype=np.int64)[(at + 1) % len(order)]
    out: np.ndarray = np.where(stuck, following, np.where(at < 0, first, previous))
    return out


def ik_choice(
    policy: NumpyPolicy,
    ik_step: np.ndarray,
    servo_error: np.ndarray,
    x: np.ndarray,
    mask: np.ndarray,
    step_size: np.ndarray,
) -> np.ndarray:
    """The rule ``ik``: for each environment, the sub-policy whose mean action (clipped to
    [-1, 1]) is nearest, in squared distance over the robot's joints, the action that
    moves each servo target onto the damped least-squares step (``ik_step``: the step of
    the joint positions onto the target, less ``servo_error``, the servo target already
    ahead of the joint, over ``step_size``, clipped to [-1, 1]). Ties: the lowest index.

    It needs no training on the task: the observation carries the step (``joint_features``),
    and the sub-policies are the run's. Shapes: (n, act_dim) each; returns (n,) ints.
    """
    want = np.clip((ik_step - servo_error) / step_size, -1.0, 1.0) * mask
    n = len(x)
    cost = np.empty((n, policy.k))
    for k in range(policy.k):
        mean = np.clip(policy.mean(x, np.full(n, k, dtype=np.int64), mask) * mask, -1.0, 1.0)
        cost[:, k] = ((mean - want) ** 2).sum(-1)
    out: np.ndarray = cost.argmin(-1)
    return out
