"""A checkpoint read to resume (through torch) is bounded like one read without torch: a
zip bomb is refused before torch inflates it."""

from __future__ import annotations

import io
import resource
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import torch

from modrobot.errors import LearningError
from modrobot.learning.mlsh.checkpoint import load_checkpoint


def _bomb(numel: int) -> bytes:
    """A real checkpoint whose tensor storage (``numel`` float32 zeros) is deflated."""
    plain = io.BytesIO()
    torch.save({"format": 1, "policy": {"w": torch.zeros(numel)}}, plain)
    out = io.BytesIO()
    with (
        zipfile.ZipFile(io.BytesIO(plain.getvalue())) as src,
        zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z,
    ):
        for name in src.namelist():
            z.writestr(name, src.read(name))
    return out.getvalue()


def test_torch_itself_inflates_a_deflated_checkpoint() -> None:
    """The case is real: torch.load reads a deflated storage (so a bomb would be
    inflated to its full size)."""
    state = torch.load(io.BytesIO(_bomb(1000)), weights_only=True)
    assert state["policy"]["w"].shape == (1000,)


BOMB = """
import io, sys, zipfile, torch
plain = io.BytesIO()
torch.save({"format": 1, "policy": {"w": torch.zeros(100 * 10**6)}}, plain)
with zipfile.ZipFile(io.BytesIO(plain.getvalue())) as src, zipfile.ZipFile(
    sys.argv[1], "w", zipfile.ZIP_DEFLATED
) as z:
    for name in src.namelist():
        z.writestr(name, src.read(name))
"""


@pytest.fixture(scope="module")
def bomb(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """400 MB of tensor in well under 1 MB, made in another process (so that this one's
    peak memory measures the read alone)."""
    path = tmp_path_factory.mktemp("bomb") / "best.pt"
    subprocess.run([sys.executable, "-c", BOMB, str(path)], check=True, timeout=120)
    assert path.stat().st_size < 10**6
    return path


@pytest.mark.parametrize("arrays", [False, True], ids=["torch", "no torch"])
def test_a_zip_bomb_checkpoint_is_refused_before_it_is_inflated(bomb: Path, arrays: bool) -> None:
    """Refused, naming the file, and the peak memory does not grow by the tensor."""
    path = bomb
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB
    with pytest.raises(LearningError, match=r"best\.pt: corrupt or not a modrobot checkpoint"):
        load_checkpoint(path, arrays=arrays)
    grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
    assert grown < 200 * 1024, f"peak memory grew by {grown / 1024:.0f} MiB"
