"""Robot families: valid samples, reproducible from a seed, written as specs with targets."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.cli import main
from modrobot.errors import LearningError
from modrobot.learning import Family
from tests.conftest import EXAMPLES

SCARA = EXAMPLES / "families" / "scara.yaml"


def test_samples_cover_the_dof_range_and_are_reproducible() -> None:
    """The SCARA family gives 2 to 6 joints; the same seed gives the same robots."""
    fam = Family.from_yaml(SCARA)
    assert fam.dof_range() == (2, 6)
    first = fam.sample(20, seed=7)
    again = fam.sample(20, seed=7)
    assert [a.key for a in first] == [a.key for a in again]
    dofs = {a.dof for a in first}
    assert dofs <= set(range(2, 7)) and len(dofs) >= 3
    yaws = [p[1] for a in first for i in a.instances[2:-1] for p in i.params]
    assert all(-0.3 <= y <= 0.3 for y in yaws)
    assert [a.key for a in fam.sample(20, seed=8)] != [a.key for a in first]


def test_generate_writes_specs_and_reachable_targets(tmp_path: Path) -> None:
    """`modrobot generate` writes specs that rebuild the samples, and targets that the
    robot reaches at the recorded joint values."""
    assert main(["generate", str(SCARA), "-n", "3", "--seed", "4", "-o", str(tmp_path)]) == 0
    index = json.loads((tmp_path / "index.json").read_text())
    assert [r["name"] for r in index] == ["scara_00", "scara_01", "scara_02"]
    samples = Family.from_yaml(SCARA).sample(3, seed=4)
    for row, sample in zip(index, samples, strict=True):
        asm = Assembly.from_yaml(tmp_path / row["spec"])
        assert asm.key == sample.key
        targets = json.loads((tmp_path / row["targets"]).read_text())["targets"]
        assert len(targets) == 8
        for t in targets:
            np.testing.assert_allclose(asm.kinematics().position(t["q"]), t["position"], atol=1e-12)
    assert (tmp_path / "tasks.yaml").is_file() and (tmp_path / "index.md").is_file()


def test_a_family_that_cannot_assemble_is_reported(tmp_path: Path) -> None:
    """A slot whose modules do not fit fails with the sample and the connector reason."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "name: bad\nmodules:\n  - scara_base\n  - repeat: [1, 2]\n    choose: "
        "[revolute]\n  - scara_ee\n"
    )
    with pytest.raises(LearningError, match=r"sample 0 does not assemble: .*cannot connect"):
        Family.from_yaml(bad).sample(1)
    with pytest.raises(LearningError, match="did you mean 'choose'"):
        Family.from_data({"modules": ["scara_base", {"repeat": 1, "chose": ["scara_ee"]}]})
