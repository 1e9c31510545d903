# Tidy the built-in desk: every one of its six objects to a new place. The mouse and the small can
# swap places (a cycle: the planner parks one of them), the book's place is where the large can is
# now (the can goes first) and the LEGO is straightened.
name: desk_tidy
scene: default                       # the built-in scene hardware/scene/data/default.yaml
targets:
  keyboard: [0.02, 0.0, 0]           # x (m), y (m), yaw (deg)
  mouse: {pose: [0.20, 0.20, 0]}     # where the small can is now
  small can: [0.05, 0.16, 0]         # where the mouse is now
  large can: [0.30, -0.22, 0]
  book: [0.05, -0.22, 0]             # partly where the large can is now
  lego: [-0.25, 0.22, 0]
