"""Robot specs: the YAML a user writes, parsed at the edge into typed values.

A spec names the robot and lists its modules, base first::

    name: scara_4dof
    modules:
      - scara_base
      - {module: scara_joint, yaw: 1.57}
      - scara_joint
      - scara_ee

Each item is a module name or a mapping with ``module`` and optionally ``id`` (instance
name, the prefix of its links and joints), ``attach`` (``"<id>"`` or ``"<id>.<connector>"``;
default: the previous item, first free connector that fits), ``limits`` and ``actuator``
(narrowed joint limits, changed gains) and the module's parameters. Every other key is an
error naming the file, the line and the nearest valid key. Checks that need the catalog
(module names, parameter values, connectors) happen when the spec is resolved into an
:class:`~modrobot.Assembly`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._checks import check_mapping, is_identifier, kind_of
from ._yaml import line_of, load_yaml, read_source
from .errors import SpecError, Where

IDENTIFIER = "an identifier (letters, digits, _; not starting with a digit)"


def check_name(value: Any, where: Where) -> str:
    """``value`` if it is a valid robot name or instance id: an identifier.

    Names become file and folder names (``build/<name>``) and the prefix of every link and
    joint, so this one check guards every way in (YAML, ``Spec``, ``ModuleItem``,
    ``Assembly.from_modules``, ``append``/``insert``/``replace``): no ``/``, no ``..``, no
    markup.

    Raises:
        SpecError: Not an identifier.
    """
    if not isinstance(value, str) or not is_identifier(value):
        raise SpecError(where, f"expected {IDENTIFIER}, got {kind_of(value)}")
    return value


TOP_KEYS = ("name", "description", "catalogs", "modules")
"""Keys of a spec's top-level mapping."""

ITEM_KEYS = ("module", "id", "attach", "limits", "actuator")
"""Keys of a module item that are not module parameters."""


@dataclass(frozen=True)
class ModuleItem:
    """One module of a spec, as written (parameter values not yet checked).

    Attributes:
        module: Catalog module name.
        id: Instance id, or ``None`` for the default (``j1``, ``j2``, ...).
        params: Parameter values as written.
        attach: ``(parent id, connector name or None)``, or ``None`` for the previous item.
        limits: Joint-limit overrides as written (``{lower: ..}`` or ``{joint: {..}}``).
        actuator: Actuator-gain overrides as written.
        where: Where the item was written (file, line, key path).
        lines: Line of each key of the item, when written in YAML.
    """

    module: str
    id: str | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    attach: tuple[str, str | None] | None = None
    limits: Mapping[str, Any] | None = None
    actuator: Mapping[str, Any] | None = None
    where: Where = field(default=Where(), compare=False, repr=False)
    lines: Mapping[str, int] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.id is not None:
            check_name(self.id, self.at("id"))

    def at(self, key: str) -> Where:
        """The place of one of this item's keys, for error messages."""
        return self.where.at(key, self.lines.get(key, self.where.line))

    def to_data(self) -> str | dict[str, Any]:
        """This item as YAML-ready data (a bare name when nothing else is set)."""
        if not (self.id or self.params or self.attach or self.limits or self.actuator):
            return self.module
        out: dict[str, Any] = {"module": self.module}
        if self.id:
            out["id"] = self.id
        if self.attach:
            parent, conn = self.attach
            out["attach"] = parent if conn is None else f"{parent}.{conn}"
        out.update({k: _plain(v) for k, v in self.params.items()})
        if self.limits:
            out["limits"] = _plain(self.limits)
        if self.actuator:
            out["actuator"] = _plain(self.actuator)
        return out


