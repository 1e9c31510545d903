# DexMove desk, "Fric. B": the default desk's objects on a table crossed by four tape strips of
# different friction (the paper's Fric. B surface). Strips are 4 cm wide and run along y.
# Table frame: origin at the centre of the table top, x away from the robot, y to the robot's left,
# z up. Lengths in metres, yaw in degrees (counter-clockwise seen from above).
name: dexmove_desk_fric_b
description: >-
  The six DexMove benchmark objects on a table with four tape strips (friction 0.3, 0.7, 0.9, 1.2)
  crossing it along y, so pushes cross surfaces of different friction.
table:
  size: [1.0, 0.8]
  friction: 0.5
  patches:
    - {name: tape_1, center: [-0.20, 0.0], size: [0.04, 0.8], friction: 0.3}
    - {name: tape_2, center: [-0.05, 0.0], size: [0.04, 0.8], friction: 0.7}
    - {name: tape_3, center: [0.10, 0.0], size: [0.04, 0.8], friction: 0.9}
    - {name: tape_4, center: [0.25, 0.0], size: [0.04, 0.8], friction: 1.2}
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
