"""Robot families: descriptions that generate valid assemblies, reproducibly from a seed.

A family lists module items like a spec, where an item may also be a *slot*: ``repeat``
(a count or a ``[min, max]`` range) modules, each drawn from ``choose``; an entry of
``choose`` may be a list of module items, drawn as one (a joint with its link, a wrist).
Parameter values may be distributions: ``{uniform: [low, high]}`` or
``{choice: [a, b, ...]}``::

    name: scara
    modules:
      - scara_base
      - {module: scara_joint, yaw: 1.57}
      - repeat: [1, 5]
        choose:
          - {module: scara_joint, yaw: {uniform: [-0.3, 0.3]}}
      - scara_ee

Every sample is resolved by the assembler, so a family that could produce an invalid
robot fails on its first bad sample with the reason.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..._files import read_bounded, write_atomic
from ..._marked import FolderKind
from ..._yaml import load_yaml, read_source, where_in
from ...assembly.assembly import Assembly
from ...errors import LearningError, ModrobotError, did_you_mean
from ...modules.catalog import Catalog

FAMILY_KEYS = ("name", "description", "catalogs", "modules", "targets_per_robot")
SLOT_KEYS = ("repeat", "choose", "weights")
MAX_ROBOTS = 10_000
"""Most robots :meth:`Family.sample` and :meth:`Family.generate` make at a time."""


@dataclass(frozen=True)
class Family:
    """A parsed family description.

    Attributes:
        name: Family name (prefix of generated robot names).
        items: Module items and slots, as written.
        description: Free text.
        targets_per_robot: Reachable targets generated with each robot.
        source: File it came from.
        catalog: Catalog the modules come from.
    """

    name: str
    items: tuple[Any, ...]
    description: str = ""
    targets_per_robot: int = 8
    source: str = "<family>"
    catalog: Catalog | None = None

    @classmethod
    def from_yaml(cls, path: str | Path) -> Family:
        """Read a family file."""
        source = str(path)
        data = load_yaml(read_source(path), source)
        return cls.from_data(data, source=source, base_dir=Path(path).parent)

    @classmethod
    def from_data(cls, data: Any, *, source: str = "<family>", base_dir: Path = Path()) -> Family:
        """A family from plain data."""
        if not isinstance(data, dict):
            raise LearningError(f"{source}: expected a mapping with 'modules'")
        for key in data:
            if key not in FAMILY_KEYS:
                raise LearningError(
                    f"{source}: unknown key {key!r}{did_you_mean(key, FAMILY_KEYS)}"
                )
        items = data.get("modules")
        if not isinstance(items, list) or not items:
            raise LearningError(f"{source}: 'modules' must be a non-empty list")
        for i, item in enumerate(items):
            if isinstance(item, dict) and ("repeat" in item or "choose" in item):
                _check_slot(item, f"{where_in(source, items, i)}: modules[{i}]")
                for j, choice in enumerate(item["choose"]):
                    group = isinstance(choice, list)
                    for k, one in enumerate(choice if group else [choice]):
                        holder, index = (choice, k) if group else (item["choose"], j)
                        at = where_in(source, holder, index)
                        name = f"modules[{i}].choose[{j}]" + (f"[{k}]" if group else "")
                        _check_item(one, f"{at}: {name}")
            else:
                _check_item(item, f"{where_in(source, items, i)}: modules[{i}]")
        targets = data.get("targets_per_robot", 8)
        if not isinstance(targets, int) or isinstance(targets, bool) or targets < 1:
            raise LearningError(
                f"{where_in(source, data, 'targets_per_robot')}: targets_per_robot: expected an "
                f"integer >= 1, got {targets!r}"
            )
        for key in ("name", "description"):
            if key in data and not isinstance(data[key], str):
                raise LearningError(
                    f"{where_in(source, data, key)}: {key}: expected a string, got {data[key]!r}"
                )
        catalogs = [base_dir / c for c in data.get("catalogs") or []]
        return cls(
            name=str(data.get("name", Path(source).stem)),
            items=tuple(items),
            description=str(data.get("description", "")),
            targets_per_robot=targets,
            source=source,
            catalog=Catalog.default().with_paths(catalogs) if catalogs else None,
        )

    def dof_range(self) -> tuple[int, int]:
        """Fewest and most actuated joints a sample can have."""
        catalog = self.catalog or Catalog.default()

        def dof(item: Any) -> int:
            if isinstance(item, list):  # a group of a slot
                return sum(dof(i) for i in item)
            name = item if isinstance(item, str) else item["module"]
            return catalog.get(name).dof

        low = high = 0
        for item in self.items:
            if isinstance(item, dict) and "choose" in item:
                lo, hi = _repeat(item)
                dofs = [dof(c) for c in item["choose"]]
                low += lo * min(dofs)
                high += hi * max(dofs)
            else:
                low += dof(item)
                high += dof(item)
        return low, high

    def sample_items(self, rng: np.random.Generator) -> list[Any]:
        """One sample's module items (distributions drawn)."""
        out: list[Any] = []
        for item in self.items:
            if isinstance(item, dict) and "choose" in item:
                lo, hi = _repeat(item)
                count = int(rng.integers(lo, hi + 1))
                weights = item.get("weights")
                p = None if weights is None else np.asarray(weights, float) / np.sum(weights)
                for _ in range(count):
                    choice = item["choose"][int(rng.choice(len(item["choose"]), p=p))]
                    group = choice if isinstance(choice, list) else [choice]
                    out += [_draw(c, rng) for c in group]
            else:
                out.append(_draw(item, rng))
        return out

    def sample(self, n: int, seed: int = 0) -> list[Assembly]:
        """``n`` assemblies, the same for the same seed.

        Raises:
            LearningError: A sample does not assemble (the family is wrong); the message
                gives the sample and the assembler's reason.
        """
        if not 0 <= n <= MAX_ROBOTS:
            raise LearningError(f"n: expected 0 to at most {MAX_ROBOTS:,} robots, got {n:,}")
        rng = np.random.default_rng(seed)
        out = []
        width = max(2, len(str(n - 1)))
        for k in range(n):
            items = self.sample_items(rng)
            name = f"{self.name}_{k:0{width}d}"
            try:
                out.append(Assembly.from_modules(items, name=name, catalog=self.catalog))
            except ModrobotError as e:
                raise LearningError(f"{self.source}: sample {k} does not assemble: {e}") from None
        return out

    def generate(self, n: int, seed: int, out_dir: str | Path) -> list[dict[str, Any]]:
        """Write ``n`` sampled specs, their reachable targets and an index into ``out_dir``.

        Files: ``<name>.yaml`` (the spec), ``<name>.targets.json`` (``targets_per_robot``
        end-effector positions at random joint values, with those values), ``tasks.yaml``
        (a task set over the robots) and ``index.json`` / ``index.md``.

        Returns:
            One summary row per robot (name, dof, reach, files).
        """
        if not 0 <= n <= MAX_ROBOTS:
            raise LearningError(f"n: expected 0 to at most {MAX_ROBOTS:,} robots, got {n:,}")
        out = Path(out_dir)

        def refuse(problem: str) -> LearningError:
            return LearningError(problem)

        # out is replaced as a whole, only when empty or an earlier generate output (its
        # marker lists every file): as builds and imports (modrobot._marked)
        with GENERATED.replacing(out, refuse) as tmp:
            return self._generate(n, seed, out, tmp)

    def _generate(self, n: int, seed: int, out: Path, tmp: Path) -> list[dict[str, Any]]:
        """:meth:`generate` into the temporary folder ``tmp`` that becomes ``out``."""
        from ...kinematics.workspace import estimate_reach

        rows = []
        target_rng = np.random.default_rng([seed, 1])
        for asm in self.sample(n, seed):
            kin = asm.kinematics()
            header = (
                f"# Generated by modrobot from family {self.name!r} ({self.source}), seed {seed}.\n"
            )
            write_atomic(tmp / f"{asm.name}.yaml", header + asm.to_yaml(out.absolute()))
            targets = []
            for _ in range(self.targets_per_robot):
                q = kin.random_configuration(target_rng)
                targets.append({"q": q.tolist(), "position": kin.position(q).tolist()})
            write_atomic(
                tmp / f"{asm.name}.targets.json",
                json.dumps({"robot": asm.name, "frame": asm.ee_frame, "targets": targets}, indent=2)
                + "\n",
            )
            rows.append(
                {
                    "name": asm.name,
                    "dof": asm.dof,
                    "reach": round(estimate_reach(kin, samples=256), 4),
                    "spec": f"{asm.name}.yaml",
                    "targets": f"{asm.name}.targets.json",
                }
            )
        tasks = {
            "name": f"{self.name}_generated",
            "description": f"{n} robots of family {self.name}, seed {seed}",
            "tasks": [{"name": r["name"], "robot": r["spec"], "target": "random"} for r in rows],
        }
        import yaml

        write_atomic(tmp / "tasks.yaml", yaml.safe_dump(tasks, sort_keys=False))
        write_atomic(tmp / "index.json", json.dumps(rows, indent=2) + "\n")
        lines = [
            f"# {self.name}: {n} generated robots (seed {seed})",
            "",
            "| robot | DoF | reach [m] |",
            "| --- | ---: | ---: |",
        ]
        lines += [f"| {r['name']} | {r['dof']} | {r['reach']:.4f} |" for r in rows]
        write_atomic(tmp / "index.md", "\n".join(lines) + "\n")
        return rows


