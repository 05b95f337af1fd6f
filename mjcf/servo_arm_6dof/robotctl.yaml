# What robotctl assumes of this arm where a spec or a command line says nothing; its presence makes the folder
# a built-in robot (robotctl list), loaded from scene.xml. Its joints are driven by position servos: a spec that
# runs it says `robot: {model: servo_arm_6dof, actuators: torque}`.
description: "test arm: 6 DOF, position servos (a spec needs robot: {actuators: torque}), attachment_site"
ik_held_joints: {}   # IK moves every controlled joint
