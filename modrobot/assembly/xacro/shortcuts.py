"""Shortcuts through xacro's slowest paths, with results identical to xacro's own.

A test expands every catalog module both ways and compares. The expander uses them while
it holds xacro (:func:`exclusive_xacro`):

- constant parts of macro bodies (no ``$``, no xacro element or attribute) are set aside
  once as lxml elements and stand in the body as placeholders: xacro would copy and
  re-read them at every call;
- the rest of a body is copied by a lean deep copy (:class:`Template`): minidom's generic
  ``cloneNode`` costs as much as the rest of an expansion;
- ``eval_text`` does not lex text without ``$``;
- a macro call's result takes the call's place in its parent by one splice of the
  parent's children (:func:`_replace_node`): minidom finds each insertion point by a
  linear search, quadratic in a long run of siblings.

``MODROBOT_XACRO_SHORTCUTS=0`` switches them off (:func:`enabled`): xacro then parses,
copies and evaluates by its own code paths, still in the sandbox (files read through it,
bounded, environment refused, expressions checked, elements counted).
"""

from __future__ import annotations

import contextlib
import copy
import io
import itertools
import os
import threading
import xml.dom.minidom
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import xacro
from lxml import etree as ET

from . import sandbox

_LOCK = threading.RLock()  # xacro keeps its state in module globals
SWITCH = "MODROBOT_XACRO_SHORTCUTS"
"""The environment variable that switches the shortcuts off when it is ``0``."""


def enabled() -> bool:
    """Whether the shortcuts are on (:data:`SWITCH` unset, or anything but ``0``)."""
    return os.environ.get(SWITCH, "").strip() != "0"


def strip_blank(node: Any) -> None:
    """Drop comments and whitespace-only text below ``node`` (halves xacro's work)."""
    for child in list(node.childNodes):
        if child.nodeType == child.COMMENT_NODE or (
            child.nodeType == child.TEXT_NODE and not child.data.strip()
        ):
            node.removeChild(child)
        elif child.nodeType == child.ELEMENT_NODE:
            strip_blank(child)


def to_etree(
    node: Any, parent: Any = None, constants: Sequence[Any] = (), copies: Copies | None = None
) -> Any:
    """The lxml copy of an expanded DOM element (comments and blank text dropped), with
    copies of the ``constants`` where their placeholders stand (counted by ``copies``)."""
    attrs = {name: str(a.value) for name, a in node._attrs.items()} if node._attrs else {}
    if parent is None:
        out = ET.Element(node.tagName, attrs)
    else:
        out = ET.SubElement(parent, node.tagName, attrs)
    last = None
    for child in node.childNodes:
        if child.nodeType == ELEMENT_NODE:
            if child.tagName == CONSTANT:
                index = int(child.getAttribute("index"))
                if copies is not None:
                    copies.take(index)
                last = copy.deepcopy(constants[index])
                out.append(last)
            else:
                last = to_etree(child, out, constants, copies)
        elif child.nodeType == TEXT_NODE and child.data.strip():
            _add_text(out, last, child.data)
    return out


class Copies:
    """Counts the elements of the constant parts copied into one expansion."""

    def __init__(self, sizes: Sequence[int], limit: int) -> None:
        self.sizes = sizes
        self.left = limit

    def take(self, index: int) -> None:
        self.left -= self.sizes[index]
        if self.left < 0:
            raise sandbox.SandboxError(
                f"the expansion makes more than {sandbox.MAX_ELEMENTS:,} elements"
            )

    @staticmethod
    def sizes_of(constants: Sequence[Any]) -> list[int]:
        """Number of elements of each constant part."""
        return [sum(1 for _ in c.iter()) for c in constants]


def _add_text(parent: Any, last: Any, text: str) -> None:
    """Append text to ``parent``'s content, after its child ``last`` (if any)."""
    if last is None:
        parent.text = (parent.text or "") + text
    else:
        last.tail = (last.tail or "") + text


def fold_constants(node: Any, constants: list[Any]) -> None:
    """Replace each largest constant element below ``node`` (no ``$`` in its attributes or
    text, no xacro element or attribute in it: xacro would only copy it) by a placeholder,
    and keep its lxml copy in ``constants``."""
    for child in list(node.childNodes):
        if child.nodeType != ELEMENT_NODE:
            continue
        if _is_constant(child):
            placeholder = child.ownerDocument.createElement(CONSTANT)
            placeholder.setAttribute("index", str(len(constants)))
            constants.append(to_etree(child))
            node.replaceChild(placeholder, child)
        else:
            fold_constants(child, constants)


