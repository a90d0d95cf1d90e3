"""Hostile module xacro, catalogs and names: refused with a clear message, nothing leaks.

Each case builds a throwaway catalog module (or spec) under ``tmp_path`` and runs the real
expansion or the real CLI (``modrobot build --catalog``). A canary file and a canary
environment variable hold a random secret: it never reaches the URDF nor a message.
"""

from __future__ import annotations

import os
import secrets
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from modrobot import Assembly, Catalog
from modrobot.cli import main
from modrobot.errors import CatalogError, ModrobotError, SpecError, XacroError
from modrobot.spec import ModuleItem, Spec

MODULE_YAML = """name: evil
kind: link
description: A hostile module.
connectors:
  in: {role: input, link: tube, type: iso_flange, size: 63, gender: female}
  out: {role: output, link: tip, type: iso_flange, size: 63, gender: male}
parameters:
  length: {type: float, default: 0.1, range: [0.01, 1.0], unit: m, description: Length.}
"""

XACRO = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  {top}
  <xacro:macro name="evil" params="length">
    <link name="tube">
      <inertial><mass value="0.1"/>
        <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
      {body}
    </link>
    <link name="tip"/>
    <joint name="tip_mount" type="fixed"><parent link="tube"/><child link="tip"/>
      <origin xyz="0 0 ${{length}}"/></joint>
  </xacro:macro>
