name: scara_ee
kind: tool
family: scara
id_prefix: ee
description: >
  End effector of the modular SCARA "E1": a pointer hanging from the last joint module's
  tool mount. Its frame (ee_link) is the point that reaches targets.
connectors:
  in:
    role: input
    link: link
    type: scara_tool
    size: 30
    gender: female
    description: mounts on a scara_joint's tool connector
end_effectors: [link]
