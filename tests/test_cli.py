"""The command line: subcommands, exit codes, and one clear line for every bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from modrobot.cli import main
from tests.conftest import EXAMPLES

SCARA4 = str(EXAMPLES / "scara_4dof.yaml")

GOOD = """name: ok
modules:
  - scara_base
  - {module: scara_joint, yaw: 1.57}
  - scara_ee
"""

# (file name, content, text the one-line error must contain, line it must name or None)
MALFORMED: list[tuple[str, str | bytes, str, int | None]] = [
    ("syntax.yaml", "name: x\nmodules: [scara_base,\n  scara_ee\n", "invalid YAML", None),
    (
        "near_miss.yaml",
        "modules:\n  - scara_base\n  - scara_jiont\n  - scara_ee\n",
        "did you mean 'scara_joint'",
        3,
    ),
    (
        "param_type.yaml",
        "modules:\n  - scara_base\n  - {module: scara_joint, yaw: fast}\n  - scara_ee\n",
        "expected a number in [-3.1416, 3.1416] rad, got text 'fast'",
        3,
    ),
    (
        "out_of_range.yaml",
        "modules:\n  - scara_base\n  - module: scara_joint\n    yaw: 9\n  - scara_ee\n",
        "expected a number in [-3.1416, 3.1416] rad, got 9",
        4,
    ),
    (
        "connectors.yaml",
        "modules:\n  - scara_base\n  - revolute\n  - tool_flange\n",
        "cannot connect 'j1' (revolute",
        3,
    ),
    (
        "duplicate_id.yaml",
        "modules:\n  - scara_base\n  - {module: scara_joint, id: a}\n"
        "  - {module: scara_joint, id: a}\n  - scara_ee\n",
        "duplicate instance id 'a'",
        4,
    ),
    (
        "no_base.yaml",
        "modules:\n  - scara_joint\n  - scara_ee\n",
        "the first module must be a base",
        2,
    ),
    (
        "no_ee.yaml",
        "modules:\n  - scara_base\n  - scara_joint\n",
        "no end-effector frame; end it with a tool module such as 'scara_ee'",
        3,
    ),
    ("empty_chain.yaml", "name: x\nmodules: []\n", "the module list is empty", 2),
    (
        "inject_code.yaml",
        "modules:\n  - scara_base\n  - {module: scara_joint, yaw: "
        "\"${__import__('os').system('touch /tmp/modrobot_cli_pwned')}\"}\n  - scara_ee\n",
        "expected a number",
        3,
    ),
    (
        "inject_markup.yaml",
        "modules:\n  - fixed_base\n  - {module: link, id: '\"/><link name=x'}\n  - tool_flange\n",
        "expected an identifier",
        3,
    ),
    ("not_utf8.yaml", b"name: x\nmodules:\n  - scara_base\xff\n", "not valid UTF-8", 3),
    (
        "huge.yaml",
        "modules: [scara_base, scara_ee]\n" + "#" * 1_100_000 + "\n",
        "at most 1 MB",
        None,
    ),
    ("unknown_top.yaml", "modulez:\n  - scara_base\n", "did you mean 'modules'", 1),
    (
        "unknown_param.yaml",
        "modules:\n  - scara_base\n  - {module: scara_joint, yaww: 1}\n  - scara_ee\n",
        "has no parameter 'yaww'; did you mean 'yaw'",
        3,
    ),
    ("modules_mapping.yaml", "modules:\n  base: scara_base\n", "expected a list of modules", 1),
    ("item_number.yaml", "modules:\n  - scara_base\n  - 42\n", "expected a module name", 3),
    (
        "dup_key.yaml",
        "modules:\n  - scara_base\n  - scara_ee\nmodules: []\n",
        "duplicate key 'modules'",
        4,
    ),
    (
        "unsafe_tag.yaml",
        "modules: !!python/object/apply:os.system ['true']\n",
        "unsupported YAML tag",
        1,
    ),
    (
        "limits_beyond.yaml",
        "modules:\n  - scara_base\n  - {module: scara_joint, limits: {upper: 4.0}}\n  - scara_ee\n",
        "beyond the hardware limit",
        3,
    ),
    (
        "limits_order.yaml",
        "modules:\n  - scara_base\n  - {module: scara_joint, limits: "
        "{lower: 1.0, upper: 0.5}}\n  - scara_ee\n",
        "must be below upper",
        3,
    ),
    (
        "attach_unknown.yaml",
        "modules:\n  - scara_base\n  - {module: scara_joint, attach: bsae}\n  - scara_ee\n",
        "no instance 'bsae' before this item; did you mean 'base'",
        3,
    ),
    (
        "attach_connector.yaml",
        "modules:\n  - scara_base\n  - {module: scara_joint, attach: base.top}\n  - scara_ee\n",
        "has no output connector 'top'",
        3,
    ),
    (
        "second_base.yaml",
        "modules:\n  - scara_base\n  - scara_base\n  - scara_ee\n",
        "only the first module can be a base",
        3,
    ),
    (
        "vector_size.yaml",
        "modules:\n  - fixed_base\n  - {module: revolute, axis: [0, 1]}\n  - tool_flange\n",
        "expected a list of 3 numbers",
        3,
    ),
    (
        "zero_axis.yaml",
        "modules:\n  - fixed_base\n  - {module: revolute, axis: [0, 0, 0]}\n  - tool_flange\n",
        "the zero vector",
        3,
    ),
    ("top_list.yaml", "- scara_base\n- scara_ee\n", "expected a mapping", None),
    ("empty.yaml", "", "the spec is empty", None),
    (
        "bad_name.yaml",
        "name: my robot\nmodules: [scara_base, scara_ee]\n",
        "expected an identifier",
        1,
    ),
    (
        "rgba.yaml",
        "modules:\n  - fixed_base\n  - {module: link, color: [1, 0, 0, 2]}\n  - tool_flange\n",
        "a list of 4 numbers in [0, 1]",
        3,
    ),
    (
        "bad_limits_key.yaml",
        "modules:\n  - scara_base\n  - {module: scara_joint, limits: {uper: 1}}\n  - scara_ee\n",
        "did you mean 'upper'",
        3,
    ),
]


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("name", "content", "expected", "line"), MALFORMED, ids=[m[0] for m in MALFORMED]
)
def test_malformed_spec_exits_2_with_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    name: str,
    content: str | bytes,
    expected: str,
    line: int | None,
) -> None:
    """Each malformed spec exits 2 with one 'error:' line naming the file, the line where
    it applies, and what is wrong."""
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    code, _, err = _run(capsys, "build", str(path), "-o", str(tmp_path / "out"))
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert str(path) in lines[0]
    assert expected in lines[0]
    if line is not None:
        assert f"{path}:{line}:" in lines[0]
    assert not (tmp_path / "out").exists()
    assert not Path("/tmp/modrobot_cli_pwned").exists()


def test_there_are_at_least_20_distinct_malformed_specs() -> None:
    """The suite above covers at least 20 different kinds of bad input."""
    assert len({m[2] for m in MALFORMED}) >= 20


def test_failed_build_keeps_the_earlier_build(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Building a bad spec into a folder holding a good build changes nothing there."""
    out = tmp_path / "out"
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    assert _run(capsys, "build", str(good), "-o", str(out))[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD.replace("yaw: 1.57", "yaw: 7"))
    assert _run(capsys, "build", str(bad), "-o", str(out))[0] == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_build_info_fk_validate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The main subcommands succeed on the 4 DoF SCARA and print what they promise."""
    code, out, _ = _run(capsys, "build", SCARA4, "-o", str(tmp_path / "b"))
    assert code == 0 and "4 DoF" in out and (tmp_path / "b" / "robot.xml").is_file()
    code, out, _ = _run(capsys, "info", SCARA4)
    assert code == 0 and "j4_joint" in out and "0.9203" in out
    code, out, _ = _run(capsys, "fk", SCARA4, "--q", "0", "0", "0", "0", "--json")
    pos = json.loads(out)["position"]
    assert code == 0 and pos == pytest.approx([0.635265571, -0.035150311, 0.4868], abs=1e-9)
    code, out, _ = _run(capsys, "fk", SCARA4, "--q", "0,0.5,-0.5,1")
    assert code == 0 and "position" in out
    code, out, _ = _run(capsys, "validate", SCARA4, "--json")
    assert code == 0 and json.loads(out)["ok"] is True


def test_fk_with_a_wrong_q_is_a_user_error(capsys: pytest.CaptureFixture[str]) -> None:
    """A q of the wrong length exits 2 and says how many values were expected."""
    code, _, err = _run(capsys, "fk", SCARA4, "--q", "0", "0")
    assert code == 2 and "expected 4 values" in err
    code, _, err = _run(capsys, "fk", SCARA4, "--q", "zero")
    assert code == 2 and "expected numbers" in err


def test_catalog_list_show_and_unknown(capsys: pytest.CaptureFixture[str]) -> None:
    """catalog lists modules, shows one, and suggests a name for a typo."""
    code, out, _ = _run(capsys, "catalog", "--json")
    assert code == 0 and "scara_joint" in {m["name"] for m in json.loads(out)}
    code, out, _ = _run(capsys, "catalog", "show", "revolute", "--json")
    assert code == 0 and json.loads(out)["parameters"]["axis"]["type"] == "vector3"
    code, _, err = _run(capsys, "catalog", "show", "revolut")
    assert code == 2 and "did you mean 'revolute'" in err


@pytest.mark.parametrize("name", ["hebi_rigid_body", "revolute", "hebi_x5_link"])
def test_catalog_show_fits_80_columns_and_keeps_every_word(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every parameter's name, range and whole description (brackets included, not taken
    for markup) in 80 columns; nothing cut with an ellipsis."""
    from modrobot.modules.catalog import Catalog

    code, out, _ = _run(capsys, "catalog", "show", name)
    assert code == 0
    assert max(len(line.rstrip()) for line in out.splitlines()) <= 80
    assert "…" not in out
    words = " ".join(out.split())
    module = Catalog.default()[name]
    assert " ".join(module.description.split()) in words
    for p in module.parameters:
        assert p.name in words and " ".join(p.description.split()) in words
        if p.range is not None and not p.choices:
            assert f"in [{p.range[0]:g}, {p.range[1]:g}]" in words


