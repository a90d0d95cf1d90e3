"""Each constraint rejects a design that violates it, and accepts the same design once
the violation is removed: collisions (obstacles and self), gravity torques, joint limits,
mass, DoF and module counts."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from modrobot.design.candidate import Candidate, Part
from modrobot.design.constraints import Collider, torque_ratios
from modrobot.design.evaluate import Evaluator
from modrobot.design.fastkin import GRAVITY, FastChain
from modrobot.design.task import parse_task

ARM = Candidate.of(
    [
        "fixed_base",
        ("revolute", {"axis": [0, 0, 1]}),
        ("revolute", {"axis": [0, 1, 0]}),
        ("link", {"length": 0.3}),
        ("revolute", {"axis": [0, 1, 0]}),
        ("link", {"length": 0.25}),
        "tool_flange",
    ]
)
INVENTORY = [
    "fixed_base",
    {"module": "revolute", "count": 3},
    {"module": "link", "count": 2},
    "tool_flange",
]
GOAL = [0.35, 0.1, 0.35]


def _task(**extra: Any) -> Any:
    data = {"inventory": INVENTORY, "goals": [GOAL], **extra}
    return parse_task(data)


def test_the_arm_reaches_the_goal_feasibly() -> None:
    """The reference design reaches the goal with every margin satisfied."""
    ev = Evaluator(_task())(ARM)
    assert ev.feasible, ev.margins
    assert ev.errors[0] < 1e-3 and ev.q[0] is not None
    full = ARM.assembly("check").kinematics()
    assert np.linalg.norm(full.fk(ev.q[0])[:3, 3] - GOAL) < 1e-3
    assert {"reach[0]", "limits[0]", "collision[0]", "torque[0]", "inventory"} <= set(ev.margins)


def test_a_goal_inside_an_obstacle_is_rejected() -> None:
    """A sphere around the goal makes the design infeasible on collision[0]; without the
    sphere, or with collisions not checked, the same design is feasible."""
    sphere = {"shape": "sphere", "size": 0.05, "position": GOAL}
    blocked = Evaluator(_task(obstacles=[sphere]))(ARM)
    assert not blocked.feasible
    assert blocked.tightest == "collision[0]" and blocked.margins["collision[0]"] < 0
    assert "obstacles[0]" in blocked.closest[0]
    far = {**sphere, "position": [-0.5, -0.5, 0.2]}
    assert Evaluator(_task(obstacles=[far]))(ARM).feasible
    unchecked = Evaluator(_task(obstacles=[sphere], constraints={"collisions": False}))(ARM)
    assert unchecked.feasible and "collision[0]" not in unchecked.margins


def test_obstacles_are_placed_in_the_world_with_the_base_pose() -> None:
    """An obstacle and a goal given in the world meet the robot where its base is."""
    base = {"position": [1.0, 2.0, 0.0], "rpy": [0, 0, 0.5]}
    rot = np.array([[np.cos(0.5), -np.sin(0.5), 0], [np.sin(0.5), np.cos(0.5), 0], [0, 0, 1]])
    world_goal = (rot @ GOAL + [1.0, 2.0, 0.0]).tolist()
    sphere = {"shape": "sphere", "size": 0.05, "position": world_goal}
    task = parse_task({"inventory": INVENTORY, "goals": [world_goal], "base": base})
    assert Evaluator(task)(ARM).feasible
    task = parse_task(
        {"inventory": INVENTORY, "goals": [world_goal], "base": base, "obstacles": [sphere]}
    )
    assert Evaluator(task)(ARM).tightest == "collision[0]"


def test_self_collision_is_seen_and_adjacent_bodies_are_not_checked() -> None:
    """Folding the upper link down into the pedestal is a collision; the arm stretched
    out is not (its consecutive modules touch at their flanges by design)."""
    chain = FastChain.of(ARM)
    collider = Collider(chain, ())
    q = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    rot, pos = chain.forward(q)
    margins, closest = collider.margins(rot, pos)
    assert margins[0] > 0
    assert margins[1] < 0 and "base" in closest[1]


def test_gravity_torque_beyond_the_effort_is_rejected() -> None:
    """A heavy outstretched link needs more shoulder torque than the actuator's effort
    limit: torque[0] < 0. The same design passes a margin it meets, and a light link
    passes the first margin."""
    heavy = Candidate.of(
        [
            "fixed_base",
            ("revolute", {"axis": [0, 1, 0]}),
            ("link", {"length": 0.8, "density": 30.0}),
            "tool_flange",
        ]
    )
    goal = FastChain.of(heavy).fk([np.pi / 2])[:3, 3].tolist()  # the link horizontal
    inventory = ["fixed_base", "revolute", "link", "tool_flange"]
    task = parse_task(
        {"inventory": inventory, "goals": [goal], "constraints": {"torque_margin": 1.0}}
    )
    ev = Evaluator(task)(heavy)
    assert ev.errors[0] < 1e-3
    assert not ev.feasible and ev.tightest == "torque[0]"
    ratio = ev.torque[0]
    assert ratio > 1.0
    relaxed = parse_task(
        {"inventory": inventory, "goals": [goal], "constraints": {"torque_margin": 0.9 / ratio}}
    )
    assert Evaluator(relaxed)(heavy).feasible
    light = Candidate.of(
        [*heavy.parts[:2], ("link", {"length": 0.8, "density": 1.0}), "tool_flange"]
    )
    assert Evaluator(task)(light).feasible


def test_torque_ratios_are_pinocchio_gravity_over_effort() -> None:
    """torque_ratios is |computeGeneralizedGravity| / effort on the full build."""
    import pinocchio as pin

    chain = FastChain.of(ARM)
    kin = ARM.assembly("check").kinematics()
    q = np.array([0.3, -0.7, 1.1])
    rot, pos = chain.forward(q[None])
    tau = pin.computeGeneralizedGravity(kin.model, kin.data, kin.to_pinocchio(q))
    effort = np.array([j.limits.effort for j in ARM.assembly("check").joints])
    assert np.allclose(torque_ratios(chain, rot, pos, GRAVITY)[0], np.abs(tau) / effort, atol=1e-9)


PRISMATIC = Candidate.of(["fixed_base", "prismatic", "tool_flange"])
RAIL = ["fixed_base", "prismatic", "tool_flange"]


def _rail_tip(q: float) -> list[float]:
    return FastChain.of(PRISMATIC).fk([q])[:3, 3].tolist()


def test_a_goal_reachable_only_outside_the_limits_is_rejected() -> None:
    """A goal past the end of the rail's travel (0..0.25 m) is reachable only outside the
    limits: limits[0] is the tightest constraint. Inside the travel, or with the limits
    not enforced, the same design is feasible."""
    beyond = parse_task({"inventory": RAIL, "goals": [_rail_tip(0.35)]})
    ev = Evaluator(beyond)(PRISMATIC)
    assert not ev.feasible
    assert ev.tightest == "limits[0]" and ev.margins["limits[0]"] < 0
    assert ev.margins["reach[0]"] >= 0 and ev.q[0] is None
    assert ev.errors[0] == pytest.approx(0.1, abs=1e-6)
    inside = parse_task({"inventory": RAIL, "goals": [_rail_tip(0.2)]})
    ok = Evaluator(inside)(PRISMATIC)
    assert ok.feasible and ok.q[0] == pytest.approx([0.2], abs=1e-4)
    assert 0 <= ok.margins["limits[0]"] <= 1
    free = parse_task(
        {"inventory": RAIL, "goals": [_rail_tip(0.35)], "constraints": {"joint_limits": False}}
    )
    ev = Evaluator(free)(PRISMATIC)
    assert ev.feasible and ev.q[0] == pytest.approx([0.35], abs=1e-4)


def test_a_goal_out_of_reach_is_rejected_from_the_bound() -> None:
    """A goal beyond the reach bound is rejected on reach[0] without IK (the error is
    the distance beyond the bound)."""
    far = parse_task({"inventory": INVENTORY, "goals": [[3.0, 0.0, 0.3]]})
    ev = Evaluator(far)(ARM)
    assert not ev.feasible and ev.tightest == "reach[0]"
    assert ev.q == (None,) and ev.errors[0] > 1.5


@pytest.mark.parametrize(
    ("constraints", "name"),
    [
        ({"max_mass": 1.0}, "mass"),
        ({"max_dof": 2}, "dof"),
        ({"min_dof": 4}, "dof"),
        ({"max_modules": 5}, "modules"),
    ],
)
def test_static_constraints_reject_and_accept(constraints: dict, name: str) -> None:
    """Mass, DoF and module-count bounds reject the arm when it exceeds them and accept it
    when they are loosened."""
    ev = Evaluator(_task(constraints=constraints))(ARM)
    assert not ev.feasible and ev.margins[name] < 0 and ev.tightest == name
    loose = {k: (v * 10 if k.startswith("max") else 1) for k, v in constraints.items()}
    assert Evaluator(_task(constraints=loose))(ARM).feasible


def test_using_more_modules_than_owned_is_rejected() -> None:
    """The inventory's counts bound what a design may use."""
    few = parse_task(
        {
            "inventory": [
                "fixed_base",
                {"module": "revolute", "count": 2},
                {"module": "link", "count": 2},
                "tool_flange",
            ],
            "goals": [GOAL],
        }
    )
    ev = Evaluator(few)(ARM)
    assert not ev.feasible and ev.tightest == "inventory"


