name: demo_desk
table:
  size: [1.0, 0.8]              # x, y extent (m)
  friction: 0.5
  patches:                      # optional friction strips
    - {name: tape_1, center: [0.05, 0.0], size: [0.04, 0.8], friction: 0.9}
objects:
  - name: book                  # unique; what language refers to
    shape: box                  # box | cylinder | compound | mesh
    size: [0.21, 0.15, 0.03]    # box: full extents; cylinder: [radius, height]
    mass: 0.5
    friction: 0.5               # optional
    color: blue                 # optional
    aliases: [novel]            # optional
    pose: [0.10, -0.15, 0]      # x (m), y (m), yaw (deg)
  - name: lego
    shape: compound
    parts:                      # boxes in the object frame
      - {size: [0.06, 0.03, 0.02], pos: [0, 0, 0]}
      - {size: [0.03, 0.03, 0.02], pos: [0.015, 0.0, 0.02]}
    mass: 0.1
    pose: [0.2, 0.1, 45]
  - name: mug
    shape: mesh
    mesh: meshes/mug.obj        # relative to the scene file
    scale: 1.0
    mass: 0.3
    pose: [0.0, 0.25, 0]
regions:
  - {name: region 1, center: [0.25, 0.25], size: [0.15, 0.15]}
people:
  - {name: person, position: [0.45, 0.45]}
