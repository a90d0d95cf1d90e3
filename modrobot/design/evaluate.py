"""Evaluation of a candidate against a task: every constraint's margin and the objective.

:class:`Evaluator` (reusable, picklable for worker processes and Ray) runs, per candidate:

1. its fast model (:class:`~modrobot.design.fastkin.FastChain`, cached per candidate);
2. the static constraints: DoF, module count, mass, inventory counts;
3. reach pruning: a goal farther from the first joint than the chain's reach bound is out
   of reach without any IK (its margin from the bound), and the rest is skipped;
4. IK at every goal at once (:mod:`~modrobot.design.batch_ik`), within the joint limits;
   a goal missed within the limits is solved again without them, so that a goal reachable
   only outside the limits is reported as such (``limits[i] < 0``), not as out of reach;
5. at every goal's configuration (the best one found, reached or not): collisions with the
   obstacles and between the candidate's own links (a goal whose solution collides is
   judged on another contact-free solution when one exists: the other seeds', else from
   random starts and the other goals' contact-free solutions, then from those found so
   for the other goals), gravity torques against the effort
   limits, and the manipulability ``sqrt(det(J J^T))`` of the position rows.

:meth:`Evaluator.many` evaluates the candidates of one module sequence together: one IK
batch, one pass for poses, torques and Jacobians, one IK batch for the random starts of
every goal in contact (two to four times as many candidates per second as one by one);
its results are those of one-by-one calls.

Margins (``>= 0`` satisfied; normalised, so that the smallest is the tightest):
``reach[i]`` ``(tol - error) / tol`` (the smaller with the angle's), ``limits[i]`` the
distance of the nearest joint to its nearest limit over half its range, ``collision[i]``
and ``torque[i]`` (:mod:`~modrobot.design.constraints`), ``mass`` ``(max - m) / max``,
``dof`` and ``modules`` likewise, ``inventory`` ``(owned - used) / owned`` for the scarcest
module. The objective is the task's weighted sum (lower is better); an infeasible design
adds :data:`PENALTY` times one plus the sum of its violations, so that it ranks after the
feasible ones and, among the infeasible, by how far it is from feasible.
"""

from __future__ import annotations

import math
from collections import Counter, OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..modules.catalog import Catalog
from . import batch_ik
from .batch_ik import GoalSet, Solutions, rotation_error
from .candidate import Candidate
from .constraints import Collider, PlacedObstacles, torque_margin, torque_ratios
from .fastkin import GRAVITY, FastChain
from .records import Records
from .task import DesignTask, Range

PENALTY = 1000.0
"""Objective added to an infeasible design, per unit of violated margin (plus one)."""

CACHE = 4096
"""Fast models kept per evaluator."""

BRANCHES = 12
"""Random IK starts tried for a goal whose solutions all collide."""


@dataclass(frozen=True, eq=False)
class Evaluation:
    """A candidate's evaluation.

    Attributes:
        candidate: The candidate.
        feasible: Every margin >= 0.
        objective: The task's objective (lower is better), penalised when infeasible.
        margins: Constraint name -> margin (>= 0 satisfied); see the module docstring.
        tightest: The name of the smallest margin.
        q: Per goal, the IK solution when the goal is reached within the limits, else
            ``None``.
        errors: Per goal, the position error after IK [m] (a lower bound when the goal
            is beyond the reach bound).
        angles: Per goal, the orientation error [rad] (0 without an orientation).
        mass: Total mass [kg].
        dof: Number of actuated joints.
        manipulability: Per goal, ``sqrt(det(J J^T))`` of the position rows (0 when not
            computed).
        torque: Per goal, the largest ``|tau| / effort`` over the joints.
        closest: Per goal, the pair of shapes closest to touching (``""`` if none near).
        raw_objective: The weighted sum without the penalty.
    """

    candidate: Candidate
    feasible: bool
    objective: float
    margins: Mapping[str, float]
    tightest: str
    q: tuple[np.ndarray | None, ...]
    errors: tuple[float, ...]
    angles: tuple[float, ...] = ()
    mass: float = 0.0
    dof: int = 0
    manipulability: tuple[float, ...] = ()
    torque: tuple[float, ...] = ()
    closest: tuple[str, ...] = ()
    raw_objective: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """This evaluation as plain data (for report.json)."""
        return {
            "candidate": self.candidate.to_spec("candidate")["modules"],
            "feasible": self.feasible,
            "objective": self.objective,
            "raw_objective": self.raw_objective,
            "tightest": self.tightest,
            "margins": {k: float(v) for k, v in self.margins.items()},
            "mass": self.mass,
            "dof": self.dof,
            "goals": [
                {
                    "q": None if q is None else [float(v) for v in q],
                    "error": e,
                    "angle": a,
                    "manipulability": m,
                    "torque_ratio": t,
                    "closest": c,
                }
                for q, e, a, m, t, c in zip(
                    self.q,
                    self.errors,
                    self.angles or (0.0,) * len(self.q),
                    self.manipulability or (0.0,) * len(self.q),
                    self.torque or (0.0,) * len(self.q),
                    self.closest or ("",) * len(self.q),
                    strict=True,
                )
            ],
        }


