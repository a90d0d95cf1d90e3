"""Hostile builds: folders that are not builds, interrupted builds, concurrent builds,
endless inputs, and every read of the source tree bounded.

The hostile cases are data (the lists at the top); each test below runs them.
"""

from __future__ import annotations

import ast
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from modrobot import Assembly, BuildError
from modrobot.assembly.outputs.build import FILES, MARKER
from tests.conftest import EXAMPLES, ROOT
from tests.hostile.folders import apply_changes, mesh_spec, snapshot

SCARA4 = str(EXAMPLES / "scara_4dof.yaml")
SCARA3 = str(EXAMPLES / "scara_3dof.yaml")

LEGACY = dict.fromkeys(FILES, "x\n") | {"report.json": '{"name": "old", "dof": 3}\n'}
"""A build folder as modrobot wrote it before the marker: exactly the five files."""

# ------------------------------------------------------------------ item 1: not a build
# (case, base: "build" = an earlier build, "legacy" = LEGACY, "none" = nothing,
#  files to add (path -> text) or delete (path -> None), text the refusal must contain)
NOT_A_BUILD: list[tuple[str, str, dict[str, str | None], str]] = [
    (
        "a project with its own report.json",
        "none",
        {"report.json": "{}", "notes.txt": "my notes"},
        "notes.txt",
    ),
    ("a build plus a file of the user", "build", {"notes.txt": "mine"}, "notes.txt"),
    ("a build plus a file in assets", "build", {"assets/mine.stl": "solid"}, "assets/mine.stl"),
    ("a build plus an empty folder", "build", {"data/": ""}, "data"),
    ("a marker that does not parse", "build", {MARKER: "{not json"}, MARKER),
    (
        "a marker of another format",
        "build",
        {MARKER: '{"format": "other", "version": 1, "files": []}'},
        MARKER,
    ),
    (
        "a marker that lists a path outside the folder",
        "build",
        {MARKER: '{"format": "modrobot-build", "version": 1, "files": ["../x"]}'},
        MARKER,
    ),
    ("a legacy build plus a file", "legacy", {"notes.txt": "mine"}, "notes.txt"),
    ("a legacy build missing report.md", "legacy", {"report.md": None}, "report.md"),
    ("a legacy build whose report is not JSON", "legacy", {"report.json": "no"}, "report.json"),
    ("a legacy build with an unreferenced asset", "legacy", {"assets/a.stl": "s"}, "assets"),
]

# (case, base, changes): folders a build replaces
REPLACEABLE: list[tuple[str, str, dict[str, str | None]]] = [
    ("an empty folder", "none", {}),
    ("an earlier build", "build", {}),
    ("an earlier build missing a file", "build", {"report.md": None}),
    ("a legacy build", "legacy", {}),
    (
        "a legacy build with its assets",
        "legacy",
        {
            "robot.xml": '<mujoco><mesh file="assets/m_body.stl"/></mujoco>',
            "assets/m_body.stl": "s",
        },
    ),
]


def _prepare(folder: Path, base: str, changes: dict[str, str | None], asm: Assembly) -> None:
    if base == "build":
        asm.build(folder)
    else:
        folder.mkdir(parents=True)
        if base == "legacy":
            for name, text in LEGACY.items():
                (folder / name).write_text(text)
    apply_changes(folder, changes)


@pytest.mark.parametrize(
    ("case", "base", "changes", "expected"), NOT_A_BUILD, ids=[c[0] for c in NOT_A_BUILD]
)
def test_a_folder_that_is_not_provably_a_build_is_never_replaced(
    scara3: Assembly,
    tmp_path: Path,
    case: str,
    base: str,
    changes: dict[str, str | None],
    expected: str,
) -> None:
    """The build refuses (BuildError, saying what it found and what to do) and the folder
    keeps every file, byte for byte."""
    out = tmp_path / "out"
    _prepare(out, base, changes, scara3)
    before = snapshot(out)
    with pytest.raises(BuildError) as info:
        scara3.build(out)
    assert expected in str(info.value) and "choose another" in str(info.value)
    assert snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


