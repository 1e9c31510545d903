# Shapes that trajectory synthesis never produces (it draws boxes, cylinders, stepped brick stacks and
# the default scene's six objects): the benchmark's "objects unseen in training" scene.
# Same table and conventions as default.yaml: metres, yaw in degrees.
name: dexmove_unseen
description: >-
  Four objects of shapes the synthesis never made: regular triangular, pentagonal and hexagonal prisms
  and a flat T-shaped block.
table:
  size: [1.0, 0.8]
  friction: 0.5
objects:
  - name: triangle
    category: prism
    shape: mesh
    mesh: meshes/triangle_prism.obj   # circumradius 0.055 m, height 0.05 m
    mass: 0.15
    friction: 0.4
    color: orange
    pose: [-0.20, 0.20, 0]
  - name: pentagon
    category: prism
    shape: mesh
    mesh: meshes/pentagon_prism.obj   # circumradius 0.05 m, height 0.045 m
    mass: 0.2
    friction: 0.4
    color: purple
    pose: [0.05, 0.20, 0]
  - name: hexagon
    category: prism
    shape: mesh
    mesh: meshes/hexagon_prism.obj    # circumradius 0.045 m, height 0.06 m
    mass: 0.25
    friction: 0.35
    color: yellow
    pose: [-0.15, -0.20, 0]
  - name: t block
    category: block
    shape: compound                   # a flat T: a 0.16 m bar and a 0.10 m stem
    parts:
      - {size: [0.16, 0.04, 0.035], pos: [0.0, 0.03, 0.0]}
      - {size: [0.04, 0.10, 0.035], pos: [0.0, -0.02, 0.0]}
    mass: 0.2
    friction: 0.4
    color: white
    pose: [0.15, -0.15, 0]
regions:
  - {name: region 1, center: [0.38, 0.28], size: [0.15, 0.15]}
  - {name: region 2, center: [0.38, -0.28], size: [0.15, 0.15]}
