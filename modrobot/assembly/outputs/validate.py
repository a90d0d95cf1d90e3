"""End-to-end checks of an assembly: every backend loads it and they agree."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from ...errors import BuildError
from .build import render_outputs
from .scene import ROBOT_FILE

if TYPE_CHECKING:
    from ..assembly import Assembly

AGREEMENT = 1e-9
"""Largest accepted distance between Pinocchio's and MuJoCo's end effector [m]."""


def cross_check(asm: Assembly, model: mujoco.MjModel, samples: int = 50, seed: int = 0) -> float:
    """Largest distance between Pinocchio's and ``model``'s end-effector frames over
    ``samples`` random configurations (and home) [m]."""
    kin = asm.kinematics()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    qadr = [model.jnt_qposadr[model.joint(name).id] for name in asm.joint_names]
    sites = [model.site(frame).id for frame in asm.ee_frames]
    worst = 0.0
    for k in range(samples + 1):
        q = asm.home if k == 0 else kin.random_configuration(rng)
        data.qpos[:] = 0.0
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        for frame, site in zip(asm.ee_frames, sites, strict=True):
            pose = kin.fk(q, frame)
            worst = max(worst, float(np.abs(data.site_xpos[site] - pose[:3, 3]).max()))
            worst = max(
                worst, float(np.abs(data.site_xmat[site].reshape(3, 3) - pose[:3, :3]).max())
            )
    return worst


def simulate(model: mujoco.MjModel, seconds: float = 1.0, seed: int = 0) -> dict[str, Any]:
    """Step ``model`` under random position targets; report warnings and instability."""
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    low, high = model.actuator_ctrlrange[:, 0].copy(), model.actuator_ctrlrange[:, 1].copy()
    unlimited = model.actuator_ctrllimited == 0
    low[unlimited], high[unlimited] = -np.pi, np.pi
    steps = round(seconds / model.opt.timestep)
    for i in range(steps):
        if i % 50 == 0:
            data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data)
    warnings = {
        mujoco.mjtWarning(i).name: int(data.warning[i].number)
        for i in range(len(data.warning))
        if data.warning[i].number > 0
    }
    finite = bool(np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel)))
    return {"steps": steps, "warnings": warnings, "finite": finite}


def validate_assembly(asm: Assembly) -> list[dict[str, str]]:
    """Run every check; raises :class:`BuildError` on the first that fails."""
    checks: list[dict[str, str]] = []
    outputs = render_outputs(asm, validate=True)
    checks.append(
        {
            "check": "spec resolves, connectors fit",
            "result": f"{len(asm.instances)} modules, {asm.dof} DoF",
        }
    )
    checks.append({"check": "URDF valid (yourdfpy)", "result": f"{len(asm.urdf.links)} links"})
    compiled = asm.compile()
    model = compiled.mj_model
    checks.append(
        {
            "check": "MuJoCo compiles",
            "result": f"{model.nbody} bodies, {model.ngeom} geoms, {model.nu} actuators",
        }
    )
    checks.append(
        {
            "check": "Pinocchio builds",
            "result": f"nq={compiled.pin_model.nq}, {compiled.pin_model.nframes} frames",
        }
    )
    err = cross_check(asm, model)
    if err > AGREEMENT:
        raise BuildError(f"Pinocchio and MuJoCo disagree by {err:.3g} m (limit {AGREEMENT:g})")
    written = mujoco.MjModel.from_xml_string(outputs["robot.xml"])
    err_xml = cross_check(asm, written)
    if err_xml > AGREEMENT:
        raise BuildError(f"robot.xml and Pinocchio disagree by {err_xml:.3g} m")
    checks.append(
        {
            "check": "Pinocchio = MuJoCo end effector",
            "result": f"max {err:.1e} m (compiled), {err_xml:.1e} m (robot.xml)",
        }
    )
    scene = mujoco.MjModel.from_xml_string(
        outputs["scene.xml"], assets={ROBOT_FILE: outputs["robot.xml"].encode()}
    )
    sim = simulate(scene)
    if sim["warnings"] or not sim["finite"]:
        raise BuildError(f"simulation under random controls is unstable: {sim}")
    checks.append(
        {
            "check": "1 s of simulation, random controls",
            "result": f"{sim['steps']} steps, no warning",
        }
    )
    return checks
