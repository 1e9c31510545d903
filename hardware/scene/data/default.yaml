# DexMove desk: the paper's six benchmark objects on a 1.0 m x 0.8 m table.
# Table frame: origin at the centre of the table top, x away from the robot, y to the robot's left,
# z up. Lengths in metres, yaw in degrees (counter-clockwise seen from above).
name: dexmove_desk
description: >-
  The six benchmark objects of DexMove (LEGO, keyboard, mouse, book, large can, small can) within
  reach of the hand, two target regions on the far half and a person beyond the far edge.
table:
  size: [1.0, 0.8]
  friction: 0.5
objects:
  - name: lego
    category: toy
    shape: compound              # four 2x4 toy bricks, stepped; frame at the footprint's centre
    parts:
      - {size: [0.064, 0.032, 0.0192], pos: [-0.008, -0.016, 0.0]}
      - {size: [0.064, 0.032, 0.0192], pos: [0.008, 0.016, 0.0]}
      - {size: [0.064, 0.032, 0.0192], pos: [0.0, 0.0, 0.0192]}
      - {size: [0.032, 0.032, 0.0192], pos: [0.008, 0.0, 0.0384]}
    mass: 0.1
    friction: 0.4
    color: red
    pose: [-0.20, 0.20, 30]
  - name: keyboard
    category: keyboard
    shape: box
    size: [0.44, 0.135, 0.03]
    mass: 0.55
    friction: 0.4
    color: black
    pose: [0.05, 0.0, 0]
  - name: mouse
    category: mouse
    shape: mesh
    mesh: meshes/mouse.obj       # 0.115 x 0.062 x 0.038 m, origin at its bounding-box centre
    mass: 0.09
    friction: 0.3
    color: gray
    aliases: [computer mouse]
    pose: [0.05, 0.16, 0]
  - name: book
    category: book
    shape: box
    size: [0.21, 0.15, 0.03]
    mass: 0.5
    friction: 0.5
    color: blue
    aliases: [novel]
    pose: [-0.15, -0.22, 0]
  - name: large can
    category: can
    shape: cylinder
    size: [0.05, 0.12]           # radius, height
    mass: 0.4
    friction: 0.3
    color: silver
    aliases: [big can]
    pose: [0.19, -0.20, 0]
  - name: small can
    category: can
    shape: cylinder
    size: [0.033, 0.09]
    mass: 0.2
    friction: 0.3
    color: green
    aliases: [little can]
    pose: [0.20, 0.20, 0]
regions:
  - {name: region 1, center: [0.38, 0.28], size: [0.15, 0.15]}
  - {name: region 2, center: [0.38, -0.28], size: [0.15, 0.15]}
people:
  - {name: person, position: [0.70, 0.0], yaw: 180}   # beyond the far edge, facing the robot
