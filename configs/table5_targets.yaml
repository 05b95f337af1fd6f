# The nine target points of the second paper (Soleimani Amiri & Ramli, Sensors 2021, 21, 3171), Table 5,
# "Coordinates" column, checked against the paper's text. World frame (origin on the floor at the yaw axis,
# the shoulder on top of the 0.30 m column at (0, 0, 0.30)), metres. The paper's joint angles for these
# points cannot be matched to the coordinates by any plain convention (the printed FK and its sign, offset
# and order variants miss them by about 0.19 m on average; mjcf/amiri_5dof/README.md): robotctl solves for its own angles and never asserts the paper's. All nine are reachable in the
# amiri_5dof model with joint 5 held at 1.57 rad (mjcf/amiri_5dof/README.md, step 11).
description: Second paper, Table 5 target points
robot: amiri_5dof
frame: world
units: m
targets:
  A: [0.11, 0.25, 0.14]
  B: [0.21, 0.32, 0.22]
  C: [0.12, 0.14, 0.12]
  D: [0.19, 0.14, 0.05]
  E: [0.19, -0.10, 0.50]
  F: [0.21, -0.16, 0.70]
  G: [0.15, 0.10, 0.30]
  H: [0.14, -0.11, 0.14]
  I: [0.12, 0.15, 0.05]
