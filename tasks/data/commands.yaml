# Language commands with the goals they must produce: the parse benchmark (`dexmove bench parse`).
# A command is right when its goals name the same objects in the same order and each target is within
# 2 cm and 5 degrees (yaw ignored for cylinders), or when it expects an error and the parser raises it
# (`error: clarify` = ClarificationError, naming exactly `candidates` when given; `error: config` = any
# other ConfigError such as "no free place").
# Expected values are worked out by hand from the scene files and the rules in docs/tasks.md
# (directions: forward +x, left +y; "left of X": beside X's outline with a 2 cm gap; handover: at the
# table edge nearest the person, 3 cm inside; regions: their centre when free).
# goals: [object, x (m), y (m), yaw (deg)]; context: the state before the command (last: the object
# "it" means; poses: objects that were moved there earlier, which makes "back" mean the scene pose).
tolerance: {pos_m: 0.02, yaw_deg: 5.0}
commands:
  # --------------------------------------------------------------- default scene: displacements
  - {scene: default, kind: displacement, text: "push the book 10 cm forward", goals: [[book, -0.05, -0.22, 0]]}
  - {scene: default, kind: displacement, text: "move the novel forward by 5 cm", goals: [[book, -0.10, -0.22, 0]]}
  - {scene: default, kind: displacement, text: "slide the book 5 cm to the right", goals: [[book, -0.15, -0.27, 0]]}
  - {scene: default, kind: displacement, text: "move the large can 10 cm forward", goals: [[large can, 0.29, -0.20, 0]]}
  - {scene: default, kind: displacement, text: "push the big can 8 cm to the right", goals: [[large can, 0.19, -0.28, 0]]}
  - {scene: default, kind: displacement, text: "move the small can 5 cm back", goals: [[small can, 0.15, 0.20, 0]]}
  - {scene: default, kind: displacement, text: "move the keyboard 3 cm back", goals: [[keyboard, 0.02, 0.0, 0]]}
  - {scene: default, kind: displacement, text: "move the mouse 4 cm to the left", goals: [[mouse, 0.05, 0.20, 0]]}
  - {scene: default, kind: displacement, text: "move the lego 10 cm forward", goals: [[lego, -0.10, 0.20, 30]]}
  - {scene: default, kind: displacement, text: "nudge the small can 2 cm forward", goals: [[small can, 0.22, 0.20, 0]]}
  - {scene: default, kind: displacement, text: "move the large can 15 mm left", goals: [[large can, 0.19, -0.185, 0]]}
  - {scene: default, kind: displacement, text: "push the book 0.05 m forward", goals: [[book, -0.10, -0.22, 0]]}
  - {scene: default, kind: displacement, text: "please move the book forward 10 centimetres", goals: [[book, -0.05, -0.22, 0]]}
  - {scene: default, kind: displacement, text: "move the lego 5 cm towards the robot", goals: [[lego, -0.25, 0.20, 30]]}
  - {scene: default, kind: displacement, text: "move the mouse to the left", goals: [[mouse, 0.05, 0.26, 0]]}
  # --------------------------------------------------------------- colours, shapes, sizes, aliases
  - {scene: default, kind: attribute, text: "move the black object 2 cm forward", goals: [[keyboard, 0.07, 0.0, 0]]}
  - {scene: default, kind: attribute, text: "move the green can 5 cm to the right", goals: [[small can, 0.20, 0.15, 0]]}
  - {scene: default, kind: attribute, text: "move the silver can forward 10 centimeters", goals: [[large can, 0.29, -0.20, 0]]}
  - {scene: default, kind: attribute, text: "move the red object 5 cm to the left", goals: [[lego, -0.20, 0.25, 30]]}
  - {scene: default, kind: attribute, text: "push the blue one 10 cm forward", goals: [[book, -0.05, -0.22, 0]]}
  - {scene: default, kind: attribute, text: "move the grey object 3 cm left", goals: [[mouse, 0.05, 0.19, 0]]}
  - {scene: default, kind: attribute, text: "move the computer mouse 2 cm forward", goals: [[mouse, 0.07, 0.16, 0]]}
  - {scene: default, kind: attribute, text: "move the little can 3 cm to the left", goals: [[small can, 0.20, 0.23, 0]]}
  - {scene: default, kind: attribute, text: "push the larger can 5 cm forward", goals: [[large can, 0.24, -0.20, 0]]}
  - {scene: default, kind: attribute, text: "push the smallest can 5 cm forward", goals: [[small can, 0.25, 0.20, 0]]}
  - {scene: default, kind: attribute, text: "move the blue book 5 cm to the right", goals: [[book, -0.15, -0.27, 0]]}
  - {scene: default, kind: attribute, text: "move the rectangular blue thing 5 cm forward", goals: [[book, -0.10, -0.22, 0]]}
  # --------------------------------------------------------------- fuzzy: spellings resolve, other words are questions
  - {scene: default, kind: fuzzy, text: "move the bok 5 cm forward", goals: [[book, -0.10, -0.22, 0]]}
  - {scene: default, kind: fuzzy, text: "move the keybaord 2 cm back", goals: [[keyboard, 0.03, 0.0, 0]]}
  - {scene: default, kind: fuzzy, text: "move the laptop to region 1", error: clarify, candidates: [keyboard, mouse, book]}
  - {scene: default, kind: fuzzy, text: "move the paperback 5 cm forward", error: clarify, candidates: [book, keyboard, mouse]}
  - {scene: default, kind: fuzzy, text: "push the toy bricks 5 cm forward", goals: [[lego, -0.15, 0.20, 30]]}
  - {scene: default, kind: fuzzy, text: "move the computer keyboard 2 cm back", goals: [[keyboard, 0.03, 0.0, 0]]}
  - {scene: default, kind: fuzzy, text: "move the textbook 5 cm to the right", error: clarify, candidates: [book, large can, keyboard]}
  - {scene: default, kind: fuzzy, text: "push the trackpad 2 cm left", error: clarify, candidates: [mouse, keyboard, lego]}
  - {scene: default, kind: fuzzy, text: "move the lego bricks 5 cm forward", goals: [[lego, -0.15, 0.20, 30]]}
  # --------------------------------------------------------------- rotations and facing
  - {scene: default, kind: rotation, text: "rotate the book by 45 degrees", goals: [[book, -0.15, -0.22, 45]]}
  - {scene: default, kind: rotation, text: "turn the keyboard 10 degrees clockwise", goals: [[keyboard, 0.05, 0.0, -10]]}
  - {scene: default, kind: rotation, text: "rotate the lego to 0 degrees", goals: [[lego, -0.20, 0.20, 0]]}
  - {scene: default, kind: rotation, text: "rotate the book 90 degrees counterclockwise", goals: [[book, -0.15, -0.22, 90]]}
  - {scene: default, kind: rotation, text: "turn the mouse by 30 degrees", goals: [[mouse, 0.05, 0.16, 30]]}
  - {scene: default, kind: rotation, text: "spin the book around", goals: [[book, -0.15, -0.22, 180]]}
  - {scene: default, kind: rotation, text: "rotate the lego by 15 degrees clockwise", goals: [[lego, -0.20, 0.20, 15]]}
  - {scene: default, kind: rotation, text: "rotate the keyboard by 5°", goals: [[keyboard, 0.05, 0.0, 5]]}
  - {scene: default, kind: rotation, text: "rotate the book a quarter turn", goals: [[book, -0.15, -0.22, 90]]}
  - {scene: default, kind: rotation, text: "turn the lego 60 degrees anticlockwise", goals: [[lego, -0.20, 0.20, 90]]}
  - {scene: default, kind: facing, text: "turn the book to face the person", goals: [[book, -0.15, -0.22, 14.51]]}
  - {scene: default, kind: facing, text: "turn the mouse to face the person", goals: [[mouse, 0.05, 0.16, -13.83]]}
  # --------------------------------------------------------------- regions
  - {scene: default, kind: region, text: "move the book to region 1", goals: [[book, 0.38, 0.28, 0]]}
  - {scene: default, kind: region, text: "push the small can into region 2", goals: [[small can, 0.38, -0.28, 0]]}
  - {scene: default, kind: region, text: "move the large can to the second region", goals: [[large can, 0.38, -0.28, 0]]}
  - {scene: default, kind: region, text: "move the mouse to region one", goals: [[mouse, 0.38, 0.28, 0]]}
  - {scene: default, kind: region, text: "put the lego in region 2", goals: [[lego, 0.38, -0.28, 30]]}
  - {scene: default, kind: region, text: "move the big can to region 1", goals: [[large can, 0.38, 0.28, 0]]}
  - {scene: default, kind: region, text: "slide the green can to region 1", goals: [[small can, 0.38, 0.28, 0]]}
  # --------------------------------------------------------------- relative to other objects
  - {scene: default, kind: relative, text: "put the small can to the right of the book", goals: [[small can, -0.15, -0.348, 0]]}
  - {scene: default, kind: relative, text: "put the small can in front of the keyboard", goals: [[small can, -0.223, 0.0, 0]]}
  - {scene: default, kind: relative, text: "move the large can behind the keyboard", goals: [[large can, 0.34, 0.0, 0]]}
  - {scene: default, kind: relative, text: "put the large can next to the small can", goals: [[large can, 0.303, 0.20, 0]]}
  - {scene: default, kind: relative, text: "put the small can between the large can and the book", goals: [[small can, 0.02, -0.21, 0]]}
  - {scene: default, kind: relative, text: "move the mouse between the lego and the small can", goals: [[mouse, 0.0, 0.20, 0]]}
  - {scene: default, kind: relative, text: "put the small can behind the book", goals: [[small can, 0.008, -0.22, 0]]}
  - {scene: default, kind: relative, text: "put the large can in front of the book", goals: [[large can, -0.325, -0.22, 0]]}
  - {scene: default, kind: relative, text: "put the mouse behind the large can", goals: [[mouse, 0.3175, -0.20, 0]]}
  - {scene: default, kind: relative, text: "place the small can to the left of the large can", error: config}
  # --------------------------------------------------------------- handover
  - {scene: default, kind: handover, text: "hand the small can to the person", goals: [[small can, 0.437, 0.0, 0]]}
  - {scene: default, kind: handover, text: "hand the mouse to the person", goals: [[mouse, 0.4125, 0.0, 0]]}
  - {scene: default, kind: handover, text: "pass the large can to the person", goals: [[large can, 0.42, 0.0, 0]]}
  - {scene: default, kind: handover, text: "bring the small can to the person", goals: [[small can, 0.437, 0.0, 0]]}
  # --------------------------------------------------------------- context: "it", "back", "the bigger one"
  - {scene: default, kind: put_back, text: "put the book back where it was", context: {last: book, poses: {book: [0.38, 0.28, 0]}}, goals: [[book, -0.15, -0.22, 0]]}
  - {scene: default, kind: put_back, text: "put it back", context: {last: book, poses: {book: [0.38, 0.28, 0]}}, goals: [[book, -0.15, -0.22, 0]]}
  - {scene: default, kind: put_back, text: "return the big can", context: {last: mouse, poses: {large can: [0.29, -0.20, 0]}}, goals: [[large can, 0.19, -0.20, 0]]}
  - {scene: default, kind: pronoun, text: "rotate it by 20 degrees", context: {last: mouse}, goals: [[mouse, 0.05, 0.16, 20]]}
  - {scene: default, kind: pronoun, text: "move the bigger one 5 cm forward", context: {last: small can}, goals: [[large can, 0.24, -0.20, 0]]}
  - {scene: default, kind: pronoun, text: "now move the smaller one to region 1", context: {last: large can}, goals: [[small can, 0.38, 0.28, 0]]}
  # --------------------------------------------------------------- several goals in one command
  - {scene: default, kind: sequence, text: "move the book to region 1 and then rotate it by 90 degrees", goals: [[book, 0.38, 0.28, 0], [book, 0.38, 0.28, 90]]}
  - {scene: default, kind: sequence, text: "move the small can to region 1 and the large can to region 2", goals: [[small can, 0.38, 0.28, 0], [large can, 0.38, -0.28, 0]]}
  - {scene: default, kind: sequence, text: "push the book 5 cm forward, then turn it 30 degrees clockwise", goals: [[book, -0.10, -0.22, 0], [book, -0.10, -0.22, -30]]}
  # --------------------------------------------------------------- coordinates
  - {scene: default, kind: coordinates, text: "move the small can to x 0.35 y 0.1", goals: [[small can, 0.35, 0.10, 0]]}
  - {scene: default, kind: coordinates, text: "move the book to x -0.2 y -0.3", goals: [[book, -0.20, -0.30, 0]]}
  - {scene: default, kind: coordinates, text: "put the mouse at (0.35, 0.15)", goals: [[mouse, 0.35, 0.15, 0]]}
  # --------------------------------------------------------------- sorting
  - {scene: default, kind: sorting, text: "sort the cans by size", goals: [[large can, 0.38, 0.28, 0], [small can, 0.38, -0.28, 0]]}
  - {scene: default, kind: sorting, text: "sort the cans by colour", goals: [[large can, 0.38, 0.28, 0], [small can, 0.38, -0.28, 0]]}
  # --------------------------------------------------------------- clarification (nothing moves)
  - {scene: default, kind: clarify, text: "move the can to region 1", error: clarify, candidates: [large can, small can]}
  - {scene: default, kind: clarify, text: "move the piano to region 1", error: clarify}
  - {scene: default, kind: clarify, text: "push the cylinder 5 cm forward", error: clarify, candidates: [large can, small can]}
  - {scene: default, kind: clarify, text: "rotate it by 45 degrees", error: clarify}
  - {scene: default, kind: clarify, text: "move the book", error: clarify}
  - {scene: default, kind: clarify, text: "make coffee", error: clarify}
  - {scene: default, kind: clarify, text: "move the book to region 7", error: clarify, candidates: [region 1, region 2]}
  - {scene: default, kind: clarify, text: "move the red book to region 1", error: clarify}
  - {scene: default, kind: clarify, text: "turn the keyboard", error: clarify}
  - {scene: default, kind: clarify, text: "move the tin can 5 cm left", error: clarify, candidates: [large can, small can]}
  # --------------------------------------------------------------- workshop scene
  - {scene: workshop, kind: region, text: "move the red book to the tray", goals: [[red book, 0.38, 0.28, 0]]}
  - {scene: workshop, kind: clarify, text: "move the red one to region 1", error: clarify, candidates: [red book, soda can]}
  - {scene: workshop, kind: attribute, text: "move the smaller book 5 cm forward", goals: [[red book, -0.20, -0.22, 0]]}
  - {scene: workshop, kind: region, text: "move the bigger book to region 2", goals: [[blue book, 0.38, 0.05, 0]]}
  - {scene: workshop, kind: fuzzy, text: "move the tin 5 cm to the left", goals: [[paint can, 0.25, -0.20, 0]]}
  - {scene: workshop, kind: handover, text: "hand the screwdriver to alice handle first", goals: [[screwdriver, 0.0, 0.28, -90]]}
  - {scene: workshop, kind: handover, text: "give the mug to bob", goals: [[mug, 0.43, 0.0, 0]]}
  - {scene: workshop, kind: handover, text: "give the drill to bob by the handle", goals: [[electric drill, 0.3455, 0.0, 122.0]]}
  - {scene: workshop, kind: handover, text: "hand the mug to bob", goals: [[mug, 0.43, 0.0, 0]]}
  - {scene: workshop, kind: clarify, text: "put the grip of the electric drill into the person's hand", error: clarify, candidates: [alice, bob]}
  - {scene: workshop, kind: clarify, text: "hand the screwdriver to alice by its blade", error: clarify}
  - {scene: workshop, kind: facing, text: "turn the mug to face alice", goals: [[mug, 0.20, 0.20, 113.96]]}
  - {scene: workshop, kind: facing, text: "turn the drill to face bob", goals: [[electric drill, -0.20, 0.05, -3.18]]}
  - {scene: workshop, kind: rotation, text: "rotate the screwdriver by 30 degrees counterclockwise", goals: [[screwdriver, 0.05, 0.25, 120]]}
  - {scene: workshop, kind: rotation, text: "rotate the red book by 90 degrees", goals: [[red book, -0.25, -0.22, 90]]}
  - {scene: workshop, kind: region, text: "move the cup to the center of the table", goals: [[mug, 0.0, 0.0, 0]]}
  - {scene: workshop, kind: attribute, text: "push the yellow tool 10 cm back", goals: [[screwdriver, -0.05, 0.25, 90]]}
  - {scene: workshop, kind: attribute, text: "push the orange object 5 cm forward", goals: [[electric drill, -0.15, 0.05, 0]]}
  - {scene: workshop, kind: attribute, text: "move the white object 5 cm back", goals: [[mug, 0.15, 0.20, 0]]}
  - {scene: workshop, kind: attribute, text: "push the silver can 5 cm to the left", goals: [[paint can, 0.25, -0.20, 0]]}
  - {scene: workshop, kind: relative, text: "move the paint can behind the soda can", goals: [[paint can, 0.323, -0.05, 0]]}
  - {scene: workshop, kind: relative, text: "move the soda can in front of the mug", goals: [[soda can, 0.107, 0.20, 0]]}
  - {scene: workshop, kind: displacement, text: "move the drill 5 cm to the right", goals: [[electric drill, -0.20, 0.0, 0]]}
  - {scene: workshop, kind: displacement, text: "take the soda can 3 cm forward", goals: [[soda can, 0.25, -0.05, 0]]}
  - {scene: workshop, kind: region, text: "move the novel to region 2", goals: [[blue book, 0.38, 0.05, 0]]}
  - {scene: workshop, kind: region, text: "move the soda can to region 2", goals: [[soda can, 0.38, 0.05, 0]]}
  - {scene: workshop, kind: sorting, text: "sort the books by size", goals: [[red book, -0.05, 0.28, 0], [blue book, 0.38, 0.28, 0]]}
  - {scene: workshop, kind: sorting, text: "sort the cans by colour", goals: [[soda can, 0.38, 0.28, 0], [paint can, -0.05, 0.28, 0]]}
  - {scene: workshop, kind: fuzzy, text: "push the power drill 5 cm forward", goals: [[electric drill, -0.15, 0.05, 0]]}
  - {scene: workshop, kind: pronoun, text: "hand it to bob", context: {last: mug}, goals: [[mug, 0.43, 0.0, 0]]}