def _is_constant(node: Any) -> bool:
    if node.tagName.startswith("xacro:") or node.tagName == CONSTANT:
        return False
    for name, attr in (node._attrs or {}).items():
        if name.startswith(("xacro:", "xmlns")) or "$" in attr.value:
            return False
    for child in node.childNodes:
        if child.nodeType == ELEMENT_NODE:
            if not _is_constant(child):
                return False
        elif child.nodeType != TEXT_NODE or "$" in child.data:
            return False
    return True


CONSTANT = "modrobot-constant"
"""Tag of the placeholders of constant elements."""
ELEMENT_NODE = xml.dom.Node.ELEMENT_NODE
TEXT_NODE = xml.dom.Node.TEXT_NODE
_plain_eval_text = xacro.eval_text


def _eval_text(text: Any, symbols: Any) -> Any:
    """``xacro.eval_text``, returning text without ``$`` (no expression, no substitution
    argument, no escape) as it is, as xacro's lexer does, without lexing it."""
    if isinstance(text, str) and "$" not in text:
        return text
    return _plain_eval_text(text, symbols)


@contextlib.contextmanager
def exclusive_xacro(
    constants: list[Any] | None = None,
    roots: Sequence[Path] | None = None,
    shortcuts: bool = True,
) -> Iterator[None]:
    """Exclusive use of xacro (which keeps its state in module globals), with module
    xacro sandboxed (:mod:`.sandbox`: files only below ``roots``, no environment, bounded
    values and work) and, if ``shortcuts``, the shortcuts in place: files that xacro
    parses meanwhile have the constant parts of their macros set aside in ``constants``
    (when given). Without ``shortcuts``, xacro's own parser reads the files (read
    through the sandbox) and its own ``eval_text`` runs."""
    with _LOCK:
        if roots is not None:
            sandbox.begin(roots)
        active, sandbox.STATE.active = sandbox.STATE.active, True
        if shortcuts:
            xacro.eval_text = _eval_text
            xacro.parse = lambda inp, filename=None: _parse(inp, filename, constants)
        else:
            xacro.parse = lambda inp, filename=None: _parse(inp, filename, shortcuts=False)
        xacro.safe_eval = sandbox.safe_eval
        xacro.eval_extension = _sandboxed_extension
        xacro.get_include_files = sandbox.get_include_files
        xacro.eval_all = _eval_all
        xacro.replace_node = _replace_node if shortcuts else sandbox.replace_node
        xacro._global_symbols = sandbox.GLOBAL_SYMBOLS
        try:
            yield
        finally:
            sandbox.STATE.active = active
            xacro.eval_text, xacro.parse = _plain_eval_text, _plain_parse
            xacro.safe_eval, xacro.eval_extension = _plain_safe_eval, _plain_extension
            xacro.get_include_files, xacro.eval_all = _plain_include_files, _plain_eval_all
            xacro.replace_node = _plain_replace_node
            xacro._global_symbols = _plain_global_symbols


_plain_safe_eval = xacro.safe_eval
_plain_extension = xacro.eval_extension
_plain_include_files = xacro.get_include_files
_plain_eval_all = xacro.eval_all
_plain_replace_node = xacro.replace_node
_plain_global_symbols = xacro._global_symbols
_sandboxed_extension = sandbox.make_eval_extension(_plain_extension)


def _eval_all(node: Any, macros: Any, symbols: Any) -> Any:
    """``xacro.eval_all``, each element evaluated counted (xacro calls it once per
    element, macro bodies and inserted blocks included) and the deadline checked."""
    state = sandbox.STATE
    state.elements -= 1
    if state.elements < 0:
        raise sandbox.refuse(f"the expansion makes more than {sandbox.MAX_ELEMENTS:,} elements")
    sandbox.check_time()
    return _plain_eval_all(node, macros, symbols)


_NODES_WITH_CHILDREN = (xml.dom.Node.ELEMENT_NODE, xml.dom.Node.ENTITY_REFERENCE_NODE)
"""minidom's ``_nodeTypes_with_children``: moving one clears the document's id cache."""