</robot>
"""

BOMB = (
    "".join(
        f'<xacro:macro name="m{i}"><xacro:m{i + 1}/><xacro:m{i + 1}/></xacro:macro>'
        for i in range(30)
    )
    + '<xacro:macro name="m30"><link name="x"/></xacro:macro>'
)

YAML_BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]\n" for i in range(8)
)


def expr(text: str) -> str:
    """A macro body evaluating ``text`` (an attribute value)."""
    return (
        '<visual><geometry><sphere radius="0.01"/></geometry>'
        f'<material name="{text}"><color rgba="1 0 0 1"/></material></visual>'
    )


# (name, xacro before the macro, macro body, expected message fragment); {secret_file},
# {secret_xacro} and {outside} are filled in per test.
CASES = [
    # files outside the module's folder
    ("load_yaml absolute", "", expr("${xacro.load_yaml('{secret_file}')}"), "may read files only"),
    ("load_yaml global", "", expr("${load_yaml('{secret_file}')}"), "may read files only"),
    ("load_yaml ..", "", expr("${xacro.load_yaml('../../secret.txt')}"), "may read files only"),
    ("load_yaml symlink", "", expr("${xacro.load_yaml('link.yaml')}"), "may read files only"),
    ("load_yaml device", "", expr("${xacro.load_yaml('/dev/zero')}"), "may read files only"),
    ("include absolute", '<xacro:include filename="{secret_xacro}"/>', "", "may read files only"),
    ("include ..", '<xacro:include filename="../../secret.xacro"/>', "", "may read files only"),
    ("include glob", '<xacro:include filename="{outside}/*.xacro"/>', "", "may read files only"),
    ("include symlink", '<xacro:include filename="link.xacro"/>', "", "may read files only"),
    (
        "include optional",
        '<xacro:include filename="{secret_xacro}" optional="true"/>',
        "",
        "may read files only",
    ),
    ("include in a macro", "", '<xacro:include filename="{secret_xacro}"/>', "may read files"),
    ("include too large", '<xacro:include filename="big.xacro"/>', "", "too large"),
    ("yaml bomb", "", expr("${len(str(xacro.load_yaml('bomb.yaml')))}"), "larger than"),
    # environment, packages, machine paths
    ("env", "", expr("$(env MODROBOT_CANARY)"), "environment variables"),
    ("optenv", "", expr("$(optenv MODROBOT_CANARY nothing)"), "environment variables"),
    ("arg default env", '<xacro:arg name="a" default="$(env MODROBOT_CANARY)"/>', "", "environ"),
    ("find", "", expr("$(find xacro)/x.xacro"), "ROS packages"),
    ("eval", "", expr("$(eval env('MODROBOT_CANARY'))"), "use a ${...} expression"),
    ("cwd", "", expr("$(cwd)"), "machine's folders"),
    # interpreter escapes
    (
        "format",
        '<xacro:property name="fmt" value="{{0.__globals__}}"/>',
        expr("${fmt.format(xacro.load_yaml)}"),
        "'format'",
    ),
    ("dunder in comprehension", "", expr("${[x.__class__ for x in [1]]}"), "'__class__'"),
    ("frame", "", expr("${[g.gi_frame for g in [(x for x in [1])]]}"), "'gi_frame'"),
    ("walrus", "", expr("${(y := 1)}"), "':='"),
    ("vars", "", expr("${python.vars(xacro)}"), "python.vars() is not available"),
    ("type", "", expr("${python.type(1)}"), "python.type() is not available"),
    ("mro", "", expr("${(1).__class__.mro()}"), "not allowed"),
    # unbounded values and work
    ("huge repetition", "", expr("${len('x'*(3*10**8))}"), "repetition of 300,000,000"),
    ("nested repetition", "", expr("${len(str([[[0]*1000]*1000]*1000))}"), "repetition"),
    ("huge power", "", expr("${10**10**10}"), "power larger"),
    ("huge shift", "", expr("${1 &lt;&lt; 10**9}"), "shift larger"),
    ("ljust", "", expr("${'x'.ljust(10**9)}"), "ljust(1000000000)"),
    ("to_bytes", "", expr("${(1).to_bytes(10**9, 'big')}"), "to_bytes"),
    ("percent width", "", expr("${'%1000000000s' % 'x'}"), "field width"),
    (
        "doubling",
        "",
        expr("${(lambda f: f(f(f(f(f(f(f(f('x'*9**6)))))))))(lambda s: s+s)}"),
        "too much work",
    ),
    ("long loop", "", expr("${python.sum(range(10**12))}"), "too much work"),
    (
        "nested loops",
        "",
        expr("${len([0 for a in range(10**4) for b in range(10**4)])}"),
        "too much work",
    ),
    ("starred", "", expr("${len([*range(10**9)])}"), "too much work"),
    ("in over an iterator", "", expr("${-1 in map(int, range(10**12))}"), "too much work"),
    ("fromkeys", "", expr("${len(dict.fromkeys(range(10**8)))}"), "too much work"),
    ("join", "", expr("${len(','.join(map(str, range(10**7))))}"), "too much work"),
    ("factorial", "", expr("${math.factorial(10**7)}"), "factorial"),
    ("round", "", expr("${round(10, -10**9)}"), "round"),
    ("prod", "", expr("${prod([prod([2**32000]*60)]*60).bit_length()}"), "prod makes an integer"),
    ("prod of text", "", expr("${math.prod([3, 'ab'])}"), "prod takes numbers"),
    ("lcm", "", expr("${math.lcm(*[2**30000+k for k in (1, 3, 7)])}"), "lcm makes an integer"),
    ("int result", "", expr("${python.sum([1 &lt;&lt; 65535]*2)}"), "integer of more than"),
    (
        "percent large values",
        "",
        expr("${(lambda s: len('%s' % ([dict(a=s) for _ in range(600)],)))('a'*300000)}"),
        "values to format",
    ),
    (
        "map(str)",
        "",
        expr("${(lambda s: len(list(map(str, [[dict(a=s) for _ in range(600)]]))))('a'*300000)}"),
        "convert to text",
    ),
    (
        "sorted(key=str)",
        "",
        expr(
            "${(lambda s: (lambda d: len(sorted([d, d], key=str)))"
            "([dict(a=s) for _ in range(600)]))('a'*300000)}"
        ),
        "convert to text",
    ),
    (
        "fatal",
        "",
        expr("${(lambda s: xacro.fatal([dict(a=s) for _ in range(600)]))('a'*300000)}"),
        "message's values",
    ),
    (
        "message",
        "",
        expr("${(lambda s: xacro.message([dict(a=s) for _ in range(600)]))('a'*300000)}"),
        "message's values",
    ),
    (
        "method scans",
        "",
        expr("${(lambda s: len([0 for _ in range(30000) if s.isalpha()]))('a'*300000)}"),
        "too much work",
    ),
    ("glob ..", '<xacro:include filename="d/[e]/../../../../outside/*"/>', "", "'..'"),
    ("abs_filename", "", expr("${abs_filename('x')}"), "machine's folders"),
    ("xacro.abs_filename", "", expr("${xacro.abs_filename('x')}"), "machine's folders"),
    ("print_location", "", expr("${xacro.print_location()}"), "machine's folders"),
]


@pytest.fixture()
def secret(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> str:
    value = f"canary-{secrets.token_hex(12)}"
    monkeypatch.setenv("MODROBOT_CANARY", value)
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.txt").write_text(f"{value}\n")
    (outside / f"{value}.d").mkdir()  # a name a glob must not show
    (outside / "secret.xacro").write_text(
        f'<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="{value}"/></robot>'
    )
    return value


def _catalog(tmp_path: Path, top: str, body: str) -> Path:
    outside = tmp_path / "outside"
    folder = tmp_path / "catalog" / "evil"
    folder.mkdir(parents=True)
    fill = {
        "{secret_file}": str(outside / "secret.txt"),
        "{secret_xacro}": str(outside / "secret.xacro"),
        "{outside}": str(outside),
    }
    for key, value in fill.items():
        top, body = top.replace(key, value), body.replace(key, value)
    (folder / "module.yaml").write_text(MODULE_YAML)
    (folder / "evil.urdf.xacro").write_text(XACRO.format(top=top, body=body))
    (folder / "link.yaml").symlink_to(outside / "secret.txt")
    (folder / "link.xacro").symlink_to(outside / "secret.xacro")
    (folder / "bomb.yaml").write_text(YAML_BOMB)
    (folder / "d" / "e").mkdir(parents=True)
    (folder / "big.xacro").write_text("<robot>" + " " * 2_000_000 + "</robot>")
    return tmp_path / "catalog"


def _arm(catalog: Path) -> Assembly:
    return Assembly.from_modules(
        ["fixed_base", "evil", "tool_flange"], catalog=Catalog([catalog]), name="evil_arm"
    )


@pytest.mark.parametrize(("name", "top", "body", "expected"), CASES, ids=[c[0] for c in CASES])
def test_hostile_module_xacro_is_refused(
    name: str, top: str, body: str, expected: str, secret: str, tmp_path: Path
) -> None:
    catalog = _catalog(tmp_path, top, body)
    with pytest.raises(XacroError) as info:
        _arm(catalog).to_urdf()
    message = str(info.value)
    assert expected in message
    assert "evil.urdf.xacro" in message or "evil" in message
    assert secret not in message


def test_an_expansion_that_takes_too_long_is_refused(
    secret: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("modrobot.assembly.xacro.sandbox.MAX_SECONDS", -1.0)
    catalog = _catalog(tmp_path, "", expr("${len('x' * 3)}"))
    with pytest.raises(XacroError, match="takes too long"):
        _arm(catalog).to_urdf()


def test_a_macro_bomb_is_refused_at_the_element_limit(
    secret: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """2**30 links asked for: refused when the evaluated elements pass the limit (lowered
    here, so that the refusal comes long before the deadline on any machine)."""
    monkeypatch.setattr("modrobot.assembly.xacro.sandbox.MAX_ELEMENTS", 20_000)
    monkeypatch.setattr("modrobot.assembly.xacro.expansion.MAX_ELEMENTS", 20_000)
    catalog = _catalog(tmp_path, BOMB, "<xacro:m0/>")
    with pytest.raises(XacroError, match="the expansion makes more than 20,000 elements"):
        _arm(catalog).to_urdf()


def test_a_macro_bomb_is_refused_at_the_deadline(
    secret: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The deadline holds while xacro puts a macro bomb's long run of siblings in place
    (minidom's search for each insertion point is quadratic in it, with no expression
    charged and no element evaluated in between): at the real limits the bomb took 30 s
    and more, well past its 5 s, before its elements were counted out."""
    monkeypatch.setattr("modrobot.assembly.xacro.sandbox.MAX_SECONDS", 0.3)
    catalog = _catalog(tmp_path, BOMB, "<xacro:m0/>")
    with pytest.raises(XacroError, match=r"takes too long \(more than 0.3 s\)"):
        _arm(catalog).to_urdf()