def continuous_ranges(task: DesignTask) -> dict[str, dict[str, tuple[float, float]]]:
    """The task's continuous parameters per module: the intervals records are fitted on."""
    out: dict[str, dict[str, tuple[float, float]]] = {}
    for item in task.inventory:
        for name, spec in item.params.items():
            if isinstance(spec, Range) and spec.step is None and spec.hi > spec.lo:
                out.setdefault(item.module, {})[name] = (spec.lo, spec.hi)
    return out


def goal_set(task: DesignTask) -> GoalSet:
    """The task's goals in the base frame."""
    inv = np.linalg.inv(task.base)
    pos = np.array([g.position for g in task.goals], dtype=float).reshape(-1, 3)
    pos = pos @ inv[:3, :3].T + inv[:3, 3]
    rot = np.array([np.eye(3) if g.rotation is None else g.rotation for g in task.goals])
    rot = inv[:3, :3] @ rot.reshape(-1, 3, 3)
    return GoalSet(
        position=pos,
        rotation=rot,
        oriented=np.array([g.rotation is not None for g in task.goals], dtype=bool),
        tolerance=np.array([g.tolerance for g in task.goals], dtype=float),
        angle_tolerance=np.array([g.angle_tolerance for g in task.goals], dtype=float),
    )


@dataclass
class _Contacts:
    """A candidate's collisions at its goals' solutions, while its evaluation is made:
    margins and closest pairs per goal (``index``: the candidate in its group's
    collider); per goal in contact, the contact-free branch
    found (``free``: configuration, margin, pair, torque ratios, manipulability, errors)
    or the starts still to try (``starts``)."""

    collider: Collider
    index: int
    col: np.ndarray
    closest: tuple[str, ...]
    free: dict[int, tuple[np.ndarray, float, str, np.ndarray, float, float, float]] = field(
        default_factory=dict
    )
    starts: dict[int, np.ndarray] = field(default_factory=dict)


