"""Bad and hostile input to `modrobot export-ros2`, and folders it must not overwrite, as
data.

Each bad input exits 2 with one line `error: ...` saying where and what was expected (a
package name: the nearest valid one), and writes nothing; a folder export-ros2 did not
write is left byte for byte as it was; text that reaches the xacro (mesh file names) is
expanded literally, never evaluated.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from modrobot import cli
from modrobot.assembly.outputs.ros2.export import expand
from modrobot.assembly.outputs.ros2.package import PACKAGE_NAME, suggest_name

from .folders import mesh_spec, snapshot

ROOT = Path(__file__).resolve().parents[2]
KIT = str(ROOT / "examples" / "hebi" / "a2085_06.yaml")


@pytest.fixture(autouse=True)
def _with_export_ros2(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """`modrobot` with export-ros2 among its commands (registered here when the parser
    does not list it)."""
    from modrobot.cli import ros2

    original = cli.build_parser

    def build_parser() -> object:
        parser = original()
        sub = next(a for a in parser._actions if getattr(a, "dest", None) == "command")
        if "export-ros2" not in sub.choices:  # type: ignore[attr-defined]
            ros2.register(sub)
        return parser

    monkeypatch.setattr(cli, "build_parser", build_parser)
    yield


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    """Exit status and stderr of `modrobot export-ros2 ARGV`."""
    status = cli.main(["export-ros2", *argv])
    return status, capsys.readouterr().err


def one_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


def valid(name: str) -> bool:
    return PACKAGE_NAME.fullmatch(name) is not None and "__" not in name and name[-1] != "_"


# --------------------------------------------------------------------------- names
BAD_NAMES = {
    "My-Robot": "my_robot",
    "6dof": "robot_6dof",
    "arm__left": "arm_left",
    "arm_": "arm",
    "_arm": "arm",
    "bras-gauche": "bras_gauche",
    "nöel": "n_el",
    "a b": "a_b",
    "ARM": "arm",
    "": "robot",
}


@pytest.mark.parametrize("name", list(BAD_NAMES))
def test_a_bad_package_name_is_one_error_line_with_a_suggestion(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--name that breaks ROS's rule: exit 2, the name, the rule and the nearest valid
    name; nothing is written."""
    status, err = run(capsys, KIT, "-o", str(tmp_path / "out"), "--name", name)
    line = one_error(err)
    assert status == 2
    assert "--name: expected a ROS package name" in line and f"got {name!r}" in line
    assert f"did you mean {BAD_NAMES[name]!r}?" in line
    assert not (tmp_path / "out").exists()


