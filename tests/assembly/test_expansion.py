"""xacro expansion: real xacro, parameters passed through the DOM API, cached by content."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from modrobot import Assembly, Catalog
from modrobot.assembly.xacro.expansion import Expander, cache_dir, clear_cache
from modrobot.errors import ParameterError, SpecError, XacroError
from modrobot.modules.catalog import builtin_catalog_path
from modrobot.modules.parameters import Parameter

LABEL_MODULE = """name: labelled
kind: link
description: A tube whose visual material is named by a text parameter.
connectors:
  in: {role: input, link: tube, type: iso_flange, size: 63, gender: female}
  out: {role: output, link: tip, type: iso_flange, size: 63, gender: male}
parameters:
  label: {type: string, default: plain, description: Material name.}
  length: {type: float, default: 0.1, range: [0.01, 1.0], unit: m, description: Length.}
"""
LABEL_XACRO = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="labelled" params="label length">
    <link name="tube">
      <inertial>
        <mass value="0.1"/>
        <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
      </inertial>
      <visual><geometry><cylinder radius="0.02" length="${length}"/></geometry>
        <material name="${label}"><color rgba="1 0 0 1"/></material></visual>
    </link>
    <link name="tip"/>
    <joint name="tip_mount" type="fixed"><parent link="tube"/><child link="tip"/>
      <origin xyz="0 0 ${length}"/></joint>
  </xacro:macro>
</robot>
"""


@pytest.fixture()
def labelled(tmp_path: Path) -> Catalog:
    folder = tmp_path / "labelled"
    folder.mkdir()
    (folder / "module.yaml").write_text(LABEL_MODULE)
    (folder / "labelled.urdf.xacro").write_text(LABEL_XACRO)
    return Catalog([tmp_path])


def _arm(label: object) -> list:
    return ["fixed_base", {"module": "labelled", "label": label}, "tool_flange"]


@pytest.mark.parametrize(
    "text",
    [
        "${__import__('os').system('touch /tmp/modrobot_pwned')}",
        '"/><link name="evil"/><x a="',
        "$(env HOME)",
        "]]><!--",
    ],
)
def test_text_values_reach_the_urdf_literally(labelled: Catalog, text: str) -> None:
    """A text parameter holding xacro code or XML markup comes out as plain text: no code
    runs, no element is injected."""
    asm = Assembly.from_modules(_arm(text), catalog=labelled)
    urdf = asm.urdf.text
    from lxml import etree

    root = etree.fromstring(urdf.encode())
    names = [m.get("name") for m in root.iter("material")]
    assert f"labelled1_{text}" in names
    assert root.find(".//link[@name='evil']") is None
    assert not Path("/tmp/modrobot_pwned").exists()


def test_code_in_a_number_parameter_is_refused_before_xacro(labelled: Catalog) -> None:
    """A float parameter given text (an expression) is a type error, not an expression."""
    with pytest.raises(ParameterError, match=r"expected a number in .* got text"):
        Assembly.from_modules(
            ["fixed_base", {"module": "labelled", "length": "${1/0}"}, "tool_flange"],
            catalog=labelled,
        )


def test_an_id_cannot_carry_markup() -> None:
    """Instance ids are identifiers, so names in the URDF cannot break out of attributes."""
    with pytest.raises(SpecError, match="expected an identifier"):
        Assembly.from_modules(
            ["fixed_base", {"module": "link", "id": 'x"/><link name="y'}, "tool_flange"]
        )


def test_expansions_are_cached_by_content(catalog: Catalog) -> None:
    """The same module and arguments expand once; new arguments expand again."""
    exp = Expander(use_cache=True)
    joint = catalog.get("scara_joint")
    a = exp.fragment(joint, {"yaw": "0.5"})
    b = exp.fragment(joint, {"yaw": "0.5"})
    assert a is b and exp.expansions <= 1
    c = exp.fragment(joint, {"yaw": "0.25"})
    assert c.key != a.key


