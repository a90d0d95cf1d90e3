"""The design search's IK: the compiled descent against its NumPy formulation."""

from __future__ import annotations

import numpy as np
import pytest

from modrobot.design import _ik_kernel, batch_ik
from modrobot.design.batch_ik import GoalSet, Projector, _Chains, rotation_error
from modrobot.design.fastkin import FastChain
from modrobot.modules.catalog import Catalog
from tests.design.chains import random_chain


# ------------------------------------------------------------------ the NumPy reference
def _errors(
    chain: FastChain, q: np.ndarray, goals: GoalSet, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Weighted error vectors (B, m), Jacobians (B, m, dof), position and angle errors."""
    rot, pos = chain.forward(q)
    r_tool, p_tool = chain.tool(rot, pos)
    jac = chain.jacobian(rot, pos, p_tool, linear=not goals.oriented.any())
    e_pos = goals.position[rows] - p_tool
    oriented = goals.oriented[rows]
    if goals.oriented.any():
        e_rot = rotation_error(goals.rotation[rows], r_tool)
        weight = np.where(oriented, batch_ik.ORIENTATION_WEIGHT, 0.0)[:, None]
        e = np.concatenate([e_pos, e_rot * weight], axis=1)
        jac = np.concatenate([jac[:, :3], jac[:, 3:] * weight[:, :, None]], axis=1)
        angle = np.where(oriented, np.linalg.norm(e_rot, axis=1), 0.0)
    else:
        e = e_pos
        angle = np.zeros(len(rows))
    return e, jac, np.linalg.norm(e_pos, axis=1), angle


def reference_descend(
    chain: FastChain,
    project: Projector,
    goals: GoalSet,
    rows: np.ndarray,
    start: np.ndarray,
    per: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The descent on the whole batch at once in NumPy (what the kernel replaced): every
    row one iteration at a time, the rows still running compacted as they stop."""
    MAX_ITERATIONS, WINDOW, SLOW = batch_ik.MAX_ITERATIONS, batch_ik.WINDOW, batch_ik.SLOW
    PATIENCE, PROGRESS, MAX_STEP = batch_ik.PATIENCE, batch_ik.PROGRESS, batch_ik.MAX_STEP
    q = project(start.copy())
    e, jac, err, ang = _errors(chain, q, goals, rows)
    n = len(rows)
    pair = np.arange(n) // per
    done = np.zeros(n // per, dtype=bool)
    # the working set: rows still descending (compacted when half of them have stopped)
    work = np.arange(n)
    w_chain, w_rows, w_pair = chain, rows, pair
    w_q, w_e, w_jac, w_err, w_ang = q, e, jac, err, ang
    cost = np.einsum("bi,bi->b", e, e)
    mark = cost.copy()  # each row's squared error at the start of the window
    mu = np.ones(n)
    stall = np.zeros(n, dtype=int)
    tol, atol = goals.tolerance[rows], goals.angle_tolerance[rows]
    active = np.ones(n, dtype=bool)
    eye = np.eye(e.shape[1])
    for it in range(MAX_ITERATIONS):
        if it and it % WINDOW == 0:  # too slow over the window: stopped (its best kept)
            stall = np.where(cost > (1.0 - SLOW) * mark, PATIENCE, stall)
            mark = cost.copy()
        done[w_pair[(w_err <= 0.1 * tol) & (w_ang <= 0.1 * atol)]] = True
        active &= ~done[w_pair] & (stall < PATIENCE)
        count = int(active.sum())
        if count == 0:
            break
        if count <= len(work) // 2:  # compact: write back, keep the active rows
            q[work], err[work], ang[work] = w_q, w_err, w_ang
            keep = np.nonzero(active)[0]
            work = work[keep]
            w_chain = chain.rows(work)
            w_rows, w_pair = rows[work], pair[work]
            w_q, w_e, w_jac = w_q[keep], w_e[keep], w_jac[keep]
            w_err, w_ang, cost, mu = w_err[keep], w_ang[keep], cost[keep], mu[keep]
            mark = mark[keep]
            stall, tol, atol = stall[keep], tol[keep], atol[keep]
            active = np.ones(len(work), dtype=bool)
        jt = np.swapaxes(w_jac, 1, 2)
        lam = mu * cost + 1e-9
        a = w_jac @ jt + lam[:, None, None] * eye
        step = (jt @ np.linalg.solve(a, w_e[:, :, None]))[..., 0]
        norm = np.max(np.abs(step), axis=1)
        scale = np.minimum(1.0, MAX_STEP / np.maximum(norm, 1e-300)) * active
        q_try = project(w_q + step * scale[:, None])
        e_t, jac_t, err_t, ang_t = _errors(w_chain, q_try, goals, w_rows)
        cost_t = np.einsum("bi,bi->b", e_t, e_t)
        better = (cost_t < cost) & active
        row = better[:, None]  # the better tries kept (selections: the same numbers)
        w_q, w_e = np.where(row, q_try, w_q), np.where(row, e_t, w_e)
        w_jac = np.where(row[:, :, None], jac_t, w_jac)
        w_err, w_ang = np.where(better, err_t, w_err), np.where(better, ang_t, w_ang)
        progress = better & (cost_t < cost * (1.0 - PROGRESS))
        cost = np.where(better, cost_t, cost)
        mu = np.where(better, np.maximum(mu * 0.3, 1e-4), np.where(active, mu * 8.0, mu))
        stall = np.where(progress, 0, stall + active)
    q[work], err[work], ang[work] = w_q, w_err, w_ang
    return q, err, ang


# ------------------------------------------------------------------ cases
CATALOG = Catalog.default()


def _variant(candidate: object, rng: np.random.Generator) -> object:
    """The same module sequence with other random parameter values (one topology)."""
    from modrobot.design.candidate import Candidate, Part
    from tests.design.chains import random_params

    parts = candidate.parts  # type: ignore[attr-defined]
    return Candidate(
        tuple(Part.of(p.module, random_params(CATALOG.get(p.module), rng)) for p in parts)
    )


Case = tuple[list[FastChain], np.ndarray, Projector, GoalSet, np.ndarray, np.ndarray, int]


def case(
    rng: np.random.Generator, family: str, *, chains: int, oriented: bool, limits: bool
) -> Case:
    """A batch of ``chains`` candidates of one topology at 3 goals, 3 random starts per
    pair: the chains, the chain of each row, the projector, the goals, the goal of each
    row, the starts and the rows per pair. Goals at the first chain's tool frame for
    random joint values, some moved outwards (misses), with orientation (some of them)
    or without."""
    first = random_chain(rng, family, CATALOG)
    models = [FastChain.of(first)] + [FastChain.of(_variant(first, rng)) for _ in range(chains - 1)]
    project = Projector(models[0], limits)
    n_goals, per = 3, 3
    poses = [models[0].fk(q) for q in project.sample(rng, n_goals)]
    position = np.array(
        [p[:3, 3] * (1.0 + 0.3 * rng.random() * (rng.random() < 0.4)) for p in poses]
    )
    goals = GoalSet(
        position=position,
        rotation=np.array([p[:3, :3] for p in poses]),
        oriented=(rng.random(n_goals) < 0.7) & oriented,
        tolerance=np.full(n_goals, 1e-3),
        angle_tolerance=np.full(n_goals, 0.02),
    )
    index = np.repeat(np.arange(chains), n_goals * per)
    rows = np.tile(np.repeat(np.arange(n_goals), per), chains)
    start = project.sample(rng, len(rows))
    return models, index, project, goals, rows, start, per


def kernel(c: Case) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compiled descent on a case."""
    models, index, *rest = c
    return batch_ik._descend(_Chains.of(models, index), *rest)  # type: ignore[arg-type]


def reference(c: Case) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The NumPy descent on a case."""
    models, index, *rest = c
    return reference_descend(FastChain.stack(models, index), *rest)  # type: ignore[arg-type]


# ------------------------------------------------------------------ tests


def test_the_kernel_matches_the_numpy_descent() -> None:
    """The compiled descent gives the NumPy formulation's results on random batches
    (generic and HEBI chains: revolute, prismatic and continuous joints, off-path gripper
    joints; one to three stacked candidates; goals with and without orientation, some out
    of reach; limits on and off).

    Tolerances: the two differ by rounding (another order of summation, a Cholesky solve
    for LAPACK's LU), which the damped solve amplifies by its condition number, up to
    ``|J|^2 / lambda`` ~ 1e9 near a goal (``lambda`` down to 1e-9), in the joint directions
    that barely move the tool: a row can end 1e-9 to 1e-7 rad apart with errors equal to
    1e-8 m, and a comparison of two costs decided by rounding can send a row along another
    path. So: nearly every row at the same configuration to 1e-9, every row but a few
    within 1e-6 and with errors equal to 1e-8, and the same reached flags per row but a
    few."""
    rng = np.random.default_rng(0)
    rows = close = near = same_err = same_flag = 0
    kinds = set()
    for i in range(48):
        family = ("generic", "hebi")[i % 2]
        models, _, project, goals, goal_of, _, _ = c = case(
            rng, family, chains=1 + i % 3, oriented=i % 4 < 2, limits=i % 5 != 0
        )
        kinds.update(("prismatic",) if models[0]._prismatic.any() else ())
        kinds.update(("wrapped",) if len(project.arrays()[0]) else ())
        kinds.update(("oriented",) if goals.oriented.any() else ())
        q, err, ang = kernel(c)
        q_ref, err_ref, ang_ref = reference(c)
        apart = np.max(np.abs(q - q_ref), axis=1, initial=0.0)
        rows += len(q)
        close += int((apart <= 1e-9).sum())
        near += int((apart <= 1e-6).sum())
        same_err += int(((np.abs(err - err_ref) <= 1e-8) & (np.abs(ang - ang_ref) <= 1e-8)).sum())
        tol, atol = goals.tolerance[goal_of], goals.angle_tolerance[goal_of]
        flag, flag_ref = (err <= tol) & (ang <= atol), (err_ref <= tol) & (ang_ref <= atol)
        same_flag += int((flag == flag_ref).sum())
    assert kinds == {"prismatic", "wrapped", "oriented"}
    assert close >= 0.95 * rows, (close, rows)
    assert min(near, same_err, same_flag) >= 0.99 * rows, (near, same_err, same_flag, rows)


def test_rotation_errors_match_including_half_turns() -> None:
    """The kernel's rotation error is :func:`~modrobot.design.batch_ik.rotation_error`
    to 1e-12 rad: random rotations, the identity, half turns (the axis from ``R + I``)
    and rotations within 1e-7 rad of a half turn."""
    rng = np.random.default_rng(1)

    def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
        k = axis / np.linalg.norm(axis)
        skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        return np.eye(3) + np.sin(angle) * skew + (1 - np.cos(angle)) * skew @ skew

    targets, rots = [], []
    for angle in [*rng.uniform(0, np.pi, 20), 0.0, np.pi, np.pi, np.pi - 1e-7, np.pi - 1e-9]:
        rot = rotation(rng.normal(size=3), float(rng.uniform(0, 2 * np.pi)))
        targets.append(rotation(rng.normal(size=3), angle) @ rot)
        rots.append(rot)
    targets.append(rotation(np.array([0.0, 0.0, 1.0]), np.pi))  # an exact half turn
    rots.append(np.eye(3))
    want = rotation_error(np.array(targets), np.array(rots))
    out, scratch = np.empty(3), np.empty((3, 3))
    for target, rot, w in zip(targets, rots, want, strict=True):
        norm = _ik_kernel._rotation_error(target, rot, out, scratch)
        assert np.allclose(out, w, rtol=0, atol=1e-12) or np.allclose(-out, w, atol=1e-6)
        assert norm == pytest.approx(np.linalg.norm(w), abs=1e-12)


def test_a_pair_does_not_depend_on_the_rest_of_the_batch() -> None:
    """Each (candidate, goal) pair's rows end where they end when that pair is alone
    (bit for bit): the kernel runs pairs one after the other."""
    rng = np.random.default_rng(2)
    models, index, project, goals, goal_of, start, per = case(
        rng, "generic", chains=3, oriented=True, limits=True
    )
    chains = _Chains.of(models, index)
    q, err, ang = batch_ik._descend(chains, project, goals, goal_of, start, per)
    for p in range(len(goal_of) // per):
        rows = np.arange(p * per, (p + 1) * per)
        q1, e1, a1 = batch_ik._descend(
            chains.rows(rows), project, goals, goal_of[rows], start[rows], per
        )
        assert np.array_equal(q1, q[rows]) and np.array_equal(e1, err[rows])
        assert np.array_equal(a1, ang[rows])


def test_warm_compiles_the_signature_of_real_calls() -> None:
    """After :func:`~modrobot.design.evaluate.warm`, calls on one and several chains,
    with and without orientation and limits, through every entry point, compile nothing
    more."""
    from modrobot.design.evaluate import warm

    warm()
    before = len(_ik_kernel.descend.signatures)
    rng = np.random.default_rng(3)
    for stacked, oriented, limits in ((1, True, False), (2, False, True)):
        c = case(rng, "hebi", chains=stacked, oriented=oriented, limits=limits)
        kernel(c)
        goals = c[3]
        batch_ik.solve_many(c[0], goals, limits=limits)
        batch_ik.solve_pairs(c[0][:1], goals, np.zeros(1, dtype=int), c[5][:2][None])
    assert len(_ik_kernel.descend.signatures) == before == 1
    assert len(_ik_kernel.tool_positions.signatures) == 1


def test_tool_positions_match_the_forward_kinematics() -> None:
    """The kernel's tool positions (the seeds' sampling) are :meth:`FastChain.forward`
    and :meth:`FastChain.tool`'s to 1e-12 m, on one and on several stacked chains."""
    rng = np.random.default_rng(4)
    for i in range(12):
        models, index, project, *_ = case(
            rng, ("generic", "hebi")[i % 2], chains=1 + i % 3, oriented=False, limits=True
        )
        q = project.sample(rng, len(index))
        got = _ik_kernel.tool_positions(*_Chains.of(models, index).arguments(), q)
        stacked = FastChain.stack(models, index)
        rot, pos = stacked.forward(q)
        assert np.allclose(got, stacked.tool(rot, pos)[1], rtol=0, atol=1e-12)