GENERATED_MARKER = ".modrobot-family.json"
"""Marker of a folder ``modrobot generate`` wrote (see :mod:`modrobot._marked`)."""


def _legacy_generated(folder: Path, files: list[str], folders: list[str]) -> str | None:
    """Why an unmarked folder is not one ``generate`` wrote before the marker existed: that
    holds ``index.json`` (its rows naming the specs and targets) and only the files listed
    there, ``tasks.yaml`` and ``index.md``."""
    if folders:
        return f"it holds the folder {folders[0]}, which no generate wrote"
    if "index.json" not in files:
        return f"it holds {files[0]}, which no generate wrote (and no {GENERATED_MARKER})"
    try:
        rows = json.loads(read_bounded(folder / "index.json", 10**7, "index"))
        known = {"index.json", "index.md", "tasks.yaml"}
        if not isinstance(rows, list):
            raise TypeError(rows)
        for row in rows:
            known |= {str(row["spec"]), str(row["targets"])}
    except (ValueError, TypeError, KeyError, ModrobotError):
        return f"its index.json is not one generate wrote (and no {GENERATED_MARKER})"
    unknown = [f for f in files if f not in known]
    if unknown:
        return f"it holds {unknown[0]}, which no generate wrote (and no {GENERATED_MARKER})"
    return None


