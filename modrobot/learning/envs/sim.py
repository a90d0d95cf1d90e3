"""The simulated scene of an assembly, compiled once per process and copied per task."""

from __future__ import annotations

import copy
from collections import OrderedDict

import mujoco

from ...assembly.assembly import Assembly
from ...assembly.outputs.mjcf import SimOptions
from ...assembly.outputs.scene import ROBOT_FILE, assembly_scene
from ...kinematics.workspace import estimate_reach

_SCENES: OrderedDict[str, mujoco.MjModel] = OrderedDict()
_MAX = 64


def scene_model(asm: Assembly, options: SimOptions | None = None) -> mujoco.MjModel:
    """A private copy of the compiled ``scene.xml`` of ``asm`` (robot, floor, target).

    It is compiled from the same ``robot.xml`` text a build writes, so a task simulates
    exactly what ``modrobot build`` produces.
    """
    options = options or SimOptions()
    key = f"{asm.key}:{options}"
    model = _SCENES.get(key)
    if model is None:
        robot = asm.to_mjcf(options)
        kin = asm.kinematics()
        reach = estimate_reach(kin, samples=256)
        text = assembly_scene(asm, kin.position(asm.home), reach)
        model = mujoco.MjModel.from_xml_string(text, assets={ROBOT_FILE: robot.encode()})
        _SCENES[key] = model
        while len(_SCENES) > _MAX:
            _SCENES.popitem(last=False)
    else:
        _SCENES.move_to_end(key)
    return copy.copy(model)