def test_disk_cache_serves_a_new_process_and_can_be_cleared(catalog: Catalog) -> None:
    """Expansions land on disk; a fresh expander reads them instead of running xacro;
    clearing removes them."""
    joint = catalog.get("scara_joint")
    first = Expander(use_cache=True)
    first.fragment(joint, {"yaw": "0.123"})
    assert any(cache_dir().rglob("*.urdf"))
    second = Expander(use_cache=True)
    frag = second.fragment(joint, {"yaw": "0.123"})
    assert second.expansions == 0 and frag.root == "motor"
    assert clear_cache() >= 1
    assert not any(cache_dir().rglob("*.urdf"))


# (case, how the cache entry is spoiled): each is a miss, expanded again, never an error
SPOILED_ENTRIES: list[tuple[str, str]] = [
    ("an entry larger than the limit (sparse)", "huge"),
    ("an entry that is /dev/zero", "zero"),
    ("an entry that is a named pipe", "fifo"),
    ("an entry that is a folder", "folder"),
    ("an entry that is not UTF-8", "latin"),
    ("an entry that is not XML", "garbage"),
    ("an entry that is XML but no fragment", "wrong"),
    ("an empty entry", "empty"),
]


@pytest.mark.parametrize(("case", "spoil"), SPOILED_ENTRIES, ids=[c[0] for c in SPOILED_ENTRIES])
def test_a_spoiled_cache_entry_is_a_miss(
    catalog: Catalog, case: str, spoil: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A cache entry is read bounded (at most MAX_CACHE_BYTES + 1 bytes, regular files
    only): a corrupt or oversized one is expanded again, not an error nor an endless read."""
    from modrobot.assembly.xacro.expansion import MAX_CACHE_BYTES

    monkeypatch.setenv("MODROBOT_CACHE_DIR", str(tmp_path / "cache"))  # spoiled: its own

    joint = catalog.get("scara_joint")
    args = {"yaw": f"0.{abs(hash(spoil)) % 10**6}"}
    before = set(cache_dir().rglob("*.urdf"))
    good = Expander(use_cache=True).fragment(joint, args)
    (entry,) = set(cache_dir().rglob("*.urdf")) - before
    entry.unlink()
    if spoil == "huge":
        with entry.open("wb") as f:
            f.truncate(MAX_CACHE_BYTES + 1)
    elif spoil == "zero":
        entry.symlink_to("/dev/zero")
    elif spoil == "fifo":
        os.mkfifo(entry)
    elif spoil == "folder":
        entry.mkdir()
    else:
        data = {"latin": "<robot>\xe9</robot>".encode("latin-1"), "garbage": b"<robot><link",
                "wrong": b"<robot><frob/></robot>", "empty": b""}[spoil]  # fmt: skip
        entry.write_bytes(data)
    again = Expander(use_cache=True)
    frag = again.fragment(joint, args)
    assert again.expansions == 1 and frag.key == good.key and frag.root == good.root


def test_no_cache_switch(catalog: Catalog, monkeypatch: pytest.MonkeyPatch) -> None:
    """MODROBOT_NO_CACHE=1 runs xacro every time and writes nothing to disk."""
    monkeypatch.setenv("MODROBOT_NO_CACHE", "1")
    clear_cache()

    def entries() -> set[Path]:  # what clear_cache leaves (a spoiled entry) is no write
        return set(cache_dir().rglob("*.urdf")) if cache_dir().exists() else set()

    before = entries()
    exp = Expander()
    joint = catalog.get("scara_joint")
    exp.fragment(joint, {"yaw": "0.7"})
    exp.fragment(joint, {"yaw": "0.7"})
    assert exp.expansions == 2
    assert entries() == before


def test_changed_module_files_change_the_key(tmp_path: Path, labelled: Catalog) -> None:
    """Editing a module's xacro gives new cache keys: no stale expansion is served."""
    before = (
        Expander(use_cache=True)
        .fragment(labelled.get("labelled"), {"label": "a", "length": "0.1"})
        .key
    )
    xacro_file = labelled.get("labelled").xacro_path
    xacro_file.write_text(LABEL_XACRO.replace('radius="0.02"', 'radius="0.03"'))
    edited = Catalog([xacro_file.parent.parent])
    after = (
        Expander(use_cache=True)
        .fragment(edited.get("labelled"), {"label": "a", "length": "0.1"})
        .key
    )
    assert before != after


def _including(tmp_path: Path, radius: str) -> Catalog:
    """The labelled module, its radius read from an included file of properties."""
    folder = tmp_path / "labelled"
    folder.mkdir(exist_ok=True)
    (folder / "module.yaml").write_text(LABEL_MODULE)
    (folder / "props.xacro").write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro">'
        f'<xacro:property name="radius" value="{radius}"/></robot>'
    )
    (folder / "labelled.urdf.xacro").write_text(
        LABEL_XACRO.replace(
            '<xacro:macro name="labelled"',
            '<xacro:include filename="props.xacro"/>\n  <xacro:macro name="labelled"',
        ).replace('radius="0.02"', 'radius="${radius}"')
    )
    return Catalog([tmp_path])