GENERATED = FolderKind(
    GENERATED_MARKER,
    "modrobot-family",
    "generate",
    legacy=_legacy_generated,
    writes=("*.yaml", "*.targets.json", "index.json", "index.md"),
)


def _check_slot(item: dict[str, Any], where: str) -> None:
    for key in item:
        if key not in SLOT_KEYS:
            raise LearningError(f"{where}: unknown slot key {key!r}{did_you_mean(key, SLOT_KEYS)}")
    choose = item.get("choose")
    if not isinstance(choose, list) or not choose:
        raise LearningError(f"{where}: a slot needs 'choose', a non-empty list of modules")
    for j, choice in enumerate(choose):
        if isinstance(choice, list) and (
            not choice or any(not isinstance(c, (str, dict)) for c in choice)
        ):
            raise LearningError(
                f"{where}: choose[{j}]: a group must be a non-empty list of module items, "
                f"got {choice!r}"
            )
    _repeat(item, where)
    weights = item.get("weights")
    if weights is not None and (
        not isinstance(weights, list)
        or len(weights) != len(choose)
        or any(not isinstance(w, (int, float)) or w < 0 for w in weights)
        or sum(weights) <= 0
    ):
        raise LearningError(f"{where}: weights must be {len(choose)} non-negative numbers")


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)


def _check_item(item: Any, where: str) -> None:
    """A module item: a module's name, or a mapping with ``module`` and its parameters,
    each a value, ``{uniform: [low, high]}`` (numbers, or lists of numbers of one
    length, low <= high) or ``{choice: [values]}`` (a non-empty list)."""
    if isinstance(item, str):
        return
    if not isinstance(item, dict) or not isinstance(item.get("module"), str):
        raise LearningError(
            f"{where}: expected a module's name or a mapping with 'module' and its "
            f"parameters, got {item!r}"
        )
    for key, value in item.items():
        if not (isinstance(value, dict) and len(value) == 1):
            continue
        kind, arg = next(iter(value.items()))
        if kind == "uniform":
            pairs = None
            if isinstance(arg, list) and len(arg) == 2:
                a, b = arg
                if _number(a) and _number(b):
                    pairs = [(a, b)]
                elif (
                    isinstance(a, list)
                    and isinstance(b, list)
                    and len(a) == len(b) > 0
                    and all(_number(v) for v in (*a, *b))
                ):
                    pairs = list(zip(a, b, strict=True))
            if pairs is None or any(lo > hi for lo, hi in pairs):
                raise LearningError(
                    f"{where}.{key}: uniform: expected [low, high] (numbers, or lists of "
                    f"numbers of one length), low <= high, got {arg!r}"
                )
        elif kind == "choice" and (not isinstance(arg, list) or not arg):
            raise LearningError(f"{where}.{key}: choice: expected a non-empty list, got {arg!r}")


def _repeat(item: dict[str, Any], where: str = "slot") -> tuple[int, int]:
    rep = item.get("repeat", 1)
    if isinstance(rep, int) and not isinstance(rep, bool):
        lo = hi = rep
    elif isinstance(rep, Sequence) and len(rep) == 2 and all(isinstance(v, int) for v in rep):
        lo, hi = int(rep[0]), int(rep[1])
    else:
        raise LearningError(f"{where}: repeat must be a count or [min, max], got {rep!r}")
    if not 0 <= lo <= hi:
        raise LearningError(f"{where}: repeat must satisfy 0 <= min <= max, got {rep!r}")
    return lo, hi


def _draw(item: Any, rng: np.random.Generator) -> Any:
    """An item with every distribution replaced by a draw."""
    if not isinstance(item, dict):
        return item
    out = {}
    for key, value in item.items():
        if (
            isinstance(value, dict)
            and len(value) == 1
            and next(iter(value)) in ("uniform", "choice")
        ):
            kind, arg = next(iter(value.items()))
            if kind == "uniform":
                low, high = np.asarray(arg[0], float), np.asarray(arg[1], float)
                draw = rng.uniform(low, high)
                out[key] = draw.tolist() if np.ndim(draw) else float(draw)
            else:
                out[key] = arg[int(rng.integers(len(arg)))]
        else:
            out[key] = value
    return out
