<!--
  gripper_arm_6dof: a 6-DOF test arm with a parallel gripper, written for robotctl's tests and laid out as an
  industrial arm's model often comes: angles in degrees (MuJoCo's default: no compiler angle given), torque
  motors with control ranges, three continuous joints (no range), a two-finger gripper on slide joints (one
  position servo, the other finger coupled by an equality), and a site named `tcp` between the fingertips (not
  a name robotctl looks for). Every number and why: README.md in this folder.
-->
<mujoco model="gripper_arm_6dof">
  <compiler autolimits="true"/>

  <option timestep="0.0005"/>

  <default>
    <default class="gripper_arm_6dof">
      <joint type="hinge" damping="2" armature="0.05"/>
      <geom type="capsule" contype="1" conaffinity="1" group="2" material="link"/>
      <motor ctrllimited="true"/>
      <default class="finger">
        <joint type="slide" damping="5" armature="0.01" range="0 0.04"/>
        <geom type="box" size="0.008 0.006 0.025" material="finger"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="link" rgba="0.55 0.65 0.8 1"/>
    <material name="base" rgba="0.25 0.25 0.3 1"/>
    <material name="finger" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="gripper_arm_6dof">
      <geom name="base_plate" type="cylinder" size="0.08 0.01" pos="0 0 0.01" material="base"/>
      <!-- joint 1: base yaw, continuous -->
      <body name="link1" pos="0 0 0.02">
        <joint name="joint1" axis="0 0 1"/>
        <geom name="link1_column" fromto="0 0 0.06 0 0 0.1" size="0.055" mass="3.7"/>
        <!-- joint 2: shoulder pitch about y; q = 0 is the arm horizontal along +x, negative raises it -->
        <body name="link2" pos="0 0 0.16">
          <joint name="joint2" axis="0 1 0" range="-180 30"/>
          <geom name="link2_upper_arm" fromto="0.06 0 0 0.36 0 0" size="0.05" mass="8.4"/>
          <!-- joint 3: elbow pitch, 0.42 m along the upper arm -->
          <body name="link3" pos="0.42 0 0">
            <joint name="joint3" axis="0 1 0" range="-160 160"/>
            <geom name="link3_forearm" fromto="0.05 0 0 0.33 0 0" size="0.04" mass="2.3"/>
            <!-- joint 4: wrist pitch, 0.39 m along the forearm, continuous -->
            <body name="link4" pos="0.39 0 0">
              <joint name="joint4" axis="0 1 0"/>
              <geom name="link4_wrist1" fromto="0.02 0 0 0.06 0 0" size="0.035" mass="1.2"/>
              <!-- joint 5: wrist yaw -->
              <body name="link5" pos="0.09 0 0">
                <joint name="joint5" axis="0 0 1" range="-120 120"/>
                <geom name="link5_wrist2" fromto="0.02 0 0 0.06 0 0" size="0.035" mass="1.2"/>
                <!-- joint 6: flange roll, continuous -->
                <body name="link6" pos="0.09 0 0">
                  <joint name="joint6" axis="1 0 0"/>
                  <geom name="link6_flange" fromto="0.01 0 0 0.03 0 0" size="0.03" mass="0.25"/>
                  <!-- the gripper, fixed to the flange; its fingers slide apart along y -->
                  <body name="gripper" pos="0.04 0 0">
                    <geom name="gripper_palm" type="box" size="0.015 0.05 0.02" pos="0.015 0 0" mass="0.6" material="base"/>
                    <body name="finger_left" pos="0.055 0.008 0">
                      <joint name="finger_left" class="finger" axis="0 1 0"/>
                      <geom name="finger_left_pad" class="finger" pos="0 0.006 0" mass="0.05"/>
                    </body>
                    <body name="finger_right" pos="0.055 -0.008 0">
                      <joint name="finger_right" class="finger" axis="0 -1 0"/>
                      <geom name="finger_right_pad" class="finger" pos="0 -0.006 0" mass="0.05"/>
                    </body>
                    <site name="tcp" pos="0.075 0 0" size="0.006" rgba="1 0.2 0.2 1" group="2"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the fingers slide against the palm and each other by design -->
    <exclude body1="gripper" body2="finger_left"/>
    <exclude body1="gripper" body2="finger_right"/>
    <exclude body1="finger_left" body2="finger_right"/>
  </contact>

  <equality>
    <!-- the right finger follows the left: a parallel gripper with one actuator -->
    <joint joint1="finger_right" joint2="finger_left" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <motor name="joint1" joint="joint1" ctrlrange="-150 150"/>
    <motor name="joint2" joint="joint2" ctrlrange="-150 150"/>
    <motor name="joint3" joint="joint3" ctrlrange="-80 80"/>
    <motor name="joint4" joint="joint4" ctrlrange="-28 28"/>
    <motor name="joint5" joint="joint5" ctrlrange="-28 28"/>
    <motor name="joint6" joint="joint6" ctrlrange="-28 28"/>
    <position name="gripper" joint="finger_left" kp="200" kv="5" ctrlrange="0 0.04" forcerange="-20 20"/>
  </actuator>

  <keyframe>
    <!-- keyframe qpos is in radians (and metres for the fingers) whatever the compiler's angle unit -->
    <key name="home" qpos="0 -1.2 1.6 -0.4 0 0 0.02 0.02" ctrl="0 0 0 0 0 0 0.02"/>
  </keyframe>
</mujoco>