@pytest.mark.parametrize(("case", "base", "changes"), REPLACEABLE, ids=[c[0] for c in REPLACEABLE])
def test_an_empty_folder_or_an_earlier_build_is_replaced(
    scara4: Assembly, tmp_path: Path, case: str, base: str, changes: dict[str, str | None]
) -> None:
    """After the build the folder holds exactly the new build and its marker."""
    out = tmp_path / "out"
    _prepare(out, base, changes, scara4)
    scara4.build(out)
    assert sorted(p.name for p in out.iterdir()) == sorted([*FILES, MARKER])
    assert json.loads((out / "report.json").read_text())["dof"] == 4
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_the_marker_lists_every_file_the_build_wrote(scara4: Assembly, tmp_path: Path) -> None:
    """format, version and the sorted list of files (the marker itself not among them)."""
    scara4.build(tmp_path / "out")
    marker = json.loads((tmp_path / "out" / MARKER).read_text())
    assert marker["format"] == "modrobot-build" and marker["version"] == 1
    assert marker["files"] == sorted(FILES)


def test_cli_refuses_a_project_folder_with_one_line(tmp_path: Path) -> None:
    """The CLI case of the issue: a project folder holding report.json keeps its files."""
    (tmp_path / "report.json").write_text("{}")
    (tmp_path / "thesis.tex").write_text("months of work")
    run = _cli("build", SCARA4, "-o", str(tmp_path))
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "thesis.tex" in lines[0]
    assert (tmp_path / "thesis.tex").read_text() == "months of work"


# ------------------------------------------------------ item 4: interrupted and racing builds
def _dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


# (case, leftover name pattern, content, NAME present before, expected after the next
#  build: "gone" = removed, "kept" = left alone)
LEFTOVERS: list[tuple[str, str, str, bool, str]] = [
    ("killed right after mkdtemp", ".out.tmp-{dead}-abcd1234", "empty", True, "gone"),
    ("killed before writing the marker", ".out.tmp-{dead}-abcd1234", "marker0", True, "gone"),
    ("an empty marker in an old folder", ".out.old-{dead}-abcd1234", "marker0", True, "kept"),
    ("killed while writing files", ".out.tmp-{dead}-abcd1234", "partial", True, "gone"),
    ("killed between the renames", ".out.old-{dead}-abcd1234", "build", False, "gone"),
    ("killed while removing the old", ".out.old-{dead}-abcd1234", "partial", True, "gone"),
    ("a live process's temporary folder", ".out.tmp-{live}-abcd1234", "partial", True, "kept"),
    (
        "a dead process's folder with a user file",
        ".out.tmp-{dead}-abcd1234",
        "foreign",
        True,
        "kept",
    ),
    ("a temporary folder without a pid", ".out.tmp-abcd1234", "partial", True, "kept"),
]


def _leftover(folder: Path, content: str, asm: Assembly) -> None:
    """A leftover folder exactly as a kill leaves it."""
    if content in ("empty", "marker0"):
        folder.mkdir()
        if content == "marker0":
            (folder / MARKER).touch()
        return
    asm.build(folder)
    if content == "partial":  # the marker is written first and removed last
        (folder / "report.md").unlink()
        (folder / "robot.xml").unlink()
    elif content == "foreign":
        (folder / "mine.txt").write_text("not modrobot's")


