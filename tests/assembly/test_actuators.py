"""Servo gains in the module metadata give every example a well-damped joint response."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from modrobot import Assembly
from modrobot.learning.envs.sim import scene_model
from tests.conftest import ROBOT_EXAMPLES

POSES = {"arm_6dof": [0.3, 0.6, -0.9, 0.2, 0.5, 0.1]}


def step_response(asm: Assembly, joint: int, q0: np.ndarray, step: float = 0.5):
    """Joint ``joint``'s position, normalized (0 start, 1 target), over 3 s after a step."""
    model = scene_model(asm)
    data = mujoco.MjData(model)
    adr = [model.jnt_qposadr[model.joint(n).id] for n in asm.joint_names]
    data.qpos[adr] = q0
    data.ctrl[:] = q0
    data.ctrl[joint] = q0[joint] + step
    n = round(3.0 / model.opt.timestep)
    out = np.empty(n)
    for i in range(n):
        mujoco.mj_step(model, data)
        out[i] = data.qpos[adr[joint]]
    t = np.arange(1, n + 1) * model.opt.timestep
    return t, (out - q0[joint]) / step


@pytest.mark.parametrize("path", ROBOT_EXAMPLES, ids=lambda p: p.stem)
def test_joint_steps_settle_without_overshoot(path) -> None:
    """A 0.5 rad step on any joint overshoots by less than 5 % and stays within 2 % of the
    target from 2 s on."""
    asm = Assembly.from_yaml(path)
    q0 = np.array(POSES.get(path.stem, asm.home), dtype=float)
    for j, name in enumerate(asm.joint_names):
        t, resp = step_response(asm, j, q0)
        assert resp.max() - 1.0 < 0.05, f"{name} overshoots {100 * (resp.max() - 1):.1f} %"
        assert np.all(np.abs(resp[t >= 2.0] - 1.0) < 0.02), f"{name} not settled at 2 s"