def test_cache_clear_and_info(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """cache info reports the folder; cache clear empties it."""
    assert _run(capsys, "build", SCARA4, "-o", str(tmp_path / "b"))[0] == 0
    code, out, _ = _run(capsys, "cache", "clear")
    assert code == 0 and "removed" in out
    code, out, _ = _run(capsys, "cache", "info")
    assert code == 0 and "0 entries" in out


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    """Unknown subcommands and missing arguments are one-line user errors."""
    code, _, err = _run(capsys, "bild", SCARA4)
    assert code == 2 and err.startswith("error: ") and len(err.strip().splitlines()) == 1
    code, _, err = _run(capsys, "fk", SCARA4)
    assert code == 2 and "--q" in err


def test_build_does_not_import_learning_libraries(tmp_path: Path) -> None:
    """modrobot build never imports torch or gymnasium (the CLI starts fast)."""
    script = (
        "import sys\n"
        "from modrobot.cli import main\n"
        f"code = main(['build', {SCARA4!r}, '-o', {str(tmp_path / 'b')!r}])\n"
        "assert code == 0, code\n"
        "heavy = [m for m in ('torch', 'gymnasium') if m in sys.modules]\n"
        "print('HEAVY=' + ','.join(heavy))\n"
    )
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert run.stdout.strip().splitlines()[-1] == "HEAVY="


def test_cli_entry_point_never_prints_a_traceback(tmp_path: Path) -> None:
    """Run as a program, a bad spec gives exit 2 and no traceback."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("modules: [scara_base, scara_joint]\n")
    run = subprocess.run(
        [sys.executable, "-m", "modrobot", "build", str(bad)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert run.returncode == 2
    assert "Traceback" not in run.stderr and run.stderr.startswith("error: ")


@pytest.mark.parametrize(("args", "status"), [(["--version"], 0), (["build", "missing.yaml"], 2)])
def test_the_program_exits_with_mains_status_and_skips_the_last_collection(
    tmp_path: Path, args: list[str], status: int
) -> None:
    """``run`` (the ``modrobot`` program, ``python -m modrobot``) exits with ``main``'s
    status, the objects alive frozen so that the interpreter's last garbage collection
    skips them (an exit hook registered before sees them frozen)."""
    script = (
        "import atexit, gc, sys\n"
        "atexit.register(lambda: print('FROZEN', gc.get_freeze_count() > 1000))\n"
        "from modrobot.cli import run\n"
        f"sys.argv = ['modrobot', *{args!r}]\n"
        "run()\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, check=False
    )
    assert done.returncode == status, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "FROZEN True"
    assert "Traceback" not in done.stderr