class Evaluator:
    """Evaluates candidates for one task (caches their fast models).

    Args:
        task: The task.
        catalog: Where the modules are found (default: the default catalog).
        seed: Seeds the IK's sampled starts (the same result for the same seed).
    """

    def __init__(self, task: DesignTask, catalog: Catalog | None = None, seed: int = 0) -> None:
        self.task = task
        self.catalog = catalog or Catalog.default()
        self.seed = seed
        self.records = Records(continuous_ranges(task))
        self.goals = goal_set(task)
        self.gravity = task.base[:3, :3].T @ GRAVITY
        self.obstacles = PlacedObstacles.of(task.obstacles, task.base)
        self._limited = task.constraints.joint_limits
        self._chains: OrderedDict[Any, FastChain] = OrderedDict()
        self._topologies: dict[tuple[str, ...], tuple[Any, ...]] = {}
        self._names = {
            kind: [f"{kind}[{i}]" for i in range(len(self.goals))]
            for kind in ("reach", "collision", "limits", "torque")
        }
        self._layouts: dict[Any, tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self.evaluations = 0

    def __getstate__(self) -> dict[str, Any]:
        roots = [str(r) for r in self.catalog.roots]
        return {"task": self.task, "roots": roots, "seed": self.seed}

    def __setstate__(self, state: dict[str, Any]) -> None:
        from ..modules.catalog import builtin_catalog_path

        builtin = str(builtin_catalog_path().resolve())
        extra = [r for r in state["roots"] if r != builtin]
        catalog = Catalog(extra, builtin=builtin in state["roots"])
        self.__init__(state["task"], catalog, state["seed"])  # type: ignore[misc]

    def chain(self, candidate: Candidate) -> FastChain:
        """The candidate's fast model (cached)."""
        key = candidate.key()
        hit = self._chains.get(key)
        if hit is not None:
            self._chains.move_to_end(key)
            return hit
        chain = FastChain.of(
            candidate,
            self.catalog,
            base=self.task.base,
            records=self.records,
        )
        self._chains[key] = chain
        if len(self._chains) > CACHE:
            self._chains.popitem(last=False)
        return chain

    def batch_key(self, candidate: Candidate) -> tuple[Any, ...]:
        """What :meth:`many` batches candidates by, as the pool cuts pieces: their
        topology (:meth:`FastChain.topology`), which the module sequence fixes for every
        catalog module (cached by sequence: a hint for cutting pieces; :meth:`many`
        groups by each chain's own topology, so a module whose parameters changed its
        joints would only be cut less well)."""
        hit = self._topologies.get(candidate.modules)
        if hit is None:
            hit = self._topologies[candidate.modules] = self.chain(candidate).topology()
        return hit

    def __call__(self, candidate: Candidate) -> Evaluation:
        """Evaluate one candidate (see the module docstring)."""
        return self.many([candidate])[0]

    def many(self, candidates: Sequence[Candidate]) -> list[Evaluation]:
        """Evaluate candidates, those of one topology (:meth:`batch_key`) in one IK batch
        (faster per candidate than one by one; the results are the same as one by one's)."""
        self.evaluations += len(candidates)
        out: list[Evaluation | None] = [None] * len(candidates)
        groups: dict[tuple[Any, ...], list[tuple[int, FastChain, dict[str, float]]]] = {}
        for i, candidate in enumerate(candidates):
            chain = self.chain(candidate)
            margins: dict[str, float] = {}
            self._static(candidate, chain, margins)
            pruned = self._prune(candidate, chain, margins)
            if pruned is not None:
                out[i] = pruned
            else:
                groups.setdefault(chain.topology(), []).append((i, chain, margins))
        n_goals = len(self.goals)
        for group in groups.values():
            chains = [chain for _, chain, _ in group]
            sols = self._solve(chains)
            # every candidate at every goal in one batch: poses, torques, Jacobians
            stacked = FastChain.stack(chains, np.repeat(np.arange(len(chains)), n_goals))
            rot, pos = stacked.forward(np.concatenate([s.q for s in sols]))
            ratios = torque_ratios(stacked, rot, pos, self.gravity)
            _, p_tool = stacked.tool(rot, pos)
            jac = stacked.jacobian(rot, pos, p_tool, linear=True)
            manip = np.sqrt(np.maximum(np.linalg.det(jac @ np.swapaxes(jac, 1, 2)), 0.0))
            ats = [
                (rot[at], pos[at], ratios[at], manip[at])
                for at in (slice(k * n_goals, (k + 1) * n_goals) for k in range(len(group)))
            ]
            contacts = self._contacts(chains, sols, rot, pos)
            self._restart(chains, contacts)  # every goal in contact of the group at once
            for (i, chain, margins), sol, at, contact in zip(
                group, sols, ats, contacts, strict=True
            ):
                out[i] = self._at_goals(candidates[i], chain, margins, sol, at, contact=contact)
        return [ev for ev in out if ev is not None]

    def _prune(
        self, candidate: Candidate, chain: FastChain, margins: dict[str, float]
    ) -> Evaluation | None:
        """The evaluation of a candidate with a goal beyond its reach bound (no IK), or
        ``None``."""
        # a prismatic joint reaches past the bound outside its limits (which the bound
        # assumes): solved, to say so, or because the limits are not enforced
        if self._terms(chain)[0]:
            return None
        d = self.goals.position - chain.first_joint
        beyond = np.sqrt((d * d).sum(axis=1)) - chain.reach_after_first  # as linalg.norm
        over = beyond > self.goals.tolerance
        if not over.any():
            return None
        for i in np.nonzero(over)[0]:
            tol = self.goals.tolerance[i]
            margins[f"reach[{i}]"] = float((tol - beyond[i]) / tol)
        return self._finish(
            candidate,
            chain,
            margins,
            q=(None,) * len(self.goals),
            errors=tuple(float(max(b, 0.0)) for b in beyond),
        )

    def _at_goals(
        self,
        candidate: Candidate,
        chain: FastChain,
        margins: dict[str, float],
        sol: Solutions,
        at: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        home: tuple[np.ndarray, np.ndarray] | None = None,
        contact: _Contacts | None = None,
    ) -> Evaluation:
        """The margins at the IK solutions: reach, limits, torques, collisions (``at``:
        body rotations and positions, torque ratios and manipulability at them;
        ``contact``: the collisions there and the free branches found, from
        :meth:`_contacts` and :meth:`_restart`, else found here)."""
        task, cons = self.task, self.task.constraints
        n_goals = len(task.goals)
        names = self._names
        reached = sol.reached.tolist()
        q_out: list[np.ndarray | None] = [sol.q[i] if reached[i] else None for i in range(n_goals)]
        for name, m in zip(names["reach"], self._reach_margins(sol.error, sol.angle), strict=True):
            margins[name] = m
        _, _, ratios, manip = at
        used = sol.q
        errors, angles = sol.error.copy(), sol.angle.copy()
        closest: tuple[str, ...] = ("",) * n_goals
        if cons.collisions and contact is None:
            rot, pos = chain.forward(sol.q)
            contact = self._contacts([chain], [sol], rot, pos)[0]
            self._restart([chain], [contact])
        if contact is not None:  # collisions checked
            col, closest_list = contact.col.copy(), list(contact.closest)
            if contact.free:
                ratios, manip, used = ratios.copy(), manip.copy(), used.copy()
            for g, alt in sorted(contact.free.items()):  # another IK branch is free
                used[g], col[g], closest_list[g], ratios[g], manip[g], error, angle = alt
                errors[g], angles[g] = error, angle
                margins[names["reach"][g]] = self._reach_margin(g, error, angle)
                q_out[g] = used[g]
            closest = tuple(closest_list)
            for name, m in zip(names["collision"], col.tolist(), strict=True):
                margins[name] = m
        if cons.joint_limits:
            self._limits(chain, sol, used, margins)
        if cons.torque_margin is not None:
            for name, m in zip(
                names["torque"], torque_margin(ratios, cons.torque_margin).tolist(), strict=True
            ):
                margins[name] = m
        return self._finish(
            candidate,
            chain,
            margins,
            q=tuple(q_out),
            errors=tuple(errors.tolist()),
            angles=tuple(angles.tolist()),
            manipulability=tuple(manip.tolist()),
            torque=tuple(ratios.max(axis=1).tolist() if chain.dof else [0.0] * n_goals),
            closest=closest,
        )

    def _reach_margins(self, errors: np.ndarray, angles: np.ndarray) -> list[float]:
        """:meth:`_reach_margin` of every goal at once."""
        goals = self.goals
        m = (goals.tolerance - errors) / goals.tolerance
        o = goals.oriented
        if o.any():
            m[o] = np.minimum(
                m[o], (goals.angle_tolerance[o] - angles[o]) / goals.angle_tolerance[o]
            )
        out: list[float] = m.tolist()
        return out

    # ----------------------------------------------------------------- parts
    def _solve(self, chains: list[FastChain]) -> list[Solutions]:
        if not self.task.ordered or len(self.goals) < 2:
            return batch_ik.solve_many(chains, self.goals, seed=self.seed, limits=self._limited)
        # a path: each goal also starts from the previous goal's solution
        per_goal: list[list[Solutions]] = []
        prev: np.ndarray | None = None
        for i in range(len(self.goals)):
            one = _subset(self.goals, i)
            extra = None if prev is None else prev.reshape(len(chains), 1, 1, -1)
            sols = batch_ik.solve_many(
                chains, one, seed=self.seed, limits=self._limited, extra_seeds=extra
            )
            per_goal.append(sols)
            prev = np.stack([s.q[0] for s in sols])
        return [
            Solutions(
                np.concatenate([g[c].q for g in per_goal]),
                np.concatenate([g[c].error for g in per_goal]),
                np.concatenate([g[c].angle for g in per_goal]),
                np.concatenate([g[c].reached for g in per_goal]),
            )
            for c in range(len(chains))
        ]

    def _contacts(
        self,
        chains: Sequence[FastChain],
        sols: Sequence[Solutions],
        rot: np.ndarray,
        pos: np.ndarray,
    ) -> list[_Contacts | None]:
        """The collision margins of candidates of one topology at their goals' solutions
        (``rot``, ``pos``: body poses, goal after goal of each candidate), one collider per
        module sequence; for a goal in contact, another seed's solution that reaches it
        without contact, else the random starts to try (:data:`BRANCHES` of them after the
        contact-free solutions of the other goals: IK knows nothing of obstacles, so other
        branches are looked for from afar). ``None`` each when collisions are not
        checked."""
        if not self.task.constraints.collisions:
            return [None] * len(chains)
        n_goals = len(self.goals)
        first = chains[0]
        home_q = np.clip(np.zeros(first.dof), first.limits[:, 0], first.limits[:, 1])
        homes = FastChain.stack(chains, np.arange(len(chains))).forward(
            np.tile(home_q, (len(chains), 1))
        )
        layouts: dict[Any, list[int]] = {}
        for k, chain in enumerate(chains):
            layouts.setdefault(chain.layout_key, []).append(k)
        contacts: list[_Contacts | None] = [None] * len(chains)
        for ks in layouts.values():
            at = np.array(ks)
            collider = Collider.group(
                [chains[k] for k in ks], self.obstacles, homes=(homes[0][at], homes[1][at])
            )
            rows = (at[:, None] * n_goals + np.arange(n_goals)[None, :]).reshape(-1)
            col, closest = collider.margins(
                rot[rows], pos[rows], np.repeat(np.arange(len(ks)), n_goals)
            )
            for local, k in enumerate(ks):
                goals = slice(local * n_goals, (local + 1) * n_goals)
                contacts[k] = _Contacts(collider, local, col[goals], tuple(closest[goals]))
        tries: list[tuple[int, int, np.ndarray]] = []  # (candidate, goal, other solutions)
        for k, sol in enumerate(sols):
            contact = contacts[k]
            assert contact is not None
            for g in np.nonzero(contact.col < 0)[0].tolist():
                if sol.others is None or sol.others_reached is None or not sol.reached[g]:
                    continue
                tries.append((k, g, sol.others[g][sol.others_reached[g]]))
        found = self._free_among([(contacts[k], options) for k, _, options in tries])
        for (k, g, _), hit in zip(tries, found, strict=True):
            contact = contacts[k]
            assert contact is not None
            if hit is not None:
                contact.free[g] = self._branch(chains[k], g, hit)
            else:
                free = sols[k].q[contact.col >= 0]
                starts = batch_ik.random_starts(
                    chains[k], BRANCHES, seed=self.seed, limits=self._limited
                )
                contact.starts[g] = np.concatenate([free, starts])
        return contacts

    def _restart(self, chains: Sequence[FastChain], contacts: Sequence[_Contacts | None]) -> None:
        """IK from the starts of every goal in contact of ``contacts`` (chains of one
        topology), in one batch; the contact-free solutions found go into
        ``contact.free``. A goal still in contact then gets a second batch from the
        contact-free solutions just found for the candidate's other goals (two picks side
        by side: one's way over an obstacle is the other's). Each (candidate, goal) is a
        pair of rows of its own, padded to the longest with copies of its last start:
        the same solutions as alone, whatever else is in the batch."""
        for _round in range(2):
            wanted = [
                (k, g, starts, contact)
                for k, contact in enumerate(contacts)
                if contact is not None
                for g, starts in sorted(contact.starts.items())
            ]
            if not wanted:
                return
            per = max(len(w[2]) for w in wanted)
            padded = np.stack(
                [
                    np.concatenate([w[2], np.repeat(w[2][-1:], per - len(w[2]), axis=0)])
                    for w in wanted
                ]
            )
            goal_of = np.array([w[1] for w in wanted])
            q, ok = batch_ik.solve_pairs(
                [chains[w[0]] for w in wanted], self.goals, goal_of, padded, limits=self._limited
            )
            missed: list[tuple[int, int, _Contacts]] = []
            fixed: dict[int, list[np.ndarray]] = {}
            hits = self._free_among(
                [(w[3], q[n, : len(w[2])][ok[n, : len(w[2])]]) for n, w in enumerate(wanted)]
            )
            for (k, g, _starts, contact), found in zip(wanted, hits, strict=True):
                contact.starts.pop(g)
                if found is not None:
                    contact.free[g] = self._branch(chains[k], g, found)
                    fixed.setdefault(k, []).append(contact.free[g][0])
                else:
                    missed.append((k, g, contact))
            for k, g, contact in missed:  # the second round's starts
                if fixed.get(k):
                    contact.starts[g] = np.stack(fixed[k])

    def _branch(
        self,
        chain: FastChain,
        i: int,
        found: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str], int],
    ) -> tuple[np.ndarray, float, str, np.ndarray, float, float, float]:
        """Goal ``i`` at the contact-free solution ``found`` (:meth:`_free_among`): its
        configuration, collision margin, closest pair, torque ratios, manipulability,
        position and angle errors."""
        options, rot, pos, col, closest, k = found
        ratios = torque_ratios(chain, rot[k : k + 1], pos[k : k + 1], self.gravity)[0]
        r_tool, p_tool = chain.tool(rot[k : k + 1], pos[k : k + 1])
        jac = chain.jacobian(rot[k : k + 1], pos[k : k + 1], p_tool, linear=True)[0]
        manip = float(np.sqrt(max(np.linalg.det(jac @ jac.T), 0.0)))
        error = float(np.linalg.norm(p_tool[0] - self.goals.position[i]))
        angle = 0.0
        if self.goals.oriented[i]:
            angle = float(np.linalg.norm(rotation_error(self.goals.rotation[i : i + 1], r_tool)))
        return options[k], float(col[k]), closest[k], ratios, manip, error, angle

    def _reach_margin(self, i: int, error: float, angle: float) -> float:
        """``(tol - error) / tol``, the smaller with the angle's for an oriented goal."""
        tol, atol = self.goals.tolerance[i], self.goals.angle_tolerance[i]
        m = (tol - error) / tol
        if self.goals.oriented[i]:
            m = min(m, (atol - angle) / atol)
        return float(m)

    @staticmethod
    def _free_among(
        options: Sequence[tuple[_Contacts | None, np.ndarray]],
    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str], int] | None]:
        """For each ``(contacts, configurations)`` of ``options``, the contact-free
        configuration of that candidate with the largest margin among them (``None``:
        none is free), in one batch per collider."""
        out: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str], int] | None]
        out = [None] * len(options)
        by_collider: dict[int, list[int]] = {}
        for n, (contact, q) in enumerate(options):
            if contact is not None and len(q):
                by_collider.setdefault(id(contact.collider), []).append(n)
        for ns in by_collider.values():
            collider = options[ns[0]][0].collider  # type: ignore[union-attr]
            sizes = [len(options[n][1]) for n in ns]
            which = np.repeat([options[n][0].index for n in ns], sizes)  # type: ignore[union-attr]
            stacked = FastChain.stack(collider.chains, which)
            rot, pos = stacked.forward(np.concatenate([options[n][1] for n in ns]))
            col, closest = collider.margins(rot, pos, which)
            start = 0
            for n, size in zip(ns, sizes, strict=True):
                at = slice(start, start + size)
                k = int(np.argmax(col[at]))
                if col[at][k] >= 0:
                    out[n] = (options[n][1], rot[at], pos[at], col[at], closest[at], k)
                start += size
        return out

    def _static(self, candidate: Candidate, chain: FastChain, margins: dict[str, float]) -> None:
        cons = self.task.constraints
        if cons.max_dof is not None:
            margins["dof"] = (cons.max_dof - chain.dof) / max(cons.max_dof, 1)
        if cons.min_dof is not None:
            low = (chain.dof - cons.min_dof) / max(cons.min_dof, 1)
            margins["dof"] = min(margins.get("dof", math.inf), low)
        if cons.max_modules is not None:
            margins["modules"] = (cons.max_modules - len(candidate)) / cons.max_modules
        if cons.max_mass is not None:
            margins["mass"] = (cons.max_mass - chain.mass) / cons.max_mass
        used = Counter(candidate.modules)
        worst = 1.0
        for module, n in used.items():
            item = self.task.item(module)
            worst = min(worst, -1.0 if item is None else (item.count - n) / item.count)
        margins["inventory"] = worst

    def _terms(
        self, chain: FastChain
    ) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What the margins read of a chain's module sequence (its joints and limits):
        whether a prismatic joint moves the tool, which joints' limits count (bounded,
        on the tool's path; revolute ones spanning less than a turn), their lower and
        upper limits and half spans."""
        key = chain.layout_key
        hit = self._layouts.get(key)
        if hit is None:
            lo, hi = chain.limits[:, 0], chain.limits[:, 1]
            span = hi - lo
            bounded = np.isfinite(span) & (chain.prismatic_q | (span < 2.0 * np.pi))
            bounded &= chain.tool_path
            sliding = bool(np.any(chain.prismatic_q & chain.tool_path))
            hit = (sliding, bounded, lo[bounded], hi[bounded], 0.5 * span[bounded])
            if key is not None:
                self._layouts[key] = hit
        return hit

    def _limits(
        self, chain: FastChain, sol: Solutions, used: np.ndarray, margins: dict[str, float]
    ) -> None:
        _, bounded, lo, hi, half = self._terms(chain)
        limited = bool(bounded.any())
        missed = ~sol.reached
        free: Solutions | None = None
        q = used
        if limited and missed.any():
            free = batch_ik.solve(chain, _subset(self.goals, missed), seed=self.seed, limits=False)
            q = used.copy()
            for k, i in enumerate(np.nonzero(missed)[0].tolist()):
                if free.reached[k]:
                    q[i] = free.q[k]
                    tol = self.goals.tolerance[i]
                    m_free = (tol - free.error[k]) / tol
                    margins[f"reach[{i}]"] = float(m_free)  # reachable: the limits are why not
        if limited:
            at = q[:, bounded]
            dist = (np.minimum(at - lo, hi - at) / half).min(axis=1)
            for name, m in zip(self._names["limits"], dist.tolist(), strict=True):
                margins[name] = min(1.0, m)
        else:
            for name in self._names["limits"]:
                margins[name] = 1.0

    def _finish(
        self,
        candidate: Candidate,
        chain: FastChain,
        margins: dict[str, float],
        **fields: Any,
    ) -> Evaluation:
        w = self.task.objective
        manip = fields.get("manipulability") or ()
        torque = fields.get("torque") or ()
        raw = w.mass * chain.mass + w.modules * len(candidate) + w.dof * chain.dof
        if w.torque and torque:
            raw += w.torque * max(torque)
        if w.manipulability and manip:
            raw -= w.manipulability * min(manip)
        tightest = min(margins, key=lambda k: margins[k]) if margins else ""
        violation = sum(max(0.0, -m) for m in margins.values())
        feasible = all(m >= 0.0 for m in margins.values()) and all(
            q is not None for q in fields["q"]
        )
        objective = raw if feasible else raw + PENALTY * (1.0 + min(violation, 1e9))
        return Evaluation(
            candidate=candidate,
            feasible=feasible,
            objective=float(objective),
            margins=margins,
            tightest=tightest,
            mass=chain.mass,
            dof=chain.dof,
            raw_objective=float(raw),
            **fields,
        )


def _subset(goals: GoalSet, which: Any) -> GoalSet:
    idx = np.atleast_1d(np.arange(len(goals))[which])
    return GoalSet(
        goals.position[idx],
        goals.rotation[idx],
        goals.oriented[idx],
        goals.tolerance[idx],
        goals.angle_tolerance[idx],
    )


def evaluate(task: DesignTask, candidate: Candidate, *, seed: int = 0) -> Evaluation:
    """Evaluate one candidate for ``task`` (an :class:`Evaluator` made for it)."""
    return Evaluator(task, seed=seed)(candidate)


_WARM: list[bool] = []


def warm() -> float:
    """Compile, or load from numba's cache, every compiled kernel the evaluation runs
    (the IK's descent and seeds, the chain's composition, the collisions' broad phase
    and placement), by evaluating two arms of a small task with an obstacle, and return
    the seconds it took (0 after the first call in a process). A process that evaluates
    candidates calls it before its first timed batch; the first call after install
    compiles them (about 25 s), later processes load them (about 0.6 s)."""
    if _WARM:
        return 0.0
    import time

    from .task import parse_task

    start = time.perf_counter()
    task = parse_task(
        {
            "name": "warm",
            "inventory": [
                "fixed_base",
                {"module": "revolute", "count": 2},
                {"module": "link", "params": {"length": {"range": [0.1, 0.2]}}},
                "tool_flange",
            ],
            "goals": [[0.15, 0.05, 0.25], [0.0, 0.3, 0.1]],
            "obstacles": [{"shape": "sphere", "size": 0.05, "position": [0.1, 0.1, 0.2]}],
            "constraints": {"collisions": True, "torque_margin": 1.2},
        }
    )
    arms = [
        Candidate.of(
            ["fixed_base", "revolute", ("link", {"length": length}), "revolute", "tool_flange"]
        )
        for length in (0.1, 0.2)
    ]
    Evaluator(task).many(arms)
    _WARM.append(True)
    return time.perf_counter() - start


# ----------------------------------------------------------------------------- measurement
def benchmark_case(
    goals: int = 3, *, family: str = "generic", candidates: int = 200, seed: int = 0
) -> tuple[DesignTask, list[Candidate]]:
    """A task with ``goals`` goals and random arms for it, to measure evaluations per
    second. The goals are the tool positions of a mid-sized arm of the family at random
    configurations; the candidates vary its continuous parameters (records are fitted).

    ``family``: ``generic`` (7 modules: fixed_base, revolute joints about z, y, y, two
    links, tool_flange; heights and lengths continuous) or ``hebi`` (7 modules: hebi_base,
    X8-9 yaw, heavy bracket, X8-9 shoulder, X5 link (extension continuous, twist 0 or pi),
    X5-4 elbow, end effector).
    """
    from .task import parse_task

    rng = np.random.default_rng(seed)

    def generic(h: float, l1: float, l2: float) -> Candidate:
        return Candidate.of(
            [
                ("fixed_base", {"height": h}),
                ("revolute", {"axis": [0, 0, 1]}),
                ("revolute", {"axis": [0, 1, 0]}),
                ("link", {"length": l1}),
                ("revolute", {"axis": [0, 1, 0]}),
                ("link", {"length": l2}),
                "tool_flange",
            ]
        )

    def hebi(ext: float, twist: float) -> Candidate:
        return Candidate.of(
            [
                "hebi_base",
                "hebi_x8_9",
                ("hebi_x5_heavy_bracket", {"mount": "right_outside"}),
                "hebi_x8_9",
                ("hebi_x5_link", {"extension": ext, "twist": twist}),
                "hebi_x5_4",
                "hebi_end_effector",
            ]
        )

    if family == "hebi":
        inventory: list[Any] = [
            "hebi_base",
            {"module": "hebi_x8_9", "count": 2},
            "hebi_x5_4",
            {"module": "hebi_x5_heavy_bracket", "params": {"mount": "right_outside"}},
            {
                "module": "hebi_x5_link",
                "params": {
                    "extension": {"range": [0.1, 0.5]},
                    "twist": {"choice": [0.0, float(np.pi)]},
                },
            },
            "hebi_end_effector",
        ]
        reference = hebi(0.3, float(np.pi))
        arms = [
            hebi(float(rng.uniform(0.1, 0.5)), float(np.pi * rng.integers(2)))
            for _ in range(candidates)
        ]
    else:
        inventory = [
            {"module": "fixed_base", "params": {"height": {"range": [0.05, 0.3]}}},
            {
                "module": "revolute",
                "count": 3,
                "params": {"axis": {"choice": [[0, 0, 1], [0, 1, 0]]}},
            },
            {"module": "link", "count": 2, "params": {"length": {"range": [0.1, 0.5]}}},
            "tool_flange",
        ]
        reference = generic(0.15, 0.3, 0.3)
        arms = [
            generic(*(float(v) for v in rng.uniform([0.05, 0.1, 0.1], [0.3, 0.5, 0.5])))
            for _ in range(candidates)
        ]
    chain = FastChain.of(reference)
    points: list[list[float]] = []
    while len(points) < goals:
        q = rng.uniform(-np.pi, np.pi, chain.dof) * 0.6
        p = chain.fk(q)[:3, 3]
        if p[2] > 0.05 and np.hypot(p[0], p[1]) > 0.1:
            points.append([float(v) for v in p])
    task = parse_task(
        {"name": f"bench_{family}_{goals}", "inventory": inventory, "goals": points},
        "<benchmark>",
    )
    return task, arms


def measure_rate(
    task: DesignTask,
    candidates: list[Candidate],
    *,
    workers: int = 1,
    seed: int = 0,
    batch: int = 1,
) -> dict[str, float]:
    """Candidates evaluated per second (after one warm-up evaluation per worker, which
    builds the fits), on ``workers`` processes, one by one (``batch`` 1) or ``batch`` at
    a time through :meth:`Evaluator.many` (as a search's population).

    Returns:
        ``evaluations``, wall-clock ``seconds``, ``per_second`` (evaluations per wall-clock
        second), ``cpu_seconds`` (CPU time of the evaluating processes), ``per_cpu_second``
        (evaluations per CPU second: what one free core does, whatever else runs on the
        machine) and ``feasible`` (how many were).
    """
    import time

    evaluator = Evaluator(task, seed=seed)
    cpu = 0.0
    if workers <= 1:
        evaluator(candidates[0])
        start, start_cpu = time.perf_counter(), time.process_time()
        results = _in_batches(evaluator, candidates, batch)
        seconds = time.perf_counter() - start
        cpu = time.process_time() - start_cpu
    else:
        import multiprocessing as mp

        ctx = mp.get_context("spawn" if "fork" not in mp.get_all_start_methods() else "fork")
        chunks = [(candidates[i::workers], batch) for i in range(workers)]
        with ctx.Pool(
            workers, initializer=_init_worker, initargs=(evaluator, candidates[0])
        ) as pool:
            pool.map(_noop, range(workers))
            start = time.perf_counter()
            timed = pool.map(_run_chunk, chunks)
            seconds = time.perf_counter() - start
        results = [ev for part, _ in timed for ev in part]
        cpu = sum(t for _, t in timed)
    return {
        "evaluations": float(len(results)),
        "seconds": seconds,
        "per_second": len(results) / seconds,
        "cpu_seconds": cpu,
        "per_cpu_second": len(results) / cpu if cpu > 0 else math.inf,
        "feasible": float(sum(r.feasible for r in results)),
    }


def full_build_rate(candidates: Sequence[Candidate], *, limit: int = 20) -> dict[str, float]:
    """Candidates per CPU second through the full build's kinematics alone (every module
    expanded with xacro, no expansion cache; URDF; Pinocchio model; no IK, no checks):
    the baseline of :func:`measure_rate`, in the same run.

    Returns:
        ``models``, CPU ``seconds``, ``per_cpu_second``.
    """
    import time

    from ..assembly.urdf import compose
    from ..assembly.xacro.expansion import Expander
    from ..kinematics.model import Kinematics

    chosen = list(candidates[:limit])
    expander = Expander(use_cache=False)
    start = time.process_time()
    for i, c in enumerate(chosen):
        asm = c.assembly(f"baseline{i}")
        Kinematics(compose(asm.name, asm.instances, expander))
    cpu = time.process_time() - start
    return {"models": float(len(chosen)), "seconds": cpu, "per_cpu_second": len(chosen) / cpu}


_WORKERS: dict[str, Evaluator] = {}
"""The evaluator of a worker process of :func:`measure_rate`."""


def _init_worker(evaluator: Evaluator, warm: Candidate) -> None:
    _WORKERS["evaluator"] = evaluator
    evaluator(warm)


def _noop(_: int) -> None:
    return None


def _run_chunk(chunk: tuple[list[Candidate], int]) -> tuple[list[Evaluation], float]:
    import time

    start = time.process_time()
    out = _in_batches(_WORKERS["evaluator"], *chunk)
    return out, time.process_time() - start


def _in_batches(evaluator: Evaluator, candidates: list[Candidate], batch: int) -> list[Evaluation]:
    if batch <= 1:
        return [evaluator(c) for c in candidates]
    out: list[Evaluation] = []
    for i in range(0, len(candidates), batch):
        out += evaluator.many(candidates[i : i + batch])
    return out