def _replace_node(node: Any, by: Any, content_only: bool = False) -> None:
    """xacro's ``replace_node`` (``node`` replaced by ``by``'s children, or removed),
    the same tree with the same links, by one splice of the parent's children instead
    of one linear search for each child moved. Other cases (whole nodes moved, a
    parent that is not an element, children that minidom would refuse or unpack) go
    xacro's way, the deadline checked (:func:`.sandbox.replace_node`)."""
    parent = node.parentNode
    if by is None or not content_only:
        sandbox.replace_node(node, by, content_only)
        return
    docs = by if isinstance(by, list) else [by]
    kids = [c for doc in docs for c in doc.childNodes]
    allowed = getattr(parent, "_child_node_types", ())
    if (
        parent.nodeType != xml.dom.Node.ELEMENT_NODE
        or any(doc is parent for doc in docs)
        or any(c.nodeType not in allowed for c in kids)
    ):
        sandbox.replace_node(node, by, content_only)
        return
    sandbox.check_time()
    siblings = parent.childNodes
    at = siblings.index(node)
    before, after = node.previousSibling, node.nextSibling
    clear = node.nodeType in _NODES_WITH_CHILDREN
    for doc in docs:
        if any(c.nodeType in _NODES_WITH_CHILDREN for c in doc.childNodes):
            xml.dom.minidom._clear_id_cache(doc)  # type: ignore[attr-defined]
            clear = True
        doc.childNodes[:] = []
    siblings[at : at + 1] = kids
    chain = [before, *kids, after]
    for left, right in itertools.pairwise(chain):
        if left is not None:
            left.nextSibling = right
        if right is not None:
            right.previousSibling = left
    for c in kids:
        c.parentNode = parent
    node.parentNode = node.previousSibling = node.nextSibling = None
    if clear:
        xml.dom.minidom._clear_id_cache(parent)  # type: ignore[attr-defined]


def prepare_macros(macros: Iterable[Any], constants: list[Any], shortcuts: bool = True) -> None:
    """Ready macro bodies for repeated calls: comments and blank text dropped, constant
    parts set aside in ``constants``, copies made by :class:`Template` (nothing without
    ``shortcuts``: xacro copies the bodies as they are)."""
    if not shortcuts:
        return
    for macro in macros:
        body = getattr(macro, "body", None)
        if body is not None:
            strip_blank(body)
            fold_constants(body, constants)
            if type(body) is xml.dom.minidom.Element:
                body.__class__ = Template


def _clone(node: Any, doc: Any) -> Any:
    """A deep copy of a DOM element, as ``cloneNode(deep=True)`` makes it (attributes with
    their namespaces, text), built without minidom's per-attribute bookkeeping."""
    Attr, Element = xml.dom.minidom.Attr, xml.dom.minidom.Element
    out: Any = Element(node.tagName, node.namespaceURI, node.prefix)
    out.ownerDocument = doc
    if node._attrs:
        attrs, attrs_ns = {}, {}
        for name, a in node._attrs.items():
            b: Any = Attr(name, a.namespaceURI, a.localName, a.prefix)
            b.ownerDocument = doc
            b._value = b.childNodes[0].data = a._value
            b.ownerElement = out
            attrs[name] = b
            attrs_ns[(b.namespaceURI, b.localName)] = b
        out._attrs, out._attrsNS = attrs, attrs_ns
    previous = None
    for child in node.childNodes:
        if child.nodeType == ELEMENT_NODE:
            copy = _clone(child, doc)
        elif child.nodeType == TEXT_NODE:
            copy = xml.dom.minidom.Text()
            copy.data = child.data
            copy.ownerDocument = doc
        else:
            copy = child.cloneNode(True)
        copy.parentNode = out
        copy.previousSibling = previous
        copy.nextSibling = None
        if previous is not None:
            previous.nextSibling = copy
        out.childNodes.append(copy)
        previous = copy
    return out


class Template(xml.dom.minidom.Element):
    """A macro body: an element whose deep copies are made by :func:`_clone`."""

    __slots__ = ()

    def cloneNode(self, deep: bool) -> Any:  # noqa: N802 (minidom API)
        return _clone(self, self.ownerDocument) if deep else super().cloneNode(deep)


_plain_parse = xacro.parse
_PARSER = ET.XMLParser(load_dtd=False, no_network=True)
_XMLNS = "http://www.w3.org/2000/xmlns/"
_XML_PREFIXES = {"http://www.w3.org/XML/1998/namespace": "xml"}


