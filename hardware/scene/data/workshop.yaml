# DexMove workshop bench: tools and household objects for language-driven handover and sorting.
# Table frame: origin at the centre of the table top, x away from the robot, y to the robot's left,
# z up. Lengths in metres, yaw in degrees (counter-clockwise seen from above). Landmarks are named
# points in the object frame (m) that tasks refer to ("the grip of the drill").
name: workshop
description: >-
  A cordless drill lying on its side, a screwdriver, a mug, two books of different sizes and colours
  and two cans, with a tray and two regions; Alice stands at the left edge, Bob beyond the far edge.
table:
  size: [1.0, 0.8]
  friction: 0.5
objects:
  - name: electric drill
    category: tool
    shape: compound              # body along x, grip along -y, lying on its side
    parts:
      - {size: [0.20, 0.06, 0.06], pos: [0.0, 0.03, 0.0]}
      - {size: [0.05, 0.10, 0.05], pos: [-0.05, -0.05, -0.005]}
    mass: 0.6
    friction: 0.5
    color: orange
    aliases: [drill, power drill]
    landmarks:
      - {name: grip, pos: [-0.05, -0.08], aliases: [handle]}
      - {name: chuck, pos: [0.10, 0.03], aliases: [tip, bit]}
    pose: [-0.20, 0.05, 0]
  - name: screwdriver
    category: tool
    shape: box
    size: [0.18, 0.03, 0.03]
    mass: 0.1
    friction: 0.5
    color: yellow
    landmarks:
      - {name: handle, pos: [-0.06, 0.0], aliases: [grip]}
      - {name: tip, pos: [0.09, 0.0]}
    pose: [0.05, 0.25, 90]
  - name: mug
    category: mug
    shape: cylinder
    size: [0.04, 0.10]
    mass: 0.3
    friction: 0.5
    color: white
    aliases: [cup]
    landmarks:
      - {name: handle, pos: [0.055, 0.0]}
    pose: [0.20, 0.20, 0]
  - name: red book
    category: book
    shape: box
    size: [0.15, 0.11, 0.02]
    mass: 0.3
    friction: 0.5
    color: red
    pose: [-0.25, -0.22, 0]
  - name: blue book
    category: book
    shape: box
    size: [0.21, 0.15, 0.03]
    mass: 0.5
    friction: 0.5
    color: blue
    aliases: [novel]
    pose: [0.0, -0.20, 0]
  - name: soda can
    category: can
    shape: cylinder
    size: [0.033, 0.12]
    mass: 0.3
    friction: 0.3
    color: red
    pose: [0.22, -0.05, 0]
  - name: paint can
    category: can
    shape: cylinder
    size: [0.05, 0.10]
    mass: 0.5
    friction: 0.3
    color: silver
    aliases: [tin]
    pose: [0.25, -0.25, 0]
regions:
  - {name: tray, center: [0.38, 0.28], size: [0.18, 0.18]}
  - {name: region 1, center: [-0.05, 0.28], size: [0.16, 0.16]}
  - {name: region 2, center: [0.38, 0.05], size: [0.16, 0.16]}
people:
  - {name: alice, position: [0.0, 0.65], yaw: -90}
  - {name: bob, position: [0.70, 0.0], yaw: 180}
