"""Resolution of spec items into instances: modules looked up, ids assigned, connectors mated.

Everything is checked before anything is built (a dry run): a spec that resolves yields
an assembly whose URDF, MJCF and Pinocchio model can be generated.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import AssemblyError, ConnectorError, SpecError, did_you_mean
from ..modules.catalog import Catalog
from ..modules.module_info import Connector, ModuleInfo
from ..spec import ModuleItem, check_name
from .instance import Instance, effective_joints, validate_params

MAX_MODULES = 160
"""Most module instances in one assembly (real robots have tens)."""

MAX_DOF = 64
"""Most actuated joints in one assembly (real robots have up to a few tens): beyond it,
building and checking take minutes and MuJoCo and Pinocchio slow down to no purpose."""


def resolve(
    items: Sequence[ModuleItem], catalog: Catalog, taken: Sequence[str] = ()
) -> tuple[Instance, ...]:
    """Turn module items into instances, checking every rule of a valid assembly.

    Args:
        items: The items, base first; each attaches to ``attach`` or the previous item.
        catalog: Where module names are looked up.
        taken: Instance ids that default ids must avoid (besides the items' own ids).

    Raises:
        SpecError: An unknown module, bad parameter, bad id or bad ``attach``.
        ConnectorError: Two modules whose connectors do not fit.
        AssemblyError: No base first, a second base, a branch that ends without an
            end-effector frame, or more than :data:`MAX_MODULES` modules or
            :data:`MAX_DOF` joints.
    """
    if not items:
        raise AssemblyError("an assembly needs at least a base and an end effector")
    if len(items) > MAX_MODULES:
        raise AssemblyError(f"an assembly holds at most {MAX_MODULES} modules, got {len(items)}")
    modules = [catalog.get(item.module, item.at("module")) for item in items]
    dof = sum(len(m.joints) for m in modules)
    if dof > MAX_DOF:
        raise AssemblyError(
            f"an assembly has at most {MAX_DOF} joints (degrees of freedom), got {dof}"
        )
    ids = _assign_ids(items, modules, taken)

    instances: list[Instance] = []
    by_id: dict[str, Instance] = {}
    used: dict[str, set[str]] = {}
    for index, (item, module, ident) in enumerate(zip(items, modules, ids, strict=True)):
        if index == 0:
            if module.kind != "base":
                bases = [m.name for m in catalog if m.kind == "base"]
                raise AssemblyError(
                    f"{item.at('module')}: the first module must be a base, got "
                    f"{module.name!r} ({module.kind}); bases: {', '.join(bases)}"
                )
            if item.attach is not None:
                raise SpecError(item.at("attach"), "the base cannot attach to anything")
            parent, connector = None, None
        else:
            if module.kind == "base":
                raise AssemblyError(
                    f"{item.at('module')}: {module.name!r} is a base; only the first module "
                    "can be a base"
                )
            parent, connector = _mount(item, module, ident, instances, by_id, used)
        inst = Instance(
            id=ident,
            module=module,
            params=validate_params(module, item),
            parent=parent,
            connector=connector,
            joints=effective_joints(module, item),
            item=item,
        )
        instances.append(inst)
        by_id[ident] = inst
        used[ident] = set()
        if parent is not None and connector is not None:
            used[parent].add(connector)

    children = {i.parent for i in instances}
    for inst in instances:
        if inst.id not in children and not inst.module.end_effectors:
            tools = [m.name for m in catalog if m.kind == "tool" and _fits_any(inst.module, m)]
            hint = f"; end it with a tool module such as {tools[0]!r}" if tools else ""
            raise AssemblyError(
                f"{inst.item.at('module')}: the chain ends at {inst.id!r} ({inst.module.name}), "
                f"which has no end-effector frame{hint}"
            )
    return tuple(instances)


def default_id(module: ModuleInfo, taken: set[str]) -> str:
    """The default instance id for ``module``: ``base``/``ee`` once, else ``j1``, ``j2``..."""
    prefix = module.id_prefix
    if module.kind in ("base", "tool") and prefix not in taken:
        return prefix
    n = 1
    while f"{prefix}{n}" in taken:
        n += 1
    return f"{prefix}{n}"


def _assign_ids(
    items: Sequence[ModuleItem], modules: Sequence[ModuleInfo], taken: Sequence[str]
) -> list[str]:
    explicit: dict[str, ModuleItem] = {}
    for item in items:
        if item.id is None:
            continue
        check_name(item.id, item.at("id"))
        if item.id in explicit:
            first = explicit[item.id].where
            raise SpecError(
                item.at("id"),
                f"duplicate instance id {item.id!r} (first used at {first})",
            )
        explicit[item.id] = item
    used = set(explicit) | set(taken)
    out = []
    for item, module in zip(items, modules, strict=True):
        if item.id is not None:
            out.append(item.id)
        else:
            ident = default_id(module, used)
            used.add(ident)
            out.append(ident)
    return out


def _mount(
    item: ModuleItem,
    module: ModuleInfo,
    ident: str,
    instances: list[Instance],
    by_id: dict[str, Instance],
    used: dict[str, set[str]],
) -> tuple[str, str]:
    child_in = module.input
    assert child_in is not None  # checked when the module was loaded
    if item.attach is not None:
        parent_id, conn_name = item.attach
        if parent_id not in by_id:
            where = item.at("attach")
            if parent_id == ident:
                raise SpecError(where, f"{ident!r} cannot attach to itself")
            raise SpecError(
                where,
                f"no instance {parent_id!r} before this item{did_you_mean(parent_id, by_id)} "
                f"(defined so far: {', '.join(by_id)})",
            )
        parent = by_id[parent_id]
    else:
        parent = instances[-1]
        conn_name = None
    outputs = parent.module.outputs
    if conn_name is not None:
        conn = parent.module.connector(conn_name)
        if conn is None or conn.role != "output":
            names = [c.name for c in outputs]
            raise SpecError(
                item.at("attach"),
                f"{parent.id!r} ({parent.module.name}) has no output connector {conn_name!r}"
                f"{did_you_mean(conn_name, names)} (outputs: {', '.join(names) or 'none'})",
            )
        if conn.name in used[parent.id]:
            raise ConnectorError(
                item.at("attach"), f"connector {parent.id}.{conn.name} is already in use"
            )
        why = conn.mismatch(child_in)
        if why:
            raise ConnectorError(
                item.at("module"), _mismatch_text(parent, conn, ident, module, why)
            )
        return parent.id, conn.name
    free = [c for c in outputs if c.name not in used[parent.id]]
    for conn in free:
        if conn.mismatch(child_in) is None:
            return parent.id, conn.name
    if not outputs:
        raise ConnectorError(
            item.at("module"),
            f"{parent.id!r} ({parent.module.name}) has no output connector; "
            f"nothing can mount on it",
        )
    if not free:
        raise ConnectorError(
            item.at("module"),
            f"every output connector of {parent.id!r} ({parent.module.name}) is in use",
        )
    conn = free[0]
    why = conn.mismatch(child_in) or "no fit"
    return_text = _mismatch_text(parent, conn, ident, module, why)
    if len(free) > 1:
        return_text += f" (nor does any other free connector of {parent.id!r})"
    raise ConnectorError(item.at("module"), return_text)


def _mismatch_text(
    parent: Instance, conn: Connector, ident: str, module: ModuleInfo, why: str
) -> str:
    child_in = module.input
    assert child_in is not None
    return (
        f"cannot connect {ident!r} ({module.name}, connector {child_in.name!r}: "
        f"{_describe(child_in)}) to {parent.id!r} ({parent.module.name}, connector "
        f"{conn.name!r}: {_describe(conn)}): {why}"
    )


def _describe(conn: Connector) -> str:
    return f"{conn.type} size {conn.size:g} {conn.gender}"


def _fits_any(parent: ModuleInfo, child: ModuleInfo) -> bool:
    child_in = child.input
    return child_in is not None and any(c.mismatch(child_in) is None for c in parent.outputs)