def _parse(
    inp: Any,
    filename: str | None = None,
    constants: list[Any] | None = None,
    shortcuts: bool = True,
) -> Any:
    """``xacro.parse`` of a file, in the sandbox (an allowed file, read bounded): the DOM
    minidom's parser builds, from lxml's parser (ten times faster), with the constant
    parts of macro bodies set aside in ``constants`` (if given). Anything out of the
    ordinary (an XML error, a document type declaration, CDATA sections), and every file
    without ``shortcuts``, goes to minidom's own parser, for its results and its
    messages."""
    if inp is not None or filename is None:
        return _plain_parse(inp, filename)
    path = os.path.join(xacro.root_dir, filename)  # noqa: PTH118 (as xacro.parse does)
    sandbox.allowed(path)
    if not os.path.isfile(path):  # noqa: PTH113  # as xacro says it (an optional include is skipped)
        if xacro.filestack:
            xacro.filestack.pop()
        error = FileNotFoundError(2, "No such file or directory", path)
        raise xacro.XacroException(f"{error.strerror}: {path}", exc=error)
    data = sandbox.read_file(path)
    if shortcuts and b"<![CDATA[" not in data:
        doc = dom_of(data, constants)
        if doc is not None:
            return doc
    return _plain_parse(io.BytesIO(data), None)


def dom_of(data: bytes, constants: list[Any] | None = None) -> Any:
    """The minidom document of XML ``data``, or ``None`` where lxml's reading of it may
    differ from minidom's."""
    try:
        root = ET.fromstring(data, _PARSER)
    except ET.XMLSyntaxError:
        return None
    if root.getroottree().docinfo.doctype:
        return None
    # Namespaces declared below the root are rare: only then ask lxml for each element's.
    nested = data.count(b"xmlns") > len(root.nsmap)
    builder = _DomBuilder(nested, None if nested else constants, root)
    doc = builder.doc
    try:
        for node in root.itersiblings(preceding=True):
            doc.insertBefore(builder.node(node, {}, False), doc.firstChild)
        doc.appendChild(builder.element(root, {}, False))
        for node in root.itersiblings():
            doc.appendChild(builder.node(node, {}, False))
    except _Unusual:
        return None
    return doc


class _Unusual(Exception):
    """A node :class:`_DomBuilder` leaves to minidom's parser."""


