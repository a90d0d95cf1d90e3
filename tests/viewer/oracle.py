"""The viewer tests' oracle: poses by a Pinocchio model built from the URDF, independent
of the viewer's own."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from modrobot import Assembly


def pinocchio_pose(asm: Assembly, q: np.ndarray) -> np.ndarray:
    """The end effector's pose at ``q`` by a Pinocchio model built here from the URDF."""
    model = pin.buildModelFromXML(asm.to_urdf())
    data = model.createData()
    v = np.zeros(model.nv)
    for name, value in zip(asm.joint_names, q, strict=True):
        v[model.joints[model.getJointId(name)].idx_v] = value
    pin.framesForwardKinematics(model, data, pin.integrate(model, pin.neutral(model), v))
    return np.array(data.oMf[model.getFrameId(asm.ee_frame)].homogeneous)


def pinocchio_position(asm: Assembly, q: np.ndarray) -> np.ndarray:
    return pinocchio_pose(asm, q)[:3, 3]
