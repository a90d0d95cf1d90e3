"""Workspace sampling: extent, dimension, area and volume, manipulability, target checks,
the report's summary, the plot and `modrobot workspace`."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from modrobot import Assembly, ConfigurationError, SpecError
from modrobot.cli import main
from modrobot.kinematics.workspace import check_targets, estimate_reach, sample_workspace
from tests.conftest import EXAMPLES

TWO_LINK = [
    "fixed_base",
    {"module": "revolute", "axis": [0, 1, 0], "offset": [0, 0, 0], "out_offset": [0, 0, 0.3]},
    {"module": "revolute", "axis": [0, 1, 0], "offset": [0, 0, 0], "out_offset": [0, 0, 0.25]},
    {"module": "tool_flange", "length": 0.0},
]
"""A planar arm of links 0.3 m and 0.25 m about parallel y axes: its reachable set is the
annulus of radii 0.05 m and 0.55 m in the x-z plane."""


def test_scara_workspace_is_a_disc_at_constant_height(scara4: Assembly) -> None:
    """The 4 DoF SCARA's end effector moves in the plane z = 0.4868 m (dimension 2), within
    the reach of its first axis; the area estimate is within 20 % of that disc's."""
    ws = sample_workspace(scara4.kinematics(), samples=5000)
    assert ws.dimension == 2 and ws.volume == 0.0
    np.testing.assert_allclose(ws.points[:, 2], 0.4868, atol=1e-12)
    assert ws.reach == pytest.approx(3 * 0.2251 + 0.245, abs=1e-4)
    radial = np.linalg.norm(ws.points[:, :2] - ws.origin[:2], axis=1)
    assert radial.max() <= ws.reach + 1e-9
    assert ws.area == pytest.approx(np.pi * ws.reach**2, rel=0.2)


def test_planar_two_link_area_and_manipulability() -> None:
    """For the planar two-link arm, the area estimate is within 5 % of the annulus
    pi (0.55^2 - 0.05^2), and the manipulability at each sample is l1 l2 |sin q2|."""
    kin = Assembly.from_modules(TWO_LINK, name="two_link").kinematics()
    ws = sample_workspace(kin, samples=20000, seed=1)
    assert ws.dimension == 2
    assert ws.area == pytest.approx(np.pi * (0.55**2 - 0.05**2), rel=0.05)
    d = ws.points - ws.origin
    r2 = np.einsum("ij,ij->i", d, d) - (d @ ws.axis) ** 2  # squared distance from the axis
    cos_q2 = (r2 - 0.3**2 - 0.25**2) / (2 * 0.3 * 0.25)
    expected = 0.3 * 0.25 * np.sqrt(np.clip(1 - cos_q2**2, 0, 1))
    np.testing.assert_allclose(ws.manipulability, expected, atol=1e-6)


def test_a_spatial_arm_has_a_volume() -> None:
    """A yaw-pitch-pitch arm with links 0.3 m reaches a ball of radius 0.6 m: dimension 3,
    volume within -10 % / +25 % of the ball's at 20000 samples."""
    kin = Assembly.from_modules(
        [
            "fixed_base",
            {"module": "revolute", "offset": [0, 0, 0], "out_offset": [0, 0, 0]},
            {
                "module": "revolute",
                "axis": [0, 1, 0],
                "offset": [0, 0, 0],
                "out_offset": [0, 0, 0.3],
            },
            {
                "module": "revolute",
                "axis": [0, 1, 0],
                "offset": [0, 0, 0],
                "out_offset": [0, 0, 0.3],
            },
            {"module": "tool_flange", "length": 0.0},
        ]
    ).kinematics()
    ws = sample_workspace(kin, samples=20000)
    ball = 4 / 3 * np.pi * 0.6**3
    assert ws.dimension == 3 and 0.9 * ball <= ws.volume <= 1.25 * ball
    assert ws.manipulability.min() >= 0.0 and ws.manipulability.max() > 0.0


