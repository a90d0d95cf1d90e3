name: scara_base
kind: base
family: scara
id_prefix: base
description: >
  Base of the modular SCARA "E1": a plate on the table and a column carrying the first
  joint module 0.08 m above the plate, 0.285 m behind the base frame's origin.
connectors:
  out:
    role: output
    link: motor
    type: scara_link
    size: 80
    gender: male
    description: top of the column, where the first scara_joint mounts
