"""xacro expansion: real xacro, parameters passed through the DOM API, cached by content."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from modrobot import Assembly, Catalog
from modrobot.assembly.expansion import Expander, cache_dir, clear_cache
from modrobot.errors import ParameterError, SpecError, XacroError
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


def test_no_cache_switch(catalog: Catalog, monkeypatch: pytest.MonkeyPatch) -> None:
    """MODROBOT_NO_CACHE=1 runs xacro every time and writes nothing to disk."""
    monkeypatch.setenv("MODROBOT_NO_CACHE", "1")
    clear_cache()
    exp = Expander()
    joint = catalog.get("scara_joint")
    exp.fragment(joint, {"yaw": "0.7"})
    exp.fragment(joint, {"yaw": "0.7"})
    assert exp.expansions == 2
    assert not cache_dir().exists() or not any(cache_dir().rglob("*.urdf"))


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
        element.tail = None
    return etree.tostring(tree, method="c14n")


@pytest.mark.parametrize("name", Catalog.default().names())
def test_expansion_equals_plain_xacro(name: str) -> None:
    """The expander's shortcuts (macro bodies copied by its own clone, text without ``$``
    not lexed) give what xacro itself gives: every catalog module, at its defaults and at
    other values of every parameter, against xacro's ``process_doc`` of a document that
    includes the module and calls its macro."""
    import xml.dom.minidom

    import xacro
    from lxml import etree

    from modrobot.assembly.expansion import XACRO_ARGS, XACRO_NS

    module = Catalog.default().get(name)
    defaults = {p.name: p.to_xacro(p.coerce(p.default, "test")) for p in module.parameters}
    variants = [defaults]
    for p in module.parameters:
        if p.type == "float" and p.range is not None:
            low, high = p.range
            value = p.coerce(low + 0.37 * (high - low), "test")
            variants.append({**defaults, p.name: p.to_xacro(value)})
    exp = Expander(use_cache=False)
    for args in variants:
        ours = exp._expand(module, exp._library(module), args)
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
        assert _canonical(ours) == _canonical(plain), args