class _DomBuilder:
    """Builds the DOM that ``xml.dom.expatbuilder``'s namespace-aware builder makes, from
    an lxml tree: the same nodes, names, namespaces and attributes. With ``constants``,
    the constant elements inside macros are placeholders, their lxml copies kept there."""

    def __init__(self, nested_namespaces: bool, constants: list[Any] | None, root: Any) -> None:
        self.doc = xml.dom.minidom.Document()
        self.nested_namespaces = nested_namespaces
        self.constants = constants
        self.variable: set[Any] = set()
        """Elements that are not constant: the proxies are kept alive, so lxml hands out
        the same ones again and membership holds."""
        if constants is not None:
            for node in root.iter():
                if _changes(node):
                    self._mark(node if type(node) is ET._Element else node.getparent())
                if node.tail and "$" in node.tail:
                    self._mark(node.getparent())
        self.nsmap: dict[str | None, str] = {}

    def _mark(self, el: Any) -> None:
        """Mark ``el`` and its ancestors variable."""
        while el is not None and el not in self.variable:
            self.variable.add(el)
            el = el.getparent()

    def node(self, node: Any, nsmap: dict[str | None, str], in_macro: bool) -> Any:
        if isinstance(node, ET._Comment):
            return self.doc.createComment(node.text or "")
        if isinstance(node, ET._ProcessingInstruction):
            return self.doc.createProcessingInstruction(node.target, node.text or "")
        if isinstance(node, ET._Element) and isinstance(node.tag, str):
            return self.element(node, nsmap, in_macro)
        raise _Unusual  # an entity reference

    def text(self, data: str) -> Any:
        node = xml.dom.minidom.Text()
        node.data = data
        node.ownerDocument = self.doc
        return node

    def element(self, el: Any, parent_nsmap: dict[str | None, str] | None, in_macro: bool) -> Any:
        Attr, doc = xml.dom.minidom.Attr, self.doc
        tag = el.tag
        if tag[0] == "{":
            uri, local = tag[1:].split("}", 1)
            prefix = el.prefix
            qname = f"{prefix}:{local}" if prefix else local
            out: Any = xml.dom.minidom.Element(qname, uri, prefix, local)
            in_macro = in_macro or qname == "xacro:macro"
        else:
            out = xml.dom.minidom.Element(tag)
        out.ownerDocument = doc
        attrs: dict[str, Any] = {}
        attrs_ns: dict[tuple[str | None, str], Any] = {}
        if parent_nsmap is None:  # the root's declarations are every element's namespaces
            nsmap = self.nsmap
        else:
            nsmap = el.nsmap
            for ns_prefix, ns_uri in nsmap.items():
                if parent_nsmap.get(ns_prefix) == ns_uri:
                    continue
                if ns_prefix:
                    a: Any = Attr(f"xmlns:{ns_prefix}", _XMLNS, ns_prefix, "xmlns")
                else:
                    a = Attr("xmlns", _XMLNS, "xmlns", None)
                a._value = a.childNodes[0].data = ns_uri
                a.ownerDocument, a.ownerElement = doc, out
                attrs[a.name] = attrs_ns[(_XMLNS, a.localName)] = a
            if not self.nested_namespaces:
                self.nsmap = nsmap
        for key, value in el.attrib.items():
            if key[0] == "{":
                a_uri, a_local = key[1:].split("}", 1)
                a_prefix = _XML_PREFIXES.get(a_uri) or next(
                    (p for p, u in nsmap.items() if p and u == a_uri), None
                )
                if a_prefix is None:
                    raise _Unusual
                a = Attr(f"{a_prefix}:{a_local}", a_uri, a_local, a_prefix)
            else:
                a_uri, a_local = None, key
                a = Attr(key, None, key, None)
            a._value = a.childNodes[0].data = value
            a.ownerDocument, a.ownerElement = doc, out
            attrs[a.name] = attrs_ns[(a_uri, a_local)] = a
        if attrs:
            out._attrs, out._attrsNS = attrs, attrs_ns
        children = out.childNodes
        if el.text:
            children.append(self.text(el.text))
        child_nsmap = nsmap if self.nested_namespaces else None
        fold = in_macro and self.constants is not None
        for node in el:
            if type(node) is not ET._Element:
                children.append(self.node(node, nsmap, in_macro))
            elif fold and node not in self.variable:
                children.append(self.placeholder(node))
            else:
                children.append(self.element(node, child_nsmap, in_macro))
            if node.tail:
                children.append(self.text(node.tail))
        previous = None
        for child in children:
            child.parentNode = out
            child.previousSibling = previous
            if previous is not None:
                previous.nextSibling = child
            previous = child
        return out

    def placeholder(self, el: Any) -> Any:
        """The placeholder of a constant element; its copy as :func:`to_etree` makes it."""
        assert self.constants is not None
        out: Any = xml.dom.minidom.Element(CONSTANT)
        out.ownerDocument = self.doc
        index: Any = xml.dom.minidom.Attr("index", None, "index", None)
        index._value = index.childNodes[0].data = str(len(self.constants))
        index.ownerDocument, index.ownerElement = self.doc, out
        out._attrs, out._attrsNS = {"index": index}, {(None, "index"): index}
        self.constants.append(_stripped_copy(el))
        return out


def _changes(node: Any) -> bool:
    """Whether xacro may change this node of an lxml tree, apart from its tail: a
    namespaced element (``xacro:...``) or attribute, a ``$`` in an attribute or the text,
    a processing instruction, an element named as the placeholders are."""
    if type(node) is not ET._Element:
        return not isinstance(node, ET._Comment)
    if node.tag[0] == "{" or node.tag == CONSTANT or (node.text and "$" in node.text):
        return True
    return any(key[0] == "{" or "$" in value for key, value in node.attrib.items())


def _stripped_copy(el: Any) -> Any:
    """``el`` as :func:`to_etree` turns its DOM into lxml: comments and blank text
    dropped."""
    out = copy.deepcopy(el)
    out.tail = None
    for node in out.iter():
        if type(node) is not ET._Element:
            return _copy_without_comments(el)
        if node.text is not None and not node.text.strip():
            node.text = None
        if node is not out and node.tail is not None and not node.tail.strip():
            node.tail = None
    return out


def _copy_without_comments(el: Any) -> Any:
    out = ET.Element(el.tag, dict(el.attrib))
    if el.text and el.text.strip():
        out.text = el.text
    last = None
    for child in el:
        if type(child) is ET._Element:
            last = _copy_without_comments(child)
            out.append(last)
        if child.tail and child.tail.strip():
            _add_text(out, last, child.tail)
    return out
