"""Module instances: a catalog module with validated parameters, placed in an assembly."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import ParameterError, SpecError, Where, did_you_mean
from ..modules.module_info import (
    JointInfo,
    JointLimits,
    ModuleInfo,
    parse_actuator,
    parse_limits,
)
from ..spec import ITEM_KEYS, ModuleItem


@dataclass(frozen=True)
class Instance:
    """One module in an assembly.

    Attributes:
        id: Instance id: the prefix (``<id>_``) of every link, joint and frame it creates.
        module: The catalog module.
        params: Every parameter's value (defaults filled in), validated.
        parent: Id of the instance it mounts on (``None`` for the base).
        connector: Name of the parent's output connector it mounts on.
        joints: The module's joints with the limits and gains in effect for this instance.
        item: The spec item it came from (values as written), for round trips.
    """

    id: str
    module: ModuleInfo
    params: tuple[tuple[str, Any], ...]
    parent: str | None
    connector: str | None
    joints: tuple[JointInfo, ...]
    item: ModuleItem = field(compare=False, repr=False)

    def name(self, local: str) -> str:
        """The assembly-wide name of one of the module's local names."""
        return f"{self.id}_{local}"

    def xacro_args(self) -> dict[str, str]:
        """Macro arguments: each parameter's value formatted by its declaration."""
        values = dict(self.params)
        return {p.name: p.to_xacro(values[p.name]) for p in self.module.parameters}

    def key(self) -> tuple[Any, ...]:
        """A hashable value that identifies this instance's content."""
        return (
            self.id,
            self.module.name,
            self.module.content_hash,
            self.params,
            self.parent,
            self.connector,
            self.joints,
        )


def validate_params(module: ModuleInfo, item: ModuleItem) -> tuple[tuple[str, Any], ...]:
    """Every parameter of ``module``, from ``item``'s values or the defaults."""
    values = module.defaults()
    allowed = [p.name for p in module.parameters]
    for key, raw in item.params.items():
        decl = module.parameter(key)
        if decl is None:
            valid = allowed + list(ITEM_KEYS)
            listed = ", ".join(allowed) if allowed else "none"
            raise ParameterError(
                item.at(key),
                f"module {module.name!r} has no parameter {key!r}{did_you_mean(key, valid)} "
                f"(its parameters: {listed})",
            )
        values[key] = decl.coerce(raw, item.at(key))
    return tuple((p.name, values[p.name]) for p in module.parameters)


def effective_joints(module: ModuleInfo, item: ModuleItem) -> tuple[JointInfo, ...]:
    """The module's joints, with the item's ``limits`` and ``actuator`` overrides applied."""
    limits = _per_joint(module, item, "limits")
    gains = _per_joint(module, item, "actuator")
    out = []
    for joint in module.joints:
        lim = joint.limits
        if joint.name in limits:
            where = item.at("limits")
            lim = parse_limits(limits[joint.name], where, joint.limits, _spec_fail)
            _check_narrower(lim, joint.limits, module.name, joint.name, where)
        act = joint.actuator
        if joint.name in gains:
            act = parse_actuator(gains[joint.name], item.at("actuator"), joint.actuator, _spec_fail)
        out.append(JointInfo(joint.name, lim, act))
    return tuple(out)


def _spec_fail(where: Where, problem: str) -> SpecError:
    return SpecError(where, problem)


def _per_joint(module: ModuleInfo, item: ModuleItem, key: str) -> dict[str, Mapping[str, Any]]:
    raw = getattr(item, key)
    if raw is None:
        return {}
    where = item.at(key)
    names = [j.name for j in module.joints]
    if not names:
        raise SpecError(where, f"module {module.name!r} has no joints to set {key} on")
    fields = (
        ("lower", "upper", "velocity", "effort")
        if key == "limits"
        else ("kp", "kv", "damping", "armature", "frictionloss")
    )
    if all(k in fields for k in raw):
        if len(names) > 1:
            raise SpecError(
                where,
                f"module {module.name!r} has joints {names}; give {key} per joint, "
                f"e.g. {key}: {{{names[0]}: {{...}}}}",
            )
        return {names[0]: raw}
    for jname, value in raw.items():
        if jname not in names:
            raise SpecError(
                where,
                f"{jname!r} is neither a {key} field ({', '.join(fields)}) nor a joint of "
                f"{module.name!r} ({', '.join(names)}){did_you_mean(jname, [*fields, *names])}",
            )
        if not isinstance(value, Mapping):
            raise SpecError(where.at(jname), "expected a mapping")
    return dict(raw)


def _check_narrower(
    lim: JointLimits, hw: JointLimits, module: str, joint: str, where: Where
) -> None:
    def bad(what: str, got: float, bound: float, side: str) -> SpecError:
        return SpecError(
            where,
            f"{what} {got:g} is beyond the hardware limit of {module!r} joint {joint!r} "
            f"({side} {bound:g})",
        )

    if hw.lower is not None and lim.lower is not None and lim.lower < hw.lower:
        raise bad("lower", lim.lower, hw.lower, "lowest")
    if hw.upper is not None and lim.upper is not None and lim.upper > hw.upper:
        raise bad("upper", lim.upper, hw.upper, "highest")
    if lim.velocity > hw.velocity:
        raise bad("velocity", lim.velocity, hw.velocity, "largest")
    if lim.effort > hw.effort:
        raise bad("effort", lim.effort, hw.effort, "largest")