def test_a_robot_name_that_is_no_package_name_says_where_and_what_to_do(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A spec named `Arm6` (an identifier, not a package name): the error names the spec
    file's name key, suggests `arm6` and --name."""
    spec = tmp_path / "arm.yaml"
    spec.write_text(Path(KIT).read_text().replace("name: a2085_06", "name: Arm6"))
    status, err = run(capsys, str(spec), "-o", str(tmp_path / "out"))
    line = one_error(err)
    assert status == 2 and f"{spec}: name: expected a ROS package name" in line
    assert "did you mean 'arm6'? (give it with --name)" in line


@given(st.text(max_size=30))
def test_every_suggested_name_is_a_valid_package_name(name: str) -> None:
    """Whatever the input, the suggestion follows ROS's rule."""
    assert valid(suggest_name(name))


# --------------------------------------------------------------------------- options
@pytest.mark.parametrize(
    ("option", "says"),
    [
        (["--samples", "0"], "collision samples: expected a positive number, got 0"),
        (["--samples", "-3"], "collision samples: expected a positive number, got -3"),
        (["--margin", "-0.01"], "collision margin: expected a distance >= 0 [m], got -0.01"),
        (["--margin", "nan"], "collision margin: expected a distance >= 0 [m], got nan"),
        (["--margin", "inf"], "collision margin: expected a distance >= 0 [m], got inf"),
        (["--maintainer", "Ada"], "--maintainer: expected 'Name <email>', got 'Ada'"),
        (["--maintainer", "<ada@x.org>"], "--maintainer: expected 'Name <email>'"),
        (["--maintainer", "Ada <ada>"], "expected an e-mail address such as name@example.com"),
        (["--maintainer", "Ada <a@b.c>"], "got 'a@b.c'"),
        (["--maintainer", "Ada <a b@c.org>"], "--maintainer: expected 'Name <email>'"),
        (["--license", " "], "--license: expected a licence name"),
        (["--license", "MIT\nBSD"], "--license: expected a licence name"),
        (["--samples", "many"], "argument --samples: invalid int value: 'many'"),
        (["--seed", "-1"], "collision seed: expected an integer >= 0, got -1"),
    ],
)
def test_a_bad_option_is_one_error_line(
    option: list[str], says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each bad option: exit 2, one line saying what was expected and what was found;
    nothing is written."""
    status, err = run(capsys, KIT, "-o", str(tmp_path / "out"), *option)
    assert status == 2 and says in one_error(err)
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- folders
def _foreign(tmp: Path) -> dict[str, Path]:
    """Output folders export-ros2 did not write (each with its own content)."""
    cases: dict[str, Path] = {}
    user = tmp / "user"
    (user / "src").mkdir(parents=True)
    (user / "src" / "main.cpp").write_text("int main() {}\n")
    cases["a user's folder"] = user
    forged = tmp / "forged"
    forged.mkdir()
    (forged / ".modrobot-ros2.json").write_text(
        '{"format": "modrobot-ros2", "version": 1, "files": ["../outside.txt"]}'
    )
    (forged / "package.xml").write_text("<package/>")
    cases["a forged marker"] = forged
    build = tmp / "build"
    build.mkdir()
    (build / ".modrobot-build.json").write_text(
        '{"format": "modrobot-build", "version": 1, "files": ["robot.urdf"]}'
    )
    (build / "robot.urdf").write_text("<robot/>")
    cases["a build folder"] = build
    return cases


@pytest.mark.parametrize("case", ["a user's folder", "a forged marker", "a build folder"])
def test_a_folder_export_ros2_did_not_write_is_left_alone(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """-o naming a folder of other content: exit 2, one line naming what is in the way;
    the folder is unchanged."""
    folder = _foreign(tmp_path)[case]
    before = snapshot(folder)
    status, err = run(capsys, KIT, "-o", str(folder), "--name", "kit", "--samples", "20")
    line = one_error(err)
    assert status == 2 and str(folder) in line and "not a modrobot ROS 2 package" in line
    assert snapshot(folder) == before


def test_a_package_with_a_file_added_is_not_replaced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A user's file added to a package export-ros2 wrote: the package is refused as a
    whole and left as it is."""
    out = tmp_path / "kit"
    assert run(capsys, KIT, "-o", str(out), "--samples", "20")[0] == 0
    (out / "launch" / "mine.launch.py").write_text("# mine\n")
    before = snapshot(out)
    status, err = run(capsys, KIT, "-o", str(out), "--samples", "20")
    assert status == 2 and "launch/mine.launch.py" in one_error(err)
    assert snapshot(out) == before


@pytest.mark.parametrize("kind", ["file", "under a file", "symbolic link"])
def test_an_output_that_cannot_be_a_package_folder_is_one_error_line(
    kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """-o naming a file, a path under a file, or a link to a folder: exit 2, one line;
    the file and the linked folder are unchanged."""
    target = tmp_path / "thing"
    target.write_text("data")
    out = target
    if kind == "under a file":
        out = target / "pkg"
    elif kind == "symbolic link":
        (tmp_path / "real").mkdir()
        out = tmp_path / "link"
        out.symlink_to(tmp_path / "real")
    status, err = run(capsys, KIT, "-o", str(out), "--samples", "20")
    assert status == 2 and str(target if kind == "under a file" else out) in one_error(err)
    assert target.read_text() == "data"
    if kind == "symbolic link":
        assert not any((tmp_path / "real").iterdir())


# --------------------------------------------------------------------------- text into xacro
@pytest.mark.parametrize("file", ["a$${1+1}.stl", "b$$(env HOME).stl", "c$$(arg prefix).stl"])
def test_a_mesh_file_name_that_looks_like_xacro_is_kept_literally(
    file: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A mesh file named `a${1+1}.stl` or `b$(env HOME).stl`: the package's xacro expands
    to exactly that name, the file is in meshes/, nothing is evaluated."""
    import trimesh

    name = file.replace("$$", "$")  # the module's xacro writes $ as $$
    spec, mesh = mesh_spec(tmp_path, file)
    trimesh.creation.box((0.05, 0.05, 0.1)).export(str(mesh))
    status, err = run(capsys, str(spec), "-o", str(tmp_path / "odd"), "--samples", "20")
    assert status == 0, err
    urdf = expand(tmp_path / "odd" / "urdf" / "odd.urdf.xacro")
    uris = re.findall(r'filename="([^"]+)"', urdf)
    assert uris == [f"package://odd/meshes/meshlink_{name}"]
    assert (tmp_path / "odd" / "meshes" / f"meshlink_{name}").is_file()


@pytest.mark.parametrize("kind", ["a pipe", "a folder", "missing"])
def test_a_mesh_that_is_no_regular_file_is_one_error_line(kind: str, tmp_path: Path) -> None:
    """A module whose mesh is a named pipe (MuJoCo would wait on it forever), a folder,
    or missing: exit 2 at once, one line naming the file; nothing is written."""
    import os
    import subprocess
    import sys

    spec, mesh = mesh_spec(tmp_path)
    if kind == "a pipe":
        os.mkfifo(mesh)
    elif kind == "a folder":
        mesh.mkdir()
    argv = ["export-ros2", str(spec), "-o", str(tmp_path / "odd"), "--samples", "20"]
    run = subprocess.run(
        [sys.executable, "-m", "modrobot", *argv],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
        check=False,
    )
    line = one_error(run.stderr)
    assert run.returncode == 2 and str(mesh) in line and "expected a regular file" in line
    assert not (tmp_path / "odd").exists()


def test_a_description_with_markup_keeps_package_xml_valid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A spec description holding `<b>`, `&`, quotes and `${...}`: package.xml is still
    valid against the format 3 schema and carries the text as written."""
    from lxml import etree as ET

    spec = tmp_path / "kit.yaml"
    text = Path(KIT).read_text()
    text = re.sub(r"description: >-\n(  .*\n)+", "description: '<b>x</b> & \"q\" ${1+1}'\n", text)
    spec.write_text(text)
    status, err = run(capsys, str(spec), "-o", str(tmp_path / "a2085_06"), "--samples", "20")
    assert status == 0, err
    schema = ET.XMLSchema(ET.parse(str(ROOT / "tests" / "data" / "ros2" / "package_format3.xsd")))
    doc = ET.parse(str(tmp_path / "a2085_06" / "package.xml"))
    schema.assertValid(doc)
    assert doc.findtext("description") == '<b>x</b> & "q" ${1+1}'


def test_a_name_too_long_for_a_file_is_one_error_line_and_leaves_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--name of 300 letters (valid for ROS, too long for a file name): exit 2, one line,
    and no folder or leftover beside -o."""
    status, err = run(capsys, KIT, "-o", str(tmp_path / "pkg"), "--name", "a" * 300,
                      "--samples", "10")  # fmt: skip
    line = one_error(err)
    assert status == 2 and f"cannot write ROS 2 package folder {tmp_path / 'pkg'}" in line
    assert [p.name for p in tmp_path.iterdir() if not p.name.endswith(".lock")] == []
