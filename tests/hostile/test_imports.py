"""Odd and hostile URDFs given to `modrobot import-urdf`, as data.

An import succeeds only when the spec it wrote builds (`modrobot build` of it exits 0) and
reproduces the original's forward kinematics (Pinocchio, from the original file); otherwise
it exits 2 with one line saying what failed, and leaves nothing behind.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from modrobot import Assembly
from modrobot.cli import main

INERTIA = 'ixx="{0}" ixy="0" ixz="0" iyy="{0}" iyz="0" izz="{0}"'

TEMPLATE = """<?xml version="1.0"?>
<robot name="odd">
  <link name="base">
    <inertial><mass value="2"/><inertia {base_inertia}/></inertial>
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    {shoulder_limit}
  </joint>
  <link name="upper">
    <inertial><origin xyz="0 0 0.1"/><mass value="{upper_mass}"/>
      <inertia {upper_inertia}/></inertial>
    {upper_geometry}
  </link>
  <joint name="sensor_joint" type="fixed">
    <parent link="upper"/><child link="sensor"/><origin xyz="0.02 0 0.15" rpy="0 0.5 0"/>
  </joint>
  <link name="sensor">
    <inertial><origin xyz="0.01 0 0"/><mass value="{sensor_mass}"/>
      <inertia {sensor_inertia}/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 0.2" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    {elbow_limit}
  </joint>
  <link name="lower">
    <inertial><origin xyz="0 0 0.1"/><mass value="{lower_mass}"/>
      <inertia {lower_inertia}/></inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="lower"/><child link="tool"/><origin xyz="0 0 0.2"/>
  </joint>
  <link name="tool">
    <inertial><mass value="{tool_mass}"/><inertia {tool_inertia}/></inertial>
  </link>
</robot>
"""

LIMIT = '<limit lower="-2" upper="2" velocity="3" effort="40"/>'

DEFAULTS = {
    "base_inertia": INERTIA.format(0.01),
    "shoulder_limit": LIMIT,
    "elbow_limit": LIMIT,
    "upper_mass": 1,
    "upper_inertia": INERTIA.format(0.004),
    "upper_geometry": "",
    "sensor_mass": 0.2,
    "sensor_inertia": INERTIA.format(1e-4),
    "lower_mass": 0.5,
    "lower_inertia": INERTIA.format(0.002),
    "tool_mass": 0.05,
    "tool_inertia": INERTIA.format(1e-5),
}


@dataclass(frozen=True)
class Case:
    """One URDF: the template with ``changes``; the import either succeeds (``note`` in its
    notes, if given) or fails with ``error`` in its one-line message."""

    name: str
    changes: dict[str, object]
    note: str | None = None
    error: str | None = None


ZERO = INERTIA.format(0)

CASES = [
    Case("plain", {}),
    # Point masses and degenerate inertias (SO-101, Talos, Tiago, Baxter have them).
    Case(
        "point-mass sensor (fixed), merged into its parent",
        {"sensor_mass": 0.1, "sensor_inertia": ZERO},
        note="'sensor': inertia not physical",
    ),
    Case(
        "nearly massless point sensor (1e-9 kg, SO-101's tool frame)",
        {"sensor_mass": 1e-9, "sensor_inertia": ZERO},
        note="merged into 'upper'",
    ),
    Case(
        "point-mass tool at the chain's tip (its own module)",
        {"tool_mass": 1e-4, "tool_inertia": ZERO},
        note="'tool': inertia not physical",
    ),
    Case(
        "negative principal moment on a fixed link (Tiago's antennas)",
        {"sensor_inertia": 'ixx="2e-8" ixy="6e-8" ixz="1e-8" iyy="3e-8" iyz="8e-9" izz="4e-8"'},
        note="merged into 'upper'",
    ),
    Case(
        "moving link with a point mass",
        {"lower_inertia": ZERO},
        note="'lower': inertia not physical",
    ),
    Case(
        "moving link whose inertia breaks the triangle inequality",
        {"lower_inertia": 'ixx="0.01" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"'},
        note="'lower': inertia not physical",
    ),
    Case(
        "plate-like moving link (two moments near zero, anymal's hatch)",
        {"lower_inertia": 'ixx="1e-19" ixy="0" ixz="0" iyy="1e-19" iyz="0" izz="0.003"'},
        note="'lower': inertia not physical",
    ),
    Case("massless moving link", {"lower_mass": 0, "tool_mass": 0}, note="has no mass"),
    # Revolute joints without limits (double_pendulum.urdf).
    Case(
        "revolute without <limit>",
        {"elbow_limit": ""},
        note="joint 'elbow' (revolute) has no lower/upper limit: assumed [-pi, pi]",
    ),
    Case(
        "revolute with lower = upper = 0, no effort or velocity",
        {"elbow_limit": '<limit lower="0" upper="0" effort="0" velocity="0"/>'},
        note="assumed [-pi, pi]",
    ),
    Case(
        "revolute with effort and velocity only",
        {"shoulder_limit": '<limit effort="10" velocity="2"/>'},
        note="joint 'shoulder' (revolute) has no lower/upper limit",
    ),
    # Refused, with what failed.
    Case(
        "revolute locked at a nonzero position",
        {"elbow_limit": '<limit lower="1" upper="1" velocity="3" effort="40"/>'},
        error="lower limit 1 is not below upper 1",
    ),
    Case(
        "a mesh MuJoCo cannot load (one triangle): the written spec does not build",
        {"upper_geometry": '<collision><geometry><mesh filename="flat.stl"/></geometry>'
         "</collision>"},
        error="the imported spec does not build",
    ),
    Case(
        "an endless mesh file",
        {"upper_geometry": '<visual><geometry><mesh filename="/dev/zero"/></geometry></visual>'},
        error="/dev/zero",
    ),
]  # fmt: skip


def _write_case(folder: Path, case: Case) -> Path:
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    flat = trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], [[0, 1, 2]], process=False)
    flat.export(str(folder / "flat.stl"))
    urdf = folder / "odd.urdf"
    urdf.write_text(TEMPLATE.format(**{**DEFAULTS, **case.changes}))
    return urdf


def fk_error(case: Case, spec: Path, samples: int = 20, seed: int = 3) -> float:
    """Largest difference between the original's tool pose (Pinocchio, from the URDF of
    ``case``) and the reassembled spec's, at random q (the joints keep their names).

    Pinocchio (urdfdom) refuses a revolute joint without ``<limit>``: it reads the same
    document with an empty one, which FK does not depend on."""
    empty = {k: '<limit effort="0" velocity="0"/>' for k, v in case.changes.items() if v == ""}
    original = pin.buildModelFromXML(TEMPLATE.format(**{**DEFAULTS, **case.changes, **empty}))
    data = original.createData()
    kin = Assembly.from_yaml(spec).kinematics()
    tool = original.getFrameId("tool", pin.FrameType.BODY)
    assert list(kin.joint_names) == ["shoulder_joint", "elbow_joint"]
    idx = [original.joints[original.getJointId(n)].idx_q for n in ("shoulder", "elbow")]
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(samples):
        q = kin.random_configuration(rng)
        q_orig = pin.neutral(original)
        q_orig[idx] = q
        pin.framesForwardKinematics(original, data, q_orig)
        want = data.oMf[tool].homogeneous
        worst = max(worst, float(np.abs(want - kin.fk(q, "tool_link")).max()))
    return worst


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_odd_urdfs(case: Case, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Each odd URDF either imports into a spec that builds, with exact FK and the repair
    noted, or is refused with exit 2, one line, and no output folder."""
    urdf = _write_case(tmp_path / "src", case)
    out = tmp_path / "out"
    code = main(["import-urdf", str(urdf), "--tip", "tool", "-o", str(out)])
    captured = capsys.readouterr()
    if case.error is not None:
        err = captured.err.strip().splitlines()
        assert code == 2, captured.out
        assert len(err) == 1 and err[0].startswith("error: ") and case.error in err[0], err
        assert "Traceback" not in captured.err
        assert not out.exists()
        assert [p.name for p in tmp_path.iterdir()] == ["src"]  # no temporary folder left
        return
    assert code == 0, captured.err
    if case.note is not None:
        assert case.note in captured.out
    spec = out / "odd.yaml"
    assert main(["build", str(spec), "-o", str(tmp_path / "build")]) == 0, capsys.readouterr()
    assert fk_error(case, spec) <= 1e-9


