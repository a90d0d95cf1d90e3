"""Safe YAML loading that keeps line numbers, for error messages that point at the input.

:func:`load_yaml` returns plain Python values, except that mappings are :class:`YMap` and
sequences :class:`YList`: a ``dict``/``list`` subclass that also knows the line of itself
and of each key or item. Only PyYAML's safe constructors run; duplicate keys, non-UTF-8
bytes, oversized files and alias bombs are errors with the file and line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import SpecError, Where

MAX_BYTES = 1_000_000
"""Largest spec file accepted [bytes]; a robot spec is a few kilobytes."""

MAX_NODES = 200_000
"""Largest number of YAML nodes visited (alias expansion included)."""

MAX_DEPTH = 100
"""Deepest nesting of mappings and sequences (a spec nests a few levels)."""

_COMPOSER_SAFE = 2000
"""Nesting that libyaml's composer takes without harm (it recursed 10,000 levels deep in
tests, and crashed on 30,000)."""


_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""libyaml's safe loader when PyYAML was built with it (keeps marks, ~10x faster)."""


class YMap(dict[str, Any]):
    """A mapping from YAML, with the line of itself (``line``) and of each key (``lines``)."""

    line: int | None
    lines: dict[str, int]

    def __init__(self, *args: Any, line: int | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.line = line
        self.lines = {}

    def line_of(self, key: str) -> int | None:
        """Line of ``key`` if it came from YAML, else the mapping's own line."""
        return self.lines.get(key, self.line)


class YList(list[Any]):
    """A sequence from YAML, with the line of itself (``line``) and of each item (``lines``)."""

    line: int | None
    lines: list[int]

    def __init__(self, *args: Any, line: int | None = None) -> None:
        super().__init__(*args)
        self.line = line
        self.lines = []

    def line_of(self, index: int) -> int | None:
        """Line of item ``index`` if it came from YAML, else the sequence's own line."""
        return self.lines[index] if index < len(self.lines) else self.line


def line_of(container: Any, key: Any) -> int | None:
    """Line of ``container[key]`` when ``container`` came from YAML, else ``None``."""
    if isinstance(container, (YMap, YList)):
        return container.line_of(key)
    return None


def where_in(source: str, container: Any, key: Any) -> Where:
    """The place of ``container[key]`` in the file ``source``: with its line when
    ``container`` came from YAML and holds ``key``, else the file alone."""
    held = key in container if isinstance(container, dict) else True
    return Where(source, line_of(container, key) if held else None)


def read_source(path: str | Path) -> bytes:
    """Bytes of a spec file (at most :data:`MAX_BYTES`, read bounded whatever the file
    is: devices and pipes too), or a :class:`SpecError` naming the file."""
    from ._files import FileTooLargeError, InputFileError, read_bounded

    try:
        return read_bounded(path, MAX_BYTES, "YAML file")
    except FileTooLargeError:
        raise SpecError(
            Where(str(path)),
            f"file is too large: a spec may be at most {MAX_BYTES / 1e6:.0f} MB",
        ) from None
    except InputFileError as e:
        raise SpecError(Where(str(path)), e.problem) from None


def load_yaml(data: bytes | str, source: str = "<string>") -> Any:
    """Parse one YAML document safely, keeping line numbers.

    Args:
        data: The document, as bytes (must be UTF-8) or text.
        source: Name used in error messages (usually the file path).

    Raises:
        SpecError: Not UTF-8, too large, not valid YAML, duplicate keys, unsafe tags, or
            an alias expansion beyond :data:`MAX_NODES` nodes.
    """
    if isinstance(data, bytes):
        if len(data) > MAX_BYTES:
            raise SpecError(
                Where(source),
                f"input is {len(data) / 1e6:.1f} MB; a spec may be at most "
                f"{MAX_BYTES / 1e6:.0f} MB",
            )
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as e:
            line: int | None = data[: e.start].count(b"\n") + 1
            raise SpecError(
                Where(source, line),
                f"not valid UTF-8 text: byte 0x{data[e.start]:02x} at offset {e.start}",
            ) from None
    else:
        text = data
        if len(text) > MAX_BYTES:
            raise SpecError(Where(source), f"input is {len(text)} characters; too large")
    if text.startswith("\ufeff"):
        text = text[1:]
    loader = _Loader(text)
    try:
        _check_depth(text, source)
        node = loader.get_single_node()
        if node is None:
            return None
        return _Converter(loader, source).convert(node)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line = mark.line + 1 if mark is not None else None
        problem = (e.problem or e.context or "invalid YAML").strip()
        raise SpecError(Where(source, line), f"invalid YAML: {problem}") from None
    except yaml.YAMLError as e:
        raise SpecError(Where(source), f"invalid YAML: {e}") from None
    finally:
        loader.dispose()


_INDICATORS = "[{-:?"
"""Every level of nesting starts with one of these (flow ``[`` ``{``, block ``-``, ``:``,
``?``), so a text holding few of them cannot nest deeply."""


def _check_depth(text: str, source: str) -> None:
    """Refuse nesting deeper than :data:`MAX_DEPTH` before libyaml composes the document:
    its composer recurses in C and crashes the process (a segmentation fault) on a few
    tens of thousands of levels, which a 1 MB file holds (``[[[[...``). The events are
    read only when the text could nest deeper than the composer takes (deeper than
    :data:`MAX_DEPTH` but within that, the conversion refuses it)."""
    if sum(text.count(c) for c in _INDICATORS) <= _COMPOSER_SAFE:
        return
    depth = 0
    try:
        for event in yaml.parse(text, Loader=_Loader):
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    mark = event.start_mark
                    raise SpecError(
                        Where(source, mark.line + 1 if mark is not None else None),
                        f"mappings and lists nested deeper than {MAX_DEPTH}",
                    )
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
    except yaml.MarkedYAMLError as e:
        # newer libyaml (PyYAML >= 6.0.4) stops at its own nesting limit while scanning
        # ahead, before the events reach MAX_DEPTH: the same refusal, in the same words
        if "nesting depth" not in (e.problem or ""):
            raise
        mark = e.problem_mark
        raise SpecError(
            Where(source, mark.line + 1 if mark is not None else None),
            f"mappings and lists nested deeper than {MAX_DEPTH}",
        ) from None


_PLAIN = ("tag:yaml.org,2002:map", "tag:yaml.org,2002:seq")
_SCALARS = {
    tag: _Loader.yaml_constructors[tag]
    for tag in (f"tag:yaml.org,2002:{name}" for name in ("null", "bool", "int", "float", "str"))
}
"""The constructors of the plain scalars (functions returning the value, not generators)."""


class _Converter:
    def __init__(self, loader: Any, source: str) -> None:
        self.loader = loader
        self.source = source
        self.count = 0
        self.path: list[int] = []  # ids of the collections being converted, outermost first

    def convert(self, node: yaml.Node) -> Any:
        self.count += 1
        line = node.start_mark.line + 1
        if self.count > MAX_NODES:
            raise SpecError(
                Where(self.source, line),
                f"document expands to more than {MAX_NODES} YAML nodes (alias bomb?)",
            )
        if not isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
            return self._scalar(node, line)
        if id(node) in self.path:
            raise SpecError(Where(self.source, line), "a YAML alias that contains itself")
        if len(self.path) >= MAX_DEPTH:
            raise SpecError(
                Where(self.source, line), f"mappings and lists nested deeper than {MAX_DEPTH}"
            )
        self.path.append(id(node))
        try:
            return self._collection(node, line)
        finally:
            self.path.pop()

    def _collection(self, node: yaml.Node, line: int) -> Any:
        if node.tag not in _PLAIN:
            raise SpecError(Where(self.source, line), f"unsupported YAML tag {node.tag!r}")
        if isinstance(node, yaml.MappingNode):
            self.loader.flatten_mapping(node)
            out = YMap(line=line)
            for knode, vnode in node.value:
                key = self.convert(knode)
                kline = knode.start_mark.line + 1
                if not isinstance(key, str):
                    raise SpecError(
                        Where(self.source, kline),
                        f"mapping keys must be text, got {type(key).__name__} {key!r}",
                    )
                if key in out:
                    raise SpecError(
                        Where(self.source, kline),
                        f"duplicate key {key!r} (first on line {out.lines[key]})",
                    )
                out[key] = self.convert(vnode)
                out.lines[key] = kline
            return out
        seq = YList(line=line)
        for item in node.value:
            seq.append(self.convert(item))
            seq.lines.append(item.start_mark.line + 1)
        return seq

    def _scalar(self, node: yaml.Node, line: int) -> Any:
        try:
            scalar = _SCALARS.get(node.tag) if isinstance(node, yaml.ScalarNode) else None
            if scalar is not None:  # what construct_object would call, without its bookkeeping
                return scalar(self.loader, node)
            return self.loader.construct_object(node, deep=True)
        except yaml.constructor.ConstructorError as e:
            raise SpecError(
                Where(self.source, line), f"unsupported YAML value: {e.problem}"
            ) from None