def test_a_colliding_ik_branch_gives_way_to_a_free_one() -> None:
    """When the best IK solution touches an obstacle and another seed reaches the goal
    clear of it, the design is judged on the free one."""
    from modrobot.design.batch_ik import Solutions

    task = _task(obstacles=[{"shape": "box", "size": [0.1, 0.1, 0.1], "position": [0, 0, 1.2]}])
    evaluator = Evaluator(task)
    chain = evaluator.chain(ARM)
    good = evaluator(ARM)
    assert good.feasible
    # the free solution, and a fake "best" one folded into the pedestal at the same goal
    folded = np.array([0.0, 3.0, 0.0])
    sol = Solutions(
        folded[None],
        np.array([0.0]),
        np.array([0.0]),
        np.array([True]),
        good.q[0][None, None],
        np.array([[True]]),
    )
    rot, pos = chain.forward(sol.q)
    ratios = torque_ratios(chain, rot, pos, evaluator.gravity)
    ev = evaluator._at_goals(ARM, chain, {}, sol, (rot, pos, ratios, np.ones(1)))
    assert ev.margins["collision[0]"] >= 0 and np.allclose(ev.q[0], good.q[0])
    alone = Solutions(folded[None], np.array([0.0]), np.array([0.0]), np.array([True]))
    ev = evaluator._at_goals(ARM, chain, {}, alone, (rot, pos, ratios, np.ones(1)))
    assert ev.margins["collision[0]"] < 0


