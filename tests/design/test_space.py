"""The design space: chains an inventory builds, counted, enumerated and pruned."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.assembly.resolve import resolve
from modrobot.design.candidate import Candidate, Part
from modrobot.design.fastkin import reach_bound
from modrobot.design.space import COARSE, Space, fits, grid_values
from modrobot.design.task import Choice, Range, parse_task
from modrobot.errors import ConnectorError, DesignError, ModrobotError
from modrobot.spec import ModuleItem

GENERIC: dict[str, Any] = {
    "name": "generic",
    "inventory": [
        {"module": "fixed_base", "params": {"height": 0.1}},
        {
            "module": "revolute",
            "count": 3,
            "params": {"axis": {"choice": [[0, 0, 1], [0, 1, 0], [0, -1, 0]]}},
        },
        {"module": "link", "count": 2, "params": {"length": {"range": [0.1, 0.3], "step": 0.1}}},
        {"module": "tool_flange"},
    ],
    "goals": [[0.3, 0.0, 0.3]],
}

HEBI: dict[str, Any] = {
    "name": "hebi",
    "inventory": [
        "hebi_base",
        {"module": "hebi_x5_9", "count": 3},
        {"module": "hebi_x5_link", "count": 2, "params": {"extension": {"choice": [0.2, 0.3]}}},
        {"module": "hebi_x5_light_bracket", "params": {"mount": {"choice": ["left", "right"]}}},
        "hebi_end_effector",
    ],
    "goals": [[0.3, 0.0, 0.2]],
}

SCARA: dict[str, Any] = {
    "name": "scara",
    "inventory": ["scara_base", {"module": "scara_joint", "count": 4}, "scara_ee"],
    "goals": [[0.3, 0.0, 0.4]],
}


def task_of(data: dict[str, Any], **changes: Any) -> Any:
    return parse_task({**data, **changes})


@pytest.mark.parametrize("data", [GENERIC, HEBI, SCARA], ids=["generic", "hebi", "scara"])
def test_size_counts_exactly_the_candidates_enumerated(data: dict[str, Any]) -> None:
    """size() is the number of candidates the enumeration yields (without reach pruning)."""
    space = Space(task_of(data))
    assert space.size() == sum(1 for _ in space.candidates(prune=False)) > 0


@pytest.mark.parametrize("data", [GENERIC, HEBI, SCARA], ids=["generic", "hebi", "scara"])
def test_candidates_are_distinct_valid_chains_within_the_inventory(data: dict[str, Any]) -> None:
    """No candidate twice (identical modules are a multiplicity); counts, dof and the
    ends of the chain as the inventory and the catalog allow; a sample builds."""
    task = task_of(data)
    space = Space(task)
    cands = list(space.candidates(prune=False))
    assert len({c.key() for c in cands}) == len(cands)
    counts = {i.module: i.count for i in task.inventory}
    for c in cands:
        assert c.parts[0].module in {s.module.name for s in space.bases}
        assert space.catalog.get(c.parts[-1].module).end_effectors
        for module, n in counts.items():
            assert sum(p.module == module for p in c.parts) <= n
    rng = np.random.default_rng(0)
    for k in rng.choice(len(cands), size=min(8, len(cands)), replace=False):
        asm = Assembly.from_modules([p.to_item() for p in cands[int(k)].parts], name="c")
        assert asm.dof == space.dof(cands[int(k)].parts)


def test_fits_is_the_assemblers_connector_check(catalog: Any) -> None:
    """For every pair of catalog modules, fits(parent, child) is true exactly when the
    assembler mounts child on parent without a connector error."""
    modules = list(catalog)
    bases = [m for m in modules if m.kind == "base"]
    others = [m for m in modules if m.kind != "base"]
    checked = 0
    for parent in modules:
        base = (
            parent if parent.kind == "base" else next((b for b in bases if fits(b, parent)), None)
        )
        if base is None or not parent.outputs:
            continue
        prefix = [ModuleItem(base.name)] + ([] if parent is base else [ModuleItem(parent.name)])
        for child in others:
            try:
                resolve([*prefix, ModuleItem(child.name)], catalog)
                mounted = True
            except ConnectorError:
                mounted = False
            except ModrobotError:  # no end effector at the end: mounted all the same
                mounted = True
            assert mounted == fits(parent, child), (parent.name, child.name)
            checked += 1
    assert checked > 1000


def test_hebi_actuators_never_mount_on_each_other() -> None:
    """HEBI X5 actuators alternate with links and brackets: their connectors say so."""
    space = Space(task_of(HEBI))
    for c in space.candidates(prune=False):
        mods = c.modules
        for a, b in itertools.pairwise(mods):
            assert not (a == b == "hebi_x5_9")


def test_axis_sign_pruned_only_where_provably_equivalent() -> None:
    """The -y axis of a revolute module is dropped (y is kept); a prismatic module's
    geometry lies along its axis, so both signs stay."""
    task = task_of(
        GENERIC,
        inventory=[
            *GENERIC["inventory"],
            {"module": "prismatic", "params": {"axis": {"choice": [[0, 0, 1], [0, 0, -1]]}}},
        ],
    )
    space = Space(task)
    axes = {
        s.module.name: [p.param_dict()["axis"] for p in s.parts]
        for s in space.slots
        if "axis" in s.item.params
    }
    assert axes["revolute"] == [(0.0, 0.0, 1.0), (0.0, 1.0, 0.0)]
    assert axes["prismatic"] == [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0)]


@pytest.mark.parametrize("seed", range(3))
def test_a_flipped_revolute_axis_reaches_the_same_poses(seed: int) -> None:
    """Why the sign is pruned: with axis -a, joint values -q give every link the pose
    axis a gives at q (limits symmetric)."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)

    def arm(sign: float) -> Any:
        return Assembly.from_modules(
            [
                "fixed_base",
                {"module": "revolute", "axis": [0, 1, 0]},
                {"module": "revolute", "axis": (sign * axis).tolist()},
                {"module": "link", "length": 0.2},
                "tool_flange",
            ],
            name="a",
        )

    q = rng.uniform(-3, 3, size=2)
    a, b = arm(1.0).kinematics(), arm(-1.0).kinematics()
    np.testing.assert_allclose(a.fk(q), b.fk(q * [1, -1]), atol=1e-12)


