"""Exceptions raised by modrobot.

Every error a user can cause is a :class:`ModrobotError`. Each class carries the data that
describes the problem and builds its one-line message from it, so that the CLI can print
``error: <message>`` and exit with status 2, and Python callers can inspect the fields.
Errors of the third-party libraries (xacro, MuJoCo, Pinocchio, PyYAML) are re-raised as
one of these, never leaked.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass


def nearest(name: str, candidates: Iterable[str], n: int = 1) -> list[str]:
    """The candidates closest to ``name`` (difflib ratio), best first."""
    return difflib.get_close_matches(name, list(candidates), n=n, cutoff=0.5)


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the nearest candidate, or ``""``."""
    best = nearest(name, candidates)
    return f"; did you mean {best[0]!r}?" if best else ""


@dataclass(frozen=True)
class Where:
    """A place in a user's input: file, line (1-based) and key path, each optional."""

    file: str | None = None
    line: int | None = None
    key: str | None = None

    def __str__(self) -> str:
        parts = []
        if self.file is not None:
            parts.append(self.file if self.line is None else f"{self.file}:{self.line}")
        elif self.line is not None:
            parts.append(f"line {self.line}")
        if self.key:
            parts.append(self.key)
        return ": ".join(parts)

    def at(self, key: str, line: int | None = None) -> Where:
        """A place below this one: ``key`` appended to the key path."""
        if self.key and not key.startswith("["):
            key = f"{self.key}.{key}"
        elif self.key:
            key = f"{self.key}{key}"
        return Where(self.file, line if line is not None else self.line, key)


class ModrobotError(Exception):
    """Base class of every error modrobot raises on bad input or a failed operation."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:
        return self.message


class SpecError(ModrobotError):
    """A robot spec (YAML or Python) is malformed: the place and what is wrong there."""

    def __init__(self, where: Where, problem: str) -> None:
        self.where = where
        self.problem = problem
        text = str(where)
        super().__init__(f"{text}: {problem}" if text else problem)


class UnknownModuleError(SpecError):
    """A spec names a module that no catalog holds."""

    def __init__(self, name: str, available: Iterable[str], where: Where | None = None) -> None:
        self.name = name
        self.available = sorted(available)
        super().__init__(
            where or Where(), f"unknown module {name!r}{did_you_mean(name, self.available)}"
        )


class ParameterError(SpecError):
    """A module parameter has the wrong type, is out of range, or does not exist."""


class ConnectorError(SpecError):
    """Two modules cannot be connected: their connectors do not fit."""


class FileProblemError(ModrobotError):
    """A problem at a place in a file: ``path[:line]: problem``."""

    def __init__(self, path: str, problem: str, line: int | None = None) -> None:
        self.path = path
        self.problem = problem
        self.line = line
        place = path if line is None else f"{path}:{line}"
        super().__init__(f"{place}: {problem}")


class CatalogError(FileProblemError):
    """A module folder in a catalog is malformed (metadata or xacro)."""


class XacroError(ModrobotError):
    """Expanding a module's xacro macro failed."""

    def __init__(self, module: str, path: str, detail: str) -> None:
        self.module = module
        self.path = path
        self.detail = detail
        super().__init__(f"{path}: xacro expansion of module {module!r} failed: {detail}")


class AssemblyError(ModrobotError):
    """An assembly operation is invalid (bad index, missing base or end effector, ...)."""


class FrameNotFound(ModrobotError):
    """A frame name is not one of the assembly's frames."""

    def __init__(self, name: str, frames: Iterable[str]) -> None:
        self.name = name
        self.frames = list(frames)
        listed = ", ".join(self.frames[:12]) + (", ..." if len(self.frames) > 12 else "")
        super().__init__(
            f"unknown frame {name!r}{did_you_mean(name, self.frames)} (frames: {listed})"
        )


class InputFileError(ModrobotError):
    """A file given as input cannot be read: missing, a folder, or unreadable."""

    def __init__(self, path: str, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}")


class FileTooLargeError(InputFileError):
    """A file given as input is larger than modrobot reads for its kind."""

    def __init__(self, path: str, limit: int, what: str = "file") -> None:
        self.limit = limit
        self.what = what
        size = f"{limit / 1e6:g} MB" if limit >= 10**6 else f"{limit / 1e3:g} kB"
        super().__init__(path, f"too large: a {what} may be at most {size}")


class ConfigurationError(ModrobotError):
    """A joint configuration ``q`` has the wrong size or holds non-finite values."""