@pytest.mark.parametrize(
    "spec", ["arm_6dof.yaml", "hebi/a2085_06.yaml", "hebi/a2240_06.yaml", "hebi/t_series_7dof.yaml"]
)
def test_real_arms_are_free_of_contact_at_home_and_stretched(spec: str) -> None:
    """Real arms (the examples: HEBI's kits among them) are free of contact at home and
    with each joint turned a little: their shapes touching by design are not collisions."""
    from modrobot import Assembly
    from modrobot.design.candidate import Part
    from tests.conftest import EXAMPLES

    asm = Assembly.from_yaml(EXAMPLES / spec)
    cand = Candidate(tuple(Part.of(i.module.name, dict(i.item.params)) for i in asm.instances))
    chain = FastChain.of(cand)
    collider = Collider(chain, ())
    qs = [np.zeros(chain.dof)]
    for j in range(chain.dof):
        for v in (-0.3, 0.3):
            q = np.zeros(chain.dof)
            q[j] = v
            qs.append(q)
    rot, pos = chain.forward(np.array(qs))
    margins, closest = collider.margins(rot, pos)
    assert margins[0] >= 0 and (margins >= 0).mean() > 0.9, closest


def test_a_goal_behind_a_board_is_reached_over_it() -> None:
    """Two top-down picks behind a shelf board: the IK's first branches pass through the
    board, and the evaluation looks for one over it (from other starts), which exists."""
    import math

    wrist = Candidate.of(
        [
            ("fixed_base", {"height": 0.2}),
            ("revolute", {"axis": [0, 0, 1]}),
            ("revolute", {"axis": [0, 1, 0]}),
            ("link", {"length": 0.25}),
            ("revolute", {"axis": [0, 1, 0]}),
            ("link", {"length": 0.25}),
            ("revolute", {"axis": [0, 1, 0]}),
            ("tool_flange", {"length": 0.05}),
        ]
    )
    goals = [
        {"position": [0.35, y, 0.15], "rpy": [math.pi, 0, math.atan2(y, 0.35)], "tolerance": 0.002}
        for y in (0.1, -0.1)
    ]
    board = {"shape": "box", "size": [0.1, 0.5, 0.02], "position": [0.2, 0, 0.3]}
    inventory = [
        "fixed_base",
        {"module": "revolute", "count": 4},
        {"module": "link", "count": 2},
        "tool_flange",
    ]
    task = parse_task({"inventory": inventory, "goals": goals, "obstacles": [board]})
    ev = Evaluator(task)(wrist)
    assert ev.feasible, ev.margins
    full = wrist.assembly("check").kinematics()
    for q, g in zip(ev.q, goals, strict=True):
        assert np.linalg.norm(full.fk(q)[:3, 3] - g["position"]) < 0.002
    chain = FastChain.of(wrist)
    rot, pos = chain.forward(np.array(ev.q))
    assert (Collider(chain, task.obstacles).margins(rot, pos)[0] >= 0).all()


