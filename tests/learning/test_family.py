"""Robot families: valid samples, reproducible from a seed, written as specs with targets."""

from __future__ import annotations

import json
import re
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


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "targets_per_robot: 8",
            "targets_per_robot: 2.5",
            r":8: targets_per_robot: expected an integer >= 1, got 2\.5",
        ),
        (
            "height: {uniform: [0.08, 0.16]}",
            "height: {uniform: [abc, 0.16]}",
            r":10: modules\[0\]\.height: uniform: expected \[low, high\]",
        ),
        (
            "length: {uniform: [0.12, 0.28]}",
            "length: {uniform: [0.28, 0.12]}",
            r":17: modules\[4\]\.choose\[0\]\[1\]\.length: uniform: .* low <= high",
        ),
        (
            "length: {uniform: [0.18, 0.32]}",
            "length: {uniform: [0.32]}",
            r":13: modules\[3\]\.length: uniform",
        ),
        (
            "{module: tool_flange, length: 0.06}",
            "{modul: tool_flange}",
            r":26: modules\[6\]: expected a module's name or a mapping with 'module'",
        ),
    ],
)
def test_family_values_of_the_wrong_kind_name_the_line(
    tmp_path: Path, old: str, new: str, message: str
) -> None:
    """A family's bad distribution, count or module item is an error at load time naming
    the file, the line and the item (was a ValueError or IndexError when sampling)."""
    text = (EXAMPLES / "families" / "arm.yaml").read_text()
    assert old in text
    path = tmp_path / "fam.yaml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(LearningError, match=re.escape(str(path)) + message):
        Family.from_yaml(path)