def _radius(frag: Any) -> str:
    return str(frag.element.find(".//cylinder").get("radius"))


def test_an_edited_included_file_changes_the_key(tmp_path: Path) -> None:
    """Included files are hashed once per process, yet an edit of one (even one keeping
    its size, within the same second) gives a new key and a new expansion."""
    module = _including(tmp_path, "0.02").get("labelled")
    args = {"label": "a", "length": "0.1"}
    before = Expander(use_cache=True).fragment(module, args)
    assert _radius(before) == "0.02"
    props = module.path / "props.xacro"
    stat = props.stat()
    props.write_text(props.read_text().replace("0.02", "0.03"))  # the same size
    os.utime(props, ns=(stat.st_atime_ns, stat.st_mtime_ns))  # and the same mtime
    after = Expander(use_cache=True).fragment(module, args)
    assert after.key != before.key and _radius(after) == "0.03"


def test_included_files_are_read_once_per_process(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """New expanders (and modules) digest an unchanged included file without reading it."""
    from modrobot.assembly.xacro import expansion

    module = _including(tmp_path, "0.02").get("labelled")
    Expander(use_cache=True).fragment(module, {"label": "a", "length": "0.1"})
    reads: list[str] = []
    plain = expansion.read_bounded

    def counted(path: Any, *args: Any, **kwargs: Any) -> bytes:
        reads.append(str(path))
        return plain(path, *args, **kwargs)

    monkeypatch.setattr(expansion, "read_bounded", counted)
    for length in ("0.2", "0.3"):
        Expander(use_cache=True).fragment(module, {"label": "a", "length": length})
    assert not any(r.endswith("props.xacro") for r in reads)


def test_xacro_errors_name_the_module_file(tmp_path: Path) -> None:
    """A macro that fails in xacro is reported with the module and its file."""
    folder = tmp_path / "broken"
    folder.mkdir()
    (folder / "module.yaml").write_text(LABEL_MODULE.replace("labelled", "broken"))
    (folder / "broken.urdf.xacro").write_text(
        LABEL_XACRO.replace("labelled", "broken").replace("${length}", "${length / undefined}")
    )
    with pytest.raises(XacroError, match=r"broken.urdf.xacro: xacro expansion of module 'broken'"):
        Assembly.from_modules(
            ["fixed_base", "broken", "tool_flange"], catalog=Catalog([tmp_path])
        ).to_urdf()


def test_macro_parameters_must_match_the_metadata(tmp_path: Path) -> None:
    """A macro whose parameters differ from module.yaml's is a catalog error."""
    from modrobot.errors import CatalogError

    folder = tmp_path / "mismatch"
    folder.mkdir()
    (folder / "module.yaml").write_text(LABEL_MODULE.replace("labelled", "mismatch"))
    (folder / "mismatch.urdf.xacro").write_text(
        LABEL_XACRO.replace("labelled", "mismatch").replace(
            'params="label length"', 'params="label length width:=1"'
        )
    )
    with pytest.raises(CatalogError, match="takes parameters"):
        Assembly.from_modules(
            ["fixed_base", "mismatch", "tool_flange"], catalog=Catalog([tmp_path])
        ).to_urdf()


def test_parameter_declarations_format_every_type() -> None:
    """Every parameter type has a xacro text form (vectors space-separated)."""
    assert Parameter("v", "vector3", (0, 0, 1)).to_xacro((0.0, 0.5, 1.0)) == "0 0.5 1"
    assert Parameter("b", "bool", False).to_xacro(True) == "true"
    assert Parameter("n", "int", 1).to_xacro(3) == "3"
    assert os.sep not in Parameter("c", "choice", "a", choices=("a",)).to_xacro("a")


def _canonical(root: object) -> bytes:
    """An element as canonical XML, without comments and blank text."""
    from lxml import etree

    tree = etree.fromstring(etree.tostring(root))
    for comment in tree.xpath("//comment()"):
        comment.getparent().remove(comment)
    for element in tree.iter():
        if element.text is not None and not element.text.strip():
            element.text = None
        if element.tail is not None and not element.tail.strip():
            element.tail = None
    return etree.tostring(tree, method="c14n")


def _plain_xacro(module: Any, args: dict[str, str]) -> Any:
    """xacro's own ``process_doc`` of a document that includes the module and calls its
    macro with ``args``, as lxml."""
    import xml.dom.minidom

    import xacro
    from lxml import etree

    from modrobot.assembly.xacro.expansion import XACRO_ARGS, XACRO_NS

    doc = xml.dom.minidom.Document()
    robot = doc.createElement("robot")
    robot.setAttribute("xmlns:xacro", XACRO_NS)
    doc.appendChild(robot)
    include = doc.createElement("xacro:include")
    include.setAttribute("filename", str(module.xacro_path))
    robot.appendChild(include)
    call = doc.createElement(f"xacro:{module.macro}")
    for key, value in args.items():
        call.setAttribute(key, value)
    robot.appendChild(call)
    xacro.init_stacks(str(module.xacro_path))
    try:
        xacro.process_doc(doc, mappings=dict(XACRO_ARGS))
    finally:
        xacro.substitution_args_context["arg"] = {}
    plain = etree.fromstring(doc.documentElement.toxml().encode())
    plain.attrib.pop("{http://www.w3.org/2000/xmlns/}xacro", None)
    return plain


def _assert_expands_as_plain_xacro(module: Any, shortcuts: bool = True) -> None:
    """Every shortcut of the expander (the xacro file read by lxml, constant parts set
    aside, bodies copied by its own clone, text without ``$`` not lexed) gives what xacro
    itself gives: at the module's defaults and at other values of every parameter. With
    ``shortcuts=False`` the expander's plain paths (xacro's own, sandboxed) give it too."""
    defaults = {p.name: p.to_xacro(p.coerce(p.default, "test")) for p in module.parameters}
    variants = [defaults]
    for p in module.parameters:
        if p.range is None:
            continue
        low, high = p.range
        if p.type == "float":
            variants.append({**defaults, p.name: p.to_xacro(low + 0.37 * (high - low))})
        elif p.type == "int":
            variants += [{**defaults, p.name: p.to_xacro(int(v))} for v in (low, high)]
    exp = Expander(use_cache=False, shortcuts=shortcuts)
    for args in variants:
        ours = exp._expand(module, exp._library(module), args)
        assert _canonical(ours) == _canonical(_plain_xacro(module, args)), args


SHORTCUTS = pytest.mark.parametrize("shortcuts", [True, False], ids=["shortcuts", "no-shortcuts"])


@SHORTCUTS
@pytest.mark.parametrize("name", Catalog.default().names())
def test_expansion_equals_plain_xacro(name: str, shortcuts: bool) -> None:
    """Every catalog module expands as plain xacro expands it, with the shortcuts and
    without them (``MODROBOT_XACRO_SHORTCUTS=0``)."""
    _assert_expands_as_plain_xacro(Catalog.default().get(name), shortcuts)


def test_the_switch_turns_the_shortcuts_off(
    catalog: Catalog, monkeypatch: pytest.MonkeyPatch
) -> None:
    """MODROBOT_XACRO_SHORTCUTS=0 (read at each expansion) gives libraries without constant
    parts set aside nor lean copies, xacro's own eval_text and parser while it runs, and
    cache entries of their own; the result is the same fragment."""
    import xacro

    from modrobot.assembly.xacro import shortcuts as sc

    monkeypatch.delenv("MODROBOT_XACRO_SHORTCUTS", raising=False)
    joint = catalog.get("scara_joint")
    exp = Expander(use_cache=True)
    on = exp.fragment(joint, {"yaw": "0.31"})
    assert exp._library(joint).shortcuts and exp._library(joint).constants
    seen: list[tuple[Any, Any]] = []
    plain_eval_all = sc._plain_eval_all

    def spy(node: Any, macros: Any, symbols: Any) -> Any:
        seen.append((xacro.eval_text, xacro.parse))
        return plain_eval_all(node, macros, symbols)

    monkeypatch.setattr(sc, "_plain_eval_all", spy)
    monkeypatch.setenv("MODROBOT_XACRO_SHORTCUTS", "0")
    off = exp.fragment(joint, {"yaw": "0.31"})
    lib = exp._library(joint)
    assert not lib.shortcuts and lib.constants == []
    assert all(type(m.body) is not sc.Template for m in lib.macros.values())
    assert seen and all(e is sc._plain_eval_text for e, _ in seen)
    assert off.key != on.key and exp.expansions == 2
    assert _canonical(off.element) == _canonical(on.element)
    monkeypatch.setenv("MODROBOT_XACRO_SHORTCUTS", "1")
    assert exp.fragment(joint, {"yaw": "0.31"}) is on


TRICKY_MODULE = """name: tricky
kind: link
description: A module whose macro uses what xacro offers.
connectors:
  in: {role: input, link: tube, type: iso_flange, size: 63, gender: female}
  out: {role: output, link: tip, type: iso_flange, size: 63, gender: male}
parameters:
  length: {type: float, default: 0.1, range: [0.01, 1.0], unit: m, description: Length.}
  flag: {type: int, default: 1, range: [0, 1], description: Whether to add a collision.}
"""
TRICKY_XACRO = """<?xml version="1.0"?>
<!-- before the root -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="w" value="0.02"/>
  <xacro:property name="block"><origin xyz="0 0 0.5" rpy="0 0 0"/></xacro:property>
  <xacro:macro name="solid" params="name *origin">
    <visual name="${name}"><xacro:insert_block name="origin"/>
      <geometry><box size="${w} ${w} ${w}"/></geometry></visual>
  </xacro:macro>
  <xacro:macro name="tricky" params="length flag">
    <link name="tube">
      <!-- a comment with ${length} in it -->
      <inertial>
        <mass value="0.1"/> <!-- a comment inside a constant part -->
        <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
      </inertial>
      <xacro:solid name="a"><origin xyz="0 0 ${length / 2}"/></xacro:solid>
      <xacro:solid name="b"><origin xyz="0 0 0"/></xacro:solid>
      <xacro:solid name="c"><xacro:insert_block name="block"/></xacro:solid>
      <xacro:if value="${flag}">
        <collision><geometry><sphere radius="0.01"/></geometry></collision>
      </xacro:if>
      <xacro:unless value="${flag}">
        <collision><geometry><sphere radius="0.02"/></geometry></collision>
      </xacro:unless>
    </link>
    <link name="tip"><visual><geometry><cylinder radius="0.01" length="0.02"/></geometry>
      <material name="m"><color rgba="1 0 0 1"/> tail ${length}</material></visual>
      <note><text>${length * 3}</text></note></link>
    <joint name="tip_mount" type="fixed"><parent link="tube"/><child link="tip"/>
      <origin xyz="0 0 ${length}"/></joint>
    <xacro:element xacro:name="joint" name="extra" type="fixed">
      <parent link="tip"/><child link="tip2"/></xacro:element>
    <link name="tip2"><xacro:attribute name="note" value="twice ${length * 2}"/></link>
  </xacro:macro>
</robot>
<!-- after the root -->
"""


@SHORTCUTS
def test_a_macro_using_what_xacro_offers_expands_as_plain_xacro(
    tmp_path: Path, shortcuts: bool
) -> None:
    """Properties, blocks, conditionals, xacro:element and xacro:attribute, comments in
    constant parts: the shortcuts change nothing (nor do the plain paths)."""
    folder = tmp_path / "tricky"
    folder.mkdir()
    (folder / "module.yaml").write_text(TRICKY_MODULE)
    (folder / "tricky.urdf.xacro").write_text(TRICKY_XACRO)
    _assert_expands_as_plain_xacro(Catalog([tmp_path]).get("tricky"), shortcuts)


def _dom_signature(node: Any) -> tuple[Any, ...]:
    """Everything xacro may read from a DOM node, recursively."""
    attrs: tuple[Any, ...] = ()
    if node.nodeType == node.ELEMENT_NODE:
        attrs = tuple(
            (a.name, a.namespaceURI, a.localName, a.prefix, a.value, a.ownerElement is node)
            for a in node.attributes.values()
        )
        attrs += tuple(sorted((str(k), v.name) for k, v in (node._attrsNS or {}).items()))
    return (
        node.nodeType,
        node.nodeName,
        getattr(node, "namespaceURI", None),
        getattr(node, "prefix", None),
        getattr(node, "localName", None),
        getattr(node, "data", None),
        attrs,
        tuple(_dom_signature(c) for c in node.childNodes),
    )


EXOTIC_XML = {
    "namespaces": """<?xml version="1.0"?>
<!-- before the root -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" xmlns="urn:default" xml:lang="en">
  <?pi some data?>
  <xacro:macro name="m" params="a:=1">
    <link name="l" xacro:attr="x">text &amp; more <b/> tail</link>
  </xacro:macro>
  <other:thing xmlns:other="urn:other" other:key="v"><inner/></other:thing>
</robot>
<!-- after the root -->
""",
    "cdata": "<robot><link><![CDATA[raw <text>]]></link></robot>",
    "malformed": "<robot><link></robot>",
    "doctype": '<!DOCTYPE robot [<!ENTITY e "value">]><robot name="&e;"/>',
    "tricky": TRICKY_XACRO,
}


@pytest.mark.parametrize(
    "source",
    [*sorted(p.name for p in builtin_catalog_path().rglob("*.xacro")), *EXOTIC_XML],
)
def test_xacro_files_read_by_lxml_give_minidoms_document(source: str, tmp_path: Path) -> None:
    """Without constants set aside, the lxml reading of a xacro file is the DOM minidom's
    parser builds (every node, name, namespace and attribute), or is left to xacro's own
    parser, which then fails as it would have."""
    import xml.dom.minidom

    from modrobot.assembly.xacro.shortcuts import _parse

    if source in EXOTIC_XML:
        path = tmp_path / f"{source}.xacro"
        path.write_text(EXOTIC_XML[source])
    else:
        path = next(builtin_catalog_path().rglob(source))
    try:
        expected = _dom_signature(xml.dom.minidom.parse(str(path)))
    except Exception as e:
        with pytest.raises(type(e)):
            _parse(None, str(path))
        return
    assert _dom_signature(_parse(None, str(path))) == expected


SANDBOX_CASES = {
    "include outside": '<xacro:include filename="{outside}"/>',
    "load_yaml outside": "${{xacro.load_yaml('{outside}')['a']}}",
    "environment": "$(env HOME)",
    "dunder": "${{().__class__}}",
}
"""A top-level include, or the value of an attribute in the macro's body."""


@SHORTCUTS
@pytest.mark.parametrize("case", SANDBOX_CASES)
def test_the_sandbox_holds_with_and_without_the_shortcuts(
    tmp_path: Path, case: str, shortcuts: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Files outside the module, the environment and interpreter internals are refused
    the same way with MODROBOT_XACRO_SHORTCUTS=0 (tests/hostile/test_xacro.py has every
    case; scripts/check-xacro-versions runs it with the switch off)."""
    monkeypatch.setenv("MODROBOT_XACRO_SHORTCUTS", "1" if shortcuts else "0")
    outside = tmp_path / "outside.xacro"
    outside.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro"/>\n')
    (tmp_path / "outside.yaml").write_text("a: 1\n")
    if case == "load_yaml outside":
        outside = tmp_path / "outside.yaml"
    folder = tmp_path / "cat" / "labelled"
    folder.mkdir(parents=True)
    (folder / "module.yaml").write_text(LABEL_MODULE)
    text = SANDBOX_CASES[case].format(outside=outside)
    if text.startswith("<"):
        xacro_text = LABEL_XACRO.replace("<xacro:macro", f"{text}\n  <xacro:macro", 1)
    else:
        xacro_text = LABEL_XACRO.replace('name="${label}"', f'name="{text}"')
    (folder / "labelled.urdf.xacro").write_text(xacro_text)
    catalog = Catalog([tmp_path / "cat"])
    exp = Expander(use_cache=False)
    with pytest.raises(XacroError, match="refused"):
        exp.fragment(catalog.get("labelled"), {"label": "a", "length": "0.1"})


def _links(node: Any) -> list[tuple[str, Any, Any, Any]]:
    """Every node below ``node`` with its parent and siblings (by identity), in order."""
    out = []
    for i, c in enumerate(node.childNodes):
        prev = node.childNodes[i - 1] if i else None
        nxt = node.childNodes[i + 1] if i + 1 < len(node.childNodes) else None
        assert c.parentNode is node and c.previousSibling is prev and c.nextSibling is nxt
        out.append((c.toxml(), c.parentNode.nodeName, prev is None, nxt is None))
        out += _links(c)
    return out


@pytest.mark.parametrize("where", ["first", "middle", "last", "alone"])
@pytest.mark.parametrize("body", ["children", "empty", "itself", "two bodies"])
def test_a_macro_result_takes_the_calls_place_as_in_xacro(where: str, body: str) -> None:
    """The shortcut that splices a macro call's result into its parent leaves the tree
    xacro's own ``replace_node`` leaves: the same children, every parent and sibling link
    set, the moved nodes gone from the bodies and the call detached."""
    import xml.dom.minidom

    from xacro.xmlutils import replace_node as plain

    from modrobot.assembly.xacro.shortcuts import _replace_node

    def tree() -> tuple[Any, Any, Any]:
        around = {
            "first": "<call/>tail<b/>",
            "middle": "<a/> text <call/><b/>",
            "last": "<a/><call/>",
            "alone": "<call/>",
        }[where]
        doc = xml.dom.minidom.parseString(
            f"<robot><parent>{around}</parent>"
            "<body> lead <x><y/></x><!-- note --><z/> end </body><more><w/>text</more></robot>"
        )
        parent, bodies = doc.getElementsByTagName("parent")[0], []
        call = parent.getElementsByTagName("call")[0]
        if body == "itself":
            call.appendChild(doc.createElement("inside"))
            call.appendChild(doc.createTextNode(" t "))
            by: Any = call
        elif body == "empty":
            by = doc.createElement("body")
        else:
            bodies = [doc.getElementsByTagName("body")[0]]
            if body == "two bodies":
                bodies.append(doc.getElementsByTagName("more")[0])
            by = bodies if len(bodies) > 1 else bodies[0]
        return doc, call, by

    results = []
    for replace in (plain, _replace_node):
        doc, call, by = tree()
        replace(call, by=by, content_only=True)
        assert call.parentNode is None and call.previousSibling is call.nextSibling is None
        for b in by if isinstance(by, list) else [by]:
            if b is not call:
                assert b.childNodes == [] and b.firstChild is None
        results.append((doc.documentElement.toxml(), _links(doc.documentElement)))
    assert results[0] == results[1]
