# What robotctl assumes of this arm where a spec or a command line says nothing; its presence makes the folder
# a built-in robot (robotctl list), loaded from scene.xml.
description: "the second paper's 5-DOF arm on a column (Table 1)"
ik_held_joints: {joint5: 1.57}   # IK holds the wrist at 1.57 rad (second paper, eq. 25); --fix none frees it
