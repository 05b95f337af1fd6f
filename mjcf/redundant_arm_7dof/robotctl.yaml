# What robotctl assumes of this arm where a spec or a command line says nothing; its presence makes the folder
# a built-in robot (robotctl list), loaded from scene.xml.
description: "test arm: 7 DOF, general servos with affine bias (robot: {actuators: torque}), dry friction, no site"
ik_held_joints: {}   # IK moves every controlled joint
