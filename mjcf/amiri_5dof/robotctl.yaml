# What robotctl assumes of this arm where a spec or a command line says nothing; its presence makes the folder
# a built-in robot (robotctl list), loaded from scene.xml.
ik_held_joints: {joint5: 1.57}   # IK holds the wrist at 1.57 rad (second paper, eq. 25); --fix none frees it