class BuildError(ModrobotError):
    """Writing build outputs failed, or a backend rejected the generated model."""


class LearningError(ModrobotError):
    """A learning task, task set or training run was configured wrongly."""


class MissingExtraError(ModrobotError, ImportError):
    """A command or API needs an optional extra that is not installed (as Gymnasium's
    ``DependencyNotInstalled``; an :class:`ImportError` too)."""

    def __init__(self, extra: str, module: str, what: str = "this") -> None:
        self.extra = extra
        self.module = module
        ModrobotError.__init__(
            self,
            f"{what} needs the {extra!r} extra ({module} is not installed): "
            f"pip install 'modrobot[{extra}]'",
        )
        self.name = module


class UsageError(ModrobotError):
    """A command-line argument is wrong."""


class RenderError(ModrobotError):
    """Rendering is impossible here: no OpenGL, or no display for the viewer."""

    def __init__(self, problem: str, backend: str | None = None) -> None:
        self.problem = problem
        self.backend = backend
        super().__init__(problem)


class UrdfImportError(FileProblemError):
    """A URDF cannot be imported: malformed, or a feature modrobot does not support."""


class HrdfError(FileProblemError):
    """An HRDF file cannot be imported or written: malformed, or a feature modrobot does not
    support.

    The message reads ``file:line: element: attribute: expected ..., got ...``.

    Attributes:
        element: The HRDF element (``actuator``, ``robot``, ...), if any.
        attribute: The attribute of that element, if any.
        expected: What was expected there.
        found: What was found instead, if anything is worth quoting.
    """

    def __init__(
        self,
        path: str,
        expected: str,
        *,
        line: int | None = None,
        element: str | None = None,
        attribute: str | None = None,
        found: str | None = None,
        hint: str = "",
    ) -> None:
        self.element = element
        self.attribute = attribute
        self.expected = expected
        self.found = found
        parts = [p for p in (f"<{element}>" if element else None, attribute) if p]
        text = expected if found is None else f"expected {expected}, got {found}"
        text += hint  # after what was found: "; did you mean 'X8-9'?"
        super().__init__(path, ": ".join([*parts, text]), line)


class DesignTaskError(SpecError):
    """A design task file (``examples/design/*.yaml``) is malformed: the place (file, line,
    key) and what is wrong there, with the nearest valid name."""


class DesignError(ModrobotError):
    """A design candidate cannot be evaluated: its modules do not form a chain the task's
    inventory allows."""


class ViewerError(ModrobotError):
    """The browser viewer cannot start or cannot do what was asked: the address cannot be
    bound, or a run's policy was trained on other robots than the one viewed."""


class Ros2Error(ModrobotError):
    """A ROS 2 description package cannot be written: a bad package name or option, an
    output folder in the way, or a check of the generated package that failed."""


class PackageNameError(Ros2Error):
    """A ROS package name breaks ROS's rule (``^[a-z][a-z0-9_]*$``, no ``__``).

    Attributes:
        name: The name found.
        where: Where it came from (``--name``, or the spec's ``name`` key).
        suggestion: The nearest valid package name.
    """

    def __init__(self, name: str, where: str, suggestion: str) -> None:
        self.name = name
        self.where = where
        self.suggestion = suggestion
        super().__init__(
            f"{where}: expected a ROS package name (lowercase letters, digits and single "
            f"underscores, starting with a letter: ^[a-z][a-z0-9_]*$), got {name!r}; "
            f"did you mean {suggestion!r}?"
            + ("" if where == "--name" else " (give it with --name)")
        )


class CsvError(FileProblemError):
    """A CSV file given as input is malformed (a joint path for ``modrobot render
    --q-path``, say).

    The message reads ``file:line:column: expected ..., got ...``.

    Attributes:
        column: The column (1-based), if the problem is in one cell.
        expected: What was expected there.
        found: What was found instead, if anything is worth quoting.
    """

    def __init__(
        self,
        path: str,
        expected: str,
        *,
        line: int | None = None,
        column: int | None = None,
        found: str | None = None,
        hint: str = "",
    ) -> None:
        self.column = column
        self.expected = expected
        self.found = found
        text = expected if found is None else f"expected {expected}, got {found}"
        super().__init__(path, text + hint, line)
        if line is not None and column is not None:
            self.message = f"{path}:{line}:{column}: {self.problem}"


class VideoError(ModrobotError):
    """A video cannot be written: a path that is not a file, or the encoder failed."""
