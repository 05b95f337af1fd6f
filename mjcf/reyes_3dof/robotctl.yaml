# What robotctl assumes of this arm where a spec or a command line says nothing; its presence makes the folder
# a built-in robot (robotctl list), loaded from scene.xml.
description: "the first paper's 3-DOF direct-drive arm (inferred from its g(q))"
ik_held_joints: {}   # IK moves every controlled joint
