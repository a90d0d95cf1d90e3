"""``design.evaluate.warm`` loads every compiled kernel with the argument types the
search's own calls have, so no search compiles (or loads) one in a timed batch."""

from __future__ import annotations

from typing import Any

from modrobot.design import _chain_kernel, _collision_kernel, _ik_kernel
from modrobot.design.evaluate import warm
from modrobot.design.search import search
from modrobot.design.task import parse_task

KERNELS = [
    _ik_kernel.descend,
    _ik_kernel.tool_positions,
    _chain_kernel.compose,
    _collision_kernel.near,
    _collision_kernel.place,
]

TASK: dict[str, Any] = {
    "name": "warm_check",
    "inventory": [
        {"module": "fixed_base", "params": {"height": 0.1}},
        {"module": "revolute", "count": 3, "params": {"axis": {"choice": [[0, 0, 1], [0, 1, 0]]}}},
        {"module": "prismatic", "count": 1},
        {"module": "link", "count": 2, "params": {"length": {"range": [0.1, 0.3]}}},
        {"module": "tool_flange", "params": {"length": 0.05}},
    ],
    "goals": [
        [0.3, 0.1, 0.3],
        {"position": [0.2, -0.2, 0.25], "rpy": [0, 1.2, 0], "angle_tolerance": 0.2},
    ],
    "obstacles": [{"shape": "box", "size": [0.05, 0.05, 0.05], "position": [0.25, 0, 0.2]}],
    "constraints": {"max_dof": 4, "collisions": True, "torque_margin": 1.5},
    "objective": {"mass": 1.0, "modules": 0.05},
}


def test_warm_compiles_what_a_search_calls() -> None:
    """After ``warm()``, a search with prismatic joints, an oriented goal, an obstacle and
    torques (enumeration and heuristic) adds no signature to any kernel."""
    warm()
    before = [len(k.signatures) for k in KERNELS]
    assert all(n >= 1 for n in before)
    task = parse_task(TASK)
    search(task, method="beam", budget=40, seed=1)
    search(task, method="enumerate", budget=40, seed=1)
    assert [len(k.signatures) for k in KERNELS] == before
    assert warm() == 0.0  # once per process


def test_kernels_load_where_numba_cannot_write_its_cache() -> None:
    """A read-only install without a writable numba cache (numba then refuses
    ``cache=True`` at import): the kernels are compiled in the process instead, and the
    fast path still composes chains."""
    import subprocess
    import sys

    code = (
        "import numba.core.caching as c\n"
        "def deny(self):\n"
        "    raise PermissionError(13, 'Permission denied')\n"
        "c._CacheLocator.ensure_cache_path = deny\n"
        "from modrobot.design.candidate import Candidate\n"
        "from modrobot.design.fastkin import FastChain\n"
        "chain = FastChain.of(Candidate.of(['fixed_base', 'revolute', 'tool_flange']))\n"
        "print(chain.dof)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["1"]
