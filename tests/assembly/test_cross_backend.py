"""Pinocchio and MuJoCo, built from the same URDF, agree: examples and random assemblies."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from modrobot import Assembly
from modrobot.assembly.outputs.validate import cross_check
from tests.conftest import ROBOT_EXAMPLES


@pytest.mark.parametrize("path", ROBOT_EXAMPLES, ids=lambda p: p.stem)
def test_examples_agree_compiled_and_written(path) -> None:
    """End-effector poses agree to 1e-9 m for the compiled model and for robot.xml."""
    asm = Assembly.from_yaml(path)
    assert cross_check(asm, asm.compile().mj_model, samples=40) < 1e-9
    written = mujoco.MjModel.from_xml_string(asm.to_mjcf())
    assert cross_check(asm, written, samples=40) < 1e-9


unit = st.floats(-1.0, 1.0, allow_nan=False)
small = st.floats(-0.08, 0.08, allow_nan=False)


@st.composite
def generic_arm(draw: st.DrawFn) -> list:
    """A random arm of generic modules with 1 to 12 actuated joints."""
    dof = draw(st.integers(1, 12))
    modules: list = [{"module": "fixed_base", "height": draw(st.floats(0.02, 0.5))}]
    for _ in range(dof):
        if draw(st.integers(0, 4)) == 0:
            modules.append(
                {
                    "module": "elbow",
                    "angle": draw(st.floats(-3.1, 3.1)),
                    "length": draw(st.floats(0.0, 0.1)),
                }
            )
        if draw(st.integers(0, 3)) == 0:
            modules.append({"module": "link", "length": draw(st.floats(0.02, 0.4))})
        axis = [draw(unit) for _ in range(3)]
        if max(abs(a) for a in axis) < 0.1:
            axis = [0.0, 0.0, 1.0]
        if draw(st.integers(0, 5)) == 0:
            modules.append(
                {
                    "module": "prismatic",
                    "axis": axis,
                    "limits": {"lower": 0.0, "upper": draw(st.floats(0.05, 0.25))},
                }
            )
        else:
            modules.append(
                {
                    "module": "revolute",
                    "axis": axis,
                    "offset": [draw(small), draw(small), draw(st.floats(0.0, 0.1))],
                    "out_offset": [draw(small), draw(small), draw(st.floats(0.0, 0.1))],
                }
            )
    modules.append({"module": "tool_flange", "length": draw(st.floats(0.0, 0.2))})
    return modules


@st.composite
def scara_arm(draw: st.DrawFn) -> list:
    """A SCARA with 1 to 12 joint modules of random yaws."""
    dof = draw(st.integers(1, 12))
    joints = [
        {"module": "scara_joint", "yaw": draw(st.floats(-3.1416, 3.1416))} for _ in range(dof)
    ]
    return ["scara_base", *joints, "scara_ee"]


@given(modules=st.one_of(generic_arm(), scara_arm()), seed=st.integers(0, 2**16))
def test_random_assemblies_agree(modules: list, seed: int) -> None:
    """For random valid assemblies of 1-12 DoF, the compiled MuJoCo model and robot.xml put
    the end effector where Pinocchio does (1e-9 m), at random q."""
    asm = Assembly.from_modules(modules, name="random")
    assert 1 <= asm.dof <= 12
    assert cross_check(asm, asm.compile().mj_model, samples=10, seed=seed) < 1e-9
    written = mujoco.MjModel.from_xml_string(asm.to_mjcf())
    assert cross_check(asm, written, samples=10, seed=seed) < 1e-9
    assert np.all(np.isfinite(asm.kinematics().jacobian(asm.home)))


@st.composite
def arm_branch(draw: st.DrawFn, side: str) -> list:
    """An arm of 1-4 generic joints (an adapter sometimes), a tool flange, and sometimes a
    gripper on it; its ids start with ``side``."""
    modules: list = []
    for k in range(draw(st.integers(1, 4))):
        if draw(st.integers(0, 4)) == 0:
            modules.append(
                {
                    "module": "adapter",
                    "id": f"{side}_a{k}",
                    "xyz": [draw(small), draw(small), draw(st.floats(0.0, 0.1))],
                    "rpy": [draw(st.floats(-3.1, 3.1)) for _ in range(3)],
                }
            )
        axis = [draw(unit) for _ in range(3)]
        if max(abs(a) for a in axis) < 0.1:
            axis = [1.0, 0.0, 0.0]
        if draw(st.integers(0, 5)) == 0:
            modules.append({"module": "prismatic", "id": f"{side}_p{k}", "axis": axis})
        else:
            modules.append(
                {
                    "module": "revolute",
                    "id": f"{side}_j{k}",
                    "axis": axis,
                    "rpy": [draw(st.floats(-3.1, 3.1)) for _ in range(3)],
                    "out_offset": [draw(small), draw(small), draw(st.floats(0.0, 0.1))],
                }
            )
    modules.append({"module": "tool_flange", "id": f"{side}_tool"})
    if draw(st.booleans()):
        modules.append(
            {"module": "gripper", "id": f"{side}_grip", "finger_length": draw(st.floats(0.01, 0.1))}
        )
    return modules


@st.composite
def generic_tree(draw: st.DrawFn) -> list:
    """A random tree: a torso (on a pedestal, or on a waist joint) carrying one to three
    arms on its named connectors, each perhaps ending in a two-finger gripper."""
    modules: list = [{"module": "fixed_base", "height": draw(st.floats(0.05, 0.8))}]
    if draw(st.booleans()):
        modules.append({"module": "revolute", "id": "waist", "axis": [0.0, 0.0, 1.0]})
    modules.append(
        {
            "module": "torso",
            "id": "torso",
            "width": draw(st.floats(0.1, 0.6)),
            "shoulder_angle": draw(st.floats(0.0, 3.1)),
        }
    )
    sides = draw(
        st.lists(st.sampled_from(["left", "right", "top"]), min_size=1, max_size=3, unique=True)
    )
    for side in sides:
        arm = draw(arm_branch(side))
        arm[0]["attach"] = f"torso.{side}"
        modules.extend(arm)
    return modules


@given(modules=generic_tree(), seed=st.integers(0, 2**16))
def test_random_trees_agree(modules: list, seed: int) -> None:
    """For random trees (a torso with one to three arms, grippers with two fingertip frames),
    the compiled MuJoCo model and robot.xml put every end-effector frame where Pinocchio
    does (1e-9 m), at random q."""
    asm = Assembly.from_modules(modules, name="tree")
    assert len(asm.ee_frames) >= 1 and asm.dof >= 1
    assert cross_check(asm, asm.compile().mj_model, samples=6, seed=seed) < 1e-9
    written = mujoco.MjModel.from_xml_string(asm.to_mjcf())
    assert cross_check(asm, written, samples=6, seed=seed) < 1e-9
