"""Candidates: one robot a design search proposes, as a chain of catalog modules.

A :class:`Candidate` is a value (hashable, picklable, cheap): the modules base first, in
chain order, tool last, each with its parameter values. It becomes a spec
(:meth:`Candidate.to_spec`), the full build (:meth:`Candidate.assembly`: xacro, URDF,
MuJoCo), or the fast kinematic model the search evaluates
(:class:`~modrobot.design.fastkin.FastChain`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..modules.parameters import show_value

if TYPE_CHECKING:
    from ..assembly.assembly import Assembly
    from ..modules.catalog import Catalog


def _value(value: Any) -> Any:
    """A parameter value in its hashable form: vectors as tuples of floats."""
    if isinstance(value, (list, tuple)):
        return tuple(float(v) for v in value)
    if hasattr(value, "tolist"):  # NumPy scalars and arrays
        return _value(value.tolist())
    return value


def _plain(value: Any) -> Any:
    """A parameter value as a spec writes it: tuples as lists."""
    return list(value) if isinstance(value, tuple) else value


@dataclass(frozen=True)
class Part:
    """One module of a candidate.

    Attributes:
        module: Catalog module name.
        params: ``(name, value)`` pairs sorted by name; only those set (the others keep
            the module's defaults); vectors as tuples of floats.
    """

    module: str
    params: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def of(cls, module: str, params: Mapping[str, Any] | None = None) -> Part:
        """A part from a module name and a mapping of parameter values."""
        items = sorted((str(k), _value(v)) for k, v in (params or {}).items())
        return cls(module, tuple(items))

    def param_dict(self) -> dict[str, Any]:
        """The parameter values as a mapping."""
        return dict(self.params)

    def to_item(self) -> dict[str, Any]:
        """This part as a spec item: ``{"module": ..., **params}``."""
        return {"module": self.module, **{k: _plain(v) for k, v in self.params}}


@dataclass(frozen=True)
class Candidate:
    """A robot as a chain of parts: base first, in chain order, tool last.

    Attributes:
        parts: The modules with their parameter values.
    """

    parts: tuple[Part, ...]

    @classmethod
    def of(cls, parts: Iterable[Part | str | tuple[str, Mapping[str, Any]]]) -> Candidate:
        """A candidate from parts, module names or ``(name, params)`` pairs."""
        out = []
        for p in parts:
            if isinstance(p, Part):
                out.append(p)
            elif isinstance(p, str):
                out.append(Part(p))
            else:
                out.append(Part.of(p[0], p[1]))
        return cls(tuple(out))

    @property
    def dof(self) -> int:
        """Number of actuated joints (from the default catalog's metadata)."""
        from ..modules.catalog import Catalog

        catalog = Catalog.default()
        return sum(catalog.get(p.module).dof for p in self.parts)

    def key(self) -> tuple[Part, ...]:
        """A hashable identity: equal keys are the same robot."""
        return self.parts

    def __len__(self) -> int:
        return len(self.parts)

    @property
    def modules(self) -> tuple[str, ...]:
        """The module names, in chain order."""
        return tuple(p.module for p in self.parts)

    def to_spec(self, name: str) -> dict[str, Any]:
        """A spec (as data) of this robot: ``{"name": name, "modules": [...]}``."""
        return {"name": name, "modules": [p.to_item() for p in self.parts]}

    def assembly(self, name: str = "candidate", catalog: Catalog | None = None) -> Assembly:
        """The full build of this robot (expanded with xacro; URDF, MuJoCo, Pinocchio).

        Raises:
            SpecError: A module, parameter or connector of the chain is not valid.
        """
        from ..assembly.assembly import Assembly
        from ..spec import Spec

        return Assembly.from_spec(Spec.from_data(self.to_spec(name)), catalog)

    def describe(self) -> str:
        """One line for people: ``fixed_base -> revolute(axis=[0, 1, 0]) -> tool_flange``."""

        def one(p: Part) -> str:
            if not p.params:
                return p.module
            shown = ", ".join(f"{k}={show_value(v)}" for k, v in p.params)
            return f"{p.module}({shown})"

        return " -> ".join(one(p) for p in self.parts)
