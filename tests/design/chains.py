"""Random valid chains of catalog modules, for the fast path's tests."""

from __future__ import annotations

import numpy as np

from modrobot.design.candidate import Candidate, Part
from modrobot.modules.catalog import Catalog
from modrobot.modules.module_info import ModuleInfo

SKIP = ("color", "rgba")
"""Parameters left at their defaults (appearance)."""


def random_params(module: ModuleInfo, rng: np.random.Generator) -> dict[str, object]:
    """Random values of a module's number and choice parameters, within their ranges."""
    out: dict[str, object] = {}
    for p in module.parameters:
        if p.type in SKIP or p.name in SKIP or rng.random() < 0.3:
            continue
        if p.type == "float" and p.range is not None:
            lo, hi = p.range
            if p.name.startswith(("mass", "ixx", "iyy", "izz", "ixy", "ixz", "iyz")):
                continue  # inertia overrides must stay physical: keep the module's own
            hi = min(hi, lo + 1.0) if p.unit == "m" else hi
            out[p.name] = float(rng.uniform(lo, hi))
        elif p.type == "choice" and p.choices:
            out[p.name] = str(rng.choice(list(p.choices)))
        elif p.type == "vector3" and p.name in ("axis",):
            v = rng.normal(size=3)
            out[p.name] = [float(x) for x in v / np.max(np.abs(v))]
        elif p.type == "vector3" and p.name in ("offset", "out_offset", "rpy") and p.range:
            lo, hi = p.range
            out[p.name] = [float(x) for x in rng.uniform(max(lo, -0.2), min(hi, 0.2), 3)]
    return out


def random_chain(
    rng: np.random.Generator, family: str, catalog: Catalog, middle: int = 5
) -> Candidate:
    """A valid chain of ``family``'s modules: a base, up to ``middle`` joints and links
    that mount on each other, and a tool that fits the last one."""
    modules = [m for m in catalog if m.family == family]
    bases = [m for m in modules if m.kind == "base"]
    inner = [m for m in modules if m.kind in ("joint", "link") and len(m.outputs) == 1]
    tools = [m for m in modules if m.kind == "tool"]

    def fits(parent: ModuleInfo, child: ModuleInfo) -> bool:
        return child.input is not None and any(
            c.mismatch(child.input) is None for c in parent.outputs
        )

    while True:
        chain = [bases[int(rng.integers(len(bases)))]]
        for _ in range(int(rng.integers(1, middle + 1))):
            options = [m for m in inner if fits(chain[-1], m)]
            if not options:
                break
            chain.append(options[int(rng.integers(len(options)))])
        ends = [t for t in tools if fits(chain[-1], t)]
        if ends and any(m.kind == "joint" for m in chain):
            chain.append(ends[int(rng.integers(len(ends)))])
            return Candidate(tuple(Part.of(m.name, random_params(m, rng)) for m in chain))