def test_reach_pruning_drops_exactly_the_chains_out_of_reach() -> None:
    """Every candidate pruned has a reach bound short of the farthest goal; every one kept
    is the same as without pruning."""
    task = task_of(GENERIC, goals=[[0.55, 0.0, 0.4]])
    space = Space(task)
    stats: dict[str, int] = {}
    kept = {c.key() for c in space.candidates(prune=True, stats=stats)}
    everything = list(space.candidates(prune=False))
    assert stats["pruned"] > 0 and 0 < len(kept) < len(everything)
    for c in everything:
        if c.key() not in kept:
            assert reach_bound(c.parts) < space.goal_distance
        else:
            assert reach_bound(c.parts) >= space.goal_distance


def test_a_goal_beyond_every_chain_prunes_everything() -> None:
    """A goal 5 m away: no chain of the inventory is enumerated."""
    space = Space(task_of(GENERIC, goals=[[5.0, 0.0, 0.0]]))
    stats: dict[str, int] = {}
    assert list(space.candidates(prune=True, stats=stats)) == []
    assert stats["pruned"] > 0


def test_constraints_bound_the_chains() -> None:
    """max_dof, min_dof and max_modules hold for every candidate."""
    task = task_of(GENERIC, constraints={"max_dof": 2, "min_dof": 2, "max_modules": 5})
    space = Space(task)
    cands = list(space.candidates(prune=False))
    assert cands and space.size() == len(cands)
    for c in cands:
        assert space.dof(c.parts) == 2 and len(c.parts) <= 5


def test_grids() -> None:
    """A stepped range runs from lo to hi (hi included); an unstepped one is COARSE
    points and the space is then not exact; a choice is its values; a value is itself."""
    assert grid_values(Range(0.1, 0.3, 0.1)) == (0.1, 0.2, 0.3)
    assert grid_values(Range(0.1, 0.35, 0.1)) == (0.1, 0.2, 0.3, 0.35)
    assert len(grid_values(Range(0.1, 0.3, None))) == COARSE
    assert grid_values(Choice((1, 2))) == (1, 2)
    assert grid_values(0.5) == (0.5,)
    free = task_of(
        GENERIC,
        inventory=[
            *GENERIC["inventory"][:2],
            {"module": "link", "params": {"length": {"range": [0.1, 0.3]}}},
            "tool_flange",
        ],
    )
    assert not Space(free).exact and Space(task_of(GENERIC)).exact