@dataclass(frozen=True)
class Spec:
    """A parsed robot spec.

    Attributes:
        name: Robot name (used for output folders and the URDF robot name).
        modules: The module items, base first.
        description: Free text for people.
        catalogs: Extra module folders, resolved relative to the spec file.
        source: File the spec was read from, if any.
        folder: The folder a spec file's ``catalogs`` must stay in (the spec's folder;
            ``None`` for a spec made in Python, whose catalogs are trusted).
    """

    name: str
    modules: tuple[ModuleItem, ...]
    description: str = ""
    catalogs: tuple[Path, ...] = ()
    source: str | None = field(default=None, compare=False)
    folder: Path | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        check_name(self.name, Where(self.source, key="name"))

    def check_catalogs(self, trusted: Sequence[Path] = ()) -> None:
        """Refuse ``catalogs`` entries that leave the spec's folder tree (absolute paths
        elsewhere, ``..``, symbolic links out), unless they are ``trusted`` (given on the
        command line or by the caller).

        Raises:
            SpecError: An entry outside the spec's folder.
        """
        if self.folder is None:
            return
        base = self.folder.resolve()
        allowed = {Path(t).resolve() for t in trusted}
        for path in self.catalogs:
            real = path.resolve()
            if real == base or base in real.parents or real in allowed:
                continue
            raise SpecError(
                Where(self.source, key="catalogs"),
                f"catalog folder {str(path)!r} is outside the spec's folder ({base}); a "
                "spec may only name catalogs inside its own folder tree: give other "
                f"folders on the command line (--catalog {path})",
            )

    @classmethod
    def from_yaml(cls, path: str | Path) -> Spec:
        """Read and parse a spec file.

        Raises:
            SpecError: Unreadable, not UTF-8, invalid YAML or a malformed spec; the message
                gives the file, line and key.
        """
        data = read_source(path)
        return cls.from_text(data, source=str(path))

    @classmethod
    def from_text(cls, text: str | bytes, source: str = "<string>") -> Spec:
        """Parse a spec from YAML text."""
        return cls.from_data(load_yaml(text, source), source=source)

    @classmethod
    def from_data(cls, data: Any, source: str | None = None) -> Spec:
        """Parse a spec from plain data (as loaded from YAML or JSON)."""
        top = Where(source, line_of(data, "name") if isinstance(data, dict) else None)
        if data is None:
            raise SpecError(top, "the spec is empty; expected a mapping with 'modules'")
        check_mapping(data, top, allowed=TOP_KEYS, required=("modules",))
        base_dir = Path(source).parent if source and not source.startswith("<") else Path()
        name = data.get("name")
        if name is None:
            name = Path(source).stem if source and not source.startswith("<") else "robot"
        check_name(name, top.at("name", line_of(data, "name")))
        description = data.get("description", "")
        if not isinstance(description, str):
            raise SpecError(
                top.at("description", line_of(data, "description")),
                f"expected text, got {kind_of(description)}",
            )
        catalogs = data.get("catalogs") or []
        where_cat = top.at("catalogs", line_of(data, "catalogs"))
        if not isinstance(catalogs, list) or not all(isinstance(c, str) for c in catalogs):
            raise SpecError(where_cat, "expected a list of folder paths")
        modules = data["modules"]
        where_mod = top.at("modules", line_of(data, "modules"))
        if not isinstance(modules, list):
            raise SpecError(where_mod, f"expected a list of modules, got {kind_of(modules)}")
        if not modules:
            raise SpecError(where_mod, "the module list is empty; start it with a base module")
        items = tuple(
            parse_item(item, Where(source, line_of(modules, i), f"modules[{i}]"))
            for i, item in enumerate(modules)
        )
        return cls(
            name=name,
            modules=items,
            description=description.strip(),
            catalogs=tuple((base_dir / c).resolve() for c in catalogs),
            source=source,
            folder=base_dir.absolute(),
        )

    def to_data(self, folder: str | Path | None = None) -> dict[str, Any]:
        """This spec as YAML-ready data.

        Args:
            folder: The folder the spec file is written to: a catalog inside it is named
                relative to it (as a spec may, see :meth:`check_catalogs`); others, and all
                without ``folder``, by their absolute path.
        """
        out: dict[str, Any] = {"name": self.name}
        if self.description:
            out["description"] = self.description
        if self.catalogs:
            out["catalogs"] = [catalog_entry(c, folder) for c in self.catalogs]
        out["modules"] = [item.to_data() for item in self.modules]
        return out

    def to_yaml(self, folder: str | Path | None = None) -> str:
        """This spec as YAML text (``folder``: see :meth:`to_data`)."""
        import yaml

        data = self.to_data(folder)
        return str(yaml.safe_dump(data, sort_keys=False, default_flow_style=None))