@pytest.mark.parametrize(
    ("case", "pattern", "content", "present", "expected"), LEFTOVERS, ids=[c[0] for c in LEFTOVERS]
)
def test_the_next_build_cleans_leftovers_of_an_interrupted_build(
    scara3: Assembly,
    scara4: Assembly,
    tmp_path: Path,
    case: str,
    pattern: str,
    content: str,
    present: bool,
    expected: str,
) -> None:
    """Leftovers of a dead modrobot process are removed (or restored); anything else (a live
    owner, a file modrobot did not write, no pid) is left alone."""
    out = tmp_path / "out"
    if present:
        scara3.build(out)
    live = subprocess.Popen(["sleep", "60"])
    try:
        left = tmp_path / pattern.format(dead=_dead_pid(), live=live.pid)
        _leftover(left, content, scara3)
        scara4.build(out)
        assert left.exists() == (expected == "kept")
    finally:
        live.kill()
        live.wait()
    assert sorted(p.name for p in out.iterdir()) == sorted([*FILES, MARKER])
    assert json.loads((out / "report.json").read_text())["dof"] == 4
    others = {p.name for p in tmp_path.iterdir()} - {"out", left.name}
    assert others == set()


def test_cache_clear_restores_a_build_killed_between_the_renames(
    scara3: Assembly, tmp_path: Path
) -> None:
    """NAME is missing and the old build sits in .NAME.old-PID-*: `modrobot cache clear`
    (which looks at ./build) puts it back in place."""
    old = tmp_path / "build" / f".scara_3dof.old-{_dead_pid()}-abcd1234"
    scara3.build(old)
    stale = tmp_path / "build" / f".scara_3dof.tmp-{_dead_pid()}-abcd1234"
    stale.mkdir()
    run = _cli("cache", "clear", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "restored" in run.stdout and "build/scara_3dof" in run.stdout
    assert sorted(p.name for p in (tmp_path / "build").iterdir()) == ["scara_3dof"]
    assert json.loads((tmp_path / "build" / "scara_3dof" / "report.json").read_text())["dof"] == 3


_ENTRY = "abababababababababababababababababababababababababababababababab.urdf"
# (case, files in $MODROBOT_CACHE_DIR before `cache clear`, files left after it):
# only entries named as modrobot names them go, and the folders left empty
CACHE_CLEAR: list[tuple[str, dict[str, str | None], list[str]]] = [
    ("a project folder", {"notes.txt": "mine", "src/a.py": "x"}, ["notes.txt", "src", "src/a.py"]),
    ("entries only", {f"ab/{_ENTRY}": "<robot/>", "ab/tmpabcd_123.tmp": ""}, []),
    (
        "entries beside a user's file",
        {f"ab/{_ENTRY}": "<robot/>", "notes.txt": "mine"},
        ["notes.txt"],
    ),
    ("a user's file in a shard", {f"ab/{_ENTRY}": "e", "ab/mine.txt": "m"}, ["ab", "ab/mine.txt"]),
    ("an entry in the wrong shard", {f"cd/{_ENTRY}": "e"}, ["cd", f"cd/{_ENTRY}"]),
    ("a .urdf of the user", {"robot.urdf": "<robot/>"}, ["robot.urdf"]),
    ("a folder named like a shard", {f"ab/x/{_ENTRY}": "e"}, ["ab", "ab/x", f"ab/x/{_ENTRY}"]),
]


@pytest.mark.parametrize(("case", "files", "left"), CACHE_CLEAR, ids=[c[0] for c in CACHE_CLEAR])
def test_cache_clear_removes_only_cache_entries(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    case: str,
    files: dict[str, str | None],
    left: list[str],
) -> None:
    """`modrobot cache clear` on any $MODROBOT_CACHE_DIR: a user's files stay, byte for
    byte, and are counted."""
    from modrobot.assembly.xacro.expansion import clear_cache_counts

    cache = tmp_path / "cache"
    cache.mkdir()
    apply_changes(cache, files)
    before = snapshot(cache)
    monkeypatch.setenv("MODROBOT_CACHE_DIR", str(cache))
    removed, kept = clear_cache_counts()
    after = snapshot(cache) if cache.exists() else {}
    assert sorted(after) == left
    assert all(after[k] == before[k] for k in after)
    assert kept == sum(1 for k in after if after[k] is not None)
    assert removed == sum(1 for k in before if k.endswith(".urdf")) - sum(
        1 for k in after if k.endswith(".urdf")
    )


# (leftover to catch, in the parent folder, before kill -9)
KILL_AT: list[str] = [".out.tmp-", ".out.old-"]


def _kill_when(proc: subprocess.Popen, seen: Callable[[], bool]) -> bool:
    """Step ``proc`` (SIGSTOP, look, SIGCONT) and kill -9 it while it is stopped in a state
    where ``seen()``: no race between looking and killing. False if it finished first
    (or ran for more than a minute: stepping slows it down)."""
    deadline = time.monotonic() + 60
    while True:
        if time.monotonic() > deadline:
            proc.kill()
            proc.wait()
            return False
        os.kill(proc.pid, signal.SIGSTOP)
        _, status = os.waitpid(proc.pid, os.WUNTRACED)
        if not os.WIFSTOPPED(status):
            proc.returncode = os.waitstatus_to_exitcode(status)
            return False
        if seen():
            os.kill(proc.pid, signal.SIGKILL)
            _, status = os.waitpid(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
            return proc.returncode == -signal.SIGKILL
        os.kill(proc.pid, signal.SIGCONT)
        time.sleep(0.0002)  # let it run a little between looks (the window is a few ms)


@pytest.mark.parametrize("marker", KILL_AT)
def test_a_build_killed_mid_write_is_recovered_by_the_next(tmp_path: Path, marker: str) -> None:
    """kill -9 a real `modrobot build` while its temporary (or old) folder exists; the next
    build leaves exactly one complete build and nothing hidden."""
    out = tmp_path / "out"
    assert _cli("build", SCARA3, "-o", str(out)).returncode == 0
    killed = False
    for _ in range(10):
        proc = subprocess.Popen(
            [sys.executable, "-m", "modrobot", "build", SCARA4, "-o", str(out)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        killed = _kill_when(
            proc,
            lambda: any(name.startswith(marker) for name in os.listdir(tmp_path)),  # noqa: PTH208
        )
        if killed:
            break
    if not killed:  # the window is a few ms; a loaded machine can step over it
        pytest.skip(f"no build was caught with {marker}* in place in 10 tries")
    assert any(name.startswith(marker) for name in os.listdir(tmp_path))  # noqa: PTH208
    # whatever the kill left, NAME is a complete build or recoverable, never lost
    run = _cli("build", SCARA4, "-o", str(out))
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in out.iterdir()) == sorted([*FILES, MARKER])


def test_concurrent_folder_swaps_never_fail(tmp_path: Path) -> None:
    """Four processes swap new folders in at the same target 100 times each: none fails
    (before: 'Directory not empty'), and one complete folder is left."""
    script = (
        "import sys, tempfile\nfrom pathlib import Path\n"
        "from modrobot._files import replace_folder\n"
        "target = Path(sys.argv[1])\n"
        "for i in range(100):\n"
        "    new = Path(tempfile.mkdtemp(dir=target.parent, prefix='new-'))\n"
        "    (new / 'f').write_text(sys.argv[2])\n"
        "    replace_folder(new, target)\n"
    )
    target = tmp_path / "out"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", script, str(target), str(i)],
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        for i in range(4)
    ]
    errors = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, errors
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert [p.name for p in target.iterdir()] == ["f"]


def test_concurrent_cli_builds_of_one_folder_all_succeed(tmp_path: Path) -> None:
    """Three `modrobot build` processes on the same -o, twice: every one exits 0 and one
    complete build is left, nothing hidden beside it."""
    out = tmp_path / "out"
    for _ in range(2):
        procs = [
            subprocess.Popen(
                [sys.executable, "-m", "modrobot", "build", spec, "-o", str(out)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
            )
            for spec in (SCARA3, SCARA4, SCARA3)
        ]
        errors = [p.communicate(timeout=300)[1] for p in procs]
        assert [p.returncode for p in procs] == [0, 0, 0], errors
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
        assert sorted(p.name for p in out.iterdir()) == sorted([*FILES, MARKER])


# ------------------------------------------------------------------ item 17: messages
def test_an_uncreatable_build_folder_is_named(tmp_path: Path) -> None:
    """`-o /proc/x` says which folder could not be created and why."""
    run = _cli("build", SCARA4, "-o", "/proc/x")
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot create build folder /proc/x: ")


# ------------------------------------------------------------------ item 6: bounded reads
def _cli(*args: str, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "modrobot", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
        check=False,
    )


def _endless_fifo(path: Path) -> threading.Event:
    """A named pipe fed without end (until the reader goes away)."""
    os.mkfifo(path)
    stop = threading.Event()

    def feed() -> None:
        try:
            with path.open("wb") as f:
                while not stop.is_set():
                    f.write(b"a" * 65536)
        except OSError:  # the reader closed the pipe
            pass

    threading.Thread(target=feed, daemon=True).start()
    return stop


# (case, command line; {zero} = /dev/zero, {fifo} = an endless pipe, {cat} = a catalog
#  whose module.yaml is a sparse 64 GB file)
ENDLESS: list[tuple[str, list[str]]] = [
    ("build /dev/zero", ["build", "{zero}"]),
    ("build a pipe", ["build", "{fifo}"]),
    ("info /dev/zero", ["info", "{zero}"]),
    ("validate /dev/zero", ["validate", "{zero}"]),
    ("train /dev/zero", ["train", "{zero}", "--out", "{tmp}/run"]),
    ("train a pipe", ["train", "{fifo}", "--out", "{tmp}/run"]),
    ("generate /dev/zero", ["generate", "{zero}", "-n", "1", "-o", "{tmp}/gen"]),
    ("a module.yaml of 64 GB", ["--catalog", "{cat}", "catalog"]),
    ("a config whose tasks are /dev/zero", ["train", "{tmp}/config.yaml", "--out", "{tmp}/r"]),
]


@pytest.mark.parametrize(("case", "argv"), ENDLESS, ids=[c[0] for c in ENDLESS])
def test_an_endless_input_exits_2_quickly_with_one_line(
    tmp_path: Path, case: str, argv: list[str]
) -> None:
    """Each read stops at its limit + 1 bytes: exit 2 within the timeout, one line."""
    cat = tmp_path / "cat" / "zero"
    cat.mkdir(parents=True)
    with (cat / "module.yaml").open("wb") as f:  # sparse: takes no room
        f.truncate(64 * 2**30)
    (cat / "zero.urdf.xacro").write_text("<robot/>")
    (tmp_path / "config.yaml").write_text("algorithm: ppo\ntasks: /dev/zero\n")
    stop = _endless_fifo(tmp_path / "pipe.yaml") if "{fifo}" in argv else None
    words = [
        w.format(zero="/dev/zero", fifo=tmp_path / "pipe.yaml", cat=tmp_path / "cat", tmp=tmp_path)
        for w in argv
    ]
    start = time.monotonic()
    try:
        run = _cli(*words, cwd=tmp_path, timeout=60)
    finally:
        if stop is not None:
            stop.set()
    assert run.returncode == 2, (run.stdout, run.stderr)
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), run.stderr
    assert "too large" in lines[0]
    assert time.monotonic() - start < 60


# every command that compiles the robot (and so opens its meshes), {spec} = the spec
MESH_COMMANDS: list[list[str]] = [
    ["build", "{spec}", "-o", "{tmp}/out"],
    ["validate", "{spec}"],
    ["info", "{spec}"],
    ["fk", "{spec}", "--q", "0"],
    ["render", "{spec}", "-o", "{tmp}/robot.png"],
]


@pytest.mark.parametrize("kind", ["a pipe", "a folder"])
@pytest.mark.parametrize("argv", MESH_COMMANDS, ids=[a[0] for a in MESH_COMMANDS])
def test_a_mesh_that_is_no_regular_file_is_one_error_line(
    tmp_path: Path, kind: str, argv: list[str]
) -> None:
    """A module whose mesh is a named pipe with no writer (MuJoCo would wait on it
    forever) or a folder: exit 2 at once, one line naming the file; nothing written."""
    spec, mesh = mesh_spec(tmp_path)
    if kind == "a pipe":
        os.mkfifo(mesh)
    else:
        mesh.mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    run = _cli(*(w.format(spec=spec, tmp=tmp_path) for w in argv), cwd=tmp_path, timeout=60)
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 2, (run.stdout, run.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), run.stderr
    assert str(mesh) in lines[0] and "expected a regular file" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before


# Every call that reads a file, by (module path, enclosing function, call): why it is
# bounded. Any other read in modrobot/ fails test_every_read_of_modrobot_is_bounded.
ALLOWED: dict[tuple[str, str, str], str] = {
    ("modrobot/_files.py", "read_bounded", "os.open"): "the bounded read itself: opened here",
    (
        "modrobot/_files.py",
        "read_bounded",
        "fdopen",
    ): "the bounded read itself: read(limit + 1), a pipe waited for PIPE_WAIT at most",
    (
        "modrobot/_files.py",
        "_open_lock",
        "os.open",
    ): "the lock file: no links followed, read at most len(LOCK_TEXT) + 1 bytes",
    (
        "modrobot/learning/mlsh/train_config.py",
        "with_overrides",
        "yaml.safe_load",
    ): "a command word",
    ("modrobot/learning/mlsh/checkpoint.py", "load_checkpoint", "torch.load"): "bytes read bounded",
    ("modrobot/assembly/xacro/sandbox.py", "load_yaml", "yaml.load"): "bytes read bounded "
    "(read_file: MAX_FILE_BYTES), parsed with the safe unit loader",
}
"""Calls known to be bounded; every entry says why."""


# (source, calls the scan must report): the scan itself is tested on these
SCAN_CASES: list[tuple[str, list[str]]] = [
    ("def f(p):\n    return p.read_bytes()\n", ["f: read_bytes"]),
    ("def f(p):\n    return Path(p).read_text()\n", ["f: read_text"]),
    ("def f(p):\n    with open(p) as f:\n        return f.read()\n", ["f: open"]),
    ("def f(p):\n    with p.open('rb') as f:\n        return f.read()\n", ["f: open"]),
    ("def f(p):\n    return torch.load(p)\n", ["f: torch.load"]),
    ("def f(p):\n    return json.load(open(p))\n", ["f: json.load", "f: open"]),
    ("def f(a, b):\n    shutil.copyfile(a, b)\n", ["f: shutil.copyfile"]),
    ("def f(p):\n    return etree.parse(p)\n", ["f: etree.parse"]),
    ("def f(p):\n    def g():\n        return p.read_bytes()\n", ["g: read_bytes"]),
    ("x = Path('a').read_text()\n", ["<module>: read_text"]),
    ("def f(p):\n    open(p, 'w').write('x')\n", []),
    ("def f(p):\n    p.open('wb').write(b'x')\n", []),
    ("def f(fd):\n    os.fdopen(fd, 'w')\n", []),
    ("def f(x):\n    return x.copy(), ast.parse(x), state.load(x)\n", []),
]

_MODULE_CALLS = {
    "load": {"torch", "json", "np", "numpy", "pickle", "yaml", "jit"},
    "safe_load": {"yaml"},
    "parse": {"etree", "ET", "ElementTree", "minidom"},
    "copy": {"shutil"},
    "copy2": {"shutil"},
    "copyfile": {"shutil"},
    "copytree": {"shutil"},
    "loadtxt": {"np", "numpy"},
    "fromfile": {"np", "numpy"},
}
_ANY_OBJECT = {"read_bytes", "read_text", "open", "fdopen", "from_xml_path", "iterparse"}


def _mode_writes(call: ast.Call, position: int) -> bool:
    modes = list(call.args[position : position + 1])
    modes += [k.value for k in call.keywords if k.arg == "mode"]
    return any(
        isinstance(m, ast.Constant) and isinstance(m.value, str) and set(m.value) & set("wax")
        for m in modes
    )


def _reads(source: str) -> list[tuple[int, str, str]]:
    """(line, enclosing function, call) of every call in ``source`` that reads a file."""
    found: list[tuple[int, str, str]] = []

    class Visitor(ast.NodeVisitor):
        def __init__(self) -> None:
            self.scope = ["<module>"]

        def visit_FunctionDef(self, node: ast.FunctionDef | ast.AsyncFunctionDef) -> None:
            self.scope.append(node.name)
            self.generic_visit(node)
            self.scope.pop()

        visit_AsyncFunctionDef = visit_FunctionDef  # noqa: N815 (ast's name)

        def visit_Call(self, node: ast.Call) -> None:
            self.generic_visit(node)
            func = node.func
            if isinstance(func, ast.Name):
                if func.id == "open" and not _mode_writes(node, 1):
                    found.append((node.lineno, self.scope[-1], "open"))
                return
            if not isinstance(func, ast.Attribute):
                return
            owner = func.value.id if isinstance(func.value, ast.Name) else ""
            name = func.attr
            if name in _MODULE_CALLS and owner in _MODULE_CALLS[name]:
                found.append((node.lineno, self.scope[-1], f"{owner}.{name}"))
            elif name in _ANY_OBJECT:
                if name == "open" and owner in {"os", "io", "gzip"}:
                    name = f"{owner}.open"
                    if owner == "os":  # flags are not a mode string: always listed
                        found.append((node.lineno, self.scope[-1], name))
                        return
                writes = _mode_writes(node, 1 if name in {"fdopen", "io.open", "gzip.open"} else 0)
                if not writes:
                    found.append((node.lineno, self.scope[-1], name))

    Visitor().visit(ast.parse(source))
    return sorted(found)


def _unbounded_reads() -> list[str]:
    """``path:line: call in function`` of every read in modrobot/ not in ALLOWED."""
    found = []
    for path in sorted((ROOT / "modrobot").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        for line, scope, call in _reads(path.read_text(encoding="utf-8")):
            if (rel, scope, call) not in ALLOWED:
                found.append(f"{rel}:{line}: {call}() in {scope}")
    return found


@pytest.mark.parametrize(("source", "expected"), SCAN_CASES, ids=[c[0] for c in SCAN_CASES])
def test_the_read_scan_finds_reads_and_only_reads(source: str, expected: list[str]) -> None:
    """The scan is not blind (and not noisy): it is tested on small sources."""
    assert sorted(f"{scope}: {call}" for _, scope, call in _reads(source)) == sorted(expected)


def test_every_read_of_modrobot_is_bounded() -> None:
    """No read_bytes, read_text, open, torch.load, shutil.copy... in modrobot/ outside the
    allowlist ALLOWED: every file is read with read_bounded (at most limit + 1 bytes)."""
    assert _unbounded_reads() == []


def test_the_allowlist_has_no_stale_entries() -> None:
    """Every allowed call still exists (a removed read leaves no hole for a new one)."""
    seen = set()
    for path in sorted((ROOT / "modrobot").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        seen |= {(rel, scope, call) for _, scope, call in _reads(path.read_text(encoding="utf-8"))}
    assert set(ALLOWED) - seen == set()


def test_a_file_added_while_a_build_is_written_survives(
    scara3: Assembly, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The folder is checked again once set aside: a file a person saves into it after
    the first check (while the new build is written) is not removed with the old build."""
    import modrobot._marked as marked

    out = tmp_path / "out"
    scara3.build(out)
    make_temp = marked.temp_folder

    def user_saves_a_file(target: Path) -> Path:
        (target / "NOTES.txt").write_text("mine")  # after the check, before the swap
        return make_temp(target)

    monkeypatch.setattr(marked, "temp_folder", user_saves_a_file)
    with pytest.raises(BuildError, match="changed while the new build was written"):
        scara3.build(out)
    assert (out / "NOTES.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no leftover
