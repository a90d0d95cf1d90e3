# A tree: a torso on a waist carrying two arms, a gripper on the right one (tests of
# trees and of the ROS 2 export).
name: dual_arm
modules:
  - {module: fixed_base, height: 0.6}
  - {module: revolute, id: waist}
  - {module: torso, id: torso}
  - {module: revolute, id: l_shoulder, axis: [1, 0, 0]}
  - {module: link, id: l_arm, length: 0.25}
  - {module: revolute, id: l_elbow, axis: [1, 0, 0]}
  - {module: tool_flange, id: l_hand}
  - {module: revolute, id: r_shoulder, axis: [1, 0, 0], attach: torso.right}
  - {module: link, id: r_arm, length: 0.25}
  - {module: revolute, id: r_elbow, axis: [1, 0, 0]}
  - {module: tool_flange, id: r_hand}
  - {module: gripper, id: r_grip}