def test_a_group_collider_checks_each_row_as_its_candidates_own() -> None:
    """Candidates of one module sequence in one collider, rows of several candidates and
    configurations mixed (contacts among them): each row's margin and closest pair are
    those of the candidate's own collider at that configuration alone."""
    from modrobot.design.constraints import PlacedObstacles

    obstacles = PlacedObstacles.of(
        parse_task(
            {
                **{"inventory": INVENTORY, "goals": [GOAL]},
                "obstacles": [{"shape": "box", "size": [0.1, 0.1, 0.1], "position": [0.3, 0, 0.4]}],
            }
        ).obstacles,
        np.eye(4),
    )
    chains = [
        FastChain.of(
            Candidate.of(
                [
                    "fixed_base",
                    ("revolute", {"axis": [0, 0, 1]}),
                    ("revolute", {"axis": [0, 1, 0]}),
                    ("link", {"length": a}),
                    ("revolute", {"axis": [0, 1, 0]}),
                    ("link", {"length": b}),
                    "tool_flange",
                ]
            )
        )
        for a, b in ((0.3, 0.25), (0.2, 0.4), (0.35, 0.1))
    ]
    rng = np.random.default_rng(0)
    q = rng.uniform(-3.0, 3.0, (24, 3))
    which = rng.integers(0, len(chains), 24)
    group = Collider.group(chains, obstacles)
    rot, pos = FastChain.stack(chains, which).forward(q)
    margins, closest = group.margins(rot, pos, which)
    assert (margins < 0).any() and (margins > 0).any()
    for r in range(len(q)):
        chain = chains[which[r]]
        one_rot, one_pos = chain.forward(q[r : r + 1])
        alone, named = Collider(chain, obstacles).margins(one_rot, one_pos)
        assert margins[r] == alone[0] and closest[r] == named[0]


def test_pairs_left_out_by_their_bounds_change_no_margin(monkeypatch: pytest.MonkeyPatch) -> None:
    """Coal skips a pair whose lower bound exceeds the smallest distance found so far:
    the margins and closest pairs are those found with every near pair computed, at
    random configurations (contacts with the links and an obstacle among them)."""
    from modrobot.design import constraints

    task = _task(obstacles=[{"shape": "box", "size": [0.1, 0.1, 0.1], "position": [0.3, 0, 0.4]}])
    chain = FastChain.of(ARM)
    collider = Collider(chain, task.obstacles)
    rng = np.random.default_rng(3)
    rot, pos = chain.forward(rng.uniform(-3.0, 3.0, (300, 3)))
    calls = [0]
    distance = constraints._distance

    def counted(*args: Any) -> float:
        calls[0] += 1
        return distance(*args)

    monkeypatch.setattr(constraints, "_distance", counted)
    pruned, named = collider.margins(rot, pos)
    fewer = calls[0]
    monkeypatch.setattr(constraints, "PRUNE", np.inf)  # no pair left out
    calls[0] = 0
    every, every_named = collider.margins(rot, pos)
    assert fewer < calls[0]
    assert (every < 0).any() and (every > 0).any() and any("obstacles" in n for n in named)
    assert np.array_equal(pruned, every) and named == every_named