def test_a_refusal_names_the_line(secret: str, tmp_path: Path) -> None:
    catalog = _catalog(tmp_path, "", expr("$(env MODROBOT_CANARY)"))
    with pytest.raises(XacroError, match=r"evil\.urdf\.xacro:\d+: \$\(env MODROBOT_CANARY\)"):
        _arm(catalog).to_urdf()


def test_what_a_module_may_do_still_works(secret: str, tmp_path: Path) -> None:
    """Its own files (YAML, includes), the shared macros, $(arg), expressions."""
    folder = tmp_path / "catalog" / "evil"
    folder.mkdir(parents=True)
    (folder / "module.yaml").write_text(MODULE_YAML)
    (folder / "sizes.yaml").write_text("radius: 0.01\nangle: !degrees 90\n")
    (folder / "parts.xacro").write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:property name="part" value="${3 * 2}"/></robot>'
    )
    (folder / "more1.xacro").write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:property name="more" value="7"/></robot>'
    )
    body = expr("${'-'.join(['a'] * 3)}_${xacro.load_yaml('sizes.yaml').radius * 2}_${part}${more}")
    top = (
        '<xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>'
        '<xacro:include filename="parts.xacro"/>'
        '<xacro:include filename="more*.xacro"/>'
        '<xacro:include filename="missing.xacro" optional="true"/>'
    )
    (folder / "evil.urdf.xacro").write_text(XACRO.format(top=top, body=body))
    urdf = _arm(tmp_path / "catalog").to_urdf()
    assert 'name="evil1_a-a-a_0.02_67"' in urdf
    assert secret not in urdf


