# What robotctl assumes of this arm where a spec or a command line says nothing; its presence makes the folder
# a built-in robot (robotctl list), loaded from scene.xml.
description: "test arm: 6 DOF in degrees, torque motors, three continuous joints, a gripper, site tcp"
ik_held_joints: {}   # IK moves every controlled joint