def test_an_endless_urdf_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`import-urdf /dev/zero` reads at most the limit + 1 bytes and exits 2."""
    assert main(["import-urdf", "/dev/zero", "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "/dev/zero" in err[0] and "at most" in err[0]
    assert not (tmp_path / "out").exists()


def test_a_urdf_fed_through_a_pipe_is_bounded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A named pipe fed without end is refused once past the limit (not read to the end)."""
    fifo = tmp_path / "robot.urdf"
    os.mkfifo(fifo)
    stop = threading.Event()

    def feed() -> None:
        try:
            with fifo.open("wb") as f:
                while not stop.is_set():
                    f.write(b" " * 65536)
        except BrokenPipeError:
            pass

    t = threading.Thread(target=feed, daemon=True)
    t.start()
    try:
        assert main(["import-urdf", str(fifo), "-o", str(tmp_path / "out")]) == 2
    finally:
        stop.set()
        t.join(timeout=5)
    assert "at most" in capsys.readouterr().err


def test_a_too_large_mesh_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A mesh above the mesh limit is refused, naming it, before it is parsed."""
    from modrobot.importers import meshes

    monkeypatch.setattr(meshes, "MESH_LIMIT", 100)
    case = Case("mesh", {"upper_geometry": '<visual><geometry><mesh filename="flat.stl"/>'
                         "</geometry></visual>"})  # fmt: skip
    urdf = _write_case(tmp_path / "src", case)
    assert main(["import-urdf", str(urdf), "--tip", "tool", "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "flat.stl" in err and "at most" in err
    assert not (tmp_path / "out").exists()


def test_external_entities_are_not_read(tmp_path: Path) -> None:
    """An external entity in the URDF is not expanded: no file of the machine ends up in
    the import (its text stays out of the spec and modules), or the import is refused."""
    secret = tmp_path / "secret.txt"
    secret.write_text("TOPSECRET")
    text = TEMPLATE.format(**DEFAULTS).replace(
        '<?xml version="1.0"?>',
        f'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY s SYSTEM "file://{secret}">]>',
    )
    text = text.replace('<robot name="odd">', '<robot name="odd"><material name="&s;"/>')
    urdf = tmp_path / "odd.urdf"
    urdf.write_text(text)
    out = tmp_path / "out"
    code = main(["import-urdf", str(urdf), "--tip", "tool", "-o", str(out)])
    assert code in (0, 2)
    if out.exists():
        for f in out.rglob("*"):
            if f.is_file() and f.suffix != ".stl":
                assert "TOPSECRET" not in f.read_text()