def test_sampling_is_deterministic_and_checked(scara4: Assembly) -> None:
    """Equal seeds give equal samples; a non-positive sample count is an error."""
    kin = scara4.kinematics()
    a, b = sample_workspace(kin, samples=100, seed=3), sample_workspace(kin, samples=100, seed=3)
    np.testing.assert_array_equal(a.points, b.points)
    with pytest.raises(ConfigurationError, match="positive integer"):
        sample_workspace(kin, samples=0)


def test_targets_are_checked_by_inverse_kinematics(scara4: Assembly) -> None:
    """A point of the workspace is reachable; one below the SCARA's plane is not, at the
    height difference, with the closest point above it."""
    kin = scara4.kinematics()
    inside = kin.position([0.2, -0.4, 1.0, 0.3])
    below = inside - [0, 0, 0.1]
    ok, ko = check_targets(kin, [inside, below])
    assert ok.reachable and ok.distance <= 1e-9
    assert not ko.reachable and ko.distance == pytest.approx(0.1, abs=1e-6)
    np.testing.assert_allclose(ko.closest, inside, atol=1e-6)
    with pytest.raises(ConfigurationError, match="list of"):
        check_targets(kin, [0.1, 0.2, 0.3])


def test_the_build_report_summarizes_the_workspace(scara4: Assembly) -> None:
    """report.json has a workspace summary of 1000 samples: dimension, box, area."""
    ws = scara4.report()["workspace"]
    assert ws["samples"] == 1000 and ws["dimension"] == 2
    assert ws["bbox_min"][2] == ws["bbox_max"][2] == pytest.approx(0.4868)
    assert ws["area"] > 1.0 and ws["manipulability"]["unit"] == "m^2"


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_cli_workspace_writes_numbers_and_a_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`modrobot workspace` writes workspace.json (with the targets' reachability),
    workspace.md and a PNG plot whose pixels are not all alike."""
    targets = tmp_path / "targets.yaml"
    targets.write_text("targets:\n  - [0.3, 0.2, 0.4868]\n  - [1.5, 0.0, 0.4868]\n")
    out = tmp_path / "ws"
    code = main(
        [
            "workspace",
            str(EXAMPLES / "scara_4dof.yaml"),
            "--targets",
            str(targets),
            "-o",
            str(out),
            "--samples",
            "3000",
        ]
    )
    assert code == 0
    assert "NOT reachable" in capsys.readouterr().out
    data = json.loads((out / "workspace.json").read_text())
    assert [t["reachable"] for t in data["targets"]] == [True, False]
    assert data["dimension"] == 2 and data["samples"] == 3000
    assert "| no |" in (out / "workspace.md").read_text()
    png = (out / "workspace.png").read_bytes()
    width, height = _png_size(png)
    assert width > 600 and height > 300
    from matplotlib.image import imread

    pixels = imread(io.BytesIO(png))
    assert pixels.std() > 0.05


def test_cli_workspace_reports_bad_target_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A target with two coordinates is an error naming the file and the line."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("- [0.1, 0.2, 0.3]\n- [0.1, 0.2]\n")
    code = main(["workspace", str(EXAMPLES / "scara_4dof.yaml"), "--targets", str(bad)])
    err = capsys.readouterr().err
    assert code == 2 and f"{bad}:2: targets[1]: expected 3 numbers" in err
    assert "a list of 2 items" in err
    from modrobot.cli.kinematics import load_targets

    with pytest.raises(SpecError, match="unknown key 'target'"):
        bad.write_text("target: [[0, 0, 0]]\n")
        load_targets(str(bad))


def test_points_below_the_floor_are_reported_or_dropped() -> None:
    """The base stands on the floor (z = 0): the summary says which fraction of the
    samples puts the frame below it; above_floor=True keeps only the points above."""
    kin = Assembly.from_modules(TWO_LINK, name="two_link").kinematics()
    ws = sample_workspace(kin, samples=4000)
    below = float((ws.points[:, 2] < 0).mean())
    assert 0.05 < below < 0.95
    assert ws.summary()["below_floor"] == pytest.approx(below)
    above = sample_workspace(kin, samples=4000, above_floor=True)
    assert above.points[:, 2].min() >= 0.0
    assert above.samples == round(4000 * (1 - below))
    assert above.summary()["below_floor"] == pytest.approx(below)
    assert above.area < ws.area


def test_the_markdown_shows_the_measure_of_the_dimension(scara4: Assembly) -> None:
    """workspace.md has an area row for a planar workspace and a volume row for a 3-D
    one, never both; the fraction below the floor is a row too."""
    from modrobot.cli.kinematics import workspace_markdown

    arm = Assembly.from_yaml(EXAMPLES / "arm_6dof.yaml").kinematics()
    spatial = workspace_markdown(
        {"name": "a", "targets": [], **sample_workspace(arm, samples=500).summary()}
    )
    planar = workspace_markdown(
        {"name": "s", "targets": [], **sample_workspace(scara4.kinematics(), samples=500).summary()}
    )
    assert "| volume" in spatial and "| area" not in spatial
    assert "| area" in planar and "| volume" not in planar
    assert "| below the floor (z < 0) |" in spatial


def test_the_number_of_samples_is_bounded(scara4: Assembly) -> None:
    """More than MAX_SAMPLES configurations is refused before anything is allocated."""
    from modrobot.kinematics.workspace import MAX_SAMPLES

    with pytest.raises(ConfigurationError, match=f"at most {MAX_SAMPLES}"):
        sample_workspace(scara4.kinematics(), samples=MAX_SAMPLES + 1)
    from modrobot.cli import kinematics as cli_kinematics

    assert cli_kinematics.MAX_SAMPLES == MAX_SAMPLES  # the CLI checks it without NumPy


def _reach_recomputing_positions(kin: Any, samples: int, seed: int = 0) -> float:
    """estimate_reach as first written: the position at q computed again at the start of
    every refinement step (the same function, so the same numbers)."""
    origin, axis = kin.first_axis()
    rng = np.random.default_rng(seed)

    def dist(p: np.ndarray) -> float:
        d = p - origin
        return float(np.linalg.norm(d - d.dot(axis) * axis))

    low = np.where(np.isfinite(kin.lower), kin.lower, -np.pi)
    high = np.where(np.isfinite(kin.upper), kin.upper, np.pi)
    qs = [*rng.uniform(low, high, size=(samples, kin.dof)), kin.neutral()]
    points = np.array([kin.position(q) for q in qs]) - origin
    radial = points - np.outer(points @ axis, axis)
    scores = np.sqrt(np.einsum("ij,ij->i", radial, radial))
    best = float(scores.max())
    for i in np.argsort(scores)[-4:]:
        q = qs[int(i)].copy()
        step = 0.2
        current = dist(kin.position(q))
        for _ in range(60):
            d = kin.position(q) - origin
            radial = d - d.dot(axis) * axis
            norm = np.linalg.norm(radial)
            if norm < 1e-12:
                break
            grad = kin.jacobian(q)[:3].T @ (radial / norm)
            trial = np.clip(q + step * grad, low, high)
            value = dist(kin.position(trial))
            if value > current:
                q, current = trial, value
                step *= 1.5
            else:
                step *= 0.5
                if step < 1e-6:
                    break
        best = max(best, current)
    return best


@pytest.mark.parametrize("spec", ["scara_3dof", "scara_4dof", "arm_6dof"])
def test_the_reach_refinement_keeps_the_position_it_computed(spec: str) -> None:
    """estimate_reach keeps the end effector's position with the configuration it refines
    instead of computing it again each step: the same estimate, to the bit."""
    kin = Assembly.from_yaml(EXAMPLES / f"{spec}.yaml").kinematics()
    for samples in (128, 256):
        assert estimate_reach(kin, samples=samples) == _reach_recomputing_positions(kin, samples)