def test_too_many_variants_of_one_item_is_an_error() -> None:
    """An item whose parameter grid is huge is refused, naming it."""
    task = task_of(
        GENERIC,
        inventory=[
            "fixed_base",
            {
                "module": "link",
                "params": {
                    "length": {"range": [0.01, 2.0], "step": 0.001},
                    "radius": {"range": [0.01, 0.2], "step": 0.01},
                },
            },
            "tool_flange",
        ],
    )
    with pytest.raises(DesignError, match=r"inventory\[1\] \(link\).*variants"):
        Space(task)


def test_random_candidates_are_in_the_space() -> None:
    """Space.random draws candidates the enumeration also yields."""
    space = Space(task_of(HEBI))
    every = {c.key() for c in space.candidates(prune=False)}
    rng = np.random.default_rng(1)
    drawn = [space.random(rng) for _ in range(50)]
    assert all(c is not None and c.key() in every for c in drawn)
    assert len({c.key() for c in drawn if c is not None}) > 10


def test_extensions_respect_the_inventory() -> None:
    """A chain that used every revolute module cannot be extended by another."""
    space = Space(task_of(GENERIC))
    chain = [space.bases[0].parts[0], *(space.slots[0].parts[0] for _ in range(3))]
    assert all(s.module.name != "revolute" for s, _ in space.extensions(chain))
    assert isinstance(space.extensions(chain)[0][1], Part)


def test_neighbours_are_candidates_one_edit_away() -> None:
    """Every neighbour is a valid candidate of the space, differing from the design by
    one changed, removed, inserted or swapped part."""
    space = Space(task_of(GENERIC))
    every = {c.key() for c in space.candidates(prune=False)}
    cands = list(space.candidates(prune=False))
    for c in cands[::97]:
        ns = space.neighbours(c)
        assert ns and all(n.key() in every and n.key() != c.key() for n in ns)
        for n in ns:
            assert abs(len(n.parts) - len(c.parts)) <= 1
    assert all(space.valid(c.parts) for c in cands)
    assert not space.valid(cands[0].parts[1:])  # no base


def test_a_space_too_large_to_count_says_so() -> None:
    """Many kinds of module, many of each: size() gives up (None) instead of hanging, and
    the search goes heuristic."""
    from modrobot.design import search

    inventory = [
        {"module": "fixed_base", "params": {"height": 0.1}},
        {"module": "revolute", "count": 12},
        {"module": "bare_revolute", "count": 12},
        {"module": "link", "count": 12},
        {"module": "elbow", "count": 12},
        {"module": "adapter", "count": 12},
        "tool_flange",
    ]
    task = task_of(GENERIC, inventory=inventory, constraints={"collisions": False})
    assert Space(task).size() is None
    result = search(task, budget=30)
    assert result.method == "beam" and result.space_size is None and result.evaluations == 30


def test_without_joint_limits_a_prismatic_joint_reaches_past_its_travel() -> None:
    """A task with ``joint_limits: false`` and a goal beyond a prismatic joint's travel:
    the chain reaches it (sliding past its limit), so neither the space nor the search
    prunes it; with the limits it is pruned."""
    from modrobot.design.fastkin import FastChain
    from modrobot.design.search import search

    arm = Candidate.of(["fixed_base", "prismatic", "tool_flange"])
    goal = FastChain.of(arm).fk([0.6])[:3, 3].tolist()  # the travel is 0.25 m
    data = {"inventory": ["fixed_base", "prismatic", "tool_flange"], "goals": [goal]}
    free = parse_task({**data, "constraints": {"joint_limits": False}})
    assert list(Space(free).candidates()) == [arm]
    result = search(free)
    assert result.feasible and result.best[0].candidate == arm
    assert list(Space(parse_task(data)).candidates()) == []