def catalog_entry(catalog: Path, folder: str | Path | None) -> str:
    """How a spec written into ``folder`` names ``catalog``: relative to ``folder`` when it
    lies inside it (``.`` for the folder itself), else its absolute path."""
    if folder is None:
        return str(catalog)
    base = Path(folder).resolve()
    real = Path(catalog).resolve()
    if real == base or base in real.parents:
        return real.relative_to(base).as_posix()
    return str(catalog)


def parse_item(item: Any, where: Where) -> ModuleItem:
    """Parse one entry of ``modules``: a module name or a mapping."""
    if isinstance(item, str):
        if not item:
            raise SpecError(where, "expected a module name, got empty text")
        return ModuleItem(module=item, where=where)
    if isinstance(item, ModuleItem):
        return item
    if isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], Mapping):
        item = {"module": item[0], **item[1]}
    if not isinstance(item, Mapping):
        raise SpecError(
            where, f"expected a module name or a mapping with 'module', got {kind_of(item)}"
        )
    lines = dict(getattr(item, "lines", {}))
    if "module" not in item:
        raise SpecError(where, "missing required key 'module' (the catalog module name)")
    module = item["module"]
    if not isinstance(module, str) or not module:
        raise SpecError(
            where.at("module", lines.get("module")),
            f"expected a module name, got {kind_of(module)}",
        )
    ident = item.get("id")
    if ident is not None:
        check_name(ident, where.at("id", lines.get("id")))
    attach = None
    if "attach" in item:
        attach = _parse_attach(item["attach"], where.at("attach", lines.get("attach")))
    limits = item.get("limits")
    if limits is not None and not isinstance(limits, Mapping):
        raise SpecError(
            where.at("limits", lines.get("limits")), f"expected a mapping, got {kind_of(limits)}"
        )
    actuator = item.get("actuator")
    if actuator is not None and not isinstance(actuator, Mapping):
        raise SpecError(
            where.at("actuator", lines.get("actuator")),
            f"expected a mapping, got {kind_of(actuator)}",
        )
    params = {k: v for k, v in item.items() if k not in ITEM_KEYS}
    return ModuleItem(
        module=module,
        id=ident,
        params=params,
        attach=attach,
        limits=limits,
        actuator=actuator,
        where=where,
        lines=lines,
    )


def _parse_attach(value: Any, where: Where) -> tuple[str, str | None]:
    if not isinstance(value, str) or not value:
        raise SpecError(where, f"expected '<id>' or '<id>.<connector>', got {kind_of(value)}")
    parent, _, conn = value.partition(".")
    if not is_identifier(parent) or (conn and not is_identifier(conn)):
        raise SpecError(where, f"expected '<id>' or '<id>.<connector>', got {value!r}")
    return parent, conn or None


def _plain(value: Any) -> Any:
    """Plain dicts, lists and scalars (for YAML dumping), from any mapping or sequence."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def items_from(modules: Sequence[Any]) -> tuple[ModuleItem, ...]:
    """Module items from the forms ``Assembly.from_modules`` accepts."""
    if isinstance(modules, (str, bytes)) or not isinstance(modules, Sequence):
        raise SpecError(Where(key="modules"), f"expected a list of modules, got {kind_of(modules)}")
    if not modules:
        raise SpecError(Where(key="modules"), "the module list is empty; start it with a base")
    return tuple(parse_item(m, Where(key=f"modules[{i}]")) for i, m in enumerate(modules))