def _numpy_broad_phase(
    collider: Collider, centre: np.ndarray, half: np.ndarray, which: np.ndarray
) -> tuple[np.ndarray, ...]:
    """The broad phase in NumPy (bounding spheres, then capsules), as the reference."""
    from modrobot.design.capsules import SLACK, segment_distance
    from modrobot.design.constraints import CLEARANCE

    i, j = collider.pairs[:, 0], collider.pairs[:, 1]
    radius = collider.radius[which]
    gap = np.linalg.norm(centre[:, i] - centre[:, j], axis=2) - (radius[:, i] + radius[:, j])
    bs, ks = np.nonzero((gap < CLEARANCE) & collider.active[which])
    a, c = i[ks], j[ks]
    cap = collider.capsule_radius[which[bs]]
    axes = segment_distance(centre[bs, a], half[bs, a], centre[bs, c], half[bs, c])
    bound = axes - cap[np.arange(len(bs)), a] - cap[np.arange(len(bs)), c]
    keep = bound < CLEARANCE + SLACK
    obs = collider.obstacles
    gap_o = np.linalg.norm(centre[:, :, None, :] - obs.centres[None, None], axis=3)
    gap_o -= collider.radius[which][:, :, None] + obs.radii[None, None, :]
    bo, ao, oo = np.nonzero(gap_o < CLEARANCE)
    axes_o = segment_distance(centre[bo, ao], half[bo, ao], obs.centres[oo], obs.halves[oo])
    bound_o = axes_o - collider.capsule_radius[which[bo], ao] - obs.capsule_radii[oo]
    keep_o = bound_o < CLEARANCE + SLACK
    low = np.where(axes[keep] > 1e-9, bound[keep], -np.inf)
    low_o = np.where(axes_o[keep_o] > 1e-9, bound_o[keep_o], -np.inf)
    return (
        np.concatenate([bs[keep], bo[keep_o]]),
        np.concatenate([a[keep], ao[keep_o]]),
        np.concatenate([c[keep], oo[keep_o]]),
        np.concatenate([low, low_o]),
        np.array(keep.sum()),
    )


def test_the_compiled_broad_phase_leaves_numpys_pairs_with_its_bounds() -> None:
    """The compiled broad phase leaves coal the pairs the NumPy one leaves, in its order
    (configuration, then pair; the shapes' pairs before the obstacles), with its lower
    bounds to rounding (1e-12), over three candidates at random configurations with an
    obstacle (contacts, shapes touching and apart among them)."""
    from modrobot.design.constraints import CLEARANCE, PlacedObstacles

    task = _task(obstacles=[{"shape": "box", "size": [0.1, 0.1, 0.1], "position": [0.3, 0, 0.4]}])
    chains = [
        FastChain.of(
            Candidate(
                (
                    *ARM.parts[:3],
                    Part.of("link", {"length": a}),
                    *ARM.parts[4:],
                )
            )
        )
        for a in (0.3, 0.2, 0.35)
    ]
    group = Collider.group(chains, PlacedObstacles.of(task.obstacles, np.eye(4)))
    rng = np.random.default_rng(5)
    which = rng.integers(0, len(chains), 400)
    rot, pos = FastChain.stack(chains, which).forward(rng.uniform(-3.0, 3.0, (400, 3)))
    centre, half, _ = group._placed(rot, pos, which)
    obs = group.obstacles
    rows, _, first, second, low, n_pairs = group._near(centre, half, which, CLEARANCE, obs)
    want_rows, want_first, want_second, want_low, want_pairs = _numpy_broad_phase(
        group, centre, half, which
    )
    assert n_pairs == int(want_pairs) > 0 and len(rows) > n_pairs
    assert np.array_equal(rows, want_rows) and np.array_equal(first, want_first)
    assert np.array_equal(second, want_second)
    assert np.array_equal(np.isinf(low), np.isinf(want_low)) and np.isinf(low).any()
    finite = np.isfinite(low)
    assert np.abs(low[finite] - want_low[finite]).max() <= 1e-12


def test_shapes_placed_by_the_compiled_loop_are_numpys_to_rounding() -> None:
    """Shape centres, capsule half segments and rotations at body poses (three
    candidates of one module sequence, rows mixed) are NumPy's batched products to 1e-12
    (the order of the sums may differ)."""
    chains = [
        FastChain.of(Candidate((*ARM.parts[:3], Part.of("link", {"length": a}), *ARM.parts[4:])))
        for a in (0.3, 0.2, 0.35)
    ]
    group = Collider.group(chains, Collider(chains[0], []).obstacles)
    rng = np.random.default_rng(9)
    which = rng.integers(0, len(chains), 50)
    rot, pos = FastChain.stack(chains, which).forward(rng.uniform(-3.0, 3.0, (50, 3)))
    centre, half, r_shape = group._placed(rot, pos, which)
    r_body = rot[:, group.body]
    want_centre = pos[:, group.body] + (r_body @ group.pos_local[which][..., None])[..., 0]
    want_half = (r_body @ group.half_local[which][..., None])[..., 0]
    assert np.abs(centre - want_centre).max() <= 1e-12
    assert np.abs(half - want_half).max() <= 1e-12
    assert np.abs(r_shape - r_body @ group.rot_local[which]).max() <= 1e-12