def test_cli_build_with_a_hostile_catalog(
    secret: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`modrobot build --catalog`: one line `error: ...`, exit 2, no traceback, no secret."""
    catalog = _catalog(tmp_path, "", expr("${xacro.load_yaml('{secret_file}')}$(env HOME)"))
    spec = tmp_path / "arm.yaml"
    spec.write_text("name: arm\nmodules: [fixed_base, evil, tool_flange]\n")
    code = main(["--catalog", str(catalog), "build", str(spec), "-o", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and secret not in out + err
    assert "may read files only" in err
    assert not (tmp_path / "out").exists()


PEAK = """
import resource, sys
from modrobot import Assembly, Catalog
try:
    Assembly.from_modules(["fixed_base", "evil", "tool_flange"],
                          catalog=Catalog([sys.argv[1]])).to_urdf()
except Exception as e:
    print(type(e).__name__)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024)
"""


def test_a_huge_string_is_refused_before_it_is_made(tmp_path: Path, secret: str) -> None:
    """`len('x'*(3*10**8))` is refused before 300 MB are allocated: the peak memory of a
    process that tries it stays near that of one that does nothing hostile."""

    def peak(body: str, where: Path) -> tuple[str, int]:
        catalog = _catalog(where, "", body)
        run = subprocess.run(
            [sys.executable, "-c", PEAK, str(catalog)],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "MODROBOT_NO_CACHE": "1"},
        )
        kind, mb = run.stdout.split()[-2:] if "Error" in run.stdout else ("", run.stdout)
        return kind, int(mb)

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for sub in ("a", "b"):
        (tmp_path / sub / "outside").mkdir()
        (tmp_path / sub / "outside" / "secret.txt").write_text("x")
        (tmp_path / sub / "outside" / "secret.xacro").write_text("<robot/>")
    kind, hostile = peak(expr("${len('x'*(3*10**8))}"), tmp_path / "a")
    _, plain = peak(expr("${len('x'*3)}"), tmp_path / "b")
    assert kind == "XacroError"
    assert hostile < plain + 50, (hostile, plain)


# --------------------------------------------------------------------------- specs
def _spec_with_catalog(tmp_path: Path, entry: str) -> Path:
    project = tmp_path / "project"
    project.mkdir(exist_ok=True)
    spec = project / "arm.yaml"
    spec.write_text(f"name: arm\ncatalogs: [{entry!r}]\nmodules: [fixed_base, evil, tool_flange]\n")
    return spec


def _good_catalog(where: Path) -> Path:
    folder = where / "evil"
    folder.mkdir(parents=True)
    (folder / "module.yaml").write_text(MODULE_YAML)
    (folder / "evil.urdf.xacro").write_text(XACRO.format(top="", body=""))
    return where


@pytest.mark.parametrize("form", ["absolute", "dotdot", "symlink"])
def test_spec_catalogs_outside_the_spec_folder_are_refused(
    form: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    outside = _good_catalog(tmp_path / "elsewhere")
    (tmp_path / "project").mkdir()
    entry = {"absolute": str(outside), "dotdot": "../elsewhere", "symlink": "mods"}[form]
    if form == "symlink":
        (tmp_path / "project" / "mods").symlink_to(outside)
    spec = _spec_with_catalog(tmp_path, entry)
    with pytest.raises(SpecError, match="outside the spec's folder"):
        Assembly.from_yaml(spec)
    assert main(["build", str(spec), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "--catalog" in err and err.count("\n") == 1
    # Given on the command line, the same folder is the user's choice: accepted.
    assert main(["--catalog", str(outside), "build", str(spec), "-o", str(tmp_path / "o")]) == 0


def test_spec_catalogs_inside_the_spec_folder_are_accepted(tmp_path: Path) -> None:
    _good_catalog(tmp_path / "project" / "mods")
    spec = _spec_with_catalog(tmp_path, "mods")
    assert Assembly.from_yaml(spec).dof == 0


def test_catalog_given_as_a_file_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    file = tmp_path / "catalog.yaml"
    file.write_text("not a folder\n")
    with pytest.raises(CatalogError, match="is a file, not a catalog folder"):
        Catalog([file])
    assert main(["--catalog", str(file), "catalog", "list"]) == 2
    err = capsys.readouterr().err
    assert "is a file" in err and "folder of module folders" in err
    assert "does not exist" not in err


# --------------------------------------------------------------------------- names
BAD_NAMES = ["../../x", "a/b", "", "x y", "1st", "..", "a\\b", "<x>"]


@pytest.mark.parametrize("bad", BAD_NAMES)
def test_names_are_checked_on_every_path_in(bad: str, tmp_path: Path) -> None:
    arm = ["fixed_base", "revolute", "tool_flange"]
    ways = {
        "from_modules name": lambda: Assembly.from_modules(arm, name=bad),
        "Spec name": lambda: Spec(name=bad, modules=(ModuleItem("fixed_base"),)),
        "ModuleItem id": lambda: ModuleItem("revolute", id=bad),
        "from_modules id": lambda: Assembly.from_modules(
            ["fixed_base", {"module": "revolute", "id": bad}, "tool_flange"]
        ),
        "append id": lambda: Assembly.from_modules(arm).append({"module": "revolute", "id": bad}),
        "replace id": lambda: Assembly.from_modules(arm).replace(
            1, {"module": "revolute", "id": bad}
        ),
        "insert id": lambda: Assembly.from_modules(arm).insert(
            1, {"module": "revolute", "id": bad}
        ),
        "Assembly()": lambda: Assembly(
            Assembly.from_modules(arm).instances, name=bad, catalog=Catalog.default()
        ),
        "YAML name": lambda: Spec.from_text(f"name: {bad!r}\nmodules: [fixed_base]\n"),
    }
    for way, make in ways.items():
        with pytest.raises(SpecError, match="expected an identifier"):
            make()
            pytest.fail(f"{way} accepted {bad!r}")
    assert not (tmp_path.parent / "x").exists()


def test_from_modules_cannot_write_outside_build(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    with pytest.raises(ModrobotError):
        Assembly.from_modules(["fixed_base", "revolute", "tool_flange"], name="../../x").build()
    assert not (tmp_path / "x").exists()
    assert textwrap.dedent("ok") == "ok"
