"""Safe file I/O: bounded reads whatever the file is, atomic writes that follow the umask."""

from __future__ import annotations

import os
import stat
import threading
from pathlib import Path

import pytest

from modrobot._files import read_bounded, write_atomic
from modrobot._yaml import read_source
from modrobot.errors import FileTooLargeError, InputFileError, SpecError


def test_an_endless_device_is_read_only_up_to_the_limit() -> None:
    """/dev/zero reports size 0 and never ends: the read stops at limit + 1 bytes."""
    with pytest.raises(FileTooLargeError, match="at most 1 kB"):
        read_bounded("/dev/zero", 1000, "spec")


def test_a_pipe_is_read_only_up_to_the_limit(tmp_path: Path) -> None:
    """A named pipe fed without end is refused once past the limit."""
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    stop = threading.Event()

    def feed() -> None:
        try:
            with fifo.open("wb") as f:
                while not stop.is_set():
                    f.write(b"a: 1\n" * 1000)
        except BrokenPipeError:  # the reader stopped, as it should
            pass

    t = threading.Thread(target=feed, daemon=True)
    t.start()
    with pytest.raises(SpecError, match="at most 1 MB"):
        read_source(fifo)
    stop.set()


def test_a_file_within_the_limit_is_read_whole(tmp_path: Path) -> None:
    """A file of exactly the limit is accepted and returned unchanged."""
    f = tmp_path / "a.bin"
    f.write_bytes(b"x" * 1000)
    assert read_bounded(f, 1000) == b"x" * 1000
    with pytest.raises(FileTooLargeError):
        read_bounded(f, 999)


@pytest.mark.parametrize(
    ("make", "message"),
    [("missing", "no such file"), ("folder", "is a folder")],
)
def test_unreadable_inputs_name_the_file(tmp_path: Path, make: str, message: str) -> None:
    """A missing file or a folder is an InputFileError naming the path."""
    p = tmp_path / "x.yaml"
    if make == "folder":
        p.mkdir()
    with pytest.raises(InputFileError, match=message) as e:
        read_bounded(p, 10)
    assert str(p) in str(e.value)


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_atomic_writes_follow_the_umask(tmp_path: Path, umask: int) -> None:
    """A file written atomically has the mode open() would give it, not mkstemp's 0600."""
    old = os.umask(umask)
    try:
        write_atomic(tmp_path / "out.txt", "hello")
    finally:
        os.umask(old)
    mode = stat.S_IMODE((tmp_path / "out.txt").stat().st_mode)
    assert mode == 0o666 & ~umask
    assert (tmp_path / "out.txt").read_text() == "hello"


@pytest.mark.parametrize("command", ["build", "info", "import-hrdf", "train"])
def test_a_pipe_nothing_writes_to_is_one_error_line_after_the_wait(
    tmp_path: Path,
    command: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A named pipe with no writer (open() alone would block for ever): exit 2 once the
    wait is over, one line naming the pipe; nothing is written."""
    import time

    from modrobot import _files
    from modrobot.cli import main

    monkeypatch.setattr(_files, "PIPE_WAIT", 0.3)
    fifo = tmp_path / "input"
    os.mkfifo(fifo)
    out = ["--out", str(tmp_path / "run")] if command == "train" else []
    if command in ("build", "import-hrdf"):
        out = ["-o", str(tmp_path / "out")]
    start = time.monotonic()
    assert main([command, str(fifo), *out]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {fifo}: a named pipe that nothing wrote to within 0.3 s"]
    assert time.monotonic() - start < 5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["input"]


def test_a_pipe_whose_writer_comes_late_is_read(tmp_path: Path) -> None:
    """A writer that opens the pipe after the reader did (within the wait) is read whole."""
    fifo = tmp_path / "late.yaml"
    os.mkfifo(fifo)

    def feed() -> None:
        import time

        time.sleep(0.3)
        with fifo.open("wb") as f:
            f.write(b"name: late\n")

    t = threading.Thread(target=feed, daemon=True)
    t.start()
    assert read_bounded(fifo, 1000, "spec") == b"name: late\n"
    t.join(5)
